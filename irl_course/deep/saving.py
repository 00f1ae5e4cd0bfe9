"""Saving a trained policy to one file and loading it back, without pickle.

``result.save(path)`` (every trainer's result: ``dqn``, ``vpg``, ``trpo``, ``ppo``, ``ddpg``, ``td3``, ``sac``)
writes a file that :func:`load_policy` turns back into the same ``policy(obs) -> action``. The file is
``torch.save`` of a plain dictionary, as a safetensors file would hold it:

* ``"format"``: ``"irl_course.policy"``, and ``"version"``: 1;
* ``"config"``: a JSON string, what the network is (its class and constructor arguments, the
  ``net.architecture`` it keeps), how the policy acts on it, and the trainer's settings for the record;
* ``"state_dict"``: tensors only, the network's ``state_dict`` (``network.*``) and, for the policy-gradient
  trainers, the observation normaliser's running statistics (``obs_normalizer.*``).

:func:`load_policy` reads it with ``torch.load(..., weights_only=True)``, which builds no Python object but
tensors and plain containers, then checks the format and that every tensor has the name and shape the network
built from the config expects; a wrong file fails with a one-line ``ValueError``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch import nn

from irl_course.deep.actor_critic_nets import ActorPolicy, DeterministicActor, SquashedGaussianActor
from irl_course.deep.distributions import CategoricalPolicy, GaussianPolicy, PGPolicy
from irl_course.deep.normalization import ObsNormalizer
from irl_course.deep.q_networks import GreedyPolicy, QNetwork
from irl_course.utils.atomic import atomic_write

FORMAT, VERSION = "irl_course.policy", 1

# the networks a saved policy may hold, by class name
NETWORKS: dict[str, type[nn.Module]] = {cls.__name__: cls for cls in (
    QNetwork, DeterministicActor, SquashedGaussianActor, CategoricalPolicy, GaussianPolicy)}


def save_policy(policy, path, *, trainer: str = "", config: dict | None = None) -> Path:
    """Write ``policy`` (a trainer's ``result.policy`` or ``result.best_policy``) to ``path``; return the path.

    ``trainer`` and ``config`` (the trainer's settings) are stored for the record; :func:`load_policy`
    needs neither. The folder must exist.
    """
    state: dict[str, torch.Tensor] = {}
    if isinstance(policy, GreedyPolicy):                  # dqn: argmax_a Q(s, a)
        network, acting = policy.q, {"policy": "greedy"}
    elif isinstance(policy, ActorPolicy):                 # ddpg, td3, sac
        network, acting = policy.actor, {"policy": "actor", "deterministic": bool(policy.deterministic)}
    elif isinstance(policy, PGPolicy):                    # vpg, trpo, ppo: mode (or sample) of pi(.|s)
        network, acting = policy.actor, {"policy": "policy_gradient", "obs_normalizer": None}
        norm = policy.obs_normalizer
        if norm is not None:
            acting["obs_normalizer"] = {"clip": norm.clip, "eps": norm.eps}
            state.update({"obs_normalizer.mean": torch.from_numpy(np.array(norm.stats.mean, dtype=np.float64)),
                          "obs_normalizer.var": torch.from_numpy(np.array(norm.stats.var, dtype=np.float64)),
                          "obs_normalizer.count": torch.tensor(float(norm.stats.count), dtype=torch.float64)})
    else:
        raise TypeError(f"save_policy saves the policies the course's trainers return, got {type(policy).__name__}")
    name = type(network).__name__
    if name not in NETWORKS or not hasattr(network, "architecture"):
        raise TypeError(f"cannot save a policy on a {name}: load_policy rebuilds only {', '.join(NETWORKS)}")
    state.update({f"network.{k}": v.detach().cpu().clone() for k, v in network.state_dict().items()})
    meta = {**acting, "network": name, "architecture": network.architecture, "trainer": trainer,
            "trainer_config": _plain(config or {}), "torch": torch.__version__}
    path = Path(path)
    with atomic_write(path) as f:
        torch.save({"format": FORMAT, "version": VERSION, "config": json.dumps(meta), "state_dict": state}, f)
    return path


def save_result_policy(result, path, *, best: bool, trainer: str, config: dict) -> Path:
    """``result.save(path, best=...)`` of every trainer's result: its ``policy``, or with ``best`` its
    ``best_policy`` (which needs a run with evaluations)."""
    policy = result.best_policy if best else result.policy
    if policy is None:
        raise ValueError("this run kept no best_policy (it had no evaluations: train with eval_every > 0), "
                         "so save(best=True) has nothing to write")
    return save_policy(policy, path, trainer=trainer, config=config)


def load_policy(path, *, device="cpu"):
    """The policy saved by ``result.save(path)``: a callable ``obs -> action`` (one observation or a batch)
    that acts as the saved one did, on ``device``.

    Raises ``FileNotFoundError`` for a missing file and a one-line ``ValueError`` for anything else than such
    a file, or one whose tensors do not fit the network its config describes.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no saved policy at {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:     # any unreadable file: not a zip of tensors, or one that needs pickle
        raise ValueError(f"{path} is not a policy saved by result.save(): torch.load(weights_only=True) cannot "
                         f"read it ({type(err).__name__})") from None
    if not (isinstance(data, dict) and data.get("format") == FORMAT):
        raise ValueError(f"{path} is not a policy saved by result.save(): no '{FORMAT}' format tag")
    if data.get("version") != VERSION:
        raise ValueError(f"{path} is a saved policy of format version {data.get('version')!r}; this irl_course "
                         f"reads version {VERSION}")
    try:
        meta = json.loads(data["config"])
        state = dict(data["state_dict"])
        kind, name, args = meta["policy"], meta["network"], meta["architecture"]
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: its config is damaged ({type(err).__name__}: {err})") from None
    if name not in NETWORKS:
        raise ValueError(f"{path} holds a {name!r} network; load_policy builds {', '.join(NETWORKS)}")
    try:
        network = NETWORKS[name](**args)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: cannot build its {name} from the saved architecture {args} ({err})") from None
    expected = {f"network.{k}": v for k, v in network.state_dict().items()}
    _check_tensors(path, name, state, expected)
    network.load_state_dict({k[len("network."):]: state[k] for k in expected})
    network.eval().requires_grad_(False).to(device)
    device = torch.device(device)
    if kind == "greedy":
        return GreedyPolicy(network, int(args["obs_dim"]), device)
    if kind == "actor":
        return ActorPolicy(network, deterministic=bool(meta.get("deterministic", True)), device=device)
    if kind == "policy_gradient":
        return PGPolicy(network, _normalizer(path, meta.get("obs_normalizer"), state, int(args["obs_dim"])), device)
    raise ValueError(f"{path}: unknown policy kind {kind!r} (greedy, actor or policy_gradient)")


def _check_tensors(path: Path, name: str, state: dict, expected: dict) -> None:
    """A one-line ``ValueError`` unless ``state`` has a tensor of the right shape for each of ``expected``."""
    have = {k for k in state if k.startswith("network.")}
    missing, unexpected = sorted(set(expected) - have), sorted(have - set(expected))
    if missing or unexpected:
        raise ValueError(f"{path}: its tensors do not fit a {name} built from its config (missing "
                         f"{missing[:3] or 'none'}, unexpected {unexpected[:3] or 'none'})")
    for k, want in expected.items():
        got = state[k]
        if not isinstance(got, torch.Tensor) or got.shape != want.shape:
            raise ValueError(f"{path}: {k} has shape {tuple(getattr(got, 'shape', ()))}, but the {name} of its "
                             f"config needs {tuple(want.shape)}")


def _normalizer(path: Path, settings: dict | None, state: dict, obs_dim: int) -> ObsNormalizer | None:
    if settings is None:
        return None
    try:
        norm = ObsNormalizer((obs_dim,), clip=settings["clip"], eps=settings["eps"])
        mean, var = state["obs_normalizer.mean"].numpy(), state["obs_normalizer.var"].numpy()
        count = float(state["obs_normalizer.count"])
    except (KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"{path}: its observation normaliser is incomplete ({type(err).__name__}: {err})") from None
    if mean.shape != (obs_dim,) or var.shape != (obs_dim,):
        raise ValueError(f"{path}: the observation normaliser has shapes {mean.shape} and {var.shape}, "
                         f"the policy reads {obs_dim} observations")
    norm.stats.mean, norm.stats.var, norm.stats.count = mean.astype(np.float64), var.astype(np.float64), count
    return norm


def _plain(value):
    """``value`` as JSON: tuples, arrays and numpy numbers as lists and numbers, anything else by its repr."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)

"""Networks for the actor-critic methods of chapter 05 (DDPG, TD3, SAC), after Spinning Up's ``core.py``.

* :class:`DeterministicActor` ``mu(s)``: an MLP ending in ``tanh``, rescaled exactly onto the
  environment's Box ``[low, high]`` (asymmetric bounds allowed): ``a = c + h * tanh(.)`` with centre
  ``c = (high + low) / 2`` and half-width ``h = (high - low) / 2``.
* :class:`QCritic` ``Q(s, a)``: one MLP on the concatenation ``[s, a]``.
* :class:`EnsembleQ`: ``n`` Q-networks (SAC's and TD3's twin critics) evaluated as one module: the
  weights of all ``n`` networks are stacked into ``(n, in, out)`` tensors and each layer is a single
  batched matrix product (``torch.baddbmm``). At 256x256, batch 256, on one shared CPU thread, a
  forward and backward pass measured between 0.9x and 1.07x the time of two separate networks
  (``python benchmarks/bench_ac.py twin``): the matrix products dominate, so stacking saves only call
  overhead. It is kept because the twin critics are then one module (one optimiser, one Polyak update,
  one ``min`` over axis 0).
* :class:`SquashedGaussianActor` (SAC): ``u ~ N(mu(s), sigma(s)^2)``, ``a = c + h tanh(u)``, with the
  log-density of ``a`` from the change of variables (:func:`squashed_log_prob`).
* :class:`ValueNet` ``V(s)``: the separate state-value network of SAC v1 (thesis Eq. 3.22).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from irl_course.deep.nets import ACTIVATIONS, architecture, mlp
from irl_course.utils.atomic import atomic_write

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


def box_bounds(space) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of a Box action space, checked to be finite (a tanh actor needs finite bounds)."""
    low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ValueError(f"the action space needs finite bounds for a tanh-squashed actor, got {space}")
    if np.any(high <= low):
        raise ValueError(f"the action space needs high > low in every dimension, got {space}")
    return low, high


class _Rescale(nn.Module):
    """``[-1, 1] -> [low, high]``: ``c + h * x`` with the bounds as (non-trained) buffers."""

    def __init__(self, low, high):
        super().__init__()
        low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32))
        self.register_buffer("centre", torch.as_tensor((high + low) / 2, dtype=torch.float32))
        self.register_buffer("half_width", torch.as_tensor((high - low) / 2, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # the clamp only removes float32 round-off: tanh = +-1 lands exactly on the bounds
        return torch.clamp(self.centre + self.half_width * x, self.low, self.high)


class DeterministicActor(nn.Module):
    """``mu(s) = c + h * tanh(MLP(s))``: always inside ``[low, high]``."""

    def __init__(self, obs_dim: int, low, high, hidden: Sequence[int] = (256, 256), activation: str = "relu"):
        super().__init__()
        act_dim = int(np.asarray(low).size)
        self.architecture = architecture(obs_dim=obs_dim, low=low, high=high, hidden=hidden, activation=activation)
        self.net = mlp(obs_dim, act_dim, hidden, activation=activation, output_activation="tanh")
        self.rescale = _Rescale(low, high)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.rescale(self.net(obs))


class QCritic(nn.Module):
    """``Q(s, a)``: an MLP on ``[s, a]`` returning shape ``(batch,)``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int] = (256, 256), activation: str = "relu"):
        super().__init__()
        self.net = mlp(obs_dim + act_dim, 1, hidden, activation=activation)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, act], dim=-1)).squeeze(-1)


class StackedLinear(nn.Module):
    """``n`` independent linear layers applied at once: ``(n, B, in) -> (n, B, out)`` via ``baddbmm``.

    Initialised like ``nn.Linear`` (uniform in +-1/sqrt(in)), member by member.
    """

    def __init__(self, n: int, in_dim: int, out_dim: int):
        super().__init__()
        bound = 1.0 / math.sqrt(in_dim)
        self.weight = nn.Parameter(torch.empty(n, in_dim, out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(n, 1, out_dim).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class EnsembleQ(nn.Module):
    """``n`` Q-networks with stacked weights; ``forward(obs, act)`` returns shape ``(n, batch)``.

    Mathematically identical to ``n`` separate :class:`QCritic` networks (each member has its own
    weights and its own initialisation); computationally one batched matrix product per layer.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int] = (256, 256), n: int = 2,
                 activation: str = "relu"):
        super().__init__()
        if n < 1:
            raise ValueError(f"need at least one critic, got n={n}")
        self.n = n
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.layers = nn.ModuleList(StackedLinear(n, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.activation = ACTIVATIONS[activation]()

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], dim=-1).expand(self.n, -1, -1)   # every member sees the same batch
        for layer in self.layers[:-1]:
            x = self.activation(layer(x))
        return self.layers[-1](x).squeeze(-1)


def squashed_log_prob(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor,
                      half: torch.Tensor | float = 1.0) -> torch.Tensor:
    """Log-density of ``a = c + h tanh(u)``, ``u ~ N(mean, exp(log_std)^2)``, summed over the last axis.

    Change of variables (Haarnoja et al. 2018b, appendix C):
    ``log p(a) = log N(u) - sum_j log(h_j (1 - tanh(u_j)^2))``, and
    ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u))`` is the numerically stable form.
    """
    log_normal = -0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))   # log |d tanh(u) / du|
    half = torch.as_tensor(half, dtype=u.dtype, device=u.device)
    return (log_normal - log_det - torch.log(half)).sum(-1)


class SquashedGaussianActor(nn.Module):
    """SAC's policy: ``a = c + h tanh(u)``, ``u ~ N(mu(s), sigma(s)^2)``; ``forward`` returns ``(a, log pi(a|s))``."""

    def __init__(self, obs_dim: int, low, high, hidden: Sequence[int] = (256, 256), activation: str = "relu"):
        super().__init__()
        act_dim = int(np.asarray(low).size)
        self.architecture = architecture(obs_dim=obs_dim, low=low, high=high, hidden=hidden, activation=activation)
        self.trunk = mlp(obs_dim, hidden[-1], hidden[:-1], activation=activation, output_activation=activation)
        self.mu = nn.Linear(hidden[-1], act_dim)
        self.log_std = nn.Linear(hidden[-1], act_dim)
        self.rescale = _Rescale(low, high)

    def distribution(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and clamped log standard deviation of the pre-squash Gaussian."""
        h = self.trunk(obs)
        return self.mu(h), torch.clamp(self.log_std(h), LOG_STD_MIN, LOG_STD_MAX)

    def forward(self, obs: torch.Tensor, deterministic: bool = False, with_log_prob: bool = True):
        mean, log_std = self.distribution(obs)
        # reparameterisation: u = mean + sigma * eps keeps the gradient path to the actor's weights
        u = mean if deterministic else mean + log_std.exp() * torch.randn_like(mean)
        action = self.rescale(torch.tanh(u))
        log_prob = squashed_log_prob(u, mean, log_std, self.rescale.half_width) if with_log_prob else None
        return action, log_prob


class ValueNet(nn.Module):
    """``V(s)`` returning shape ``(batch,)`` (SAC v1)."""

    def __init__(self, obs_dim: int, hidden: Sequence[int] = (256, 256), activation: str = "relu"):
        super().__init__()
        self.net = mlp(obs_dim, 1, hidden, activation=activation)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


class ActorPolicy:
    """``policy(obs) -> action`` (a NumPy array inside the env's bounds) for a trained actor.

    ``deterministic=True`` (the default, for evaluation) uses the mean action of a stochastic actor;
    for a deterministic actor the flag does nothing. Works on one observation or a batch.
    """

    def __init__(self, actor: nn.Module, *, deterministic: bool = True, device="cpu"):
        self.actor, self.deterministic, self.device = actor, deterministic, torch.device(device)

    @torch.no_grad()
    def __call__(self, obs) -> np.ndarray:
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        if isinstance(self.actor, SquashedGaussianActor):
            a, _ = self.actor(x, deterministic=self.deterministic, with_log_prob=False)
        else:
            a = self.actor(x)
        return a.cpu().numpy()


def freeze(module: nn.Module, frozen: bool = True) -> None:
    """Switch ``requires_grad`` off (or back on) for all of ``module``'s parameters."""
    for p in module.parameters():
        p.requires_grad_(not frozen)


def save_state_npz(module: nn.Module, path, **meta) -> None:
    """Save ``module.state_dict()`` (plus numeric ``meta`` arrays, e.g. ``hidden=[256, 256]``) as a .npz,
    atomically (``.npz`` is appended to a path without it, as ``np.savez`` does)."""
    arrays = {f"state/{k}": v.detach().cpu().numpy() for k, v in module.state_dict().items()}
    arrays.update({f"meta/{k}": np.asarray(v) for k, v in meta.items()})
    if hasattr(path, "write"):          # an open binary file: the caller owns it
        np.savez_compressed(path, **arrays)
        return
    path = str(path) if str(path).endswith(".npz") else f"{path}.npz"
    with atomic_write(path) as f:
        np.savez_compressed(f, **arrays)


def load_state_npz(path) -> tuple[dict[str, torch.Tensor], dict[str, np.ndarray]]:
    """``(state_dict, meta)`` from :func:`save_state_npz`'s file; no pickle (``allow_pickle=False``)."""
    with np.load(path, allow_pickle=False) as data:
        state = {k[len("state/"):]: torch.from_numpy(data[k].copy()) for k in data.files if k.startswith("state/")}
        meta = {k[len("meta/"):]: data[k] for k in data.files if k.startswith("meta/")}
    return state, meta

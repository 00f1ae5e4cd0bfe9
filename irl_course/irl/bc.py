"""Behaviour cloning (Pomerleau 1989): imitation as supervised learning on the expert's (s, a) pairs.

The baseline for GAIL (thesis §3.4.3); the thesis itself does not treat BC.

BC ignores the dynamics altogether and fits pi_theta(a | s) to the demonstrations by maximum likelihood,

    theta* = argmax_theta  sum_{(s, a) in D}  log pi_theta(a | s),

* discrete actions: pi_theta is a softmax over an MLP's logits, so the loss is the cross-entropy;
* continuous actions (``Box``): pi_theta = N(mu_theta(s), diag sigma^2) with a state-independent,
  learned log sigma, so the loss is the Gaussian negative log-likelihood
  ``0.5 ((a - mu) / sigma)^2 + log sigma + 0.5 log 2 pi`` summed over action dimensions.

Its known weakness is compounding error: a small mistake leads to states the expert never visited, where the clone has no data, so errors can grow quadratically with the horizon
(Ross & Bagnell 2010). With enough demonstrations on easy tasks like CartPole it works well.
Observations are standardised with the expert data's mean and standard deviation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from irl_course.deep.nets import mlp
from irl_course.irl.demonstrations import Trajectories
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_nonneg, check_positive, check_positive_int


@dataclass
class BCResult:
    """``policy(obs, deterministic=True) -> action``; ``network`` maps standardised obs to logits or means."""

    policy: Callable
    network: nn.Module
    log_std: torch.Tensor | None
    obs_mean: np.ndarray
    obs_std: np.ndarray
    history: dict[str, np.ndarray] = field(default_factory=dict)


def state_action_pairs(expert: Trajectories) -> tuple[np.ndarray, np.ndarray]:
    """(s_t, a_t) for every step of every episode: the observations without each episode's last one."""
    if not isinstance(expert, Trajectories):
        raise TypeError(f"expert must be a Trajectories object, got {type(expert).__name__}")
    if expert.n_steps == 0:
        raise ValueError("expert data holds no (state, action) pairs: every episode has length 0")
    keep = np.ones(expert.observations.shape[0], dtype=bool)
    keep[expert.obs_starts() + expert.lengths] = False  # drop s_T of each episode
    return expert.observations[keep], expert.actions


def check_spaces(obs: np.ndarray, actions: np.ndarray, env: gym.Env) -> bool:
    """Check the expert arrays against ``env``'s spaces; return True for discrete actions."""
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box):
        raise TypeError(f"the observation space must be a Box, got {obs_space}")
    if obs.shape[1:] != obs_space.shape:
        raise ValueError(f"expert observations have shape {obs.shape[1:]} but the env's observation space is "
                         f"{obs_space.shape}")
    if isinstance(act_space, gym.spaces.Discrete):
        if actions.ndim != 1 or actions.dtype.kind not in "iu":
            raise ValueError(f"a Discrete action space needs a 1-D integer action array, got dtype {actions.dtype} "
                             f"shape {actions.shape}")
        if actions.min() < act_space.start or actions.max() >= act_space.start + act_space.n:
            raise ValueError(f"expert actions lie in [{actions.min()}, {actions.max()}], outside {act_space}")
        return True
    if isinstance(act_space, gym.spaces.Box):
        if actions.shape[1:] != act_space.shape:
            raise ValueError(f"expert actions have shape {actions.shape[1:]} but the env's action space is "
                             f"{act_space.shape}")
        return False
    raise TypeError(f"the action space must be Discrete or Box, got {act_space}")


def behaviour_cloning(expert: Trajectories, env, *, epochs: int = 50, seed: int = 0, hidden: Sequence[int] = (64, 64),
                      lr: float = 1e-3, batch_size: int = 256, weight_decay: float = 0.0,
                      log_std_init: float = -0.5, progress: bool | None = None, device="auto") -> BCResult:
    """Fit a policy to ``expert``'s (s, a) pairs by maximum likelihood for ``epochs`` passes over the data.

    ``env`` (an id or an env) only provides the spaces, to check the data and to build the network.
    """
    check_positive_int(epochs=epochs, batch_size=batch_size), check_positive(lr=lr), check_nonneg(weight_decay=weight_decay)
    env = make_env(env)
    obs, actions = state_action_pairs(expert)
    discrete = check_spaces(obs, actions, env)
    device = resolve_device(device)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)

    obs_mean = obs.mean(0).astype(np.float32)
    obs_std = np.maximum(obs.std(0), 1e-3).astype(np.float32)
    x = torch.as_tensor((obs - obs_mean) / obs_std, dtype=torch.float32, device=device)
    if discrete:
        start = int(env.action_space.start)
        y = torch.as_tensor(np.array(actions, dtype=np.int64) - start, device=device)
        network = mlp(x.shape[1], int(env.action_space.n), hidden).to(device)
        log_std = None
        params = list(network.parameters())
    else:
        act_dim = int(np.prod(env.action_space.shape))
        y = torch.as_tensor(np.array(actions, dtype=np.float32).reshape(len(actions), act_dim), device=device)
        network = mlp(x.shape[1], act_dim, hidden).to(device)
        log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init), device=device))
        params = [*network.parameters(), log_std]
    optimizer = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)

    losses = []
    n = x.shape[0]
    for _ in progress_bar(range(epochs), desc="BC", disable=None if progress is None else not progress):
        order = torch.randperm(n, generator=generator).to(device)
        total = 0.0
        for lo in range(0, n, batch_size):
            idx = order[lo:lo + batch_size]
            loss = bc_loss(network(x[idx]), y[idx], log_std)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total += loss.item() * len(idx)
        losses.append(total / n)

    network.eval()
    policy = _policy_fn(network, log_std, obs_mean, obs_std, env.action_space, device)
    return BCResult(policy=policy, network=network, log_std=log_std, obs_mean=obs_mean, obs_std=obs_std,
                    history={"loss": np.array(losses)})


def bc_loss(output: torch.Tensor, actions: torch.Tensor, log_std: torch.Tensor | None = None) -> torch.Tensor:
    """Mean negative log-likelihood of the expert actions: cross-entropy on logits (``log_std=None``)
    or the diagonal-Gaussian NLL with means ``output`` and log standard deviations ``log_std``."""
    if log_std is None:
        return nn.functional.cross_entropy(output, actions)  # -log softmax(logits)[a]
    z = (actions - output) / log_std.exp()
    return (0.5 * z ** 2 + log_std + 0.5 * np.log(2 * np.pi)).sum(-1).mean()  # -log N(a; mu, sigma^2)


def _policy_fn(network, log_std, obs_mean, obs_std, action_space, device) -> Callable:
    rng = np.random.default_rng(0)

    def policy(obs, deterministic: bool = True):
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        o = o[None] if single else o
        with torch.no_grad():
            out = network(torch.as_tensor((o - obs_mean) / obs_std, device=device)).cpu().numpy()
        if log_std is None:  # discrete: argmax, or a sample from the softmax
            if deterministic:
                a = out.argmax(-1)
            else:
                p = np.exp(out - out.max(-1, keepdims=True))
                p /= p.sum(-1, keepdims=True)
                a = np.array([rng.choice(len(row), p=row) for row in p])
            a = a + int(action_space.start)
        else:
            if not deterministic:
                out = out + np.exp(log_std.detach().cpu().numpy()) * rng.standard_normal(out.shape)
            a = np.clip(out, action_space.low.reshape(-1), action_space.high.reshape(-1))
            a = a.reshape((len(a), *action_space.shape)).astype(action_space.dtype)
        return a[0] if single else a

    return policy


def first_episodes(expert: Trajectories, n: int) -> Trajectories:
    """The first ``n`` episodes of ``expert`` (for learning curves over the number of demonstrations)."""
    if n < 1 or n > expert.n_episodes:
        raise ValueError(f"n must lie in [1, {expert.n_episodes}], got {n}")
    n_obs = int((expert.lengths[:n] + 1).sum())
    n_act = int(expert.lengths[:n].sum())
    rewards = None if expert.rewards is None else expert.rewards[:n_act]
    return Trajectories(expert.observations[:n_obs], expert.actions[:n_act], expert.lengths[:n], rewards,
                        expert.terminated[:n])

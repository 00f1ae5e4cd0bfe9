"""Policy heads for chapter 04: a categorical policy for Discrete actions, a diagonal Gaussian for Box.

A stochastic policy pi_theta(a | s) (thesis §3.2) is a network that outputs the parameters of a
distribution. Both heads are built on :func:`irl_course.deep.nets.mlp` and return a small distribution
object with the four operations the algorithms need: ``sample``, ``log_prob``, ``entropy`` and ``kl``
(for TRPO's trust region), plus ``mode`` for deterministic evaluation.

* :class:`CategoricalPolicy`: the network outputs logits; pi(a|s) = softmax(logits)_a.
* :class:`GaussianPolicy`: the network outputs the mean; the log standard deviation is a separate
  parameter vector that does not depend on the state (as in Schulman et al.'s TRPO/PPO experiments and
  Spinning Up). It starts at ``log_std_init``.

**Bounded actions.** A Gaussian has unbounded support, a Box action space does not. We keep the
Gaussian unbounded for learning: the sample ``a`` and its log-probability ``log pi(a|s)`` are what the
buffer stores and what the gradient uses; only the copy sent to the environment is clipped to the Box
bounds (:meth:`GaussianPolicy.to_env`). This is what SB3 and CleanRL do. Its cost: the policy gradient
does not know that every ``a > high`` has the same effect, so a mean far outside the bounds is not
penalised; the alternative (a tanh-squashed Gaussian, chapter 05's SAC) changes the log-probability.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from irl_course.deep.nets import architecture, mlp
from irl_course.deep.normalization import ObsNormalizer


class CategoricalDist:
    """pi(a|s) = softmax(logits)_a over the last axis."""

    def __init__(self, logits: torch.Tensor):
        self.logits = logits - torch.logsumexp(logits, dim=-1, keepdim=True)  # normalised log-probabilities

    def sample(self) -> torch.Tensor:
        # Gumbel-max trick: argmax(logits + Gumbel noise) is a sample from softmax(logits).
        u = torch.rand_like(self.logits).clamp_(1e-20, 1.0)
        return torch.argmax(self.logits - torch.log(-torch.log(u)), dim=-1)

    def mode(self) -> torch.Tensor:
        return torch.argmax(self.logits, dim=-1)

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        return self.logits.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)

    def entropy(self) -> torch.Tensor:
        return -(self.logits.exp() * self.logits).sum(-1)

    def kl(self, other: "CategoricalDist") -> torch.Tensor:
        """KL(self || other), one value per state."""
        return (self.logits.exp() * (self.logits - other.logits)).sum(-1)

    def detach(self) -> "CategoricalDist":
        return CategoricalDist(self.logits.detach())


class DiagGaussianDist:
    """pi(a|s) = prod_i N(a_i; mean_i, std_i^2); log-probabilities and entropies are summed over i."""

    def __init__(self, mean: torch.Tensor, log_std: torch.Tensor):
        self.mean, self.log_std = mean, log_std.expand_as(mean)

    def sample(self) -> torch.Tensor:
        return self.mean + self.log_std.exp() * torch.randn_like(self.mean)

    def mode(self) -> torch.Tensor:
        return self.mean

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        z = (actions - self.mean) * torch.exp(-self.log_std)
        return (-0.5 * z**2 - self.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)

    def entropy(self) -> torch.Tensor:
        return (self.log_std + 0.5 * math.log(2 * math.pi * math.e)).sum(-1)

    def kl(self, other: "DiagGaussianDist") -> torch.Tensor:
        """KL(self || other) between diagonal Gaussians, one value per state."""
        var_ratio = torch.exp(2 * (self.log_std - other.log_std))
        mean_term = ((self.mean - other.mean) * torch.exp(-other.log_std)) ** 2
        return (0.5 * (var_ratio + mean_term - 1) - (self.log_std - other.log_std)).sum(-1)

    def detach(self) -> "DiagGaussianDist":
        return DiagGaussianDist(self.mean.detach(), self.log_std.detach())


class CategoricalPolicy(nn.Module):
    """Discrete actions: ``obs (B, obs_dim) -> CategoricalDist`` over ``n_actions``."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int] = (64, 64), *, activation: str = "tanh",
                 start: int = 0):
        super().__init__()
        self.architecture = architecture(obs_dim=obs_dim, n_actions=n_actions, hidden=hidden, activation=activation,
                                         start=start)
        self.logits_net = orthogonal_init(mlp(obs_dim, n_actions, hidden, activation=activation), output_gain=0.01)
        self.start = int(start)  # Discrete(n, start=k): the env's actions are k, ..., k + n - 1

    def forward(self, obs: torch.Tensor) -> CategoricalDist:
        return CategoricalDist(self.logits_net(obs))

    def to_env(self, actions: np.ndarray) -> np.ndarray:
        return actions.astype(np.int64) + self.start


class GaussianPolicy(nn.Module):
    """Box actions: ``obs -> DiagGaussianDist(mean_net(obs), exp(log_std))`` with a state-independent log-std.

    ``low`` and ``high`` are the Box bounds: :meth:`to_env` clips samples to them (the learner keeps the
    unclipped sample and its log-probability; see the module docstring).
    """

    def __init__(self, obs_dim: int, act_dim: int, low: np.ndarray, high: np.ndarray,
                 hidden: Sequence[int] = (64, 64), *, activation: str = "tanh", log_std_init: float = 0.0):
        super().__init__()
        self.architecture = architecture(obs_dim=obs_dim, act_dim=act_dim, low=low, high=high, hidden=hidden,
                                         activation=activation, log_std_init=log_std_init)
        self.mean_net = orthogonal_init(mlp(obs_dim, act_dim, hidden, activation=activation), output_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> DiagGaussianDist:
        return DiagGaussianDist(self.mean_net(obs), self.log_std)

    def to_env(self, actions: np.ndarray) -> np.ndarray:
        return np.clip(actions, self.low.cpu().numpy(), self.high.cpu().numpy()).astype(np.float32)


@torch.no_grad()
def orthogonal_init(net: nn.Sequential, *, output_gain: float) -> nn.Sequential:
    """Orthogonal weights (gain sqrt(2) inside, ``output_gain`` on the last layer), zero biases.

    The initialisation of OpenAI Baselines / SB3 / CleanRL. A small output gain (0.01) on the policy
    makes the first policy almost uniform (or a Gaussian centred on 0), so early updates are not
    dominated by an arbitrary initial preference.
    """
    linears = [m for m in net if isinstance(m, nn.Linear)]
    for i, layer in enumerate(linears):
        nn.init.orthogonal_(layer.weight, gain=output_gain if i == len(linears) - 1 else math.sqrt(2))
        nn.init.zeros_(layer.bias)
    return net


def check_spaces(observation_space: spaces.Space, action_space: spaces.Space, *,
                 algorithm: str = "this algorithm") -> None:
    """Raise a ValueError naming the space if it is not a 1-D Box observation with Discrete or 1-D Box actions."""
    if not (isinstance(observation_space, spaces.Box) and len(observation_space.shape) == 1):
        raise ValueError(f"{algorithm} needs a 1-D Box observation space (a flat float vector), got "
                         f"{observation_space!r}; wrap the env (e.g. gymnasium.wrappers.FlattenObservation) first")
    if isinstance(action_space, spaces.Discrete):
        return
    if isinstance(action_space, spaces.Box) and len(action_space.shape) == 1:
        if not (np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))):
            raise ValueError(f"{algorithm} clips Gaussian actions to the Box bounds, so they must be finite; "
                             f"got {action_space!r}")
        return
    raise ValueError(f"{algorithm} supports Discrete or 1-D Box action spaces, got {action_space!r}")


def make_critic(obs_dim: int, hidden: Sequence[int] = (64, 64), *, activation: str = "tanh") -> nn.Sequential:
    """The value network V_phi(s) (the state-dependent baseline b_phi(s_t) of thesis §3.2.1)."""
    return orthogonal_init(mlp(obs_dim, 1, hidden, activation=activation), output_gain=1.0)


def make_policy(observation_space: spaces.Space, action_space: spaces.Space, hidden: Sequence[int] = (64, 64), *,
                activation: str = "tanh", log_std_init: float = 0.0, algorithm: str = "this algorithm") -> nn.Module:
    """The policy head that matches ``action_space`` (after :func:`check_spaces`)."""
    check_spaces(observation_space, action_space, algorithm=algorithm)
    obs_dim = observation_space.shape[0]
    if isinstance(action_space, spaces.Discrete):
        return CategoricalPolicy(obs_dim, int(action_space.n), hidden, activation=activation,
                                 start=int(action_space.start))
    return GaussianPolicy(obs_dim, action_space.shape[0], action_space.low, action_space.high, hidden,
                          activation=activation, log_std_init=log_std_init)


class PGPolicy:
    """``policy(obs, deterministic=True) -> action`` of a policy-gradient actor, for one observation or a batch.

    Deterministic uses the distribution's mode (argmax, or the Gaussian mean clipped to the bounds);
    ``deterministic=False`` samples. Observations go through ``obs_normalizer`` first (its statistics are read,
    never updated, so playing the policy does not move them). ``actor`` and ``obs_normalizer`` are what
    ``result.save`` writes to disk.
    """

    def __init__(self, actor: nn.Module, obs_normalizer: ObsNormalizer | None, device: torch.device):
        self.actor, self.obs_normalizer, self.device = actor, obs_normalizer, device

    def __call__(self, obs, deterministic: bool = True):
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        x = x[None] if single else x
        if self.obs_normalizer is not None:
            x = self.obs_normalizer(x)
        with torch.no_grad():
            dist = self.actor(torch.as_tensor(x, device=self.device))
            a = (dist.mode() if deterministic else dist.sample()).cpu().numpy()
        a = self.actor.to_env(a)
        return a[0] if single else a

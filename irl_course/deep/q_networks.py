"""Q-networks: an MLP body with a plain, dueling and/or noisy head (thesis section 3.1, Fig. 3.2-3.3, Eq. 3.6).

* **Plain** (Mnih et al. 2015): ``Q(s, .) = W h(s) + b``, one output per action.
* **Dueling** (Wang et al. 2015): two streams on the shared body, a state value V(s) and advantages
  A(s, a), recombined with the advantages centred on their mean so that V and A are identifiable:

      Q(s, a) = V(s) + A(s, a) - mean_a' A(s, a')                  (Wang et al., Eq. 9)

* **Noisy** (Fortunato et al. 2017): the head's linear layers get learnable noise (Eq. 3.6),

      y = (mu_b + sigma_b * eps_b) + (mu_W + sigma_W * eps_W) x

  with factorised Gaussian noise eps_W = f(eps_out) f(eps_in)^T, f(x) = sign(x) sqrt(|x|). The noise
  is drawn again only when ``reset_noise()`` is called; in ``eval()`` mode the layer uses the means
  alone and is deterministic (that is the greedy policy we evaluate).

Only the head is noisy here (the body is :func:`irl_course.deep.nets.mlp`); Rainbow makes every layer
noisy, which matters more for pixels than for the small control tasks of this chapter.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import torch
from torch import nn

from irl_course.deep.nets import architecture, mlp


class NoisyLinear(nn.Module):
    """A linear layer with factorised Gaussian parameter noise (Eq. 3.6; Fortunato et al., section 3.2)."""

    def __init__(self, in_features: int, out_features: int, sigma0: float = 0.5):
        super().__init__()
        self.in_features, self.out_features = in_features, out_features
        bound = 1.0 / math.sqrt(in_features)
        self.weight_mu = nn.Parameter(torch.empty(out_features, in_features).uniform_(-bound, bound))
        self.weight_sigma = nn.Parameter(torch.full((out_features, in_features), sigma0 * bound))
        self.bias_mu = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))
        self.bias_sigma = nn.Parameter(torch.full((out_features,), sigma0 * bound))
        self.register_buffer("weight_epsilon", torch.zeros(out_features, in_features))
        self.register_buffer("bias_epsilon", torch.zeros(out_features))
        self.reset_noise()

    @staticmethod
    def _f(x: torch.Tensor) -> torch.Tensor:
        return x.sign() * x.abs().sqrt()

    @torch.no_grad()
    def reset_noise(self) -> None:
        """Draw new factorised noise: p + q Gaussian numbers instead of p * q."""
        eps_in = self._f(torch.randn(self.in_features, device=self.weight_mu.device))
        eps_out = self._f(torch.randn(self.out_features, device=self.weight_mu.device))
        self.weight_epsilon.copy_(torch.outer(eps_out, eps_in))
        self.bias_epsilon.copy_(eps_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training:                                                   # Eq. 3.6
            weight = self.weight_mu + self.weight_sigma * self.weight_epsilon
            bias = self.bias_mu + self.bias_sigma * self.bias_epsilon
        else:                                                               # evaluation: the mean layer
            weight, bias = self.weight_mu, self.bias_mu
        return nn.functional.linear(x, weight, bias)

    def extra_repr(self) -> str:
        return f"in_features={self.in_features}, out_features={self.out_features}"


class QNetwork(nn.Module):
    """``Q(s, .)``: an MLP body, then a plain or dueling head, each layer optionally noisy.

    >>> q = QNetwork(4, 2, hidden=(64, 64), dueling=True)
    >>> q(torch.zeros(3, 4)).shape
    torch.Size([3, 2])
    """

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int] = (256, 256), *, dueling: bool = False,
                 noisy: bool = False, activation: str = "relu", sigma0: float = 0.5):
        super().__init__()
        if len(hidden) < 1:
            raise ValueError("hidden must name at least one layer size")
        self.dueling, self.noisy = dueling, noisy
        self.architecture = architecture(obs_dim=obs_dim, n_actions=n_actions, hidden=hidden, dueling=dueling,
                                         noisy=noisy, activation=activation, sigma0=sigma0)
        width = hidden[-1]
        # Body: obs -> hidden[0] -> ... -> hidden[-1], with the activation after every layer.
        self.body = mlp(obs_dim, width, hidden[:-1], activation=activation, output_activation=activation)

        def head(out: int) -> nn.Module:
            return NoisyLinear(width, out, sigma0) if noisy else nn.Linear(width, out)

        if dueling:
            self.value = head(1)              # V(s)
            self.advantage = head(n_actions)  # A(s, a)
        else:
            self.q = head(n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        h = self.body(obs)
        if not self.dueling:
            return self.q(h)
        a = self.advantage(h)
        return self.value(h) + a - a.mean(dim=-1, keepdim=True)  # Wang et al., Eq. 9

    def reset_noise(self) -> None:
        """Draw new noise in every noisy layer (no-op for a network without any)."""
        for m in self.modules():
            if isinstance(m, NoisyLinear):
                m.reset_noise()


def double_dqn_next_values(online_next_q: torch.Tensor, target_next_q: torch.Tensor) -> torch.Tensor:
    """max-value of the next state under Double DQN (Eq. 3.4): the online network picks the action,
    the target network values it. Plain DQN (Eq. 3.3) is ``target_next_q.max(1)``."""
    best = online_next_q.argmax(dim=1, keepdim=True)
    return target_next_q.gather(1, best).squeeze(1)


def td_targets(rewards: torch.Tensor, terminated: torch.Tensor, discounts: torch.Tensor,
               next_values: torch.Tensor) -> torch.Tensor:
    """``r + gamma^n * (1 - terminated) * V(s')`` (Eq. 3.2 / 3.5): no bootstrap after a terminal state.

    A truncated transition is not terminated, so it bootstraps (its next state still has a value)."""
    return rewards + discounts * (~terminated).to(rewards.dtype) * next_values


class GreedyPolicy:
    """``policy(obs) -> int``: the greedy action of a Q-network, with no autograd and no re-allocation."""

    def __init__(self, q_network: nn.Module, obs_dim: int, device: torch.device):
        self.q, self.device = q_network, device
        self._obs = torch.zeros(1, obs_dim, device=device)   # reused for every single observation

    @torch.no_grad()
    def __call__(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim == 2:                                     # a batch of observations -> array of actions
            return self.q(torch.from_numpy(obs).to(self.device)).argmax(1).cpu().numpy()
        self._obs[0].copy_(torch.from_numpy(obs))
        return int(self.q(self._obs).argmax())

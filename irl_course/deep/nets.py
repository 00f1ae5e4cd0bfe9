"""Small network builders shared by the deep chapters.

Networks are plain ``torch.nn.Module`` objects built from ``nn.Sequential`` so that printing one shows
exactly what it is. Algorithms take the sizes as arguments (``hidden=(64, 64)``) and build their own
heads on top of :func:`mlp`; each chapter keeps its heads (Q-values, dueling, policy distributions)
in its own module.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from torch import nn

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "gelu": nn.GELU}


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int] = (64, 64), *, activation: str = "relu",
        output_activation: str | None = None) -> nn.Sequential:
    """A multilayer perceptron ``in_dim -> *hidden -> out_dim`` with ``activation`` between layers.

    >>> mlp(4, 2, (64, 64))
    Sequential(
      (0): Linear(in_features=4, out_features=64, bias=True)
      (1): ReLU()
      (2): Linear(in_features=64, out_features=64, bias=True)
      (3): ReLU()
      (4): Linear(in_features=64, out_features=2, bias=True)
    )
    """
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; choose from {sorted(ACTIVATIONS)}")
    if in_dim < 1 or out_dim < 1 or any(h < 1 for h in hidden):
        raise ValueError(f"layer sizes must be positive, got in={in_dim}, hidden={tuple(hidden)}, out={out_dim}")
    sizes = [in_dim, *hidden, out_dim]
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(ACTIVATIONS[activation]())
    if output_activation is not None:
        layers.append(ACTIVATIONS[output_activation]())
    return nn.Sequential(*layers)


def architecture(**args) -> dict:
    """A network's constructor arguments as plain JSON values (tuples and arrays become lists), kept on the
    network as ``net.architecture`` so that :func:`irl_course.deep.load_policy` can build it again."""
    def plain(v):
        if isinstance(v, (np.ndarray, np.generic, torch.Tensor)):
            return np.asarray(v.cpu() if isinstance(v, torch.Tensor) else v).tolist()
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    return {k: plain(v) for k, v in args.items()}


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) * target + tau * source, parameter by parameter (tau = 1: a hard copy)."""
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1], got {tau}")
    # one foreach call for all parameters: each t.lerp_(s, tau) as in a loop, without a kernel call per tensor
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)
    target_buffers, source_buffers = list(target.buffers()), list(source.buffers())
    if target_buffers:
        torch._foreach_copy_(target_buffers, source_buffers)


def make_adam(params, lr: float, *, eps: float = 1e-8) -> torch.optim.Adam:
    """Adam with torch's fused kernel: one pass over all parameters, ~2.5-4x faster on a CPU than the default
    (foreach) implementation for the course's small networks (``python -m benchmarks ac adam``,
    ``benchmarks/bench_dqn.py``). Torch builds without a fused kernel fall back to the default.

    The one Adam of the course: DQN, DDPG, TD3 and SAC use eps = 1e-8 (torch's default); the policy-gradient
    trainers pass eps = 1e-5, as in the PPO reference code.
    """
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, eps=eps, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr, eps=eps)


def gradient_step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    """One optimiser step on ``loss``: clear the old gradients, backpropagate, update."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()

"""Seeding: one call for the global generators, explicit generators everywhere else.

``seed_everything(seed)`` seeds Python's ``random``, NumPy's legacy global generator and torch (if it
is installed). The course's own code does not rely on Python's or NumPy's globals: every entry point
takes a ``seed`` and builds its own ``numpy.random.Generator``. The deep entry points also call
``torch.manual_seed(seed)``, which resets torch's global generator as a side effect. Gymnasium environments are seeded through
their API, once, at the first reset::

    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)        # seeds the env's own generator; later resets: reset()
    env.action_space.seed(seed)             # sampling random actions is a separate generator
    env.observation_space.seed(seed)

Same seed, same numbers on the same machine (torch on a GPU may still differ run to run unless
deterministic algorithms are switched on, which ``seed_everything(..., deterministic_torch=True)`` does).
"""

from __future__ import annotations

import os
import random

import numpy as np


def seed_everything(seed: int, *, deterministic_torch: bool = False) -> np.random.Generator:
    """Seed ``random``, ``numpy.random`` and torch; return a fresh ``numpy.random.Generator``.

    Parameters
    ----------
    seed:
        A non-negative integer.
    deterministic_torch:
        Also ask torch for deterministic kernels (slower on a GPU; no effect on results on a CPU).
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)
    os.environ["PYTHONHASHSEED"] = str(seed)  # affects subprocesses only, e.g. notebook kernels
    try:
        import torch
    except ImportError:  # torch is a dependency, but chapter 01 does not need it
        pass
    else:
        torch.manual_seed(seed)
        if deterministic_torch:  # False leaves torch's own setting alone
            # cuBLAS needs this set before its first matmul to offer deterministic kernels.
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
            torch.backends.cudnn.benchmark = False
            torch.use_deterministic_algorithms(True)
    return np.random.default_rng(seed)

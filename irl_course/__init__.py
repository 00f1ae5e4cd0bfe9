"""irl_course: from Markov decision processes to robot learning by inverse reinforcement learning.

A textbook-style course in three parts: this library (``tabular``, ``deep``, ``irl``, ``robot``),
the chapter notebooks in ``notebooks/`` and the exercise notebooks in ``exercises/``. Start with
``notebooks/00_start_here.ipynb`` or run ``python -m irl_course demo``.
"""

from irl_course.robot.envs.registration import register_envs
from irl_course.utils import (
    QUICK_ENV_VAR,
    budget,
    evaluate_policy,
    make_env,
    progress,
    quick_mode,
    resolve_device,
    rollout,
    seed_everything,
)

register_envs()  # importing the package registers its environments under the irl_course/ namespace

__version__ = "0.1.0"

__all__ = [
    "QUICK_ENV_VAR",
    "budget",
    "evaluate_policy",
    "make_env",
    "progress",
    "register_envs",
    "quick_mode",
    "resolve_device",
    "rollout",
    "seed_everything",
]

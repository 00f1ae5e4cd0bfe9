"""The robotics parts (chapters 08-11): the RLC scoring tool, SE(3) and hand-eye calibration, and the
Gymnasium environments of the meat-hook task.

Chapter 08: :mod:`irl_course.robot.rlc`, the Reinforcement Learning Complexity score (thesis chapter 4)."""

from irl_course.robot.rlc import (
    RLCError,
    UseCase,
    is_achievable,
    load_use_cases,
    rank,
    rlc_score,
    score_distribution,
    thesis_use_cases,
    weight_sensitivity,
    weight_sweep,
)

__all__ = [
    "RLCError",
    "UseCase",
    "is_achievable",
    "load_use_cases",
    "rank",
    "rlc_score",
    "score_distribution",
    "thesis_use_cases",
    "weight_sensitivity",
    "weight_sweep",
]

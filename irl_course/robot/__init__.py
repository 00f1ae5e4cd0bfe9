"""The robotics parts (chapters 08-11): the RLC scoring tool, SE(3) and hand-eye calibration, and the
Gymnasium environments of the meat-hook task.

Chapter 08: :mod:`irl_course.robot.rlc`, the Reinforcement Learning Complexity score (thesis chapter 4).
Chapter 09: :mod:`irl_course.robot.se3` (rigid transforms), :mod:`irl_course.robot.calibration` (hand-eye
calibration, AX = XB) and :mod:`irl_course.robot.vive` (a simulated VIVE tracker, synthetic expert data, logs)."""

from irl_course.robot import se3
from irl_course.robot.calibration import (
    Calibration,
    CalibrationError,
    calibrate,
    park_martin,
    to_base,
    tsai_lenz,
    world_to_base,
)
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
    "Calibration",
    "CalibrationError",
    "calibrate",
    "park_martin",
    "se3",
    "to_base",
    "tsai_lenz",
    "world_to_base",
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

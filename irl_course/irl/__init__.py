"""Inverse reinforcement learning and imitation (chapters 06-07).

Chapter 06 (linear IRL on finite MDPs): expert data (:mod:`~irl_course.irl.demonstrations`), features
(:mod:`~irl_course.irl.features`), LP IRL (:mod:`~irl_course.irl.lp_irl`), apprenticeship learning
(:mod:`~irl_course.irl.apprenticeship`), maximum-entropy IRL (:mod:`~irl_course.irl.maxent`) and a wrapper
that puts a learned linear reward into any Gymnasium env (:mod:`~irl_course.irl.reward_wrapper`).
Chapter 07 (imitation): behaviour cloning (:mod:`~irl_course.irl.bc`), GAIL (:mod:`~irl_course.irl.gail`), the
fixed-horizon wrapper (:mod:`~irl_course.irl.wrappers`) and the shipped expert data (:mod:`~irl_course.irl.experts`).
"""

from irl_course.irl.apprenticeship import apprenticeship, mixture_weights, projection_step
from irl_course.irl.bc import BCResult, behaviour_cloning
from irl_course.irl.demonstrations import Trajectories, collect
from irl_course.irl.experts import load_expert
from irl_course.irl.features import (exact_feature_expectations, feature_expectations, gaussian_rbf,
                                     linear_reward_mdp, occupancy, one_hot)
from irl_course.irl.gail import GAILResult, gail
from irl_course.irl.gridworlds import macro_cell_features, windy_gridworld
from irl_course.irl.lp_irl import (LPError, lp_irl_finite, lp_irl_sampled, optimal_actions, sampling_evaluator,
                                   value_iteration_solver)
from irl_course.irl.maxent import expected_visitation, maxent_irl, soft_bellman_backup, soft_value_iteration
from irl_course.irl.reward_wrapper import LinearRewardWrapper
from irl_course.irl.wrappers import FixedHorizon

__all__ = [
    "BCResult",
    "FixedHorizon",
    "GAILResult",
    "behaviour_cloning",
    "gail",
    "load_expert",
    "LPError",
    "LinearRewardWrapper",
    "Trajectories",
    "apprenticeship",
    "collect",
    "exact_feature_expectations",
    "expected_visitation",
    "feature_expectations",
    "gaussian_rbf",
    "linear_reward_mdp",
    "lp_irl_finite",
    "lp_irl_sampled",
    "macro_cell_features",
    "maxent_irl",
    "mixture_weights",
    "occupancy",
    "one_hot",
    "optimal_actions",
    "projection_step",
    "sampling_evaluator",
    "soft_bellman_backup",
    "soft_value_iteration",
    "value_iteration_solver",
    "windy_gridworld",
]

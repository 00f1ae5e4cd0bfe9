"""Inverse reinforcement learning and imitation (chapters 06-07).

Chapter 06 (linear IRL on finite MDPs): expert data (:mod:`~irl_course.irl.demonstrations`), features
(:mod:`~irl_course.irl.features`), LP IRL (:mod:`~irl_course.irl.lp_irl`), apprenticeship learning
(:mod:`~irl_course.irl.apprenticeship`), maximum-entropy IRL (:mod:`~irl_course.irl.maxent`) and a wrapper
that puts a learned linear reward into any Gymnasium env (:mod:`~irl_course.irl.reward_wrapper`); the thesis's
continuous experiments with SAC or DQN in the loop (:mod:`~irl_course.irl.continuous_irl`).
Chapter 07 (imitation): behaviour cloning (:mod:`~irl_course.irl.bc`), GAIL (:mod:`~irl_course.irl.gail`), the
fixed-horizon and discretised-action wrappers (:mod:`~irl_course.irl.wrappers`) and the shipped expert data
(:mod:`~irl_course.irl.experts`).
"""

from irl_course.irl.apprenticeship import apprenticeship, mixture_weights, projection_step
from irl_course.irl.bc import BCResult, behaviour_cloning, first_episodes

# (the function continuous_irl is not re-exported, so that irl_course.irl.continuous_irl stays the module)
from irl_course.irl.continuous_irl import (
                                           PENDULUM_TRUE_WEIGHTS,
                                           ContinuousIRLResult,
                                           dqn_solver,
                                           energy_pumping_policy,
                                           mountaincar_features,
                                           mountaincar_irl,
                                           pendulum_brake_policy,
                                           pendulum_features,
                                           pendulum_irl,
                                           pendulum_spin_policy,
                                           sac_solver,
)
from irl_course.irl.demonstrations import Trajectories, collect
from irl_course.irl.experts import load_expert
from irl_course.irl.features import (
                                           exact_feature_expectations,
                                           feature_expectations,
                                           gaussian_rbf,
                                           linear_reward_mdp,
                                           occupancy,
                                           one_hot,
                                           state_action_feature_expectations,
)
from irl_course.irl.gail import HYPERPARAMETERS as GAIL_HYPERPARAMETERS
from irl_course.irl.gail import GAILResult, gail
from irl_course.irl.gridworlds import macro_cell_features, windy_gridworld
from irl_course.irl.lp_irl import (
                                           LPError,
                                           lp_irl_finite,
                                           lp_irl_sampled,
                                           optimal_actions,
                                           sampling_evaluator,
                                           value_iteration_solver,
)
from irl_course.irl.maxent import expected_visitation, maxent_irl, soft_bellman_backup, soft_value_iteration
from irl_course.irl.reward_wrapper import LinearRewardWrapper
from irl_course.irl.wrappers import DiscreteActions, FixedHorizon, discrete_actions, discretize_actions, fixed_horizon

__all__ = [
    "ContinuousIRLResult",
    "PENDULUM_TRUE_WEIGHTS",
    "dqn_solver",
    "energy_pumping_policy",
    "mountaincar_features",
    "mountaincar_irl",
    "pendulum_brake_policy",
    "pendulum_features",
    "pendulum_irl",
    "pendulum_spin_policy",
    "sac_solver",
    "state_action_feature_expectations",
    "BCResult",
    "DiscreteActions",
    "FixedHorizon",
    "GAIL_HYPERPARAMETERS",
    "discrete_actions",
    "discretize_actions",
    "first_episodes",
    "fixed_horizon",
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

"""Tabular reinforcement learning: explicit MDPs, dynamic programming (chapter 01) and, from
chapter 02 on, Monte Carlo, Sarsa and Q-learning."""

from irl_course.tabular.common import (
    TabularResult,
    epsilon_greedy,
    epsilon_greedy_probs,
    exponential_decay,
    linear_decay,
)
from irl_course.tabular.dp import (
    bellman_backup,
    greedy_policy,
    policy_evaluation,
    policy_iteration,
    policy_model,
    state_distributions,
    value_iteration,
)
from irl_course.tabular.expected_sarsa import expected_sarsa
from irl_course.tabular.mdp import FiniteMDP, discounted_return, gridworld, returns_to_go
from irl_course.tabular.monte_carlo import mc_prediction, monte_carlo_control
from irl_course.tabular.q_learning import q_learning
from irl_course.tabular.sarsa import sarsa

__all__ = [
    "FiniteMDP",
    "TabularResult",
    "epsilon_greedy",
    "epsilon_greedy_probs",
    "expected_sarsa",
    "exponential_decay",
    "linear_decay",
    "mc_prediction",
    "monte_carlo_control",
    "q_learning",
    "sarsa",
    "bellman_backup",
    "discounted_return",
    "greedy_policy",
    "gridworld",
    "policy_evaluation",
    "policy_iteration",
    "policy_model",
    "returns_to_go",
    "state_distributions",
    "value_iteration",
]

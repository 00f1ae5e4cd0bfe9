"""Tabular reinforcement learning: explicit MDPs, dynamic programming (chapter 01) and, from
chapter 02 on, Monte Carlo, Sarsa and Q-learning."""

from irl_course.tabular.dp import (
    bellman_backup,
    greedy_policy,
    policy_evaluation,
    policy_iteration,
    policy_model,
    state_distributions,
    value_iteration,
)
from irl_course.tabular.mdp import FiniteMDP, discounted_return, gridworld, returns_to_go

__all__ = [
    "FiniteMDP",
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

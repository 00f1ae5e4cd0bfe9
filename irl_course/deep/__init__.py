"""Deep reinforcement learning (chapters 03-05).

Chapter 03, value-based: :func:`~irl_course.deep.dqn.dqn` with its improvements (double, dueling, n-step,
prioritised replay, noisy nets), the replay buffers and the Q-networks.
"""

from irl_course.deep.buffers import Batch, ReplayBuffer
from irl_course.deep.dqn import DQNResult, dqn
from irl_course.deep.n_step import NStepCollector
from irl_course.deep.nets import mlp, polyak_update
from irl_course.deep.prioritized_replay import PrioritizedReplayBuffer, SumTree
from irl_course.deep.q_networks import NoisyLinear, QNetwork, double_dqn_next_values, td_targets

__all__ = [
    "Batch",
    "DQNResult",
    "NStepCollector",
    "NoisyLinear",
    "PrioritizedReplayBuffer",
    "QNetwork",
    "ReplayBuffer",
    "SumTree",
    "double_dqn_next_values",
    "dqn",
    "mlp",
    "polyak_update",
    "td_targets",
]

"""Deep reinforcement learning (chapters 03-05).

Chapter 03, value-based: :func:`~irl_course.deep.dqn.dqn` with its improvements (double, dueling, n-step,
prioritised replay, noisy nets), the replay buffers and the Q-networks.
Chapter 05, actor-critic for continuous control: :func:`~irl_course.deep.ddpg.ddpg`,
:func:`~irl_course.deep.sac.sac` (v1 and v2), :func:`~irl_course.deep.td3.td3`, their networks and noise, and
the plain helpers they share (:mod:`irl_course.deep.off_policy`).
Every trainer returns its ``result.history`` as one :class:`~irl_course.utils.history.TrainingHistory`, keeps
``result.best_policy`` when it evaluated, and writes its policy with ``result.save(path)``, which
:func:`~irl_course.deep.saving.load_policy` reads back (:mod:`irl_course.deep.saving`).
Chapter 04, policy gradients: :func:`~irl_course.deep.vpg.vpg`, :func:`~irl_course.deep.trpo.trpo`,
:func:`~irl_course.deep.ppo.ppo`, the policy heads, the rollout buffer with GAE and the normalisers.
"""

from irl_course.deep.actor_critic_nets import (
                                             DeterministicActor,
                                             EnsembleQ,
                                             QCritic,
                                             SquashedGaussianActor,
                                             ValueNet,
                                             squashed_log_prob,
)
from irl_course.deep.buffers import Batch, ReplayBuffer
from irl_course.deep.ddpg import ACResult, ActorPolicy, ddpg, ddpg_update
from irl_course.deep.distributions import CategoricalPolicy, GaussianPolicy, make_critic, make_policy
from irl_course.deep.dqn import DQNResult, dqn, dqn_loss
from irl_course.deep.n_step import NStepCollector
from irl_course.deep.nets import mlp, polyak_update
from irl_course.deep.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from irl_course.deep.normalization import ObsNormalizer, RewardScaler, RunningMeanStd
from irl_course.deep.off_policy import HELDOUT_SEED, BestSnapshot
from irl_course.deep.pg_common import PolicyGradientResult, make_vector_env
from irl_course.deep.ppo import ppo, ppo_clip_loss, ppo_update
from irl_course.deep.prioritized_replay import PrioritizedReplayBuffer, SumTree
from irl_course.deep.q_networks import NoisyLinear, QNetwork, double_dqn_next_values, td_targets
from irl_course.deep.rollout_buffer import RolloutBuffer, gae, reward_to_go
from irl_course.deep.sac import pretrained_pendulum_actor, sac, sac_actor_loss, sac_alpha_loss, sac_critic_loss
from irl_course.deep.saving import load_policy, save_policy
from irl_course.deep.td3 import td3, td3_update
from irl_course.deep.trpo import conjugate_gradient, fisher_vector_product, trpo, trpo_step, trpo_update
from irl_course.deep.vpg import vpg
from irl_course.utils.history import TrainingHistory  # every trainer's result.history

__all__ = [
    "ACResult",
    "TrainingHistory",
    "ActorPolicy",
    "DeterministicActor",
    "EnsembleQ",
    "GaussianNoise",
    "OrnsteinUhlenbeckNoise",
    "QCritic",
    "SquashedGaussianActor",
    "ValueNet",
    "BestSnapshot",
    "HELDOUT_SEED",
    "ddpg",
    "ddpg_update",
    "load_policy",
    "save_policy",
    "sac_actor_loss",
    "sac_alpha_loss",
    "sac_critic_loss",
    "td3_update",
    "pretrained_pendulum_actor",
    "sac",
    "squashed_log_prob",
    "td3",
    "CategoricalPolicy",
    "GaussianPolicy",
    "ObsNormalizer",
    "PolicyGradientResult",
    "RewardScaler",
    "RolloutBuffer",
    "RunningMeanStd",
    "conjugate_gradient",
    "fisher_vector_product",
    "gae",
    "make_critic",
    "make_policy",
    "make_vector_env",
    "ppo",
    "ppo_clip_loss",
    "ppo_update",
    "reward_to_go",
    "trpo",
    "trpo_step",
    "trpo_update",
    "vpg",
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
    "dqn_loss",
    "mlp",
    "polyak_update",
    "td_targets",
]

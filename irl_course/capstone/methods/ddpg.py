"""``rl_ddpg``: DDPG (thesis Algorithm 3) on the meat-hook reward, as the thesis ran it, and as the IRL loop's
solver (thesis Algorithm 7).

The thesis's settings (§8.2): Ornstein-Uhlenbeck exploration noise, gamma = 0.99, actions in metres,
small networks (:data:`DDPG_NETWORKS`). These are kept as the labelled "as the thesis ran it" row; the
chapter's ablation changes them one at a time (noise, action scale, normalisation, budget, algorithm).
"""

from __future__ import annotations

import time
from typing import Callable

import gymnasium as gym
import numpy as np

from irl_course.capstone.protocol import (
    GAMMA,
    N_EVAL,
    evaluation_starts,
    measure_policy,
    rollout_policy,
    training_starts,
)
from irl_course.robot.envs.meat_hook_env import ScaledActions, TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import STEP_SIZE

DDPG_NETWORKS = {"thesis": ((16, 16, 16), (32, 32, 32)), "large": ((256, 256), (256, 256))}


def train_ddpg(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis", weights=None,
               env=None, init_from=None, progress: bool | None = False, **ddpg_kwargs):
    """DDPG (Algorithm 3) on the reward ``weights . phi`` (default: the hand-made one) in ``env`` (default: a
    new ``TCPMeatHookEnv``): the :class:`~irl_course.deep.off_policy.ACResult`. The thesis's settings (§8.2):
    OU exploration noise, gamma = 0.99; networks from :data:`DDPG_NETWORKS`; ``init_from`` (an earlier
    result) and ``ddpg_kwargs`` go to :func:`~irl_course.deep.ddpg.ddpg`."""
    from irl_course.deep.ddpg import ddpg

    if network not in DDPG_NETWORKS:
        raise ValueError(f"network must be one of {sorted(DDPG_NETWORKS)}, got {network!r}")
    actor_hidden, critic_hidden = DDPG_NETWORKS[network]
    env = TCPMeatHookEnv(viapoints=viapoints, weights=weights) if env is None else env
    settings = dict(actor_hidden=actor_hidden, critic_hidden=critic_hidden, gamma=GAMMA, noise="ou",
                    noise_sigma=0.5, eval_every=total_steps, eval_episodes=5)
    settings.update(ddpg_kwargs)
    return ddpg(env, total_steps=total_steps, seed=seed, init_from=init_from, progress=progress, **settings)


class FixedObservationScaling(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Observations ``(obs - mean) / std`` with a fixed mean and std (the expert's observations'): what an
    off-policy learner gets instead of running statistics, whose drift would change the meaning of the
    observations already in its replay buffer."""

    def __init__(self, env: gym.Env, mean, std):
        gym.utils.RecordConstructorArgs.__init__(self, mean=mean, std=std)
        gym.ObservationWrapper.__init__(self, env)
        self.mean = np.asarray(mean, dtype=np.float32)
        self.std = np.maximum(np.asarray(std, dtype=np.float32), 1e-3)
        low, high = self.observation(env.observation_space.low), self.observation(env.observation_space.high)
        self.observation_space = gym.spaces.Box(np.minimum(low, high), np.maximum(low, high), dtype=np.float32)

    def observation(self, observation):
        return ((np.asarray(observation, dtype=np.float32) - self.mean) / self.std).astype(np.float32)


def expert_observation_stats(viapoints=2) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of the meat-hook observations along the 10 demonstrations (the fixed normalisation)."""
    from irl_course.capstone.demonstrations import expert_paths
    from irl_course.robot.envs.meat_hook_env import demonstrations_to_trajectories

    obs = demonstrations_to_trajectories(expert_paths(), viapoints).observations.astype(float)
    return obs.mean(axis=0), obs.std(axis=0)


def learner_env(viapoints=2, weights=None, *, unit_actions: bool = False, normalize_obs: bool = False, env=None):
    """``TCPMeatHookEnv`` (or ``env``) with the learner's view: actions in [-1, 1] (:class:`ScaledActions`) and
    observations scaled by the expert's statistics (:class:`FixedObservationScaling`), each if asked."""
    env = TCPMeatHookEnv(viapoints=viapoints, weights=weights) if env is None else env
    if normalize_obs:
        env = FixedObservationScaling(env, *expert_observation_stats(viapoints))
    if unit_actions:
        env = ScaledActions(env)
    return env


def greedy_actor(result, *, unit_actions: bool = False, normalize_obs: bool = False, viapoints=2) -> Callable:
    """The deterministic actor of a DDPG result as an ``obs -> action`` function (float32 metres, on the CPU),
    applying the learner's observation scaling and action scale if it was trained with them."""
    import copy

    import torch

    actor = copy.deepcopy(result.actor).cpu().eval()     # a copy: the result's own actor may be trained further
    mean, std = expert_observation_stats(viapoints) if normalize_obs else (0.0, 1.0)
    std = np.maximum(std, 1e-3) if normalize_obs else std
    scale = STEP_SIZE if unit_actions else 1.0

    def policy(obs):
        x = (np.asarray(obs, dtype=np.float32) - np.float32(mean) if normalize_obs else np.asarray(obs, np.float32))
        x = (x / np.float32(std)) if normalize_obs else x
        with torch.no_grad():
            a = actor(torch.as_tensor(x, dtype=torch.float32)[None]).numpy()[0]
        return (np.float32(scale) * np.clip(a, -1, 1)).astype(np.float32) if unit_actions else a
    return policy


def train_ddpg_policy(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis",
                      weights=None, progress: bool | None = False, unit_actions: bool = False,
                      normalize_obs: bool = False, **ddpg_kwargs) -> tuple[Callable, float]:
    """:func:`train_ddpg` in ``TCPMeatHookEnv`` (with the learner's view of :func:`learner_env`): the greedy
    actor as an ``obs -> action`` function, and the training seconds (wall-clock, evaluations included)."""
    t0 = time.perf_counter()
    env = learner_env(viapoints, weights, unit_actions=unit_actions, normalize_obs=normalize_obs)
    res = train_ddpg(viapoints, seed, total_steps=total_steps, network=network, weights=weights, progress=progress,
                     env=env, **ddpg_kwargs)
    return (greedy_actor(res, unit_actions=unit_actions, normalize_obs=normalize_obs, viapoints=viapoints),
            time.perf_counter() - t0)


THESIS_NOISE = ("ou", 0.5)      # Ornstein-Uhlenbeck, sigma 0.5 of the half-width: stationary spread ~0.95 of it


def run_rl_ddpg(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis",
                n_eval: int = N_EVAL, weights=None, train_every: int = 1, noise: str = "ou", noise_sigma: float = 0.5,
                unit_actions: bool = False, normalize_obs: bool = False, progress: bool | None = False) -> dict:
    """DDPG (thesis §8.2, Algorithm 3) on the hand-made reward. ``network="thesis"``: actor 3 x 16 ReLU with a
    tanh output scaled to 0.02 m, critic 3 x 32 ReLU with a linear output; ``"large"``: 256 x 256 both.
    ``train_every=k``: one gradient step per k env steps (the thesis's, and the default, is k = 1).
    The ablation's changes, one at a time from the thesis's settings: ``noise`` / ``noise_sigma`` (Gaussian
    0.1 instead of OU 0.5), ``unit_actions`` (the actor acts in [-1, 1], played as 0.02 a m),
    ``normalize_obs`` (observations scaled by the expert's statistics), and the budget ``total_steps``
    (the thesis ran 1,000 episodes, 75,000 steps). A run off the thesis's settings is its own row (``variant``)."""
    kw = dict(train_every=train_every, noise=noise, noise_sigma=noise_sigma)
    policy, seconds = train_ddpg_policy(viapoints, seed, total_steps=total_steps, network=network, weights=weights,
                                        progress=progress, unit_actions=unit_actions, normalize_obs=normalize_obs, **kw)
    out = measure_policy(policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out.update(method="rl_ddpg", network=network, train_seconds=seconds, train_env_steps=int(total_steps))
    parts = []
    if (noise, noise_sigma) != THESIS_NOISE:
        parts.append(f"{noise} noise {noise_sigma:g}")
    if unit_actions:
        parts.append("unit actions")
    if normalize_obs:
        parts.append("normalised observations")
    if train_every != 1:
        parts.append(f"1 update per {train_every} steps")
    if int(total_steps) != 30_000:              # the grid's DDPG budget; another one is another row
        parts.append(f"{int(total_steps) // 1000}k steps" if total_steps % 1000 == 0 else f"{int(total_steps)} steps")
    if parts:
        out["variant"] = ", ".join(parts)
    return out


# -- DDPG as the IRL solver (thesis Algorithm 7) -----------------------------------------------------------
def ddpg_solver(viapoints=2, *, seed: int = 0, total_steps: int = 30_000, network: str = "thesis",
                progress: bool | None = False) -> Callable[[np.ndarray], Callable]:
    """``solver(w) -> policy`` for the IRL loops as the thesis ran them (Algorithm 7): a fresh DDPG agent
    trained on the reward w . phi for ``total_steps`` env steps; each call uses a new seed."""
    calls = [0]

    def solver(w):
        calls[0] += 1
        policy, _ = train_ddpg_policy(viapoints, seed + 7919 * calls[0], total_steps=total_steps, network=network,
                                      weights=np.asarray(w, dtype=float), progress=progress)
        return policy
    return solver


def policy_feature_expectations(policy: Callable, viapoints=2, starts=None, *, gamma: float = GAMMA) -> np.ndarray:
    """mu of an ``obs -> action`` policy: the mean over ``starts`` (default: :func:`training_starts`) of
    sum_t gamma^t phi(s_{t+1}) along its episode in ``TCPMeatHookEnv`` (Eq. 3.29 with one rollout per start:
    the env and the policy are deterministic), the convention :func:`plan_feature_expectations` uses."""
    env = TCPMeatHookEnv(viapoints=viapoints)
    starts = training_starts() if starts is None else np.asarray(starts, dtype=float)
    mus = []
    for start in starts:
        obs, _ = env.reset(options={"start": start})
        mu, t, done, trunc = 0.0, 0, False, False
        while not (done or trunc):
            obs, _, done, trunc, _ = env.step(np.asarray(policy(obs)).reshape(3))   # the policy's own dtype
            mu = mu + gamma**t * env.features(obs).astype(float)
            t += 1
        mus.append(mu)
    return np.mean(mus, axis=0)



def run_finetune(viapoints=2, seed: int = 0, *, pretrain_steps: int = 30_000, finetune_steps: int = 5_000,
                 network: str = "large", contact_penalty: float = 1.0, finetune_sigma: float = 0.2,
                 n_eval: int = N_EVAL, progress: bool | None = False) -> dict:
    """Thesis §7.4: DDPG pre-trained in the TCP simulation, then trained further on the PyBullet UR5.

    1. :func:`train_ddpg` on the hand-made reward in ``TCPMeatHookEnv`` for ``pretrain_steps`` (the
       ``rl_ddpg`` cell with the same seed and network);
    2. measured in the TCP simulation (the usual measures) and on the UR5 as it is (``before_*``);
    3. ``finetune_steps`` more DDPG steps in ``UR5MeatHookEnv`` from the pre-trained networks (``init_from``:
       weights carry over, the replay buffer and Adam's moments start afresh), with ``contact_penalty`` per
       step in contact added to the reward and a smaller OU noise (``finetune_sigma``), acting from the
       first step (no uniform-random warm-up, which would throw away what was learned);
    4. measured on the UR5 again (``ur5_*``), from the same 20 unseen starts.
    """
    from irl_course.capstone.protocol import evaluate_paths, ur5_rollout
    from irl_course.robot.envs.meat_hook_ur5 import UR5MeatHookEnv

    starts = evaluation_starts(seed, n_eval, viapoints)
    t0 = time.perf_counter()
    pre = train_ddpg(viapoints, seed, total_steps=pretrain_steps, network=network, progress=progress)
    t1 = time.perf_counter()
    paths, success = rollout_policy(greedy_actor(pre), starts, viapoints)
    out = evaluate_paths(paths, success)
    before = ur5_rollout(greedy_actor(pre), starts, viapoints)
    # No periodic evaluation while fine-tuning (eval_every=0): ddpg would deep-copy this env for it, and a copy
    # of a PyBullet env shares its physics client. The UR5 is measured below, by ur5_rollout.
    ur5 = UR5MeatHookEnv(viapoints=viapoints, contact_penalty=contact_penalty)
    t2 = time.perf_counter()
    try:
        tuned = train_ddpg(viapoints, seed + 1, total_steps=finetune_steps, env=ur5, init_from=pre,
                           noise_sigma=finetune_sigma, learning_starts=0, eval_every=0, progress=progress)
    finally:
        ur5.close()
    t3 = time.perf_counter()
    out.update(ur5_rollout(greedy_actor(tuned), starts, viapoints))
    out.update({f"before_{k}": v for k, v in before.items() if k != "ur5_episodes"})
    out.update(method="rl_ddpg", variant="fine-tuned on the UR5", network=network, stage="ur5_finetune",
               train_seconds=(t1 - t0) + (t3 - t2), train_env_steps=int(pretrain_steps + finetune_steps),
               pretrain_seconds=t1 - t0, finetune_seconds=t3 - t2, finetune_steps=int(finetune_steps),
               contact_penalty=float(contact_penalty))
    return out

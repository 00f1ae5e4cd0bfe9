"""Regenerate the shipped expert demonstrations of chapter 07 (``irl_course/data/expert_*.npz``).

* ``expert_cartpole.npz``: a PPO policy trained here on CartPole-v1 (RL-Zoo settings, 100k steps),
  rolled out deterministically for 25 episodes of (up to) 500 steps; retrained with more steps if it
  does not reach 475 on average.
* ``expert_pendulum.npz``: the shipped SAC actor (:func:`irl_course.deep.sac.pretrained_pendulum_actor`),
  deterministic, 25 episodes of 200 steps.

Observations are stored as float32 to keep each file well under 1 MB. Run:
``.venv/bin/python benchmarks/make_experts.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from irl_course.deep.ppo import ppo
from irl_course.deep.sac import pretrained_pendulum_actor
from irl_course.irl.demonstrations import Trajectories, collect

DATA = Path(__file__).resolve().parents[1] / "irl_course" / "data"


def compact(traj: Trajectories, action_dtype) -> Trajectories:
    return Trajectories(traj.observations.astype(np.float32), traj.actions.astype(action_dtype), traj.lengths,
                        traj.rewards.astype(np.float32), traj.terminated)


def cartpole(seed: int = 0) -> Trajectories:
    torch.set_num_threads(1)
    for steps in (100_000, 200_000):
        result = ppo("CartPole-v1", total_steps=steps, seed=seed, progress=False)
        traj = collect("CartPole-v1", result.policy, episodes=25, seed=10_000)
        mean = traj.lengths.mean()
        print(f"CartPole PPO expert ({steps} steps): mean return {mean:.1f}")
        if mean >= 475:
            break
    return compact(traj, np.int64)


def pendulum() -> Trajectories:
    actor = pretrained_pendulum_actor()

    @torch.no_grad()
    def policy(obs):
        a, _ = actor(torch.as_tensor(np.asarray(obs, dtype=np.float32)[None]), deterministic=True, with_log_prob=False)
        return a[0].numpy()

    traj = collect("Pendulum-v1", policy, episodes=25, seed=10_000)
    print(f"Pendulum SAC expert: mean return {traj.rewards.sum() / traj.n_episodes:.1f}")
    return compact(traj, np.float32)


if __name__ == "__main__":
    pendulum().save(DATA / "expert_pendulum.npz")
    cartpole().save(DATA / "expert_cartpole.npz")
    for name in ("expert_pendulum.npz", "expert_cartpole.npz"):
        print(name, (DATA / name).stat().st_size, "bytes")

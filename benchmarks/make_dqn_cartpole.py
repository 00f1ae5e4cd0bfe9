"""Regenerate the DQN CartPole-v1 Q-network that the tour (``python -m irl_course demo``, chapter 03) evaluates.

    python benchmarks/make_dqn_cartpole.py            # ~1 CPU-minute, one thread

Trains ``dqn`` with ``QUICK_CARTPOLE`` (64x64, double DQN, Polyak target, one gradient step per env step) for
12,000 env steps at seed 0, the run the tour used to repeat live, and writes its final online network to
``irl_course/data/dqn_cartpole_q.npz`` (the state dict plus obs_dim, n_actions, hidden, total_steps, seed and the
held-out returns below; no pickle; about 20 kB). Loaded by :func:`irl_course.deep.dqn.pretrained_cartpole_q`.

It prints the greedy return over 20 held-out episodes (reset seeds 1_000_000 + i, which no training
evaluation uses) and refuses to write a network that does not solve CartPole there (mean >= 475).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from irl_course.deep.actor_critic_nets import save_state_npz  # noqa: E402
from irl_course.deep.dqn import QUICK_CARTPOLE, dqn  # noqa: E402
from irl_course.utils.envs import evaluate_policy  # noqa: E402

SEED, STEPS = 0, 12_000
OUT = ROOT / "irl_course" / "data" / "dqn_cartpole_q.npz"


def main() -> int:
    torch.set_num_threads(1)
    result = dqn("CartPole-v1", total_steps=STEPS, seed=SEED, progress=False, device="cpu", **QUICK_CARTPOLE)
    heldout = evaluate_policy(result.policy, "CartPole-v1", 20, return_episode_returns=True)
    print(f"DQN (QUICK_CARTPOLE) {STEPS} steps, seed {SEED}: greedy return over 20 held-out episodes "
          f"{heldout.mean():.1f} +- {heldout.std():.1f} ({result.train_seconds:.0f} s of training)")
    if heldout.mean() < 475:
        print("not solved on the held-out episodes: nothing written")
        return 1
    save_state_npz(result.q_network, OUT, obs_dim=4, n_actions=2, hidden=np.array(QUICK_CARTPOLE["hidden"]),
                   total_steps=STEPS, seed=SEED, heldout_returns=heldout)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1000:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

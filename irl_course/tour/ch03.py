"""Chapter 03 in the tour: a short DQN run on CartPole-v1."""

from __future__ import annotations

import numpy as np

from irl_course.deep.dqn import QUICK_CARTPOLE, dqn


def demo_step(seed: int = 0, steps: int = 12_000) -> np.ndarray:
    """A short DQN run (``QUICK_CARTPOLE``) on CartPole-v1: print the greedy return, save the learning curve,
    return the 10 returns."""
    from irl_course.utils import plotting
    from irl_course.utils.envs import evaluate_policy

    result = dqn("CartPole-v1", total_steps=steps, seed=seed, progress=False, device="cpu", torch_threads=1,
                 **QUICK_CARTPOLE)
    greedy = evaluate_policy(result.policy, "CartPole-v1", 10, 1000, return_episode_returns=True)
    print(f"DQN (double, Polyak target) on CartPole-v1: {steps} env steps in {result.train_seconds:.1f} s "
          f"({result.steps_per_second:.0f} steps/s)")
    print(f"greedy return over 10 episodes: {greedy.mean():.1f} +- {greedy.std():.1f} (random play: about 22, max 500)")

    import matplotlib.pyplot as plt

    plotting.use_style()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    h = result.history
    ax.plot(h.episode_steps, h.episode_returns, ".", alpha=0.5, label="training episode")
    ax.axhline(greedy.mean(), color="C1", label="greedy evaluation (final)")
    ax.set(xlabel="environment step (-)", ylabel="episode return (-)", title="DQN on CartPole-v1")
    ax.legend()
    plotting.save_figure(fig, "ch03_dqn_cartpole")
    plt.close(fig)
    return greedy

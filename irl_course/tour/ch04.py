"""Chapter 04 in the tour: PPO on CartPole-v1."""

from __future__ import annotations

import numpy as np
import torch

from irl_course.deep.ppo import ppo


def demo_step(seed: int, steps: int = 25_000, anneal: bool = True) -> None:
    """Chapter 04 in the tour: PPO (RL-Zoo settings) on CartPole-v1 for ``steps`` env steps (seconds on a CPU).

    With ``anneal`` the learning rate and clip range fall linearly to 0 over ``steps``, so the final
    evaluation is the one to judge; single evaluations along the way can peak and collapse again. Without
    it they keep their starting values, as they nearly do over the first steps of a much longer annealed run.
    """
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting
    from irl_course.utils.envs import evaluate_policy

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny networks: one thread is fastest
    try:
        result = ppo("CartPole-v1", total_steps=steps, seed=seed, eval_every=4096, lr_anneal=anneal,
                     clip_anneal=anneal, progress=False)
    finally:
        torch.set_num_threads(threads)
    h = result.history
    random_return = evaluate_policy(None, "CartPole-v1", 10, seed)[0]
    best = int(np.argmax(h["eval_mean"]))
    print(f"  PPO on CartPole-v1: final deterministic 10-episode evaluation {h['eval_mean'][-1]:.1f} after "
          f"{h['eval_steps'][-1]} env steps; best {h['eval_mean'][best]:.1f} at step {h['eval_steps'][best]} "
          f"(random policy: {random_return:.1f}; solved: >= 475); "
          f"{result.env_steps / result.train_seconds:,.0f} env steps/s")

    plotting.use_style()
    fig, ax = plt.subplots()
    ax.plot(h["episode_steps"], h["episode_returns"], ".", alpha=0.3, label="training episodes (stochastic)")
    ax.plot(h["eval_steps"], h["eval_mean"], "o-", label="evaluation (deterministic, mean of 10)")
    ax.axhline(475, color="k", ls=":", lw=1, label="solved (475)")
    ax.set_xlabel("environment steps (-)")
    ax.set_ylabel("episode return (-)")
    ax.set_title(f"PPO on CartPole-v1 (RL-Zoo settings{'' if anneal else ', constant rate'}, seed {seed})")
    ax.legend()
    path = plotting.save_figure(fig, "ch04_ppo_cartpole")
    plt.close(fig)
    print(f"  figure: {path}")

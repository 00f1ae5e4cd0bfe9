"""Chapter 05 in the tour: a short SAC run on Pendulum-v1."""

from __future__ import annotations

import torch

from irl_course.deep.sac import sac


def demo_step(seed: int = 0, steps: int = 2_500) -> None:
    """A short SAC run on Pendulum-v1 (chapter 05), small networks and batches: print its deterministic return
    after 500 steps and at the end (evaluated every 500); save the curve."""
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting

    threads = torch.get_num_threads()
    torch.set_num_threads(1)    # tiny networks: one thread is fastest (restored, so callers keep theirs)
    try:
        result = sac("Pendulum-v1", total_steps=steps, seed=seed, hidden=(64, 64), lr=3e-3, batch_size=64,
                     eval_every=500, eval_episodes=5, progress=False)
    finally:
        torch.set_num_threads(threads)
    h = result.history
    print(f"SAC (v2) on Pendulum-v1: {steps} env steps in {result.train_seconds:.1f} s "
          f"({result.steps_per_second:.0f} steps/s, 64x64, batch 64, 1 gradient step per env step)")
    print(f"deterministic return over 5 episodes: {h.eval_mean[0]:.0f} after 500 steps, "
          f"{h.eval_mean[-1]:.0f} +- {h.eval_std[-1]:.0f} after {steps} (random policy about -1200; solved >= -200)")
    # the temperature is learned too (v2): it falls as the policy's entropy approaches the target
    print(f"temperature alpha: {h['alpha'][0]:.2f} at step {h['log_steps'][0]}, {h['alpha'][-1]:.2f} at step "
          f"{h['log_steps'][-1]}")
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(h.episode_steps, h.episode_returns, ".", alpha=0.6, label="training episode")
    ax.errorbar(h.eval_steps, h.eval_mean, h.eval_std, marker="o", label="deterministic evaluation")
    ax.set(xlabel="environment step (-)", ylabel="episode return (-)", title="SAC on Pendulum-v1")
    ax.legend()
    plotting.save_figure(fig, "ch05_sac_pendulum")
    plt.close(fig)

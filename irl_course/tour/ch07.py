"""Chapter 07 in the tour: behaviour cloning from the shipped CartPole expert (``demo_step``), and GAIL
against its untrained-discriminator control (``gail_step``, longer: the tour reads shipped runs instead)."""

from __future__ import annotations

import torch

from irl_course.irl.bc import behaviour_cloning, first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import gail


def demo_step(seed: int) -> None:
    """BC from the shipped CartPole expert: print the expert's and the clone's returns, save a figure."""
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting
    from irl_course.utils.envs import evaluate_policy

    expert = load_expert("cartpole")
    expert_return = float(expert.rewards.sum() / expert.n_episodes)
    returns = {}
    for n in (1, 10):
        subset = first_episodes(expert, n)
        result = behaviour_cloning(subset, "CartPole-v1", epochs=30, seed=seed, progress=False)
        returns[n], _ = evaluate_policy(result.policy, "CartPole-v1", 10, seed + 1000)
    print(f"BC on CartPole-v1: expert return {expert_return:.1f}, "
          + ", ".join(f"BC({n} traj) return {r:.1f}" for n, r in returns.items()))
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.bar(["expert"] + [f"BC, {n} traj." for n in returns], [expert_return, *returns.values()])
    ax.set(ylabel="episode return (-)", title="Behaviour cloning on CartPole-v1")
    plotting.save_figure(fig, "ch07_bc_cartpole")
    plt.close(fig)


def gail_step(seed: int) -> None:
    """Chapter 07 in the tour: GAIL against the untrained-discriminator control, both on CartPole-v1 under a
    fixed 500-step horizon (30k env steps each, a few seconds), judged by the greedy policy; saves a figure."""
    import matplotlib.pyplot as plt

    from irl_course.irl.wrappers import fixed_horizon
    from irl_course.utils import plotting

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        demos = first_episodes(load_expert("cartpole"), 10)
        runs = {label: gail(fixed_horizon("CartPole-v1", 500), demos, total_steps=30_720, seed=seed,
                            train_discriminator=train, eval_env="CartPole-v1", eval_every=5_120, eval_episodes=5,
                            progress=False)
                for label, train in (("GAIL", True), ("untrained D", False))}
    finally:
        torch.set_num_threads(threads)
    g, c = (runs[k].history["eval_mean"][-1] for k in ("GAIL", "untrained D"))
    print(f"  GAIL on CartPole-v1 (fixed 500-step horizon, {runs['GAIL'].env_steps} env steps, 10 expert "
          f"trajectories): greedy return {g:.1f}; untrained-discriminator control {c:.1f} (expert 500)")
    plotting.use_style()
    fig, ax = plt.subplots()
    for label, run in runs.items():
        ax.plot(run.history["eval_steps"], run.history["eval_mean"], "o-", label=label)
    ax.set(xlabel="environment steps (-)", ylabel="greedy episode return (-)",
           title=f"GAIL vs. an untrained discriminator, CartPole-v1 fixed horizon (seed {seed})")
    ax.legend()
    path = plotting.save_figure(fig, "ch07_gail_cartpole")
    plt.close(fig)
    print(f"  figure: {path}")

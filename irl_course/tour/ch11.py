"""Chapter 11 in the tour: the capstone's meat-hook task, the ProMP and the shipped grid."""

from __future__ import annotations

import time

from irl_course.capstone.grid import load_results
from irl_course.capstone.protocol import human_reference


def demo_step(seed: int = 0) -> None:
    """The tour's chapter 11: the hand-made reward solved by the planner from 5 unseen starts, the ProMP
    on the same starts, the shipped grid's learner (PPO) and LP IRL rows, and a 3-D figure of the paths against
    the demos."""
    import matplotlib.pyplot as plt

    from irl_course.capstone.demonstrations import expert_paths
    from irl_course.capstone.planner import plan_paths
    from irl_course.capstone.protocol import evaluate_paths, evaluation_starts, rollout_policy
    from irl_course.robot.envs.meat_hook_task import MeatHookTask, baseline_weights
    from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp
    from irl_course.utils import plotting

    demos, human = expert_paths(), human_reference()
    starts = evaluation_starts(seed, 5)
    task = MeatHookTask(2)
    t0 = time.perf_counter()
    plan = plan_paths(task, starts, baseline_weights(2), seed=seed)
    planned = [plan.path(i) for i in range(len(starts))]
    m = evaluate_paths(planned, plan.success)
    print(f"  optimal agent under -(d_g + d_v1 + d_v2), N = 2, 5 unseen starts ({time.perf_counter() - t0:.1f} s): "
          f"success {m['success_rate']:.0%}, Fréchet to the nearest demo {100 * m['frechet']:.1f} cm "
          f"(two demos: {100 * human['human_spread_frechet']:.1f} cm)")
    promp_paths, ok = rollout_policy(ProMPPolicy(fit_promp(demos), task.goal), starts)
    m = evaluate_paths(promp_paths, ok)
    print(f"  ProMP on the same starts: success {m['success_rate']:.0%}, Fréchet {100 * m['frechet']:.1f} cm")
    try:
        summary = load_results()["summary"]
        for r in summary:      # a learner's result: PPO configured as an RL engineer would, on the same reward
            if r["method"] == "rl_ppo" and r["stage"] == "tcp":
                print(f"  shipped grid, PPO learning the hand-made reward, N = {r['viapoints']} ({r['seeds']} seeds): "
                      f"success {100 * r['success_rate'][0]:.0f} %, Fréchet {100 * r['frechet'][0]:.1f} cm")
        rows = [r for r in summary if r["method"] == "lp_irl" and r["mu_source"] == "demos"]
        for r in rows:
            # the setting names the solver when it is not the planner: "DDPG thesis in the loop" (lp_irl_run)
            # means DDPG with the thesis's networks; "nearest iterate" is a planner run with another pick
            setting = r["setting"]
            if setting.startswith("DDPG ") and setting.endswith(" in the loop"):
                how = f"LP IRL with DDPG in the loop ({setting[len('DDPG '):-len(' in the loop')]} networks)"
            elif setting.endswith(" in the loop"):
                how = f"LP IRL with {setting[:-len(' in the loop')]} in the loop"
            else:
                how = "LP IRL with the planner in the loop" + (f", {setting}" if setting else "")
            seeds = f"{r['seeds']} seed" + ("s" if r["seeds"] != 1 else "")
            print(f"  shipped grid, {how}, N = {r['viapoints']} ({seeds}): "
                  f"success {100 * r['success_rate'][0]:.0f} %, Fréchet {100 * r['frechet'][0]:.1f} cm")
    except (OSError, ValueError) as exc:
        print(f"  (the shipped grid could not be read: {exc})")
    plotting.use_style()
    fig = plt.figure(figsize=(6, 4.5))
    ax = fig.add_subplot(projection="3d")
    for d in demos:
        ax.plot(*d.T, color="0.7", lw=0.8)
    for p in planned:
        ax.plot(*p.T, color="tab:orange", lw=1.2)
    for p in promp_paths:
        ax.plot(*p.T, color="tab:green", lw=1.0, ls="--")
    ax.scatter(*task.goal, color="k", marker="*", s=60)
    ax.set_title("meat hook: demos (grey), optimal agent (orange), ProMP (green)", fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    print(f"  figure: {plotting.save_figure(fig, 'ch11_meat_hook_paths')}")
    plt.close(fig)

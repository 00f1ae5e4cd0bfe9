"""``python -m irl_course demo``: one quick, real result from every chapter that exists so far.

Each chapter adds one step function here, in course order; the capstone (chapter 11) ends the tour. A step
prints what it measured and saves its figure under ``outputs/`` (or ``$IRL_COURSE_OUTPUTS``); from chapter 03 on,
the steps that train or load something live in :mod:`irl_course.tour`, one module per chapter.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np


def _indented(step, seed: int) -> None:
    """Run a tour ``demo_step`` and print its lines under a label, indented by four spaces."""
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        step(seed)
    for line in out.getvalue().splitlines():
        print("    " + line.strip())


@contextlib.contextmanager
def _data(name: str):
    """A shipped ``irl_course/data`` archive, loaded without pickle."""
    from importlib import resources

    with resources.as_file(resources.files("irl_course") / "data" / name) as path, \
            np.load(path, allow_pickle=False) as archive:
        yield archive


def chapter_01(seed: int) -> None:
    """Value iteration on FrozenLake's explicit model, then check the promise by playing the game."""
    import gymnasium as gym
    import matplotlib.pyplot as plt

    from irl_course.tabular import FiniteMDP, policy_evaluation, policy_iteration, state_distributions, value_iteration
    from irl_course.utils import plotting, rollout

    mdp = FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.99)
    V, policy = value_iteration(mdp)
    V_pi, policy_pi = policy_iteration(mdp)
    gap = np.max(np.abs(V - V_pi))
    # With reward 1 only at the goal and gamma = 1, V^pi(start) is the probability of ever reaching it.
    p_goal = float(policy_evaluation(mdp.with_gamma(1.0), policy, method="iterative") @ mdp.initial)
    # Gymnasium cuts FrozenLake-v1 off after 100 steps (truncated, not terminated). The model can say
    # what that costs: push the start distribution through the policy's Markov chain 100 times.
    desc = gym.make("FrozenLake-v1").unwrapped.desc.ravel()  # the map: b"S", b"F", b"H", b"G"
    goal = int(np.flatnonzero(desc == b"G")[0])
    p_goal_100 = float(state_distributions(mdp, policy, 100)[-1, goal])

    n = 1000   # episodes per limit: 1 s.e. of a measured P(goal) about 0.013, about 3 s of play
    print(f"  FrozenLake-v1 (4x4, slippery), {mdp}")
    print(f"  value iteration vs policy iteration: max |V_vi - V_pi| = {gap:.2e}, same policy: {np.array_equal(policy, policy_pi)}")
    print(f"  V*(start) with gamma = 0.99: {V @ mdp.initial:.4f}")
    for limit, predicted in ((None, p_goal_100), (10_000, p_goal)):
        env = gym.make("FrozenLake-v1") if limit is None else gym.make("FrozenLake-v1", max_episode_steps=limit)
        episodes = [rollout(env, policy, seed=seed + i) for i in range(n)]
        wins = np.array([ep.total_reward for ep in episodes])
        cut = np.mean([ep.truncated for ep in episodes])
        label = "default 100-step limit" if limit is None else "no practical limit"
        print(f"  {label}: model predicts P(goal) = {predicted:.4f}; {n} episodes measured "
              f"{wins.mean():.4f} +/- {wins.std(ddof=1) / np.sqrt(n):.4f} (1 s.e.), {cut:.1%} truncated")

    plotting.use_style()
    fig, ax = plt.subplots(figsize=(4.6, 4.0))
    labels = [ch.decode() for ch in desc]
    plotting.plot_grid_values(ax, V, mdp.grid_shape, policy=policy, labels=labels, terminal=mdp.terminal,
                              title="FrozenLake 4x4: V* (gamma = 0.99) and greedy policy", cbar_label="V*(s) (-)")
    path = plotting.save_figure(fig, "ch01_frozenlake_value_iteration")
    plt.close(fig)
    print(f"  figure: {path}")


def chapter_02(seed: int) -> None:
    """Sutton & Barto's cliff walk: Sarsa earns more while learning, Q-learning finds the shorter path."""
    import matplotlib.pyplot as plt

    from irl_course.tabular import q_learning, sarsa
    from irl_course.utils import plotting, rollout

    runs, episodes = 5, 500   # 5 seeds per method: about 7 s, and the mean curve already separates them
    curves = {}
    for name, method in (("Sarsa", sarsa), ("Q-learning", q_learning)):
        results = [method("CliffWalking-v1", episodes=episodes, alpha=0.5, gamma=1.0, epsilon=0.1, seed=seed + i)
                   for i in range(runs)]
        curves[name] = np.mean([r.episode_returns for r in results], axis=0)
        paths = [rollout("CliffWalking-v1", r.greedy_policy(), max_steps=100) for r in results]
        lengths = sorted({p.length for p in paths if p.terminated})
        reached = sum(p.terminated for p in paths)
        print(f"  {name:10s}: mean online return over the last 100 episodes {curves[name][-100:].mean():7.1f}; "
              f"greedy policy reaches the goal in {reached}/{runs} runs, path lengths {lengths} (optimal: 13)")

    plotting.use_style()
    fig, ax = plt.subplots()
    for name, curve in curves.items():
        smooth = np.convolve(curve, np.ones(10) / 10, mode="valid")
        ax.plot(np.arange(smooth.size) + 10, smooth, label=name)
    ax.set_ylim(-100, 0)
    ax.set_xlabel("episode (-)")
    ax.set_ylabel("online return per episode (-)")
    ax.set_title(f"CliffWalking-v1, alpha = 0.5, epsilon = 0.1 (mean of {runs} runs)")
    ax.legend()
    path = plotting.save_figure(fig, "ch02_cliffwalking_sarsa_vs_q_learning")
    plt.close(fig)
    print(f"  figure: {path}")


def chapter_03(seed: int) -> None:
    """DQN on CartPole-v1: a short live run, then the shipped Q-network of a full 12,000-step run, evaluated now."""
    import torch

    from irl_course.deep.dqn import GreedyPolicy, pretrained_cartpole_q
    from irl_course.tour.ch03 import demo_step
    from irl_course.utils import evaluate_policy

    live = 3_000   # env steps: about 11 s on one core; the shipped run's 12,000 take about 45 s
    print(f"  live, short run ({live:,} env steps of the shipped run's 12,000, same settings):")
    _indented(lambda s: demo_step(s, steps=live), seed)
    # The shipped network: the same QUICK_CARTPOLE settings, 12,000 steps, seed 0 (benchmarks/make_dqn_cartpole.py),
    # greedy on fresh episodes that neither its training nor the script's held-out check used.
    with _data("dqn_cartpole_q.npz") as shipped:
        steps, trained_seed = int(shipped["meta/total_steps"]), int(shipped["meta/seed"])
    q = pretrained_cartpole_q()
    mean, std = evaluate_policy(GreedyPolicy(q, 4, torch.device("cpu")), "CartPole-v1", 10, 60_000 + seed)
    print(f"  shipped Q-network (64x64, {steps:,} steps, seed {trained_seed}, benchmarks/make_dqn_cartpole.py), "
          f"evaluated now: greedy return {mean:.1f} +- {std:.1f} over 10 fresh episodes "
          f"(random play about 22; solved >= 475)")


def chapter_04(seed: int) -> None:
    """PPO on CartPole-v1: a short live run judged by deterministic evaluations, then the shipped curves of
    full-length runs."""
    from irl_course.tour.ch04 import demo_step

    # The shipped runs below anneal the learning rate and clip range to 0 over ~100k steps: over the first
    # 16k they stay above 83 % of their starting values, so the short live run holds them constant.
    live = 16_384   # env steps: about 11 s on one core
    print(f"  live, short run ({live:,} env steps, RL-Zoo settings, learning rate and clip range not annealed):")
    _indented(lambda s: demo_step(s, steps=live, anneal=False), seed)
    # The shipped curves: deterministic 5-episode evaluations every 4,096 steps, RL-Zoo settings, annealed.
    with _data("pg_cartpole.npz") as curves:
        steps, returns, seeds = curves["ppo_steps"], curves["ppo_returns"], curves["seeds"]
    first = [f"{int(steps[np.argmax(r >= 500)]):,}" if (r >= 500).any() else "never" for r in returns]
    print(f"  shipped runs (benchmarks/make_pg_curves.py: {int(steps[-1]):,} env steps, seeds "
          f"{', '.join(str(s) for s in seeds)}): deterministic return 500 first at steps {', '.join(first)}; "
          f"final {', '.join(f'{r[-1]:.0f}' for r in returns)} (solved: >= 475)")


def chapter_05(seed: int) -> None:
    """SAC on Pendulum-v1: a short live run, then the shipped actor of a longer run, evaluated now."""
    from irl_course.deep.actor_critic_nets import ActorPolicy
    from irl_course.deep.sac import pretrained_pendulum_actor
    from irl_course.tour.ch05 import demo_step
    from irl_course.utils import evaluate_policy

    live = 1_500   # env steps: about 14 s on one core
    print(f"  live, short run ({live:,} steps with 64x64 networks: the first episodes of learning; the swing-up "
          f"comes at 2,500-6,000 steps, as in the shipped run below):")
    _indented(lambda s: demo_step(s, steps=live), seed)
    # The shipped actor: 256x256 networks, 6,000 steps (benchmarks/make_ac_curves.py), evaluated from fresh starts.
    with _data("ac_curves_pendulum.npz") as curves:
        steps, mean = curves["sac_v2/eval_steps"], curves["sac_v2/eval_mean"]
    first = f"{int(steps[np.argmax(mean >= -200)]):,}" if (mean >= -200).any() else "never"
    actor_mean, actor_std = evaluate_policy(ActorPolicy(pretrained_pendulum_actor(), deterministic=True),
                                            "Pendulum-v1", 10, 60_000 + seed)
    print(f"  shipped SAC actor (256x256, {int(steps[-1]):,} steps, benchmarks/make_ac_curves.py), evaluated now: "
          f"deterministic return {actor_mean:.0f} +- {actor_std:.0f} over 10 fresh episodes (solved >= -200); "
          f"its training run first reached -200 at step {first}")


def chapter_06(seed: int) -> None:
    """LP IRL on Ng & Russell's windy gridworld and on CliffWalking, measured against the expert; then the
    Pendulum features of thesis §8.1.3: one projection step now, and the shipped full run with SAC in the loop."""
    from irl_course.tour.ch06 import demo_step

    demo_step(seed)


def chapter_07(seed: int) -> None:
    """Behaviour cloning from the shipped CartPole expert, live; then the shipped full-length GAIL runs."""
    from irl_course.tour.ch07 import demo_step as bc_step

    bc_step(seed)
    # No live GAIL here: on CartPole it needs 100k-200k env steps (minutes), and a short run's return is noise
    # (measured at 10k steps: 71 for seed 0, 10 for seed 1, whose untrained-discriminator control scored 32).
    # python -c "from irl_course.tour.ch07 import gail_step; gail_step(0)" runs 30k steps against the control.
    with _data("gail_curves.npz") as curves:
        j = list(curves["counts"]).index(10)
        gail_10, bc_10 = curves["cartpole_gail"][:, j], curves["cartpole_bc"][:, j]
        seeds, expert = curves["seeds"], float(curves["cartpole_expert_return"])
    print(f"  shipped full runs (benchmarks/make_gail_curves.py: 200k env steps, fixed 500-step horizon, 10 expert "
          f"trajectories, seeds {', '.join(str(s) for s in seeds)}): GAIL greedy return over 20 fresh episodes "
          f"{', '.join(f'{g:.1f}' for g in gail_10)}; BC {', '.join(f'{b:.1f}' for b in bc_10)} (expert {expert:.0f})")


def chapter_08(seed: int) -> None:
    """The RLC scores of the thesis' 15 use cases (chapter 4): the top of the ranking and the overview."""
    import matplotlib.pyplot as plt

    from irl_course.robot import rlc
    from irl_course.utils import plotting

    del seed  # nothing random here: the scores are the expert panel's
    cases = rlc.thesis_use_cases()
    ranked = rlc.rank(cases)
    print(f"  {len(cases)} use cases; {len(ranked)} achievable, ranked by S = w.x / sum(w) (Eq. 4.2):")
    for n, case in enumerate(ranked[:5], start=1):
        print(f"  {n}. {case.name:7s} S = {case.score:.3f} ({case.colour}) {case.title}")
    blocked = [c for c in cases if not c.achievable]
    print("  not achievable (a variable at 5): " + ", ".join(f"{c.name} (S = {c.score:.3f})" for c in blocked))
    plotting.use_style()
    fig = rlc.plot_overview(rlc.rank(cases, include_not_achievable=True), title="RLC of the thesis' 15 use cases")
    path = plotting.save_figure(fig, "ch08_rlc_overview")
    plt.close(fig)
    print(f"  figure: {path}")


def chapter_09(seed: int) -> None:
    """Hand-eye calibration of a simulated VIVE tracker against known ground truth."""
    from irl_course.tour.ch09 import demo_step

    demo_step(seed)


def chapter_10(seed: int) -> None:
    """The course's simulation environments: check_env, speed, IK accuracy and a rendered UR5 frame."""
    from irl_course.tour.ch10 import demo_step

    demo_step(seed)


def chapter_11(seed: int) -> None:
    """The capstone: the meat-hook task solved under the hand-made reward, the ProMP, the shipped grid."""
    from irl_course.tour.ch11 import demo_step

    demo_step(seed)


CHAPTERS = [
    ("01", "MDPs and Gymnasium: value iteration on an explicit model", chapter_01),
    ("02", "Tabular methods: Sarsa vs Q-learning on the cliff", chapter_02),
    ("03", "Deep Q-learning: DQN on CartPole", chapter_03),
    ("04", "Policy gradients: PPO on CartPole", chapter_04),
    ("05", "Actor-critic: SAC on Pendulum", chapter_05),
    ("06", "Linear IRL: recovering a reward the expert is optimal for", chapter_06),
    ("07", "Imitation: behaviour cloning and GAIL from expert trajectories", chapter_07),
    ("08", "RL complexity: scoring and ranking the thesis' use cases", chapter_08),
    ("09", "Expert data: VIVE hand-eye calibration, true errors", chapter_09),
    ("10", "Simulation environments: TCP simulation, PyBullet UR5, pymunk rack", chapter_10),
    ("11", "Capstone: hanging meat on the hook, measured against the demonstrations", chapter_11),
]


def run(seed: int = 0) -> None:
    import matplotlib

    matplotlib.use("Agg")  # the tour writes figures to files; it never opens windows
    import torch

    # Every network of the tour is tiny, and tiny networks run fastest on one thread, as dqn() already assumes.
    # The tour is its own process, so this setting does not leak into anyone else's code.
    torch.set_num_threads(1)
    start = time.perf_counter()
    for number, title, step in CHAPTERS:
        print(f"Chapter {number} - {title}")
        t0 = time.perf_counter()
        step(seed)
        print(f"  ({time.perf_counter() - t0:.1f} s)\n")
    print(f"Tour finished in {time.perf_counter() - start:.1f} s.")

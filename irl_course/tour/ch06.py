"""Chapter 06 in the tour: LP IRL and apprenticeship learning on gridworlds, then on the Pendulum."""

from __future__ import annotations

import time

import numpy as np

from irl_course.irl.apprenticeship import apprenticeship
from irl_course.irl.continuous_irl import (
    PENDULUM_TRUE_WEIGHTS,
    pendulum_brake_policy,
    pendulum_features,
    pendulum_reward,
    pendulum_spin_policy,
)
from irl_course.irl.demonstrations import collect
from irl_course.irl.features import one_hot, state_action_feature_expectations
from irl_course.irl.gridworlds import windy_gridworld
from irl_course.irl.lp_irl import lp_irl_finite, optimal_actions, value_iteration_solver
from irl_course.tabular import FiniteMDP, value_iteration


def demo_step(seed: int = 0) -> None:
    """Chapter 06: the finite-MDP algorithms on two gridworlds, then the Pendulum features of thesis section 8.1.3."""
    gridworld_step(seed)
    pendulum_step(seed)


def gridworld_step(seed: int = 0) -> None:
    """LP IRL on Ng and Russell's windy gridworld and apprenticeship learning on CliffWalking, both measured;
    saves ``ch06_lp_irl_windy.png``."""
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting

    reward = np.zeros(25)
    reward[4] = 1.0
    mdp = windy_gridworld(5, 5, wind=0.3, gamma=0.9, reward=reward)
    _, pi = value_iteration(mdp)
    start = time.perf_counter()
    res = lp_irl_finite(mdp, pi, l1_penalty=1.05)
    seconds = time.perf_counter() - start
    explained = bool(optimal_actions(mdp, res.reward)[np.arange(25), pi].all())
    print(f"LP IRL 5x5 windy gridworld: argmax of recovered reward = cell {int(np.argmax(res.reward))} (goal 4), "
          f"expert optimal in all states: {explained}, {int(np.sum(np.abs(res.reward) > 1e-6))}/25 non-zero, "
          f"{seconds:.3f} s")

    cliff = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=0.99)
    _, pi_E = value_iteration(cliff)
    expert = collect("CliffWalking-v1", pi_E, episodes=1, seed=seed, max_steps=100)
    solver = value_iteration_solver(cliff, np.eye(48))
    app = apprenticeship("CliffWalking-v1", one_hot(48), expert, solver=solver, gamma=0.99, episodes=1,
                         max_steps=100, iterations=30, seed=seed, progress=False)
    path = collect("CliffWalking-v1", solver(app.w), episodes=1, seed=seed, max_steps=100).observations
    same = bool(np.array_equal(path, expert.observations))
    print(f"CliffWalking apprenticeship (one-hot): {app.history['t'].size} iterations, final margin "
          f"{app.history['t'][-1]:.3g}, greedy path under recovered reward = expert path: {same}")

    plotting.use_style()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, values, title in ((axes[0], res.reward.reshape(5, 5), "LP IRL, 5x5 windy grid (L1 = 1.05)"),
                              (axes[1], app.w.reshape(4, 12), "Apprenticeship, CliffWalking")):
        im = ax.imshow(values, cmap="coolwarm")
        ax.set_title(title)
        ax.set_xlabel("column (-)")
        ax.set_ylabel("row (-)")
        fig.colorbar(im, ax=ax, label="recovered reward (-)")
    plotting.save_figure(fig, "ch06_lp_irl_windy")
    plt.close(fig)


def pendulum_step(seed: int = 0) -> None:
    """Chapter 06 on Pendulum: one projection step of Algorithm 5 from two hand-made policies (brake, spin) and the
    LP step of Algorithm 4 from the same two, computed now; then the shipped full run of Algorithm 5 with SAC in the
    loop (``irl_course/data/irl_pendulum.npz``, from benchmarks/make_irl_continuous.py), whose policy trained on the
    recovered reward was measured on the true reward. Saves ``ch06_pendulum_reward.png`` (true vs recovered reward
    contours, thesis Fig. 8.7)."""
    import matplotlib.pyplot as plt

    from irl_course.irl.apprenticeship import projection_step
    from irl_course.irl.experts import load_expert
    from irl_course.irl.lp_irl import sampled_lp_step
    from irl_course.utils import plotting

    mu = lambda runs: state_action_feature_expectations(runs, pendulum_features, 0.99)   # noqa: E731
    mu_E = mu(load_expert("pendulum"))
    mu_brake = mu(collect("Pendulum-v1", pendulum_brake_policy, episodes=10, seed=seed))
    mu_spin = mu(collect("Pendulum-v1", pendulum_spin_policy, episodes=10, seed=seed))
    w = mu_E - projection_step(mu_E, mu_brake, mu_spin)
    w /= np.linalg.norm(w)
    w_lp = sampled_lp_step(mu_E, np.array([mu_brake, mu_spin]))
    print(f"Pendulum, phi = [theta^2, theta_dot^2, u^2]: projection step from brake/spin policies w = {np.round(w, 3)} "
          f"(true direction {np.round(PENDULUM_TRUE_WEIGHTS / np.linalg.norm(PENDULUM_TRUE_WEIGHTS), 3)}); "
          f"LP step w/|w| = {np.round(w_lp / np.linalg.norm(w_lp), 3)}")
    # SAC on a recovered reward swings up after 4,000-8,000 steps (about 40 s per 4,000 on one core; the test
    # test_sac_on_the_projection_reward_swings_the_pendulum_up trains it), so the tour reads the shipped full run.
    from pathlib import Path

    with np.load(Path(__file__).resolve().parents[1] / "data" / "irl_pendulum.npz", allow_pickle=False) as run:
        w_run, returns = run["projection_w"], run["projection_returns"]
        expert, true_sac = run["expert_returns"].mean(), run["true_reward_sac_returns"].mean()
        iterations, sac_steps = int(run["iterations"]), int(run["sac_steps"])
    print(f"shipped full run (benchmarks/make_irl_continuous.py: projection, {iterations} iterations with SAC "
          f"{sac_steps:,} steps per solve, seed 0): w = {np.round(w_run / np.linalg.norm(w_run), 3)}; "
          f"SAC trained on it: "
          f"true return {returns.mean():.0f} +- {returns.std():.0f} over {returns.size} unseen episodes "
          f"(expert {expert:.0f}, SAC on the true reward {true_sac:.0f}, random policy about -1200; solved >= -200)")
    theta, theta_dot = np.meshgrid(np.linspace(-np.pi, np.pi, 121), np.linspace(-8, 8, 121))
    plotting.use_style()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, weights, title in ((axes[0], PENDULUM_TRUE_WEIGHTS, "true reward (Eq. 8.2)"),
                               (axes[1], w, "recovered (one projection step)")):
        cs = ax.contourf(theta, theta_dot, pendulum_reward(weights / np.abs(weights).max(), theta, theta_dot), 20)
        fig.colorbar(cs, ax=ax, label="reward / max |w| (-)")
        ax.set(xlabel="angle theta (rad)", ylabel="angular velocity (rad/s)", title=f"{title}, u = 0")
    plotting.save_figure(fig, "ch06_pendulum_reward")
    plt.close(fig)

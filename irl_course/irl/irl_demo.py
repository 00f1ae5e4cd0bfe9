"""The chapter 06 stop of the demo tour: LP IRL on Ng and Russell's windy gridworld and apprenticeship
learning on CliffWalking, both measured (``demo_step``)."""

from __future__ import annotations

import time

import numpy as np

from irl_course.irl.apprenticeship import apprenticeship
from irl_course.irl.demonstrations import collect
from irl_course.irl.features import one_hot
from irl_course.irl.gridworlds import windy_gridworld
from irl_course.irl.lp_irl import lp_irl_finite, optimal_actions, value_iteration_solver
from irl_course.tabular import FiniteMDP, value_iteration


def demo_step(seed: int = 0) -> None:
    """Print measured facts of chapter 06 and save ``ch06_lp_irl_windy.png``."""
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

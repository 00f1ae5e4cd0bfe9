"""Value-iteration sweeps per second: FrozenLake 8x8 (dense P) and a 100x100 gridworld (sparse P).

One sweep is V <- max_a [R + gamma P V] over every state at once (irl_course.tabular.bellman_backup).
For scale, the FrozenLake case is also timed with a plain Python triple loop over (s, a, s').

    python -m benchmarks value_iteration
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from benchmarks._common import emit, time_per_call
from irl_course.tabular import FiniteMDP, bellman_backup, gridworld, value_iteration


def python_loop_sweep(P, R, gamma, V):
    S, A = R.shape
    out = np.empty(S)
    for s in range(S):
        best = -np.inf
        for a in range(A):
            q = R[s, a]
            for s2 in range(S):
                q += gamma * P[s, a, s2] * V[s2]
            best = max(best, q)
        out[s] = best
    return out


def main() -> None:
    cases = {
        "FrozenLake-8x8 (dense)": FiniteMDP.from_gymnasium(lambda: gym.make("FrozenLake-v1", map_name="8x8"), gamma=0.99),
        "gridworld-100x100 (sparse)": gridworld(100, 100, slip=0.2, gamma=0.99),
    }
    for name, mdp in cases.items():
        V = np.random.default_rng(0).normal(size=mdp.n_states)
        seconds = time_per_call(lambda: bellman_backup(mdp, V).max(axis=1))
        sweeps = []
        value_iteration(mdp, tol=1e-8, residuals=sweeps)
        solve = time_per_call(lambda: value_iteration(mdp, tol=1e-8), min_time=0.2, repeats=3)
        emit({"benchmark": "value_iteration", "case": name, "states": mdp.n_states, "actions": mdp.n_actions,
              "nonzeros": int(mdp.P_flat.nnz if mdp.is_sparse else np.count_nonzero(mdp.P_flat)),
              "sweeps_per_s": round(1.0 / seconds, 1), "sweeps_to_tol_1e-8": len(sweeps),
              "solve_s": round(solve, 4)})
    mdp = cases["FrozenLake-8x8 (dense)"]
    V = np.zeros(mdp.n_states)
    seconds = time_per_call(lambda: python_loop_sweep(mdp.P, mdp.R, mdp.gamma, V), min_time=0.5, repeats=2)
    emit({"benchmark": "value_iteration", "case": "FrozenLake-8x8 (python loops)", "states": mdp.n_states,
          "actions": mdp.n_actions, "sweeps_per_s": round(1.0 / seconds, 1)})


if __name__ == "__main__":
    main()

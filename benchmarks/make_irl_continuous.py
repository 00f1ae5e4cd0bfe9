"""Regenerate chapter 06's continuous linear-IRL artefacts (thesis section 8.1.2-8.1.3) and print their figures.

    .venv/bin/python benchmarks/make_irl_continuous.py                 # both; see the timings below
    .venv/bin/python benchmarks/make_irl_continuous.py pendulum        # or: mountaincar
    .venv/bin/python benchmarks/make_irl_continuous.py seeds 1 2       # the projection experiment on more seeds

``seeds`` reruns only the Pendulum projection experiment with other seeds (SAC's and the rollouts') and prints
its line, writing nothing: how much the shipped seed-0 figure depends on the seed.

* ``irl_course/data/irl_pendulum.npz``: apprenticeship learning (projection, Algorithm 5) and LP IRL (Algorithm 4)
  with SAC in the loop on Pendulum-v1, features [theta^2, theta_dot^2, u^2], the shipped SAC expert; per method
  the weights of every solve, margins, feature expectations, the true returns of every policy, and theta(t) of
  the expert, of the policy trained on each recovered reward and of SAC trained for the same number of steps on
  the true reward (20 unseen episodes each). Prefixes: ``projection_``, ``lp_``, ``expert_``, ``true_reward_sac_``.
* ``irl_course/data/irl_mountaincar.npz``: LP IRL with DQN in the loop on MountainCar-v0, 50 Gaussian bumps over
  the position (Eq. 8.1), the energy-pumping expert; weights, margins, true returns, and the positions over time of
  the expert and of the DQN policy trained on the recovered reward.

Every run prints one JSON line (``benchmarks._common.emit``): the true return of the policy trained on the
recovered reward (mean over 20 unseen episodes), the per-iteration margins and the wall-clock. One thread; the
wall-clock depends on how busy the machine is. Arrays only (no pickles).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import emit  # noqa: E402
from irl_course.deep.sac import pretrained_pendulum_actor  # noqa: E402
from irl_course.irl import continuous_irl as cirl  # noqa: E402
from irl_course.irl.demonstrations import collect  # noqa: E402
from irl_course.utils.atomic import savez_atomic
from irl_course.utils.envs import evaluate_policy  # noqa: E402

DATA = ROOT / "irl_course" / "data"
SEED = 0
PENDULUM = dict(iterations=3, sac_steps=8_000, episodes=10, eval_episodes=20, gamma=0.99, seed=SEED)
PENDULUM_METHODS = ("projection", "lp")
MOUNTAINCAR = dict(method="lp", n_features=50, sigma=0.5, iterations=3, dqn_steps=40_000, episodes=10,
                   eval_episodes=20, gamma=0.99, seed=SEED)


def expert_pendulum_policy():
    actor = pretrained_pendulum_actor()

    @torch.no_grad()
    def policy(obs):
        a, _ = actor(torch.as_tensor(np.asarray(obs, dtype=np.float32)[None]), deterministic=True, with_log_prob=False)
        return a[0].numpy()
    return policy


def pendulum() -> None:
    n = PENDULUM["eval_episodes"]
    arrays, policies = {}, {"expert": expert_pendulum_policy()}
    for method in PENDULUM_METHODS:
        res = cirl.pendulum_irl(method=method, **PENDULUM, progress=False)
        h = res.history
        policies[method] = res.policy
        arrays.update({f"{method}_w": res.w, f"{method}_index": np.array(res.index), f"{method}_w_solved": h["w"],
                       f"{method}_mu": h["mu"], f"{method}_margin": h["margin"],
                       f"{method}_iteration_true_return": h["true_return"], f"{method}_solve_seconds": h["solve_seconds"],
                       f"{method}_returns": res.true_returns, f"{method}_seconds": np.array(res.seconds)})
        emit({"benchmark": "irl_continuous", "case": f"pendulum {method} + SAC", **PENDULUM,
              "w": np.round(res.w, 4).tolist(), "w_unit": np.round(res.w / np.linalg.norm(res.w), 3).tolist(),
              "policy_index": res.index, "margins": np.round(h["margin"], 2).tolist(),
              "iteration_true_returns": np.round(h["true_return"], 1).tolist(),
              "true_return_recovered": round(float(res.true_returns.mean()), 1),
              "true_return_recovered_std": round(float(res.true_returns.std()), 1),
              "target_met": bool(res.true_returns.mean() >= -250), "seconds": round(res.seconds, 1)})
    start = time.perf_counter()
    solver = cirl.sac_solver("Pendulum-v1", cirl.pendulum_features, total_steps=PENDULUM["sac_steps"], seed=SEED)
    policies["true_reward_sac"] = solver(cirl.PENDULUM_TRUE_WEIGHTS)    # the same SAC budget on the true reward
    arrays["true_reward_sac_seconds"] = np.array(time.perf_counter() - start)
    for name in ("expert", "true_reward_sac"):
        arrays[f"{name}_returns"] = evaluate_policy(policies[name], "Pendulum-v1", n, 50_000,
                                                    return_episode_returns=True)
        emit({"benchmark": "irl_continuous", "case": f"pendulum {name}", "episodes": n,
              "true_return": round(float(arrays[f"{name}_returns"].mean()), 1),
              "true_return_std": round(float(arrays[f"{name}_returns"].std()), 1)})
    for name, policy in policies.items():
        arrays[f"{name}_angles"] = cirl.pendulum_angles(policy, episodes=n).astype(np.float32)   # keeps the file small
    savez_atomic(DATA / "irl_pendulum.npz", methods=np.array(PENDULUM_METHODS),
                        w_true=cirl.PENDULUM_TRUE_WEIGHTS, feature_names=np.array(cirl.PENDULUM_FEATURE_NAMES),
                        mu_expert=res.mu_expert, sac_steps=np.array(PENDULUM["sac_steps"]),
                        iterations=np.array(PENDULUM["iterations"]), **arrays,
                        command=np.array("python benchmarks/make_irl_continuous.py pendulum"))


def mountaincar() -> None:
    start = time.perf_counter()
    res = cirl.mountaincar_irl(**MOUNTAINCAR, progress=False)
    n = MOUNTAINCAR["eval_episodes"]
    expert_returns = evaluate_policy(cirl.energy_pumping_policy, "MountainCar-v0", n, 50_000,
                                     return_episode_returns=True)
    positions = {}
    for name, policy in (("expert", cirl.energy_pumping_policy), ("recovered_reward_dqn", res.policy)):
        runs = collect("MountainCar-v0", policy, episodes=5, seed=50_000)
        pos = np.full((5, 201), np.nan)      # padded with NaN after the flag is reached
        for i, (obs, _) in enumerate(runs):
            pos[i, :len(obs)] = obs[:, 0]
        positions[name] = pos
    features = cirl.mountaincar_features(MOUNTAINCAR["n_features"], sigma=MOUNTAINCAR["sigma"])
    h = res.history
    reached = float(np.mean(res.true_returns > -200))
    savez_atomic(
        DATA / "irl_mountaincar.npz", method=np.array(res.method), w=res.w, centres=features.centres,
        sigma=np.array(MOUNTAINCAR["sigma"]), w_solved=h["w"], mu=h["mu"], mu_expert=res.mu_expert, margin=h["margin"],
        iteration_true_return=h["true_return"], solve_seconds=h["solve_seconds"],
        returns_recovered_reward_dqn=res.true_returns, returns_expert=expert_returns,
        **{f"positions_{k}": v for k, v in positions.items()}, irl_seconds=np.array(res.seconds),
        dqn_steps=np.array(MOUNTAINCAR["dqn_steps"]), iterations=np.array(MOUNTAINCAR["iterations"]),
        command=np.array("python benchmarks/make_irl_continuous.py mountaincar"))
    emit({"benchmark": "irl_continuous", "case": "mountaincar LP IRL + DQN", **MOUNTAINCAR,
          "w_unit_min_max": [round(float(x), 3) for x in (res.w.min(), res.w.max())],
          "margins": np.round(h["margin"], 4).tolist(),
          "iteration_true_returns": np.round(h["true_return"], 1).tolist(),
          "true_return_recovered": round(float(res.true_returns.mean()), 1),
          "fraction_reaching_goal": reached, "true_return_expert": round(float(expert_returns.mean()), 1),
          "irl_seconds": round(res.seconds, 1), "seconds": round(time.perf_counter() - start, 1)})


def pendulum_seeds(seeds: list[int]) -> None:
    for seed in seeds:
        res = cirl.pendulum_irl(method="projection", **{**PENDULUM, "seed": seed}, progress=False)
        emit({"benchmark": "irl_continuous", "case": "pendulum projection + SAC", **PENDULUM, "seed": seed,
              "w_unit": np.round(res.w / np.linalg.norm(res.w), 3).tolist(), "policy_index": res.index,
              "iteration_true_returns": np.round(res.history["true_return"], 1).tolist(),
              "true_return_recovered": round(float(res.true_returns.mean()), 1),
              "true_return_recovered_std": round(float(res.true_returns.std()), 1),
              "target_met": bool(res.true_returns.mean() >= -250), "seconds": round(res.seconds, 1)})


if __name__ == "__main__":
    torch.set_num_threads(1)
    if sys.argv[1:2] == ["seeds"]:
        pendulum_seeds([int(s) for s in sys.argv[2:]] or [1, 2])
    else:
        for name in sys.argv[1:] or ["pendulum", "mountaincar"]:
            {"pendulum": pendulum, "mountaincar": mountaincar}[name]()

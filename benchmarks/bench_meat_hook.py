"""Chapter 11: speed of the meat-hook environments and the expert replay (:mod:`irl_course.robot.envs.meat_hook_env`).

Targets (issue 16; a shared CPU makes every rate a noisy lower bound, so each record carries the load average
and the chapter-10 reach env's rate measured in the same run, for scale):

* ``irl_course/MeatHook-v0`` (TCP simulation): >= 20k env steps/s single at N = 100 viapoints;
* ``MeatHookVectorEnv``: >= 200k env steps/s;
* ``irl_course/UR5MeatHook-v0`` (PyBullet UR5 with the meat): <= 1.5 ms per env step;
* the scripted expert replay succeeds on >= 95 % of the demonstrations in both envs.

Single-env rates are best-of-3 over a fixed set of random actions (episodes reset inside the timed loop),
timed on the env objects themselves (``TCPMeatHookEnv(...)``, no ``gym.make`` wrappers), as
``bench_envs`` times ``TCPReachEnv``: the target is for that form. One more row times
``gym.make("irl_course/MeatHook-v0", viapoints=100)`` (OrderEnforcing + PassiveEnvChecker), for scale.
The three rounds interleave the reference reach env with the meat-hook envs, and each row carries its
rate relative to the reference (``vs_reference``), which the load moves less than the rates. Batched rates
are timed the same way against ``BatchedTCPReach`` (continuous actions) of the same size. The UR5 is also
timed along the demonstrations (the replay), the motion it is built for.

    python -m benchmarks meat_hook
"""

from __future__ import annotations

import os
import time

import gymnasium as gym
import numpy as np

from benchmarks._common import emit, time_per_call
from benchmarks.bench_envs import steps_per_second
from irl_course.capstone import demonstrations as expert_data
from irl_course.robot.envs import meat_hook_env as mhe
from irl_course.robot.envs import meat_hook_ur5 as mhu

N_SETS = (2, 4, 100)


def load() -> float:
    return round(os.getloadavg()[0], 2)


def main() -> None:
    from irl_course.robot.envs.tcp_sim import BatchedTCPReach, TCPReachEnv
    from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

    singles = {"reference": TCPReachEnv(continuous=True), "gym.make": gym.make("irl_course/MeatHook-v0", viapoints=100),
               **{n: mhe.TCPMeatHookEnv(viapoints=n) for n in N_SETS}}
    rate = dict.fromkeys(singles, 0.0)
    for _ in range(3):      # interleaved rounds, so that the reference sees the same load as the envs
        for key, env in singles.items():
            rate[key] = max(rate[key], steps_per_second(env, 20_000, repeats=1))
    ref = rate["reference"]
    emit({"bench": "meat_hook_env", "env": "TCPReachContinuous-v0 (reference)", "mode": "single",
          "timed": "TCPReachEnv(continuous=True)", "steps_per_s": round(ref), "load_avg": load()})
    for n in N_SETS:
        emit({"bench": "meat_hook_env", "env": "MeatHook-v0", "viapoints": n, "mode": "single",
              "timed": f"TCPMeatHookEnv(viapoints={n})", "steps_per_s": round(rate[n]),
              "vs_reference": round(rate[n] / ref, 2), "target": 20_000, "meets_target": rate[n] >= 20_000,
              "load_avg": load()})
    emit({"bench": "meat_hook_env", "env": "MeatHook-v0", "viapoints": 100, "mode": "single",
          "timed": "gym.make (OrderEnforcing, PassiveEnvChecker)", "steps_per_s": round(rate["gym.make"]),
          "vs_reference": round(rate["gym.make"] / ref, 2), "load_avg": load()})

    rng = np.random.default_rng(0)
    for envs in (256, 4096):
        actions = rng.uniform(-0.02, 0.02, (envs, 3))
        reference = BatchedTCPReach(envs, continuous=True)
        reference.reset(seed=0)
        ref = envs / time_per_call(lambda: reference.step(actions), min_time=0.3, repeats=3)
        emit({"bench": "meat_hook_env", "env": "TCPReachContinuous-v0 (reference)", "mode": f"BatchedTCPReach({envs})",
              "steps_per_s": round(ref), "load_avg": load()})
        for n in N_SETS:
            batch = mhe.MeatHookVectorEnv(envs, viapoints=n)
            batch.reset(seed=0)
            rate = envs / time_per_call(lambda: batch.step(actions), min_time=0.3, repeats=3)
            emit({"bench": "meat_hook_env", "env": "MeatHook-v0", "viapoints": n, "mode": f"MeatHookVectorEnv({envs})",
                  "steps_per_s": round(rate), "vs_reference": round(rate / ref, 2), "target": 200_000,
                  "meets_target": rate >= 200_000, "load_avg": load()})

    reach = UR5ReachEnv(continuous=True)
    reach_ms = 1e3 / steps_per_second(reach, 1000)
    reach.close()
    emit({"bench": "meat_hook_env", "env": "UR5ReachContinuous-v0 (reference)", "mode": "single",
          "ms_per_step": round(reach_ms, 3), "load_avg": load()})
    paths = expert_data.expert_paths()
    for n in N_SETS:
        env = mhu.UR5MeatHookEnv(viapoints=n)
        random_ms = 1e3 / steps_per_second(env, 1000)
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            result = mhe.replay(env, paths)
            best = min(best, (time.perf_counter() - start) / result["steps"].sum())
        env.close()
        for mode, ms in (("random actions", random_ms), ("expert replay", best * 1e3)):
            emit({"bench": "meat_hook_env", "env": "UR5MeatHook-v0", "viapoints": n, "mode": mode,
                  "ms_per_step": round(float(ms), 3), "target_ms": 1.5, "meets_target": bool(ms <= 1.5),
                  "load_avg": load()})

    for env in (mhe.TCPMeatHookEnv(viapoints=4), mhu.UR5MeatHookEnv(viapoints=4)):
        result = mhe.replay(env, paths)
        env.close()
        emit({"bench": "meat_hook_replay", "env": type(env).__name__, "demonstrations": len(paths),
              "success_rate": float(result["success"].mean()), "target": 0.95,
              "meets_target": bool(result["success"].mean() >= 0.95), "steps": result["steps"].tolist(),
              "final_distance_mm": np.round(result["final_distance"] * 1e3, 1).tolist(),
              "contacts": int(result["contacts"].sum())})


if __name__ == "__main__":
    main()

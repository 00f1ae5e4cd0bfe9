"""Chapter 11: speed of the meat-hook environments and the expert replay (:mod:`irl_course.robot.envs.meat_hook`).

Targets (issue 16; a shared CPU makes every rate a noisy lower bound, so each record carries the load average
and the chapter-10 reach env's rate measured in the same run, for scale):

* ``irl_course/MeatHook-v0`` (TCP simulation): >= 20k env steps/s single at N = 100 viapoints;
* ``BatchedTCPMeatHook``: >= 200k env steps/s;
* ``irl_course/UR5MeatHook-v0`` (PyBullet UR5 with the meat): <= 1.5 ms per env step;
* the scripted expert replay succeeds on >= 95 % of the demonstrations in both envs.

Single-env rates are best-of-3 over a fixed set of random actions (episodes reset inside the timed loop);
the UR5 is also timed along the demonstrations (the replay), the motion it is built for.

    python -m benchmarks meat_hook
"""

from __future__ import annotations

import os
import time

import numpy as np

from benchmarks._common import emit, time_per_call
from benchmarks.bench_envs import steps_per_second
from irl_course.robot.envs import meat_hook as mh

N_SETS = (2, 4, 100)


def load() -> float:
    return round(os.getloadavg()[0], 2)


def main() -> None:
    from irl_course.robot.envs.tcp_sim import TCPReachEnv
    from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

    reach_rate = steps_per_second(TCPReachEnv(continuous=True), 20_000)
    emit({"bench": "meat_hook_env", "env": "TCPReachContinuous-v0 (reference)", "mode": "single",
          "steps_per_s": round(reach_rate), "load_avg": load()})
    for n in N_SETS:
        rate = steps_per_second(mh.TCPMeatHookEnv(viapoints=n), 20_000)
        emit({"bench": "meat_hook_env", "env": "MeatHook-v0", "viapoints": n, "mode": "single",
              "steps_per_s": round(rate), "target": 20_000, "meets_target": rate >= 20_000, "load_avg": load()})

    rng = np.random.default_rng(0)
    for n in N_SETS:
        for envs in (256, 4096):
            batch = mh.BatchedTCPMeatHook(envs, viapoints=n)
            batch.reset(seed=0)
            actions = rng.uniform(-0.02, 0.02, (envs, 3))
            sec = time_per_call(lambda: batch.step(actions), min_time=0.3, repeats=3)
            emit({"bench": "meat_hook_env", "env": "MeatHook-v0", "viapoints": n, "mode": f"BatchedTCPMeatHook({envs})",
                  "steps_per_s": round(envs / sec), "target": 200_000, "meets_target": envs / sec >= 200_000,
                  "load_avg": load()})

    reach = UR5ReachEnv(continuous=True)
    reach_ms = 1e3 / steps_per_second(reach, 1000)
    reach.close()
    emit({"bench": "meat_hook_env", "env": "UR5ReachContinuous-v0 (reference)", "mode": "single",
          "ms_per_step": round(reach_ms, 3), "load_avg": load()})
    paths = mh.expert_paths()
    for n in N_SETS:
        env = mh.UR5MeatHookEnv(viapoints=n)
        random_ms = 1e3 / steps_per_second(env, 1000)
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            result = mh.replay(env, paths)
            best = min(best, (time.perf_counter() - start) / result["steps"].sum())
        env.close()
        for mode, ms in (("random actions", random_ms), ("expert replay", best * 1e3)):
            emit({"bench": "meat_hook_env", "env": "UR5MeatHook-v0", "viapoints": n, "mode": mode,
                  "ms_per_step": round(float(ms), 3), "target_ms": 1.5, "meets_target": bool(ms <= 1.5),
                  "load_avg": load()})

    for env in (mh.TCPMeatHookEnv(viapoints=4), mh.UR5MeatHookEnv(viapoints=4)):
        result = mh.replay(env, paths)
        env.close()
        emit({"bench": "meat_hook_replay", "env": type(env).__name__, "demonstrations": len(paths),
              "success_rate": float(result["success"].mean()), "target": 0.95,
              "meets_target": bool(result["success"].mean() >= 0.95), "steps": result["steps"].tolist(),
              "final_distance_mm": np.round(result["final_distance"] * 1e3, 1).tolist(),
              "contacts": int(result["contacts"].sum())})


if __name__ == "__main__":
    main()

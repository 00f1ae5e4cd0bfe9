"""Chapter 10: speed of the simulation environments, IK accuracy, and numpy FK vs PyBullet.

Targets (from the course brief; measured on a shared CPU, so the rates are noisy lower bounds):

* TCP simulation: >= 20k env steps/s single, >= 200k env steps/s batched;
* PyBullet UR5 reach: <= 1.5 ms per env step including IK (and, in the ``substeps=4`` row, dynamics steps);
* numpy FK vs PyBullet link frames: <= 1e-6 m;  IK error <= 1 mm across the reachable workspace.

Rates are best-of-3 over a fixed set of random actions (episodes reset inside the timed loop).

    python -m benchmarks envs
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks._common import emit, time_per_call
from irl_course.robot.envs import ur5_kinematics as kin
from irl_course.robot.envs.core import Workspace


def steps_per_second(env, n: int, *, seed: int = 0, repeats: int = 3) -> float:
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n)]
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        start = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        best = max(best, n / (time.perf_counter() - start))
    return best


def main() -> None:
    from irl_course.robot.envs.pymunk_rack import PymunkRackEnv
    from irl_course.robot.envs.tcp_sim import BatchedTCPReach, TCPReachEnv, TCPReachVectorEnv
    from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

    for continuous in (False, True):
        name = "TCPReachContinuous-v0" if continuous else "TCPReach-v0"
        rate = steps_per_second(TCPReachEnv(continuous=continuous), 20_000)
        emit({"bench": "env_steps", "env": name, "mode": "single", "steps_per_s": round(rate), "target": 20_000,
              "meets_target": rate >= 20_000})
    rng = np.random.default_rng(0)
    for n in (256, 4096):
        batch = BatchedTCPReach(n)
        batch.reset(seed=0)
        actions = rng.integers(0, 6, n)
        sec = time_per_call(lambda: batch.step(actions), min_time=0.3, repeats=3)
        emit({"bench": "env_steps", "env": "TCPReach-v0", "mode": f"BatchedTCPReach({n})",
              "steps_per_s": round(n / sec), "target": 200_000, "meets_target": n / sec >= 200_000})
    vec = TCPReachVectorEnv(4096)
    vec.reset(seed=0)
    sec = time_per_call(lambda: vec.step(actions), min_time=0.3, repeats=3)
    emit({"bench": "env_steps", "env": "TCPReach-v0", "mode": "TCPReachVectorEnv(4096)",
          "steps_per_s": round(4096 / sec)})

    for substeps in (0, 4):
        for continuous in (False, True):
            env = UR5ReachEnv(continuous=continuous, substeps=substeps)
            rate = steps_per_second(env, 1000)
            env.close()
            emit({"bench": "env_steps", "env": "UR5ReachContinuous-v0" if continuous else "UR5Reach-v0",
                  "mode": "single", "substeps": substeps, "steps_per_s": round(rate),
                  "ms_per_step": round(1e3 / rate, 3), "target_ms": 1.5, "meets_target": 1e3 / rate <= 1.5})
    rate = steps_per_second(PymunkRackEnv(), 3000)
    emit({"bench": "env_steps", "env": "PymunkRack-v0", "mode": "single", "steps_per_s": round(rate)})

    # IK over the workspace the envs use: from HOME (cold) and from the previous solution (warm, as in a step)
    ws = Workspace()
    targets = np.stack([ws.sample(rng) for _ in range(300)])
    start = time.perf_counter()
    cold = np.array([kin.inverse_kinematics(t, kin.HOME)[1] for t in targets])
    cold_ms = (time.perf_counter() - start) / len(targets) * 1e3
    q, warm = kin.HOME.copy(), []
    path = targets[0] + np.cumsum(rng.uniform(-0.02, 0.02, (300, 3)), axis=0)
    path = ws.project(path)
    start = time.perf_counter()
    for t in path:
        q, e = kin.inverse_kinematics(t, q)
        warm.append(e)
    warm_ms = (time.perf_counter() - start) / len(path) * 1e3
    cases = (("cold start from HOME", cold, cold_ms), ("warm start along a random walk", np.array(warm), warm_ms))
    for label, errs, ms in cases:
        emit({"bench": "ik_error", "case": label, "targets": len(errs), "max_mm": float(errs.max() * 1e3),
              "median_mm": float(np.median(errs) * 1e3), "p99_mm": float(np.quantile(errs, 0.99) * 1e3),
              "share_within_1mm": float(np.mean(errs <= 1e-3)), "ms_per_solve": round(ms, 3), "target_mm": 1.0})

    env = UR5ReachEnv()
    worst_p, worst_r = 0.0, 0.0
    for qq in rng.uniform(-np.pi, np.pi, (200, 6)):
        env.robot._set_joints(qq)
        worst_p = max(worst_p, float(np.abs(env.robot.link_positions() - kin.link_frames(qq)[:, :3, 3]).max()))
        worst_r = max(worst_r, float(np.abs(env.robot.flange_orientation() - kin.forward_kinematics(qq)[:3, :3]).max()))
    env.close()
    emit({"bench": "fk_vs_pybullet", "configs": 200, "max_position_error_m": worst_p,
          "max_rotation_entry_error": worst_r, "target_m": 1e-6, "meets_target": worst_p <= 1e-6})


if __name__ == "__main__":
    main()

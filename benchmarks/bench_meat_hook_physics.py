"""Chapter 11: the physical UR5 stage (:mod:`irl_course.robot.envs.meat_hook_physics`) - speed and success.

Targets (a shared CPU makes every time a noisy upper bound; each record carries the load average):

* one 240 Hz substep (``stepSimulation`` of the arm carrying the meat, and of the meat settling on the hook)
  <= 1 ms; the whole env step (IK, 24 substeps, joint sensors, contact query) is timed too, per substep;
* the ProMP's and the planner's TCP paths from the protocol's unseen starts (20 per seed) hang the meat in
  >= 90 % of the episodes;
* ``irl_course/UR5MeatHookJoint-v0``: env steps per second (random joint moves, resets included).

    python -m benchmarks meat_hook_physics            # 5 seeds x 20 starts per method
    IRL_COURSE_QUICK=1 python -m benchmarks meat_hook_physics   # 1 seed

A learner in joint space (:func:`joint_ppo`): the course's PPO (:func:`irl_course.deep.ppo.ppo`) on
``UR5MeatHookJoint-v0`` with the hand-made reward, unit actions (``RescaleAction`` to [-1, 1]^6), normalised
observations and rewards and the capstone's ``rl_ppo`` settings, measured on the protocol's 20 unseen starts,
in the kinematic joint env and on the motor-driven arm (``PhysicalJointMeatHookEnv``):

    python -m benchmarks.bench_meat_hook_physics ppo STEPS SEED [joints] [shaping]
"""

from __future__ import annotations

import os
import time

import numpy as np
import pybullet as pb

from benchmarks._common import emit
from benchmarks.bench_envs import steps_per_second
from irl_course.capstone import demonstrations as expert_data
from irl_course.capstone.physics_stage import method_paths, physical_measures
from irl_course.robot.envs import meat_hook_physics as mhp
from irl_course.robot.envs.meat_hook_env import ExpertReplay
from irl_course.robot.envs.ur5_joint_env import UR5MeatHookJointEnv
from irl_course.utils.runmode import quick_mode

TARGET_SUBSTEP_MS = 1.0
TARGET_SUCCESS = 0.9


def load() -> float:
    return round(os.getloadavg()[0], 2)


def substep_times(n: int = 2000) -> dict:
    """ms per ``stepSimulation``: the arm holding still with the meat grasped (carrying), the meat
    settling on the hook after a demonstration (contacts), and one env step's work per substep."""
    env = mhp.PhysicalMeatHookEnv()
    robot = env.robot
    path = expert_data.expert_paths()[0]
    out = {}
    try:
        env.reset(options={"start": env.task.workspace.project(path[0])})
        t0 = time.perf_counter()
        for _ in range(n):
            pb.stepSimulation(physicsClientId=robot.cid)
        out["carrying"] = 1e3 * (time.perf_counter() - t0) / n
        policy = ExpertReplay(path)
        obs, _ = env.reset(options={"start": env.task.workspace.project(path[0])})
        t0, steps, done = time.perf_counter(), 0, False
        while not done and steps < len(path) - 1:
            obs, _, done, _, _ = env.step(policy(obs))
            steps += 1
        out["env_step_per_substep"] = 1e3 * (time.perf_counter() - t0) / (steps * robot.substeps)
        robot.release()
        t0 = time.perf_counter()
        for _ in range(n):
            pb.stepSimulation(physicsClientId=robot.cid)
        out["on_the_hook"] = 1e3 * (time.perf_counter() - t0) / n
    finally:
        env.close()
    return out


def joint_env_rate(n: int = 5000, seed: int = 0) -> float:
    """Env steps per second of ``UR5MeatHookJoint-v0`` under random actions (best of 3, ``bench_envs``'s timer)."""
    return steps_per_second(UR5MeatHookJointEnv(), n, seed=seed)


def main() -> None:
    best = {}
    for _ in range(3):                       # best of 3: the load only ever makes a step slower
        for k, v in substep_times().items():
            best[k] = min(best.get(k, np.inf), v)
    for k, v in best.items():
        emit({"bench": "meat_hook_physics", "what": f"substep ms ({k})", "ms": round(v, 4),
              "target": TARGET_SUBSTEP_MS if k != "env_step_per_substep" else None,
              "meets_target": bool(v <= TARGET_SUBSTEP_MS), "threads": "1 process", "load_avg": load()})
    emit({"bench": "meat_hook_physics", "what": "UR5MeatHookJoint-v0 steps/s",
          "steps_per_s": round(joint_env_rate()), "load_avg": load()})
    seeds = range(1 if quick_mode() else 5)
    for method in ("promp", "rl_planner"):
        rows = []
        for seed in seeds:
            paths, tcp_success = method_paths(method, 2, seed)
            m = physical_measures(paths=paths)
            rows.append(m)
            reasons = sorted({r for r in m["physical_episodes"]["reason"] if r})
            emit({"bench": "meat_hook_physics", "method": method, "seed": seed, "starts": len(paths),
                  "tcp_success_rate": float(np.mean(tcp_success)),
                  "physical_success_rate": m["physical_success_rate"],
                  "tracking_error_mm": round(m["tracking_error_mm"], 3),
                  "physical_contact_rate": m["physical_contact_rate"],
                  "seconds_per_episode": round(m["physical_seconds"], 3), "failure_reasons": reasons,
                  "load_avg": load()})
        rate = float(np.mean([r["physical_success_rate"] for r in rows]))
        emit({"bench": "meat_hook_physics", "method": method, "seeds": len(rows), "episodes": 20 * len(rows),
              "physical_success_rate": rate, "target": TARGET_SUCCESS, "meets_target": rate >= TARGET_SUCCESS,
              "tracking_error_mm": round(float(np.mean([r["tracking_error_mm"] for r in rows])), 3)})


def joint_ppo(total_steps: int = 200_000, seed: int = 0, *, joint_observation: bool = False,
              shaping: bool = False) -> dict:
    """PPO in joint space (module docstring); ``joint_observation`` appends the joint angles to the
    observation, ``shaping`` pays the viapoint terms as improvements (the capstone's potential-based
    ``RunningMinimumShaping``). Returns the success rate and mean final distance of the deterministic
    policy from the 20 unseen starts of ``seed``, and the training's episodes' success curve."""
    import gymnasium as gym

    from irl_course.capstone.methods.ppo import PPO_SETTINGS, RunningMinimumShaping, SuccessLog
    from irl_course.capstone.protocol import evaluation_starts
    from irl_course.deep.ppo import ppo

    settings = {**PPO_SETTINGS, "device": "cpu"}

    def make():
        unit = np.ones(6, dtype=np.float32)
        return gym.wrappers.RescaleAction(UR5MeatHookJointEnv(joint_observation=joint_observation), -unit, unit)

    envs = gym.vector.SyncVectorEnv([make] * settings["n_envs"], autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
    task = envs.envs[0].unwrapped.task
    if shaping:
        envs = RunningMinimumShaping(envs, task.weights, task.n, settings["gamma"])
    envs = SuccessLog(envs)
    envs.reset(seed=seed)
    t0 = time.perf_counter()
    result = ppo(envs, total_steps=int(total_steps), seed=seed, progress=False, **settings)
    seconds = time.perf_counter() - t0
    env = make()
    success, final = [], []
    for start in evaluation_starts(seed):
        obs, _ = env.reset(options={"start": start})
        done = trunc = False
        while not (done or trunc):
            obs, _, done, trunc, info = env.step(result.policy(obs, deterministic=True))
        success.append(bool(done))
        final.append(float(info["distance"]))
    from irl_course.robot.envs.ur5_joint_env import JOINT_STEP

    physical = physical_measures(policy=lambda obs: JOINT_STEP * result.policy(obs, deterministic=True),
                                 starts=evaluation_starts(seed), joint_space=True, joint_observation=joint_observation)
    return {"bench": "meat_hook_joint_ppo", "total_steps": int(total_steps), "seed": seed,
            "joint_observation": joint_observation, "shaping": shaping, "train_seconds": round(seconds, 1),
            "eval_success_rate": float(np.mean(success)), "eval_final_distance_m": round(float(np.mean(final)), 4),
            "physical_success_rate": physical["physical_success_rate"],
            "physical_tracking_error_mm": round(physical["tracking_error_mm"], 3),
            "physical_failures": sorted({r for r in physical["physical_episodes"]["reason"] if r}),
            "training_curve": envs.curve(10), "load_avg": load()}


if __name__ == "__main__":
    import sys

    if sys.argv[1:2] == ["ppo"]:
        emit(joint_ppo(int(sys.argv[2]), int(sys.argv[3]), joint_observation="joints" in sys.argv[4:],
                       shaping="shaping" in sys.argv[4:]))
    else:
        main()

"""The physical UR5 stage of chapter 11: a method's TCP paths (or its policy) run on the motor-driven UR5
that picks the meat, carries it, and hangs it on the hook (:mod:`~irl_course.robot.envs.meat_hook_physics`).

The kinematic UR5 stage (:mod:`~irl_course.capstone.methods.transfer`) succeeds wherever the TCP simulation
does, by construction. Here the arm follows the path by its joint motors (240 Hz, the URDF's effort and
velocity limits), the meat is a free body picked by a constraint, and success is the physical one: 2 s
after the release the meat's loop is on the hook, at rest, off the table. :func:`physical_measures` adds
to the protocol's measures:

* ``physical_success_rate`` - the fraction of episodes whose meat hangs on the hook;
* ``tracking_error_mm`` - the mean distance between the commanded and the measured TCP, per env step;
* ``physical_contact_rate`` - episodes with any contact of arm or meat with the scene (or the arm itself);
* ``physical_seconds`` - wall-clock seconds per episode (``physical_sim_seconds``: simulated seconds);
* ``physical_episodes`` - the per-episode lists, with each failure's reason.
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from irl_course.capstone.protocol import GAMMA, N_EVAL, evaluate_paths, evaluation_starts, rollout_policy
from irl_course.robot.envs.meat_hook_physics import (
    SETTLE_SECONDS,
    PhysicalJointMeatHookEnv,
    PhysicalMeatHookEnv,
    physical_episode,
)

PHYSICAL_METHODS = ("rl_planner", "promp", "bc")


def physical_measures(paths: Sequence[np.ndarray] | None = None, policy: Callable | None = None, starts=None,
                      viapoints=2, *, joint_space: bool = False, joint_observation: bool = False,
                      settle_seconds: float = SETTLE_SECONDS) -> dict:
    """Run TCP ``paths`` (each from its own first point) or an ``obs -> action`` ``policy`` (from each of
    ``starts``, default :func:`~irl_course.capstone.protocol.evaluation_starts` of seed 0) on the physical
    UR5, one :func:`~irl_course.robot.envs.meat_hook_physics.physical_episode` each, and summarise them
    (module docstring). ``joint_space``: the policy plays joint moves (rad), as in ``UR5MeatHookJoint-v0``
    (with ``joint_observation``, its observation ends with the joints), on
    :class:`~irl_course.robot.envs.meat_hook_physics.PhysicalJointMeatHookEnv`."""
    if (paths is None) == (policy is None):
        raise ValueError("give either paths (TCP paths to track) or policy (an obs -> action callable), not both")
    if policy is not None and not callable(policy):
        raise ValueError(f"policy must be an obs -> action callable, got {type(policy).__name__}")
    if paths is not None:
        items = [(np.asarray(p, dtype=float), None) for p in paths]
    else:
        starts = evaluation_starts(0, N_EVAL, viapoints) if starts is None else np.asarray(starts, dtype=float)
        if starts.ndim != 2 or starts.shape[1] != 3:
            raise ValueError(f"starts must be an (n, 3) array of points in metres, got shape {starts.shape}")
        items = [(policy, s) for s in starts]
    if not items:
        raise ValueError("no episodes to run: give at least one path or start")
    if joint_space and paths is not None:
        raise ValueError("joint_space runs a joint-space policy; TCP paths are tracked by the TCP env")
    env = (PhysicalJointMeatHookEnv(viapoints=viapoints, joint_observation=joint_observation) if joint_space
           else PhysicalMeatHookEnv(viapoints=viapoints))
    try:
        episodes = [physical_episode(what, start, env=env, settle_seconds=settle_seconds) for what, start in items]
    finally:
        env.close()
    rows = {k: [e[k] for e in episodes] for k in ("physical_success", "reason", "kinematic_success",
                                                  "tracking_error_mm", "max_tracking_error_mm", "contacts",
                                                  "seconds", "sim_seconds")}
    return {"physical_success_rate": float(np.mean(rows["physical_success"])),
            "tracking_error_mm": float(np.mean(rows["tracking_error_mm"])),
            "physical_contact_rate": float(np.mean([c > 0 for c in rows["contacts"]])),
            "physical_contact_steps": float(np.mean(rows["contacts"])),
            "physical_seconds": float(np.mean(rows["seconds"])),
            "physical_sim_seconds": float(np.mean(rows["sim_seconds"])),
            "physical_episodes": rows}


def method_paths(method: str, viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, weights=None, **plan_kwargs):
    """A method's TCP paths and TCP-simulation success flags from the protocol's evaluation starts, as the
    kinematic UR5 stage makes them (:func:`~irl_course.capstone.methods.transfer.run_transfer`):
    ``"rl_planner"`` (the planner under ``weights``, default the hand-made reward) or ``"promp"``."""
    from irl_course.capstone.demonstrations import expert_paths
    from irl_course.capstone.planner import plan_paths
    from irl_course.robot.envs.meat_hook_task import MeatHookTask, baseline_weights
    from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp

    task = MeatHookTask(viapoints)
    starts = evaluation_starts(seed, n_eval, viapoints)
    if method == "rl_planner":
        w = baseline_weights(task.n) if weights is None else task.check_weights(weights)
        plan = plan_paths(task, starts, w, gamma=GAMMA, seed=seed, **plan_kwargs)
        return [plan.path(i) for i in range(len(starts))], np.asarray(plan.success, dtype=bool)
    if method == "promp":
        return rollout_policy(ProMPPolicy(fit_promp(expert_paths()), task.goal), starts, viapoints)
    raise ValueError(f"method_paths takes 'rl_planner' or 'promp', got {method!r}")


def run_physical(method: str = "rl_planner", viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, weights=None,
                 **kwargs) -> dict:
    """One cell of the physical stage: ``method``'s result from the evaluation starts of ``seed``, measured in
    the TCP simulation (the protocol's measures) and on the physical UR5 (:func:`physical_measures`).

    ``"rl_planner"`` and ``"promp"`` give TCP paths, tracked by the arm; ``"bc"`` gives a policy, trained on
    the demonstrations (``kwargs``: ``epochs``, ``hidden``) and run in closed loop on the physical UR5 from
    the same starts. ``kwargs`` go to the planner for ``"rl_planner"``."""
    if method not in PHYSICAL_METHODS:
        raise ValueError(f"the physical stage takes method one of {PHYSICAL_METHODS}, got {method!r}")
    t0 = time.perf_counter()
    if method == "bc":
        from irl_course.capstone.demonstrations import expert_paths
        from irl_course.capstone.protocol import measure_policy
        from irl_course.irl.bc import behaviour_cloning
        from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv, demonstrations_to_trajectories

        expert = demonstrations_to_trajectories(expert_paths(), viapoints)
        res = behaviour_cloning(expert, TCPMeatHookEnv(viapoints=viapoints), seed=seed,
                                epochs=kwargs.pop("epochs", 200), hidden=kwargs.pop("hidden", (64, 64)))
        if kwargs:
            raise ValueError(f"unknown settings for bc: {sorted(kwargs)}")
        starts = evaluation_starts(seed, n_eval, viapoints)
        out = measure_policy(res.policy, starts, viapoints)
        t1 = time.perf_counter()
        out.update(physical_measures(policy=res.policy, starts=starts, viapoints=viapoints))
    else:
        paths, success = method_paths(method, viapoints, seed, n_eval=n_eval, weights=weights, **kwargs)
        out = evaluate_paths(paths, success)
        t1 = time.perf_counter()
        out.update(physical_measures(paths=paths, viapoints=viapoints))
    out.update(method=method, stage="ur5_physics", train_seconds=t1 - t0, physical_stage_seconds=time.perf_counter() - t1)
    return out

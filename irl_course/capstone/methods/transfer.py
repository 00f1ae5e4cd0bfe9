"""A TCP-simulation result carried to the PyBullet UR5 (thesis §7.4): the paths of a method replayed on the arm."""

from __future__ import annotations

import time

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.planner import plan_paths
from irl_course.capstone.protocol import GAMMA, N_EVAL, evaluate_paths, evaluation_starts, rollout_policy, ur5_replay
from irl_course.robot.envs.meat_hook_task import MeatHookTask, baseline_weights
from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp


def run_transfer(method: str = "rl_planner", viapoints=2, seed: int = 0, *, weights=None, n_eval: int = N_EVAL,
                 **plan_kwargs) -> dict:
    """A TCP-simulation result carried to the PyBullet UR5: the paths of ``method`` (``"rl_planner"`` under
    ``weights``, default the hand-made reward - pass a learned w for an IRL method's reward - or ``"promp"``)
    from the evaluation starts, measured in the TCP simulation and then replayed on the UR5."""
    if plan_kwargs.get("speed", "step") != "step":
        raise ValueError("run_transfer replays paths of 0.02 m steps on the UR5 (ExpertReplay); plan with "
                         f"speed='step', not {plan_kwargs['speed']!r}")
    task = MeatHookTask(viapoints)
    starts = evaluation_starts(seed, n_eval, viapoints)
    t0 = time.perf_counter()
    if method == "rl_planner":
        w = baseline_weights(task.n) if weights is None else task.check_weights(weights)
        plan = plan_paths(task, starts, w, gamma=GAMMA, seed=seed, **plan_kwargs)
        paths, success = [plan.path(i) for i in range(len(starts))], plan.success
    elif method == "promp":
        paths, success = rollout_policy(ProMPPolicy(fit_promp(expert_paths()), task.goal), starts, viapoints)
    else:
        raise ValueError(f"run_transfer takes method 'rl_planner' or 'promp' (paths of 0.02 m steps), got {method!r}")
    t1 = time.perf_counter()
    out = evaluate_paths(paths, success, goal=task.goal)
    t2 = time.perf_counter()
    out.update(ur5_replay(paths, viapoints))
    out.update(method=method, stage="ur5", train_seconds=t1 - t0, ur5_seconds=time.perf_counter() - t2)
    return out

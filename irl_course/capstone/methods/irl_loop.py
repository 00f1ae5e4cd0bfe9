"""LP IRL (thesis Algorithm 4) and apprenticeship learning (Algorithm 5: projection, max-margin) on the meat hook,
with a solver in the loop: the planner (an optimal agent under each reward) or a learner (Algorithm 7).

The expert's feature expectations mu_E (Eq. 3.29 in the env's convention,
:func:`~irl_course.robot.envs.meat_hook_task.meat_hook_feature_expectations`) come from one of three sources
(``mu_source``): ``"demos"`` - the average of the 10 demonstrations' own mu (the estimator of Eq. 3.29);
``"time_average"`` - mu of the thesis's "expected trajectory", the demonstrations averaged step by step,
which passes below the hook-top viapoint (Fig. 8.14); ``"dtw"`` - mu of the average after dynamic time
warping. The policies of the loop are measured from the demonstrations' starts
(:func:`~irl_course.capstone.protocol.training_starts`) so that their mu and mu_E are comparable.
"""

from __future__ import annotations

import time

import numpy as np

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.methods.ddpg import ddpg_solver, policy_feature_expectations, run_rl_ddpg
from irl_course.capstone.methods.planner import _model_steps, plan_feature_expectations, planner_solver, run_rl_planner
from irl_course.capstone.protocol import GAMMA, N_EVAL, training_starts
from irl_course.robot import trajectory_metrics as tm
from irl_course.robot.envs.meat_hook_env import demonstrations_to_trajectories
from irl_course.robot.envs.meat_hook_task import MeatHookTask, meat_hook_feature_expectations

MU_SOURCES = ("demos", "time_average", "dtw")


def expert_feature_expectations(viapoints=2, *, gamma: float = GAMMA, source: str = "demos") -> np.ndarray:
    """mu_E (N + 1,) of the expert for one of :data:`MU_SOURCES` (module docstring)."""
    demos = expert_paths()
    if source == "demos":
        paths = demos
    elif source in ("time_average", "dtw"):
        align = None if source == "time_average" else "dtw"
        avg = tm.average_trajectory(demos, align=align, n_points=tm.THESIS_HORIZON)
        paths = [tm.resample_by_arclength(avg, 0.02)]       # one path of 0.02 m steps, as the demos are
    else:
        raise ValueError(f"source must be one of {MU_SOURCES}, got {source!r}")
    n = len(MeatHookTask(viapoints).viapoints)
    return meat_hook_feature_expectations(demonstrations_to_trajectories(paths, viapoints), n, gamma)



def run_irl(method: str = "lp_irl", viapoints=2, seed: int = 0, *, mu_source: str = "demos", irl_iterations: int = 8,
            n_eval: int = N_EVAL, progress: bool | None = False, solver: str = "planner", ddpg_steps: int = 30_000,
            network: str = "thesis", ppo_steps: int | None = None, lp_pick: str = "last", **plan_kwargs) -> dict:
    """LP IRL (Algorithm 4) or apprenticeship learning (Algorithm 5, ``"projection"`` / ``"max_margin"``)
    with a solver in the loop, then the final reward's behaviour measured on unseen starts.
    ``solver="planner"``: the trajectory optimiser (what an optimal agent does under each reward);
    ``"ddpg"``: a DDPG agent trained ``ddpg_steps`` steps per reward with the ``network`` of
    :data:`DDPG_NETWORKS` (the thesis's Algorithm 7), and the final policy is one more DDPG run;
    ``"ppo"``: the same with the configured PPO learner (:mod:`~irl_course.capstone.methods.ppo`,
    ``ppo_steps`` per reward, default its full budget).
    ``lp_pick`` (LP IRL only): ``"last"`` returns the last LP iterate, as Algorithm 4 does; ``"nearest"``
    returns the iterate whose solved policy came closest to the expert, min_i ||mu(pi_{w_i}) - mu_E||
    (the rule apprenticeship learning uses to pick its policy; it costs one more evaluation, of the last
    iterate's policy). Seen in the grid: once every policy in the LP's set is near the expert, an LP step can
    flip the goal weight positive for one iteration, and with "last" a run that ends there fails.
    Adds the learned weights per iteration (``weights_history``) and the final ``weights`` (unit length)."""
    from irl_course.irl.apprenticeship import apprenticeship
    from irl_course.irl.lp_irl import lp_irl_sampled

    if method not in ("lp_irl", "projection", "max_margin"):
        raise ValueError(f"method must be 'lp_irl', 'projection' or 'max_margin', got {method!r}")
    if solver not in ("planner", "ddpg", "ppo"):
        raise ValueError(f"solver must be 'planner', 'ddpg' or 'ppo', got {solver!r}")
    if lp_pick not in ("last", "nearest"):
        raise ValueError(f"lp_pick must be 'last' or 'nearest', got {lp_pick!r}")
    if lp_pick != "last" and method != "lp_irl":
        raise ValueError("lp_pick applies to LP IRL only (apprenticeship learning picks its own policy)")
    if solver != "planner" and plan_kwargs:
        raise ValueError(f"planner settings {sorted(plan_kwargs)} make no sense with solver={solver!r}")
    mu_E = expert_feature_expectations(viapoints, source=mu_source)
    if solver == "planner":
        solve, evaluate = planner_solver(viapoints, seed=seed, **plan_kwargs), plan_feature_expectations
    elif solver == "ddpg":
        solve = ddpg_solver(viapoints, seed=seed, total_steps=ddpg_steps, network=network)
        evaluate = lambda policy: policy_feature_expectations(policy, viapoints)  # noqa: E731
    else:
        from irl_course.capstone.methods.ppo import default_steps, ppo_solver

        ppo_steps = default_steps() if ppo_steps is None else int(ppo_steps)
        solve = ppo_solver(viapoints, seed=seed, total_steps=ppo_steps)
        evaluate = lambda policy: policy_feature_expectations(policy, viapoints)  # noqa: E731
    t0 = time.perf_counter()
    if method == "lp_irl":
        res = lp_irl_sampled(None, None, mu_E, solver=solve, evaluate=evaluate,
                             iterations=irl_iterations, gamma=GAMMA, seed=seed, progress=progress)
        w, history, mus = res.w, res.history["w"], res.history["mu"]
        if lp_pick == "nearest":
            # candidates: w_i and the mu of the policy solved for it (mus[i + 1]); the last iterate's policy
            # is LP IRL's returned one, evaluated here
            cand_mu = np.vstack([mus[1:], np.asarray(evaluate(res.policy), dtype=float)[None]])
            pick_distances = np.linalg.norm(cand_mu - mu_E, axis=1)
            w = history[int(np.argmin(pick_distances))]
    else:
        res = apprenticeship(None, None, mu_E, solver=solve, evaluate=evaluate, method=method,
                             iterations=irl_iterations, gamma=GAMMA, seed=seed, progress=progress)
        # Abbeel & Ng return a mixture of policies; we run the one the mixture weighs most, under the
        # reward it was solved for (pi_0's is the random unit w the loop starts from)
        w = res.history["solved_for"][int(np.argmax(res.mixture))]
        history, mus = res.history["w"], res.mus
    seconds = time.perf_counter() - t0
    w = np.asarray(w, dtype=float)
    w_unit = w / max(np.linalg.norm(w), 1e-12)
    solves = len(history) + 1
    if solver == "planner":
        out = run_rl_planner(viapoints, seed, n_eval=n_eval, weights=w_unit, **plan_kwargs)
        steps_per_solve = _model_steps(plan_kwargs, len(training_starts()))
    elif solver == "ddpg":
        out = run_rl_ddpg(viapoints, seed, total_steps=ddpg_steps, network=network, n_eval=n_eval, weights=w_unit)
        out["network"] = f"DDPG {network} in the loop"
        steps_per_solve = ddpg_steps
    else:
        from irl_course.capstone.methods.ppo import run_rl_ppo

        out = run_rl_ppo(viapoints, seed, total_steps=ppo_steps, n_eval=n_eval, weights=w_unit)
        out.pop("curve", None)
        out["network"] = "PPO in the loop"
        steps_per_solve = ppo_steps
    if lp_pick != "last":
        out["variant"] = f"{lp_pick} iterate"
        out["lp_pick_distances"] = pick_distances.tolist()    # ||mu(pi_{w_i}) - mu_E|| per iterate w_i
    out.update(method=method, mu_source=mu_source, weights=w_unit.tolist(),
               weights_history=np.asarray(history).tolist(), mu_expert=mu_E.tolist(),
               mu_history=np.asarray(mus).tolist(),
               train_seconds=seconds + out["train_seconds"],
               train_env_steps=solves * steps_per_solve + out["train_env_steps"])
    return out

"""Chapter 11's experiments: learning the meat-hook task from the expert, every result measured.

The thesis (§8.2-8.3, Figs. 8.10-8.16) trained DDPG on a hand-made reward and on rewards found by LP IRL
and apprenticeship learning, and judged the trajectories by eye. Here each experiment is one function of a
viapoint set N (2, 4 or 100, thesis §8.2) and a seed, and returns numbers measured the same way for every
method (:func:`evaluate_paths`): on 20 start states the env draws and the demonstrations never used
(:func:`evaluation_starts`),

* ``success_rate`` - the env's from-above success test at the hook;
* ``frechet`` / ``dtw`` - distance to the nearest demonstration, next to the human spread (how far two
  demonstrations are from each other);
* ``final_distance`` to the hook tip, ``path_length``, ``jerk``, ``steps``;
* what training cost: ``train_env_steps`` (model steps for the planner) and ``train_seconds``.

The methods (:data:`METHODS`):

* ``rl_planner`` - the thesis's hand-made reward -(d_g + sum d_v), optimised by the trajectory optimiser of
  :mod:`~irl_course.robot.path_planner` (what an optimal agent does under that reward);
* ``rl_ddpg`` - the same reward, solved by DDPG with the thesis's small networks (§8.2) or a larger one;
* ``lp_irl`` - sampled LP IRL (thesis Algorithm 4) with the planner in the loop;
* ``projection`` / ``max_margin`` - apprenticeship learning (Algorithm 5), planner in the loop;
* ``gail`` - GAIL on the demonstrations, continuous or discretised as in thesis §8.3
  (:mod:`~irl_course.robot.capstone_gail`);
* ``bc`` - behaviour cloning, the floor every imitation method must beat;
* ``promp`` - a probabilistic movement primitive (:mod:`~irl_course.robot.movement_primitives`), the
  classical learning-from-demonstration answer.

The expert's feature expectations mu_E (Eq. 3.29 in the env's convention,
:func:`~irl_course.robot.envs.meat_hook.meat_hook_feature_expectations`) come from one of three sources
(``mu_source``): ``"demos"`` - the average of the 10 demonstrations' own mu (the estimator of Eq. 3.29);
``"time_average"`` - mu of the thesis's "expected trajectory", the demonstrations averaged step by step,
which passes below the hook-top viapoint (Fig. 8.14); ``"dtw"`` - mu of the average after dynamic time
warping (chapter 11 part 1). The policies of the IRL loop are measured from the demonstrations' starts
(:func:`training_starts`) so that their mu and mu_E are comparable.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from irl_course.robot import trajectory_metrics as tm
from irl_course.robot.envs.meat_hook import (MAX_STEPS, MeatHookTask, TCPMeatHookEnv, baseline_weights,
                                             demonstrations_to_trajectories, expert_paths,
                                             meat_hook_feature_expectations)
from irl_course.robot.path_planner import Plan, plan_paths

GAMMA = 0.99                    # thesis §8.2
EVAL_SEEDS_FROM = 10_000        # evaluation start i of seed s: env.reset(seed=10_000 + 1000 s + i)
N_EVAL = 20
VIAPOINT_SETS = (2, 4, 100)
METHODS = ("rl_planner", "rl_ddpg", "lp_irl", "projection", "max_margin", "gail", "bc", "promp")
MU_SOURCES = ("demos", "time_average", "dtw")
RESULTS_PATH = Path(__file__).resolve().parents[1] / "data" / "capstone_results.json"


# -- starts, expert feature expectations -------------------------------------------------------------------
def evaluation_starts(seed: int = 0, n: int = N_EVAL, viapoints=2) -> np.ndarray:
    """``n`` unseen starts (n, 3): what ``TCPMeatHookEnv.reset(seed=10_000 + 1000 seed + i)`` draws from the
    human start spread (the same starts the ProMP baseline is measured on)."""
    env = TCPMeatHookEnv(viapoints=viapoints)
    out = []
    for i in range(int(n)):
        env.reset(seed=EVAL_SEEDS_FROM + 1000 * int(seed) + i)
        out.append(env.tcp.copy())
    return np.stack(out)


def training_starts() -> np.ndarray:
    """The 10 demonstrations' first points (10, 3): where the IRL loop measures its policies' mu."""
    return np.stack([p[0] for p in expert_paths()])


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


# -- the planner as an IRL solver --------------------------------------------------------------------------
def planner_solver(viapoints=2, starts=None, *, gamma: float = GAMMA, seed: int = 0,
                   **plan_kwargs) -> Callable[[np.ndarray], Plan]:
    """``solver(w) -> Plan`` for the IRL loops: the trajectory optimiser's paths from ``starts`` (default:
    :func:`training_starts`) under the reward w . phi; every call draws fresh CEM samples."""
    task = MeatHookTask(viapoints)
    starts = training_starts() if starts is None else np.asarray(starts, dtype=float)
    calls = [0]

    def solver(w):
        calls[0] += 1
        return plan_paths(task, starts, np.asarray(w, dtype=float), gamma=gamma, seed=seed + 7919 * calls[0],
                          **plan_kwargs)
    return solver


def plan_feature_expectations(plan: Plan) -> np.ndarray:
    """mu of a plan: the mean over its starts of sum_t gamma^t phi(s_{t+1}) (the env's convention)."""
    return plan.mu.mean(axis=0)


# -- measuring a result ------------------------------------------------------------------------------------
def meat_hook_episodes(env, policy: Callable, starts):
    """Play one episode of an ``obs -> action`` policy from each start in a meat-hook env (TCP simulation or
    UR5); yield each episode's TCP path P_0 .. P_end and its last ``info``. A policy with a ``reset()`` method
    has it called before every episode."""
    for start in np.asarray(starts, dtype=float):
        obs, info = env.reset(options={"start": start})
        if hasattr(policy, "reset"):
            policy.reset()
        path, done, trunc = [env.tcp.copy()], False, False
        while not (done or trunc):
            obs, _, done, trunc, info = env.step(np.asarray(policy(obs), dtype=np.float32).reshape(3))
            path.append(env.tcp.copy())
        yield np.stack(path), info


def rollout_policy(policy: Callable, starts, viapoints=2) -> tuple[list[np.ndarray], np.ndarray]:
    """Run an ``obs -> action`` policy in ``TCPMeatHookEnv`` from each start; the paths P_0 .. P_end and
    the success flags."""
    episodes = list(meat_hook_episodes(TCPMeatHookEnv(viapoints=viapoints), policy, starts))
    return [path for path, _ in episodes], np.array([bool(info["is_success"]) for _, info in episodes])


def human_reference() -> dict:
    """The demonstrations measured against each other: median pairwise Fréchet / DTW, a demonstration's
    Fréchet distance to its nearest other one (mean), and their jerk."""
    demos = expert_paths()
    pairs = np.triu_indices(len(demos), k=1)
    fr = tm.human_spread(demos, "frechet")
    return {"human_spread_frechet": float(np.median(fr.matrix[pairs])),
            "human_nearest_frechet": float(fr.nearest.mean()),
            "human_spread_dtw": float(np.median(tm.human_spread(demos, "dtw").matrix[pairs])),
            "human_jerk": float(np.mean([tm.mean_squared_jerk(d, 1.0) for d in demos]))}


def evaluate_paths(paths: Sequence[np.ndarray], success, *, goal=None) -> dict:
    """The chapter's measures of a set of paths (each P_0 .. P_end, metres): means over the paths, and the
    per-path values under ``"episodes"``."""
    demos = expert_paths()
    goal = MeatHookTask(2).goal if goal is None else np.asarray(goal, dtype=float)
    rows = {"success": [bool(s) for s in success],
            "frechet": [tm.nearest_demo(p, demos, "frechet").distance for p in paths],
            "dtw": [tm.nearest_demo(p, demos, "dtw").distance for p in paths],
            "final_distance": [tm.final_distance(p, goal) for p in paths],
            "path_length": [tm.path_length(p) for p in paths],
            "jerk": [tm.mean_squared_jerk(p, 1.0) if len(p) >= 4 else float("nan") for p in paths],
            "steps": [len(p) - 1 for p in paths]}
    out = {"success_rate": float(np.mean(rows["success"]))}
    out.update({k: float(np.mean(v)) for k, v in rows.items() if k != "success"})
    out["episodes"] = {k: [float(x) for x in v] for k, v in rows.items()}
    return out


# -- the experiments ---------------------------------------------------------------------------------------
def run_rl_planner(viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, weights=None, **plan_kwargs) -> dict:
    """The hand-made reward (default: -(d_g + sum d_v), §8.2) optimised by the planner from the
    evaluation starts: how an optimal agent behaves under it."""
    task = MeatHookTask(viapoints)
    w = baseline_weights(task.n) if weights is None else task.check_weights(weights)
    t0 = time.perf_counter()
    plan = plan_paths(task, evaluation_starts(seed, n_eval, viapoints), w, gamma=GAMMA, seed=seed, **plan_kwargs)
    seconds = time.perf_counter() - t0
    out = evaluate_paths([plan.path(i) for i in range(len(plan.returns))], plan.success, goal=task.goal)
    out.update(weights=w.tolist(), train_seconds=seconds, train_env_steps=_model_steps(plan_kwargs, n_eval))
    return out


def _model_steps(plan_kwargs: dict, n_starts: int) -> int:
    """Model steps one plan_paths call may take (starting guesses x population x iterations x T per start, an
    upper bound: episodes that succeed stop early)."""
    import inspect

    defaults = {k: v.default for k, v in inspect.signature(plan_paths).parameters.items()
                if v.default is not inspect.Parameter.empty}
    kw = {**defaults, **plan_kwargs}
    return int(len(kw["inits"]) * kw["population"] * kw["iterations"] * MAX_STEPS * n_starts)


def run_irl(method: str = "lp_irl", viapoints=2, seed: int = 0, *, mu_source: str = "demos", irl_iterations: int = 8,
            n_eval: int = N_EVAL, progress: bool | None = False, solver: str = "planner", ddpg_steps: int = 30_000,
            network: str = "thesis", lp_pick: str = "last", **plan_kwargs) -> dict:
    """LP IRL (Algorithm 4) or apprenticeship learning (Algorithm 5, ``"projection"`` / ``"max_margin"``)
    with a solver in the loop, then the final reward's behaviour measured on unseen starts.
    ``solver="planner"``: the trajectory optimiser (what an optimal agent does under each reward);
    ``"ddpg"``: a DDPG agent trained ``ddpg_steps`` steps per reward with the ``network`` of
    :data:`DDPG_NETWORKS` (the thesis's Algorithm 7), and the final policy is one more DDPG run.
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
    if solver not in ("planner", "ddpg"):
        raise ValueError(f"solver must be 'planner' or 'ddpg', got {solver!r}")
    if lp_pick not in ("last", "nearest"):
        raise ValueError(f"lp_pick must be 'last' or 'nearest', got {lp_pick!r}")
    if lp_pick != "last" and method != "lp_irl":
        raise ValueError("lp_pick applies to LP IRL only (apprenticeship learning picks its own policy)")
    if solver == "ddpg" and plan_kwargs:
        raise ValueError(f"planner settings {sorted(plan_kwargs)} make no sense with solver='ddpg'")
    mu_E = expert_feature_expectations(viapoints, source=mu_source)
    if solver == "planner":
        solve, evaluate = planner_solver(viapoints, seed=seed, **plan_kwargs), plan_feature_expectations
    else:
        solve = ddpg_solver(viapoints, seed=seed, total_steps=ddpg_steps, network=network)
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
    else:
        out = run_rl_ddpg(viapoints, seed, total_steps=ddpg_steps, network=network, n_eval=n_eval, weights=w_unit)
        out["network"] = f"DDPG {network} in the loop"
        steps_per_solve = ddpg_steps
    if lp_pick != "last":
        out["variant"] = f"{lp_pick} iterate"
        out["lp_pick_distances"] = pick_distances.tolist()    # ||mu(pi_{w_i}) - mu_E|| per iterate w_i
    out.update(method=method, mu_source=mu_source, weights=w_unit.tolist(),
               weights_history=np.asarray(history).tolist(), mu_expert=mu_E.tolist(),
               mu_history=np.asarray(mus).tolist(),
               train_seconds=seconds + out["train_seconds"],
               train_env_steps=solves * steps_per_solve + out["train_env_steps"])
    return out


def run_bc(viapoints=2, seed: int = 0, *, epochs: int = 200, hidden=(64, 64), n_eval: int = N_EVAL) -> dict:
    """Behaviour cloning on the demonstrations' (observation, action) pairs (:mod:`~irl_course.irl.bc`)."""
    from irl_course.irl.bc import behaviour_cloning

    expert = demonstrations_to_trajectories(expert_paths(), viapoints)
    t0 = time.perf_counter()
    res = behaviour_cloning(expert, TCPMeatHookEnv(viapoints=viapoints), epochs=epochs, seed=seed, hidden=hidden)
    seconds = time.perf_counter() - t0
    paths, success = rollout_policy(res.policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out = evaluate_paths(paths, success)
    out.update(train_seconds=seconds, train_env_steps=0)
    return out


def run_promp(viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, **fit_kwargs) -> dict:
    """The ProMP baseline (:mod:`~irl_course.robot.movement_primitives`), conditioned on start and hook;
    ``fit_kwargs`` go to ``fit_promp`` (``n_basis``, ``ridge``, ``cov_reg``)."""
    from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp

    t0 = time.perf_counter()
    promp = fit_promp(expert_paths(), **fit_kwargs)
    seconds = time.perf_counter() - t0
    env_goal = MeatHookTask(viapoints).goal
    policy = ProMPPolicy(promp, env_goal)
    paths, success = rollout_policy(policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out = evaluate_paths(paths, success)
    out.update(train_seconds=seconds, train_env_steps=0)
    return out


def run_cell(method: str, viapoints=2, seed: int = 0, stage: str = "tcp", **kwargs) -> dict:
    """One cell of the grid: ``method`` (:data:`METHODS`) x ``viapoints`` x ``seed``, as a JSON-able dict.
    ``stage="ur5"``: the method's TCP paths replayed on the PyBullet UR5 too (:func:`run_transfer`; for
    ``gail``, its policy trained in TCP run on the UR5, ``run_gail(ur5=True)``);
    ``stage="ur5_finetune"`` (``rl_ddpg`` only): pre-trained in TCP, fine-tuned on the UR5 (:func:`run_finetune`)."""
    runners = {"rl_planner": run_rl_planner, "bc": run_bc, "promp": run_promp}
    if stage not in ("tcp", "ur5", "ur5_finetune"):
        raise ValueError(f"stage must be 'tcp', 'ur5' or 'ur5_finetune', got {stage!r}")
    if stage == "ur5_finetune":
        if method != "rl_ddpg":
            raise ValueError(f"stage='ur5_finetune' fine-tunes DDPG (method 'rl_ddpg'), not {method!r}")
        out = run_finetune(viapoints, seed, **kwargs)
    elif method == "gail":                    # stage "ur5": GAIL's policy network itself, run on the UR5 too
        from irl_course.robot.capstone_gail import run_gail

        out = run_gail(viapoints, seed, ur5=stage == "ur5", **kwargs)
        out.pop("diagnostics", None)
    elif stage == "ur5":
        out = run_transfer(method, viapoints, seed, **kwargs)
    elif method in runners:
        out = runners[method](viapoints, seed, **kwargs)
    elif method in ("lp_irl", "projection", "max_margin"):
        out = run_irl(method, viapoints, seed, **kwargs)
    elif method == "rl_ddpg":
        out = run_rl_ddpg(viapoints, seed, **kwargs)
    else:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    out.setdefault("method", method)
    out.update(viapoints=viapoints, seed=int(seed), stage=stage)
    return out


DDPG_NETWORKS = {"thesis": ((16, 16, 16), (32, 32, 32)), "large": ((256, 256), (256, 256))}


def train_ddpg(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis", weights=None,
               env=None, init_from=None, progress: bool | None = False, **ddpg_kwargs):
    """DDPG (Algorithm 3) on the reward ``weights . phi`` (default: the hand-made one) in ``env`` (default: a
    new ``TCPMeatHookEnv``): the :class:`~irl_course.deep.off_policy.ACResult`. The thesis's settings (§8.2):
    OU exploration noise, gamma = 0.99; networks from :data:`DDPG_NETWORKS`; ``init_from`` (an earlier
    result) and ``ddpg_kwargs`` go to :func:`~irl_course.deep.ddpg.ddpg`."""
    from irl_course.deep.ddpg import ddpg

    if network not in DDPG_NETWORKS:
        raise ValueError(f"network must be one of {sorted(DDPG_NETWORKS)}, got {network!r}")
    actor_hidden, critic_hidden = DDPG_NETWORKS[network]
    env = TCPMeatHookEnv(viapoints=viapoints, weights=weights) if env is None else env
    settings = dict(actor_hidden=actor_hidden, critic_hidden=critic_hidden, gamma=GAMMA, noise="ou",
                    noise_sigma=0.5, eval_every=total_steps, eval_episodes=5)
    settings.update(ddpg_kwargs)
    return ddpg(env, total_steps=total_steps, seed=seed, init_from=init_from, progress=progress, **settings)


def greedy_actor(result) -> Callable:
    """The deterministic actor of a DDPG result as an ``obs -> action`` function (float32, on the CPU)."""
    import copy

    import torch

    actor = copy.deepcopy(result.actor).cpu().eval()     # a copy: the result's own actor may be trained further

    def policy(obs):
        with torch.no_grad():
            return actor(torch.as_tensor(obs, dtype=torch.float32)[None]).numpy()[0]
    return policy


def train_ddpg_policy(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis",
                      weights=None, progress: bool | None = False, **ddpg_kwargs) -> tuple[Callable, float]:
    """:func:`train_ddpg` in ``TCPMeatHookEnv``: the greedy actor as an ``obs -> action`` function, and the
    training seconds (wall-clock, evaluations included)."""
    t0 = time.perf_counter()
    res = train_ddpg(viapoints, seed, total_steps=total_steps, network=network, weights=weights, progress=progress,
                     **ddpg_kwargs)
    return greedy_actor(res), time.perf_counter() - t0


def run_rl_ddpg(viapoints=2, seed: int = 0, *, total_steps: int = 40_000, network: str = "thesis",
                n_eval: int = N_EVAL, weights=None, train_every: int = 1, progress: bool | None = False) -> dict:
    """DDPG (thesis §8.2, Algorithm 3) on the hand-made reward. ``network="thesis"``: actor 3 x 16 ReLU with a
    tanh output scaled to 0.02 m, critic 3 x 32 ReLU with a linear output; ``"large"``: 256 x 256 both.
    ``train_every=k``: one gradient step per k env steps (the thesis's, and the default, is k = 1); a run with
    k > 1 is its own row of the table (``variant``)."""
    policy, seconds = train_ddpg_policy(viapoints, seed, total_steps=total_steps, network=network, weights=weights,
                                        progress=progress, train_every=train_every)
    paths, success = rollout_policy(policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out = evaluate_paths(paths, success)
    out.update(method="rl_ddpg", network=network, train_seconds=seconds, train_env_steps=int(total_steps))
    if train_every != 1:
        out["variant"] = f"1 update per {train_every} steps"
    return out


# -- DDPG as the IRL solver (thesis Algorithm 7) -----------------------------------------------------------
def ddpg_solver(viapoints=2, *, seed: int = 0, total_steps: int = 30_000, network: str = "thesis",
                progress: bool | None = False) -> Callable[[np.ndarray], Callable]:
    """``solver(w) -> policy`` for the IRL loops as the thesis ran them (Algorithm 7): a fresh DDPG agent
    trained on the reward w . phi for ``total_steps`` env steps; each call uses a new seed."""
    calls = [0]

    def solver(w):
        calls[0] += 1
        policy, _ = train_ddpg_policy(viapoints, seed + 7919 * calls[0], total_steps=total_steps, network=network,
                                      weights=np.asarray(w, dtype=float), progress=progress)
        return policy
    return solver


def policy_feature_expectations(policy: Callable, viapoints=2, starts=None, *, gamma: float = GAMMA) -> np.ndarray:
    """mu of an ``obs -> action`` policy: the mean over ``starts`` (default: :func:`training_starts`) of
    sum_t gamma^t phi(s_{t+1}) along its episode in ``TCPMeatHookEnv`` (Eq. 3.29 with one rollout per start:
    the env and the policy are deterministic), the convention :func:`plan_feature_expectations` uses."""
    env = TCPMeatHookEnv(viapoints=viapoints)
    starts = training_starts() if starts is None else np.asarray(starts, dtype=float)
    mus = []
    for start in starts:
        obs, _ = env.reset(options={"start": start})
        mu, t, done, trunc = 0.0, 0, False, False
        while not (done or trunc):
            obs, _, done, trunc, _ = env.step(np.asarray(policy(obs)).reshape(3))   # the policy's own dtype
            mu = mu + gamma**t * env.features(obs).astype(float)
            t += 1
        mus.append(mu)
    return np.mean(mus, axis=0)


# -- from the TCP simulation to the PyBullet UR5 (thesis §7.4) -------------------------------------------
def ur5_replay(paths: Sequence[np.ndarray], viapoints=2) -> dict:
    """Drive the PyBullet UR5 carrying the meat (``UR5MeatHookEnv``) along TCP paths, each from its own start,
    with :class:`~irl_course.robot.envs.meat_hook.ExpertReplay` (inverse kinematics per 0.02 m step, a step
    lost to a contact caught up later). Returns ``ur5_success_rate``, ``ur5_contact_rate`` (episodes with any
    contact of arm or meat with the tree, the table or the arm itself), ``ur5_contact_steps`` (mean steps in
    contact), ``ur5_final_distance`` and the per-episode lists under ``ur5_episodes``."""
    from irl_course.robot.envs.meat_hook import UR5MeatHookEnv, replay

    env = UR5MeatHookEnv(viapoints=viapoints)
    try:
        out = replay(env, list(paths))
    finally:
        env.close()
    return {"ur5_success_rate": float(out["success"].mean()), "ur5_contact_rate": float((out["contacts"] > 0).mean()),
            "ur5_contact_steps": float(out["contacts"].mean()), "ur5_final_distance": float(out["final_distance"].mean()),
            "ur5_episodes": {k: v.astype(float).tolist() for k, v in out.items()}}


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
        from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp

        paths, success = rollout_policy(ProMPPolicy(fit_promp(expert_paths()), task.goal), starts, viapoints)
    else:
        raise ValueError(f"run_transfer takes method 'rl_planner' or 'promp' (paths of 0.02 m steps), got {method!r}")
    t1 = time.perf_counter()
    out = evaluate_paths(paths, success, goal=task.goal)
    t2 = time.perf_counter()
    out.update(ur5_replay(paths, viapoints))
    out.update(method=method, stage="ur5", train_seconds=t1 - t0, ur5_seconds=time.perf_counter() - t2)
    return out


def ur5_rollout(policy: Callable, starts, viapoints=2, *, env=None) -> dict:
    """Run an ``obs -> action`` policy on the PyBullet UR5 (``UR5MeatHookEnv``) from each start: the
    ``ur5_*`` measures of :func:`ur5_replay` for a policy acting in PyBullet itself, not a replayed path."""
    from irl_course.robot.envs.meat_hook import UR5MeatHookEnv

    own = env is None
    env = UR5MeatHookEnv(viapoints=viapoints) if own else env
    try:
        infos = [info for _, info in meat_hook_episodes(env, policy, starts)]
    finally:
        if own:
            env.close()
    success = np.array([bool(i["is_success"]) for i in infos])
    contacts = np.array([int(i["contacts"]) for i in infos])
    final = [float(i["distance"]) for i in infos]
    return {"ur5_success_rate": float(success.mean()), "ur5_contact_rate": float((contacts > 0).mean()),
            "ur5_contact_steps": float(contacts.mean()), "ur5_final_distance": float(np.mean(final)),
            "ur5_episodes": {"success": success.astype(float).tolist(), "contacts": contacts.astype(float).tolist(),
                             "final_distance": final}}


def run_finetune(viapoints=2, seed: int = 0, *, pretrain_steps: int = 30_000, finetune_steps: int = 5_000,
                 network: str = "large", contact_penalty: float = 1.0, finetune_sigma: float = 0.2,
                 n_eval: int = N_EVAL, progress: bool | None = False) -> dict:
    """Thesis §7.4: DDPG pre-trained in the TCP simulation, then trained further on the PyBullet UR5.

    1. :func:`train_ddpg` on the hand-made reward in ``TCPMeatHookEnv`` for ``pretrain_steps`` (the
       ``rl_ddpg`` cell with the same seed and network);
    2. measured in the TCP simulation (the usual measures) and on the UR5 as it is (``before_*``);
    3. ``finetune_steps`` more DDPG steps in ``UR5MeatHookEnv`` from the pre-trained networks (``init_from``:
       weights carry over, the replay buffer and Adam's moments start afresh), with ``contact_penalty`` per
       step in contact added to the reward and a smaller OU noise (``finetune_sigma``), acting from the
       first step (no uniform-random warm-up, which would throw away what was learned);
    4. measured on the UR5 again (``ur5_*``), from the same 20 unseen starts.
    """
    from irl_course.robot.envs.meat_hook import UR5MeatHookEnv

    starts = evaluation_starts(seed, n_eval, viapoints)
    t0 = time.perf_counter()
    pre = train_ddpg(viapoints, seed, total_steps=pretrain_steps, network=network, progress=progress)
    t1 = time.perf_counter()
    paths, success = rollout_policy(greedy_actor(pre), starts, viapoints)
    out = evaluate_paths(paths, success)
    before = ur5_rollout(greedy_actor(pre), starts, viapoints)
    # No periodic evaluation while fine-tuning (eval_every=0): ddpg would deep-copy this env for it, and a copy
    # of a PyBullet env shares its physics client. The UR5 is measured below, by ur5_rollout.
    ur5 = UR5MeatHookEnv(viapoints=viapoints, contact_penalty=contact_penalty)
    t2 = time.perf_counter()
    try:
        tuned = train_ddpg(viapoints, seed + 1, total_steps=finetune_steps, env=ur5, init_from=pre,
                           noise_sigma=finetune_sigma, learning_starts=0, eval_every=0, progress=progress)
    finally:
        ur5.close()
    t3 = time.perf_counter()
    out.update(ur5_rollout(greedy_actor(tuned), starts, viapoints))
    out.update({f"before_{k}": v for k, v in before.items() if k != "ur5_episodes"})
    out.update(method="rl_ddpg", variant="fine-tuned on the UR5", network=network, stage="ur5_finetune",
               train_seconds=(t1 - t0) + (t3 - t2), train_env_steps=int(pretrain_steps + finetune_steps),
               pretrain_seconds=t1 - t0, finetune_seconds=t3 - t2, finetune_steps=int(finetune_steps),
               contact_penalty=float(contact_penalty))
    return out


# -- aggregating ------------------------------------------------------------------------------------------
def bootstrap_ci(values, *, n_boot: int = 5000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` and a percentile bootstrap interval over them."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    a = (1 - level) / 2
    return float(x.mean()), float(np.quantile(means, a)), float(np.quantile(means, 1 - a))


SUMMARY_METRICS = ("success_rate", "frechet", "dtw", "final_distance", "path_length", "jerk", "train_seconds",
                   "train_env_steps", "ur5_success_rate", "ur5_contact_rate")


def summarise(records: Sequence[dict], metrics: Sequence[str] = SUMMARY_METRICS) -> list[dict]:
    """One row per (method, mu_source, setting (DDPG's network, GAIL's variant or an older planner), stage, viapoints): n seeds and, per metric, mean with a 95 %
    bootstrap interval over the seeds (NaNs where a record lacks the metric, e.g. UR5 measures of a TCP run)."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        # DDPG's net (and its update rate), GAIL's variant, LP IRL's pick, an older planner; the fine-tuning
        # stage names itself
        variant = None if r.get("stage") == "ur5_finetune" else r.get("variant")
        setting = ", ".join(p for p in (r.get("network"), variant, r.get("planner")) if p)
        key = (str(r["viapoints"]), r["method"], r.get("mu_source", ""), setting, r.get("stage", "tcp"))
        groups.setdefault(key, []).append(r)
    rows = []
    for (n, method, source, setting, stage), recs in sorted(
            groups.items(), key=lambda kv: (int(kv[0][0]) if kv[0][0].isdigit() else 10**6,) + kv[0][1:]):
        row = {"method": method, "mu_source": source, "setting": setting, "stage": stage, "viapoints": n,
               "seeds": len(recs)}
        for m in metrics:
            row[m] = bootstrap_ci([r[m] for r in recs if m in r])
        rows.append(row)
    return rows


def markdown_table(rows: Sequence[dict]) -> str:
    """The summary as a markdown table (distances in cm, success in %): means with their 95 % bootstrap
    interval over seeds from 3 seeds on (a percentile bootstrap over 5 seeds covers somewhat less than 95 %)."""
    head = ("| N | method | seeds | success % | Fréchet to nearest demo (cm) | DTW (m) | final distance (cm) "
            "| path (m) | jerk (m²/step⁶) | train s | train env steps | UR5 success % | UR5 episodes with a contact % |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        few = r["seeds"] < 3      # a bootstrap interval over 1-2 seeds says nothing: the mean alone

        def fmt(t, scale=1.0, digits=1, few=few):
            m, lo, hi = (v * scale for v in t)
            if np.isnan(m):
                return "—"
            return f"{m:.{digits}f}" if few else f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
        name = r["method"] + (f" ({r['mu_source']})" if r["mu_source"] else "") + (
            f" ({r['setting']})" if r["setting"] else "") + {"ur5": " → UR5", "ur5_finetune": " → UR5, fine-tuned there"}.get(
            r.get("stage"), "")
        ur5 = (f" | {fmt(r['ur5_success_rate'], 100, 0)} | {fmt(r['ur5_contact_rate'], 100, 0)} |"
               if r.get("stage") in ("ur5", "ur5_finetune") and "ur5_success_rate" in r else " | — | — |")
        lines.append(f"| {r['viapoints']} | {name} | {r['seeds']} | {fmt(r['success_rate'], 100, 0)} "
                     f"| {fmt(r['frechet'], 100)} | {fmt(r['dtw'], 1, 2)} | {fmt(r['final_distance'], 100)} "
                     f"| {fmt(r['path_length'], 1, 2)} | {r['jerk'][0]:.1e} | {fmt(r['train_seconds'], 1, 0)} "
                     f"| {r['train_env_steps'][0]:.2g}" + ur5)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m irl_course capstone``: run cells of the grid through the sweep runner (resumable, in
    parallel with ``--workers``), then print the table of every finished cell in ``--out``."""
    import argparse

    from irl_course.sweep import load_records, sweep

    ap = argparse.ArgumentParser(prog="python -m irl_course capstone", description=(
        "Chapter 11: learn the meat-hook task from the expert. Runs method x viapoints x seed cells, measured on "
        f"{N_EVAL} unseen starts; without --method, every method of the grid. The whole shipped grid: "
        "python -m benchmarks.make_capstone_results."))
    ap.add_argument("--method", nargs="+", choices=METHODS, default=[m for m in METHODS if m not in ("rl_ddpg", "gail")],
                    help="default: every method but the slow learners rl_ddpg and gail (minutes per seed)")
    ap.add_argument("--viapoints", nargs="+", type=int, choices=VIAPOINT_SETS, default=[2, 4])
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0 .. K-1 (default 1)")
    ap.add_argument("--mu-source", choices=MU_SOURCES, default="demos", help="the expert's mu for the IRL methods")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default="outputs/capstone_cells.jsonl", help="JSON-lines records (a rerun resumes)")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error(f"--seeds must be at least 1, got {args.seeds}")
    irl = [m for m in args.method if m in ("lp_irl", "projection", "max_margin")]
    other = [m for m in args.method if m not in irl]
    grids = []
    if irl:
        grids.append({"settings": {"method": irl, "viapoints": args.viapoints, "mu_source": [args.mu_source]}})
    if other:
        grids.append({"settings": {"method": other, "viapoints": args.viapoints}})
    spec = {"target": "irl_course.robot.capstone:run_cell", "seeds": args.seeds, "grids": grids}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    sweep(spec, out=args.out, workers=args.workers)
    records = [r["result"] for r in load_records(args.out) if r["status"] == "ok"]
    print(markdown_table(summarise(records)))
    print(f"human demonstrations: median pairwise Fréchet {100 * human_reference()['human_spread_frechet']:.1f} cm")
    return 0


def demo_step(seed: int = 0) -> None:
    """The tour's chapter 11: the hand-made reward solved by the planner from 5 unseen starts, the ProMP
    on the same starts, the shipped grid's LP IRL row, and a 3-D figure of the paths against the demos."""
    import matplotlib.pyplot as plt

    from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp
    from irl_course.utils import plotting

    demos, human = expert_paths(), human_reference()
    starts = evaluation_starts(seed, 5)
    task = MeatHookTask(2)
    t0 = time.perf_counter()
    plan = plan_paths(task, starts, baseline_weights(2), seed=seed)
    planned = [plan.path(i) for i in range(len(starts))]
    m = evaluate_paths(planned, plan.success)
    print(f"  optimal agent under -(d_g + d_v1 + d_v2), N = 2, 5 unseen starts ({time.perf_counter() - t0:.1f} s): "
          f"success {m['success_rate']:.0%}, Fréchet to the nearest demo {100 * m['frechet']:.1f} cm "
          f"(two demos: {100 * human['human_spread_frechet']:.1f} cm)")
    promp_paths, ok = rollout_policy(ProMPPolicy(fit_promp(demos), task.goal), starts)
    m = evaluate_paths(promp_paths, ok)
    print(f"  ProMP on the same starts: success {m['success_rate']:.0%}, Fréchet {100 * m['frechet']:.1f} cm")
    try:
        rows = [r for r in load_results()["summary"] if r["method"] == "lp_irl" and r["mu_source"] == "demos"]
        for r in rows:
            # the setting names the solver when it is not the planner: "DDPG thesis in the loop" (lp_irl_run)
            # means DDPG with the thesis's networks; "nearest iterate" is a planner run with another pick
            setting = r["setting"]
            if setting.startswith("DDPG ") and setting.endswith(" in the loop"):
                network = setting[len("DDPG "):-len(" in the loop")]
                how = f"LP IRL with DDPG in the loop ({network} networks)"
            else:
                how = "LP IRL with the planner in the loop" + (f", {setting}" if setting else "")
            seeds = f"{r['seeds']} seed" + ("s" if r["seeds"] != 1 else "")
            print(f"  shipped grid, {how}, N = {r['viapoints']} ({seeds}): "
                  f"success {100 * r['success_rate'][0]:.0f} %, Fréchet {100 * r['frechet'][0]:.1f} cm")
    except (OSError, ValueError) as exc:
        print(f"  (the shipped grid could not be read: {exc})")
    plotting.use_style()
    fig = plt.figure(figsize=(6, 4.5))
    ax = fig.add_subplot(projection="3d")
    for d in demos:
        ax.plot(*d.T, color="0.7", lw=0.8)
    for p in planned:
        ax.plot(*p.T, color="tab:orange", lw=1.2)
    for p in promp_paths:
        ax.plot(*p.T, color="tab:green", lw=1.0, ls="--")
    ax.scatter(*task.goal, color="k", marker="*", s=60)
    ax.set_title("meat hook: demos (grey), optimal agent (orange), ProMP (green)", fontsize=9)
    ax.set_xlabel("x (m)"); ax.set_ylabel("y (m)"); ax.set_zlabel("z (m)")
    print(f"  figure: {plotting.save_figure(fig, 'ch11_meat_hook_paths')}")
    plt.close(fig)


def load_results(path=RESULTS_PATH) -> dict:
    """The shipped grid results (``python -m benchmarks.make_capstone_results`` writes them): a dict with
    ``trials`` (one dict per method x N x seed), ``summary`` (:func:`summarise` rows), ``human`` and ``meta``.
    Plain JSON; checked for the keys and the value ranges the chapter reads."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not {"trials", "summary", "human", "meta"} <= set(data):
        raise ValueError(f"{path}: not a capstone results file (needs trials, summary, human, meta)")
    for i, t in enumerate(data["trials"]):
        missing = {"method", "viapoints", "seed", "success_rate", "frechet"} - set(t)
        if missing:
            raise ValueError(f"{path}: trial {i} lacks {sorted(missing)}")
        if not 0.0 <= t["success_rate"] <= 1.0 or not 0.0 <= t["frechet"] < 5.0:
            raise ValueError(f"{path}: trial {i} has success_rate {t['success_rate']} (must be in [0, 1]) or "
                             f"Fréchet {t['frechet']} m (metres, below 5)")
    return data


__all__ = ["main", "load_results", "RESULTS_PATH", "GAMMA", "METHODS", "MU_SOURCES", "VIAPOINT_SETS", "evaluation_starts", "training_starts",
           "expert_feature_expectations", "planner_solver", "plan_feature_expectations", "rollout_policy",
           "DDPG_NETWORKS", "train_ddpg_policy", "ddpg_solver", "policy_feature_expectations",
           "human_reference", "evaluate_paths", "run_rl_planner", "run_irl", "run_bc", "run_promp", "run_rl_ddpg",
           "run_cell", "ur5_replay", "run_transfer", "bootstrap_ci", "summarise", "markdown_table"]

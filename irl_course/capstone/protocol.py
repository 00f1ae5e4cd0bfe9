"""How chapter 11 measures every method: the same starts, the same rollout, the same numbers.

Each experiment is a function of a viapoint set N (2, 4 or 100, thesis §8.2) and a seed, measured on 20
start states the env draws and the demonstrations never used (:func:`evaluation_starts`), by
:func:`evaluate_paths`:

* ``success_rate`` - the env's from-above success test at the hook;
* ``frechet`` / ``dtw`` - distance to the nearest demonstration, next to the human spread (how far two
  demonstrations are from each other, :func:`human_reference`);
* ``final_distance`` to the hook tip, ``path_length``, ``jerk``, ``steps``.

A learner can also fail without anyone noticing: a policy whose action never changes, or two trials that
produce the very same paths. :func:`degenerate_reason` names both, so the table can flag such a trial and
leave it out of its mean instead of averaging it in. The UR5 measures (:func:`ur5_replay`,
:func:`ur5_rollout`) carry a TCP result to the PyBullet arm (thesis §7.4).
"""

from __future__ import annotations

import hashlib
from typing import Callable, Sequence

import numpy as np

from irl_course.capstone.demonstrations import expert_paths
from irl_course.robot import trajectory_metrics as tm
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import STEP_SIZE, MeatHookTask

GAMMA = 0.99                    # thesis §8.2
EVAL_SEEDS_FROM = 10_000        # evaluation start i of seed s: env.reset(seed=10_000 + 1000 s + i)
N_EVAL = 20
VIAPOINT_SETS = (2, 4, 100)
CONSTANT_ACTION_SPREAD = 1e-4   # an episode's action spread below this fraction of the box: a constant action


# -- starts ------------------------------------------------------------------------------------------------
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
        actions = []
        while not (done or trunc):
            action = np.asarray(policy(obs), dtype=np.float32).reshape(3)
            obs, _, done, trunc, info = env.step(action)
            path.append(env.tcp.copy())
            actions.append(action)
        info = dict(info, actions=np.stack(actions))
        yield np.stack(path), info


def rollout_policy(policy: Callable, starts, viapoints=2, *, with_actions: bool = False):
    """Run an ``obs -> action`` policy in ``TCPMeatHookEnv`` from each start; the paths P_0 .. P_end and
    the success flags (and, ``with_actions``, each episode's actions (T, 3) for :func:`action_spread`)."""
    episodes = list(meat_hook_episodes(TCPMeatHookEnv(viapoints=viapoints), policy, starts))
    paths = [path for path, _ in episodes]
    success = np.array([bool(info["is_success"]) for _, info in episodes])
    if with_actions:
        return paths, success, [info["actions"] for _, info in episodes]
    return paths, success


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




# -- degenerate runs ----------------------------------------------------------------------------------------
def action_spread(actions_per_episode) -> float:
    """The largest per-episode standard deviation of the actions, as a fraction of the action box's
    half-width (0.02 m): 0 for a policy that plays one constant action in every episode."""
    spreads = [float(np.max(np.std(np.asarray(a, dtype=float), axis=0))) for a in actions_per_episode if len(a) > 1]
    return max(spreads, default=0.0) / STEP_SIZE


def paths_fingerprint(paths: Sequence[np.ndarray]) -> str:
    """A short hash of a trial's paths (rounded to 1e-9 m): two trials with the same one played the same paths."""
    h = hashlib.sha1()
    for p in paths:
        h.update(np.round(np.asarray(p, dtype=float), 9).tobytes())
    return h.hexdigest()[:16]


def degenerate_reason(record: dict) -> str | None:
    """Why a trial's numbers should not be averaged in, or None: ``"constant actions"`` when its
    ``action_spread`` is below :data:`CONSTANT_ACTION_SPREAD` of the box."""
    spread = record.get("action_spread")
    if spread is not None and spread < CONSTANT_ACTION_SPREAD:
        return "constant actions"
    return None


def measure_policy(policy: Callable, starts, viapoints=2, *, return_paths: bool = False):
    """:func:`evaluate_paths` of a learned ``obs -> action`` policy from ``starts``, plus its
    ``action_spread`` and ``paths_fingerprint`` (the degenerate-run checks); with ``return_paths``, also the
    paths played."""
    paths, success, actions = rollout_policy(policy, starts, viapoints, with_actions=True)
    out = evaluate_paths(paths, success)
    out.update(action_spread=action_spread(actions), paths_fingerprint=paths_fingerprint(paths))
    return (out, paths) if return_paths else out


# -- on the PyBullet UR5 (thesis §7.4) ----------------------------------------------------------------------
def ur5_replay(paths: Sequence[np.ndarray], viapoints=2) -> dict:
    """Drive the PyBullet UR5 carrying the meat (``UR5MeatHookEnv``) along TCP paths, each from its own start,
    with :class:`~irl_course.robot.envs.meat_hook_env.ExpertReplay` (inverse kinematics per 0.02 m step, a step
    lost to a contact caught up later). Returns ``ur5_success_rate``, ``ur5_contact_rate`` (episodes with any
    contact of arm or meat with the tree, the table or the arm itself), ``ur5_contact_steps`` (mean steps in
    contact), ``ur5_final_distance`` and the per-episode lists under ``ur5_episodes``."""
    from irl_course.robot.envs.meat_hook_env import replay
    from irl_course.robot.envs.meat_hook_ur5 import UR5MeatHookEnv

    env = UR5MeatHookEnv(viapoints=viapoints)
    try:
        out = replay(env, list(paths))
    finally:
        env.close()
    return {"ur5_success_rate": float(out["success"].mean()), "ur5_contact_rate": float((out["contacts"] > 0).mean()),
            "ur5_contact_steps": float(out["contacts"].mean()), "ur5_final_distance": float(out["final_distance"].mean()),
            "ur5_episodes": {k: v.astype(float).tolist() for k, v in out.items()}}


def ur5_rollout(policy: Callable, starts, viapoints=2, *, env=None) -> dict:
    """Run an ``obs -> action`` policy on the PyBullet UR5 (``UR5MeatHookEnv``) from each start: the
    ``ur5_*`` measures of :func:`ur5_replay` for a policy acting in PyBullet itself, not a replayed path."""
    from irl_course.robot.envs.meat_hook_ur5 import UR5MeatHookEnv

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

"""Held-out meat-hook tasks: what a learned reward buys over copying the demonstrations' paths.

The grid measures every method where the demonstrations were recorded: the same hook, starts from the human
spread (about 1.5 cm). A reward should still be right when that changes, a copied path should not. Each task
of :data:`HELD_OUT_TASKS` changes one thing, and every method is measured there without new demonstrations
(:func:`run_held_out`):

* **another hook** (``hook_low_left``, ``hook_low_right``, ``hook_top_turned``): the goal is the tip of
  another hook of the Christmas tree of :func:`~irl_course.robot.envs.meat_hook_ur5.meat_hook_tree`, and
  the viapoints that are defined by the hook move with it (hook top = the new tip + 5 cm; the floating
  point of N = 4 is the midpoint of table edge and the new hook top, 12 cm higher). Of that tree's eight
  hooks only three are within the UR5's reach: the goal hook and the two of the lower tier beside it. The
  third task turns the same tree by 45 degrees about its post and takes the top-tier hook that then faces
  the table's side. N = 100 is not defined there: its viapoints are points of the demonstrations, which
  went to the old hook, and cannot move with it (:func:`run_held_out` refuses it);
* **wide starts** (``wide_starts``): the start spread three times the human one (the covariance of
  :class:`~irl_course.robot.envs.meat_hook_task.StartSpread` times 9, still truncated at 2.5 standard
  deviations and redrawn until inside the workspace: up to about 12 cm from the mean instead of 4);
* **an obstacle** (``obstacle``): a box standing on the table between table and tree, a wall 16 cm deep and
  60 cm wide across the straight line from the start to the hook, 40 cm high - higher than every
  demonstration where they cross it, so a copied path runs into it. A step whose segment enters the box is
  blocked (the point stays where it was, :class:`BoxObstacle`) and counted (``info["contacts"]``); an
  episode with a blocked step is not a success. The reward is unchanged; what changes is the model the
  optimiser plans in (:func:`plan_held_out`), as a moved hook changes the viapoints.

Methods (:data:`HELD_OUT_METHODS`): the ProMP conditioned on the new goal; behaviour cloning; the learned
rewards of the shipped grid (LP IRL, projection, max-margin: the weights each learned for that N and seed,
``irl_course/data/capstone_results.json``) re-optimised on the new task by the planner or, with
``solver="ppo"``, by PPO; the hand-made reward -(d_g + sum d_v) re-optimised by the planner
(``rl_planner``) or PPO (``rl_ppo``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from irl_course.capstone.protocol import EVAL_SEEDS_FROM, GAMMA, N_EVAL, evaluate_paths, meat_hook_episodes
from irl_course.robot.envs.meat_hook_env import MeatHookEnv
from irl_course.robot.envs.meat_hook_task import (
    GOAL,
    NOMINAL_START,
    STEP_SIZE,
    MeatHookTask,
    StartSpread,
    baseline_weights,
)
from irl_course.robot.envs.tcp_sim import TCPRobot


# -- the obstacle ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BoxObstacle:
    """A box standing on the table: centre (x, y) of its footprint, ``yaw`` (rad, about z) of its first axis,
    half extents (along, across) of the footprint and its ``height`` (m, from z = 0)."""

    centre: tuple
    yaw: float
    half_extents: tuple
    height: float

    def _local(self, p) -> np.ndarray:
        """Points (..., 3) in the box's frame: origin at the box's centre, axes along, across, up."""
        p = np.asarray(p, dtype=float)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = p[..., 0] - self.centre[0], p[..., 1] - self.centre[1]
        return np.stack([c * dx + s * dy, -s * dx + c * dy, p[..., 2] - self.height / 2], axis=-1)

    @property
    def _half(self) -> np.ndarray:
        return np.array([self.half_extents[0], self.half_extents[1], self.height / 2])

    def contains(self, p) -> np.ndarray:
        """Whether points (..., 3) lie in the (closed) box."""
        return np.all(np.abs(self._local(p)) <= self._half, axis=-1)

    def blocks(self, prev, new) -> np.ndarray:
        """Whether the segment prev -> new (..., 3) meets the box (the slab test: the segment's parameter
        interval inside each pair of faces, intersected over the three axes, is not empty)."""
        a, b = self._local(prev), self._local(new)
        d, h = b - a, self._half
        lo = np.zeros(a.shape[:-1])
        hi = np.ones(a.shape[:-1])
        for k in range(3):
            still = np.abs(d[..., k]) < 1e-12
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (-h[k] - a[..., k]) / d[..., k]
                t2 = (h[k] - a[..., k]) / d[..., k]
            lo = np.where(still, np.where(np.abs(a[..., k]) <= h[k], lo, np.inf), np.maximum(lo, np.minimum(t1, t2)))
            hi = np.where(still, hi, np.minimum(hi, np.maximum(t1, t2)))
        return lo <= hi


class ObstacleTask(MeatHookTask):
    """A :class:`MeatHookTask` with a :class:`BoxObstacle`: :meth:`move` is the step of the TCP model (the
    target kept inside the workspace, then a step into the box blocked), and no start may lie in the box."""

    def __init__(self, *args, obstacle: BoxObstacle, **kwargs):
        self.obstacle = obstacle
        super().__init__(*args, **kwargs)

    def check_point(self, p, what: str) -> np.ndarray:
        p = super().check_point(p, what)
        if what == "start" and bool(self.obstacle.contains(p)):
            raise ValueError(f"the start {np.round(p, 4).tolist()} is inside the obstacle")
        return p

    def move(self, prev, wanted) -> tuple[np.ndarray, np.ndarray]:
        """New positions (B, 3) and which steps were blocked (B,), for a step prev -> wanted (B, 3)."""
        new = self.workspace.project(wanted)
        blocked = self.obstacle.blocks(prev, new)
        return np.where(blocked[:, None], prev, new), blocked


class BlockedTCPRobot(TCPRobot):
    """The TCP simulation's robot with an obstacle: a move whose segment enters the box does not happen and
    reports a contact (the env counts it, ``info["contacts"]``)."""

    def __init__(self, workspace, obstacle: BoxObstacle):
        super().__init__(workspace)
        self.obstacle, self.p = obstacle, None

    def reset(self, start, goal):
        self.p = np.array(start, dtype=float)
        return self.p.copy()

    def move(self, target):
        target = np.asarray(target, dtype=float)
        if bool(self.obstacle.blocks(self.p, target)):
            return self.p.copy(), {"contact": True}
        self.p = target.copy()
        return target, {"contact": False}


class HeldOutEnv(MeatHookEnv):
    """The meat-hook env of a held-out task in the TCP simulation: ``info["is_success"]`` is the task's
    success test and, with an obstacle, no blocked step in the episode."""

    def __init__(self, task: MeatHookTask):
        obstacle = getattr(task, "obstacle", None)
        robot = TCPRobot(task.workspace) if obstacle is None else BlockedTCPRobot(task.workspace, obstacle)
        super().__init__(robot, task)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if self.contacts:
            info["is_success"] = False
        return obs, reward, terminated, truncated, info


# -- the tasks ------------------------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _hook_tip(tier: int, k: int, turn: float = 0.0) -> tuple:
    """The tip of hook (tier, k) of the meat-hook tree, turned by ``turn`` rad about its post."""
    from irl_course.robot.envs.meat_hook_ur5 import meat_hook_tree

    tree = meat_hook_tree()
    tree = dataclasses.replace(tree, yaw=tree.yaw + turn)
    return tuple(float(c) for c in tree.hook_tips()[tier * tree.hooks_per_tier + k])


@dataclass(frozen=True)
class HeldOutTask:
    """One held-out task: its ``goal`` (a hook tip, m), the factor on the human start spread's standard
    deviation (``start_scale``), an ``obstacle`` or None, the viapoint sets N it defines, and where the goal
    hook is (``hook``: tier, index, the tree's turn in rad; None for the shipped goal)."""

    name: str
    description: str
    goal: tuple = tuple(float(c) for c in GOAL)
    start_scale: float = 1.0
    obstacle: BoxObstacle | None = None
    viapoint_sets: tuple = (2, 4, 100)
    hook: tuple | None = None

    def make_task(self, viapoints=2, weights=None) -> MeatHookTask:
        """The :class:`MeatHookTask` (or :class:`ObstacleTask`) of this task for N = ``viapoints``."""
        if viapoints not in self.viapoint_sets:
            raise ValueError(f"task {self.name!r} defines viapoints {self.viapoint_sets}, not {viapoints!r}"
                             + (" (the N = 100 viapoints are demonstration points: they cannot move with the hook)"
                                if viapoints == 100 else ""))
        kw = dict(weights=weights, goal=np.array(self.goal))
        task = (MeatHookTask(viapoints, **kw) if self.obstacle is None
                else ObstacleTask(viapoints, obstacle=self.obstacle, **kw))
        if self.start_scale != 1.0:
            task.spread = StartSpread(task.spread.mean, task.spread.cov * self.start_scale**2)
        return task

    def starts(self, seed: int = 0, n: int = N_EVAL) -> np.ndarray:
        """``n`` evaluation starts (n, 3): what this task's env draws after ``reset(seed=10_000 + 1000 seed + i)``
        (the protocol's seeds: with the human spread they are the grid's own evaluation starts)."""
        env = HeldOutEnv(self.make_task(self.viapoint_sets[0]))
        out = []
        for i in range(int(n)):
            env.reset(seed=EVAL_SEEDS_FROM + 1000 * int(seed) + i)
            out.append(env.tcp.copy())
        return np.stack(out)


def _wall() -> BoxObstacle:
    """The wall across the straight line start -> hook, 45 cm along it from the start (where the
    demonstrations are 26-42 cm high), 16 cm deep, 60 cm wide, 40 cm high."""
    s, g = NOMINAL_START[:2], GOAL[:2]
    u = (g - s) / np.linalg.norm(g - s)
    centre = s + 0.45 * u
    return BoxObstacle((float(centre[0]), float(centre[1])), float(math.atan2(u[1], u[0])), (0.08, 0.30), 0.40)


HELD_OUT_TASKS = {t.name: t for t in (
    HeldOutTask("hook_low_left", "the lower tier's hook left of the goal hook (seen from the robot)",
                goal=_hook_tip(0, 0), viapoint_sets=(2, 4), hook=(0, 0, 0.0)),
    HeldOutTask("hook_low_right", "the lower tier's hook right of the goal hook",
                goal=_hook_tip(0, 1), viapoint_sets=(2, 4), hook=(0, 1, 0.0)),
    HeldOutTask("hook_top_turned", "the tree turned by 45 degrees about its post: a top-tier hook",
                goal=_hook_tip(1, 0, math.pi / 4), viapoint_sets=(2, 4), hook=(1, 0, math.pi / 4)),
    HeldOutTask("wide_starts", "starts from a spread 3 times the human one", start_scale=3.0),
    HeldOutTask("obstacle", "a 40 cm wall between table and tree", obstacle=_wall()),
)}


def held_out_task(task) -> HeldOutTask:
    """A :class:`HeldOutTask` from its name (or itself); one clear line for an unknown name."""
    if isinstance(task, HeldOutTask):
        return task
    if task not in HELD_OUT_TASKS:
        raise ValueError(f"task must be one of {sorted(HELD_OUT_TASKS)}, got {task!r}")
    return HELD_OUT_TASKS[task]


# -- the planner in a task with an obstacle --------------------------------------------------------------------
def rollout_knots_blocked(task: ObstacleTask, starts, knots, weights, gamma: float):
    """:func:`~irl_course.capstone.planner.rollout_knots` (``speed="step"``) in the obstacle's model: the
    same knot following, reward and success test, with the step of :meth:`ObstacleTask.move` (a step into
    the box stays where it was). Returns returns (B,), success (B,: no blocked step either), steps (B,),
    positions (B, T + 1, 3) held at the end, and the blocked-step counts (B,)."""
    B, K, _ = knots.shape
    w = task.check_weights(weights)
    p = np.array(starts, dtype=float)
    dmin = task.viapoint_distances(p)
    armed = task.approach_armed(p, np.zeros(B, dtype=bool))
    k, rows = np.zeros(B, dtype=np.int64), np.arange(B)
    done = np.zeros(B, dtype=bool)
    ret, blocked_steps = np.zeros(B), np.zeros(B, dtype=np.int64)
    steps = np.full(B, task.max_steps, dtype=np.int64)
    path = np.repeat(p[:, None], task.max_steps + 1, axis=1)
    for t in range(task.max_steps):
        target = knots[rows, k]
        a = target - p
        a *= np.minimum(1.0, STEP_SIZE / np.maximum(np.linalg.norm(a, axis=1), 1e-12))[:, None]
        a[done] = 0.0
        new, blocked = task.move(p, p + a)
        blocked_steps += blocked & ~done
        k = np.minimum(k + np.all(np.abs(new - target) < 1e-9, axis=1), K - 1)
        np.minimum(dmin, task.viapoint_distances(new), out=dmin)
        d_goal = task.goal_distance(new)
        ret += np.where(done, 0.0, gamma**t * (w[0] * d_goal + dmin @ w[1:]))     # Eq. 8.3 of the state entered
        armed = task.approach_armed(new, armed)
        success = ~done & task.is_success(p, new, armed, d_goal)
        steps[success] = t + 1
        p = np.where(done[:, None], p, new)
        path[:, t + 1] = p
        done |= success
        if done.all():
            path[:, t + 2:] = p[:, None]
            break
    return ret, done & (blocked_steps == 0), steps, path, blocked_steps


CLEARANCE = 0.03     # the "over" starting guess passes 3 cm above the box and 3 cm before and after it


def over_the_box_knots(task: ObstacleTask, starts, knots: int) -> np.ndarray:
    """The obstacle's starting guess (S, K, 3), K >= 4: the "from above" guess of
    :func:`~irl_course.capstone.planner.initial_knots` with its first knots lifted over the box - 3 cm above
    its top, 3 cm before and after it along its axis - then 4 cm above the tip, then the tip. The planner
    knows the obstacle as it knows the rest of its model (the success rule is in the "from above" guess)."""
    from irl_course.capstone.planner import APPROACH_ABOVE

    if knots < 4:
        raise ValueError(f"the obstacle's planner needs knots >= 4 (over the box and onto the hook), got {knots}")
    box = task.obstacle
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    along = box.half_extents[0] + CLEARANCE
    z = box.height + CLEARANCE
    front = [box.centre[0] - along * c, box.centre[1] - along * s, z]
    back = [box.centre[0] + along * c, box.centre[1] + along * s, z]
    above = task.goal + [0.0, 0.0, APPROACH_ABOVE]
    tail = np.vstack([np.linspace(back, above, knots - 2)[1:], task.goal])       # after the box, to the tip
    guess = np.vstack([front, back, tail])
    return np.repeat(guess[None], len(starts), axis=0)


def _plan_blocked(task: ObstacleTask, starts, w, *, gamma: float, knots: int = 4, population: int = 128,
                  iterations: int = 30, elite_frac: float = 0.1, init_std: float = 0.25, smoothing: float = 0.5,
                  inits=("line", "from_above", "over"), seed: int = 0):
    """:func:`~irl_course.capstone.planner.plan_paths` (its cross-entropy search and its settings) with
    :func:`rollout_knots_blocked` as the model, from the planner's starting guesses and
    :func:`over_the_box_knots` (``"over"``): paths (S, T + 1, 3), success, steps, blocked-step counts."""
    from irl_course.capstone.planner import initial_knots

    rng = np.random.default_rng(seed)
    S, K, n_elite = len(starts), int(knots), max(2, int(round(elite_frac * population)))
    best, best_ret = None, np.full(S, -np.inf)
    rep = np.repeat(starts, population, axis=0)
    for kind in inits:
        mean = over_the_box_knots(task, starts, K) if kind == "over" else initial_knots(task, starts, K, kind)
        std = np.full((S, K, 3), float(init_std))
        for _ in range(iterations):
            samples = mean[:, None] + std[:, None] * rng.standard_normal((S, population, K, 3))   # step 1
            samples[:, 0] = mean
            ret = rollout_knots_blocked(task, rep, samples.reshape(S * population, K, 3), w, gamma)[0]  # step 2
            ret = ret.reshape(S, population)
            order = np.argsort(-ret, axis=1)[:, :n_elite]
            elite = np.take_along_axis(samples, order[:, :, None, None], axis=1)
            top = ret[np.arange(S), order[:, 0]]
            if best is None:
                best = elite[:, 0].copy()
            better = top > best_ret
            best_ret[better], best[better] = top[better], elite[better, 0]
            mean = smoothing * mean + (1 - smoothing) * elite.mean(axis=1)                           # step 3
            std = smoothing * std + (1 - smoothing) * elite.std(axis=1) + 1e-4
    _, success, steps, path, blocked = rollout_knots_blocked(task, starts, best, w, gamma)
    return path, success, steps, blocked


def plan_held_out(task: MeatHookTask, starts, weights, *, gamma: float = GAMMA, seed: int = 0, **plan_kwargs):
    """The planner's paths (a list, each P_0 .. P_end), success flags and blocked-step counts under the
    reward ``weights`` in ``task``'s model: :func:`~irl_course.capstone.planner.plan_paths`, or with an
    obstacle the same search in the obstacle's model (:func:`rollout_knots_blocked`)."""
    from irl_course.capstone.planner import plan_paths

    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    w = task.check_weights(weights)
    if isinstance(task, ObstacleTask):
        if plan_kwargs.get("speed", "step") != "step":
            raise ValueError("the obstacle's model follows knots at 0.02 m a step: speed='step' only")
        plan_kwargs.pop("speed", None)
        path, success, steps, blocked = _plan_blocked(task, starts, w, gamma=gamma, seed=seed, **plan_kwargs)
        return [path[i, : int(steps[i]) + 1] for i in range(len(starts))], success, blocked
    plan = plan_paths(task, starts, w, gamma=gamma, seed=seed, **plan_kwargs)
    return [plan.path(i) for i in range(len(starts))], plan.success, np.zeros(len(starts), dtype=np.int64)


# -- the methods ----------------------------------------------------------------------------------------------
LEARNED_REWARDS = ("lp_irl", "projection", "max_margin")
HELD_OUT_METHODS = ("promp", "bc", "rl_planner", "rl_ppo") + LEARNED_REWARDS
SOLVERS = ("planner", "ppo")


def shipped_weights(method: str, viapoints: int, seed: int, results=None) -> np.ndarray:
    """The weights ``method`` learned for N = ``viapoints`` and ``seed`` in the shipped grid (mu from the
    demonstrations, the planner in the loop, the last iterate): unit length, [w_goal, w_v1 .. w_vN]."""
    from irl_course.capstone.results import load_results

    trials = (load_results() if results is None else results)["trials"]
    for t in trials:
        if (t["method"] == method and t["viapoints"] == viapoints and t["seed"] == seed
                and t.get("mu_source") == "demos" and not t.get("network") and not t.get("variant")
                and not t.get("planner") and t.get("stage", "tcp") == "tcp" and "weights" in t):
            return np.asarray(t["weights"], dtype=float)
    raise ValueError(f"the shipped grid has no {method} trial for N = {viapoints}, seed {seed} (planner in the "
                     "loop, mu from the demonstrations): pass weights=")


def _check_starts(task: MeatHookTask, starts) -> np.ndarray:
    starts = np.asarray(starts, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != 3:
        raise ValueError(f"starts must be (n, 3) points in metres, got shape {starts.shape}")
    for p in starts:
        task.check_point(p, "start")            # one line: outside the workspace (or in the obstacle)
    return starts


def _rollout(policy, task: MeatHookTask, starts):
    env = HeldOutEnv(task)
    episodes = list(meat_hook_episodes(env, policy, starts))
    return ([p for p, _ in episodes], np.array([bool(i["is_success"]) for _, i in episodes]),
            np.array([int(i["contacts"]) for _, i in episodes]))


def _ppo_policy(task: MeatHookTask, seed: int, total_steps, **ppo_kwargs):
    """PPO (chapter 11's settings, :mod:`~irl_course.capstone.methods.ppo`) on the task's reward in its
    own TCP model: 8 env copies, batched in one numpy call when there is no obstacle (with one, 8
    :class:`HeldOutEnv` side by side, about 15 times slower a step)."""
    import gymnasium as gym

    from irl_course.capstone.methods.ppo import PPO_SETTINGS, default_steps, greedy_policy
    from irl_course.deep.ppo import ppo
    from irl_course.robot.envs.meat_hook_env import MeatHookVectorEnv, ScaledVectorActions

    settings = {**PPO_SETTINGS, **ppo_kwargs}
    settings.setdefault("device", "cpu")
    n = settings["n_envs"]
    if isinstance(task, ObstacleTask):
        base = gym.vector.SyncVectorEnv([lambda: HeldOutEnv(task) for _ in range(n)])
    else:
        base = MeatHookVectorEnv(n, task=task)
    envs = ScaledVectorActions(base)
    envs.reset(seed=seed)
    total = default_steps() if total_steps is None else int(total_steps)
    result = ppo(envs, total_steps=total, seed=seed, progress=False, **settings)
    return greedy_policy(result), int(result.env_steps)


def run_held_out(method: str, viapoints: int, seed: int, task: str, *, n_eval: int = N_EVAL,
                 starts=None, weights=None, solver: str = "planner", epochs: int = 200, total_steps=None,
                 **kwargs) -> dict:
    """``method`` (:data:`HELD_OUT_METHODS`) for N = ``viapoints`` and ``seed``, measured on the held-out
    ``task`` (a name of :data:`HELD_OUT_TASKS`) from ``n_eval`` starts of :meth:`HeldOutTask.starts` (or
    ``starts``), with no new demonstrations: the protocol's measures (``success_rate``, Fréchet and DTW to the
    nearest demonstration - which went to the old hook -, ``final_distance`` to the new hook, ...) plus
    ``blocked_steps`` (mean per episode),
    ``task``, ``method``, ``viapoints``, ``seed``, ``solver`` and, for a reward, its ``weights``.

    ``promp``: fitted to the demonstrations, conditioned on the start and the new goal; ``bc``: cloned from
    them (``epochs``); ``rl_planner`` / ``rl_ppo``: the hand-made reward, or ``weights``, by the planner / PPO;
    ``lp_irl`` / ``projection`` / ``max_margin``: the shipped weights of that N and seed (or ``weights``)
    re-optimised by ``solver`` (``"planner"``, or ``"ppo"`` for ``total_steps``). ``kwargs`` go to the
    planner (``population``, ``iterations``, ...) or to PPO."""
    spec = held_out_task(task)
    if method not in HELD_OUT_METHODS:
        raise ValueError(f"method must be one of {HELD_OUT_METHODS}, got {method!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if method in ("promp", "bc", "rl_planner", "rl_ppo") and solver != "planner":
        raise ValueError(f"solver= applies to the learned rewards {LEARNED_REWARDS}, not to {method!r}")
    if not (isinstance(viapoints, (int, np.integer)) and not isinstance(viapoints, bool)):
        raise ValueError(f"viapoints must be one of {spec.viapoint_sets} for task {spec.name!r}, got {viapoints!r}")
    viapoints = int(viapoints)
    plain = spec.make_task(viapoints)
    starts = spec.starts(seed, n_eval) if starts is None else _check_starts(plain, starts)
    out = {"task": spec.name, "method": method, "viapoints": viapoints, "seed": int(seed), "n_eval": len(starts)}
    t0 = time.perf_counter()
    if method == "promp":
        from irl_course.capstone.demonstrations import expert_paths
        from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp

        paths, success, blocked = _rollout(ProMPPolicy(fit_promp(expert_paths()), plain.goal), plain, starts)
    elif method == "bc":
        from irl_course.capstone.demonstrations import expert_paths
        from irl_course.irl.bc import behaviour_cloning
        from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv, demonstrations_to_trajectories

        expert = demonstrations_to_trajectories(expert_paths(), viapoints)   # the demos, in the old task
        res = behaviour_cloning(expert, TCPMeatHookEnv(viapoints=viapoints), epochs=epochs, seed=seed, progress=False)
        paths, success, blocked = _rollout(res.policy, plain, starts)
    else:
        if weights is not None:
            w = plain.check_weights(weights)
        elif method in LEARNED_REWARDS:
            w = shipped_weights(method, viapoints, seed)
        else:
            w = baseline_weights(plain.n)
        reward_task = spec.make_task(viapoints, w)
        out.update(weights=w.tolist())
        if method == "rl_ppo" or solver == "ppo":
            policy, env_steps = _ppo_policy(reward_task, seed, total_steps, **kwargs)
            paths, success, blocked = _rollout(policy, reward_task, starts)
            out.update(solver="ppo", train_env_steps=env_steps)
        else:
            paths, success, blocked = plan_held_out(reward_task, starts, w, seed=seed, **kwargs)
            out.update(solver="planner")
    out["train_seconds"] = time.perf_counter() - t0
    out.update(evaluate_paths(paths, success, goal=plain.goal))
    out["blocked_steps"] = float(np.mean(blocked))
    out["episodes"]["blocked_steps"] = [float(b) for b in blocked]
    return out


__all__ = ["BoxObstacle", "ObstacleTask", "HeldOutEnv", "HeldOutTask", "HELD_OUT_TASKS", "HELD_OUT_METHODS",
           "held_out_task", "plan_held_out", "rollout_knots_blocked", "run_held_out", "shipped_weights"]

"""The reach environments' shared parts: a Sim/Robot/Task split instead of a class hierarchy.

The thesis built ``UREnv`` (an abstract Gym env with reset handling, talking to Gazebo/MoveIt or the real
UR5), ``URReach(UREnv)`` (the reach objective, discrete actions) and ``ContinuousURReach(URReach)`` (which
only overrides the action function) (thesis §7.1.2, Appendix A). Here the same three ideas are three small
objects combined by one :class:`ReachEnv`, after panda-gym's ``envs/core.py`` (PyBulletRobot / Task /
RobotTaskEnv):

* a **robot** moves the TCP and reports where it really is: ``TCPRobot`` (transforms only, the thesis's TCP
  simulation, §7.3) in :mod:`~irl_course.robot.envs.tcp_sim`, ``PyBulletUR5`` (IK + physics engine +
  collisions; the thesis's Gazebo role) in :mod:`~irl_course.robot.envs.ur5_pybullet`. This is ``UREnv``'s job.
* a **task** (:class:`ReachTask`) holds the start, goal, workspace, reward and success test: ``URReach``'s job.
* the **action decoding** (:func:`decode_action`) is a flag, ``continuous=True``, instead of the
  ``ContinuousURReach`` subclass (which only changed the action function).

Units: metres, in the UR5 base frame (z up, the table top is z = 0).

Actions (relative TCP moves, thesis §7.2.2: 0.02 m steps):

* discrete, ``Discrete(6)``: 0 = +x, 1 = -x, 2 = +y, 3 = -y, 4 = +z, 5 = -z, each ``step_size`` metres;
* continuous, ``Box(-step_size, step_size, (3,))``: a displacement in metres; values outside the box are
  **clipped** into it (documented behaviour, not an error); NaN or infinite values raise ``ValueError``.

The commanded TCP target is then kept inside the :class:`Workspace` (projected onto it; ``info["clipped"]``).

Observation: ``[tcp (3), goal (3), goal - tcp (3)]`` as float32, metres.

Reward: ``r = -||goal - tcp||`` in metres after the move (a dense shaping-free distance; later chapters
learn the reward from demonstrations by IRL instead). Minus ``collision_penalty`` on a collision.
Termination: ``||goal - tcp|| <= tolerance`` (success, ``info["is_success"]``); truncation after
``max_steps`` steps (100, thesis §7.2.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from irl_course.robot.envs.ur5_kinematics import SHOULDER

THESIS_START = np.array([0.03134514, 0.78650704, 0.08298199])  # thesis §7.2.2 (Figure 7.4)
THESIS_GOAL = np.array([-0.6829526, 0.01094951, 0.33524344])
STEP_SIZE = 0.02
MAX_STEPS = 100
# Discrete action table: +x, -x, +y, -y, +z, -z (unit vectors; scaled by step_size).
DISCRETE_MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


@dataclass(frozen=True)
class Workspace:
    """Where the TCP may go: a sphere about the UR5's shoulder, above a virtual table, outside a column.

    * ``|p - shoulder| <= reach`` - the reachable sphere (UR5 reach 0.85 m; 0.80 m keeps every point
      reachable with the +-pi joint limits, which the IK test checks);
    * ``p_z >= z_min`` - the virtual table/floor (thesis §7.2.1: the ground plane is virtual in the env);
    * ``sqrt(p_x^2 + p_y^2) >= r_min`` - a column around the base the arm cannot fold into.
    """

    reach: float = 0.80
    z_min: float = 0.02
    r_min: float = 0.20
    z_max: float = 0.85

    def contains_point(self, p) -> bool:
        """``contains`` for one point, in plain floats (the single env's fast path)."""
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        dz = z - SHOULDER[2]
        return (x * x + y * y + dz * dz <= self.reach**2 and self.z_min <= z <= self.z_max
                and x * x + y * y >= self.r_min**2)

    def contains(self, p, *, slack: float = 1e-9) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        rho = np.hypot(p[..., 0], p[..., 1])
        return ((np.linalg.norm(p - SHOULDER, axis=-1) <= self.reach + slack) & (p[..., 2] >= self.z_min - slack)
                & (p[..., 2] <= self.z_max + slack) & (rho >= self.r_min - slack))

    def project(self, p) -> np.ndarray:
        """The nearest-enough point inside: scale onto the sphere, lift above the table, push out of the
        column (vectorised over (..., 3)). Points inside come back unchanged."""
        p = np.array(p, dtype=float)  # copy
        v = p - SHOULDER
        dist = np.linalg.norm(v, axis=-1, keepdims=True)
        p = np.where(dist > self.reach, SHOULDER + v * (self.reach / np.maximum(dist, 1e-12)), p)
        p[..., 2] = np.clip(p[..., 2], self.z_min, self.z_max)
        rho = np.hypot(p[..., 0], p[..., 1])
        inside = rho < self.r_min
        if np.any(inside):
            scale = self.r_min / np.maximum(rho, 1e-12)
            xy = p[..., :2] * scale[..., None]
            xy = np.where((rho < 1e-12)[..., None], np.array([self.r_min, 0.0]), xy)
            p[..., :2] = np.where(inside[..., None], xy, p[..., :2])
        # lifting or pushing out can leave the sphere again near its rim: one more scale, towards the shoulder
        v = p - SHOULDER
        dist = np.linalg.norm(v, axis=-1, keepdims=True)
        return np.where(dist > self.reach, SHOULDER + v * (self.reach / np.maximum(dist, 1e-12)), p)

    def sample(self, rng: np.random.Generator, *, z_low: float = 0.05, z_high: float = 0.6) -> np.ndarray:
        """A uniformly random point inside (rejection sampling in the bounding box)."""
        while True:
            p = rng.uniform([-self.reach, -self.reach, z_low], [self.reach, self.reach, z_high])
            if self.contains(p) and np.linalg.norm(p - SHOULDER) <= self.reach - 0.02:
                return p


@dataclass
class ReachTask:
    """Start, goal, reward and success of the reach task (the thesis's URReach objective)."""

    start: np.ndarray = field(default_factory=lambda: THESIS_START.copy())
    goal: np.ndarray = field(default_factory=lambda: THESIS_GOAL.copy())
    random_start: bool = False
    random_goal: bool = False
    tolerance: float = 0.02
    workspace: Workspace = field(default_factory=Workspace)
    min_distance: float = 0.1  # random start/goal pairs at least this far apart

    def check_point(self, p, what: str) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"the {what} must be 3 finite numbers (metres), got {p!r}")
        if not self.workspace.contains(p):
            raise ValueError(
                f"the {what} {np.round(p, 4).tolist()} is unreachable: outside the workspace (within "
                f"{self.workspace.reach} m of the shoulder {SHOULDER.tolist()}, z >= {self.workspace.z_min} m, "
                f"at least {self.workspace.r_min} m from the base axis)")
        return p.copy()

    def sample(self, rng: np.random.Generator, options: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(start, goal) for a new episode; ``options`` may set "start" and/or "goal" explicitly."""
        options = options or {}
        start = options.get("start")
        goal = options.get("goal")
        if start is None:
            start = self.workspace.sample(rng) if self.random_start else self.start
        if goal is None:
            goal = self.workspace.sample(rng) if self.random_goal else self.goal
            while self.random_goal and np.linalg.norm(goal - start) < self.min_distance:
                goal = self.workspace.sample(rng)
        return self.check_point(start, "start"), self.check_point(goal, "goal")

    @staticmethod
    def reward(tcp, goal) -> np.ndarray:
        """r = -||goal - tcp|| (metres), vectorised over leading axes."""
        return -np.linalg.norm(np.asarray(goal) - np.asarray(tcp), axis=-1)


def observation_space() -> gym.spaces.Box:
    low = np.array([-1.0] * 6 + [-2.0] * 3, dtype=np.float32)
    return gym.spaces.Box(low, -low, dtype=np.float32)


def action_space(continuous: bool, step_size: float = STEP_SIZE) -> gym.spaces.Space:
    if continuous:
        return gym.spaces.Box(-step_size, step_size, shape=(3,), dtype=np.float32)
    return gym.spaces.Discrete(6)


def decode_action(action, continuous: bool, step_size: float = STEP_SIZE) -> np.ndarray:
    """The TCP displacement (3,) in metres for one action; see the module docstring for the rules."""
    if continuous:
        a = np.asarray(action, dtype=float)
        if a.shape != (3,):
            raise ValueError(f"a continuous action must have shape (3,) (metres), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the action contains NaN or infinite values: {a.tolist()}")
        return np.clip(a, -step_size, step_size)
    if isinstance(action, (int, np.integer)) and 0 <= action < 6:  # the common case, fast
        return _MOVES_CACHE.setdefault(step_size, DISCRETE_MOVES * step_size)[int(action)]
    if isinstance(action, (float, np.floating)) and not np.isfinite(action):
        raise ValueError(f"the action is {action}: NaN or infinite values are not actions")
    try:
        index = int(action)
    except (TypeError, ValueError):
        raise ValueError(f"a discrete action must be an integer in 0..5, got {action!r}") from None
    if index != action or not 0 <= index < 6:
        raise ValueError(f"a discrete action must be an integer in 0..5, got {action!r}")
    return DISCRETE_MOVES[index] * step_size


_MOVES_CACHE: dict[float, np.ndarray] = {}


def make_observation(tcp, goal) -> np.ndarray:
    tcp = np.asarray(tcp, dtype=np.float32)
    goal = np.asarray(goal, dtype=np.float32)
    return np.concatenate([tcp, goal, goal - tcp], axis=-1)


class ReachEnv(gym.Env):
    """A reach task played by a robot: the Gymnasium interface around a robot and a :class:`ReachTask`.

    ``robot`` must offer ``reset(start, goal) -> tcp`` (raising ``ValueError`` if it cannot get there),
    ``move(target) -> (tcp, info)``, ``render(tcp, goal) -> image`` and ``close()``. Subclasses only build
    the robot (see ``TCPReachEnv``, ``UR5ReachEnv``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, robot, task: ReachTask, *, continuous: bool = False, step_size: float = STEP_SIZE,
                 max_steps: int = MAX_STEPS, collision_penalty: float = 1.0, terminate_on_collision: bool = False,
                 render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.robot, self.task = robot, task
        self.continuous, self.step_size, self.max_steps = continuous, float(step_size), int(max_steps)
        self.collision_penalty, self.terminate_on_collision = float(collision_penalty), terminate_on_collision
        self.render_mode = render_mode
        self.observation_space = observation_space()
        self.action_space = action_space(continuous, self.step_size)
        self.tcp = task.start.copy()
        self.goal = task.goal.copy()
        self.steps = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start, goal = self.task.sample(self.np_random, options)
        self.tcp = np.asarray(self.robot.reset(start, goal), dtype=float)
        self.goal, self.steps = goal, 0
        return make_observation(self.tcp, self.goal), {"distance": float(np.linalg.norm(goal - self.tcp))}

    def step(self, action):
        delta = decode_action(action, self.continuous, self.step_size)
        wanted = self.tcp + delta
        inside = self.task.workspace.contains_point(wanted)
        target = wanted if inside else self.task.workspace.project(wanted)
        self.tcp, info = self.robot.move(target)
        self.steps += 1
        d = self.goal - self.tcp
        distance = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        collision = bool(info.get("collision", False))
        reward = -distance - (self.collision_penalty if collision else 0.0)  # ReachTask.reward, in floats
        success = distance <= self.task.tolerance
        terminated = success or (collision and self.terminate_on_collision)
        truncated = (not terminated) and self.steps >= self.max_steps
        info.update(distance=distance, is_success=success, clipped=not inside)
        obs = np.empty(9, dtype=np.float32)
        obs[:3], obs[3:6] = self.tcp, self.goal
        obs[6:] = obs[3:6] - obs[:3]  # as make_observation: in float32
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self.robot.render(self.tcp, self.goal)
        return None

    def close(self):
        self.robot.close()

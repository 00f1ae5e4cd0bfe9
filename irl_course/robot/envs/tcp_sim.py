"""The TCP simulation (thesis §7.3): the reach task with transforms only, single and batched.

The thesis replaced Gazebo by an environment that keeps only the transforms of the base, the TCP and the
goal: no kinematics, dynamics or collisions, so a step costs microseconds and never becomes unstable (thesis
§7.3.1 measured about 3 ms per step with a DQN in the loop, against 0.1 s to over 10 s in Gazebo). Here the
TCP is a point that moves by the relative action and is kept inside the UR5's reachable workspace above a
virtual table (:class:`~irl_course.robot.envs.core.Workspace`). Actions, observation, reward and episode
ends are those of :mod:`irl_course.robot.envs.core` (shared with the PyBullet UR5, so an agent trained here
can be fine-tuned there, thesis §7.4).

* :class:`TCPReachEnv` - ``irl_course/TCPReach-v0`` (discrete) and ``irl_course/TCPReachContinuous-v0``.
* :class:`BatchedTCPReach` - N TCP simulations stepped in one numpy call, the same numbers as N single envs.
* :class:`TCPReachVectorEnv` - a Gymnasium ``VectorEnv`` on top of it (NEXT_STEP autoreset).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from irl_course.robot.envs.core import (
    DISCRETE_MOVES,
    MAX_STEPS,
    STEP_SIZE,
    ReachEnv,
    ReachTask,
    Workspace,
    action_space,
    make_observation,
    observation_space,
)
from irl_course.robot.envs.ur5_kinematics import SHOULDER


class TCPRobot:
    """The TCP simulation's "robot": the TCP goes exactly where it is commanded (a transform update)."""

    def __init__(self, workspace: Workspace):
        self.workspace = workspace

    def reset(self, start, goal):
        return np.array(start, dtype=float)

    def move(self, target):
        return target, {}

    def render(self, tcp, goal):
        return render_points(tcp, goal, self.workspace)

    def close(self):
        pass


class TCPReachEnv(ReachEnv):
    """The TCP simulation of the reach task. Default task: the thesis's start and goal, 1.08 m apart (§7.2.2).

    Keyword arguments: ``continuous`` (Box actions instead of Discrete(6)), ``random_start``/``random_goal``
    (uniform in the workspace), ``start``/``goal`` (fixed points; an unreachable one raises ``ValueError``),
    ``tolerance`` (success radius, 0.02 m), ``step_size`` (0.02 m), ``max_steps`` (100), ``render_mode``.
    ``reset(options={"start": ..., "goal": ...})`` overrides them for one episode.
    """

    def __init__(self, *, continuous: bool = False, random_start: bool = False, random_goal: bool = False,
                 start=None, goal=None, tolerance: float = 0.02, step_size: float = STEP_SIZE,
                 max_steps: int = MAX_STEPS, render_mode: str | None = None):
        task = ReachTask(random_start=random_start, random_goal=random_goal, tolerance=tolerance)
        if start is not None:
            task.start = task.check_point(start, "start")
        if goal is not None:
            task.goal = task.check_point(goal, "goal")
        super().__init__(TCPRobot(task.workspace), task, continuous=continuous, step_size=step_size,
                         max_steps=max_steps, render_mode=render_mode)


class BatchedTCPReach:
    """N TCP simulations stepped together; environment i behaves exactly like ``TCPReachEnv`` reset with
    seed ``seed + i``.

    ``reset(seed)`` returns obs (N, 9); ``step(actions)`` takes (N,) ints or (N, 3) floats and returns
    obs (N, 9), reward (N,), terminated (N,), truncated (N,) and an info dict of (N,) arrays. Finished
    environments are not reset automatically: call ``reset(mask=...)`` (or use :class:`TCPReachVectorEnv`).
    """

    def __init__(self, num_envs: int, *, continuous: bool = False, random_start: bool = False,
                 random_goal: bool = False, tolerance: float = 0.02, step_size: float = STEP_SIZE,
                 max_steps: int = MAX_STEPS):
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs, self.continuous, self.step_size, self.max_steps = num_envs, continuous, step_size, max_steps
        self.task = ReachTask(random_start=random_start, random_goal=random_goal, tolerance=tolerance)
        self.moves = DISCRETE_MOVES * step_size
        self.tcp = np.tile(self.task.start, (num_envs, 1))
        self.goal = np.tile(self.task.goal, (num_envs, 1))
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.rngs = [np.random.default_rng(i) for i in range(num_envs)]
        self.single_observation_space = observation_space()
        self.single_action_space = action_space(continuous, step_size)

    def reset(self, seed: int | None = None, mask=None) -> np.ndarray:
        """Reset all environments (or those where ``mask`` is True); ``seed`` re-seeds environment i with
        ``seed + i`` (the same generator as ``TCPReachEnv.reset(seed=seed + i)``)."""
        if seed is not None:
            self.rngs = [gym.utils.seeding.np_random(seed + i)[0] for i in range(self.num_envs)]
        idx = range(self.num_envs) if mask is None else np.flatnonzero(mask)
        for i in idx:
            self.tcp[i], self.goal[i] = self.task.sample(self.rngs[i])
            self.steps[i] = 0
        return make_observation(self.tcp, self.goal)

    def step(self, actions):
        actions = np.asarray(actions)
        if self.continuous:
            if actions.shape != (self.num_envs, 3):
                raise ValueError(f"continuous actions must have shape ({self.num_envs}, 3), got {actions.shape}")
            if not np.all(np.isfinite(actions)):
                raise ValueError("the actions contain NaN or infinite values")
            delta = np.clip(actions.astype(float), -self.step_size, self.step_size)
        else:
            if actions.shape != (self.num_envs,) or actions.dtype.kind not in "iu":
                raise ValueError(f"discrete actions must be an integer array of shape ({self.num_envs},) "
                                 f"with values 0..5, got dtype {actions.dtype} shape {actions.shape}")
            if actions.min() < 0 or actions.max() > 5:
                raise ValueError(f"discrete actions must be in 0..5, got values {np.unique(actions).tolist()}")
            delta = self.moves[actions]
        wanted = self.tcp + delta
        self.tcp = self.task.workspace.project(wanted)  # the TCP goes where it is commanded (inside)
        self.steps += 1
        distance = np.linalg.norm(self.goal - self.tcp, axis=1)
        terminated = distance <= self.task.tolerance
        truncated = ~terminated & (self.steps >= self.max_steps)
        info = {"distance": distance, "is_success": terminated, "clipped": np.any(self.tcp != wanted, axis=1)}
        return make_observation(self.tcp, self.goal), -distance, terminated, truncated, info


class TCPReachVectorEnv(gym.vector.VectorEnv):
    """A Gymnasium VectorEnv over :class:`BatchedTCPReach` with NEXT_STEP autoreset (Gymnasium 1.x default):
    the step after an episode ended resets that environment and returns its first observation, reward 0."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, **kwargs):
        self.batch = BatchedTCPReach(num_envs, **kwargs)
        self.num_envs = num_envs
        self.single_observation_space = self.batch.single_observation_space
        self.single_action_space = self.batch.single_action_space
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._done[:] = False
        return self.batch.reset(seed=seed), {}

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.batch.step(actions)
        if np.any(self._done):  # NEXT_STEP: the envs that ended last step are reset now, their step ignored
            first = self.batch.reset(mask=self._done)
            obs[self._done] = first[self._done]
            reward[self._done] = 0.0
            terminated[self._done] = False
            truncated[self._done] = False
        self._done = terminated | truncated
        return obs, reward, terminated, truncated, info


# -- a tiny rasteriser: top view (x, y) and side view (x, z) --------------------------------------------
def _disk(img, centre, radius, colour):
    h, w = img.shape[:2]
    r = int(np.ceil(radius))
    cy, cx = int(round(centre[1])), int(round(centre[0]))
    ys, xs = np.ogrid[max(cy - r, 0):min(cy + r + 1, h), max(cx - r, 0):min(cx + r + 1, w)]
    mask = (ys - cy) ** 2 + (xs - cx) ** 2 <= radius ** 2
    img[max(cy - r, 0):min(cy + r + 1, h), max(cx - r, 0):min(cx + r + 1, w)][mask] = colour


def render_points(tcp, goal, workspace: Workspace, *, width: int = 320, height: int = 240) -> np.ndarray:
    """An RGB uint8 image (height, width, 3): left the top view, right the side view (x, z); the workspace
    boundary in grey, the TCP in orange, the goal in dark grey (the thesis's Figure 7.4 colours)."""
    img = np.full((height, width, 3), 255, dtype=np.uint8)
    half = width // 2
    scale = 0.45 * min(half, height) / workspace.reach
    t = np.linspace(0, 2 * np.pi, 400)
    for panel, (i, j, centre, lift) in enumerate([(0, 1, SHOULDER[[0, 1]], 0.0), (0, 2, SHOULDER[[0, 2]], 0.3)]):
        ox, oy = half * panel + half / 2, height / 2

        def px(p):  # world (metres) -> pixel (column, row); the side view is shifted down by `lift`
            return np.array([ox + p[i] * scale, oy - (p[j] - lift) * scale])

        ring = np.stack([centre[0] + workspace.reach * np.cos(t), centre[1] + workspace.reach * np.sin(t)], 1)
        for q in ring:
            pt = np.zeros(3)
            pt[i], pt[j] = q
            _disk(img, px(pt), 1, (170, 170, 170))
        if j == 2:  # the table
            for x in np.linspace(-workspace.reach, workspace.reach, 200):
                _disk(img, px(np.array([x, 0, 0.0])), 1, (120, 90, 60))
        _disk(img, px(np.zeros(3)), 4, (40, 40, 40))
        _disk(img, px(np.asarray(goal)), 6, (110, 110, 110))
        _disk(img, px(np.asarray(tcp)), 5, (240, 130, 20))
    img[:, half - 1:half + 1] = 200
    return img


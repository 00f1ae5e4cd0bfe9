"""``irl_course/UR5MeatHookJoint-v0``: the meat-hook task with relative joint-angle actions, no IK in the loop.

The thesis moved the TCP and left the joint space to future work (§9): every TCP action of the other
meat-hook envs goes through inverse kinematics, which hides the arm from the learner. Here the learner turns
the six joints itself:

* **action**: ``Box(-0.1, 0.1, (6,))`` rad, added to the joint angles, ``q' = clip(q + a, limits)``
  (the joint limits of :mod:`~irl_course.robot.envs.ur5_kinematics`, +-pi). Values outside the box are
  clipped; NaN or infinite values raise ``ValueError``. Why 0.1 rad: the demonstrations' 2 cm TCP steps,
  played as tool-down joint moves, need up to 0.07 rad a step (the elbow, near the table edge); at the
  start 0.1 rad moves the TCP by 7.9 cm (base, shoulder), 5.3 cm (elbow), 1.1-1.5 cm (wrists 1, 2) and
  not at all (wrist 3, which turns the tool about its own axis);
* **TCP**: the meat's hanging point, by forward kinematics - the flange of ``forward_kinematics(q)`` plus
  ``HANG_OFFSET`` (3 cm) along the tool axis, as on the kinematic UR5. The tool may tilt: nothing keeps the
  meat hanging down, and ``info["tool_tilt"]`` (rad from straight down) says how far it is from it;
* **observation, reward, success, episode end**: the meat-hook task's own
  (:mod:`~irl_course.robot.envs.meat_hook_task`): ``[P, d_v, d_g, t / T]``, ``w . phi(s')``, the from-above
  test at the hook (terminated), 75 steps (truncated). ``joint_observation=True`` appends the six joint
  angles (a policy of P alone cannot know what a joint move does: the same P has many wrist poses);
* **start**: drawn from the human start spread like the TCP env (``reset(seed=)``,
  ``options={"start": p}``), with the arm tool-down there (one IK solve at reset, from the configuration
  at the human mean, so every start is on the same IK branch);
* **the workspace**: a move whose hanging point would leave the workspace (the table, the column about the
  base, the reach) is refused - the joints stay - and ``info["clipped"]`` is True.

No physics, no contacts: a pure kinematic chain, about as fast as the TCP simulation.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from irl_course.robot.envs.meat_hook_task import MAX_STEPS, NOMINAL_START, MeatHookTask
from irl_course.robot.envs.meat_hook_ur5 import _start_configuration, tool_down_ik, tool_frames
from irl_course.robot.envs.ur5_kinematics import JOINT_LIMITS

JOINT_STEP = 0.1         # rad: the largest joint move of one step
HANG_OFFSET = 0.03       # m: the hanging point below the flange, along the tool axis
_LOW, _HIGH = JOINT_LIMITS[:, 0].copy(), JOINT_LIMITS[:, 1].copy()


def hanging_point(q) -> tuple[np.ndarray, np.ndarray]:
    """The meat's hanging point and the tool axis at joints ``q`` (6,): with the flange pose
    T = forward_kinematics(q), P = T[:3, 3] + HANG_OFFSET T[:3, 2]. Computed by ``tool_frames``, the same
    product of DH transforms in plain floats (3x faster for one configuration; the tests check it against
    ``forward_kinematics``)."""
    _, _, p, r = tool_frames(q)
    return np.array([p[k] + HANG_OFFSET * r[k] for k in range(3)]), np.array(r)


def _decode(action) -> np.ndarray:
    a = np.asarray(action)
    if a.shape != (6,) or a.dtype.kind not in "iuf":
        raise ValueError(f"an action must be 6 joint moves (rad), shape (6,), got {a.dtype} shape {a.shape}")
    a = a.astype(float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"the action contains NaN or infinite values: {a.tolist()}")
    return np.clip(a, -JOINT_STEP, JOINT_STEP)


class UR5MeatHookJointEnv(gym.Env):
    """The meat-hook task played in joint space (module docstring). Keyword arguments as
    ``TCPMeatHookEnv`` (``viapoints``, ``weights``, ``random_start``, ``demonstrations``, ``max_steps``) plus
    ``joint_observation`` (False)."""

    metadata = {"render_modes": []}

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, joint_observation: bool = False):
        self.task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations,
                                 random_start=random_start, max_steps=max_steps)
        self.n_viapoints = self.task.n
        self.joint_observation = bool(joint_observation)
        space = self.task.observation_space()
        if self.joint_observation:
            low, high = JOINT_LIMITS[:, 0].astype(np.float32), JOINT_LIMITS[:, 1].astype(np.float32)
            space = gym.spaces.Box(np.concatenate([space.low, low]), np.concatenate([space.high, high]),
                                   dtype=np.float32)
        self.observation_space = space
        self.action_space = gym.spaces.Box(-JOINT_STEP, JOINT_STEP, shape=(6,), dtype=np.float32)
        self.q_home = np.array(_start_configuration(tuple(float(c) for c in NOMINAL_START), HANG_OFFSET))
        self.q = self.q_home.copy()
        self.tcp, _ = hanging_point(self.q)
        self.dmin = self.task.viapoint_distances(self.tcp)
        self.steps, self.armed = 0, False

    def _obs(self) -> np.ndarray:
        obs = self.task.observe(self.tcp, self.dmin, self.steps, float(self.task.goal_distance(self.tcp)))
        if self.joint_observation:
            obs = np.concatenate([obs, self.q.astype(np.float32)])
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = self.task.sample_start(self.np_random, options)
        self.q = self._place(start)
        self.tcp, _ = self._move(self.q, reset=True)
        self.dmin = self.task.viapoint_distances(self.tcp)
        self.steps = 0
        self.armed = bool(self.task.approach_armed(self.tcp, False))      # success rule 5, from P_0
        obs = self._obs()
        return obs, {"distance": float(obs[3 + self.n_viapoints]), "is_success": False}

    def step(self, action):
        a = _decode(action)
        q_new = np.clip(self.q + a, _LOW, _HIGH)                                  # q' = clip(q + a)
        inside = bool(self.task.workspace.contains_point(hanging_point(q_new)[0]))
        if inside:                              # else refused: the hanging point would leave the workspace
            self.q = q_new
        prev = self.tcp
        self.tcp, extra = self._move(self.q)
        axis = hanging_point(self.q)[1]
        self.steps += 1
        np.minimum(self.dmin, self.task.viapoint_distances(self.tcp), out=self.dmin)   # running minima
        obs = self._obs()
        reward = float(self.task.reward(obs[:self.n_viapoints + 5]))      # Eq. 8.3: w . phi(s_{t+1})
        d_goal = float(obs[3 + self.n_viapoints])
        self.armed = bool(self.task.approach_armed(self.tcp, self.armed))
        success = bool(self.task.is_success(prev, self.tcp, self.armed, d_goal))
        truncated = (not success) and self.steps >= self.task.max_steps
        tilt = float(np.arccos(np.clip(-axis[2], -1.0, 1.0)))                 # angle from (0, 0, -1)
        info = {"distance": d_goal, "is_success": success, "clipped": not inside, "tool_tilt": tilt, **extra}
        return obs, reward, success, truncated, info

    # -- the robot: a kinematic chain here, the motor-driven UR5 in meat_hook_physics ---------------------
    def _place(self, start) -> np.ndarray:
        """The joints at ``start``: the tool pointing down there (one IK solve from the human mean's)."""
        q, _, _, err = tool_down_ik(np.asarray(start) + [0.0, 0.0, HANG_OFFSET], self.q_home)
        if err > 1e-3:
            raise ValueError(f"the start {np.round(start, 4).tolist()} is unreachable by the UR5 with the tool "
                             f"pointing down (IK error {err:.3g} m)")
        return q

    def _move(self, q, reset: bool = False) -> tuple[np.ndarray, dict]:
        """Go to the joints ``q``; returns the TCP reached and any info to add: the chain is exactly there."""
        return hanging_point(q)[0], {}

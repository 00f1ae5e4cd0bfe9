"""The meat-hook environment: :class:`MeatHookEnv` joins a :class:`~irl_course.robot.envs.meat_hook_task.MeatHookTask`
and a robot (thesis §7.3, §8.2).

* :class:`TCPMeatHookEnv` - ``irl_course/MeatHook-v0``: the task in the TCP simulation
  (:class:`~irl_course.robot.envs.tcp_sim.TCPRobot`);
* :class:`MeatHookVectorEnv` - the same task in ``num_envs`` TCP simulations stepped by one numpy call, a
  ``gymnasium.vector.VectorEnv`` in NEXT_STEP autoreset mode and the vector entry point of
  ``irl_course/MeatHook-v0``: ``gymnasium.make_vec("irl_course/MeatHook-v0", num_envs=E,
  vectorization_mode="vector_entry_point", viapoints=N)``. Env i after ``reset(seed=s)`` behaves step for
  step like ``gymnasium.make("irl_course/MeatHook-v0").reset(seed=s + i)``, its autoresets included;
* :class:`ScaledActions` / :class:`ScaledVectorActions` - actions in [-1, 1]^3, played as 0.02 a m (what
  an RL engineer gives a learner: unit actions, not metres);
* the demonstrations in the env's spaces (:func:`demonstrations_to_trajectories`) and replaying paths
  (:class:`ExpertReplay`, :func:`replay`), shared by the TCP simulation and the UR5
  (:mod:`~irl_course.robot.envs.meat_hook_ur5`).

Observation, action, reward, success and start: :mod:`~irl_course.robot.envs.meat_hook_task`.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from irl_course.robot.envs.meat_hook_task import (
    MAX_STEPS,
    STEP_SIZE,
    MeatHookTask,
    _decode,
    _project_point,
    check_paths,
    meat_hook_features,
)
from irl_course.robot.envs.tcp_sim import TCPRobot


class MeatHookEnv(gym.Env):
    """The meat-hook task played by a robot (TCP simulation or UR5); see the module docstring.

    ``robot`` offers ``reset(start, goal) -> P``, ``move(target) -> (P, info)`` (``info["contact"]`` on
    a contact), ``render(P, goal)`` and ``close()``. ``contact_penalty`` (default 0, so that the reward is
    exactly ``w . phi``) is subtracted on a step with a contact. ``info`` after a step: ``distance`` (d_g),
    ``is_success``, ``clipped``, ``contacts`` (steps with a contact so far this episode), plus the robot's.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, robot, task: MeatHookTask, *, contact_penalty: float = 0.0, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.robot, self.task = robot, task
        self.contact_penalty = float(contact_penalty)
        self.render_mode = render_mode
        self.observation_space = task.observation_space()
        self.action_space = task.action_space()
        self.n_viapoints = task.n
        self.tcp = task.spread.mean.copy()
        self.dmin = task.viapoint_distances(self.tcp)
        self.steps = 0
        self.contacts = 0
        self._goal = task.goal
        self._gx, self._gy, self._gz = (float(c) for c in task.goal)
        self._VT = np.ascontiguousarray(task.viapoints.T)       # (3, N): contiguous rows for the step
        self._w_obs = task.obs_weights

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def features(self, obs) -> np.ndarray:
        """phi(obs) = [d_g, d_v] (Eq. 8.3) for this env's N."""
        return meat_hook_features(obs, self.n_viapoints)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = self.task.sample_start(self.np_random, options)
        self.tcp = np.array(self.robot.reset(start, self._goal), dtype=float)
        self.dmin = self.task.viapoint_distances(self.tcp)
        self.steps, self.contacts = 0, 0
        self.armed = bool(self.task.approach_armed(self.tcp, False))     # success rule 5, from P_0
        obs = self.task.observe(self.tcp, self.dmin, 0)
        return obs, {"distance": float(obs[3 + self.n_viapoints]), "is_success": False, "contacts": 0}

    def step(self, action):
        ax, ay, az = _decode(action)
        prev = self.tcp
        x0, y0, z0 = prev.tolist()
        wanted = (x0 + ax, y0 + ay, z0 + az)
        task = self.task
        inside = task.workspace.contains_point(wanted)
        target = np.array(wanted) if inside else _project_point(task.workspace, *wanted)
        self.tcp, info = self.robot.move(target)
        self.steps += 1
        p = self.tcp
        d = self._VT - p[:, None]                 # running minima (Table 8.2): (3, N), one row per coordinate
        d *= d
        dv = d[0] + d[1]
        dv += d[2]
        np.minimum(self.dmin, np.sqrt(dv, out=dv), out=self.dmin)
        px, py, pz = p.tolist()
        dg = math.sqrt((px - self._gx) ** 2 + (py - self._gy) ** 2 + (pz - self._gz) ** 2)
        obs = task.observe(p, self.dmin, self.steps, dg)
        reward = float(task.reward(obs))                            # Eq. 8.3: w . [d_g, d_v] of s_{t+1}
        if info.get("contact", False):
            self.contacts += 1
            reward -= self.contact_penalty
        self.armed = armed = bool(task.approach_armed(p, self.armed))
        success = bool(task.is_success(prev, p, armed, dg))
        truncated = (not success) and self.steps >= task.max_steps
        info.update(distance=dg, is_success=success, clipped=not inside, contacts=self.contacts)
        return obs, reward, success, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self.robot.render(self.tcp, self._goal)
        return None

    def close(self):
        self.robot.close()


class TCPMeatHookEnv(MeatHookEnv):
    """``irl_course/MeatHook-v0``: the meat-hook task in the TCP simulation (thesis §7.3, §8.2).

    Keyword arguments: ``viapoints`` (2, 4, 100 or an (N, 3) array), ``weights`` (None: the baseline),
    ``random_start`` (True: from the human spread), ``demonstrations`` (the paths N = 100 and the start
    spread come from), ``max_steps`` (75), ``render_mode``."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, render_mode: str | None = None):
        task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start,
                            max_steps=max_steps)
        super().__init__(TCPRobot(task.workspace), task, render_mode=render_mode)



class MeatHookVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` TCP meat-hook simulations stepped together (a Gymnasium ``VectorEnv``, NEXT_STEP autoreset).

    Env i behaves like ``TCPMeatHookEnv`` reset with seed ``seed + i``: its own generator draws its starts,
    the first at ``reset(seed=...)`` and each later one at its autoreset. NEXT_STEP autoreset (Gymnasium's
    default): the step that ends an episode returns its last observation; the next step of that env ignores
    its action, returns the new episode's first observation with reward 0 and ``terminated = truncated =
    False``. ``reset(options={"reset_mask": m})`` resets only the envs where m is True;
    ``options={"start": p}`` starts every env reset there at p (3,).

    The running minima are kept in float32, the observation's precision: for E x N distances a step,
    float32 arithmetic is about 5x faster here than float64, within 2e-7 m of it. The TCP positions, the
    success test and the episode ends are the single env's to the bit.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, *, viapoints=2, weights=None, random_start: bool = True,
                 demonstrations=None, max_steps: int = MAX_STEPS, task: MeatHookTask | None = None,
                 max_episode_steps: int | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None:          # gym.make_vec passes the spec's episode length
            max_steps = int(max_episode_steps)
        self.num_envs = int(num_envs)
        self.task = task if task is not None else MeatHookTask(
            viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start, max_steps=max_steps)
        self.n_viapoints = self.task.n
        self.single_observation_space = self.task.observation_space()
        self.single_action_space = self.task.action_space()
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.tcp = np.tile(self.task.spread.mean, (self.num_envs, 1))
        self._v32 = self.task.viapoints.T.astype(np.float32)      # (3, N)
        self.dmin = self._distances(self.tcp)
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.armed = np.zeros(self.num_envs, dtype=bool)           # success rule 5, per env
        self.autoreset = np.zeros(self.num_envs, dtype=bool)       # the next step of these envs is a reset
        self.rngs = [gym.utils.seeding.np_random(i)[0] for i in range(self.num_envs)]

    def _distances(self, p) -> np.ndarray:
        """||p_e - v_i|| (E, N) in float32, coordinate by coordinate (no (E, N, 3) temporary)."""
        p32 = np.asarray(p, dtype=np.float32)
        d2 = np.subtract.outer(p32[:, 0], self._v32[0])
        d2 *= d2
        for k in (1, 2):
            dk = np.subtract.outer(p32[:, k], self._v32[k])
            dk *= dk
            d2 += dk
        return np.sqrt(d2, out=d2)

    def _restart(self, idx, options=None) -> None:
        for i in idx:
            self.tcp[i] = self.task.sample_start(self.rngs[i], options)
            self.steps[i] = 0
        if len(idx):
            self.dmin[idx] = self._distances(self.tcp[idx])
            self.armed[idx] = self.task.approach_armed(self.tcp[idx], False)

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset every env (or those of ``options["reset_mask"]``); ``seed``: an int s seeds env i with s + i
        (Gymnasium's rule), or a list of one seed (or None) per env."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
            for i, s in enumerate(seeds):
                if s is not None:
                    self.rngs[i] = gym.utils.seeding.np_random(int(s))[0]
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        idx = np.arange(self.num_envs) if mask is None else np.flatnonzero(np.asarray(mask, dtype=bool))
        self._restart(idx, options)
        self.autoreset[idx] = False
        obs = self.task.observe(self.tcp, self.dmin, self.steps)
        return obs, {"distance": obs[:, 3 + self.n_viapoints].astype(float)}

    def step(self, actions):
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 3):
            raise ValueError(f"actions must have shape ({self.num_envs}, 3) (metres), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("the actions contain NaN or infinite values")
        restarting = self.autoreset.copy()
        prev = self.tcp
        wanted = prev + np.clip(a.astype(float), -STEP_SIZE, STEP_SIZE)
        self.tcp = self.task.workspace.project(wanted)
        self.steps += 1
        np.minimum(self.dmin, self._distances(self.tcp), out=self.dmin)
        d_goal = self.task.goal_distance(self.tcp)                 # once, for the observation and the success test
        self.armed = self.task.approach_armed(self.tcp, self.armed)
        terminated = self.task.is_success(prev, self.tcp, self.armed, d_goal)
        clipped = np.any(self.tcp != wanted, axis=1)
        if restarting.any():                                       # NEXT_STEP: these envs only reset
            idx = np.flatnonzero(restarting)
            self._restart(idx)
            d_goal[idx] = self.task.goal_distance(self.tcp[idx])
            terminated[idx] = False
            clipped[idx] = False
        obs = self.task.observe(self.tcp, self.dmin, self.steps, d_goal)
        reward = self.task.reward(obs)                             # Eq. 8.3: w . [d_g, d_v] of s_{t+1}
        reward[restarting] = 0.0
        truncated = ~terminated & ~restarting & (self.steps >= self.task.max_steps)
        self.autoreset = terminated | truncated
        info = {"distance": d_goal.astype(float), "is_success": terminated, "clipped": clipped}
        return obs, reward, terminated, truncated, info


class ScaledActions(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """``Box(-1, 1, (3,))`` actions, played as ``0.02 * a`` m (the meat-hook env's Box)."""

    def __init__(self, env: gym.Env, scale: float = STEP_SIZE):
        gym.utils.RecordConstructorArgs.__init__(self, scale=scale)
        gym.ActionWrapper.__init__(self, env)
        self.scale = float(scale)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)

    def action(self, action):
        return (self.scale * np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)).astype(np.float32)


class ScaledVectorActions(gym.vector.VectorActionWrapper):
    """:class:`ScaledActions` for a vector env: ``Box(-1, 1, (E, 3))`` actions, played as ``0.02 * a`` m."""

    def __init__(self, env: gym.vector.VectorEnv, scale: float = STEP_SIZE):
        super().__init__(env)
        self.scale = float(scale)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, env.num_envs)

    def actions(self, actions):
        return (self.scale * np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)).astype(np.float32)


# -- demonstrations in the env's spaces, and replaying them ------------------------------------------------

def demonstrations_to_trajectories(paths, viapoints=2, *, weights=None, demonstrations=None,
                                   max_steps: int = MAX_STEPS):
    """Expert paths (T_i, 3) as :class:`~irl_course.irl.demonstrations.Trajectories` in the TCP meat-hook
    env's own spaces: each path replayed through ``TCPMeatHookEnv`` from its first point, with actions the
    clipped successive differences ``clip(P_{t+1} - P_t, -0.02, 0.02)``. Observations, rewards (with
    ``weights``) and ``terminated`` (success) are the env's; an episode stops at success or at
    ``max_steps`` (75, as the thesis clipped its trajectories). A first point just outside the workspace
    (up to 0.1 m) is moved onto it. See :func:`check_paths` for the input checks."""
    from irl_course.irl.demonstrations import Trajectories  # noqa: PLC0415 (irl imports robot.envs lazily too)

    env = TCPMeatHookEnv(viapoints=viapoints, weights=weights, demonstrations=demonstrations, max_steps=max_steps)
    ws = env.task.workspace
    observations, actions, rewards, terminated = [], [], [], []
    for p in check_paths(paths, workspace=ws):
        obs, _ = env.reset(options={"start": ws.project(p[0])})
        o, a, r, done = [obs], [], [], False
        for target in p[1:]:
            act = np.clip(target - env.tcp, -STEP_SIZE, STEP_SIZE).astype(np.float32)
            obs, rew, done, trunc, _ = env.step(act)
            o.append(obs), a.append(act), r.append(rew)
            if done or trunc:
                break
        observations.append(np.stack(o)), actions.append(np.stack(a)), rewards.append(r), terminated.append(done)
    return Trajectories.from_episodes(observations, actions, rewards, terminated)


class ExpertReplay:
    """A scripted policy that follows one demonstration through the env: at step t it moves towards the
    path's point t + 1, ``a = clip(path[t + 1] - P_t, -0.02, 0.02)`` (t read from the observation's t / T),
    so a step lost to a contact is caught up on later. After the path's end it holds still."""

    def __init__(self, path, max_steps: int = MAX_STEPS):
        self.path = check_paths([path])[0]
        self.max_steps = int(max_steps)

    def __call__(self, obs) -> np.ndarray:
        t = int(round(float(obs[-1]) * self.max_steps))
        target = self.path[min(t + 1, len(self.path) - 1)]
        return np.clip(target - np.asarray(obs[:3], dtype=float), -STEP_SIZE, STEP_SIZE).astype(np.float32)


def replay(env, paths) -> dict:
    """Replay every path with :class:`ExpertReplay` from its own start in a meat-hook env (``gym.make``'s
    wrappers allowed). Returns arrays over the paths: ``success`` (bool), ``steps``, ``final_distance`` (m,
    to the hook tip), ``contacts`` (steps with one)."""
    base = env.unwrapped
    ws = base.task.workspace
    out = {"success": [], "steps": [], "final_distance": [], "contacts": []}
    for p in check_paths(paths, workspace=ws):
        policy = ExpertReplay(p, base.task.max_steps)
        obs, info = env.reset(options={"start": ws.project(p[0])})
        done = trunc = False
        while not (done or trunc):
            obs, _, done, trunc, info = env.step(policy(obs))
        out["success"].append(bool(info["is_success"]))
        out["steps"].append(base.steps)
        out["final_distance"].append(info["distance"])
        out["contacts"].append(info["contacts"])
    return {k: np.array(v) for k, v in out.items()}


# -- why t / T is in the observation (measured) ------------------------------------------------------------
def _follow(env: MeatHookEnv, waypoints) -> float:
    """Return-to-go of moving straight through ``waypoints`` (at most 0.02 m per axis a step) until the
    episode ends."""
    total, k = 0.0, 0
    while True:
        if k < len(waypoints) - 1 and np.linalg.norm(waypoints[k] - env.tcp) < 1e-9:
            k += 1
        _, r, terminated, truncated, _ = env.step(np.clip(waypoints[k] - env.tcp, -STEP_SIZE, STEP_SIZE))
        total += r
        if terminated or truncated:
            return total


def _time_matters(weights=(-1.0, -1.0, -1.0, -1.0, -4.0), times=(10, 60)) -> dict:
    """The measurement behind t / T in the observation (module docstring). N = 4, start at the human mean.
    From the same (P, d_v, d_g) at step t, "straight" goes over the hook top to the tip, "detour" visits the
    distraction point v_4 first. Returns, per t, the return-to-go of both, with the baseline reward and
    with ``weights``."""
    out = {}
    for label, w in (("baseline", None), ("weights", weights)):
        env = TCPMeatHookEnv(viapoints=4, weights=w, random_start=False)
        v, goal = env.task.viapoints, env.task.goal
        for t in times:
            for name, route in (("straight", [v[1], goal]), ("detour", [v[3], v[1], goal])):
                env.reset()
                env.steps = t                      # the same observation but for t / T
                out[(label, t, name)] = round(_follow(env, route), 2)
    return out


if __name__ == "__main__":
    for key, value in _time_matters().items():
        print(*key, value)

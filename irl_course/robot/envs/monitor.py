"""Time and collisions per episode: the measurement behind the thesis's stability test (§7.2.2).

The thesis trained a DQN on the discrete reach task for 100 000 steps (at most 100 per episode) and plotted,
per episode, the mean time per timestep and the accumulated number of crashed episodes (its Figures
7.5, 7.6 and 7.8). In Gazebo the time per step grew from about 0.1 s to 0.7 s and spiked above 10 s once
crashes had forced hundreds of respawns; that drift is what a simulator for RL must not have.

:class:`StepClock` wraps any environment and records, for every finished episode,

* ``env_ms``  - the mean time spent inside ``env.step`` (the simulator alone),
* ``loop_ms`` - the mean time from one ``step`` call returning to the next one returning, so it includes
  whatever the agent did in between (choosing the action, its gradient steps); the thesis's "time per
  timestep" is of this kind;
* ``reset_ms`` - the time of the ``reset`` that began the episode (Gazebo's respawns were resets),
* ``steps``, ``collisions`` (how many steps reported ``info["collision"]``) and ``crashed`` (whether any did;
  the thesis counts crashed episodes), ``return`` (the sum of rewards), and ``finished``: False for an
  episode cut short by a ``reset`` before it terminated or was truncated (recorded too, not dropped).

The first step of an episode has no previous step to time from, so ``loop_ms`` starts at the ``reset``.
Wrap the bare environment: under an autoreset wrapper (vector envs) the wrapper would never see the resets.
:func:`drift` compares the start and the end of a run, which is the figure the stability target asks for.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np


class StepClock(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Records per-episode timing, collisions and returns of the wrapped env in :attr:`records`."""

    FIELDS = ("steps", "env_ms", "loop_ms", "reset_ms", "collisions", "crashed", "return", "finished")

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        super().__init__(env)
        self._rows: list[tuple] = []
        self._start_episode(0.0)
        self._last = None

    def _start_episode(self, reset_s: float) -> None:
        self._steps, self._env_s, self._loop_s, self._reset_s = 0, 0.0, 0.0, reset_s
        self._collisions, self._return = 0, 0.0

    def _record(self, finished: bool) -> None:
        n = self._steps
        self._rows.append((n, 1e3 * self._env_s / n, 1e3 * self._loop_s / n, 1e3 * self._reset_s, self._collisions,
                           self._collisions > 0, self._return, finished))
        self._start_episode(0.0)

    def reset(self, **kwargs):
        if self._steps > 0:                   # an episode cut short by this reset
            self._record(finished=False)
        start = time.perf_counter()
        out = self.env.reset(**kwargs)
        self._last = time.perf_counter()
        self._start_episode(self._last - start)
        return out

    def step(self, action):
        start = time.perf_counter()
        obs, reward, terminated, truncated, info = self.env.step(action)
        end = time.perf_counter()
        self._steps += 1
        self._env_s += end - start
        self._loop_s += end - (self._last if self._last is not None else start)
        self._last = end
        self._collisions += bool(info.get("collision", False))
        self._return += float(reward)
        if terminated or truncated:
            self._record(finished=True)
        return obs, reward, terminated, truncated, info

    @property
    def records(self) -> dict[str, np.ndarray]:
        """One entry per recorded episode, a NumPy array per name in :attr:`FIELDS`."""
        rows = np.array(self._rows, dtype=float).reshape(-1, len(self.FIELDS))
        out = {k: rows[:, i] for i, k in enumerate(self.FIELDS)}
        for k in ("steps", "collisions"):
            out[k] = out[k].astype(int)
        for k in ("crashed", "finished"):
            out[k] = out[k].astype(bool)
        return out


def drift(per_episode_ms: np.ndarray, steps: np.ndarray, fraction: float = 0.1) -> dict[str, float]:
    """How the time per step moved over a run: the step-weighted mean of the first and last ``fraction`` of
    the episodes, their ratio, and the slope of a least-squares line through all episodes (ms per 100
    episodes)."""
    per_episode_ms, steps = np.asarray(per_episode_ms, dtype=float), np.asarray(steps, dtype=float)
    if per_episode_ms.shape != steps.shape or per_episode_ms.size < 10:
        raise ValueError(f"need matching arrays of at least 10 episodes, got {per_episode_ms.shape} and {steps.shape}")
    k = max(1, int(round(fraction * per_episode_ms.size)))
    first = float(np.average(per_episode_ms[:k], weights=steps[:k]))
    last = float(np.average(per_episode_ms[-k:], weights=steps[-k:]))
    slope = float(np.polyfit(np.arange(per_episode_ms.size), per_episode_ms, 1)[0])
    return {"first_ms": first, "last_ms": last, "ratio": last / first, "slope_ms_per_100_episodes": 100 * slope}


# The DQN of the stability test: thesis §7.2.2 gives only "a DQN agent", 100 000 steps, <= 100 steps per episode,
# 0.02 m TCP steps; the rest are ordinary DQN settings (one gradient step every 4 env steps).
STABILITY_DQN = dict(learning_starts=1_000, train_freq=4, gradient_steps=1, target_update_interval=500,
                     exploration_fraction=0.3, exploration_final_eps=0.05, learning_rate=1e-3, batch_size=64,
                     hidden=(64, 64))


def stability_test(env_id: str = "irl_course/UR5Reach-v0", *, total_steps: int = 100_000, seed: int = 0,
                   progress: bool | None = None, **dqn_kwargs) -> dict[str, np.ndarray]:
    """Thesis §7.2.2: a DQN learns the discrete reach task (the thesis's start and goal by default) for
    ``total_steps`` steps while :class:`StepClock` times every episode. Returns its :attr:`~StepClock.records`
    plus ``"greedy_from"``: the first episode that began after epsilon reached its final value. Before that the
    share of greedy actions (one network forward pass each) grows from 0 to 1 - epsilon, and gradient steps
    start after ``learning_starts``, so the agent's time per step rises for reasons that have nothing to do
    with the simulator; drift is measured from ``greedy_from`` on."""
    from irl_course.deep.dqn import dqn

    settings = {**STABILITY_DQN, **dqn_kwargs}
    env = StepClock(gym.make(env_id))
    try:
        dqn(env, total_steps=total_steps, seed=seed, eval_every=0, progress=progress, **settings)
    finally:
        env.close()
    records = env.records
    started = np.cumsum(records["steps"]) - records["steps"]          # env steps before each episode began
    explored = max(settings["learning_starts"], settings["exploration_fraction"] * total_steps)
    records["greedy_from"] = np.array(int(np.searchsorted(started, explored)))
    return records

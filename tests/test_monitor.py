"""StepClock / drift / stability_test (irl_course.robot.envs.monitor): the stability test of thesis §7.2.2."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest

from irl_course.robot.envs.monitor import StepClock, drift, stability_test


class Scripted(gym.Env):
    """Episodes of 5 steps; steps 2 and 3 of every episode report a collision; each step sleeps 1 ms."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        time.sleep(0.001)
        return np.zeros(1, np.float32), 0.0, False, self.t == 5, {"collision": self.t in (2, 3)}


def test_step_clock_counts_steps_collisions_and_time_per_episode():
    env = StepClock(Scripted())
    for _ in range(3):
        env.reset()
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(0)
            time.sleep(0.002)            # the "agent" between steps: counted in loop_ms, not in env_ms
            done = term or trunc
    env.reset()
    env.step(0)                           # an unfinished episode is not recorded
    rec = env.records
    assert list(rec["steps"]) == [5, 5, 5]
    assert list(rec["collisions"]) == [2, 2, 2] and rec["crashed"].all()
    assert np.all(rec["env_ms"] >= 1.0) and np.all(rec["env_ms"] < 2.5)
    # loop time: the first step counts from reset, the others include the 2 ms "agent" pause
    assert np.all(rec["loop_ms"] > rec["env_ms"] + 1.0)


def test_drift_of_flat_and_growing_timings():
    steps = np.full(100, 100)
    flat = drift(np.full(100, 0.5), steps)
    assert flat["ratio"] == pytest.approx(1.0) and flat["slope_ms_per_100_episodes"] == pytest.approx(0.0, abs=1e-12)
    growing = drift(np.linspace(100, 700, 100), steps)           # the thesis's Gazebo: 0.1 s -> 0.7 s
    assert growing["ratio"] > 4 and growing["slope_ms_per_100_episodes"] == pytest.approx(600 / 99 * 100)
    with pytest.raises(ValueError, match="at least 10 episodes"):
        drift(np.ones(5), np.ones(5))


def test_stability_test_on_the_tcp_simulation():
    rec = stability_test("irl_course/TCPReach-v0", total_steps=1_500, seed=0, progress=False)
    assert rec["steps"].sum() <= 1_500 and rec["steps"].max() <= 100
    assert int(rec["learning_from"]) >= 1
    started = np.cumsum(rec["steps"]) - rec["steps"]
    assert started[int(rec["learning_from"])] >= 1_000 > started[int(rec["learning_from"]) - 1]
    assert rec["collisions"].sum() == 0            # the TCP simulation has nothing to collide with

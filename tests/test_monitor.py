"""StepClock / drift / stability_test (irl_course.robot.envs.monitor): the stability test of thesis §7.2.2."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from irl_course.robot.envs import monitor
from irl_course.robot.envs.monitor import StepClock, drift, stability_test


class FakeClock:
    """time.perf_counter for monitor.py: advances only when told to, so the timing test cannot flake."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.fixture
def clock(monkeypatch):
    fake = FakeClock()
    monkeypatch.setattr(monitor.time, "perf_counter", fake)
    return fake


class Scripted(gym.Env):
    """Episodes of 5 steps with reward 1; steps 2 and 3 report a collision; a step takes 1 ms, a reset 3 ms."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, clock):
        self.clock = clock

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.clock.now += 0.003
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        self.clock.now += 0.001
        return np.zeros(1, np.float32), 1.0, False, self.t == 5, {"collision": self.t in (2, 3)}


def test_step_clock_counts_steps_collisions_and_time_per_episode(clock):
    env = StepClock(Scripted(clock))
    for _ in range(3):
        env.reset()
        clock.now += 0.002                # the "agent" before each step: in loop_ms, not in env_ms
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(0)
            clock.now += 0.002
            done = term or trunc
    env.reset()
    env.step(0)                           # an episode cut short by a reset is recorded as unfinished
    env.reset()
    rec = env.records
    assert list(rec["steps"]) == [5, 5, 5, 1]
    assert list(rec["finished"]) == [True, True, True, False]
    assert list(rec["collisions"]) == [2, 2, 2, 0] and list(rec["crashed"]) == [True, True, True, False]
    assert list(rec["return"]) == [5.0, 5.0, 5.0, 1.0]
    np.testing.assert_allclose(rec["env_ms"], 1.0)
    np.testing.assert_allclose(rec["loop_ms"], [3.0, 3.0, 3.0, 1.0])   # 2 ms agent + 1 ms env; the last had no pause
    np.testing.assert_allclose(rec["reset_ms"], 3.0)


def test_step_clock_can_be_remade_from_its_spec():
    env = StepClock(gym.make("irl_course/TCPReach-v0"))
    copy = gym.make(env.spec)             # what dqn/ddpg do to get evaluation copies
    assert isinstance(copy, StepClock)
    copy.close(), env.close()


def test_drift_of_flat_and_growing_timings():
    steps = np.full(100, 100)
    flat = drift(np.full(100, 0.5), steps)
    assert flat["ratio"] == pytest.approx(1.0) and flat["slope_ms_per_100_episodes"] == pytest.approx(0.0, abs=1e-12)
    growing = drift(np.linspace(100, 700, 100), steps)           # the thesis's Gazebo: 0.1 s -> 0.7 s
    assert growing["ratio"] > 4 and growing["slope_ms_per_100_episodes"] == pytest.approx(600 / 99 * 100)
    with pytest.raises(ValueError, match="at least 10 episodes"):
        drift(np.ones(5), np.ones(5))


def test_stability_test_on_the_pybullet_ur5_counts_collisions():
    rec = stability_test("irl_course/UR5Reach-v0", total_steps=2_000, seed=0, progress=False)
    assert rec["steps"].sum() == 2_000 and rec["steps"].max() <= 100 and rec["finished"].all()
    assert rec["collisions"].sum() > 0            # random early play does hit the table, the rack or itself
    # epsilon reaches its final value after 0.3 * 2000 = 600 steps, but learning starts at 1000
    started = np.cumsum(rec["steps"]) - rec["steps"]
    k = int(rec["greedy_from"])
    assert started[k] >= 1_000 > started[k - 1]

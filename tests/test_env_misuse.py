"""Issue 21: misuse of the course's environments gets a clear error instead of a raw one or silence."""

import gymnasium as gym
import numpy as np
import pytest

import irl_course  # noqa: F401  (registers the envs)


def test_ur5_env_used_after_close_says_so():
    # before: TypeError "'NoneType' object cannot be interpreted as an integer" from inside PyBullet
    env = gym.make("irl_course/UR5Reach-v0")
    env.reset(seed=0)
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=1)
    with pytest.raises(RuntimeError, match="closed"):
        env.step(env.action_space.sample())
    env.close()   # closing twice stays harmless


def test_pymunk_rack_refuses_reset_options_it_would_ignore():
    env = gym.make("irl_course/PymunkRack-v0")
    with pytest.raises(ValueError, match="takes no options"):
        env.reset(seed=0, options={"start": [0.1, 0.2]})
    obs, _ = env.reset(seed=0, options={})
    assert np.all(np.isfinite(obs))
    env.close()

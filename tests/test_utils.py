"""Run modes, seeding, devices, progress and environment helpers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from irl_course import budget, evaluate_policy, make_env, quick_mode, resolve_device, rollout, seed_everything
from irl_course.utils.progress import Progress


def test_run_mode_follows_the_environment_variable(monkeypatch):
    monkeypatch.setenv("IRL_COURSE_QUICK", "1")
    assert quick_mode() and budget(full=500, quick=5) == 5
    monkeypatch.setenv("IRL_COURSE_QUICK", "0")
    assert not quick_mode() and budget(full=500, quick=5) == 500
    monkeypatch.delenv("IRL_COURSE_QUICK")
    assert not quick_mode()
    monkeypatch.setenv("IRL_COURSE_QUICK", "maybe")
    with pytest.raises(ValueError, match="IRL_COURSE_QUICK='maybe'"):
        quick_mode()


def test_seed_everything_repeats_numbers():
    rng = seed_everything(123)
    a = (np.random.rand(), torch.rand(1).item(), rng.normal())
    rng = seed_everything(123)
    assert a == (np.random.rand(), torch.rand(1).item(), rng.normal())
    with pytest.raises(ValueError):
        seed_everything(-1)


def test_resolve_device():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="unknown device"):
        resolve_device("gpu-please")
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="CUDA is not available"):
            resolve_device("cuda")


def test_progress_is_silent_when_disabled(capsys):
    assert list(Progress(range(5), disable=True)) == list(range(5))
    assert capsys.readouterr().err == ""
    bar = Progress(total=3, disable=False, min_interval=0)
    bar.update(3)
    bar.set_postfix(ret=1.5)
    bar.close()
    assert "3/3" in capsys.readouterr().err


def test_make_env_accepts_id_factory_instance():
    assert make_env("CartPole-v1").spec.id == "CartPole-v1"
    assert make_env(lambda: gym.make("CartPole-v1")).spec.id == "CartPole-v1"
    env = gym.make("CartPole-v1")
    assert make_env(env) is env
    with pytest.raises(TypeError, match="not a gymnasium.Env"):
        make_env(lambda: 42)
    with pytest.raises(TypeError, match="only be used with an environment id"):
        make_env(env, max_episode_steps=3)


def test_rollout_is_seeded_and_capped():
    a = rollout("CartPole-v1", seed=3)
    b = rollout("CartPole-v1", seed=3)
    np.testing.assert_array_equal(a.observations, b.observations)
    assert len(a.observations) == a.length + 1
    stuck = rollout(lambda: gym.make("CliffWalking-v1"), np.zeros(48, dtype=int), max_steps=50)
    assert stuck.truncated and not stuck.terminated and stuck.length == 50


def test_evaluate_policy_returns_one_return_per_episode():
    def lean(obs):    # push towards the side the pole leans to
        return int(obs[2] > 0)

    returns = evaluate_policy(lean, "CartPole-v1", 5, 0, return_episode_returns=True)
    assert returns.shape == (5,) and returns.min() > 20  # lean-following beats random (~22) on average
    np.testing.assert_array_equal(returns, evaluate_policy(lean, "CartPole-v1", 5, 0, return_episode_returns=True))


def test_mlp_and_polyak():
    from irl_course.deep.nets import mlp, polyak_update
    a, b = mlp(3, 2, (8,)), mlp(3, 2, (8,))
    before = [p.clone() for p in a.parameters()]
    polyak_update(a, b, 0.25)
    for p0, pa, pb in zip(before, a.parameters(), b.parameters()):
        torch.testing.assert_close(pa, 0.75 * p0 + 0.25 * pb)
    with pytest.raises(ValueError, match="tau"):
        polyak_update(a, b, 0.0)

"""GAIL on the meat-hook task (irl_course.capstone.methods.gail): action wrappers, expert data, the result format."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.methods import gail as gail_m
from irl_course.robot.envs import meat_hook_env as mhe
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import MAX_STEPS, STEP_SIZE

RESULT_KEYS = {"success_rate", "frechet", "dtw", "final_distance", "path_length", "jerk", "steps", "episodes",
               "train_seconds", "train_env_steps"}


@pytest.mark.parametrize("n", [7, 27])
def test_discrete_wrapper_spaces_and_table(n):
    env = gail_m.DiscreteTCPActions(TCPMeatHookEnv(), n)
    assert env.action_space == gym.spaces.Discrete(n)
    assert env.observation_space == env.unwrapped.observation_space
    table = env.table
    assert table.shape == (n, 3) and table.dtype == np.float32
    assert len({tuple(r) for r in table}) == n                       # all moves distinct
    assert np.all(np.isin(np.round(table / STEP_SIZE, 6), (-1.0, 0.0, 1.0)))
    assert not table[env.stay].any()
    if n == 7:                                                       # one axis at a time, or stay
        assert np.all(np.count_nonzero(table, axis=1) <= 1)
    for i in range(n):                                               # each move maps back to itself
        np.testing.assert_array_equal(env.action(i), table[i])
        assert env.nearest(table[i]) == i


def test_discrete_wrapper_moves_the_tcp_and_passes_check_env():
    env = gail_m.DiscreteTCPActions(TCPMeatHookEnv(), 7)
    env.reset(seed=3)
    p0 = env.unwrapped.tcp.copy()
    env.step(0)                                                      # +x by 0.02 m
    np.testing.assert_allclose(env.unwrapped.tcp - p0, [STEP_SIZE, 0, 0], atol=1e-6)
    with pytest.raises(ValueError):
        env.action(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                              # "env is wrapped", "no spec": expected here
        check_env(env, skip_render_check=True)
        check_env(gail_m.DiscreteTCPActions(TCPMeatHookEnv(), 27), skip_render_check=True)
        check_env(mhe.ScaledActions(TCPMeatHookEnv()), skip_render_check=True)


def test_nearest_action_mapping():
    seven = gail_m.DiscreteTCPActions(TCPMeatHookEnv(), 7)
    full = gail_m.DiscreteTCPActions(TCPMeatHookEnv(), 27)
    a = np.array([[0.019, 0.003, -0.001], [0.0, -0.015, 0.004], [0.001, 0.0, -0.001], [0.014, 0.014, 0.0]])
    np.testing.assert_allclose(seven.table[seven.nearest(a[:3])], [[0.02, 0, 0], [0, -0.02, 0], [0, 0, 0]], rtol=1e-6)
    np.testing.assert_allclose(full.table[full.nearest(a[3])], [0.02, 0.02, 0.0], rtol=1e-6)   # diagonal with 27
    with pytest.raises(ValueError):
        gail_m.discrete_action_table(6)
    with pytest.raises(TypeError):
        gail_m.DiscreteTCPActions(gym.make("CartPole-v1"), 7)


def test_scaled_actions():
    env = mhe.ScaledActions(TCPMeatHookEnv())
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    np.testing.assert_allclose(env.action(np.array([1.0, -0.5, 3.0])), [0.02, -0.01, 0.02], atol=1e-7)


def test_experts_padded_to_the_horizon():
    cont = gail_m.expert_for("continuous")
    assert cont.n_episodes == 10 and np.all(cont.lengths == MAX_STEPS) and not cont.terminated.any()
    assert np.abs(cont.actions).max() <= 1.0 + 1e-6
    raw = gail_m.expert_for("continuous", absorbing=False)
    n0 = int(raw.lengths[0])
    o = cont.observations[:MAX_STEPS + 1]
    np.testing.assert_array_equal(o[n0:], np.repeat(o[n0:n0 + 1], MAX_STEPS + 1 - n0, axis=0))   # absorbing
    np.testing.assert_array_equal(cont.actions[n0:MAX_STEPS], 0.0)
    disc, paths = gail_m.discretize_demonstrations(None, 2, 27)
    assert disc.actions.dtype == np.int64 and len(paths) == 10
    assert disc.terminated.sum() >= 5                                 # measured: 7 of 10 reach the hook
    padded = gail_m.expert_for("discrete", n_actions=27)
    assert np.all(padded.lengths == MAX_STEPS)
    stay = gail_m.DiscreteTCPActions(TCPMeatHookEnv(), 27).stay
    done = np.flatnonzero(disc.terminated)          # a demo that reached the hook is padded with "stay"
    assert done.size
    i = int(done[0])
    assert padded.actions[i * MAX_STEPS + int(disc.lengths[i])] == stay


@pytest.mark.parametrize("variant", ["continuous", "discrete"])
def test_run_gail_smoke(variant):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        out = gail_m.run_gail(2, 0, total_steps=300, variant=variant, n_eval=2, n_envs=2, n_steps=75, n_epochs=1,
                          batch_size=150, d_steps=1)
    finally:
        torch.set_num_threads(threads)
    assert RESULT_KEYS <= set(out)
    assert out["method"] == "gail" and out["variant"] == f"{variant}, 300 steps"   # a budget other than the default is its own row
    assert 0.0 <= out["success_rate"] <= 1.0 and out["frechet"] >= 0 and 1 <= out["steps"] <= MAX_STEPS
    assert out["train_seconds"] > 0 and out["train_env_steps"] == 300
    assert len(out["episodes"]["frechet"]) == 2
    assert len(out["diagnostics"]["final_points"]) == 2


@pytest.mark.parametrize("kwargs", [dict(variant="tabular"), dict(variant="discrete", n_actions=6)])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(ValueError):
        gail_m.run_gail(2, 0, total_steps=100, **kwargs)
    if "n_actions" not in kwargs:
        with pytest.raises(ValueError):
            gail_m.make_env_factory(kwargs["variant"])
        with pytest.raises(ValueError):
            gail_m.expert_for(kwargs["variant"])


def test_absorbing_flag_marks_the_frozen_steps_only():
    """AbsorbingFlag: 0 at reset and while the episode lives, 1 once FixedHorizon freezes it after success;
    the padded expert gets 1 exactly on its repeated observations."""
    env = gail_m.make_env_factory("continuous", absorbing_flag=True)()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped.*")
        check_env(env, skip_render_check=True)
    base = env.unwrapped
    obs, _ = env.reset(seed=0, options={"start": expert_paths()[0][0]})
    assert obs.shape == (base.observation_space.shape[0] + 1,) and obs[-1] == 0.0
    flags, done_at = [], None
    path = expert_paths()[0]
    for t in range(MAX_STEPS):             # replay demonstration 0: it reaches the hook, then stays frozen
        target = path[min(base.steps + 1, len(path) - 1)]
        obs, _, terminated, truncated, info = env.step(np.clip((target - base.tcp) / 0.02, -1, 1))
        flags.append(obs[-1])
        if done_at is None and info["absorbing"] is False and base.steps and info.get("is_success"):
            done_at = t
        assert not terminated
    assert done_at is not None, "demonstration 0 should reach the hook in its replay"
    assert flags[:done_at + 1] == [0.0] * (done_at + 1) and set(flags[done_at + 1:]) == {1.0}
    padded = gail_m.expert_for("continuous", absorbing_flag=True)
    raw = gail_m.expert_for("continuous", absorbing=False)
    n0 = int(raw.lengths[0])
    o = padded.observations[:MAX_STEPS + 1]
    assert o.shape[1] == raw.observations.shape[1] + 1
    np.testing.assert_array_equal(o[:n0 + 1, -1], 0.0)
    np.testing.assert_array_equal(o[n0 + 1:, -1], 1.0)
    np.testing.assert_array_equal(o[:, :-1], gail_m.expert_for("continuous").observations[:MAX_STEPS + 1])
    with pytest.raises(ValueError, match="absorbing"):
        gail_m.expert_for("continuous", absorbing=False, absorbing_flag=True)


def test_run_gail_with_the_absorbing_flag_is_its_own_row():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        out = gail_m.run_gail(2, 0, total_steps=300, n_eval=2, n_envs=2, n_steps=75, n_epochs=1, batch_size=150,
                          d_steps=1, absorbing_flag=True)
    finally:
        torch.set_num_threads(threads)
    assert out["variant"] == "continuous, absorbing flag, 300 steps" and 0.0 <= out["success_rate"] <= 1.0


def test_gail_on_the_ur5_stage_runs_the_tcp_trained_policy_there():
    from irl_course.capstone.grid import run_cell

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        out = run_cell("gail", 2, 0, stage="ur5", total_steps=300, n_eval=2, n_envs=2, n_steps=75, n_epochs=1,
                       batch_size=150, d_steps=1)
    finally:
        torch.set_num_threads(threads)
    assert out["stage"] == "ur5" and out["variant"] == "continuous, 300 steps" and "diagnostics" not in out
    assert 0.0 <= out["ur5_success_rate"] <= 1.0 and 0.0 <= out["ur5_contact_rate"] <= 1.0
    assert len(out["ur5_episodes"]["success"]) == 2 and out["ur5_final_distance"] > 0


def test_the_default_budget_keeps_the_plain_label(monkeypatch):
    """A run at DEFAULT_STEPS is the row 'continuous' (the shipped trials); only other budgets say so."""
    monkeypatch.setitem(gail_m.DEFAULT_STEPS, "continuous", 300)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        out = gail_m.run_gail(2, 0, n_eval=1, n_envs=2, n_steps=75, n_epochs=1, batch_size=150, d_steps=1)
    finally:
        torch.set_num_threads(threads)
    assert out["variant"] == "continuous" and out["train_env_steps"] == 300

"""Chapter 11: the meat-hook task in joint space, ``irl_course/UR5MeatHookJoint-v0`` (thesis §9)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from irl_course.capstone import demonstrations as expert_data
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_ur5 import tool_down_ik
from irl_course.robot.envs.registration import JOINT_ENV_IDS, register_envs
from irl_course.robot.envs.ur5_joint_env import HANG_OFFSET, JOINT_STEP, UR5MeatHookJointEnv, hanging_point
from irl_course.robot.envs.ur5_kinematics import forward_kinematics

ENV_ID = "irl_course/UR5MeatHookJoint-v0"


def joint_moves(path, q0):
    """A TCP path as joint moves: tool-down IK of each point from the previous solution, differenced."""
    qs, q = [q0], q0
    for p in path[1:]:
        q = tool_down_ik(np.asarray(p) + [0, 0, HANG_OFFSET], q)[0]
        qs.append(q)
    return np.diff(np.stack(qs), axis=0)


def test_registered_and_check_env():
    register_envs()
    assert ENV_ID in JOINT_ENV_IDS and ENV_ID in gym.registry
    for kwargs in ({}, {"viapoints": 4}, {"joint_observation": True}):
        env = gym.make(ENV_ID, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")          # check_env's warnings count as failures
            check_env(env.unwrapped, skip_render_check=True)
        assert env.action_space.shape == (6,)
        np.testing.assert_allclose(env.action_space.high, JOINT_STEP)
        n = env.unwrapped.n_viapoints
        assert env.observation_space.shape == (n + 5 + (6 if kwargs.get("joint_observation") else 0),)


def test_tcp_is_the_forward_kinematics_of_the_joints():
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 6)):
        T = forward_kinematics(q)
        p, axis = hanging_point(q)
        np.testing.assert_allclose(p, T[:3, 3] + HANG_OFFSET * T[:3, 2], atol=1e-12)
        np.testing.assert_allclose(axis, T[:3, 2], atol=1e-12)


def test_reset_draws_the_tcp_envs_starts_and_the_same_observation():
    env, tcp_env = UR5MeatHookJointEnv(), TCPMeatHookEnv()
    for seed in (0, 1, 7):
        obs, info = env.reset(seed=seed)
        tcp_obs, _ = tcp_env.reset(seed=seed)
        np.testing.assert_allclose(obs, tcp_obs, atol=1e-4)    # the IK puts the tool at the start to < 0.1 mm
        again, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(obs, again)
        assert env.observation_space.contains(obs) and not info["is_success"]


def test_reward_is_the_tasks_and_actions_are_clipped_or_refused():
    env = UR5MeatHookJointEnv()
    env.reset(seed=3)
    q0 = env.q.copy()
    big = np.array([1.0, 0, 0, 0, 0, -1.0], dtype=np.float32)      # base and wrist 3, clipped to +-0.1 rad
    obs, reward, term, trunc, info = env.step(big)
    assert not info["clipped"]
    np.testing.assert_allclose(env.q - q0, [JOINT_STEP, 0, 0, 0, 0, -JOINT_STEP], atol=1e-12)
    assert reward == pytest.approx(float(env.task.reward(obs)))
    assert reward == pytest.approx(-float(obs[3] + obs[4] + obs[5]))               # -(d_v1 + d_v2 + d_g)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="6 joint moves"):
        env.step(np.zeros(3, dtype=np.float32))
    # pushing the shoulder down drives the tool into the table: refused, the joints stay
    env.reset(seed=3)
    refused = False
    for _ in range(40):
        q_before = env.q.copy()
        obs, _, _, _, info = env.step(np.array([0, JOINT_STEP, 0, 0, 0, 0], dtype=np.float32))
        if info["clipped"]:
            refused = True
            np.testing.assert_array_equal(env.q, q_before)
        assert env.tcp[2] >= env.task.workspace.z_min - 1e-12 and env.observation_space.contains(obs)
    assert refused


def test_standing_still_is_truncated_not_terminated():
    env = UR5MeatHookJointEnv()
    env.reset(seed=0)
    for t in range(1, env.task.max_steps + 1):
        obs, _, term, trunc, _ = env.step(np.zeros(6, dtype=np.float32))
        assert not term
        assert trunc == (t == env.task.max_steps)
    assert obs[-1] == pytest.approx(1.0)


def test_a_demonstration_played_as_joint_moves_reaches_the_hook():
    env = UR5MeatHookJointEnv()
    path = expert_data.expert_paths()[0]
    env.reset(options={"start": env.task.workspace.project(path[0])})
    moves = joint_moves(path, env.q)
    assert np.abs(moves).max() <= JOINT_STEP                # 2 cm TCP steps are small joint moves
    for t, a in enumerate(moves, 1):
        _, _, term, trunc, info = env.step(a.astype(np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["distance"] <= 0.02
    assert info["tool_tilt"] < 1e-3                        # tool-down IK moves keep the meat hanging

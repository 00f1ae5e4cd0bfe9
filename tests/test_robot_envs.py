"""Chapter 10: the simulation environments (TCP simulation, PyBullet UR5, pymunk rack) and UR5 kinematics."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from irl_course.robot.envs import ur5_kinematics as kin
from irl_course.robot.envs.core import THESIS_GOAL, THESIS_START, Workspace
from irl_course.robot.envs.registration import ENV_IDS, register_envs
from irl_course.robot.envs.tcp_sim import BatchedTCPReach, TCPReachEnv, TCPReachVectorEnv


@pytest.fixture(scope="module")
def ur5():
    from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

    env = UR5ReachEnv(continuous=True, render_mode="rgb_array")
    yield env
    env.close()


def test_register_envs_is_idempotent_and_namespaced():
    assert register_envs() == register_envs()
    assert set(ENV_IDS) == {"irl_course/TCPReach-v0", "irl_course/TCPReachContinuous-v0", "irl_course/UR5Reach-v0",
                            "irl_course/UR5ReachContinuous-v0", "irl_course/PymunkRack-v0"}
    assert all(i in gym.registry for i in ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_and_render(env_id):
    register_envs()
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env's warnings count as failures
        check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3) and frame.std() > 5  # not blank
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_trajectory(env_id):
    register_envs()

    def run(seed):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(15):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
        env.close()
        return np.concatenate(out)

    np.testing.assert_array_equal(run(3), run(3))


def test_thesis_default_task_and_reward_sign():
    env = TCPReachEnv()
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs[:3], THESIS_START, atol=1e-6)
    np.testing.assert_allclose(obs[3:6], THESIS_GOAL, atol=1e-6)
    assert info["distance"] == pytest.approx(1.084, abs=1e-3)  # thesis §7.2.2: 1.08 m apart
    _, r_toward, *_ = env.step(1)  # -x goes towards the goal (goal x < start x)
    env.reset()
    _, r_away, *_ = env.step(0)
    assert r_toward < 0 and r_away < r_toward  # reward = -distance: closer is better


def test_tcp_env_reaches_goal_and_truncates():
    env = TCPReachEnv(continuous=True)
    obs, _ = env.reset(seed=0)
    for t in range(100):
        obs, r, term, trunc, info = env.step(np.clip(obs[6:9], -0.02, 0.02))
        if term or trunc:
            break
    assert term and not trunc and info["is_success"] and info["distance"] <= 0.02
    env.reset()
    for t in range(100):
        *_, term, trunc, _ = env.step(np.zeros(3, dtype=np.float32))
    assert trunc and not term and t == 99


def test_bad_input_errors_and_clipping():
    env = TCPReachEnv(continuous=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    before = env.tcp.copy()
    env.step(np.array([-5.0, 0.0, 0.0]))  # out of the box: clipped to -0.02 m
    np.testing.assert_allclose(env.tcp - before, [-0.02, 0, 0], atol=1e-12)
    with pytest.raises(ValueError, match="unreachable"):
        env.reset(options={"goal": [2.0, 0.0, 0.3]})
    with pytest.raises(ValueError, match="unreachable"):
        TCPReachEnv(goal=[0.0, 0.0, 0.3])  # inside the base column
    with pytest.raises(ValueError, match="0..5"):
        TCPReachEnv().step(7)


def test_workspace_keeps_tcp_inside():
    ws = Workspace()
    rng = np.random.default_rng(0)
    p = rng.uniform(-1.2, 1.2, size=(2000, 3))
    q = ws.project(p)
    assert ws.contains(q).all()
    inside = ws.contains(p)
    np.testing.assert_array_equal(q[inside], p[inside])
    env = TCPReachEnv()
    env.reset(seed=0)
    for _ in range(100):  # +y pushes the start (0.79 m from the shoulder) against the sphere
        env.step(2)
        assert ws.contains(env.tcp)


@pytest.mark.parametrize("continuous", [False, True])
def test_batched_equals_single(continuous):
    n, seed = 5, 11
    batch = BatchedTCPReach(n, continuous=continuous, random_start=True, random_goal=True)
    obs_b = batch.reset(seed=seed)
    singles = [TCPReachEnv(continuous=continuous, random_start=True, random_goal=True) for _ in range(n)]
    obs_s = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_allclose(obs_b, obs_s, atol=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-0.03, 0.03, (n, 3)) if continuous else rng.integers(0, 6, n)
        obs_b, r_b, term_b, trunc_b, _ = batch.step(a)
        out = [e.step(a[i]) for i, e in enumerate(singles)]
        np.testing.assert_allclose(obs_b, np.stack([o[0] for o in out]), atol=1e-6)
        np.testing.assert_allclose(r_b, [o[1] for o in out], atol=1e-12)
        np.testing.assert_array_equal(term_b, [o[2] for o in out])


def test_vector_env_autoresets_next_step():
    env = TCPReachVectorEnv(3, continuous=True)
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        obs, r, term, trunc, _ = env.step(np.zeros((3, 3), dtype=np.float32))
    assert trunc.all()
    obs, r, term, trunc, _ = env.step(np.zeros((3, 3), dtype=np.float32))
    np.testing.assert_allclose(obs[:, :3], np.tile(THESIS_START, (3, 1)), atol=1e-6)
    assert (r == 0).all() and not trunc.any()


# -- UR5 kinematics ----------------------------------------------------------------------------------
def test_fk_of_home_and_dh_order():
    # At q = 0 the UR5's arm lies along -x: TCP = (a2 + a3, -(d4 + d6), d1 - d5).
    p0 = kin.tcp_position(np.zeros(6))
    np.testing.assert_allclose(p0, [-0.81725, -0.19145, -0.005491], atol=1e-9)
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (4, 6))
    np.testing.assert_allclose(kin.tcp_position(qs), np.stack([kin.tcp_position(q) for q in qs]), atol=1e-12)


def test_position_jacobian_matches_finite_differences():
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, 6)
    _, J = kin.position_jacobian(q)
    h = 1e-6
    J_fd = np.stack([(kin.tcp_position(q + h * e) - kin.tcp_position(q - h * e)) / (2 * h) for e in np.eye(6)], 1)
    np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_ik_error_below_1mm_on_reachable_targets():
    rng = np.random.default_rng(2)
    ws = Workspace()
    _, targets = kin.sample_reachable(400, rng)
    targets = targets[ws.contains(targets)][:40]
    errors = [kin.inverse_kinematics(t, kin.HOME)[1] for t in targets]
    assert len(errors) >= 20 and max(errors) <= 1e-3
    pts = np.stack([ws.sample(rng) for _ in range(20)])  # and the workspace the envs sample from
    assert max(kin.inverse_kinematics(t, kin.HOME)[1] for t in pts) <= 1e-3
    with pytest.raises(ValueError, match="finite"):
        kin.inverse_kinematics([np.nan, 0, 0])


# -- PyBullet UR5 -------------------------------------------------------------------------------------
def test_numpy_fk_matches_pybullet(ur5):
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        ur5.robot._set_joints(q)
        np.testing.assert_allclose(ur5.robot.link_positions(), kin.link_frames(q)[:, :3, 3], atol=1e-6)
        np.testing.assert_allclose(ur5.robot.flange_orientation(), kin.forward_kinematics(q)[:3, :3], atol=1e-6)
    ur5.reset(seed=0)


def test_ur5_tracks_tcp_commands(ur5):
    obs, _ = ur5.reset(seed=0)
    np.testing.assert_allclose(obs[:3], THESIS_START, atol=1e-3)
    for _ in range(20):
        before = ur5.tcp.copy()
        obs, r, term, trunc, info = ur5.step(np.array([-0.02, -0.02, 0.02], dtype=np.float32))
        assert info["ik_error"] <= 1e-3 and not info["collision"]
        np.testing.assert_allclose(ur5.tcp - before, [-0.02, -0.02, 0.02], atol=1e-3)
        np.testing.assert_allclose(kin.tcp_position(ur5.robot.joint_positions()), ur5.tcp, atol=1e-9)


def test_ur5_collision_reported_and_recovered(ur5):
    ur5.reset(options={"start": [0.30, -0.45, 0.45]})  # beside the hook rack at (0.45, -0.45)
    hits, q_before = None, None
    for _ in range(15):
        q_before = ur5.robot.joint_positions()
        obs, r, term, trunc, info = ur5.step(np.array([0.02, 0.0, 0.0], dtype=np.float32))
        if info["collision"]:
            hits = info["contacts"]
            break
    assert hits and any(c[2] == "rack" for c in hits)
    assert r <= -1.0 and not term  # the default penalty, no termination
    np.testing.assert_allclose(ur5.robot.joint_positions(), q_before, atol=1e-12)  # restored, not respawned
    assert ur5.robot.contacts() == []
    _, _, _, _, info = ur5.step(np.array([-0.02, 0.0, 0.0], dtype=np.float32))  # and it moves on
    assert not info["collision"]


def test_ur5_self_collision_detected(ur5):
    robot = ur5.robot
    robot._set_joints(kin.HOME)
    assert robot.contacts() == []
    robot._set_joints(np.array([0.0, -np.pi / 2, 3.0, 0.0, 0.0, 0.0]))  # elbow folded: forearm into the shoulder
    hits = robot.contacts()
    assert hits and all(c[2] == "robot" for c in hits)
    ur5.reset(seed=0)


def test_ur5_bad_input(ur5):
    ur5.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        ur5.step(np.array([0.0, np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="unreachable"):
        ur5.reset(options={"goal": [0.0, 0.0, 1.5]})
    ur5.reset(seed=0)


def test_ur5_terminate_on_collision_and_close():
    import pybullet as pb

    from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

    env = UR5ReachEnv(continuous=True, terminate_on_collision=True, collision_penalty=5.0)
    env.reset(options={"start": [0.30, -0.45, 0.45]})
    for _ in range(15):
        _, r, term, _, info = env.step(np.array([0.02, 0.0, 0.0], dtype=np.float32))
        if term:
            break
    assert term and info["collision"] and r <= -5.0
    cid = env.robot.cid
    env.close()
    assert not pb.isConnected(cid)


# -- pymunk rack ---------------------------------------------------------------------------------------
def test_rack_swings_and_errors():
    from irl_course.robot.envs.pymunk_rack import PymunkRackEnv

    env = PymunkRackEnv(hook=1)
    obs, _ = env.reset(seed=5)
    angles = [obs[6]]
    for _ in range(20):
        obs, *_ = env.step(np.zeros(2, dtype=np.float32))
        angles.append(obs[6])
    assert np.ptp(angles) > 0.05  # it swings under gravity
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="hook"):
        PymunkRackEnv(hook=9)

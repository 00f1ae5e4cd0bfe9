"""Chapter 11: the meat-hook task on the physically simulated UR5 (motors at 240 Hz, a free meat, a hook)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from irl_course.capstone import demonstrations as expert_data
from irl_course.capstone.physics_stage import physical_measures, run_physical
from irl_course.robot.envs import meat_hook_physics as mhp


@pytest.fixture(scope="module")
def env():
    e = mhp.PhysicalMeatHookEnv(viapoints=2)
    yield e
    e.close()


@pytest.fixture(scope="module")
def paths():
    return expert_data.expert_paths()


# -- the scene and the motors ----------------------------------------------------------------------------
def test_motor_limits_come_from_the_urdf_capped_at_the_data_sheet(env):
    effort, velocity = env.robot.effort, env.robot.velocity
    urdf = [pb.getJointInfo(env.robot.robot, j, physicsClientId=env.robot.cid) for j in range(6)]
    assert np.all(effort <= [i[10] for i in urdf]) and np.all(velocity <= [i[11] for i in urdf])
    np.testing.assert_allclose(effort, [150, 150, 150, 28, 28, 28])
    np.testing.assert_allclose(velocity, math.pi, rtol=1e-3)
    assert pb.getPhysicsEngineParameters(physicsClientId=env.robot.cid)["fixedTimeStep"] == pytest.approx(1 / 240)


def test_the_pin_tops_the_goal_hook_and_the_hook_line_ends_at_the_goal(env):
    line = env.robot.hook_line()
    np.testing.assert_allclose(line[-1], env.task.goal)
    np.testing.assert_allclose(line[1], env.task.goal - [0, 0, mhp.PIN_HEIGHT])
    assert abs(line[0, 2] - line[1, 2]) < 1e-12                  # the bar is level
    pin = pb.getBasePositionAndOrientation(env.robot.scene["pin"], physicsClientId=env.robot.cid)[0]
    np.testing.assert_allclose(pin, env.task.goal - [0, 0, mhp.PIN_HEIGHT / 2], atol=1e-9)


def test_loop_on_hook_geometry(env):
    """The rule by hand: the meat placed around the tip, hanging from the bar, or beside the hook."""
    robot, cid, goal = env.robot, env.robot.cid, env.task.goal
    env.reset(options={"start": env.task.spread.mean})
    robot.release()
    sz = robot.meat_shape.size[2]
    cases = {"around the tip": (goal - [0, 0, 0.02 + sz / 2], [0, 0, 0, 1], True),
             "hanging from the bar": (robot.hook_line()[1] + [0.0, 0.0, -0.02], pb.getQuaternionFromEuler([math.pi / 2, 0, 0]), None),
             "above the tip": (goal + [0, 0, 0.05], [0, 0, 0, 1], False),
             "beside the hook": (goal + [0.12, 0.0, -0.03], [0, 0, 0, 1], False)}
    for name, (pos, orn, expected) in cases.items():
        pb.resetBasePositionAndOrientation(robot.meat, list(pos), orn, physicsClientId=cid)
        if expected is None:       # vertical slice: on the hook when the bar runs along the hole's axis
            bar = robot.hook_line()[1] - robot.hook_line()[0]
            yaw = math.atan2(bar[1], bar[0]) + math.pi / 2
            orn = pb.getQuaternionFromEuler([math.pi / 2, 0, yaw])
            centre = robot.hook_line()[1] - 0.03 * bar / np.linalg.norm(bar)
            pb.resetBasePositionAndOrientation(robot.meat, list(centre), orn, physicsClientId=cid)
            expected = True
        assert robot.loop_on_hook() is expected, name


# -- episodes --------------------------------------------------------------------------------------------
def test_a_demonstration_picks_and_hangs_the_meat(env, paths):
    out = mhp.physical_episode(paths[0], env=env, keep_path=True)
    assert out["physical_success"], out["reason"]
    assert out["reason"] is None and out["kinematic_success"] and out["grasped"]
    assert 0.0 < out["tracking_error_mm"] < 2.0          # driven by motors: not zero, not far off
    assert out["contacts"] == 0
    assert out["sim_seconds"] == pytest.approx(out["steps"] * mhp.STEP_SECONDS + mhp.SETTLE_SECONDS)
    # the meat hangs under the tip, off the table, and the arm did carry it there
    assert np.linalg.norm(np.array(out["meat_position"])[:2] - env.task.goal[:2]) < 0.1
    assert out["meat_position"][2] > 0.15
    assert np.linalg.norm(out["tcp_path"][-1] - env.task.goal) < 0.025


def test_release_far_from_the_hook_fails_with_a_reason(env, paths):
    out = mhp.physical_episode(paths[1][:25], env=env)        # let go halfway, over the table
    assert out["grasped"] and not out["kinematic_success"]
    assert not out["physical_success"]
    assert isinstance(out["reason"], str) and ("table" in out["reason"] or "floor" in out["reason"])


@pytest.mark.parametrize("how", ["fling", "nan"])
def test_an_exploding_simulation_is_a_failure_not_a_crash(env, paths, how):
    def disturb(robot, t):
        if t == 10:
            robot.release()
            v = [1e5, 0.0, 0.0] if how == "fling" else [math.nan] * 3
            pb.resetBaseVelocity(robot.meat, v, [0, 0, 0], physicsClientId=robot.cid)

    out = mhp.physical_episode(paths[2], env=env, disturb=disturb)
    assert not out["physical_success"]
    assert out["steps"] <= 11                    # the episode ended at the step it broke (or the next)
    assert ("left the world" in out["reason"]) if how == "fling" else ("NaN" in out["reason"])
    # the env is usable again after the explosion
    assert mhp.physical_episode(paths[0], env=env)["physical_success"]


def test_a_policy_runs_in_closed_loop(env, paths):
    """An obs -> action policy (the ProMP conditioned on the start and the hook) acts on the measured TCP."""
    from irl_course.robot.movement_primitives import ProMPPolicy, fit_promp

    policy = ProMPPolicy(fit_promp(paths), env.task.goal)
    start = env.task.spread.mean + [0.01, -0.01, 0.0]
    out = mhp.physical_episode(policy, start, env=env, keep_path=True)
    assert out["kinematic_success"] and out["physical_success"], out["reason"]
    np.testing.assert_allclose(out["tcp_path"][0], start, atol=1e-4)


def test_bad_start_is_one_clear_value_error(env, paths):
    for start in ([0.0, 0.0, 2.0], [0.05, 0.05, 0.1]):
        with pytest.raises(ValueError, match="outside the workspace") as err:
            mhp.physical_episode(paths[0], start, env=env)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="either paths"):
        physical_measures()
    with pytest.raises(ValueError, match="physical stage takes method"):
        run_physical("gail")


def test_physical_measures_summarise_episodes(paths):
    out = physical_measures(paths=[paths[0], paths[1][:25]])
    assert out["physical_success_rate"] == pytest.approx(0.5)
    assert out["physical_episodes"]["physical_success"] == [True, False]
    assert out["physical_episodes"]["reason"][0] is None and out["physical_episodes"]["reason"][1]
    assert 0.0 < out["tracking_error_mm"] < 2.0 and out["physical_seconds"] > 0.0
    assert 0.0 <= out["physical_contact_rate"] <= 1.0


def test_run_physical_promp_keeps_the_protocol_measures():
    out = run_physical("promp", 2, 0, n_eval=2)
    assert out["stage"] == "ur5_physics" and out["method"] == "promp"
    for key in ("success_rate", "frechet", "physical_success_rate", "tracking_error_mm", "physical_contact_rate",
                "physical_seconds"):
        assert key in out
    assert out["physical_success_rate"] == 1.0 and out["success_rate"] == 1.0


def test_check_env_and_recorded_frames(env, paths):
    import warnings

    from gymnasium.utils.env_checker import check_env

    fresh = mhp.PhysicalMeatHookEnv(viapoints=4)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(fresh, skip_render_check=True)
    finally:
        fresh.close()
    out = mhp.physical_episode(paths[3], env=env, record_every=10)
    # the first frame, one every 10 steps, one every second of the 2 s settling
    assert len(out["frames"]) == 1 + out["steps"] // 10 + round(mhp.SETTLE_SECONDS)
    assert out["frames"][0].shape == (240, 320, 3) and out["frames"][0].dtype == np.uint8
    assert out["physical_success"], out["reason"]


def test_joint_space_moves_on_the_motor_driven_arm(paths):
    """A demonstration played as joint moves (tool-down IK offline) through the physical joint-space env:
    the motors track the joint targets, no IK in the loop, and the meat ends on the hook."""
    from irl_course.robot.envs.meat_hook_ur5 import tool_down_ik
    from irl_course.robot.envs.ur5_joint_env import HANG_OFFSET

    env = mhp.PhysicalJointMeatHookEnv()
    try:
        path = paths[0]
        env.reset(options={"start": env.task.workspace.project(path[0])})
        qs = [env.q]
        for p in path[1:]:
            qs.append(tool_down_ik(p + [0, 0, HANG_OFFSET], qs[-1])[0])
        moves = iter(np.diff(np.stack(qs), axis=0))
        out = mhp.physical_episode(lambda obs: next(moves).astype(np.float32), env.tcp.copy(), env=env)
        assert out["kinematic_success"] and out["physical_success"], out["reason"]
        assert 0.0 < out["tracking_error_mm"] < 2.0
        with pytest.raises(ValueError, match="TCP path"):
            mhp.physical_episode(path, env=env)
    finally:
        env.close()

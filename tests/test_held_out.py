"""The held-out meat-hook tasks (irl_course.capstone.held_out): well-formed tasks, the obstacle's collision
rule, every method family at a tiny budget, and one clear line for bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.held_out import (
    HELD_OUT_TASKS,
    BoxObstacle,
    HeldOutEnv,
    ObstacleTask,
    over_the_box_knots,
    plan_held_out,
    rollout_knots_blocked,
    run_held_out,
)
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import (
    APPROACH_HEIGHT,
    GOAL,
    NOMINAL_START,
    WORKSPACE,
    MeatHookTask,
    human_starts,
)
from irl_course.robot.envs.meat_hook_ur5 import meat_hook_tree

HOOK_TASKS = [name for name, t in HELD_OUT_TASKS.items() if t.hook is not None]
TINY_PLAN = dict(population=8, iterations=1)


# -- the tasks ------------------------------------------------------------------------------------------------
def test_at_least_three_other_hooks_each_a_real_tip_of_the_tree():
    assert len(HOOK_TASKS) >= 3
    goals = []
    for name in HOOK_TASKS:
        spec = HELD_OUT_TASKS[name]
        tier, k, turn = spec.hook
        tree = meat_hook_tree()
        tree = dataclasses.replace(tree, yaw=tree.yaw + turn)
        tip = tree.hook_tips()[tier * tree.hooks_per_tier + k]
        np.testing.assert_allclose(spec.goal, tip, atol=1e-12)
        assert np.linalg.norm(tip - GOAL) > 0.05, f"{name}: not another hook"
        assert WORKSPACE.contains(tip) and WORKSPACE.contains(tip + [0, 0, 0.08]), f"{name}: unreachable"
        goals.append(tip)
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(goals) for b in goals[i + 1:]]
    assert min(gaps) > 0.05                                   # different hooks


@pytest.mark.parametrize("name", HOOK_TASKS)
@pytest.mark.parametrize("n", [2, 4])
def test_hook_top_viapoint_is_5_cm_above_the_new_tip(name, n):
    task = HELD_OUT_TASKS[name].make_task(n)
    np.testing.assert_allclose(task.goal, HELD_OUT_TASKS[name].goal)
    np.testing.assert_allclose(task.viapoints[1], task.goal + [0.0, 0.0, APPROACH_HEIGHT])
    np.testing.assert_allclose(task.viapoints[0], MeatHookTask(n).viapoints[0])       # the table edge stays
    if n == 4:
        np.testing.assert_allclose(task.viapoints[2][2], (task.viapoints[0][2] + task.viapoints[1][2]) / 2 + 0.12)


def test_wide_starts_spread_three_times_the_human_one_and_inside_the_workspace():
    spec = HELD_OUT_TASKS["wide_starts"]
    human, wide = MeatHookTask(2).spread, spec.make_task(2).spread
    np.testing.assert_allclose(wide.std, 3 * human.std)
    np.testing.assert_allclose(wide.mean, human.mean)
    starts = spec.starts(0, 200)
    assert np.all(WORKSPACE.contains(starts))
    measured = starts.std(axis=0)[:2]
    assert np.all(measured > 2.0 * human_starts().std(axis=0)[:2])      # wider than the human starts, by far
    assert np.all(measured > 2.0 * human.std[:2])


def test_the_obstacle_stands_between_table_and_tree_and_blocks_a_straight_path():
    box = HELD_OUT_TASKS["obstacle"].obstacle
    assert bool(box.blocks(NOMINAL_START, GOAL))                      # the straight line
    assert all(np.any(box.blocks(d[:-1], d[1:])) for d in expert_paths())     # and every demonstration
    assert not box.contains(GOAL) and not box.contains(GOAL + [0, 0, APPROACH_HEIGHT])
    assert not np.any(box.contains(HELD_OUT_TASKS["obstacle"].starts(0, 50)))
    line = (GOAL - NOMINAL_START)[:2]
    along = (np.array(box.centre) - NOMINAL_START[:2]) @ line / (line @ line)
    assert 0.2 < along < 0.8
    over = np.array([NOMINAL_START, NOMINAL_START + [0, 0, box.height], [*box.centre, box.height + 0.05], GOAL])
    assert not np.any(box.blocks(over[:-1], over[1:]))               # a path over it is free


def test_box_blocks_exactly_the_segments_that_meet_it():
    box = BoxObstacle((0.1, -0.2), 0.6, (0.05, 0.12), 0.3)
    rng = np.random.default_rng(0)
    a = rng.uniform([-0.1, -0.45, 0.0], [0.3, 0.05, 0.45], (4000, 3))
    b = a + rng.uniform(-0.08, 0.08, (4000, 3))
    s = np.linspace(0, 1, 401)[:, None, None]
    sampled = np.any(box.contains(a + s * (b - a)), axis=0)
    exact = box.blocks(a, b)
    assert np.all(exact[sampled])                                    # every sampled hit is found
    assert np.mean(exact != sampled) < 0.01                          # misses only by grazing between samples
    assert exact.sum() > 200


def test_a_step_into_the_box_is_blocked_counted_and_spoils_success():
    spec = HELD_OUT_TASKS["obstacle"]
    env = HeldOutEnv(spec.make_task(2))
    box = spec.obstacle
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    front = np.array([box.centre[0] - (box.half_extents[0] + 0.01) * c,
                      box.centre[1] - (box.half_extents[0] + 0.01) * s, 0.2])
    env.reset(options={"start": front})
    _, _, _, _, info = env.step(np.array([0.02 * c, 0.02 * s, 0.0], dtype=np.float32))
    np.testing.assert_allclose(env.tcp, front)                        # the point stays
    assert info["contacts"] == 1 and info["contact"]
    _, _, _, _, info = env.step(np.array([0.0, 0.0, 0.02], dtype=np.float32))
    assert info["contacts"] == 1 and not info["contact"]             # a free step moves and is not counted
    np.testing.assert_allclose(env.tcp, front + [0, 0, 0.02])
    plain = TCPMeatHookEnv(viapoints=2)                               # the normal task has no obstacle
    plain.reset(options={"start": front})
    plain.step(np.array([0.02 * c, 0.02 * s, 0.0], dtype=np.float32))
    assert not np.allclose(plain.tcp, front) and not isinstance(plain.task, ObstacleTask)


def test_the_obstacle_planner_goes_over_the_box_and_a_copied_path_does_not():
    spec = HELD_OUT_TASKS["obstacle"]
    task = spec.make_task(2)
    starts = spec.starts(0, 4)
    guess = over_the_box_knots(task, starts, 4)
    _, success, _, _, blocked = rollout_knots_blocked(task, starts, guess, task.weights, 0.99)
    assert success.all() and not blocked.any()
    hits = 0
    for seed in (0, 1):                          # quick settings: 11 of these 12 starts measured to succeed
        _, success, blocked = plan_held_out(task, spec.starts(seed, 6), task.weights, population=32, iterations=8)
        hits += int(success.sum())
        assert not blocked.any()
    assert hits >= 8
    promp = run_held_out("promp", 2, 0, "obstacle", n_eval=4)
    assert promp["success_rate"] == 0.0 and promp["blocked_steps"] > 10


# -- the methods at a tiny budget -----------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["promp", "rl_planner", "lp_irl", "projection", "max_margin"])
@pytest.mark.parametrize("task", ["hook_low_right", "obstacle"])
def test_run_held_out_measures_each_method(method, task):
    r = run_held_out(method, 2, 0, task, n_eval=2, **({} if method == "promp" else TINY_PLAN))
    assert r["task"] == task and r["method"] == method and r["n_eval"] == 2
    assert 0.0 <= r["success_rate"] <= 1.0 and np.isfinite(r["final_distance"]) and r["blocked_steps"] >= 0
    if method != "promp":
        assert len(r["weights"]) == 3 and r["solver"] == "planner"


def test_run_held_out_bc_and_the_ppo_solver():
    bc = run_held_out("bc", 4, 0, "wide_starts", n_eval=2, epochs=2)
    assert bc["task"] == "wide_starts" and 0.0 <= bc["success_rate"] <= 1.0
    ppo = run_held_out("lp_irl", 2, 0, "hook_low_left", n_eval=2, solver="ppo", total_steps=1200)
    assert ppo["solver"] == "ppo" and ppo["train_env_steps"] == 1200 and 0.0 <= ppo["success_rate"] <= 1.0


def test_the_learned_weights_are_the_shipped_ones():
    from irl_course.capstone.grid import load_results

    trial = next(t for t in load_results()["trials"] if t["method"] == "projection" and t["viapoints"] == 4
                 and t["seed"] == 1 and t.get("mu_source") == "demos" and not t.get("network"))
    r = run_held_out("projection", 4, 1, "hook_top_turned", n_eval=1, **TINY_PLAN)
    np.testing.assert_allclose(r["weights"], trial["weights"])


# -- bad input: one clear line --------------------------------------------------------------------------------
@pytest.mark.parametrize("call, message", [
    (lambda: run_held_out("promp", 2, 0, "moon"), "task must be one of"),
    (lambda: run_held_out("gail_x", 2, 0, "obstacle"), "method must be one of"),
    (lambda: run_held_out("promp", 100, 0, "hook_low_left"), "cannot move with the hook"),
    (lambda: run_held_out("promp", 2, 0, "obstacle", starts=[[3.0, 0.0, 0.1]]), "outside the workspace"),
    (lambda: run_held_out("promp", 2, 0, "obstacle", starts=[[*HELD_OUT_TASKS["obstacle"].obstacle.centre, 0.1]]),
     "inside the obstacle"),
    (lambda: run_held_out("bc", 2, 0, "obstacle", solver="ppo"), "solver= applies"),
])
def test_bad_input_gives_one_clear_line(call, message):
    with pytest.raises(ValueError, match=message) as err:
        call()
    assert "\n" not in str(err.value)

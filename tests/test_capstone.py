"""Chapter 11 part 2: the trajectory optimiser and the experiment functions of irl_course.capstone."""

import math
import re

import numpy as np
import pytest

from irl_course.capstone import grid, protocol
from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.methods import irl_loop, transfer
from irl_course.capstone.planner import plan_paths, rollout_knots
from irl_course.robot.envs import meat_hook_env as mhe
from irl_course.robot.envs import meat_hook_task as mht
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import STEP_SIZE, MeatHookTask, baseline_weights
from tests.portable import assert_k_of_n, seeds

SMALL = dict(population=32, iterations=6)


@pytest.fixture(scope="module")
def small_plan():
    task = MeatHookTask(2)
    starts = protocol.evaluation_starts(0, 3)
    return task, starts, plan_paths(task, starts, baseline_weights(2), seed=0, **SMALL)


def test_plan_replays_exactly_in_the_env(small_plan):
    """The planner's model is the env: its actions, replayed in TCPMeatHookEnv, give the same path,
    the same success flag and the same discounted return, and returns = mu @ w."""
    task, starts, plan = small_plan
    w = baseline_weights(2)
    np.testing.assert_allclose(plan.mu @ w, plan.returns, rtol=1e-12)
    env = TCPMeatHookEnv(viapoints=2)
    for i, start in enumerate(starts):
        env.reset(options={"start": start})
        ret, done, trunc, t = 0.0, False, False, 0
        while not (done or trunc):
            _, r, done, trunc, _ = env.step(plan.actions[i, t])
            ret += protocol.GAMMA**t * r
            t += 1
            np.testing.assert_allclose(env.tcp, plan.paths[i, t], atol=1e-12)
        assert done == bool(plan.success[i]) and t == plan.steps[i]
        # the env's observation is float32: its distances (and so the reward) are rounded to ~1e-7 m
        assert math.isclose(ret, plan.returns[i], rel_tol=1e-5)


@pytest.mark.parametrize("speed", ["step", "box"])
def test_planner_moves_within_its_speed(speed):
    task = MeatHookTask(2)
    plan = plan_paths(task, protocol.evaluation_starts(1, 2), baseline_weights(2), speed=speed, seed=1, **SMALL)
    if speed == "step":
        assert np.linalg.norm(plan.actions, axis=-1).max() <= STEP_SIZE * (1 + 1e-9)
    else:
        assert np.abs(plan.actions).max() <= STEP_SIZE * (1 + 1e-9)
        assert np.linalg.norm(plan.actions, axis=-1).max() > 1.2 * STEP_SIZE    # diagonal moves are longer


def test_planner_does_at_least_as_well_as_the_expert_on_the_experts_starts():
    """An optimal agent earns at least the expert's return under any reward the expert is scored by. From each
    demonstration's own start, under the hand-made reward (N = 2), the plan's discounted return is at least the
    demonstration's. Measured (seeds 0-3, 1000, 2001; also with one BLAS/OpenMP thread): the plan beats
    every demonstration by at least 1.0-1.6. (Review found
    the search from the straight line alone settling beside the tip; the second starting guess fixed it.)"""
    task, w = MeatHookTask(2), baseline_weights(2)
    demos = expert_paths()
    expert = np.array([mht.meat_hook_feature_expectations(mhe.demonstrations_to_trajectories([d], 2), 2, protocol.GAMMA) @ w
                       for d in demos])
    plan = plan_paths(task, protocol.training_starts(), w, seed=0)
    assert np.all(plan.returns >= expert), f"plan returns {plan.returns.round(2)} vs the expert's {expert.round(2)}"
    assert plan.success.all()


@pytest.mark.parametrize("kwargs, message", [
    (dict(starts=np.zeros((2, 2))), "starts must be"),
    (dict(starts=np.array([[5.0, 0.0, 0.3]])), "inside the workspace"),
    (dict(smoothing=1.0), "smoothing"),
    (dict(init_std=0.0), "init_std"),
    (dict(inits="line"), "inits"),
    (dict(gamma=1.5), "gamma"),
    (dict(knots=0), "knots"),
    (dict(population=2.5), "population"),
    (dict(speed="fast"), "speed"),
    (dict(elite_frac=0.9), "elite_frac"),
])
def test_planner_refuses_bad_input(kwargs, message):
    task = MeatHookTask(2)
    args = dict(starts=protocol.evaluation_starts(0, 1), weights=baseline_weights(2))
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        plan_paths(task, args.pop("starts"), args.pop("weights"), **args)


def test_rollout_knots_stops_paying_at_success():
    """A hand-made knot path over the hook top and down onto the tip succeeds, and the episode (and the
    payments) end there."""
    task = MeatHookTask(2)
    start = task.spread.mean
    knots = np.stack([task.viapoints[0], task.viapoints[1], task.goal])[None]
    ret, done, steps, acts, path, mu = rollout_knots(task, start[None], knots, baseline_weights(2), 0.99,
                                                     record=True)
    assert done[0] and steps[0] < task.max_steps
    assert np.all(acts[0, steps[0]:] == 0.0) and np.all(path[0, steps[0]:] == path[0, steps[0]])
    np.testing.assert_allclose(mu @ baseline_weights(2), ret)


@pytest.mark.learning
@pytest.mark.numpy_only
def test_planner_hangs_the_meat_under_the_hand_made_reward():
    """Under -(d_g + d_v1 + d_v2) (thesis §8.2) an optimal agent reaches the hook from above. Measured at
    this budget (population 128, 30 iterations, 6 unseen starts), seeds 0-4 and 1000, 2001, 3002: 6/6 in 7
    of 8, 5/6 in one; the rule asks 5 of 6 in 1 of up to 3 seeds."""
    task = MeatHookTask(2)

    def runs():
        for s in seeds(0, 1, 2):
            plan = plan_paths(task, protocol.evaluation_starts(s, 6), baseline_weights(2), seed=s)
            yield int(plan.success.sum())
    assert_k_of_n(runs(), lambda n_success: n_success >= 5, k=1, what="planner: successes of 6 unseen starts")


def test_expert_feature_expectations_sources():
    mus = {s: irl_loop.expert_feature_expectations(2, source=s) for s in grid.MU_SOURCES}
    for mu in mus.values():
        assert mu.shape == (3,) and np.all(mu > 0)
    assert not np.allclose(mus["demos"], mus["time_average"])
    with pytest.raises(ValueError, match="source"):
        irl_loop.expert_feature_expectations(2, source="median")


def test_evaluate_paths_of_the_demonstrations_themselves():
    demos = expert_paths()
    out = protocol.evaluate_paths(demos[:3], [True, True, False])
    assert out["frechet"] == 0.0 and out["dtw"] == 0.0          # each is its own nearest demonstration
    assert out["success_rate"] == pytest.approx(2 / 3)
    assert 1.0 < out["path_length"] < 1.4 and out["final_distance"] < 0.03


def test_evaluation_starts_are_the_envs_and_unseen():
    a, b = protocol.evaluation_starts(0, 5), protocol.evaluation_starts(1, 5)
    assert a.shape == (5, 3) and not np.allclose(a, b)
    env = TCPMeatHookEnv(viapoints=2)
    env.reset(seed=protocol.EVAL_SEEDS_FROM + 2)
    np.testing.assert_array_equal(env.tcp, a[2])
    demo_starts = protocol.training_starts()
    assert np.min(np.linalg.norm(a[:, None] - demo_starts[None], axis=-1)) > 1e-3     # none is a demo's start


def test_run_cell_irl_and_table():
    rec = grid.run_cell("lp_irl", 2, 0, irl_iterations=2, n_eval=2, **SMALL)
    assert rec["method"] == "lp_irl" and rec["viapoints"] == 2 and rec["seed"] == 0
    assert np.linalg.norm(rec["weights"]) == pytest.approx(1.0)
    assert len(rec["weights_history"]) == 2 and len(rec["episodes"]["success"]) == 2
    other = [dict(rec, seed=k, paths_fingerprint=f"seed {k}") for k in (1, 2)]   # as if run on seeds 1 and 2
    table = grid.markdown_table(grid.summarise([rec, other[0]]))
    assert "| 2 | lp_irl (demos) | 2 |" in table
    three = grid.markdown_table(grid.summarise([rec, *other]))
    assert "| 2 | lp_irl (demos) | 3 | " in three and "[" in three.splitlines()[-1]   # intervals from 3 seeds on
    with pytest.raises(ValueError, match="method must be one of"):
        grid.run_cell("dagger", 2, 0)


def _trial(method="rl_ddpg", seed=0, n=2, success=0.0, fingerprint=None, spread=0.3, **kw):
    return {"method": method, "viapoints": n, "seed": seed, "success_rate": success, "frechet": 0.1, "dtw": 1.0,
            "final_distance": 0.5 + 0.01 * seed + 0.001 * n, "path_length": 1.0, "jerk": 1e-6, "train_seconds": 1.0,
            "train_env_steps": 100, "action_spread": spread, "paths_fingerprint": fingerprint or f"{method}{seed}{n}",
            **kw}


def test_degenerate_trials_are_flagged_and_left_out_of_the_mean():
    trials = [_trial(seed=0, success=1.0), _trial(seed=1, success=1.0),
              _trial(seed=2, spread=0.0),                                   # one constant action throughout
              _trial(seed=3, fingerprint="same"), _trial(seed=0, n=100, fingerprint="same")]   # identical paths
    flags = grid.flag_degenerate(trials)
    assert flags == [None, None, "constant actions", "paths identical to another trial's",
                     "paths identical to another trial's"]
    rows = {r["viapoints"]: r for r in grid.summarise(trials)}
    assert rows["2"]["seeds"] == 2 and rows["2"]["excluded"] == 2 and rows["2"]["success_rate"][0] == 1.0
    table = grid.markdown_table(list(rows.values()))
    assert "2 (+2 excluded: constant actions; paths identical to another trial's)" in table
    # the deterministic baselines may agree with each other: not flagged
    assert grid.flag_degenerate([_trial("promp", fingerprint="p"), _trial("promp", seed=1, fingerprint="p")]) == [None, None]
    # an older trial without the hash is compared by its end-point measures
    old = [{k: v for k, v in _trial(seed=s).items() if k not in ("paths_fingerprint", "action_spread")} for s in (0, 1)]
    old[1]["final_distance"] = old[0]["final_distance"]
    assert grid.flag_degenerate(old) == ["paths identical to another trial's"] * 2


def test_one_experiment_shown_twice_is_one_row():
    shared = [dict(_trial(m, seed=s, fingerprint=f"f{s}"), network="DDPG thesis in the loop", mu_source="demos")
              for m in ("projection", "max_margin") for s in (0, 1, 2)]
    # identical paths under two method names are one experiment, not degenerate: compare within the pair
    rows = grid.summarise(shared)
    assert len(rows) == 1 and rows[0]["method"] == "max_margin = projection"


def test_command_line_runs_a_cell(tmp_path, capsys):
    from irl_course.__main__ import main

    out = tmp_path / "cells.jsonl"
    assert main(["capstone", "--method", "promp", "--viapoints", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert re.search(r"\| 2 \| promp \| 1 \| \d+ \|", printed) and "human demonstrations" in printed
    assert out.exists()


def test_shipped_results_load_and_are_checked(tmp_path):
    data = grid.load_results()
    assert data["trials"] and {r["method"] for r in data["summary"]} >= {"rl_planner", "promp"}
    bad = dict(data, trials=[dict(data["trials"][0], frechet=95.0)])        # centimetres where metres belong
    path = tmp_path / "bad.json"
    path.write_text(__import__("json").dumps(bad))
    with pytest.raises(ValueError, match="metres"):
        grid.load_results(path)


def test_transfer_to_the_ur5_replays_the_same_paths():
    """ProMP paths from 2 unseen starts: measured in the TCP simulation, then driven on the PyBullet UR5."""
    rec = grid.run_cell("promp", 2, 0, stage="ur5", n_eval=2)
    assert rec["stage"] == "ur5" and len(rec["ur5_episodes"]["success"]) == 2
    assert 0.0 <= rec["ur5_success_rate"] <= 1.0 and 0.0 <= rec["ur5_contact_rate"] <= 1.0
    assert "→ UR5" in grid.markdown_table(grid.summarise([rec]))
    with pytest.raises(ValueError, match="stage"):
        grid.run_cell("promp", 2, 0, stage="real robot")
    with pytest.raises(ValueError, match="run_transfer takes"):
        transfer.run_transfer("bc", 2, 0)


@pytest.mark.parametrize("args, message", [
    (["--method", "dagger"], "invalid choice"),
    (["--viapoints", "3"], "invalid choice"),
    (["--workers", "-1"], "--workers must be at least 1"),
    (["--seeds", "0"], "--seeds must be at least 1"),
    (["--out", "{tmp}"], "is a folder"),
    (["--out", "{tmp}/missing/cells.jsonl"], "does not exist"),
    (["--out", "{tmp}/notes.txt"], "not a JSON-lines records file"),
])
def test_command_line_refuses_bad_input_in_one_line(tmp_path, capsys, args, message):
    from irl_course.__main__ import main

    notes = tmp_path / "notes.txt"
    notes.write_text("my own notes\n")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with pytest.raises(SystemExit) as exc:
        main(["capstone", "--method", "promp", *[a.format(tmp=tmp_path) for a in args]])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and "Traceback" not in "\n".join(err)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before and notes.read_text() == "my own notes\n"


def test_command_line_exits_non_zero_when_a_cell_failed(tmp_path, monkeypatch, capsys):
    from irl_course.__main__ import main

    def broken(*args, **kwargs):
        raise RuntimeError("the planner diverged")
    monkeypatch.setattr(grid, "run_promp", broken)
    assert main(["capstone", "--method", "promp", "--viapoints", "2", "--out", str(tmp_path / "c.jsonl")]) == 1
    assert "1 cell(s) failed" in capsys.readouterr().err


def test_rl_ppo_cell_runs_and_reports_its_learning_curve():
    rec = grid.run_cell("rl_ppo", 2, 0, total_steps=2400, n_eval=2)
    assert rec["method"] == "rl_ppo" and rec["train_env_steps"] >= 2400 and len(rec["episodes"]["success"]) == 2
    assert rec["curve"]["steps"] and all(0.0 <= s <= 1.0 for s in rec["curve"]["success"])
    assert rec["action_spread"] > 1e-3 and len(rec["paths_fingerprint"]) == 16   # an untrained Gaussian policy moves
    with pytest.raises(ValueError, match="viapoints must be one of"):
        grid.run_cell("rl_ppo", 3, 0)


def test_running_minimum_shaping_changes_the_return_by_the_start_potential_only():
    """Potential-based shaping: along any episode, sum_t gamma^t r'_t = sum_t gamma^t r_t + gamma^T Phi(s_T)
    - Phi(s_0) (Phi(s_T) = 0 at a success), so every policy's return moves by the same start term and the
    best policy stays the best (Ng et al. 1999)."""
    from irl_course.capstone.methods.ppo import RunningMinimumShaping
    from irl_course.robot.envs.meat_hook_env import MeatHookVectorEnv

    rng = np.random.default_rng(0)
    w = -rng.uniform(0.1, 1.0, 5)
    plain, shaped_env = MeatHookVectorEnv(3, viapoints=4, weights=w), MeatHookVectorEnv(3, viapoints=4, weights=w)
    shaped = RunningMinimumShaping(shaped_env, w, 4, gamma=0.99)
    o, _ = plain.reset(seed=5)
    o2, _ = shaped.reset(seed=5)
    phi0 = o[:, 3:7] @ w[1:] / 0.01
    G, G2, disc = np.zeros(3), np.zeros(3), np.ones(3)
    for _ in range(mht.MAX_STEPS):
        a = rng.uniform(-0.02, 0.02, (3, 3))
        o, r, te, tr, _ = plain.step(a)
        o2, r2, te2, tr2, _ = shaped.step(a)
        np.testing.assert_array_equal(o, o2)
        G += disc * r
        G2 += disc * r2
        disc *= 0.99
    # every episode was truncated at T = 75: the end potential stays in
    end = disc * (o[:, 3:7] @ w[1:] / 0.01)
    np.testing.assert_allclose(G2, G + end - phi0, rtol=1e-9, atol=1e-6)
    o, r, *_ = plain.step(np.zeros((3, 3)))
    _, r2, *_ = shaped.step(np.zeros((3, 3)))
    assert np.all(r == 0) and np.all(r2 == 0)                 # the NEXT_STEP reset step pays nothing


def test_run_cell_reaches_the_physical_stage_and_the_held_out_tasks_with_clear_errors():
    from irl_course.capstone.held_out import HELD_OUT_TASKS

    assert "ur5_physics" in grid.STAGES and len(HELD_OUT_TASKS) >= 5
    with pytest.raises(ValueError, match="physical stage takes method"):
        grid.run_cell("gail", 2, 0, stage="ur5_physics")
    with pytest.raises(ValueError, match="task"):
        grid.run_cell("promp", 2, 0, task="the moon")
    with pytest.raises(ValueError, match="TCP simulation"):
        grid.run_cell("promp", 2, 0, stage="ur5", task=next(iter(HELD_OUT_TASKS)))
    rec = grid.run_cell("promp", 2, 0, task=next(iter(HELD_OUT_TASKS)), n_eval=2)
    assert rec["task"] == next(iter(HELD_OUT_TASKS)) and len(rec["episodes"]["success"]) == 2
    assert "held-out task" in grid.markdown_table(grid.summarise([rec]))

"""DDPG as the solver inside the IRL loop (the thesis's Algorithm 7): the rollout feature expectations agree
with the planner's model, and a tiny run goes through end to end with its bookkeeping right."""

import numpy as np
import pytest

from irl_course.capstone import grid, protocol
from irl_course.capstone.methods import ddpg as ddpg_m
from irl_course.capstone.methods import irl_loop
from irl_course.capstone.planner import plan_paths
from irl_course.robot.envs import meat_hook_env as mhe
from irl_course.robot.envs.meat_hook_task import MeatHookTask, baseline_weights


def test_policy_feature_expectations_match_the_planners_mu():
    """A policy that replays a plan's actions in the env has the plan's mu: the two conventions
    (sum_t gamma^t phi(s_{t+1}), the success step included, nothing after it) are the same."""
    task = MeatHookTask(2)
    starts = protocol.training_starts()[:3]
    plan = plan_paths(task, starts, baseline_weights(2), seed=0, population=32, iterations=6)
    for i, start in enumerate(starts):
        actions = iter(plan.actions[i])
        mu = ddpg_m.policy_feature_expectations(lambda obs: next(actions), 2, [start])
        # float32 observations: distances agree to ~1e-6 m per step
        np.testing.assert_allclose(mu, plan.mu[i], rtol=1e-5, atol=1e-5)


def test_irl_with_ddpg_in_the_loop_runs_and_counts_its_steps():
    rec = grid.run_cell("lp_irl", 2, 0, solver="ddpg", ddpg_steps=300, irl_iterations=2, n_eval=2)
    assert rec["network"] == "DDPG thesis in the loop" and len(rec["weights_history"]) == 2
    # two solves in the loop, LP IRL's own final solve, and the evaluated DDPG run
    assert rec["train_env_steps"] == 4 * 300
    assert np.linalg.norm(rec["weights"]) == pytest.approx(1.0) and len(rec["episodes"]["success"]) == 2
    assert "DDPG thesis in the loop" in grid.markdown_table(grid.summarise([rec]))


@pytest.mark.parametrize("kwargs, message", [
    (dict(solver="sac"), "solver must be"),
    (dict(solver="ddpg", population=8), "make no sense"),
    (dict(solver="ddpg", network="huge"), "network must be one of"),
])
def test_irl_solver_refuses_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        irl_loop.run_irl("lp_irl", 2, 0, irl_iterations=1, n_eval=1, ddpg_steps=100, **kwargs)


def test_lp_irl_can_return_the_iterate_nearest_the_expert():
    rec = grid.run_cell("lp_irl", 2, 0, lp_pick="nearest", irl_iterations=3, n_eval=2, population=32, iterations=6)
    W = np.asarray(rec["weights_history"])
    W = W / np.linalg.norm(W, axis=1, keepdims=True)
    d = np.asarray(rec["lp_pick_distances"])
    assert d.shape == (len(W),) and np.all(d >= 0)
    # the iterate whose policy came closest to mu_E, which is not the last one unless that one is the closest
    np.testing.assert_allclose(rec["weights"], W[int(np.argmin(d))], atol=1e-12)
    # the candidates' mus are those of the loop (the policy solved for w_i is the loop's policy i + 1)
    mu = np.asarray(rec["mu_history"])
    np.testing.assert_allclose(d[:-1], np.linalg.norm(mu[1:] - np.asarray(rec["mu_expert"]), axis=1), rtol=1e-9)
    assert rec["variant"] == "nearest iterate"
    assert "(nearest iterate)" in grid.markdown_table(grid.summarise([rec]))
    with pytest.raises(ValueError, match="lp_pick must be"):
        irl_loop.run_irl("lp_irl", 2, 0, lp_pick="best", irl_iterations=1, n_eval=1)
    with pytest.raises(ValueError, match="LP IRL only"):
        irl_loop.run_irl("projection", 2, 0, lp_pick="nearest", irl_iterations=1, n_eval=1)


def test_fine_tuning_on_the_ur5_starts_from_the_tcp_networks_and_measures_both(monkeypatch):
    """Thesis §7.4 at a tiny budget: the TCP pre-training is the rl_ddpg cell with the same seed, the
    fine-tuning continues the pre-trained networks on the UR5 (with its contact penalty, acting from the first
    step), the fine-tuned actor differs from the pre-trained one, and the UR5 is measured before and after."""
    from irl_course.robot.envs.meat_hook_ur5 import UR5MeatHookEnv

    calls, train = [], ddpg_m.train_ddpg

    def recording_train_ddpg(*args, **kwargs):
        result = train(*args, **kwargs)
        calls.append((kwargs, result))
        return result
    monkeypatch.setattr(ddpg_m, "train_ddpg", recording_train_ddpg)
    rec = grid.run_cell("rl_ddpg", 2, 0, stage="ur5_finetune", pretrain_steps=300, finetune_steps=320, n_eval=2,
                       network="thesis")
    (pre_kwargs, pre), (tune_kwargs, _) = calls
    assert pre_kwargs.get("env") is None and pre_kwargs.get("init_from") is None
    assert tune_kwargs["init_from"] is pre and tune_kwargs["learning_starts"] == 0
    assert isinstance(tune_kwargs["env"], UR5MeatHookEnv) and tune_kwargs["env"].contact_penalty == 1.0
    tcp = grid.run_cell("rl_ddpg", 2, 0, total_steps=300, n_eval=2, network="thesis")
    assert rec["frechet"] == tcp["frechet"] and rec["success_rate"] == tcp["success_rate"]
    assert rec["stage"] == "ur5_finetune" and rec["train_env_steps"] == 620 and rec["finetune_steps"] == 320
    for key in ("ur5_success_rate", "ur5_contact_rate", "before_ur5_success_rate", "before_ur5_contact_rate"):
        assert 0.0 <= rec[key] <= 1.0
    assert rec["before_ur5_final_distance"] != rec["ur5_final_distance"]   # the fine-tuning (64 updates after 256 steps) moved the actor
    assert len(rec["ur5_episodes"]["success"]) == 2
    assert "fine-tuned there" in grid.markdown_table(grid.summarise([rec]))


def test_fine_tuning_refuses_other_methods():
    with pytest.raises(ValueError, match="fine-tunes DDPG"):
        grid.run_cell("bc", 2, 0, stage="ur5_finetune")


def test_the_ablation_settings_are_their_own_rows_and_play_metres():
    """The changes from the thesis's DDPG, one at a time: each named in the row, the policy always acting in metres."""
    rec = grid.run_cell("rl_ddpg", 2, 0, total_steps=400, n_eval=2, noise="gaussian", noise_sigma=0.1,
                        unit_actions=True, normalize_obs=True)
    assert rec["variant"] == "gaussian noise 0.1, unit actions, normalised observations, 400 steps"
    thesis = grid.run_cell("rl_ddpg", 2, 0, total_steps=30_000 // 75, n_eval=1)
    assert thesis["variant"] == "400 steps"
    policy, _ = ddpg_m.train_ddpg_policy(2, 0, total_steps=300, unit_actions=True, normalize_obs=True)
    obs, _ = mhe.TCPMeatHookEnv().reset(seed=0)
    a = policy(obs)
    assert a.shape == (3,) and np.all(np.abs(a) <= 0.02 + 1e-7)
    env = ddpg_m.learner_env(2, unit_actions=True, normalize_obs=True)
    assert env.action_space.high.tolist() == [1.0] * 3
    o, _ = env.reset(seed=0)
    assert np.all(np.abs(o) < 50)            # scaled by the expert's statistics, not metres

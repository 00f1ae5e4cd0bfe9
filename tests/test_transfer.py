"""Pre-train in the TCP simulation, fine-tune in PyBullet (irl_course.robot.envs.transfer), and the
``ddpg(init_from=...)`` it is built on."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from portable import assert_k_of_n, seeds

from irl_course.deep.actor_critic_nets import DeterministicActor, box_bounds
from irl_course.deep.ddpg import ddpg
from irl_course.robot.envs.transfer import (
    STUDY_DDPG,
    evaluate_success,
    make_reach,
    pretrain_finetune,
)
from irl_course.utils.envs import EVAL_SEED


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    # tiny networks: intra-op threads only add overhead, and on a shared 2-core machine a lot of it
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def ur5():
    env = make_reach("pybullet")
    yield env
    env.close()


def tcp_ddpg(steps: int, seed: int, **kwargs):
    return ddpg(make_reach("tcp"), total_steps=steps, seed=seed, progress=False,
                **{**STUDY_DDPG, "eval_every": 0, **kwargs})


def state_dicts(result) -> dict:
    nets = {"actor": result.actor, "critic": result.critic, "actor_targ": result.extra["actor_target"],
            "critic_targ": result.extra["critic_target"]}
    return {k: {n: t.clone() for n, t in m.state_dict().items()} for k, m in nets.items()}


@pytest.fixture(scope="module")
def tcp_trained():
    return tcp_ddpg(3_000, seed=0)


@pytest.mark.learning
def test_pretrained_policy_transfers_to_pybullet(ur5):
    """3,000 DDPG steps in the TCP simulation, three seeds, evaluated in PyBullet against an untrained actor
    (which ends about 1 m from the goal): in at least 2 of up to 5 runs the TCP-trained actor ends within 0.6 of the
    untrained one's distance, with a return at least 4/3 times better. (Single runs end at 0.08 to 0.77 of the
    untrained distance, and 11 of 13 pass; one seed against 0.3 was a test of the CPU: 0.486 on an AVX2
    machine, 0.2 here.) Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 23 of 26 single runs, so 2 of 5 fails
    about 0.08 % of the time."""
    torch.manual_seed(1)
    low, high = box_bounds(ur5.action_space)
    fresh = DeterministicActor(ur5.observation_space.shape[0], low, high, (64, 64))
    r_success, r_ret, r_dist = evaluate_success(fresh, ur5)
    assert r_dist > 0.5

    def ratios(s):
        success, ret, dist = evaluate_success(tcp_ddpg(3_000, seed=s).actor, ur5)
        return dist / r_dist, ret / r_ret, success - r_success
    # returns are negative: ret / r_ret < 0.75 is "4/3 times better"
    assert_k_of_n((ratios(s) for s in seeds(0, 1, 2, 3, 4)), lambda r: r[0] < 0.6 and r[1] < 0.75 and r[2] >= 0, 2,
           "TCP-trained actor in PyBullet (distance ratio, return ratio, success gain) vs untrained")


def test_same_seed_same_weights_and_different_seed_differs():
    a, b, c = (state_dicts(tcp_ddpg(500, seed=seed, learning_starts=200)) for seed in (5, 5, 6))
    for part in a:
        for name in a[part]:
            assert torch.equal(a[part][name], b[part][name]), (part, name)
    assert not torch.equal(a["actor"]["net.0.weight"], c["actor"]["net.0.weight"])


def test_init_from_continues_all_four_networks_and_leaves_the_original_alone(tcp_trained, ur5):
    before = state_dicts(tcp_trained)
    fine = ddpg(make_reach("pybullet"), total_steps=300, seed=1, init_from=tcp_trained, progress=False,
                eval_every=300, eval_at_start=True, eval_info=("is_success", "distance"), eval_seed=EVAL_SEED,
                **{**STUDY_DDPG, "learning_starts": 0, "noise_sigma": 0.05})
    # step 0 of the fine-tuning run is exactly the TCP-trained policy, on the same evaluation goals (eval_seed)
    success, ret, dist = evaluate_success(tcp_trained.actor, ur5)
    assert list(fine.history.eval_steps) == [0, 300]
    assert fine.history.eval_mean[0] == pytest.approx(ret)
    assert fine.history.eval_info["distance"][0] == pytest.approx(dist)
    assert fine.history.eval_info["is_success"][0] == pytest.approx(success)
    assert fine.config["actor_hidden"] == (64, 64)        # the architecture it really has, from init_from
    # fine-tuning changed every one of the four networks ...
    after = state_dicts(fine)
    for part in after:
        assert max(float((after[part][n] - before[part][n]).abs().max()) for n in after[part]) > 0, part
    # ... and trained copies: the pre-trained result is untouched
    for part, tensors in state_dicts(tcp_trained).items():
        for name, t in tensors.items():
            assert torch.equal(t, before[part][name]), (part, name)


def test_init_from_refuses_networks_that_do_not_fit(tcp_trained):
    with pytest.raises(ValueError, match="9-dimensional observations; this env has 3"):
        ddpg("Pendulum-v1", total_steps=10, init_from=tcp_trained, progress=False)
    rescaled = gym.wrappers.RescaleAction(make_reach("tcp"), np.full(3, -1, np.float32), np.ones(3, np.float32))   # same observations, another action box
    with pytest.raises(ValueError, match="acts in the box"):
        ddpg(rescaled, total_steps=10, init_from=tcp_trained, progress=False)
    with pytest.raises(TypeError, match="result of ddpg"):
        ddpg(make_reach("tcp"), total_steps=10, init_from={"actor": tcp_trained.actor}, progress=False)


def test_pretrain_finetune_records_both_phases():
    h = pretrain_finetune(pretrain_steps=800, finetune_steps=200, seed=3, eval_every=200)
    assert h.eval_steps[0] == 0 and h.eval_steps[-1] == 200
    assert list(h.pretrain["steps"]) == [200, 400, 600, 800]
    assert h.seconds["tcp"] > 0 and h.seconds["pybullet"] > 0
    assert np.all((h.success_rate >= 0) & (h.success_rate <= 1))
    assert np.all(h.final_distance > 0)
    # PyBullet step 0 is where the TCP phase left off (same policy, but another simulator: close, not equal)
    assert abs(h.final_distance[0] - h.pretrain["final_distance"][-1]) < 0.1

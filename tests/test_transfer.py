"""Pre-train in the TCP simulation, fine-tune in PyBullet (irl_course.robot.envs.transfer)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl_course.robot.envs.transfer import (
    Nets,
    evaluate_success,
    make_reach,
    pretrain_finetune,
    train_ddpg,
)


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


@pytest.fixture(scope="module")
def tcp_trained():
    tcp = make_reach("tcp")
    nets = Nets.build(tcp, seed=0)
    train_ddpg(tcp, nets, steps=3_000, seed=0)
    return nets


def test_pretrained_policy_transfers_to_pybullet(tcp_trained, ur5):
    success, ret, dist = evaluate_success(tcp_trained.actor, ur5)
    r_success, r_ret, r_dist = evaluate_success(Nets.build(ur5, seed=1).actor, ur5)
    # an untrained actor ends ~1 m from the goal; the TCP-trained one must end far closer, in PyBullet
    assert r_dist > 0.5
    assert dist < 0.3 * r_dist, (dist, r_dist)
    assert ret > 0.5 * r_ret          # returns are negative: at least twice as good
    assert success >= r_success


def test_same_seed_same_weights_and_different_seed_differs():
    def weights(seed):
        tcp = make_reach("tcp")
        nets = Nets.build(tcp, seed=seed)
        train_ddpg(tcp, nets, steps=500, seed=seed, learning_starts=200)
        return nets.state_dicts()

    a, b, c = weights(5), weights(5), weights(6)
    for part in a:
        for name in a[part]:
            assert torch.equal(a[part][name], b[part][name]), (part, name)
    assert not torch.equal(a["actor"]["net.0.weight"], c["actor"]["net.0.weight"])


def test_finetuning_starts_from_the_tcp_weights(ur5):
    h = pretrain_finetune(pretrain_steps=800, finetune_steps=200, seed=3, eval_every=200)
    # the same TCP phase on its own (deterministic from the seed)
    tcp = make_reach("tcp")
    alone = Nets.build(tcp, seed=3)
    train_ddpg(tcp, alone, steps=800, seed=3)
    # PyBullet step 0 of the fine-tuning arm is exactly the TCP-trained policy...
    assert h.eval_steps[0] == 0
    _, r, d = evaluate_success(alone.actor, ur5)
    assert h.mean_return[0] == pytest.approx(r) and h.final_distance[0] == pytest.approx(d)
    # ... which is not what a fresh network does,
    assert evaluate_success(Nets.build(tcp, seed=3).actor, ur5)[1] != pytest.approx(r)
    # ... and fine-tuning then changed those weights (all four networks), without replacing them
    after, before = h.nets.state_dicts(), alone.state_dicts()
    for part in after:
        diffs = [float((after[part][n] - before[part][n]).abs().max()) for n in after[part]]
        assert max(diffs) > 0, part
    assert h.seconds["tcp"] > 0 and h.seconds["pybullet"] > 0
    assert np.all((h.success_rate >= 0) & (h.success_rate <= 1))

"""Replay buffers: the ring buffer, n-step returns and prioritized replay's sum tree."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.n_step import NStepCollector
from irl_course.deep.prioritized_replay import PrioritizedReplayBuffer, SumTree


# -- ring buffer ------------------------------------------------------------------------------
def test_wraparound_overwrites_the_oldest_transition():
    buf = ReplayBuffer(4, obs_shape=(2,))
    for t in range(6):
        buf.add([t, -t], t % 2, float(t), [t + 1, -t - 1], terminated=(t == 5))
    assert len(buf) == 4 and buf.pos == 2
    # slots 0 and 1 were overwritten by transitions 4 and 5; slots 2 and 3 still hold 2 and 3
    assert buf.obs[:, 0].tolist() == [4, 5, 2, 3]
    assert buf.rewards.tolist() == [4, 5, 2, 3]
    assert buf.next_obs[:, 1].tolist() == [-5, -6, -3, -4]
    assert buf.terminated.tolist() == [False, True, False, False]


def test_add_batch_wraps_and_matches_single_adds():
    a, b = ReplayBuffer(5, obs_shape=(3,)), ReplayBuffer(5, obs_shape=(3,))
    obs = np.arange(21, dtype=np.float32).reshape(7, 3)
    for i in range(7):
        a.add(obs[i], i % 3, i, obs[i] + 1, i == 6)
    b.add_batch(obs[:4], np.arange(4) % 3, np.arange(4), obs[:4] + 1, np.zeros(4, bool))
    b.add_batch(obs[4:], np.arange(4, 7) % 3, np.arange(4, 7), obs[4:] + 1, np.array([False, False, True]))
    for field in ("obs", "next_obs", "actions", "rewards", "terminated"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert (a.pos, a.size) == (b.pos, b.size) == (2, 5)


def test_sample_returns_arrays_with_terminated_and_only_filled_slots():
    buf = ReplayBuffer(100, obs_shape=(4,))
    for t in range(10):
        buf.add(np.full(4, t), 1, 1.0, np.full(4, t + 1), terminated=t == 9)
    batch = buf.sample(256, np.random.default_rng(0))
    assert batch.obs.shape == (256, 4) and batch.obs.dtype == np.float32
    assert batch.actions.shape == (256,) and batch.actions.dtype == np.int64
    assert batch.terminated.dtype == bool and batch.rewards.dtype == np.float32
    assert batch.obs[:, 0].max() <= 9                           # never an empty slot
    np.testing.assert_array_equal(batch.terminated, batch.obs[:, 0] == 9)
    np.testing.assert_array_equal(batch.next_obs, batch.obs + 1)  # obs and next_obs stay paired


def test_continuous_actions_for_ddpg_and_sac():
    buf = ReplayBuffer(8, obs_shape=(3,), action_shape=(2,), action_dtype=np.float32)
    buf.add(np.zeros(3), np.array([0.5, -1.5]), 0.0, np.ones(3), False)
    batch = buf.sample(4, np.random.default_rng(1))
    assert batch.actions.shape == (4, 2) and batch.actions.dtype == np.float32
    np.testing.assert_allclose(batch.actions, [[0.5, -1.5]] * 4)


def test_bad_capacity_and_empty_sampling_are_errors():
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, obs_shape=(1,))
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(3, obs_shape=(1,)).sample(1, np.random.default_rng(0))


def test_million_cartpole_transitions_fit_in_100_mb():
    buf = ReplayBuffer(1_000_000, obs_shape=(4,))
    assert buf.nbytes <= 100 * 2**20


# -- n-step returns ---------------------------------------------------------------------------
def _run(collector, rewards, terminated_at_end, truncated_at_end):
    out = []
    for t, r in enumerate(rewards):
        last = t == len(rewards) - 1
        out += collector.add(t, 0, r, t + 1, terminated=last and terminated_at_end, truncated=last and truncated_at_end)
    return out


def test_n_step_returns_of_a_known_reward_sequence():
    gamma = 0.5
    out = _run(NStepCollector(3, gamma), [1.0, 2.0, 4.0, 8.0, 16.0], True, False)
    # (start state, summed reward, next state, terminated, n) worked out by hand:
    expected = [
        (0, 1 + 0.5 * 2 + 0.25 * 4, 3, False, 3),   # = 3,  bootstrap from s_3 with gamma^3
        (1, 2 + 0.5 * 4 + 0.25 * 8, 4, False, 3),   # = 6
        (2, 4 + 0.5 * 8 + 0.25 * 16, 5, True, 3),   # = 12, ends in the terminal state
        (3, 8 + 0.5 * 16, 5, True, 2),              # = 16, a shorter tail
        (4, 16.0, 5, True, 1),
    ]
    assert [(o[0], o[2], o[3], o[4], o[5]) for o in out] == expected   # powers of 1/2: exact in floating point


def test_n_step_tails_after_truncation_still_bootstrap():
    out = _run(NStepCollector(3, 0.9), [1.0, 1.0], False, True)
    assert [(o[0], o[3], o[4], o[5]) for o in out] == [(0, 2, False, 2), (1, 2, False, 1)]
    assert out[0][2] == pytest.approx(1.9)


def test_one_step_collector_passes_transitions_through():
    out = _run(NStepCollector(1, 0.99), [3.0, -1.0], True, False)
    assert out == [(0, 0, 3.0, 1, False, 1), (1, 0, -1.0, 2, True, 1)]


# -- sum tree and prioritized replay ------------------------------------------------------------
def test_sum_tree_total_and_find():
    tree = SumTree(5)                     # not a power of two: padded to 8 leaves
    tree.update([0, 1, 2, 3, 4], [1.0, 2.0, 3.0, 0.0, 4.0])
    assert tree.total == pytest.approx(10.0)
    # cumulative intervals: [0,1) -> 0, [1,3) -> 1, [3,6) -> 2, (slot 3 is empty), [6,10) -> 4
    np.testing.assert_array_equal(tree.find([0.0, 0.99, 1.0, 2.5, 3.0, 5.99, 6.0, 9.99]), [0, 0, 1, 1, 2, 2, 4, 4])
    tree.update([2, 2], [1.0, 5.0])       # duplicates: the last value wins, the sums stay consistent
    assert tree.total == pytest.approx(12.0)
    assert tree.tree[0] == pytest.approx(tree.priorities.sum())


def test_sum_tree_sampling_frequencies_match_the_priorities():
    priorities = np.array([1.0, 2.0, 4.0, 0.0, 8.0, 5.0])
    tree = SumTree(len(priorities))
    tree.update(np.arange(len(priorities)), priorities)
    rng = np.random.default_rng(0)
    draws = np.concatenate([tree.sample(64, rng) for _ in range(2000)])
    freq = np.bincount(draws, minlength=len(priorities)) / draws.size
    expected = priorities / priorities.sum()
    assert freq[3] == 0.0                                    # zero priority: never drawn
    # 128k draws: a binomial standard deviation is below 0.0014; allow 0.006
    np.testing.assert_allclose(freq, expected, atol=0.006)


def test_prioritized_buffer_weights_and_priority_updates():
    buf = PrioritizedReplayBuffer(8, obs_shape=(1,), alpha=1.0, eps=0.0)
    for t in range(4):
        buf.add([t], 0, 0.0, [t], False)
    rng = np.random.default_rng(0)
    _, indices, weights = buf.sample(16, rng, beta=1.0)
    np.testing.assert_allclose(weights, 1.0)                 # equal priorities: no correction needed
    buf.update_priorities([0, 1, 2, 3], [1.0, 1.0, 1.0, 7.0])  # P = 0.1, 0.1, 0.1, 0.7
    batch, indices, weights = buf.sample(10_000, rng, beta=1.0)
    assert np.mean(indices == 3) == pytest.approx(0.7, abs=0.03)
    # w_i = (N P_i)^-beta / max w: slot 3 gets (0.1 / 0.7) of the weight of the others
    np.testing.assert_allclose(weights[indices == 3], 1 / 7, rtol=1e-5)
    np.testing.assert_allclose(weights[indices != 3], 1.0, rtol=1e-5)
    np.testing.assert_array_equal(batch.obs[:, 0], indices)  # the batch is the sampled slots
    _, _, w0 = buf.sample(100, rng, beta=0.0)
    np.testing.assert_allclose(w0, 1.0)                      # beta = 0: no importance correction
    buf.add([9], 0, 0.0, [9], False)                         # new transitions get the maximal priority
    assert buf.tree.priorities[4] == pytest.approx(7.0)


def test_sum_tree_never_samples_a_padding_leaf():
    # Capacity 7 pads the tree to 8 leaves. Draws at the very top of [0, total) are where round-off can
    # walk into the padding leaf 7; every returned slot must still be a real, non-empty one.
    from irl_course.deep.prioritized_replay import SumTree

    class TopOfRange:  # an "rng" whose uniforms are the largest float below 1
        def random(self, n):
            return np.full(n, np.nextafter(1.0, 0.0))

    rng = np.random.default_rng(0)
    for _ in range(2000):
        tree = SumTree(7)
        tree.update(np.arange(7), rng.random(7) * 10.0 ** rng.integers(-3, 3, size=7))
        slots = tree.sample(1, TopOfRange())
        assert 0 <= slots[0] < 7 and tree.priorities[slots[0]] > 0

import numpy as np
import pytest

from irl_course.irl.demonstrations import Trajectories, collect


def two_episodes():
    return Trajectories.from_episodes([np.array([0, 1, 2]), np.array([3, 4])], [np.array([1, 1]), np.array([2])],
                                      rewards=[[0.0, 1.0], [5.0]], terminated=[True, False])


def test_layout_and_views():
    tr = two_episodes()
    assert tr.n_episodes == 2 and tr.n_steps == 3
    assert tr.lengths.tolist() == [2, 1]
    assert tr.time_steps().tolist() == [0, 1, 2, 0, 1]
    obs, act = tr.episode(1)
    assert obs.tolist() == [3, 4] and act.tolist() == [2]
    with pytest.raises(ValueError):
        tr.observations[0] = 9  # frozen arrays


def test_save_load_roundtrip(tmp_path):
    tr = two_episodes()
    path = tr.save(tmp_path / "expert.npz")
    back = Trajectories.load(path)
    for name in ("observations", "actions", "lengths", "rewards", "terminated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(tr, name))


@pytest.mark.parametrize("obs, act, match", [
    ([np.array([0, 1])], [np.array([1, 1])], "len\\(actions\\) \\+ 1"),
    ([np.array([0.0, np.nan])], [np.array([1])], "NaN"),
    ([np.zeros((2, 2)), np.zeros((2, 3))], [np.array([0]), np.array([0])], "shape"),
    ([], [], "at least one episode"),
])
def test_bad_input_is_named(obs, act, match):
    with pytest.raises(ValueError, match=match):
        Trajectories.from_episodes(obs, act)


def test_direct_construction_checks_totals():
    with pytest.raises(ValueError, match="one more entry"):
        Trajectories(np.zeros(5), np.zeros(3, dtype=int), np.array([3]))
    with pytest.raises(ValueError, match="at least one episode"):
        Trajectories(np.zeros(0), np.zeros(0), np.zeros(0, dtype=int))


def test_collect_is_seeded_and_varied_lengths():
    a = collect("FrozenLake-v1", None, episodes=5, seed=3, max_steps=50)
    b = collect("FrozenLake-v1", None, episodes=5, seed=3, max_steps=50)
    np.testing.assert_array_equal(a.observations, b.observations)
    assert a.n_episodes == 5 and len(set(a.lengths.tolist())) > 1
    assert a.rewards is not None and a.rewards.shape == (a.n_steps,)

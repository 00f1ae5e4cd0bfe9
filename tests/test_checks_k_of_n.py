"""The k-of-n rule that every learning check (exercises 3.5, 4.5, 5.6, 7.4) uses to judge a training run."""

from __future__ import annotations

from irl_course.checks import k_of_n


def _scores(values):
    """A run(seed) that returns a fixed score per seed and records which seeds were trained."""
    seen = []

    def run(seed):
        seen.append(seed)
        return values[seed]

    return run, seen


def test_passes_as_soon_as_k_seeds_reach_the_threshold():
    run, seen = _scores({0: 10.0, 1: 200.0, 2: 300.0, 3: 400.0})
    ok, scores = k_of_n(run, (0, 1, 2, 3), k=2, threshold=150)
    assert ok and scores == [10.0, 200.0, 300.0] and seen == [0, 1, 2]  # seed 3 is never trained


def test_fails_as_soon_as_the_seeds_left_cannot_make_up_the_count():
    run, seen = _scores({0: 10.0, 1: 20.0, 2: 300.0, 3: 400.0})
    ok, scores = k_of_n(run, (0, 1, 2, 3), k=3, threshold=150)
    assert not ok and scores == [10.0, 20.0] and seen == [0, 1]  # 0 hits, 2 seeds left: 3 is out of reach


def test_the_threshold_itself_counts_as_a_pass_and_nan_never_does():
    run, seen = _scores({0: 150.0, 1: float("nan"), 2: 150.0})
    ok, scores = k_of_n(run, (0, 1, 2), k=2, threshold=150)
    assert ok and seen == [0, 1, 2] and scores[0] == scores[2] == 150.0
    run, _ = _scores({0: float("nan"), 1: float("nan")})
    assert k_of_n(run, (0, 1), k=1, threshold=-1e9)[0] is False  # a diverged run (NaN return) is a failed seed

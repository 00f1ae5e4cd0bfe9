"""The library-backed helpers: the bootstrap (scipy.stats.bootstrap), the markdown tables, the tqdm bars."""

from __future__ import annotations

import numpy as np
import pytest
import tqdm

from irl_course.utils.progress import Progress, progress
from irl_course.utils.stats import bootstrap_ci, iqm, mean_and_iqm
from irl_course.utils.tables import markdown_table


def test_bootstrap_interval_holds_the_mean_and_shrinks_with_more_data():
    rng = np.random.default_rng(0)
    small, large = rng.normal(5.0, 1.0, 10), rng.normal(5.0, 1.0, 1000)
    mean, low, high = bootstrap_ci(small)
    assert low < mean < high and mean == pytest.approx(small.mean())
    _, low_l, high_l = bootstrap_ci(large)
    assert high_l - low_l < (high - low) / 3 and low_l < 5.0 < high_l
    assert bootstrap_ci(small) == bootstrap_ci(small)            # seeded
    assert bootstrap_ci(small, seed=1) != bootstrap_ci(small)    # another seed, other resamples
    # a 95 % interval of the mean of n normals is about mean +- 1.96 sigma / sqrt(n)
    assert high_l - low_l == pytest.approx(2 * 1.96 / np.sqrt(1000), rel=0.2)


def test_bootstrap_edge_cases():
    assert all(np.isnan(v) for v in bootstrap_ci([]))
    assert bootstrap_ci([np.nan, 2.0, np.inf]) == (2.0, 2.0, 2.0)    # non-finite values dropped
    assert bootstrap_ci([0.5] * 6) == (0.5, 0.5, 0.5)
    with pytest.raises(ValueError, match="n_resamples"):
        bootstrap_ci([1.0, 2.0], n_resamples=-5)
    with pytest.raises(ValueError, match="level"):
        bootstrap_ci([1.0, 2.0], level=95)


def test_several_statistics_come_from_the_same_resamples():
    x = np.array([1.0, 2.0, 3.0, 4.0, 100.0])
    (mean, middle), low, high = bootstrap_ci(x, mean_and_iqm)
    assert mean == pytest.approx(22.0) and middle == pytest.approx(3.0) == iqm(x)
    alone = bootstrap_ci(x, np.mean)
    assert (low[0], high[0]) == pytest.approx(alone[1:])


def test_markdown_table():
    text = markdown_table(["a", "b|c"], [[1, None], ["x\ny", 2.5]])
    assert text.splitlines() == ["| a | b\\|c |", "|---|---|", "| 1 | – |", "| x y | 2.5 |"]
    with pytest.raises(ValueError, match="row 0 has 1 cells"):
        markdown_table(["a", "b"], [[1]])


def test_progress_is_a_tqdm_bar_and_the_variable_silences_it(capsys, monkeypatch):
    assert isinstance(progress(range(2), disable=True), tqdm.tqdm)
    monkeypatch.setenv("IRL_COURSE_PROGRESS", "0")
    assert list(progress(range(3), desc="quiet", disable=None)) == [0, 1, 2]
    assert not Progress(total=3).enabled and capsys.readouterr().err == ""
    monkeypatch.setenv("IRL_COURSE_PROGRESS", "1")
    bar = Progress(total=4, desc="loud", min_interval=0)
    bar.update(4)
    bar.set_postfix(ret=1.5)
    bar.close()
    err = capsys.readouterr().err
    assert bar.enabled and bar.n == 4 and "loud" in err and "4/4" in err and "ret=1.5" in err

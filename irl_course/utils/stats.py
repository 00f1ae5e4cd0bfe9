"""Bootstrap confidence intervals, on ``scipy.stats.bootstrap`` (the one bootstrap of the package).

The percentile bootstrap (Efron & Tibshirani 1993, ch. 13): resample the n values with replacement
``n_resamples`` times, compute the statistic on each resample, and take the (1 - level) / 2 and
(1 + level) / 2 quantiles of those statistics as the interval. Seeded, so a table comes out the same on every
run. Used for means and for rliable's interquartile mean over seeds (Agarwal et al., 2021)::

    mean, low, high = bootstrap_ci([0.9, 1.0, 0.7, 1.0, 0.95])
    (mean, iqm), low, high = bootstrap_ci(x, statistic=mean_and_iqm)   # two statistics from the same resamples
"""

from __future__ import annotations

import inspect
from typing import Callable

import numpy as np
from scipy import stats

__all__ = ["bootstrap_ci", "iqm", "mean_and_iqm"]

# scipy >= 1.15 names the generator `rng`; older releases `random_state`.
_RNG_KEYWORD = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"


def iqm(values, axis=None):
    """The interquartile mean: the mean of the middle 50 % of the values, ``trim_mean(x, 0.25)`` (rliable)."""
    return stats.trim_mean(values, proportiontocut=0.25, axis=axis)


def mean_and_iqm(values, axis=-1):
    """The mean and the interquartile mean, stacked (a statistic for :func:`bootstrap_ci`)."""
    return np.stack([np.mean(values, axis=axis), iqm(values, axis=axis)])


def bootstrap_ci(values, statistic: Callable = np.mean, *, n_resamples: int = 2000, level: float = 0.95,
                 seed: int = 0):
    """(estimate, low, high): ``statistic`` of the finite ``values`` with its percentile-bootstrap interval.

    ``statistic(x, axis=-1)`` must be vectorised over ``axis`` (``np.mean``, :func:`iqm`, :func:`mean_and_iqm`);
    when it returns several values, estimate, low and high are arrays of them, all from the same resamples.
    NaN and inf values are dropped first; no value left gives NaNs, one value (or identical ones) a zero-width
    interval at it.
    """
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer, got {n_resamples!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be between 0 and 1, got {level!r}")
    x = np.asarray(values, dtype=float).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        shape = np.shape(statistic(np.zeros((1, 2)), axis=-1))[:-1]
        nan = np.full(shape, np.nan) if shape else float("nan")
        return nan, nan, nan
    estimate = statistic(x, axis=-1)
    if x.size == 1 or np.all(x == x[0]):  # scipy needs two values; no spread, no interval
        return _out(estimate), _out(estimate), _out(estimate)
    result = stats.bootstrap((x,), statistic, n_resamples=int(n_resamples), confidence_level=level,
                             method="percentile", vectorized=True, **{_RNG_KEYWORD: np.random.default_rng(seed)})
    return _out(estimate), _out(result.confidence_interval.low), _out(result.confidence_interval.high)


def _out(value):
    value = np.asarray(value, dtype=float)
    return float(value) if value.ndim == 0 else value

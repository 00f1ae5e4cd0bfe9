"""One rule for hyper-parameters: every public entry point checks its numbers with these helpers.

Each helper takes the parameters as keywords, so a call site is one line and the error names the
parameter the caller got wrong::

    check_positive_int(total_steps=total_steps, batch_size=batch_size)
    check_gamma(gamma)
    check_positive(lr=lr)

A bad value raises ``ValueError("batch_size must be an integer >= 1, got 0")``. Integers must be
integers: ``"100"``, ``2.5`` and ``True`` are refused (a float such as ``1e4`` is refused as well, so
that a budget is never silently truncated). Numbers must be real and finite; NaN is refused everywhere.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["check_gamma", "check_int", "check_nonneg", "check_nonneg_int", "check_number", "check_positive",
           "check_positive_int", "check_probability", "check_distribution"]


def check_int(name: str, value, *, minimum: int = 1) -> int:
    """``value`` as an ``int`` if it is an integer (Python or NumPy, not bool) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ValueError(f"{name} must be an integer >= {minimum}, got {shown}")
    return int(value)


def check_number(name: str, value, *, low: float = -math.inf, high: float = math.inf,
                 low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a ``float`` if it is a finite real number in the interval from ``low`` to ``high``
    (closed unless ``low_open`` / ``high_open``)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok:
        try:
            as_float = float(value)                 # 10**400 overflows: not a usable number either
        except OverflowError:
            as_float = math.inf
        ok = math.isfinite(as_float) and ((as_float > low if low_open else as_float >= low)
                                          and (as_float < high if high_open else as_float <= high))
    if not ok:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ValueError(f"{name} must be a finite number in {interval}, got {shown}")
    return as_float


def check_positive_int(**params) -> None:
    """Each keyword an integer >= 1 (step counts, batch sizes, epochs)."""
    for name, value in params.items():
        check_int(name, value, minimum=1)


def check_nonneg_int(**params) -> None:
    """Each keyword an integer >= 0 (warm-up steps, optional counts where 0 means 'none')."""
    for name, value in params.items():
        check_int(name, value, minimum=0)


def check_positive(**params) -> None:
    """Each keyword a finite number > 0 (learning rates, trust-region sizes)."""
    for name, value in params.items():
        check_number(name, value, low=0.0, low_open=True)


def check_nonneg(**params) -> None:
    """Each keyword a finite number >= 0 (penalties, coefficients, noise scales)."""
    for name, value in params.items():
        check_number(name, value, low=0.0)


def check_probability(**params) -> None:
    """Each keyword a number in [0, 1] (tau, epsilons, GAE lambda, clip fractions)."""
    for name, value in params.items():
        check_number(name, value, low=0.0, high=1.0)


def check_gamma(gamma, name: str = "gamma") -> float:
    """A discount factor in [0, 1]; returned as a float."""
    return check_number(name, gamma, low=0.0, high=1.0)


def check_distribution(name: str, p, size: int, *, tol: float = 1e-6) -> np.ndarray:
    """A finite, non-negative vector of length ``size`` that sums to 1 (e.g. a start-state distribution)."""
    try:
        p = np.asarray(p, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be an array of {size} numbers") from None
    if p.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    if np.any(p < -tol) or abs(p.sum() - 1.0) > tol:
        raise ValueError(f"{name} must be a probability distribution (non-negative, sums to 1); sums to {p.sum():.6g}")
    return p

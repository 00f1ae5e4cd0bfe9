"""Helpers for learning tests that must hold on every learner's machine, not on one CPU.

A seeded training run repeats exactly on one machine only: another CPU makes torch pick other kernels
(AVX-512, AVX2 or generic) and another thread count other reduction orders, so the same seed can end
somewhere else. A learning test therefore asserts what holds for the *algorithm*:

* it trains on several seeds and asks that ``k`` of the ``n`` runs pass (``k_of_n``);
* its thresholds keep a wide margin from both the random baseline and the solved level;
* float comparisons carry a tolerance that fits the dtype (``float_tol``).

``IRL_COURSE_TEST_SEED_OFFSET`` shifts every seed that a learning test draws through ``seeds`` / ``seed``, so
a test's pass rate can be measured over many seed offsets (``benchmarks/learning_pass_rates.py``).
Every learning test is marked ``@pytest.mark.learning``; ``make test-portable`` reruns them under other
kernels and one thread.
"""

from __future__ import annotations

import os

import numpy as np

SEED_OFFSET = int(os.environ.get("IRL_COURSE_TEST_SEED_OFFSET", "0"))


def seed(base: int) -> int:
    """The test seed ``base`` shifted by ``IRL_COURSE_TEST_SEED_OFFSET`` (offset o maps base b to b + 1000·o)."""
    return int(base) + 1000 * SEED_OFFSET


def seeds(*bases: int) -> list[int]:
    """Several shifted test seeds, e.g. ``seeds(0, 1, 2)``."""
    return [seed(b) for b in bases]


def k_of_n(values, passes, k: int, what: str) -> None:
    """Assert that at least ``k`` of ``values`` satisfy ``passes``; the message lists every value."""
    values = list(values)
    ok = [bool(passes(v)) for v in values]
    assert sum(ok) >= k, (f"{what}: {sum(ok)} of {len(values)} runs passed, need {k}; "
                          f"values {[_fmt(v) for v in values]} (seeds offset {SEED_OFFSET})")


def float_tol(dtype, scale: float = 1.0, ulps: float = 64.0) -> float:
    """An absolute tolerance of ``ulps`` units in the last place of ``dtype`` at magnitude ``scale``."""
    return float(ulps * np.finfo(np.dtype(dtype)).eps * max(abs(float(scale)), 1.0))


def _fmt(v):
    return round(float(v), 4) if isinstance(v, (int, float, np.floating, np.integer)) else v

"""Helpers for learning tests that must hold on every learner's machine, not on one CPU.

A seeded training run repeats exactly on one machine only: another CPU makes torch pick other kernels
(AVX-512, AVX2 or generic) and another thread count other reduction orders, so the same seed can end
somewhere else. A learning test therefore asserts what holds for the *algorithm*:

* it trains on several seeds and asks that ``k`` of the ``n`` runs pass (``assert_k_of_n``, which stops training
  seeds once ``k`` have passed);
* its thresholds keep a wide margin from both the random baseline and the solved level;
* float comparisons carry a tolerance that fits the dtype (``float_tol``).

``IRL_COURSE_TEST_SEED_OFFSET`` shifts every seed that a learning test draws through ``seeds`` / ``seed``, so
a test's pass rate can be measured over many seed offsets (``benchmarks/learning_pass_rates.py``).
Every learning test is marked ``@pytest.mark.learning``; ``make test-portable`` reruns them under other
kernels and one thread.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

SEED_OFFSET = int(os.environ.get("IRL_COURSE_TEST_SEED_OFFSET", "0"))


def seed(base: int) -> int:
    """The test seed ``base`` shifted by ``IRL_COURSE_TEST_SEED_OFFSET`` (offset o maps base b to b + 1000·o)."""
    return int(base) + 1000 * SEED_OFFSET


def seeds(*bases: int) -> list[int]:
    """Several shifted test seeds, e.g. ``seeds(0, 1, 2)``."""
    return [seed(b) for b in bases]


def rerun_only(what: str) -> None:
    """Skip, in ``make test``, a learning test that there repeats another test's training exactly.

    An "assemble the agent" exercise's solution test trains the solution loop on the check's own seeds, which
    ``test_exercise_machinery`` already does by executing the solution notebook. It earns its minutes elsewhere:
    under ``make test-portable``'s other kernels and thread count (``IRL_COURSE_PORTABLE=1``) and at other seed
    offsets (``benchmarks/learning_pass_rates.py``), where it runs."""
    if SEED_OFFSET == 0 and os.environ.get("IRL_COURSE_PORTABLE") != "1":
        pytest.skip(f"{what}: at seed offset 0 this is the solution notebook's own check "
                    "(tests/test_exercise_machinery.py); it runs under make test-portable and other seed offsets")


def assert_k_of_n(runs, passes, k: int, what: str) -> None:
    """Assert that at least ``k`` of ``runs`` satisfy ``passes``; the message lists every value seen.

    ``runs`` may be a generator that trains one seed per item: it is consumed lazily and no further run is
    trained once ``k`` have passed, so a "2 of 3" test usually costs two trainings, not three."""
    values, ok = [], []
    for v in runs:
        values.append(v)
        ok.append(bool(passes(v)))
        if sum(ok) >= k:
            break
    _record(what, values, ok, k)
    assert sum(ok) >= k, (f"{what}: {sum(ok)} of {len(values)} runs passed, need {k}; "
                          f"values {[_fmt(v) for v in values]} (seeds offset {SEED_OFFSET})")


def float_tol(dtype, scale: float = 1.0, ulps: float = 64.0) -> float:
    """An absolute tolerance of ``ulps`` units in the last place of ``dtype`` at magnitude ``scale``.

    64 ulps leaves room for a reduction over a few thousand terms summed in another order (another kernel or
    thread count); a float32 mean of values near 0.01 gets ``float_tol(np.float32, 0.01)`` = 7.6e-8."""
    info = np.finfo(np.dtype(dtype))
    return float(ulps * info.eps * max(abs(float(scale)), info.tiny))


def _record(what, values, ok, k) -> None:
    """With ``IRL_COURSE_TEST_RECORD=FILE``, append each run's outcome, so pass rates per seed can be measured."""
    path = os.environ.get("IRL_COURSE_TEST_RECORD")
    if not path:
        return
    test = os.environ.get("PYTEST_CURRENT_TEST", "?").split(" ")[0]
    row = {"test": test, "what": what, "offset": SEED_OFFSET, "k": k, "ok": ok, "values": [str(_fmt(v)) for v in values],
           "aten": os.environ.get("ATEN_CPU_CAPABILITY", ""), "omp": os.environ.get("OMP_NUM_THREADS", "")}
    with open(path, "a") as f:          # one short line per call: appends from one process do not interleave
        f.write(json.dumps(row) + "\n")


def _fmt(v):
    if isinstance(v, tuple):
        return tuple(_fmt(x) for x in v)
    return round(float(v), 4) if isinstance(v, (int, float, np.floating, np.integer)) else v

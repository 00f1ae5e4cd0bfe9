"""Exercise checks, shared by the exercise notebooks and the test suite.

A check takes the learner's function, runs it on cases whose answers were solved by hand (and, where
useful, on cases solved by the library), and either prints a one-line pass message or raises
:class:`ExerciseCheckFailed` with a message that says what was expected and what came back.

Rules every check follows:

* an untouched stub (``raise NotImplementedError``) gives "not implemented yet", not a traceback;
* type, shape and dtype are checked before values, so broadcasting cannot let a wrong shape pass;
* each check is tested in ``tests/`` against at least one planted classic bug;
* every failure message starts with the exercise's number and title ("Exercise 5.5 (SAC soft target): ..."),
  because nbval names a failing cell only by its position among the code cells, which Jupyter does not show.
  The :func:`exercise` decorator guarantees it, also when the check itself trips over an odd return value.
"""

from __future__ import annotations

import functools
import re
from typing import Any, Callable

import numpy as np

_RETURNS = [0]   # how many times a learner's function, called through call(), has returned
_LABEL = re.compile(r"^Exercise \d+\.\d+ \(.+\)$")


class ExerciseCheckFailed(AssertionError):
    """A check did not pass. In a notebook only the message is shown, not a traceback."""

    def _render_traceback_(self) -> list[str]:  # IPython calls this instead of printing a traceback
        return [f"\u2718 {self}"]


def exercise(label: str) -> Callable[[Callable], Callable]:
    """Mark a check function as the check of exercise ``label`` ("Exercise 5.5 (SAC soft target)").

    Whatever goes wrong inside the check, the learner sees an :class:`ExerciseCheckFailed` whose message starts
    with ``label``: a failure raised without it gets it prepended, and an unexpected error in the check's own code
    (the learner's function returned something the check could not even compare) becomes such a failure too, once
    the learner's function has returned at least once; an error before that is the course's own and propagates.
    The label is kept as ``check.exercise``."""
    if not _LABEL.match(label):
        raise ValueError(f"an exercise label looks like 'Exercise 5.5 (SAC soft target)', not {label!r}")

    def decorate(check: Callable) -> Callable:
        @functools.wraps(check)
        def run(*args: Any, **kwargs: Any) -> Any:
            returns_before = _RETURNS[0]
            try:
                return check(*args, **kwargs)
            except ExerciseCheckFailed as exc:
                if str(exc).startswith(label):
                    raise
                raise ExerciseCheckFailed(f"{label}: {exc}") from exc
            except Exception as exc:
                if _RETURNS[0] == returns_before:     # the learner's code never ran to the end: not its fault
                    raise
                raise ExerciseCheckFailed(
                    f"{label}: the check could not use what your function returned ({type(exc).__name__}: {exc}). "
                    "Compare its type and shape with what the exercise asks for."
                ) from exc

        run.exercise = label
        return run

    return decorate


def call(exercise: str, fn: Callable, *args: Any, **kwargs: Any) -> Any:
    """Call the learner's ``fn``; turn the stub's NotImplementedError and crashes into clear failures."""
    name = getattr(fn, "__name__", "your function")
    try:
        result = fn(*args, **kwargs)
        _RETURNS[0] += 1
        return result
    except NotImplementedError:
        raise ExerciseCheckFailed(
            f"{exercise}: {name} is not implemented yet. Replace `raise NotImplementedError` with your code, "
            "run that cell, then run this check again."
        ) from None
    except ExerciseCheckFailed:
        raise
    except Exception as exc:  # the learner's code crashed: show where, briefly
        raise ExerciseCheckFailed(
            f"{exercise}: {name}{_short_args(args)} raised {type(exc).__name__}: {exc}"
        ) from exc


def fail(exercise: str, message: str) -> None:
    raise ExerciseCheckFailed(f"{exercise}: {message}")


def expect_scalar(exercise: str, what: str, got: Any, expected: float, *, atol: float = 1e-8) -> None:
    """``got`` must be a real number close to ``expected``."""
    if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, float, np.integer, np.floating)) \
            and not (isinstance(got, np.ndarray) and got.shape == ()):
        fail(exercise, f"{what} should be a single number, but it is {type(got).__name__} {_brief(got)}")
    if not np.isfinite(float(got)) or abs(float(got) - expected) > atol:
        fail(exercise, f"{what}: expected {expected:.6g}, got {float(got):.6g}")


def expect_array(exercise: str, what: str, got: Any, expected: np.ndarray, *, kind: str = "f",
                 atol: float = 1e-8) -> None:
    """``got`` must be an ndarray of ``expected``'s shape, of dtype kind ``kind`` ('f' float, 'i' int),
    and close to ``expected``; each failure says which of these it was."""
    expected = np.asarray(expected)
    if not isinstance(got, np.ndarray):
        fail(exercise, f"{what} should be a numpy array of shape {expected.shape}, but it is {type(got).__name__}")
    if got.shape != expected.shape:
        fail(exercise, f"{what} should have shape {expected.shape}, but it has shape {got.shape}")
    if kind == "i" and got.dtype.kind not in "iu":
        fail(exercise, f"{what} should hold integers (action indices), but its dtype is {got.dtype}")
    if kind == "f" and got.dtype.kind not in "fiu":
        fail(exercise, f"{what} should hold numbers, but its dtype is {got.dtype}")
    if kind == "i":
        if not np.array_equal(got, expected):
            fail(exercise, f"{what}: expected {expected.tolist()}, got {got.tolist()}")
        return
    if not np.all(np.isfinite(got)):
        fail(exercise, f"{what} contains NaN or infinite values: {_brief(got)}")
    if not np.allclose(got, expected, atol=atol, rtol=0):
        worst = np.unravel_index(np.argmax(np.abs(got - expected)), expected.shape)
        fail(exercise, f"{what}: expected {_brief(expected)}, got {_brief(got)} "
                       f"(largest error at index {tuple(int(i) for i in worst)})")


def passed(exercise: str, n_cases: int) -> None:
    print(f"\u2714 {exercise}: all {n_cases} checks passed.")


def _brief(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return np.array2string(x, precision=4, threshold=12, suppress_small=True)
    return repr(x)[:80]


def _short_args(args: tuple) -> str:
    return "(" + ", ".join(_brief(a) if not isinstance(a, np.ndarray) else f"array{a.shape}" for a in args) + ")"

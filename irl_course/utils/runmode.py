"""Run modes: the full budget a chapter's prose relies on, or a quick budget for tests.

One environment variable switches every notebook and every training entry point:

    IRL_COURSE_QUICK=1   quick budget (the test suite sets this)
    unset, or 0          full budget (the default: reproduces what the text claims)

Code asks for a budget with ``budget(full=..., quick=...)`` so that both numbers sit side by side
where the reader can see them::

    episodes = budget(full=500, quick=50)
"""

from __future__ import annotations

import os
from typing import TypeVar

QUICK_ENV_VAR = "IRL_COURSE_QUICK"

_FALSE = {"", "0", "false", "no", "off"}
_TRUE = {"1", "true", "yes", "on"}

T = TypeVar("T")


def quick_mode() -> bool:
    """True when ``IRL_COURSE_QUICK`` asks for the quick budget.

    The variable is read on every call, so a notebook can flip it with ``os.environ`` and see the
    change at once. Anything but the usual spellings of true/false is an error rather than a guess.
    """
    value = os.environ.get(QUICK_ENV_VAR, "").strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(
        f"{QUICK_ENV_VAR}={os.environ[QUICK_ENV_VAR]!r} is not understood: use 1 (quick budget) or 0 (full budget)"
    )


def budget(*, full: T, quick: T) -> T:
    """Return ``quick`` in quick mode and ``full`` otherwise."""
    return quick if quick_mode() else full

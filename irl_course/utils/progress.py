"""A small progress bar that prints only when somebody is watching.

It draws on ``stderr`` when that is a terminal or when the code runs inside a Jupyter kernel, and
prints nothing in scripts whose output goes to a file or a CI log. ``IRL_COURSE_PROGRESS=0`` silences
it everywhere, ``IRL_COURSE_PROGRESS=1`` forces it on, and every training entry point also takes
``progress=False``.

    for episode in progress(range(500), desc="Q-learning"):
        ...

    bar = progress(total=steps, desc="DQN")
    bar.update(10); bar.set_postfix(ret=123.4); bar.close()
"""

from __future__ import annotations

import os
import sys
import time
from typing import Iterable, Iterator

PROGRESS_ENV_VAR = "IRL_COURSE_PROGRESS"


def _interactive() -> bool:
    setting = os.environ.get(PROGRESS_ENV_VAR, "").strip().lower()
    if setting in {"0", "false", "no", "off"}:
        return False
    if setting in {"1", "true", "yes", "on"}:
        return True
    if "ipykernel" in sys.modules:  # a Jupyter notebook: the learner is watching
        return True
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


class Progress:
    """Iterate over ``iterable`` (or count ``update`` calls up to ``total``) and draw a bar."""

    def __init__(self, iterable: Iterable | None = None, *, total: int | None = None, desc: str = "",
                 disable: bool | None = None, min_interval: float = 0.2, width: int = 24):
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)  # type: ignore[arg-type]
        self.iterable, self.total, self.desc = iterable, total, desc
        self.enabled = _interactive() if disable is None else not disable
        self.n, self.postfix = 0, ""
        self.min_interval, self.width = min_interval, width
        self._start = self._last = time.perf_counter()
        self._closed = False

    def __iter__(self) -> Iterator:
        if self.iterable is None:
            raise TypeError("this progress bar has no iterable; call update() instead")
        try:
            for item in self.iterable:
                yield item
                self.update(1)
        finally:
            self.close()

    def update(self, n: int = 1) -> None:
        self.n += n
        now = time.perf_counter()
        if self.enabled and now - self._last >= self.min_interval:
            self._last = now
            self._draw(now)

    def set_postfix(self, **values) -> None:
        """Show ``key=value`` pairs after the bar, e.g. the latest episode return."""
        self.postfix = " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items())

    def close(self) -> None:
        if self.enabled and not self._closed:
            self._draw(time.perf_counter())
            sys.stderr.write("\n")
            sys.stderr.flush()
        self._closed = True

    def _draw(self, now: float) -> None:
        elapsed = max(now - self._start, 1e-9)
        rate = self.n / elapsed
        if self.total:
            frac = min(self.n / self.total, 1.0)
            filled = int(frac * self.width)
            eta = (self.total - self.n) / rate if rate > 0 else float("inf")
            text = (f"{self.desc} {frac:4.0%} |{'#' * filled}{' ' * (self.width - filled)}| "
                    f"{self.n}/{self.total} [{elapsed:.0f}s<{eta:.0f}s, {rate:.1f} it/s]")
        else:
            text = f"{self.desc} {self.n} [{elapsed:.0f}s, {rate:.1f} it/s]"
        sys.stderr.write("\r" + text + (" " + self.postfix if self.postfix else ""))
        sys.stderr.flush()


def progress(iterable: Iterable | None = None, **kwargs) -> Progress:
    """Wrap ``iterable`` in a :class:`Progress` bar (see the module docstring)."""
    return Progress(iterable, **kwargs)

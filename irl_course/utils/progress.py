"""Progress bars that draw only when somebody is watching (tqdm's, through ``tqdm.auto``).

A bar draws on ``stderr`` when that is a terminal, and as a Jupyter widget when the code runs inside a notebook
(``tqdm.auto`` picks the widget there); it prints nothing in scripts whose output goes to a file or a CI log.
``IRL_COURSE_PROGRESS=0`` silences it everywhere, ``IRL_COURSE_PROGRESS=1`` forces it on, and every training
entry point also takes ``progress=False``.

    for episode in progress(range(500), desc="Q-learning"):
        ...

    bar = progress(total=steps, desc="DQN")
    bar.update(10); bar.set_postfix(ret=123.4); bar.close()
"""

from __future__ import annotations

import os
import sys
from typing import Iterable

from tqdm.auto import tqdm

PROGRESS_ENV_VAR = "IRL_COURSE_PROGRESS"


def _interactive() -> bool:
    """Whether a bar should draw: the environment variable first, then a notebook kernel or a terminal."""
    setting = os.environ.get(PROGRESS_ENV_VAR, "").strip().lower()
    if setting in {"0", "false", "no", "off"}:
        return False
    if setting in {"1", "true", "yes", "on"}:
        return True
    if "ipykernel" in sys.modules:  # a Jupyter notebook: the learner is watching
        return True
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


class Progress(tqdm):
    """A ``tqdm`` bar over ``iterable`` (or counting ``update`` calls up to ``total``).

    ``disable=None`` (the default) draws only when somebody watches (see the module docstring);
    ``min_interval`` is the least time between two redraws, in seconds.
    """

    def __init__(self, iterable: Iterable | None = None, *, total: int | None = None, desc: str = "",
                 disable: bool | None = None, min_interval: float = 0.2, **kwargs):
        self._draws = _interactive() if disable is None else not disable
        super().__init__(iterable, total=total, desc=desc or None, disable=not self._draws,
                         mininterval=min_interval, dynamic_ncols=True, **kwargs)

    @property
    def enabled(self) -> bool:
        """Whether this bar draws (or drew, once closed)."""
        return self._draws


def progress(iterable: Iterable | None = None, **kwargs) -> Progress:
    """Wrap ``iterable`` in a :class:`Progress` bar (see the module docstring)."""
    return Progress(iterable, **kwargs)

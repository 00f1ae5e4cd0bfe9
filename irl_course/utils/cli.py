"""What the command line calls itself: ``irl-course`` when run as that script, else ``python -m irl_course``."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["program_name"]


def program_name(command: str = "") -> str:
    """The program name as invoked, for ``usage:`` lines and messages, with ``command`` after it.

    ``irl-course`` (the console script pyproject.toml installs) when ``sys.argv[0]`` is that script; otherwise
    ``python -m irl_course``, which is also what a test or a Sphinx build that calls ``main()`` shows.
    """
    name = Path(sys.argv[0] if sys.argv and sys.argv[0] else "").name.lower()
    stem = name.removesuffix(".exe").removesuffix("-script.py")
    prog = "irl-course" if stem == "irl-course" else "python -m irl_course"
    return f"{prog} {command}".strip()

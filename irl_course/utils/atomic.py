"""Writing files so that an interrupted save never leaves a broken one.

Every writer of the package goes through :func:`atomic_write`: the data go to a temporary file in the
same folder, are flushed to disk (``fsync``), and the temporary file is then renamed onto the target
with ``os.replace``, which is atomic on POSIX and Windows. A crash, a ``Ctrl-C`` or a full disk in the
middle of the write leaves the old file exactly as it was (and no temporary file behind; only a process
killed outright, by SIGKILL or a power cut, can leave a hidden ``.NAME.*.tmp`` beside it).

:func:`check_not_an_input` refuses an output path that is one of the command's own input files.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_write", "check_not_an_input", "savez_atomic"]


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_write(path, mode: str = "wb", **open_kwargs) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on a clean exit of the ``with`` block it replaces
    ``path`` (keeping the old file's permissions, or the umask's for a new one); on any exception it is
    deleted and ``path`` is untouched. ``mode`` is ``"wb"`` or ``"w"``; ``open_kwargs`` go to ``open``
    (``newline=""``, ``encoding="utf-8"``). The folder must exist (``FileNotFoundError`` otherwise)."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write writes whole files: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **open_kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        try:
            permissions = path.stat().st_mode & 0o777
        except FileNotFoundError:
            permissions = _default_mode()
        os.chmod(tmp, permissions)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def check_not_an_input(output, *inputs) -> None:
    """Raise ``ValueError`` if ``output`` names the same file as one of ``inputs`` (symlinks and relative
    paths included): writing it would destroy the data the command was reading."""
    out = Path(output)
    for given in inputs:
        if given is None:
            continue
        src = Path(given)
        same = (os.path.samefile(out, src) if out.exists() and src.exists()
                else out.resolve() == src.resolve())
        if same:
            raise ValueError(f"the output {str(output)!r} is the input file {str(given)!r}: writing it would destroy "
                             "the input; choose another output path")


def savez_atomic(path, *, compressed: bool = True, **arrays) -> Path:
    """``np.savez_compressed(path, **arrays)`` (or ``np.savez``) through :func:`atomic_write`; like NumPy,
    appends ``.npz`` to a path without it. Returns the path written."""
    import numpy as np

    path = Path(path)
    path = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
    with atomic_write(path) as f:
        (np.savez_compressed if compressed else np.savez)(f, **arrays)
    return path

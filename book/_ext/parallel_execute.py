"""Sphinx extension: execute the chapters that the jupyter-cache lacks in parallel, before Sphinx reads them.

myst-nb's "cache" mode executes a notebook when Sphinx reads it, one after another (and ``sphinx -j`` would not
help: its read chunks hold ~20 documents each, so all chapters land in one or two chunks). The chapters are
independent and mostly single-threaded, so here every chapter whose executed copy is missing from the cache is
run first, ``irl_course_execution_jobs`` at a time (``IRL_COURSE_BOOK_JOBS``; default: the CPU count), longest
first (the previous run's time from the cache, else the notebook's size), and stored in the cache exactly as
myst-nb stores it (same call, same working directory, same timeout). myst-nb then finds every chapter cached
and only renders it. A chapter that fails here fails the build, with its traceback, once the others are done.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path, PurePosixPath

import nbformat
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.util import logging

logger = logging.getLogger(__name__)


def _jobs(app: Sphinx) -> int:
    value = app.config.irl_course_execution_jobs
    return max(1, int(value) if value else (os.cpu_count() or 1))


def _to_execute(app: Sphinx, env, docnames, cache) -> list[tuple[str, Path, nbformat.NotebookNode]]:
    """The notebooks among ``docnames`` that myst-nb would execute in cache mode and the cache lacks."""
    if app.config.nb_execution_mode != "cache":
        return []
    stale = []
    for docname in sorted(docnames):
        path = Path(env.doc2path(docname))
        if path.suffix != ".ipynb":
            continue
        if any(PurePosixPath(path.as_posix()).match(p) for p in app.config.nb_execution_excludepatterns):
            continue
        nb = nbformat.reads(path.read_text(encoding="utf-8"), as_version=4)  # as myst-nb reads it
        if nb.metadata.get("mystnb", {}).get("execution_mode", "cache") != "cache":
            continue
        try:
            cache.match_cache_notebook(nb)
        except KeyError:
            stale.append((docname, path, nb))
    return stale


def _previous_seconds(cache) -> dict[str, float]:
    seconds = {}
    for record in sorted(cache.list_cache_records(), key=lambda r: r.created):
        if (data := record.data or {}).get("execution_seconds") is not None:
            seconds[record.uri] = float(data["execution_seconds"])
    return seconds


def execute_missing(app: Sphinx, env, docnames) -> None:
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from jupyter_cache.cache.db import NbProjectRecord
    from jupyter_cache.executors.utils import single_nb_execution

    cache_path = app.config.nb_execution_cache_path or str(Path(app.outdir).parent / ".jupyter_cache")
    cache = get_cache(cache_path)
    stale = _to_execute(app, env, docnames, cache)
    jobs = min(_jobs(app), len(stale))
    if jobs < 2:
        return  # nothing to gain: myst-nb executes the one chapter (or none) as it reads it
    previous = _previous_seconds(cache)
    stale.sort(key=lambda item: -previous.get(str(item[1].absolute()), 1e6 + item[1].stat().st_size))
    logger.info(f"[parallel_execute] executing {len(stale)} notebooks, {jobs} at a time: "
                + ", ".join(d for d, _, _ in stale))

    def run(item):
        docname, path, nb = item
        result = single_nb_execution(nb, cwd=str(path.parent), allow_errors=app.config.nb_execution_allow_errors,
                                     timeout=app.config.nb_execution_timeout, meta_override=True)
        return docname, path, nb, result

    failed = []
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=jobs) as pool:  # threads suffice: each notebook runs in its own kernel
        for future in as_completed([pool.submit(run, item) for item in stale]):
            docname, path, nb, result = future.result()
            if result.err is not None:
                failed.append(f"{docname}: {result.err.__class__.__name__}\n{result.exc_string}")
                logger.warning(f"[parallel_execute] {docname} failed after {result.time:.1f} s")
                continue
            stage = cache.add_nb_to_project(str(path))  # the records myst-nb itself writes
            NbProjectRecord.remove_tracebacks([stage.pk], cache.db)
            cache.cache_notebook_bundle(CacheBundleIn(nb, stage.uri, data={"execution_seconds": result.time}),
                                        check_validity=False, overwrite=True)
            logger.info(f"[parallel_execute] {docname}: executed in {result.time:.1f} s")
    logger.info(f"[parallel_execute] {len(stale)} notebooks in {time.perf_counter() - start:.1f} s")
    if failed and app.config.nb_execution_raise_on_error:
        raise ExtensionError("notebooks failed to execute:\n" + "\n".join(failed))


def setup(app: Sphinx):
    app.add_config_value("irl_course_execution_jobs", os.environ.get("IRL_COURSE_BOOK_JOBS", ""), "", [str, int])
    app.connect("env-before-read-docs", execute_missing)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

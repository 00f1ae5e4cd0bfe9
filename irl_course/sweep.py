"""Seed x setting sweeps: run a grid of trials, one JSON-lines record each, resumable, serial or in parallel.

A spec (a dict, or a JSON / TOML file) names a target function and the grid it runs on::

    {"target": "irl_course.some_module:train_and_evaluate",   # "module:function", importable
     "settings": {"method": ["dqn", "ppo"], "lr": [1e-3, 3e-4]},  # cartesian product; a scalar is one value
     "seeds": 5}                                                   # an int n (seeds 0..n-1) or a list of ints

The target is called as ``target(**settings, seed=seed)`` and returns a JSON-able dict of results (numpy
scalars and arrays are converted). ``{"grids": [grid, grid, ...]}`` runs several grids in one sweep (each
grid may set its own target, settings and seeds; keys set at the top level are the defaults), e.g. one grid
per algorithm when the algorithms take different settings.

    records = sweep("spec.json", out="results.jsonl", workers=2)
    rows = aggregate(records, by=["method"], metric="success")
    print(format_table(rows))

Each trial gets one record in ``out``:

=============  ==========================================================================================
``trial_id``   16 hex digits of SHA-256 over (target, settings, seed): stable across runs and machines
``target``     ``"module:function"``
``settings``   the trial's keyword settings (the seed not included)
``seed``       int
``status``     ``"ok"`` or ``"failed"``
``result``     the target's dict (``null`` when failed)
``error``      the traceback of the last failed attempt (``null`` when ok)
``attempts``   1, or 2 when the first attempt failed (``first_error`` then holds its traceback)
``wall_s``     wall-clock seconds of the attempt recorded; ``cpu_s`` its process CPU seconds
``versions``   python, numpy, torch, irl_course (and ray when it ran the trial)
``host``       hostname and process id that ran it, ``finished`` the UTC time it ended, ``backend``
=============  ==========================================================================================

Why it is built this way:

- **Resumable.** A rerun reads ``out`` first and skips every trial already recorded ``ok``; trials recorded
  ``failed`` run again. Records are only ever appended, and only by the parent process (workers return
  their record; the parent writes, flushes and fsyncs it), so a killed sweep loses at most the trials
  that were running. A torn last line is ignored on reading. An advisory lock stops two sweeps writing
  to one file at once.
- **Failures never stop the sweep.** An exception in a trial is caught where it runs; the trial is retried
  once and, if it fails again, recorded with its traceback. A worker process that dies (segfault,
  out-of-memory kill) counts as a failed attempt of the trials running in the pool at that moment (the
  pool cannot say which one crashed), and the pool is rebuilt.
- **Backends.** ``"serial"`` runs trials in this process; ``"process"`` in a local
  ``concurrent.futures.ProcessPoolExecutor`` (spawned workers, one ``OMP_NUM_THREADS`` share of the cores
  each); ``"ray"`` as Ray core tasks (``pip install -e .[scale]``), on a local Ray or, with ``address``, on
  an existing cluster (``ray.init(address=...)``), so the same command scales out unchanged. ``"auto"``
  picks Ray when it is importable and ``address`` is given or ``workers > 1``, else the process pool when
  ``workers > 1``, else serial. ``workers=None`` means the cores this process may use.
- **Aggregates** follow Agarwal et al. (2021, rliable): the interquartile mean (the mean of the middle 50%
  of the runs, ``scipy.stats.trim_mean(x, 0.25)``) is robust to a few outlier seeds where the mean is not;
  both come with a seeded percentile-bootstrap 95% interval (:func:`irl_course.utils.stats.bootstrap_ci`, on
  ``scipy.stats.bootstrap``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime
import hashlib
import importlib
import importlib.util
import itertools
import json
import math
import multiprocessing
import os
import platform
import sys
import time
import traceback
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from irl_course.utils.progress import Progress
from irl_course.utils.stats import bootstrap_ci, mean_and_iqm
from irl_course.utils.tables import markdown_table

__all__ = ["aggregate", "expand", "format_table", "load_records", "load_spec", "main", "sweep", "trial_id"]

BACKENDS = ("auto", "serial", "process", "ray")
MAX_ATTEMPTS = 2  # the first try and one retry
SPEC_KEYS = {"target", "settings", "seeds", "grids", "name"}
_ERROR_CHARS = 8000  # keep the tail of a long traceback


# --------------------------------------------------------------------------------------------------- spec

class SpecError(ValueError):
    """A sweep spec that cannot be run (unknown keys, a target that does not import, bad seeds)."""


def load_spec(spec: Mapping | str | os.PathLike) -> dict:
    """A spec as a dict: a mapping is copied, a ``.json`` / ``.toml`` path is read."""
    if isinstance(spec, Mapping):
        return dict(spec)
    path = Path(spec)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SpecError(f"cannot read spec {path}: {exc}") from exc
    if path.suffix.lower() == ".toml":
        try:
            import tomllib
        except ImportError:  # Python 3.10
            try:
                import tomli as tomllib  # type: ignore[no-redef]
            except ImportError as exc:
                raise SpecError("TOML specs need Python >= 3.11 or the tomli package; use JSON") from exc
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SpecError(f"{path}: {exc}") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SpecError(f"{path}: {exc}") from exc


def trial_id(target: str, settings: Mapping, seed: int) -> str:
    """16 hex digits of SHA-256 over the canonical JSON of (target, settings, seed)."""
    canonical = json.dumps({"target": target, "settings": settings, "seed": seed}, sort_keys=True,
                           separators=(",", ":"), default=_json_default)
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def _seeds(value) -> list[int]:
    if isinstance(value, bool):
        raise SpecError(f"seeds must be an int or a list of ints, got {value!r}")
    if isinstance(value, int):
        if value < 1:
            raise SpecError(f"seeds = {value}: need at least one seed")
        return list(range(value))
    if isinstance(value, (list, tuple)) and value and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        return list(value)
    raise SpecError(f"seeds must be an int n (seeds 0..n-1) or a non-empty list of ints, got {value!r}")


def expand(spec: Mapping | str | os.PathLike) -> list[dict]:
    """The spec's trials in grid order: settings combinations (first key slowest), each over the seeds.

    Each trial is ``{"trial_id", "target", "settings", "seed"}``; a trial that two grids both list is kept once.
    """
    spec = load_spec(spec)
    unknown = set(spec) - SPEC_KEYS
    if unknown:
        raise SpecError(f"unknown spec key(s) {sorted(unknown)}; a spec has {sorted(SPEC_KEYS)}")
    defaults = {k: v for k, v in spec.items() if k not in ("grids", "name")}
    grids = spec.get("grids") or [{}]
    if not isinstance(grids, list) or not all(isinstance(g, Mapping) for g in grids):
        raise SpecError("grids must be a list of tables / objects")
    trials, seen = [], set()
    for number, grid in enumerate(grids):
        bad = set(grid) - {"target", "settings", "seeds", "name"}
        if bad:
            raise SpecError(f"grid {number}: unknown key(s) {sorted(bad)}")
        merged = {**defaults, **grid}
        target = merged.get("target")
        if not isinstance(target, str) or ":" not in target:
            raise SpecError(f"grid {number}: target must be 'module:function', got {target!r}")
        settings = merged.get("settings") or {}
        if not isinstance(settings, Mapping):
            raise SpecError(f"grid {number}: settings must be a table / object of lists")
        if "seed" in settings:
            raise SpecError(f"grid {number}: 'seed' is not a setting; list seeds under 'seeds'")
        seeds = _seeds(merged.get("seeds", 1))
        names = list(settings)
        values = [v if isinstance(v, (list, tuple)) else [v] for v in settings.values()]
        for name, options in zip(names, values):
            if not options:
                raise SpecError(f"grid {number}: setting {name!r} has no values")
        for combo in itertools.product(*values):
            chosen = dict(zip(names, combo))
            for seed in seeds:
                tid = trial_id(target, chosen, seed)
                if tid not in seen:
                    seen.add(tid)
                    trials.append({"trial_id": tid, "target": target, "settings": chosen, "seed": seed})
    return trials


def _resolve(target: str):
    module_name, _, function_name = target.partition(":")
    module = importlib.import_module(module_name)
    function = module
    for part in function_name.split("."):
        function = getattr(function, part)
    if not callable(function):
        raise TypeError(f"{target} is not callable")
    return function


# --------------------------------------------------------------------------------------------- one trial

def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"a {type(value).__name__} is not JSON-able")


def _version(distribution: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


@lru_cache(maxsize=1)
def _versions() -> dict:
    import irl_course

    found = {"python": platform.python_version(), "numpy": np.__version__,
             "torch": _version("torch"), "irl_course": getattr(irl_course, "__version__", None)}
    if "ray" in sys.modules:
        found["ray"] = _version("ray")
    return found


def _run_trial(task: dict) -> dict:
    """Run one attempt of one trial wherever it is sent; never raises (the error goes into the record)."""
    for entry in task.get("sys_path", ()):  # so a Ray worker finds the modules the driver found
        if entry not in sys.path:
            sys.path.append(entry)
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    try:
        function = _resolve(task["target"])
        result = function(**task["settings"], seed=task["seed"])
        if not isinstance(result, Mapping):
            raise TypeError(f"{task['target']} returned a {type(result).__name__}; a trial returns a dict")
        result = json.loads(json.dumps(dict(result), default=_json_default, allow_nan=True))
        status, error = "ok", None
    except BaseException as exc:  # noqa: BLE001 - a trial may fail in any way; the sweep goes on
        if isinstance(exc, KeyboardInterrupt):
            raise
        status, result = "failed", None
        error = "".join(traceback.format_exception(exc))[-_ERROR_CHARS:]
    return {"status": status, "result": result, "error": error,
            "wall_s": round(time.perf_counter() - start_wall, 6), "cpu_s": round(time.process_time() - start_cpu, 6),
            "versions": dict(_versions()), "host": f"{platform.node()}:{os.getpid()}",
            "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def _pool_initializer(threads: int) -> None:
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(name, str(threads))


# ------------------------------------------------------------------------------------------------ records

def load_records(path: str | os.PathLike, *, latest: bool = True) -> list[dict]:
    """The records in a JSON-lines file; torn or blank lines are skipped.

    ``latest=True`` keeps one record per trial id: its last ``ok`` record, else its last record (a rerun
    appends, so a trial that failed and then succeeded has both). ``latest=False`` returns every line.
    """
    path = Path(path)
    if not path.exists():
        return []
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a JSON-lines records file")
    records = []
    with path.open() as handle:
        for line in handle:
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a killed sweep
            if isinstance(record, dict) and "trial_id" in record:
                records.append(record)
    if not latest:
        return records
    chosen: dict[str, dict] = {}
    for record in records:
        previous = chosen.get(record["trial_id"])
        if previous is None or record.get("status") == "ok" or previous.get("status") != "ok":
            chosen[record["trial_id"]] = record
    return list(chosen.values())


class _Writer:
    """Appends records to ``path``: one line each, flushed and fsynced, under an advisory lock."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.handle = path.open("a+")
        try:
            import fcntl

            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # not POSIX: no lock
            pass
        except OSError as exc:
            self.handle.close()
            raise RuntimeError(f"{path} is being written by another sweep") from exc
        self.handle.seek(0, os.SEEK_END)
        if self.handle.tell() > 0:  # a torn last line (a killed sweep) must not swallow the next record
            self.handle.seek(self.handle.tell() - 1)
            last = self.handle.read(1)
            self.handle.seek(0, os.SEEK_END)
            if last != "\n":
                self.handle.write("\n")

    def write(self, record: dict) -> None:
        self.handle.write(json.dumps(record, default=_json_default) + "\n")
        self.handle.flush()
        os.fsync(self.handle.fileno())

    def close(self) -> None:
        self.handle.close()


# -------------------------------------------------------------------------------------------------- sweep

def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _ray_importable() -> bool:
    if sys.modules.get("ray") is not None:
        return True
    try:
        return importlib.util.find_spec("ray") is not None
    except (ImportError, ValueError):
        return False


def _choose_backend(backend: str, address: str | None, workers: int) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        if _ray_importable() and (address or workers > 1):
            return "ray"
        if address:
            raise ImportError(f"address={address!r} needs Ray: pip install -e .[scale]")
        return "process" if workers > 1 else "serial"
    if address and backend != "ray":
        raise ValueError(f"address is for the Ray backend, not {backend!r}")
    return backend


def sweep(spec: Mapping | str | os.PathLike, *, out: str | os.PathLike, backend: str = "auto",
          address: str | None = None, workers: int | None = None, progress: bool = True) -> list[dict]:
    """Run every trial of ``spec`` not yet recorded ``ok`` in ``out``; return the records of all its trials.

    Parameters
    ----------
    spec : a dict, or a path to a ``.json`` / ``.toml`` file (see the module docstring)
    out : the JSON-lines file records are appended to; rerunning with the same file resumes
    backend : ``"auto"``, ``"serial"``, ``"process"`` or ``"ray"``
    address : a Ray cluster address (``"auto"``, ``"ray://host:10001"``, ...); implies the Ray backend
    workers : parallel trials (default: the cores this process may use); for Ray, the local Ray's CPUs
    progress : a progress bar (drawn only when somebody watches) and a line on stderr per failed trial

    Returns the records in grid order (``load_records(out)`` reads them back), one per trial.
    """
    trials = expand(spec)
    for target in sorted({t["target"] for t in trials}):  # fail fast on a typo, before anything runs
        try:
            _resolve(target)
        except Exception as exc:  # noqa: BLE001
            raise SpecError(f"cannot import target {target}: {exc!r}") from exc
    out = Path(out)
    _check_records_file(out)
    done = {r["trial_id"]: r for r in load_records(out) if r.get("status") == "ok"}
    todo = [t for t in trials if t["trial_id"] not in done]
    workers = _cores() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    chosen = _choose_backend(backend, address, min(workers, max(len(todo), 1)) if not address else workers)
    finished: dict[str, dict] = {}
    if todo:
        writer = _Writer(out)
        bar = Progress(total=len(todo), desc=f"sweep ({chosen})", disable=None if progress else True)
        counts = {"ok": 0, "failed": 0, "skipped": len(trials) - len(todo)}
        bar.set_postfix(**counts)

        def record(task: dict, attempt: dict, attempts: int, first_error: str | None) -> None:
            rec = {"trial_id": task["trial_id"], "target": task["target"], "settings": task["settings"],
                   "seed": task["seed"], **attempt, "attempts": attempts, "backend": chosen}
            if first_error is not None and attempt["status"] == "ok":
                rec["first_error"] = first_error
            writer.write(rec)
            finished[task["trial_id"]] = rec
            counts[rec["status"]] += 1
            if rec["status"] == "failed" and progress:
                last = (rec["error"] or "").strip().splitlines()[-1:] or ["?"]
                sys.stderr.write(f"\ntrial {rec['trial_id']} {rec['settings']} seed {rec['seed']} failed "
                                 f"{attempts} time(s): {last[0]}\n")
            bar.set_postfix(**counts)
            bar.update(1)

        runner = {"serial": _run_serial, "process": _run_process, "ray": _run_ray}[chosen]
        try:
            runner(todo, record, workers=workers, address=address)
        finally:
            bar.close()
            writer.close()
    return [finished.get(t["trial_id"]) or done[t["trial_id"]] for t in trials
            if t["trial_id"] in finished or t["trial_id"] in done]


def _check_records_file(out: Path) -> None:
    """Refuse, before anything runs, an ``out`` that is a folder or a file of something other than records."""
    if out.is_dir():
        raise ValueError(f"{out} is a folder; records go to a JSON-lines file, e.g. {out / 'results.jsonl'}")
    if out.is_file() and out.stat().st_size > 0:
        with out.open("rb") as handle:
            first = next((line for line in handle if line.strip()), b"")
        if not first.lstrip().startswith(b'{"trial_id"'):
            raise ValueError(f"{out} is not a sweep records file (its first line is no record); appending would "
                             "mix records into it: give a new file or one a sweep wrote")


def _task(trial: dict) -> dict:
    return {**trial, "sys_path": [p for p in sys.path if p]}


class _Attempts:
    """The retry rule shared by the backends: a failed attempt is retried until MAX_ATTEMPTS, then recorded."""

    def __init__(self, record):
        self.record, self.count, self.first_error = record, {}, {}

    def done(self, task: dict, attempt: dict) -> bool:
        """Book one attempt; True when the trial is finished (recorded), False when it must run again."""
        tid = task["trial_id"]
        self.count[tid] = self.count.get(tid, 0) + 1
        if attempt["status"] != "ok" and self.count[tid] < MAX_ATTEMPTS:
            self.first_error[tid] = attempt["error"]
            return False
        self.record(task, attempt, self.count[tid], self.first_error.get(tid))
        return True


def _crash(error: BaseException | str) -> dict:
    text = error if isinstance(error, str) else "".join(traceback.format_exception(error))[-_ERROR_CHARS:]
    return {"status": "failed", "result": None, "error": text, "wall_s": None, "cpu_s": None,
            "versions": dict(_versions()), "host": None,
            "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def _run_serial(todo: list[dict], record, **_) -> None:
    book = _Attempts(record)
    for trial in todo:
        task = _task(trial)
        while not book.done(task, _run_trial(task)):
            pass


def _run_process(todo: list[dict], record, *, workers: int, **_) -> None:
    book = _Attempts(record)
    workers = min(workers, len(todo))
    threads = max(1, _cores() // workers)
    context = multiprocessing.get_context("spawn")  # no forked torch / OpenMP state; the same on every OS

    def new_pool():
        return cf.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                      initializer=_pool_initializer, initargs=(threads,))

    queue = [_task(t) for t in todo]
    queue.reverse()  # pop() from the end keeps grid order
    pool, running = new_pool(), {}
    try:
        while queue or running:
            while queue and len(running) < workers:  # at most `workers` in flight: a crash hits only those
                task = queue.pop()
                running[pool.submit(_run_trial, task)] = task
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            broken = False
            for future in finished:
                task = running.pop(future)
                try:
                    attempt = future.result()
                except cf.process.BrokenProcessPool as exc:
                    broken = True
                    attempt = _crash(f"worker process died while this trial ran (it, or a trial running beside "
                                     f"it, crashed the process pool): {exc!r}")
                except Exception as exc:  # noqa: BLE001 - e.g. a task that cannot be pickled
                    attempt = _crash(exc)
                if not book.done(task, attempt):
                    queue.append(task)
            if broken:
                for future, task in list(running.items()):  # they broke with the pool too
                    running.pop(future)
                    if not book.done(task, _crash("worker process died while this trial ran (it, or a trial "
                                                  "running beside it, crashed the process pool)")):
                        queue.append(task)
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(todo: list[dict], record, *, workers: int, address: str | None, **_) -> None:
    try:
        import ray
    except ImportError as exc:
        raise ImportError("the Ray backend needs Ray: pip install -e .[scale]") from exc
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    # max_retries=0: a crashed worker is one failed attempt here, as in the other backends
    remote = ray.remote(num_cpus=1, max_retries=0)(_run_trial)
    book = _Attempts(record)
    running = {}
    try:
        for trial in todo:
            task = _task(trial)
            running[remote.remote(task)] = task
        while running:
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                task = running.pop(ref)
                try:
                    attempt = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - WorkerCrashedError, RayTaskError, ...
                    attempt = _crash(exc)
                attempt.setdefault("versions", {})["ray"] = ray.__version__
                if not book.done(task, attempt):
                    running[remote.remote(task)] = task
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()


# -------------------------------------------------------------------------------------------- aggregation

def _lookup(record: Mapping, key: str):
    """A setting, a top-level field (``seed``, ``target``) or a dotted path into the result."""
    if key in record.get("settings", {}):
        return record["settings"][key]
    if key in record:
        return record[key]
    value: Any = record.get("result") or {}
    for part in key.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def aggregate(records: Iterable[Mapping] | str | os.PathLike, by: Sequence[str] | str = (), metric: str = "",
              *, ci: float = 0.95, n_boot: int = 2000, seed: int = 0) -> list[dict]:
    """Group the ``ok`` records by ``by`` and summarise ``metric`` over each group's trials (its seeds).

    ``metric`` is a key of the result (dotted for nested dicts, ``"eval.mean"``); booleans count as 0 / 1.
    ``by`` names settings (or ``target`` / ``seed``). ``records`` may be a JSON-lines path; records are
    deduplicated by trial id first (see :func:`load_records`).

    Each row: the ``by`` values, ``metric``, ``n`` (trials with a finite value), ``failed`` (trials of the
    group recorded failed or without the metric), ``mean``, ``ci_low`` / ``ci_high`` (a seeded percentile
    bootstrap of the mean, ``n_boot`` resamples), ``iqm`` (interquartile mean, rliable's
    ``trim_mean(x, 0.25)``) with ``iqm_low`` / ``iqm_high`` from the same resamples, ``std`` and ``median``.
    Rows come in the order their groups first appear.
    """
    if not metric:
        raise ValueError("aggregate needs a metric, e.g. metric='success'")
    by = [by] if isinstance(by, str) else list(by)
    if isinstance(records, (str, os.PathLike)):
        records = load_records(records)
    else:
        unique: dict[str, Mapping] = {}
        for rec in records:
            tid = rec.get("trial_id", id(rec))
            if tid not in unique or rec.get("status") == "ok" or unique[tid].get("status") != "ok":
                unique[tid] = rec
        records = list(unique.values())
    groups: dict[tuple, dict] = {}
    for rec in records:
        key = tuple(json.dumps(_lookup(rec, b), sort_keys=True, default=str) for b in by)
        group = groups.setdefault(key, {"labels": {b: _lookup(rec, b) for b in by}, "values": [], "failed": 0})
        value = _lookup(rec, metric) if rec.get("status") == "ok" else None
        if isinstance(value, bool):
            value = float(value)
        if isinstance(value, (int, float)) and math.isfinite(value):
            group["values"].append(float(value))
        else:
            group["failed"] += 1
    if n_boot < 1:
        raise ValueError(f"n_boot must be a positive number of bootstrap resamples, got {n_boot}")
    _check_keys(records, by, metric)
    rows = []
    for group in groups.values():
        x = np.asarray(group["values"], dtype=float)
        row = {**group["labels"], "metric": metric, "n": int(x.size), "failed": group["failed"]}
        if x.size == 0:
            row.update(mean=None, ci_low=None, ci_high=None, iqm=None, iqm_low=None, iqm_high=None,
                       std=None, median=None)
        else:
            (mean, iqm), low, high = bootstrap_ci(x, mean_and_iqm, n_resamples=n_boot, level=ci, seed=seed)
            row.update(mean=float(mean), ci_low=float(low[0]), ci_high=float(high[0]),
                       iqm=float(iqm), iqm_low=float(low[1]), iqm_high=float(high[1]),
                       std=float(x.std(ddof=1)) if x.size > 1 else 0.0, median=float(np.median(x)))
        rows.append(row)
    return rows


def _result_keys(value: Any, prefix: str = "") -> list[str]:
    """The dotted keys of a result dict (``eval.mean`` for nested dicts)."""
    if not isinstance(value, Mapping):
        return []
    keys = []
    for key, inner in value.items():
        keys.append(prefix + str(key))
        keys += _result_keys(inner, f"{prefix}{key}.")
    return keys


def _check_keys(records: Sequence[Mapping], by: Sequence[str], metric: str) -> None:
    """Refuse a ``by`` key or a ``metric`` that no record has (a typo would give a table of nothing)."""
    ok = [r for r in records if r.get("status") == "ok"]
    if not ok:
        return  # nothing recorded ok: every group shows its failures, whatever the keys
    settings = sorted({k for r in records for k in r.get("settings", {})})
    results = sorted({k for r in ok for k in _result_keys(r.get("result"))})
    for key in by:
        if not any(_lookup(r, key) is not None for r in records):
            raise ValueError(f"--by {key}: no record has it; the settings are {', '.join(settings) or '(none)'}"
                             " (or group by seed or target)")
    found = [_lookup(r, metric) for r in ok]
    if all(v is None for v in found):
        raise ValueError(f"--metric {metric}: no result has it; the results have {', '.join(results) or '(none)'}")
    if not any(isinstance(v, (int, float)) for v in found):
        raise ValueError(f"--metric {metric}: no result holds a number there (a "
                         f"{type(next(v for v in found if v is not None)).__name__}); give a numeric key")


def _fmt(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def format_table(rows: Sequence[Mapping], *, ci: float = 0.95) -> str:
    """A markdown table of :func:`aggregate` rows: the group columns, n, mean [CI], IQM [CI], failed."""
    if not rows:
        return "(no records)"
    fixed = {"metric", "n", "failed", "mean", "ci_low", "ci_high", "iqm", "iqm_low", "iqm_high", "std", "median"}
    labels = [k for k in rows[0] if k not in fixed]
    metric = rows[0].get("metric", "")
    pct = f"{100 * ci:g}%"
    header = [*labels, "n", f"{metric} mean [{pct} CI]", f"IQM [{pct} CI]", "failed"]
    cells = []
    for row in rows:
        mean = (f"{_fmt(row['mean'])} [{_fmt(row['ci_low'])}, {_fmt(row['ci_high'])}]"
                if row["mean"] is not None else "–")
        iqm = (f"{_fmt(row['iqm'])} [{_fmt(row['iqm_low'])}, {_fmt(row['iqm_high'])}]"
               if row["iqm"] is not None else "–")
        cells.append([_fmt(row[k]) for k in labels] + [str(row["n"]), mean, iqm, str(row["failed"])])
    return markdown_table(header, cells)


# ------------------------------------------------------------------------------------------- command line

def main(argv: Sequence[str] | None = None) -> int:
    """``sweep SPEC --out FILE [...]`` or ``sweep-table FILE --by KEY --metric KEY`` (``python -m irl_course``).

    ``sweep`` exits 0 when every trial of the spec is recorded ok, 1 when some failed (rerun to retry them),
    2 for a spec or argument error (one line on stderr, nothing written). ``sweep-table`` exits 2 for a file
    that is missing or holds no records, ``--n-boot`` below 1, or a ``--by`` / ``--metric`` no record has.
    """
    from irl_course.utils.cli import program_name

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog=program_name(), description="seed x setting sweeps")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("sweep", help="run a sweep spec (JSON or TOML), appending one JSON line per trial",
                         description=__doc__.split("\n\n")[0])
    run.add_argument("spec", metavar="SPEC", help="a .json or .toml sweep spec")
    run.add_argument("--out", required=True,
                     help="JSON-lines records file, in a folder that exists; rerunning with it resumes")
    run.add_argument("--backend", choices=BACKENDS, default="auto")
    run.add_argument("--address", default=None, help="join an existing Ray cluster (ray.init(address=...))")
    run.add_argument("--workers", type=int, default=None, help="parallel trials (default: the cores available)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar or per-failure lines")
    table = sub.add_parser("sweep-table", help="a markdown table of mean, 95%% bootstrap CI and IQM by group",
                           description="Group a sweep's ok records and print mean [95% CI] and IQM [95% CI] of "
                                       "a metric per group (a seeded percentile bootstrap over the seeds).")
    table.add_argument("records", metavar="RESULTS", help="a JSON-lines file written by `sweep`")
    table.add_argument("--by", nargs="+", default=[], help="settings to group by (space- or comma-separated)")
    table.add_argument("--metric", required=True, help="a result key (dotted for nested dicts)")
    table.add_argument("--n-boot", type=int, default=2000, help="bootstrap resamples (default 2000)")
    table.add_argument("--seed", type=int, default=0, help="the bootstrap's seed")
    table.add_argument("--json", action="store_true", help="print the rows as JSON lines instead")
    args = parser.parse_args(argv)
    prog = program_name(args.command)

    def fail(message: str) -> int:
        print(f"{prog}: error: " + " ".join(message.split()), file=sys.stderr)  # one line
        return 2

    if args.command == "sweep-table":
        path = Path(args.records)
        if not path.exists():
            return fail(f"no such file {args.records}")
        if args.n_boot < 1:
            return fail(f"--n-boot {args.n_boot}: give a positive number of bootstrap resamples")
        by = [b for item in args.by for b in item.split(",") if b]
        try:
            records = load_records(path)
            if not records:
                return fail(f"{args.records} holds no sweep records (one JSON line per trial, as `sweep` writes)")
            rows = aggregate(records, by=by, metric=args.metric, n_boot=args.n_boot, seed=args.seed)
        except (OSError, UnicodeDecodeError) as exc:
            return fail(f"cannot read {args.records}: {exc}")
        except ValueError as exc:
            return fail(str(exc))
        if args.json:
            for row in rows:
                print(json.dumps(row))
        else:
            print(format_table(rows))
        return 0
    folder = Path(args.out).parent
    if not folder.is_dir():
        return fail(f"--out {args.out}: the folder {str(folder)!r} does not exist")
    try:
        records = sweep(args.spec, out=args.out, backend=args.backend, address=args.address,
                        workers=args.workers, progress=not args.no_progress)
    except (SpecError, ValueError, ImportError, RuntimeError) as exc:
        return fail(str(exc))
    failed = [r for r in records if r["status"] != "ok"]
    print(f"{len(records)} trial(s): {len(records) - len(failed)} ok, {len(failed)} failed; records in {args.out}")
    for rec in failed:
        last = (rec.get("error") or "").strip().splitlines()[-1:] or ["?"]
        print(f"  failed: {rec['trial_id']} {rec['settings']} seed {rec['seed']}: {last[0]}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

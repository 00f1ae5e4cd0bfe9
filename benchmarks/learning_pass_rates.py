"""Measure how often each learning test passes, over seed offsets and CPU-kernel / thread variants.

A learning test (``@pytest.mark.learning``) asserts what holds for an algorithm over several seeds. This script
reruns all of them with ``IRL_COURSE_TEST_SEED_OFFSET`` = 0, 1, ... (each offset gives every test new seeds)
and under the variants that change torch's floating-point path on one machine:

    base         the machine's defaults
    generic      ATEN_CPU_CAPABILITY=default (no vector kernels)
    avx2         ATEN_CPU_CAPABILITY=avx2 (only where the CPU has AVX2)
    one-thread   OMP_NUM_THREADS=1

It prints one JSON line per (test, variant) with the test's pass count, and one per test with the pass rate
of the single runs inside it (the values each ``assert_k_of_n`` saw), from which the chance of the k-of-n rule
failing follows. Usage::

    python -m benchmarks.learning_pass_rates --offsets 0-9 --variants base generic one-thread
    python -m benchmarks.learning_pass_rates --offsets 0-11 --spread     # 12 offsets, 3 under each variant
    python -m benchmarks.learning_pass_rates --offsets 0-2 -k "sac or ppo"
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

VARIANTS = {
    "base": {},
    "generic": {"ATEN_CPU_CAPABILITY": "default"},
    "avx2": {"ATEN_CPU_CAPABILITY": "avx2"},
    "one-thread": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
}


def cpu_has(flag: str) -> bool:
    try:
        return any(flag in line.split() for line in open("/proc/cpuinfo") if line.startswith("flags"))
    except OSError:
        return False


def parse_offsets(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def run_once(variant: str, offset: int, record: Path, keyword: str | None, paths: list[str]) -> dict[str, bool]:
    """One pytest run of the learning tests; returns {test id: passed} (skipped tests are left out)."""
    env = {**os.environ, **VARIANTS[variant], "IRL_COURSE_QUICK": "1", "IRL_COURSE_PROGRESS": "0",
           "IRL_COURSE_TEST_SEED_OFFSET": str(offset), "IRL_COURSE_TEST_RECORD": str(record),
           "IRL_COURSE_PORTABLE": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "junit.xml"
        cmd = [sys.executable, "-m", "pytest", *paths, "-m", "learning", "-q", "-p", "no:cacheprovider",
               f"--junitxml={xml}"] + (["-k", keyword] if keyword else [])
        subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        results = {}
        for case in ET.parse(xml).getroot().iter("testcase"):
            if any(child.tag == "skipped" for child in case):
                continue
            test = f"{case.get('classname')}::{case.get('name')}"
            results[test] = not any(child.tag in ("failure", "error") for child in case)
        return results


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--offsets", default="0-9", help="seed offsets, e.g. 0-9 or 0,3,5 (default 0-9)")
    parser.add_argument("--variants", nargs="+", default=["base", "generic", "avx2", "one-thread"],
                        choices=sorted(VARIANTS))
    parser.add_argument("-k", dest="keyword", help="pytest -k expression to select some learning tests")
    parser.add_argument("--spread", action="store_true",
                        help="run each offset under one variant, taking the variants in turn (cheaper than all pairs)")
    parser.add_argument("--record", type=Path, help="keep the per-run records (JSON lines) in this file")
    parser.add_argument("paths", nargs="*", default=["tests"])
    args = parser.parse_args(argv)

    variants = [v for v in args.variants if v != "avx2" or cpu_has("avx2")]
    if args.record:
        record = args.record
        record.write_text("")     # this run's records only
    else:
        fd, name = tempfile.mkstemp(suffix=".jsonl")
        os.close(fd)
        record = Path(name)
    passes = collections.defaultdict(collections.Counter)
    offsets = parse_offsets(args.offsets)
    if args.spread:
        plan = [(variants[i % len(variants)], offset) for i, offset in enumerate(offsets)]
    else:
        plan = [(variant, offset) for variant in variants for offset in offsets]
    for variant, offset in plan:
        t0 = time.perf_counter()
        results = run_once(variant, offset, record, args.keyword, args.paths)
        for test, ok in results.items():
            passes[test][(variant, "passed")] += ok
            passes[test][(variant, "runs")] += 1
            passes[test]["runs"] += 1
            passes[test]["passed"] += ok
        failed = [t for t, ok in results.items() if not ok]
        print(json.dumps({"variant": variant, "offset": offset, "tests": len(results), "failed": failed,
                          "seconds": round(time.perf_counter() - t0, 1)}), flush=True)
    for test, c in sorted(passes.items()):
        print(json.dumps({"test": test, "passed": c["passed"], "runs": c["runs"],
                          "by_variant": {v: f"{c[(v, 'passed')]}/{c[(v, 'runs')]}" for v in variants
                                         if c[(v, "runs")]}}))
    # The single runs inside each k-of-n assertion (whether a run is trained depends only on the runs before
    # it, so pooled passes / runs estimates one run's pass rate; a run that raised is not in the records).
    single = collections.defaultdict(lambda: {"passed": 0, "runs": 0, "values": []})
    for line in record.read_text().splitlines():
        row = json.loads(line)
        agg = single[(row["test"], row["what"], row["k"])]
        agg["passed"] += sum(row["ok"])
        agg["runs"] += len(row["ok"])
        agg["values"] += row["values"]
    for (test, what, k), agg in sorted(single.items()):
        print(json.dumps({"test": test, "check": what, "k": k, "single_runs": agg["runs"],
                          "single_run_pass_rate": round(agg["passed"] / agg["runs"], 3), "values": agg["values"]}))
    if not args.record:
        record.unlink()


if __name__ == "__main__":
    main()

"""Run a benchmark and keep what it printed as a record: ``benchmarks/records/bench_<topic>.json``.

    python -m benchmarks.record value_iteration            # python -m benchmarks value_iteration, recorded
    python -m benchmarks.record pg -- ppo CartPole-v1 --seeds 0 1 2   # arguments after -- go to the script

The benchmark's JSON lines go into a new measurement of the topic's record file, with the date, the command,
the git commit, the CPU and the load average before and after the run (a shared machine makes speed numbers
slower; the record says how loaded it was). ``python -m benchmarks.make_pages`` then shows it on the
benchmarks page. Nothing is appended when the benchmark fails.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "benchmarks" / "records"


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _load() -> str:
    try:
        return "%.1f" % os.getloadavg()[0]
    except (OSError, AttributeError):
        return "?"


def _commit() -> str | None:
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                           cwd=ROOT).stdout.strip()
    return (done.stdout.strip() + (" (with uncommitted changes)" if dirty else "")) if done.returncode == 0 else None


def record(topic: str, args: list[str]) -> Path:
    script = ROOT / "benchmarks" / f"bench_{topic}.py"
    if not script.is_file():
        raise SystemExit(f"no benchmark {topic!r}: there is no {script.relative_to(ROOT)}")
    command = [sys.executable, "-m", f"benchmarks.bench_{topic}" if args else "benchmarks", *(args or [topic])]
    load_before, start = _load(), datetime.datetime.now(datetime.timezone.utc)
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"the benchmark failed (exit {done.returncode}); nothing recorded:\n{done.stderr[-3000:]}")
    lines = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    if not lines:
        raise SystemExit("the benchmark printed no JSON line; nothing recorded")
    path = RECORDS / f"bench_{topic}.json"
    if path.is_file():
        data = json.loads(path.read_text(encoding="utf-8"))
    else:
        doc = (ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or topic).split("\n\n")
        data = {"title": " ".join(doc[0].split()), "about": f"`benchmarks/bench_{topic}.py`, recorded by "
                f"`python -m benchmarks.record {topic}`.", "measurements": []}
    machine = lines[0].get("machine", {})
    data["measurements"].append({
        "what": f"python -m benchmarks.record {topic}" + (" -- " + " ".join(args) if args else ""),
        "date": start.strftime("%Y-%m-%d %H:%M UTC"),
        "command": " ".join(["python", *command[1:]]),
        "commit": _commit(),
        "machine": f"{_cpu()}, {machine.get('cpus', os.cpu_count())} CPUs, Python {machine.get('python', platform.python_version())}",
        "conditions": f"load average {load_before} before and {_load()} after the run",
        "results": {"run time": f"{(datetime.datetime.now(datetime.timezone.utc) - start).total_seconds():.0f} s"},
        "lines": [{k: v for k, v in line.items() if k != "machine"} for line in lines],
    })
    RECORDS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[:argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("topic", help="a benchmark's name without bench_, e.g. value_iteration")
    topic = parser.parse_args(own).topic
    print(f"recorded in {record(topic, args).relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

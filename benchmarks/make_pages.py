"""Write the website's generated pages from the records, the shipped artefacts and the command line itself.

    python -m benchmarks.make_pages            # rewrite book/generated/*.md (only the pages that changed)
    python -m benchmarks.make_pages --check    # exit 1, naming them, when a committed page is out of date

Each page is a hand-written frame in ``book/_page_templates/NAME.md`` with ``{{ key }}`` slots that this script
fills; no measured number is typed into a page by hand:

* ``benchmarks.md``: the benchmark scripts (each ``benchmarks/bench_*.py``'s own docstring), the measurements
  recorded in ``benchmarks/records/*.json`` (one file per topic, see below), and what the shipped artefacts in
  ``irl_course/data/`` hold, computed from them here;
* ``vs_sb3.md``: the side by side with Stable-Baselines3. Per-trial records of ``benchmarks/vs_sb3.py``
  (JSON lines, ``benchmarks/records/vs_sb3*.jsonl``) are summarised with that script's own ``table()``; a run
  whose trial records were not kept is shown from its recorded summary (``benchmarks/records/vs_sb3_*.json``);
* ``cli.md``: every command's ``--help`` text, printed by the installed package at 100 columns.

A record file (``benchmarks/records/TOPIC.json``) is ``{"title", "about", "measurements": [...]}``; each
measurement has ``what`` and ``results`` (label -> value) and may have ``date``, ``command``, ``machine``,
``versions``, ``commit``, ``conditions``, ``notes`` (a list of sentences) and ``lines`` (a benchmark's own JSON
lines, as ``python -m benchmarks.record TOPIC`` keeps them; shown as a table). The Sphinx build runs this
script first (``book/_ext/generated_pages.py``), so the site never shows a stale page; the committed copies are
for reading on GitHub, and ``tests/test_generated_pages.py`` fails when they drift from the records.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import io
import json
import os
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "benchmarks" / "records"
TEMPLATES = ROOT / "book" / "_page_templates"
OUT = ROOT / "book" / "generated"
PAGES = ("benchmarks", "vs_sb3", "cli")
CLI_COMMANDS = ("", "demo", "rlc", "rlc score", "rlc rank", "rlc plot", "rlc template", "calibrate", "sweep",
                "sweep-table", "capstone")
SLOT = re.compile(r"\{\{\s*(\w+)\s*\}\}")
if str(ROOT) not in sys.path:  # run as a script or from the Sphinx build: the repository's packages first
    sys.path.insert(0, str(ROOT))


def _table(header, rows) -> str:
    from irl_course.utils.tables import markdown_table

    return markdown_table(header, rows)


def _rest_to_markdown(text: str) -> str:
    """``x`` and :func:`x` (reST) as `x`; one line."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    return " ".join(text.replace("``", "`").split())


# --------------------------------------------------------------------------------------------- benchmarks

def benchmark_scripts() -> str:
    """One row per benchmarks/bench_*.py: its name for ``python -m benchmarks NAME`` and its docstring's summary."""
    rows = []
    for path in sorted((ROOT / "benchmarks").glob("bench_*.py")):
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        rows.append([f"`{path.stem.removeprefix('bench_')}`", _rest_to_markdown(doc.split("\n\n")[0])])
    return _table(["benchmark", "what it measures"], rows)


def _measurement(m: dict) -> str:
    lines = [f"**{m['what']}**", ""]
    facts = [f"{key}: {m[key]}" for key in ("date", "machine", "versions", "commit", "conditions") if m.get(key)]
    if m.get("command"):
        facts.append(f"command: `{m['command']}`")
    if facts:
        lines += ["(" + "; ".join(facts) + ")", ""]
    lines += [_table(["", "result"], [[label, value] for label, value in m["results"].items()]), ""]
    if m.get("lines"):  # a benchmark's own JSON lines (benchmarks/record.py): one row each
        keys = list(dict.fromkeys(k for line in m["lines"] for k in line if k != "benchmark"))
        lines += [_table(keys, [[_value(line.get(k)) for k in keys] for line in m["lines"]]), ""]
    lines += [f"- {note}" for note in m.get("notes", [])]
    return "\n".join(lines).rstrip() + "\n"


def _value(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:,.4g}" if abs(value) < 1e5 else f"{value:,.0f}"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, (dict, list)):
        text = json.dumps(value)
        return text if len(text) <= 80 else text[:77] + "..."
    return str(value)


def recorded_measurements() -> str:
    """Every ``benchmarks/records/*.json`` topic file but the vs_sb3 summaries (they have their own page)."""
    parts = []
    for path in sorted(RECORDS.glob("*.json")):
        if path.name.startswith("vs_sb3"):
            continue
        record = json.loads(path.read_text(encoding="utf-8"))
        parts.append(f"### {record['title']}\n\n{record.get('about', '')}\n\n"
                     f"Record: `benchmarks/records/{path.name}`.\n")
        parts += [_measurement(m) for m in record["measurements"]]
    return "\n".join(parts).rstrip()


def _data(name: str) -> dict:
    with np.load(ROOT / "irl_course" / "data" / name, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def shipped_artefacts() -> str:
    """What the learning-curve artefacts that the chapters plot hold, computed from the files."""
    parts = []
    pendulum = _data("irl_pendulum.npz")
    rows = [["expert (shipped SAC)", f"{pendulum['expert_returns'].mean():.0f}", "—"],
            ["SAC on the true reward", f"{pendulum['true_reward_sac_returns'].mean():.0f}", "—"]]
    for method, label in (("projection", "apprenticeship learning (projection)"), ("lp", "LP IRL (sampled)")):
        w = np.round(pendulum[f"{method}_w"], 3).tolist()
        rows.append([f"{label}, SAC on the recovered reward", f"{pendulum[f'{method}_returns'].mean():.0f}", str(w)])
    parts.append("**Chapter 06, Pendulum-v1** (`irl_course/data/irl_pendulum.npz`, written by "
                 f"`{pendulum['command']}`; {pendulum['sac_steps']} SAC steps per solve, "
                 f"{len(pendulum['expert_returns'])} unseen episodes each; features theta^2, theta_dot^2, u^2, "
                 f"true weights {np.round(pendulum['w_true'], 3).tolist()})\n\n"
                 + _table(["policy", "mean true return", "recovered w"], rows))
    car = _data("irl_mountaincar.npz")
    returns, expert = car["returns_recovered_reward_dqn"], car["returns_expert"]
    parts.append(f"**Chapter 06, MountainCar-v0** (`irl_course/data/irl_mountaincar.npz`, written by `{car['command']}`; "
                 f"method {car['method']}, {len(car['w'])} Gaussian features, {car['dqn_steps']} DQN steps per solve)\n\n"
                 + _table(["policy", "reaches the flag", "mean true return"],
                          [["the energy-pumping expert", f"{int((expert > -200).sum())} of {len(expert)}",
                            f"{expert.mean():.0f}"],
                           ["DQN on the recovered reward", f"{int((returns > -200).sum())} of {len(returns)}",
                            f"{returns.mean():.0f}"]]))
    curves = _data("gail_curves.npz")
    counts = curves["counts"].tolist()
    rows = []
    for env, prefix in (("CartPole-v1", "cartpole"), ("Pendulum-v1", "pendulum_count")):
        for method in ("bc", "gail"):
            runs = curves[f"{prefix}_{method}"]
            rows.append([env, method.upper(), len(runs), *(f"{v:.0f}" for v in runs.mean(0))])
    parts.append("**Chapter 07, behaviour cloning and GAIL by the number of expert trajectories** "
                 "(`irl_course/data/gail_curves.npz`; mean greedy return over the seeds; expert: CartPole "
                 f"{float(curves['cartpole_expert_return']):.0f}, Pendulum {float(curves['pendulum_expert_return']):.0f})\n\n"
                 + _table(["env", "method", "seeds", *(f"{c} traj." for c in counts)], rows))
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------------------- vs_sb3

def vs_sb3_results() -> str:
    parts = []
    trial_files = sorted(RECORDS.glob("vs_sb3*.jsonl"))
    if trial_files:
        from benchmarks import vs_sb3
        from irl_course.sweep import load_records

        by_trial = {}
        for path in trial_files:
            by_trial.update({rec["trial_id"]: rec for rec in load_records(path)})
        records = list(by_trial.values())
        names = ", ".join(f"`benchmarks/records/{p.name}`" for p in trial_files)
        parts.append(f"### From the trial records ({len(records)} trials: {names})\n\n{vs_sb3.table(records)}\n\n"
                     + "\n\n".join(line for line in (vs_sb3.speed_ratios(records),
                                                      vs_sb3.best_policy_summary(records)) if line))
    for path in sorted(RECORDS.glob("vs_sb3_*.json")):
        s = json.loads(path.read_text(encoding="utf-8"))
        facts = "; ".join(f"{k}: {s[k]}" for k in ("finished", "commits", "conditions") if s.get(k))
        machine = ", ".join(f"{k} {v}" for k, v in {**s.get("machine", {}), **s.get("versions", {})}.items())
        parts.append(f"### {s['title']}\n\nRecord: `benchmarks/records/{path.name}` ({s['source']}). {facts}. "
                     f"Machine and libraries: {machine}.\n\n" + _table(s["header"], s["rows"]) + "\n\n"
                     + "\n".join(f"- {line}" for line in s.get("summary_lines", [])) + "\n\nWhat the run showed:\n\n"
                     + "\n".join(f"- {note}" for note in s.get("notes", [])))
    return "\n\n".join(parts) if parts else "No vs_sb3 records yet: run the commands above."


# ---------------------------------------------------------------------------------------------------- cli

def cli_help() -> str:
    """Every command's ``--help``, as ``python -m irl_course`` prints it at 100 columns."""
    from irl_course.__main__ import main

    saved = os.environ.get("COLUMNS"), sys.argv
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal: the same width everywhere
    sys.argv = ["python -m irl_course"]  # the name the reference shows (not the one this script runs under)
    parts = []
    try:
        for command in CLI_COMMANDS:
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main([*command.split(), "--help"])
                except SystemExit as exc:
                    code = exc.code
            if code not in (0, None):
                raise RuntimeError(f"python -m irl_course {command} --help exited {code}: {err.getvalue()[-2000:]}")
            title = f"python -m irl_course {command}".strip()
            parts.append(f"### `{title}`\n\n```text\n{out.getvalue().rstrip()}\n```")
    finally:
        if saved[0] is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = saved[0]
        sys.argv = saved[1]
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------------------- pages

SLOTS = {"benchmark_scripts": benchmark_scripts, "recorded_measurements": recorded_measurements,
         "shipped_artefacts": shipped_artefacts, "vs_sb3_results": vs_sb3_results, "cli_help": cli_help}
NOTICE = ("<!-- Generated by `python -m benchmarks.make_pages` from book/_page_templates/{name}.md and the records: "
          "edit those, not this file. -->\n\n")


def render(name: str) -> str:
    template = (TEMPLATES / f"{name}.md").read_text(encoding="utf-8")
    text = SLOT.sub(lambda m: SLOTS[m.group(1)]().strip(), template)
    return NOTICE.format(name=name) + text.rstrip() + "\n"


def write(out: Path = OUT, *, check: bool = False) -> list[str]:
    """Render every page; write those that changed (or, with ``check``, only name them). Returns their names."""
    changed = []
    for name in PAGES:
        text, path = render(name), out / f"{name}.md"
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            changed.append(name)
            if not check:
                out.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8")
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a page is out of date")
    args = parser.parse_args(argv)
    changed = write(check=args.check)
    if args.check and changed:
        print(f"out of date: {', '.join(f'book/generated/{n}.md' for n in changed)}; "
              "run `python -m benchmarks.make_pages`", file=sys.stderr)
        return 1
    print(f"{'would rewrite' if args.check else 'rewrote'}: {', '.join(changed) or 'nothing'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The README stays a short front door, every page it moved out is one click away and exists, its five lines of
library code run, and the generated pages carry what the records hold."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SECTIONS = ["Chapters", "Quick start", "Run modes", "Exercises", "The library in five lines", "Tests", "Citation"]


def test_the_readme_is_short_and_has_exactly_its_sections():
    assert len(README.encode("utf-8")) <= 6000, f"README.md is {len(README.encode())} bytes; keep it under 6 kB"
    assert re.findall(r"^## (.+)$", README, flags=re.M) == SECTIONS
    assert README.count("<!-- intro-start -->") == README.count("<!-- intro-end -->") == 1
    assert "make test" in README and "python -m pytest tests notebooks" in README  # the test command CI runs


def test_every_chapter_has_one_line_in_the_table():
    chapters = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    rows = [line for line in README.splitlines() if re.match(r"^\| \d\d \|", line)]
    assert [re.search(r"\(notebooks/([^)]+)\)", row).group(1) for row in rows] == chapters


def test_every_relative_link_resolves_and_the_moved_pages_are_linked():
    links = re.findall(r"\]\(([^)\s]+)\)", README)
    for link in links:
        if "://" in link:
            continue
        path, _, anchor = link.partition("#")
        target = ROOT / path
        assert target.exists(), f"README links {link}, which does not exist"
        if anchor:
            headings = re.findall(r"^#+ (.+)$", target.read_text(encoding="utf-8"), flags=re.M)
            slugs = {re.sub(r"[^\w\- ]", "", h.lower()).strip().replace(" ", "-") for h in headings}
            assert anchor in slugs, f"README links {link}: no heading #{anchor} in {path} ({sorted(slugs)})"
    for page in ("book/setup.md", "book/development.md", "book/generated/benchmarks.md",
                 "book/generated/vs_sb3.md", "book/generated/cli.md"):
        assert any(link.split("#")[0] == page for link in links), f"the README does not link {page}"


def test_the_home_page_uses_the_readme_introduction_only():
    index = (ROOT / "book" / "index.md").read_text(encoding="utf-8")
    assert ":start-after: <!-- intro-start -->" in index and ":end-before: <!-- intro-end -->" in index


def test_the_five_lines_run_and_find_the_reward():
    block = re.search(r"## The library in five lines\n\n```python\n(.+?)```", README, flags=re.S).group(1)
    code = [line for line in block.splitlines() if line.strip() and not line.startswith(("from ", "import "))]
    assert len(code) <= 5, code  # five lines besides the import
    done = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [[float(v) for v in line.strip(" []").split()] for line in done.stdout.strip().splitlines()]
    assert len(rows) == 5 and rows[4][4] == max(max(r) for r in rows) > 0.5  # the far corner carries the reward


# -- generated pages ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    sys.path.insert(0, str(ROOT))
    from benchmarks import make_pages

    out = tmp_path_factory.mktemp("generated")
    make_pages.write(out)
    return {name: (out / f"{name}.md").read_text(encoding="utf-8") for name in make_pages.PAGES}


def test_every_record_is_on_the_benchmarks_page(pages):
    for path in sorted((ROOT / "benchmarks" / "records").glob("*.json")):
        record = json.loads(path.read_text(encoding="utf-8"))
        page = pages["vs_sb3" if path.name.startswith("vs_sb3") else "benchmarks"]
        if "rows" in record:
            for row in record["rows"]:
                assert " | ".join(map(str, row)) in page, (path.name, row)
        for m in record.get("measurements", []):
            for label, value in m["results"].items():
                assert f"| {label} | {value} |" in page, (path.name, label)
            for line in m.get("lines", []):  # a benchmark's own JSON lines: one table row each
                texts = [str(v) for k, v in line.items() if k != "benchmark" and isinstance(v, str)]
                assert any(f"| {t} |" in page for t in texts), (path.name, line)
    for script in (ROOT / "benchmarks").glob("bench_*.py"):
        assert f"`{script.stem.removeprefix('bench_')}`" in pages["benchmarks"]


def test_the_artefact_numbers_are_computed_from_the_files(pages):
    import numpy as np

    with np.load(ROOT / "irl_course" / "data" / "irl_mountaincar.npz", allow_pickle=False) as car:
        returns = car["returns_recovered_reward_dqn"]
        line = f"| DQN on the recovered reward | {int((returns > -200).sum())} of {len(returns)} | {returns.mean():.0f} |"
    assert line in pages["benchmarks"]


def test_the_cli_page_holds_every_commands_help(pages):
    for command in ("sweep-table", "calibrate", "capstone", "rlc score"):
        assert f"### `python -m irl_course {command}`" in pages["cli"]
    assert "usage: python -m irl_course [-h] [--version]" in pages["cli"]


def test_vs_sb3_trial_records_are_summarised_by_the_scripts_own_table(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT))
    from benchmarks import make_pages

    lines = []
    for library, base in (("course", 450.0), ("sb3", 400.0)):
        for seed in range(3):
            result = {"algorithm": "ppo", "library": library, "final_return": base + seed, "solved": seed > 0,
                      "steps_per_s": 500.0, "train_cpu_s": 20.0, "first_solve_step": 1000 * (seed + 1)}
            lines.append(json.dumps({"trial_id": f"{library}{seed}", "status": "ok", "seed": seed, "result": result,
                                     "settings": {"algorithm": "ppo", "library": library}}))
    (tmp_path / "vs_sb3.jsonl").write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(make_pages, "RECORDS", tmp_path)
    text = make_pages.vs_sb3_results()
    assert "From the trial records (6 trials" in text
    assert "| PPO | CartPole-v1 | course | 3 | 451 [" in text and "| PPO | CartPole-v1 | SB3 (RL Zoo) | 3 | 401 [" in text

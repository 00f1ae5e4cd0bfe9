"""The package's import structure: no cycles, and no module imports from a layer above its own.

Layers, bottom up (a module may import its own layer and the ones below):

    utils, sweep < tabular, deep < irl < robot < capstone < checks, tour, demo, exercises, __main__

(``sweep`` is a tool like ``utils``: it runs any target it is given and imports only ``utils``.)

``robot/`` is the robotics library (environments, calibration, ProMPs, trajectory metrics); ``capstone/``
is chapter 11's experiment built on it. Imports inside functions count too: a lazy import is still a
dependency. A cycle between modules of one layer is reported as well.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "irl_course"
LAYERS = {"utils": 0, "sweep": 0, "tabular": 1, "deep": 1, "irl": 2, "robot": 3, "capstone": 4}
TOP = 5          # checks, demo, exercises, sweep, __main__, the package's __init__


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) < 2:
        return TOP
    return LAYERS.get(parts[1], TOP)


def imports_of(path: Path) -> set[str]:
    """Every ``irl_course`` module ``path`` imports, at any depth of its code."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("irl_course"))
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("irl_course"):
            out.add(node.module)
            for a in node.names:                       # "from irl_course.robot import se3" names a module
                if (ROOT.parent / (node.module.replace(".", "/") + f"/{a.name}.py")).exists():
                    out.add(f"{node.module}.{a.name}")
    return out


GRAPH = {module_name(p): imports_of(p) for p in ROOT.rglob("*.py")}


def test_no_upward_imports():
    upward = sorted((m, dep) for m, deps in GRAPH.items() for dep in deps
                    if layer(dep) > layer(m) and not (dep == "irl_course" or m == "irl_course"))
    assert not upward, "modules importing from a layer above their own:\n" + "\n".join(f"  {m} -> {d}" for m, d in upward)


def _package_of(name: str) -> str:
    return name if name in GRAPH and (ROOT.parent / name.replace(".", "/")).is_dir() else name


def test_no_import_cycles():
    # edges between modules (a package's __init__ is its own node); a module importing its package's __init__
    # does not count (Python runs it first anyway)
    edges = {m: {d for d in deps if d in GRAPH and d != m and not m.startswith(d + ".")} for m, deps in GRAPH.items()}
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(edges[m]):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join("  " + " -> ".join(c) for c in cycles[:10])


@pytest.mark.parametrize("module", ["irl_course.robot.envs.meat_hook_task", "irl_course.robot.envs.meat_hook_env",
                                    "irl_course.robot.envs.meat_hook_ur5"])
def test_the_environment_does_not_import_the_expert_data_pipeline(module):
    deps = GRAPH[module]
    assert not any(d.startswith("irl_course.capstone") for d in deps), sorted(deps)

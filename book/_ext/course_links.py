"""Sphinx extension for the course website: the links between chapters, library and exercises.

* Each chapter page opens with a box linking the modules that back it (API reference and highlighted source)
  and its exercise; each exercise page links back to its chapter.
* Inline code that names a library object (``irl_course.irl.gail``, ``irl_course.deep.sac.sac``) becomes a link
  to its API entry.
* The ``# NBVAL_...`` markers (for the test runner, not the reader) are dropped from the cells shown.
* ``irl_course_budget`` ("full" or "quick") is a config value that invalidates the environment when it changes,
  so a quick build never leaves its pages behind in a full one (the execution caches are kept apart by conf.py).
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util.osutil import relative_uri

# Chapter number -> the modules that back it (the chapter map of the course design notes).
CHAPTER_MODULES = {
    "00": [],
    "01": ["tabular.mdp", "tabular.dp"],
    "02": ["tabular.monte_carlo", "tabular.sarsa", "tabular.expected_sarsa", "tabular.q_learning"],
    "03": ["deep.dqn", "deep.buffers", "deep.prioritized_replay", "deep.n_step", "deep.q_networks", "deep.nets"],
    "04": ["deep.vpg", "deep.trpo", "deep.ppo", "deep.rollout_buffer", "deep.distributions"],
    "05": ["deep.ddpg", "deep.sac", "deep.td3", "deep.actor_critic_nets", "deep.noise"],
    "06": ["irl.lp_irl", "irl.apprenticeship", "irl.maxent", "irl.continuous_irl", "irl.features",
           "irl.demonstrations"],
    "07": ["irl.bc", "irl.gail", "irl.wrappers", "irl.experts"],
    "08": ["robot.rlc"],
    "09": ["robot.se3", "robot.calibration", "robot.vive"],
    "10": ["robot.envs.tcp_sim", "robot.envs.ur5_pybullet", "robot.envs.pymunk_rack", "robot.envs.transfer",
           "robot.envs.monitor"],
    "11": ["robot.envs.meat_hook_task", "robot.envs.meat_hook_env", "robot.envs.meat_hook_ur5",
           "robot.trajectory_metrics", "robot.movement_primitives", "capstone.demonstrations", "capstone.planner",
           "capstone.protocol", "capstone.grid", "capstone.methods.ppo", "capstone.methods.irl_loop",
           "capstone.methods.gail"],
}

CHAPTER_DOC = re.compile(r"^notebooks/(\d\d)_\w+$")
EXERCISE_DOC = re.compile(r"^exercises/(\d\d)_\w+$")
OBJECT_NAME = re.compile(r"^irl_course(\.[A-Za-z_]\w*)*(\(\))?$")


def _py_targets(env):
    """(modules, objects): name -> (docname, anchor) for everything the API reference documents."""
    domain = env.domains["py"]
    modules = {name: (entry.docname, entry.node_id) for name, entry in domain.modules.items()}
    objects = {name: (entry.docname, entry.node_id) for name, entry in domain.objects.items()}
    return modules, objects


def _canonical(name: str) -> str | None:
    """``irl_course.tabular.FiniteMDP`` (a re-export) -> ``irl_course.tabular.mdp.FiniteMDP``."""
    head, _, attr = name.rpartition(".")
    try:
        obj = getattr(importlib.import_module(head), attr)
    except Exception:  # not importable: leave the text as it is
        return None
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname else None


def _link(app: Sphinx, fromdoc: str, todoc: str, anchor: str = "") -> str:
    uri = app.builder.get_relative_uri(fromdoc, todoc)
    return f"{uri}#{anchor}" if anchor else uri


def _ref(text: str, refuri: str, literal: bool = False) -> nodes.reference:
    child = nodes.literal(text, text) if literal else nodes.Text(text)
    return nodes.reference("", "", child, refuri=refuri, internal=True)


def _link_inline_code(app: Sphinx, doctree, docname: str, modules, objects) -> None:
    for lit in list(doctree.findall(nodes.literal)):
        text = lit.astext().strip()
        if not OBJECT_NAME.match(text) or isinstance(lit.parent, (nodes.reference, nodes.title)):
            continue
        name = text.removesuffix("()")
        target = modules.get(name) or objects.get(name)
        if target is None:
            canonical = _canonical(name)
            target = objects.get(canonical) or modules.get(canonical) if canonical else None
        if target is None or target[0] == docname:
            continue
        ref = nodes.reference("", "", refuri=_link(app, docname, *target), internal=True)
        lit.replace_self(ref)
        ref += lit


def _chapter_box(app: Sphinx, docname: str, number: str, modules) -> nodes.Element | None:
    env = app.env
    viewcode = getattr(env, "_viewcode_modules", {})
    items = []
    for short in CHAPTER_MODULES.get(number, []):
        name = f"irl_course.{short}"
        if name not in modules:
            continue
        para = nodes.paragraph()
        para += _ref(name, _link(app, docname, *modules[name]), literal=True)
        if viewcode.get(name):
            para += nodes.Text(" (")
            para += _ref("source", relative_uri(app.builder.get_target_uri(docname),
                                                 "_modules/" + name.replace(".", "/") + ".html"))
            para += nodes.Text(")")
        items.append(nodes.list_item("", para))
    exercise = next((d for d in sorted(env.found_docs) if d.startswith(f"exercises/{number}_")), None)
    if exercise:
        para = nodes.paragraph()
        para += nodes.Text("Exercise: ")
        para += _ref(env.titles[exercise].astext() if exercise in env.titles else exercise,
                     _link(app, docname, exercise))
        items.append(nodes.list_item("", para))
    if not items:
        return None
    box = nodes.admonition(classes=["seealso", "course-links"])
    box += nodes.title("", "Code and exercise for this chapter")
    box += nodes.bullet_list("", *items)
    return box


def _exercise_box(app: Sphinx, docname: str, number: str) -> nodes.Element | None:
    chapter = next((d for d in sorted(app.env.found_docs) if d.startswith(f"notebooks/{number}_")), None)
    if chapter is None:
        return None
    box = nodes.admonition(classes=["seealso", "course-links"])
    box += nodes.title("", "The chapter")
    para = nodes.paragraph()
    para += nodes.Text("This exercise belongs to ")
    para += _ref(app.env.titles[chapter].astext(), _link(app, docname, chapter))
    para += nodes.Text(". Fill it in in Jupyter and check it as the Setup page says; this page shows the stub.")
    box += para
    return box


def _insert_after_title(doctree, box) -> None:
    section = next(iter(doctree.findall(nodes.section)), None)
    if section is None:
        doctree.insert(0, box)
        return
    index = 1 if section.children and isinstance(section[0], nodes.title) else 0
    section.insert(index, box)


def on_doctree_resolved(app: Sphinx, doctree, docname: str) -> None:
    if app.builder.format != "html":
        return
    modules, objects = _py_targets(app.env)
    _link_inline_code(app, doctree, docname, modules, objects)
    if m := CHAPTER_DOC.match(docname):
        if box := _chapter_box(app, docname, m.group(1), modules):
            _insert_after_title(doctree, box)
    elif m := EXERCISE_DOC.match(docname):
        if box := _exercise_box(app, docname, m.group(1)):
            _insert_after_title(doctree, box)


def on_doctree_read(app: Sphinx, doctree) -> None:
    """Drop the ``# NBVAL_...`` marker lines from the code cells shown."""
    for block in list(doctree.findall(nodes.literal_block)):
        text = block.astext()
        if "NBVAL_" not in text:
            continue
        kept = "\n".join(line for line in text.split("\n") if not line.lstrip().startswith("# NBVAL_"))
        block.children = []
        block += nodes.Text(kept)
        block.rawsource = kept


_LITERAL = re.compile(r"(``.+?``)")
_LONE_STAR = re.compile(r"(?<![*\\])\*(?![*\s])")  # a "*" that could open emphasis


def _escape_plain(text: str) -> str:
    """``|x|`` (a norm) and a lone ``*`` (``w*``, ``(n, *shape)``) are reST markup; the docstrings mean them as
    plain text, so escape them outside inline literals."""
    parts = _LITERAL.split(text)
    for i in range(0, len(parts), 2):
        parts[i] = _LONE_STAR.sub(r"\\*", parts[i].replace("|", r"\|"))
    return "".join(parts)


def on_process_docstring(app, what, name, obj, options, lines) -> None:
    """Docstrings are written as plain text with maths (``|R_s| <= R_max``); keep them readable as reST."""
    literal_indent = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not stripped or indent > literal_indent:
                continue  # inside a literal block: shown as it is
            literal_indent = None
        table = stripped.startswith(("| ", "+-", "+=")) or (
            stripped[:1] == stripped[-1:] == "|" and stripped.count("|") > 2)
        if table or stripped.startswith((">>>", ".. ")):
            pass  # a table, a doctest or a directive
        else:
            lines[i] = _escape_plain(line)
        if stripped.endswith("::"):
            literal_indent = indent


def _module_names(package: str = "irl_course") -> list[str]:
    """The package's public modules, found on disk: importing them all (torch, PyBullet) took most of an
    unchanged rebuild. A folder counts as a package when it has an ``__init__.py``, as for pkgutil."""
    root = Path(importlib.util.find_spec(package).origin).parent
    names = [package]
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if not all((root / Path(*rel.parts[:i]) / "__init__.py").is_file() for i in range(1, len(rel.parts))):
            continue  # inside a folder that is not a package
        parts = rel.with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts:
            names.append(".".join((package, *parts)))
    return sorted(n for n in names if not n.rsplit(".", 1)[-1].startswith("_"))


def write_api_pages(app: Sphinx) -> None:
    """One page per module under api/generated/ (rewritten only when it changes, for incremental builds).

    Not autosummary's ``:recursive:``: a package that re-exports a function under its module's name
    (``irl_course.deep.dqn``) would get the function's page instead of the module's."""
    out = Path(app.srcdir) / "api" / "generated"
    out.mkdir(parents=True, exist_ok=True)
    names = _module_names()
    wanted = set()
    for name in names:
        children = [n for n in names if n.rpartition(".")[0] == name]
        lines = [name, "=" * len(name), "", f".. automodule:: {name}", ""]
        if children:
            lines += [".. toctree::", "   :maxdepth: 1", ""] + [f"   {c}" for c in children] + [""]
        text = "\n".join(lines)
        path = out / f"{name}.rst"
        wanted.add(path.name)
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    for stale in out.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()


def setup(app: Sphinx):
    app.add_config_value("irl_course_budget", "full", "env")
    app.connect("builder-inited", write_api_pages)
    app.connect("doctree-read", on_doctree_read)
    app.connect("autodoc-process-docstring", on_process_docstring)
    app.connect("doctree-resolved", on_doctree_resolved)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

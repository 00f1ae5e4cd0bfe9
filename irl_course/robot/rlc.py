"""Reinforcement Learning Complexity (RLC): score how hard an RL project will be (thesis chapter 4).

RLC borrows the weighted-average form of the TPMT suitability score (Eq. 4.1) and applies it to the
parts of an RL project (§4.2, Table 4.2). Four general variables are each scored by a panel from
1 to 5 and given a weight that says how much that variable matters for the use case:

==============  ====================================================================
observations    what the agent must observe: joint values, TCP, trajectories, parts
actions         what the agent commands: torques, joint values, configurations
reward          how hard a reward is to write: constraints, quality, user feedback
simulation      whether a fast and faithful training environment exists
==============  ====================================================================

The use case's RLC score is the weighted mean (Eq. 4.2)

    S = w . x / sum_i w_i

with x the four scores and w the four weights. Both the scores and S read on the same scale:
1 simple, 2 simple with some complexity, 3 complex but achievable, 4 very complex, 5 not
achievable, drawn green, yellow, orange, red, blue. S's colour is S rounded to the nearest integer
(halves round up here, so S = 2.5 is orange; the thesis does not say how it breaks ties).

A 5 on any variable means the panel thinks that part cannot be done, so the use case is not
achievable whatever its mean says (LSR 3 has S = 3.821 with two 5s). The thesis' text leaves such
use cases out of its ranking, while its Table 4.9 lists them; :func:`rank` does the first by default
and the second with ``include_not_achievable=True``.

A weighted mean moves when a weight moves:  dS/dw_i = (x_i - S) / sum_j w_j.  Raising the weight
of a variable pulls S toward that variable's score, so a large weight on a low score can hide the
hard parts of a project; :func:`weight_sweep` and :func:`weight_sensitivity` show by how much.

Use cases are records (:class:`UseCase`) and live in JSON files; the 15 use cases of the thesis ship
with the package (:func:`thesis_use_cases`) next to a template for your own
(``python -m irl_course rlc template``).
"""

from __future__ import annotations

import collections
import json
import math
import numbers
import unicodedata
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

VARIABLES = ("observations", "actions", "reward", "simulation")   # Table 4.2, in the thesis' order
LEVELS = {1: "simple", 2: "simple with some complexity", 3: "complex but achievable", 4: "very complex",
          5: "not achievable"}                                    # §4.2
COLOURS = {1: "green", 2: "yellow", 3: "orange", 4: "red", 5: "blue"}
PLOT_COLOURS = {1: "#3a9d3a", 2: "#f2d024", 3: "#f28e1c", 4: "#d62728", 5: "#2b6cc4"}
ANSI = {1: "\033[32m", 2: "\033[33m", 3: "\033[38;5;208m", 4: "\033[31m", 5: "\033[34m"}
ANSI_RESET = "\033[0m"
NOT_ACHIEVABLE = 5

DATA_DIR = ("irl_course", "data")   # package data, read with importlib.resources
THESIS_FILE = "rlc_use_cases.json"
TEMPLATE_FILE = "rlc_template.json"

_REQUIRED = ("name", "scores", "weights")
_OPTIONAL = ("title", "company", "description", "actions", "states", "reward_ideas", "source", "printed_score")
_FILE_KEYS = ("use_cases", "about")


class RLCError(ValueError):
    """Bad RLC input. The message names the file, the use case and the field."""


# -- the score and the rules (Eq. 4.2, §4.2) ---------------------------------------------------------
def rlc_score(scores, weights) -> float:
    """S = w . x / sum(w) (Eq. 4.2) for score and weight vectors in the order of :data:`VARIABLES`.

    Any number of variables works (the formula does not care); inputs are checked like a use case.
    """
    x, w = np.asarray(scores, dtype=float), np.asarray(weights, dtype=float)
    if x.ndim != 1 or x.shape != w.shape:
        raise RLCError(f"scores and weights must be two vectors of one length, got shapes {x.shape} and {w.shape}")
    for i, (xi, wi) in enumerate(zip(x, w)):
        _check_score(f"scores[{i}]", xi)
        _check_weight(f"weights[{i}]", wi)
    _check_weight_sum(w.max(), "weights")   # weights are >= 0: some weight > 0 <=> sum > 0, without overflow
    w = w / w.max()            # S is scale-free; scaling first keeps sum(w) finite for weights near 1e308
    return float(w @ x / w.sum())


def level(score: float) -> int:
    """The 1-5 level of a score: the score rounded to the nearest integer, halves up (2.5 -> 3)."""
    if isinstance(score, (bool, np.bool_)) or not (isinstance(score, numbers.Real) and math.isfinite(score)
                                                   and 1.0 <= score <= 5.0):
        raise RLCError(f"an RLC score lies in [1, 5], got {score!r}")
    return int(math.floor(round(float(score), 9) + 0.5))  # round(., 9) first: 2.4999999999 is 2.5


def colour(score: float) -> str:
    """The colour of a score (1 green, 2 yellow, 3 orange, 4 red, 5 blue)."""
    return COLOURS[level(score)]


def is_achievable(scores) -> bool:
    """False as soon as one general variable is scored 5 (§4.2), whatever the weights."""
    values = scores.values() if isinstance(scores, Mapping) else scores
    return not any(float(v) >= NOT_ACHIEVABLE for v in values)


# -- the record ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class UseCase:
    """One use case as a panel scored it.

    ``scores`` and ``weights`` map each of :data:`VARIABLES` to a number; ``actions``, ``states`` and
    ``reward_ideas`` list the MDP the panel discussed. ``source`` and ``printed_score`` say where a
    thesis use case comes from and which score the thesis printed for it.
    Construction checks everything and raises :class:`RLCError` naming the use case and field.
    """

    name: str
    scores: Mapping[str, int]
    weights: Mapping[str, float]
    title: str = ""
    company: str = ""
    description: str = ""
    actions: tuple[str, ...] = ()
    states: tuple[str, ...] = ()
    reward_ideas: tuple[str, ...] = ()
    source: str = ""
    printed_score: float | None = None
    x: np.ndarray = field(init=False, repr=False, compare=False)
    w: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise RLCError(f"a use case needs a non-empty name (a string), got {self.name!r}")
        if any(unicodedata.category(ch) in ("Cc", "Cf") for ch in self.name):  # would reach the terminal as-is
            raise RLCError(f"use case name {self.name!r} contains control characters (escapes, tabs, newlines)")
        who = f"use case {self.name!r}"
        scores = _variable_map(who, "scores", self.scores)
        weights = _variable_map(who, "weights", self.weights)
        for var in VARIABLES:
            _check_score(f"{who}: scores[{var!r}]", scores[var])
            _check_weight(f"{who}: weights[{var!r}]", weights[var])
        _check_weight_sum(sum(float(weights[v]) for v in VARIABLES), f"{who}: weights")
        for name in ("title", "company", "description", "source"):
            if not isinstance(getattr(self, name), str):
                raise RLCError(f"{who}: {name} must be a string, got {getattr(self, name)!r}")
        for name in ("actions", "states", "reward_ideas"):
            items = getattr(self, name)
            if not isinstance(items, (list, tuple)) or not all(isinstance(item, str) for item in items):
                raise RLCError(f"{who}: {name} must be a list of strings, got {items!r}")
            object.__setattr__(self, name, tuple(items))
        if self.printed_score is not None:
            p = self.printed_score
            if isinstance(p, bool) or not isinstance(p, numbers.Real) or not _finite(p):
                raise RLCError(f"{who}: printed_score must be a number or null, got {_short(p)}")
        object.__setattr__(self, "scores", {v: int(scores[v]) for v in VARIABLES})
        object.__setattr__(self, "weights", {v: float(weights[v]) for v in VARIABLES})
        object.__setattr__(self, "x", np.array([self.scores[v] for v in VARIABLES], dtype=float))
        object.__setattr__(self, "w", np.array([self.weights[v] for v in VARIABLES], dtype=float))

    @property
    def score(self) -> float:
        """S = w . x / sum(w) (Eq. 4.2), with w scaled by its largest entry first (the same S, no overflow)."""
        w = self.w / self.w.max()
        return float(w @ self.x / w.sum())

    @property
    def level(self) -> int:
        return level(self.score)

    @property
    def colour(self) -> str:
        return colour(self.score)

    @property
    def achievable(self) -> bool:
        return is_achievable(self.scores)

    @property
    def blockers(self) -> list[str]:
        """The variables scored 5, which make the use case not achievable."""
        return [v for v in VARIABLES if self.scores[v] >= NOT_ACHIEVABLE]

    @property
    def verdict(self) -> str:
        if not self.achievable:
            return "not achievable (" + ", ".join(f"{v} = 5" for v in self.blockers) + ")"
        return LEVELS[self.level]

    def with_weight(self, variable: str, value: float) -> "UseCase":
        """A copy with one weight changed (validated like any use case)."""
        if variable not in VARIABLES:
            raise RLCError(f"use case {self.name!r}: unknown variable {variable!r}; expected one of {VARIABLES}")
        return UseCase(**{**self.to_dict(), "weights": {**self.weights, variable: value}})

    def to_dict(self) -> dict:
        return {"name": self.name, "title": self.title, "company": self.company, "description": self.description,
                "scores": dict(self.scores), "weights": dict(self.weights), "actions": list(self.actions),
                "states": list(self.states), "reward_ideas": list(self.reward_ideas), "source": self.source,
                "printed_score": self.printed_score}


def _variable_map(who: str, what: str, mapping) -> Mapping:
    if not isinstance(mapping, Mapping):
        raise RLCError(f"{who}: {what} must map each of {', '.join(VARIABLES)} to a number, got {mapping!r}")
    missing = [v for v in VARIABLES if v not in mapping]
    unknown = [k for k in mapping if k not in VARIABLES]
    if unknown:
        raise RLCError(f"{who}: {what} has unknown variable(s) {', '.join(map(repr, unknown))}; "
                       f"the variables are {', '.join(VARIABLES)}")
    if missing:
        raise RLCError(f"{who}: {what} is missing {', '.join(map(repr, missing))}")
    return mapping


def _check_score(where: str, value) -> None:
    ok_type = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if ok_type and isinstance(value, numbers.Integral) and not 1 <= value <= 5:  # before float(): 10**400 overflows
        shown = repr(value) if abs(value) < 10**20 else f"an integer of {len(str(abs(value)))} digits"
        raise RLCError(f"{where} must be an integer from 1 to 5, got {shown} (out of range)")
    if ok_type and isinstance(value, float | np.floating) and math.isnan(value):
        raise RLCError(f"{where} is NaN; a score must be an integer from 1 to 5")
    if not ok_type or not float(value).is_integer():
        raise RLCError(f"{where} must be an integer from 1 to 5, got {value!r}")
    if not 1 <= value <= 5:
        raise RLCError(f"{where} must be an integer from 1 to 5, got {value!r} (out of range)")


def _finite(value) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:           # an integer beyond float range, e.g. 10**400
        return False


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"


def _check_weight(where: str, value) -> None:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise RLCError(f"{where} must be a number >= 0, got {_short(value)}")
    if not _finite(value):
        raise RLCError(f"{where} must be a finite number >= 0, got {_short(value)}")
    if value < 0:
        raise RLCError(f"{where} must be >= 0, got {value!r} (a negative weight)")


def _check_weight_sum(total: float, where: str) -> None:
    if not total > 0:
        raise RLCError(f"{where} sum to zero; S = w . x / sum(w) needs at least one positive weight")


# -- files -------------------------------------------------------------------------------------------
def use_case_from_dict(data, *, where: str | None = None) -> UseCase:
    """Build a :class:`UseCase` from a JSON object; unknown or missing keys are errors.

    ``where`` starts every error message (default: "use case 'its name'")."""
    if where is None:
        name = data.get("name") if isinstance(data, dict) else None
        where = f"use case {name!r}" if isinstance(name, str) and name.strip() else "use case"
    if not isinstance(data, dict):
        raise RLCError(f"{where}: expected a JSON object with {', '.join(_REQUIRED)}, got {type(data).__name__}")
    unknown = [k for k in data if k not in _REQUIRED + _OPTIONAL]
    missing = [k for k in _REQUIRED if k not in data]
    if unknown:
        raise RLCError(f"{where}: unknown field(s) {', '.join(map(repr, unknown))}; "
                       f"allowed: {', '.join(_REQUIRED + _OPTIONAL)}")
    if missing:
        raise RLCError(f"{where}: missing field(s) {', '.join(map(repr, missing))}")
    try:
        return UseCase(**data)
    except RLCError as exc:  # say where once: drop the record's own "use case 'name': " prefix
        message = str(exc).removeprefix(f"use case {data['name']!r}: ")
        raise RLCError(f"{where}: {message}") from None


def parse_use_cases(text: str, *, source: str = "<string>") -> list[UseCase]:
    """Use cases from JSON text: one use case object, a list of them, or ``{"use_cases": [...]}``."""
    text = text.removeprefix("\ufeff")   # a UTF-8 byte-order mark, as Excel and Notepad write it
    try:
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicate_keys)
    except json.JSONDecodeError as exc:
        raise RLCError(f"{source}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise RLCError(f"{source}: the JSON is nested too deeply to be an RLC file") from None
    except ValueError as exc:  # NaN / Infinity, which json accepts by default
        raise RLCError(f"{source}: {exc}") from None
    if isinstance(data, dict) and "use_cases" in data:
        unknown = [k for k in data if k not in _FILE_KEYS]
        if unknown:
            raise RLCError(f"{source}: unknown top-level field(s) {', '.join(map(repr, unknown))}; "
                           f"allowed: {', '.join(_FILE_KEYS)}")
        data = data["use_cases"]
    elif isinstance(data, dict):
        data = [data]
    if not isinstance(data, list) or not data:
        raise RLCError(f"{source}: expected a use case, a non-empty list of use cases or {{\"use_cases\": [...]}}")
    cases = []
    for index, item in enumerate(data):
        name = item.get("name") if isinstance(item, dict) else None
        label = f"{source}: use case #{index}" + (f" ({name!r})" if isinstance(name, str) else "")
        cases.append(use_case_from_dict(item, where=label))
    counts = collections.Counter(c.name for c in cases)          # linear: 20,000 use cases in well under a second
    dupes = sorted(n for n, k in counts.items() if k > 1)
    if dupes:
        raise RLCError(f"{source}: use case names must be unique; repeated: {', '.join(map(repr, dupes))}")
    return cases


def _no_duplicate_keys(pairs: list[tuple[str, object]]) -> dict:
    repeated = sorted(k for k, n in collections.Counter(k for k, _ in pairs).items() if n > 1)
    if repeated:  # json would silently keep the last one
        raise ValueError(f"the key(s) {', '.join(map(repr, repeated))} appear twice in one object")
    return dict(pairs)


def _reject_constant(name: str):
    raise ValueError(f"{name} is not allowed in an RLC file (scores are integers 1-5, weights finite numbers)")


def load_use_cases(path) -> list[UseCase]:
    """Use cases from a JSON file; ``"thesis"`` means the 15 use cases shipped with the package."""
    if str(path) == "thesis":
        if Path("thesis").exists():
            raise RLCError("'thesis' names both the built-in use cases and a file in this folder; "
                           "write ./thesis for the file")
        return thesis_use_cases()
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise RLCError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise RLCError(f"{path}: not a UTF-8 text file (byte {exc.start}); an RLC file is JSON text") from None
    return parse_use_cases(text, source=str(path))


def thesis_use_cases() -> list[UseCase]:
    """The 15 use cases of thesis chapter 4 (Tables 4.3-4.7), in the thesis' order."""
    text = resources.files(DATA_DIR[0]).joinpath(DATA_DIR[1], THESIS_FILE).read_text(encoding="utf-8")
    return parse_use_cases(text, source=f"{'/'.join(DATA_DIR)}/{THESIS_FILE}")


def template_text() -> str:
    """The JSON template a user copies to score a use case of their own."""
    return resources.files(DATA_DIR[0]).joinpath(DATA_DIR[1], TEMPLATE_FILE).read_text(encoding="utf-8")


# -- comparing use cases (§4.7) -------------------------------------------------------------------------
def rank(cases: Iterable[UseCase], *, include_not_achievable: bool = False) -> list[UseCase]:
    """Use cases from least to most complex (Table 4.9). Ties keep the input order.

    By default use cases with a variable at 5 are left out, as §4.2 says; Table 4.9 itself lists
    them, which ``include_not_achievable=True`` reproduces.
    """
    cases = list(cases)
    kept = cases if include_not_achievable else [c for c in cases if c.achievable]
    return sorted(kept, key=lambda c: c.score)


def score_distribution(cases: Iterable[UseCase]) -> np.ndarray:
    """Counts (4, 5): entry [i, k] is how many use cases scored VARIABLES[i] as k + 1 (Table 4.8)."""
    counts = np.zeros((len(VARIABLES), 5), dtype=int)
    for case in cases:
        for i, var in enumerate(VARIABLES):
            counts[i, case.scores[var] - 1] += 1
    return counts


def weight_sensitivity(case: UseCase) -> dict[str, float]:
    """dS/dw_i = (x_i - S) / sum(w) for each variable: how fast S moves per unit of that weight."""
    s, total = case.score, case.w.sum()
    return {var: float((case.x[i] - s) / total) for i, var in enumerate(VARIABLES)}


def weight_sweep(case: UseCase, variable: str, values: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """S as one weight runs over ``values`` (default 0..1 in steps of 0.05), the others fixed.

    Returns (values, S). A weight of 0 that would leave all weights zero gives NaN there.
    """
    if variable not in VARIABLES:
        raise RLCError(f"use case {case.name!r}: unknown variable {variable!r}; expected one of {VARIABLES}")
    values = np.linspace(0.0, 1.0, 21) if values is None else np.asarray(values, dtype=float)
    if np.any(~np.isfinite(values)) or np.any(values < 0):
        raise RLCError(f"use case {case.name!r}: swept weights must be finite and >= 0")
    i = VARIABLES.index(variable)
    others_w = case.w.sum() - case.w[i]
    others_wx = case.w @ case.x - case.w[i] * case.x[i]
    total = others_w + values
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(total > 0, (others_wx + values * case.x[i]) / np.where(total > 0, total, 1.0), np.nan)
    return values, s


# -- showing them ------------------------------------------------------------------------------------------
def paint(text: str, lvl: int, enabled: bool) -> str:
    """``text`` in the ANSI colour of level ``lvl`` when ``enabled`` (use only on a terminal)."""
    return f"{ANSI[lvl]}{text}{ANSI_RESET}" if enabled else text


def format_table(cases: Sequence[UseCase], *, colour: bool = False, ranked: bool = False) -> str:
    """A plain-text table: one row per use case with x (weight), S, its colour and the verdict."""
    short = {"observations": "obs", "actions": "act", "reward": "rew", "simulation": "sim"}
    width = max([len("use case")] + [len(c.name) for c in cases])
    head = ("  # " if ranked else "") + f"{'use case':<{width}}  " + "  ".join(f"{short[v] + ' (w)':>9}" for v in VARIABLES)
    head += f"  {'S':>6}  {'colour':<7} verdict"
    lines = [head, "-" * len(head)]
    for n, case in enumerate(cases, start=1):
        cells = []
        for var in VARIABLES:
            cell = f"{case.scores[var]} ({case.weights[var]:.2f})".rjust(9)
            cells.append(paint(cell, case.scores[var], colour))
        s = paint(f"{case.score:6.3f}", case.level, colour)
        name = paint(f"{case.colour:<7}", case.level, colour)
        verdict = case.verdict if case.achievable else paint(case.verdict.upper(), NOT_ACHIEVABLE, colour)
        prefix = f"{n:3d} " if ranked else ""
        lines.append(f"{prefix}{case.name:<{width}}  " + "  ".join(cells) + f"  {s}  {name} {verdict}")
    return "\n".join(lines)


def plot_overview(cases: Sequence[UseCase], ax=None, *, title: str = "RLC overview"):
    """A colour-coded grid: one row per use case, the four scores and S, each in its colour.

    Cells show the score (and the weight under it); not-achievable use cases are marked with a cross.
    Returns the figure.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    cases = list(cases)
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.2, 0.42 * len(cases) + 1.6))
    fig = ax.figure
    grid = np.array([[c.scores[v] for v in VARIABLES] + [c.level] for c in cases])
    cmap = ListedColormap([PLOT_COLOURS[k] for k in range(1, 6)])
    ax.imshow(grid, cmap=cmap, vmin=0.5, vmax=5.5, aspect="auto")
    for r, case in enumerate(cases):
        for col, var in enumerate(VARIABLES):
            ax.text(col, r, f"{case.scores[var]}  (w {case.weights[var]:.1f})", ha="center", va="center", fontsize=8,
                    color="white" if case.scores[var] >= 4 else "black")
        ax.text(len(VARIABLES), r, f"{case.score:.3f}" + ("" if case.achievable else "  \u2717"),
                ha="center", va="center", fontsize=8, fontweight="bold", color="white" if case.level >= 4 else "black")
    ax.set_xticks(range(len(VARIABLES) + 1), [v for v in VARIABLES] + ["RLC score S"])
    ax.set_yticks(range(len(cases)), [c.name for c in cases])
    ax.set_xlabel("general variable (score 1-5, weight w)")
    ax.set_ylabel("use case")
    ax.set_title(title)
    ax.grid(False)
    ax.tick_params(length=0)
    handles = [Patch(color=PLOT_COLOURS[k], label=f"{k} {COLOURS[k]}: {LEVELS[k]}") for k in range(1, 6)]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              title="\u2717 = a variable at 5", title_fontsize=8)
    return fig


def plot_sensitivity(case: UseCase, ax=None):
    """S of ``case`` as each weight in turn sweeps 0..1, the others kept; the dot marks the panel's weight."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    styles = ("-", "--", "-.", ":")
    markers = ("o", "s", "^", "D")
    drawn = {}                                   # variable -> its curve, to name curves that coincide
    for k, var in enumerate(VARIABLES):
        values, s = weight_sweep(case, var)
        same = [v for v, (vv, ss) in drawn.items() if np.array_equal(vv, values) and np.allclose(ss, s, equal_nan=True)]
        label = f"{var} (x = {case.scores[var]}, w = {case.weights[var]:g})"
        if same:
            label += f": same curve as {same[0]}"
        # distinct dash, marker and marker offset: curves that coincide still show every marker
        line, = ax.plot(values, s, ls=styles[k % 4], marker=markers[k % 4], markevery=(k % 4, 4), ms=5,
                        mfc="none", lw=1.6, label=label)
        ax.plot([case.weights[var]], [case.score], markers[k % 4], color=line.get_color(), ms=8, mec="k", zorder=3)
        drawn[var] = (values, s)
    ax.set_xlabel("weight of one variable (-), the others kept")
    ax.set_ylabel("RLC score S (-)")
    ax.set_ylim(1, 5)
    ax.set_title(f"{case.name}: how S = {case.score:.2f} moves with one weight\n(filled marker: the panel's weight)",
                 fontsize=10)
    ax.legend(fontsize=8)
    return ax.figure

"""The course's matplotlib house style, figure saving, and the grid plots chapters 01-02 share.

Every figure in the course has labelled axes with units (write "(-)" for dimensionless quantities),
a title that says what is compared, and is saved under ``outputs/`` by :func:`save_figure`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

HOUSE_STYLE = {
    "figure.figsize": (6.4, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 120,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.frameon": False,
    "lines.linewidth": 1.6,
    "image.cmap": "viridis",
}

OUTPUT_ENV_VAR = "IRL_COURSE_OUTPUTS"

# Arrows for the four grid actions used by FrozenLake (left, down, right, up) ...
FROZENLAKE_ARROWS = ("\u2190", "\u2193", "\u2192", "\u2191")
# ... and by CliffWalking (up, right, down, left).
CLIFFWALKING_ARROWS = ("\u2191", "\u2192", "\u2193", "\u2190")


def use_style() -> None:
    """Apply the house style to matplotlib's global settings."""
    import matplotlib as mpl

    mpl.rcParams.update(HOUSE_STYLE)


def output_dir() -> Path:
    """Where figures go: ``$IRL_COURSE_OUTPUTS`` or ``./outputs`` (created on demand)."""
    path = Path(os.environ.get(OUTPUT_ENV_VAR, "outputs"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def save_figure(fig, name: str) -> Path:
    """Save ``fig`` as ``outputs/<name>.png`` and return the path."""
    path = output_dir() / (name if name.endswith(".png") else f"{name}.png")
    fig.savefig(path)
    return path


def plot_grid_values(ax, values, shape, *, policy=None, arrows=FROZENLAKE_ARROWS, labels=None,
                     title="", cbar_label="value (-)", terminal=None):
    """Draw per-state ``values`` on a grid of ``shape`` (rows, cols), with an arrow per state for
    a deterministic ``policy`` and optional text ``labels`` (e.g. FrozenLake's S/F/H/G letters).

    Terminal states get no arrow. Returns the image so callers can add their own colour bar.
    """
    values = np.asarray(values, dtype=float)
    rows, cols = shape
    if values.shape != (rows * cols,):
        raise ValueError(f"values has shape {values.shape}, expected ({rows * cols},) for a {rows}x{cols} grid")
    image = ax.imshow(values.reshape(shape), origin="upper")
    ax.figure.colorbar(image, ax=ax, label=cbar_label, fraction=0.046, pad=0.04)
    ax.set_xticks(range(cols))
    ax.set_yticks(range(rows))
    ax.set_xlabel("column (-)")
    ax.set_ylabel("row (-)")
    ax.grid(False)
    for s in range(rows * cols):
        r, c = divmod(s, cols)
        text = "" if labels is None else str(labels[s])
        if policy is not None and (terminal is None or not terminal[s]):
            text = (text + " " if text else "") + arrows[int(policy[s])]
        if text:
            ax.text(c, r, text, ha="center", va="center", color="white", fontsize=9)
    if title:
        ax.set_title(title)
    return image

"""The figure at the top of the README and of the website's home page, drawn from data the package ships.

Left: the ten human demonstrations of chapter 11's task (hang a piece of meat on a hook), recorded with a
simulated VIVE tracker and calibrated into the robot's base frame (``irl_course/data/meat_hook_demos.npz``).
Right: chapter 07's imitation result on Pendulum-v1, behaviour cloning against GAIL by the number of expert
trajectories (``irl_course/data/gail_curves.npz``, two seeds each).

    .venv/bin/python book/make_figure.py        # rewrites book/_static/course_figure.png
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

OUT = Path(__file__).resolve().parent / "_static" / "course_figure.png"


def _data(name: str) -> dict:
    with resources.as_file(resources.files("irl_course") / "data" / name) as path:
        return dict(np.load(path, allow_pickle=False))


def draw(out: Path = OUT) -> Path:
    demos, curves = _data("meat_hook_demos.npz"), _data("gail_curves.npz")
    fig = plt.figure(figsize=(9.0, 3.4), layout="constrained")
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    offsets, flat = demos["paths_offsets"], demos["paths_flat"]
    for i, (a, b) in enumerate(zip(offsets[:-1], offsets[1:])):
        path = flat[a:b]
        ax3d.plot(*path.T, lw=1.2, alpha=0.8, label="human demonstrations" if i == 0 else None)
    ax3d.scatter(*flat[offsets[1:] - 1].T, s=10, color="k", label="on the hook")
    ax3d.set(title="Ten human demonstrations (chapter 11)", xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax3d.view_init(elev=22, azim=-60)
    ax3d.tick_params(labelsize=7)
    for axis in (ax3d.xaxis, ax3d.yaxis, ax3d.zaxis):
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    ax3d.legend(fontsize=8, loc="upper right")
    ax = fig.add_subplot(1, 2, 2)
    counts = curves["counts"]
    for key, label in (("pendulum_count_bc", "behaviour cloning"), ("pendulum_count_gail", "GAIL")):
        runs = curves[key]
        ax.plot(counts, runs.mean(0), "o-", label=f"{label} (mean of {len(runs)} seeds)")
    ax.axhline(float(curves["pendulum_expert_return"]), color="k", ls="--", label="expert")
    ax.set(xscale="log", xlabel="expert trajectories", ylabel="greedy episode return",
           title="Imitation on Pendulum-v1 (chapter 07)")
    ax.legend(fontsize=8, loc="lower right")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(draw())

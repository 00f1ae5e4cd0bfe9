"""Chapter 09 in the tour: hand-eye calibration of a simulated VIVE tracker against known ground truth."""

from __future__ import annotations

import numpy as np

from irl_course.robot import se3
from irl_course.robot.calibration import calibrate, to_base


def demo_step(seed: int = 0) -> None:
    """Calibrate from 12 noisy simulated poses, print the true errors, save a 3-D figure of the session."""
    import matplotlib.pyplot as plt

    from irl_course.robot import vive
    from irl_course.utils import plotting

    session = vive.synthetic_session(12, seed=seed)
    cal = calibrate(session.T_base_tool, session.T_world_tracker)
    dt, dr = se3.pose_errors(cal.X, session.X_true)
    bt, br = se3.pose_errors(cal.T_world_base, session.T_world_base_true)
    print(f"hand-eye calibration (Tsai-Lenz, 12 poses, tracker noise {1e3 * session.tracker.position_sigma_m:.1f} mm / "
          f"{session.tracker.rotation_sigma_deg:.1f} deg)")
    print(f"true error of X: {1e3 * dt:.2f} mm, {np.degrees(dr):.3f} deg; "
          f"of T_world_base: {1e3 * bt:.2f} mm, {np.degrees(br):.3f} deg")
    plotting.use_style()
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    p = se3.translation(session.T_base_tool)
    q = se3.translation(to_base(session.T_world_tracker, cal.T_world_base))
    for a, b in zip(p, q):
        ax.plot(*np.stack([a, b]).T, color="0.6", lw=0.8)
    ax.scatter(*p.T, label="tool (robot)", color="C0")
    ax.scatter(*q.T, label="tracker (VIVE, mapped to base)", color="C1", marker="^")
    ax.scatter([0], [0], [0], color="k", marker="s", label="robot base")
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)",
           title="Calibration poses in the robot base frame (grey: the tool-tracker offset X)")
    ax.legend(loc="upper left", fontsize=8)
    plotting.save_figure(fig, "ch09_calibration_poses")
    plt.close(fig)

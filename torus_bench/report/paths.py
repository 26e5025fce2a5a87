"""Picture of a path: both arms at start, middle and end over the workpiece's path.

Like the paper's Figs. 4, 9 and 10. Uses matplotlib's object API with the Agg canvas (no
pyplot global state, no display); imported only by the CLI.
"""

from __future__ import annotations

import os

import numpy as np

from torus_bench.model import kinematics as kin
from torus_bench.report.files import atomic_path
from torus_bench.paths.path import WorkpiecePath, arm_joints


def save_path_figure(
    path: WorkpiecePath, out: str | os.PathLike[str], elbow: dict[str, int] | None = None,
    *, dpi: int = 120,
) -> None:
    """Draw the path and write a PNG to `out` atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    elbow = elbow or {}
    fig = Figure(figsize=(7.0, 5.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    s_dense = path.grid(400)
    x, _, _ = path.evaluate(s_dense)
    ax.plot(x[:, 0], x[:, 1], color="0.4", lw=1.0, ls="--", label="bar centre path")

    for arm in kin.ARMS:
        base = kin.base_xz(arm)
        ring = np.linspace(0.0, 2.0 * np.pi, 200)
        ax.plot(base[0] + kin.REACH_MAX * np.cos(ring), base[1] + kin.REACH_MAX * np.sin(ring),
                color="0.85", lw=0.8, zorder=0)
        wrist, _, _ = path.hand_poses(arm, s_dense)
        ax.plot(wrist[:, 0], wrist[:, 1], color="C0" if arm == "left" else "C3", lw=0.8,
                alpha=0.6)
        ax.plot(*base, marker="^", ms=12, color="k", zorder=5)

    drawn = [x[:, :2], np.array([kin.base_xz(a) for a in kin.ARMS])]
    s_show = np.array([path.s_start, 0.5 * (path.s_start + path.s_end), path.s_end])
    shades = (0.35, 0.65, 1.0)
    x_show, _, _ = path.evaluate(s_show)
    half = 0.5 * kin.BAR_LENGTH
    for k, (sk, shade) in enumerate(zip(s_show, shades, strict=True)):
        xc, zc, a = x_show[k]
        ends = np.array([[xc - half * np.cos(a), zc - half * np.sin(a)],
                         [xc + half * np.cos(a), zc + half * np.sin(a)]])
        ax.plot(ends[:, 0], ends[:, 1], color="goldenrod", lw=5, alpha=shade,
                solid_capstyle="butt", label=f"bar at s = {sk:g}")
        drawn.append(ends)
        for arm in kin.ARMS:
            q = arm_joints(path, arm, np.array([sk]), elbow.get(arm)).q
            elb = kin.elbow_points(arm, q)[0]
            wrist, _ = kin.forward_kinematics(arm, q)
            pts = np.array([kin.base_xz(arm), elb, wrist[0]])
            drawn.append(pts)
            ax.plot(pts[:, 0], pts[:, 1], "-o", color="C0" if arm == "left" else "C3", lw=2.5,
                    ms=4, alpha=shade)

    # Frame what was drawn (the reach circles would make the arms small).
    pts = np.vstack(drawn)
    lo, hi = pts.min(axis=0) - 0.15, pts.max(axis=0) + 0.15
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1] - 0.15, hi[1])  # room for the legend
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"{path.name}: arms at start, middle and end (left blue, right red)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower center", fontsize=8, ncols=2)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)

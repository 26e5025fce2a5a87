"""Writing paths: the path file (TOML, torus_bench.paths.files.path_to_toml), a picture of a
path with both arms at start, middle and end (like the paper's Figs. 4, 9 and 10), and the
initial and optimised path side by side (like its Fig. 8). Figures via report.figures."""

from __future__ import annotations

import os

import numpy as np

from torus_bench.model import kinematics as kin
from torus_bench.paths.files import path_to_toml
from torus_bench.paths.path import BSplinePath, WorkpiecePath, arm_joints
from torus_bench.report.colours import ARM_COLOURS, BAR_COLOUR
from torus_bench.report.figures import legend_once, new_figure, save_figure
from torus_bench.report.files import write_text_atomic


def save_path_figure(
    path: WorkpiecePath, out: str | os.PathLike[str], elbow: dict[str, int] | None = None,
    *, dpi: int = 120,
) -> None:
    """Draw the path and write a PNG to `out` atomically."""
    elbow = elbow or {}
    fig = new_figure((7.0, 5.6), layout=None)
    ax = fig.add_subplot()
    s_dense = path.grid(400)
    x, _, _ = path.evaluate(s_dense)
    ax.plot(x[:, 0], x[:, 1], color="0.4", lw=1.0, ls="--", label="bar centre path")

    for arm in kin.ARMS:
        base = kin.base_xz(arm)
        ring = np.linspace(0.0, 2.0 * np.pi, 200)
        ax.plot(base[0] + kin.REACH_MAX * np.cos(ring), base[1] + kin.REACH_MAX * np.sin(ring),
                color="0.85", lw=0.8, zorder=0, label="reach of each arm")
        wrist, _, _ = path.hand_poses(arm, s_dense)
        ax.plot(wrist[:, 0], wrist[:, 1], color=ARM_COLOURS[arm], lw=0.8,
                alpha=0.6, label=f"{arm} wrist path")
        ax.plot(*base, marker="^", ms=12, color="k", zorder=5, ls="none", label="shoulder (arm base)")

    drawn = [x[:, :2], np.array([kin.base_xz(a) for a in kin.ARMS])]
    s_show = np.array([path.s_start, 0.5 * (path.s_start + path.s_end), path.s_end])
    shades = (0.35, 0.65, 1.0)
    x_show, _, _ = path.evaluate(s_show)
    half = 0.5 * kin.BAR_LENGTH
    for k, (sk, shade) in enumerate(zip(s_show, shades, strict=True)):
        xc, zc, a = x_show[k]
        ends = np.array([[xc - half * np.cos(a), zc - half * np.sin(a)],
                         [xc + half * np.cos(a), zc + half * np.sin(a)]])
        ax.plot(ends[:, 0], ends[:, 1], color=BAR_COLOUR, lw=5, alpha=shade,
                solid_capstyle="butt", label=f"bar at s = {sk:g}")
        drawn.append(ends)
        for arm in kin.ARMS:
            q = arm_joints(path, arm, np.array([sk]), elbow.get(arm)).q
            elb = kin.elbow_points(arm, q)[0]
            wrist, _ = kin.forward_kinematics(arm, q)
            pts = np.array([kin.base_xz(arm), elb, wrist[0]])
            drawn.append(pts)
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=ARM_COLOURS[arm], lw=2.5,
                    ms=4, alpha=shade, label=f"{arm} arm")

    # Frame what was drawn (the reach circles would make the arms small).
    pts = np.vstack(drawn)
    lo, hi = pts.min(axis=0) - 0.15, pts.max(axis=0) + 0.15
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1] - 0.35, hi[1])  # room for the legend (three rows)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"{path.name}: arms at start, middle and end (left blue, right red)")
    ax.grid(True, lw=0.3)
    legend_once(ax, loc="lower center", fontsize=8, ncols=3)
    save_figure(fig, out, dpi=dpi)


def _draw_pose(ax, path: BSplinePath, s: float, *, alpha: float, lw: float,  # noqa: ANN001
               bar_colour: str, arms: bool = True, bar_label: str = "bar") -> list[np.ndarray]:
    """Both arms and the bar at path parameter s; returns the points drawn (for framing). The
    lines are named for the legend (legend_once keeps one entry per name)."""
    (xc, zc, a), = path.evaluate(np.array([s]))[0]
    half = 0.5 * kin.BAR_LENGTH
    ends = np.array([[xc - half * np.cos(a), zc - half * np.sin(a)],
                     [xc + half * np.cos(a), zc + half * np.sin(a)]])
    ax.plot(ends[:, 0], ends[:, 1], color=bar_colour, lw=4 * lw, alpha=alpha,
            solid_capstyle="butt", label=bar_label)
    drawn = [ends]
    for arm in kin.ARMS if arms else ():
        q = arm_joints(path, arm, np.array([s]), path.elbow.get(arm)).q
        wrist, _ = kin.forward_kinematics(arm, q)
        pts = np.array([kin.base_xz(arm), kin.elbow_points(arm, q)[0], wrist[0]])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=ARM_COLOURS[arm], lw=2 * lw, ms=3,
                alpha=alpha, label=f"{arm} arm")
        drawn.append(pts)
    return drawn


def save_path_comparison(initial: BSplinePath, optimised: BSplinePath,
                         out: str | os.PathLike[str], *, title: str = "",
                         dpi: int = 120) -> None:
    """Bar-centre paths (initial dashed, optimised solid), the bar every so often along the
    optimised path, both arms at its start, middle and end, and both sets of control points."""
    fig = new_figure((7.4, 5.8))
    ax = fig.add_subplot()
    drawn: list[np.ndarray] = [np.array([kin.base_xz(a) for a in kin.ARMS])]
    for path, style, colour, label in ((initial, "--", "0.45", "initial path"),
                                       (optimised, "-", "C2", "optimised path")):
        x, _, _ = path.evaluate(path.grid(400))
        ax.plot(x[:, 0], x[:, 1], style, color=colour, lw=1.6, label=f"{label} (bar centre)")
        cp = path.control_points
        ax.plot(cp[:, 0], cp[:, 1], ":", marker="s", ms=4, color=colour, lw=0.8, alpha=0.8,
                label=f"{label}: control points")
        drawn.append(x[:, :2])
    # ghost bars along the optimised path, like the paper's Fig. 8
    for s in np.linspace(optimised.s_start, optimised.s_end, 9)[1:-1]:
        drawn += _draw_pose(ax, optimised, float(s), alpha=0.3, lw=0.6, bar_colour=BAR_COLOUR,
                            arms=False, bar_label="bar along the optimised path")
    mid_i = 0.5 * (initial.s_start + initial.s_end)
    drawn += _draw_pose(ax, initial, mid_i, alpha=0.3, lw=0.8, bar_colour="0.5",
                        bar_label="bar, initial path (middle)")
    for s, shade in zip((optimised.s_start, 0.5 * (optimised.s_start + optimised.s_end),
                         optimised.s_end), (0.45, 0.75, 1.0), strict=True):
        drawn += _draw_pose(ax, optimised, float(s), alpha=shade, lw=1.2, bar_colour=BAR_COLOUR,
                            bar_label="bar along the optimised path")
    for arm in kin.ARMS:
        ax.plot(*kin.base_xz(arm), marker="^", ms=12, color="k", zorder=5, ls="none",
                label="shoulder (arm base)")
    pts = np.vstack(drawn)
    lo, hi = pts.min(axis=0) - 0.12, pts.max(axis=0) + 0.12
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1] - 0.1, hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title or f"{optimised.name}: initial and optimised path "
                 "(arms at start, middle, end of the optimised path)", fontsize=9)
    ax.grid(True, lw=0.3)
    legend_once(fig, axes=[ax], loc="outside lower center", fontsize=8, ncols=3)
    save_figure(fig, out, dpi=dpi)


def write_path_file(path: BSplinePath, file: str | os.PathLike[str], *, comment: str = "") -> None:
    """Write `path` to `file` atomically."""
    write_text_atomic(file, path_to_toml(path, comment=comment))

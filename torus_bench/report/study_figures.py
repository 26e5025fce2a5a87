"""Figures of the results: the initial and the optimised path with the arms (like the paper's
Fig. 8) and maximum payloads beside the paper's.

matplotlib's object API with the Agg canvas (no pyplot, no display), imported inside the
functions; PNGs written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from torus_bench.model import kinematics as kin
from torus_bench.report.files import atomic_path
from torus_bench.paths.path import BSplinePath, arm_joints

ARM_COLOURS: Mapping[str, str] = {"left": "C0", "right": "C3"}


def _figure(size: tuple[float, float]):  # -> matplotlib.figure.Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _draw_pose(ax, path: BSplinePath, s: float, *, alpha: float, lw: float,  # noqa: ANN001
               bar_colour: str, arms: bool = True) -> list[np.ndarray]:
    """Both arms and the bar at path parameter s; returns the points drawn (for framing)."""
    (xc, zc, a), = path.evaluate(np.array([s]))[0]
    half = 0.5 * kin.BAR_LENGTH
    ends = np.array([[xc - half * np.cos(a), zc - half * np.sin(a)],
                     [xc + half * np.cos(a), zc + half * np.sin(a)]])
    ax.plot(ends[:, 0], ends[:, 1], color=bar_colour, lw=4 * lw, alpha=alpha,
            solid_capstyle="butt")
    drawn = [ends]
    for arm in kin.ARMS if arms else ():
        q = arm_joints(path, arm, np.array([s]), path.elbow.get(arm)).q
        wrist, _ = kin.forward_kinematics(arm, q)
        pts = np.array([kin.base_xz(arm), kin.elbow_points(arm, q)[0], wrist[0]])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=ARM_COLOURS[arm], lw=2 * lw, ms=3,
                alpha=alpha)
        drawn.append(pts)
    return drawn


def save_path_comparison(initial: BSplinePath, optimised: BSplinePath,
                         out: str | os.PathLike[str], *, title: str = "",
                         dpi: int = 120) -> None:
    """Bar-centre paths (initial dashed, optimised solid), the bar every so often along the
    optimised path, both arms at its start, middle and end, and both sets of control points."""
    fig = _figure((7.4, 5.8))
    ax = fig.add_subplot()
    drawn: list[np.ndarray] = [np.array([kin.base_xz(a) for a in kin.ARMS])]
    for path, style, colour, label in ((initial, "--", "0.45", "initial path"),
                                       (optimised, "-", "C2", "optimised path")):
        x, _, _ = path.evaluate(path.grid(400))
        ax.plot(x[:, 0], x[:, 1], style, color=colour, lw=1.6, label=f"{label} (bar centre)")
        cp = path.control_points
        ax.plot(cp[:, 0], cp[:, 1], ":", marker="s", ms=4, color=colour, lw=0.8, alpha=0.8)
        drawn.append(x[:, :2])
    # ghost bars along the optimised path, like the paper's Fig. 8
    for s in np.linspace(optimised.s_start, optimised.s_end, 9)[1:-1]:
        drawn += _draw_pose(ax, optimised, float(s), alpha=0.3, lw=0.6, bar_colour="goldenrod",
                            arms=False)
    mid_i = 0.5 * (initial.s_start + initial.s_end)
    drawn += _draw_pose(ax, initial, mid_i, alpha=0.3, lw=0.8, bar_colour="0.5")
    for s, shade in zip((optimised.s_start, 0.5 * (optimised.s_start + optimised.s_end),
                         optimised.s_end), (0.45, 0.75, 1.0), strict=True):
        drawn += _draw_pose(ax, optimised, float(s), alpha=shade, lw=1.2, bar_colour="goldenrod")
    for arm in kin.ARMS:
        ax.plot(*kin.base_xz(arm), marker="^", ms=12, color="k", zorder=5)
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
    ax.legend(loc="lower center", fontsize=8, ncols=2)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)


def save_payload_bars(cases: Sequence[str], systems: Sequence[str],
                      ours_lb: Mapping[tuple[str, str], float],
                      paper_lb: Mapping[tuple[str, str], float],
                      out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Grouped bars (log scale): our maximum payload [lb] beside the paper's, per case and
    system; keys (case, system); a missing key leaves its bar out."""
    fig = _figure((8.0, 4.2))
    ax = fig.add_subplot()
    width = 0.8 / (2 * len(systems))
    xs = np.arange(len(cases))
    for k, system in enumerate(systems):
        for j, (values, hatch, who) in enumerate(((ours_lb, "", "ours"),
                                                  (paper_lb, "//", "paper"))):
            pos = xs + (2 * k + j - len(systems) + 0.5) * width
            h = [values.get((c, system), np.nan) for c in cases]
            ax.bar(pos, h, width, color=f"C{k}", hatch=hatch, edgecolor="k", lw=0.4,
                   alpha=1.0 if who == "ours" else 0.55, label=f"{system} ({who})")
    ax.set_xticks(xs, list(cases))
    ax.set_yscale("log")
    ax.set_ylabel("maximum payload [lb]")
    ax.set_title("Maximum payload: ours (solid) and the paper's (hatched)", fontsize=9)
    ax.grid(True, axis="y", lw=0.3, which="both")
    ax.legend(fontsize=7, ncols=len(systems), loc="upper left")
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)

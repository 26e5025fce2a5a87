"""Figures of a planned trajectory: the phase plane (like the paper's Figs. 5-7) and the torques
against their limits over time.

matplotlib's object API with the Agg canvas (no pyplot, no display); matplotlib is imported
inside the functions, so importing this module costs nothing. PNGs are written atomically.
"""

from __future__ import annotations

import os

import numpy as np

from torus_bench.report.files import atomic_path
from torus_bench.planning.trajectory import Trajectory

# The maximum velocity curve can be huge where the bounds barely restrict speed (X_CAP); the
# plot shows it up to this multiple of the trajectory's top speed.
MVC_VIEW_FACTOR = 2.5


def _figure(size: tuple[float, float]):  # -> matplotlib.figure.Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _title(traj: Trajectory) -> str:
    extra = ""
    if traj.bounds.force_limit is not None:
        extra = f", grip forces <= {traj.bounds.force_limit:g} N"
    return (f"{traj.system}, payload {traj.payload:g} kg, planner {traj.planner}, "
            f"N = {traj.gridpoints}{extra}: T = {traj.duration:.4f} s")


def save_phase_plane(traj: Trajectory, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """s' against s: the maximum velocity curve sqrt(x_mvc) and the trajectory; PNG to `out`.

    Where no speed is admissible (x_mvc < 0: the pose cannot be held even at rest) the grid
    points are marked on the axis.
    """
    fig = _figure((7.5, 4.8))
    ax = fig.add_subplot()
    s_grid, sd_grid = traj.phase_plane()
    top = float(np.max(traj.sd)) if traj.sd.size else 0.0
    if traj.mvc is not None:
        mvc = np.asarray(traj.mvc, dtype=float)
        ok = mvc >= 0.0
        curve = np.where(ok, np.sqrt(np.maximum(mvc, 0.0)), np.nan)
        ax.plot(s_grid, curve, color="C3", lw=1.4, label="maximum velocity curve")
        if not ok.all():
            ax.plot(s_grid[~ok], np.zeros(int(np.sum(~ok))), "x", color="C3",
                    label="no admissible speed")
        finite = curve[np.isfinite(curve)]
        if finite.size:
            top = max(top, min(float(finite.max()), MVC_VIEW_FACTOR * top))
    hi = traj.info.get("controllable_hi")
    if isinstance(hi, np.ndarray) and hi.shape == s_grid.shape:
        ax.plot(s_grid, np.sqrt(np.maximum(hi, 0.0)), color="0.55", lw=0.9, ls="--",
                label="controllable set (upper end)")
    ax.plot(traj.s, traj.sd, color="C0", lw=1.8, label="trajectory")
    ax.set_xlim(float(s_grid[0]), float(s_grid[-1]))
    ax.set_ylim(0.0, 1.08 * top if top > 0 else 1.0)
    ax.set_xlabel("s")
    ax.set_ylabel("s' [1/s]")
    ax.set_title(_title(traj), fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)


def save_torques(traj: Trajectory, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Each motor's torque against its limits over time, one column per arm; for the pair a
    last row with each hand's grip forces (and the force limit when there is one)."""
    arms = traj.hands
    pair = len(arms) > 1
    n_rows = 3 + (1 if pair else 0)
    fig = _figure((5.2 * len(arms), 2.0 * n_rows + 0.6))
    axes = fig.subplots(n_rows, len(arms), sharex=True, squeeze=False)
    limits = traj.bounds.torque_limits
    for col, arm in enumerate(arms):
        names = [a for a in traj.actuators if a.startswith(f"{arm}_")]
        for row, name in enumerate(names[:3]):
            k = traj.actuators.index(name)
            ax = axes[row, col]
            ax.plot(traj.t, traj.tau[:, k], color="C0", lw=1.2)
            for sign in (1.0, -1.0):
                ax.axhline(sign * limits[k], color="C3", lw=0.9, ls="--")
            ax.set_ylabel(f"{name} [N m]", fontsize=8)
            ax.grid(True, lw=0.3)
        if pair:
            ax = axes[3, col]
            h = traj.hands.index(arm)
            for c, comp in enumerate(("fx", "fz")):
                ax.plot(traj.t, traj.grip[:, 3 * h + c], lw=1.1, label=comp, color=f"C{c}")
            if traj.bounds.force_limit is not None:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * traj.bounds.force_limit, color="C3", lw=0.9, ls="--")
            ax.set_ylabel(f"{arm} grip [N]", fontsize=8)
            ax.legend(fontsize=7, loc="best")
            ax.grid(True, lw=0.3)
        axes[-1, col].set_xlabel("t [s]")
    fig.suptitle(_title(traj) + f"; max |tau|/limit = {traj.max_torque_ratio:.4f}", fontsize=9)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)

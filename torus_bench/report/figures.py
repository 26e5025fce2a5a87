"""Figures: the one figure helper (`new_figure`, `save_figure`), a planned trajectory's phase
plane (like the paper's Figs. 5-7) and torques against their limits, a replay's applied torques
and tracking errors, and maximum payloads beside the paper's. Paths are drawn in
torus_bench.report.paths, a comparison's bars in torus_bench.report.compare.

matplotlib's object API with the Agg canvas (no pyplot, no display); matplotlib is imported
inside the functions, so importing this module costs nothing. PNGs are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from torus_bench.planning.trajectory import Trajectory
from torus_bench.report.files import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# The maximum velocity curve can be huge where the bounds barely restrict speed (X_CAP); the
# plot shows it up to this multiple of the trajectory's top speed.
MVC_VIEW_FACTOR = 2.5


def new_figure(size: tuple[float, float], *, layout: str | None = "constrained") -> Figure:
    """A matplotlib Figure on the Agg canvas: no pyplot global state, no display needed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Write `fig` as a PNG to `out`, atomically."""
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)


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
    fig = new_figure((7.5, 4.8))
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
    save_figure(fig, out, dpi=dpi)


def save_torques(traj: Trajectory, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Each motor's torque against its limits over time, one column per arm; for the pair a
    last row with each hand's grip forces (and the force limit when there is one)."""
    arms = traj.hands
    pair = len(arms) > 1
    n_rows = 3 + (1 if pair else 0)
    fig = new_figure((5.2 * len(arms), 2.0 * n_rows + 0.6))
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
    save_figure(fig, out, dpi=dpi)


def save_replay_torques(traj: Any, rep: Any, joint_names: tuple[str, ...], out: str | os.PathLike[str],
                        *, title: str = "", dpi: int = 110) -> None:
    """One panel per motor: planned torque, the torque MuJoCo applied (feedforward + PD,
    clipped), the limits; a last panel with the joint tracking error."""
    motors = traj.actuators
    n_arms = len(traj.hands)
    rows = 3 + 1
    fig = new_figure((5.0 * n_arms, 1.9 * rows + 0.7))
    axes = fig.subplots(rows, n_arms, sharex=True, squeeze=False)
    for col, arm in enumerate(traj.hands):
        names = [m for m in motors if m.startswith(f"{arm}_")]
        for row, name in enumerate(names[:3]):
            k = motors.index(name)
            ax = axes[row, col]
            limit = float(rep.limits[k])
            ax.plot(traj.t, traj.tau[:, k], color="0.55", lw=1.6, label="planned")
            ax.plot(rep.t[:-1], rep.ctrl[:, k], color="C0", lw=0.9, label="applied (MuJoCo)")
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit, color="C3", lw=0.8, ls="--")
            ax.set_ylabel(f"{name} [N m]", fontsize=8)
            ax.grid(True, lw=0.3)
            if row == 0:
                ax.legend(fontsize=7, loc="best")
        ax = axes[3, col]
        cols = [j for j, joint in enumerate(joint_names) if joint.startswith(f"{arm}_")]
        err = rep.qpos - rep.ref.q
        for j in cols:
            ax.plot(rep.t, 1e3 * err[:, j], lw=0.9, label=joint_names[j])
        ax.set_ylabel("q - q_ref [mrad]", fontsize=8)
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(title or f"{traj.system}, payload {traj.payload:g} kg: replay", fontsize=9)
    save_figure(fig, out, dpi=dpi)


def save_contact_replay(rep: Any, out: str | os.PathLike[str], *, title: str = "",
                        dpi: int = 110) -> None:
    """The contact replay (sim/contact.py) per pad: the normal force f_n and the force across
    the bar f . n that MuJoCo's contacts carried against the plan's, the moment about the grip
    point, and the slip along the pad face with the +-1 mm limit."""
    from torus_bench.sim.contact import FORCE_WINDOW_S, HANDS, SLIP_LIMIT_M

    rows = (("f_n", "f_n [N]"), ("f_t", "f . n [N]"), ("moment", "moment [N m]"))
    fig = new_figure((10.0, 1.9 * (len(rows) + 1) + 0.7))
    axes = fig.subplots(len(rows) + 1, len(HANDS), sharex=True, squeeze=False)
    t = rep.t[:-1]
    for col, hand in enumerate(HANDS):
        for row, (sim, label) in enumerate(rows):
            ax = axes[row, col]
            ax.plot(t, getattr(rep, sim)[:, col], color="#9ecae1", lw=0.4,
                    label="MuJoCo contact, per step")
            ax.plot(t, getattr(rep, f"{sim}_ref")[:, col], color="0.45", lw=1.8, label="plan")
            mean = rep.windowed(sim, FORCE_WINDOW_S)
            ax.plot(t[len(t) - len(mean):], mean[:, col], color="C0", lw=0.9,
                    label=f"MuJoCo, {1e3 * FORCE_WINDOW_S:g} ms mean")
            ax.set_ylabel(f"{hand} {label}", fontsize=8)
            ax.grid(True, lw=0.3)
            if row == 0:
                ax.legend(fontsize=7, loc="best")
        ax = axes[len(rows), col]
        ax.plot(rep.t, 1e3 * rep.slip[:, col], color="C0", lw=0.9, label="slip along the face")
        for sign in (1.0, -1.0):
            ax.axhline(sign * 1e3 * SLIP_LIMIT_M, color="C3", lw=0.8, ls="--")
        ax.set_ylabel(f"{hand} slip [mm]", fontsize=8)
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
    fig.suptitle(title or (f"contact replay, {rep.payload:g} kg, MuJoCo mu {rep.friction_sim:g} "
                           f"(plan {rep.friction_plan:g}, grip reserve {rep.grip_reserve:g})"),
                 fontsize=9)
    save_figure(fig, out, dpi=dpi)


def save_payload_bars(cases: Sequence[str], systems: Sequence[str],
                      ours_lb: Mapping[tuple[str, str], float],
                      paper_lb: Mapping[tuple[str, str], float],
                      out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Grouped bars (log scale): our maximum payload [lb] beside the paper's, per case and
    system; keys (case, system); a missing key leaves its bar out."""
    fig = new_figure((8.0, 4.2))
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
    save_figure(fig, out, dpi=dpi)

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
from torus_bench.report.colours import LIMIT_RGB, hex_colour
from torus_bench.report.files import atomic_path
from torus_bench.sim.contact import FORCE_WINDOW_S, HANDS, SLIP_LIMIT_M

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# The maximum velocity curve can be huge where the bounds barely restrict speed (X_CAP); the
# plot shows it up to this multiple of the trajectory's top speed.
MVC_VIEW_FACTOR = 2.5
LIMIT_COLOUR = hex_colour(LIMIT_RGB)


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


S_LABEL = "path parameter s [-]"  # s is the path's dimensionless spline parameter


def _title(traj: Trajectory, case: str = "") -> str:
    extra = ""
    if traj.bounds.force_limit is not None:
        extra = f", grip forces <= {traj.bounds.force_limit:g} N"
        b = traj.bounds
        if b.grip == "cone":
            extra += f" (cone grip, mu {b.friction:g}, reserve {b.grip_reserve:g})"
        elif b.grip != "world":
            extra += f" ({b.grip} grip)"
    head = f"{case}: " if case else ""
    return (f"{head}{traj.system}, payload {traj.payload:g} kg, planner {traj.planner}, "
            f"N = {traj.gridpoints}{extra}: T = {traj.duration:.4f} s")


def _limit_lines(ax: Any, value: float, label: str) -> None:
    """The +-value limit as two red dashed lines under one legend entry (`label`)."""
    for sign in (1.0, -1.0):
        ax.axhline(sign * value, color=LIMIT_COLOUR, lw=0.9, ls="--", label=label)


def legend_once(target: Any, *, axes: Sequence[Any] | None = None, **kwargs: Any) -> Any:
    """A legend with one entry per label (the +- limit lines share theirs), on an Axes or, with
    `axes`, on the Figure for the lines of those axes."""
    handles: dict[str, Any] = {}
    for ax in axes if axes is not None else [target]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    return target.legend(list(handles.values()), list(handles), **kwargs)


def save_phase_plane(traj: Trajectory, out: str | os.PathLike[str], *, case: str = "",
                     dpi: int = 120) -> None:
    """s' against s: the maximum velocity curve sqrt(x_mvc) and the trajectory; PNG to `out`;
    `case` names the case in the title.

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
    ax.set_xlabel(S_LABEL)
    ax.set_ylabel("s' = ds/dt [1/s]")
    ax.set_title("phase plane: " + _title(traj, case), fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")
    save_figure(fig, out, dpi=dpi)


def save_torques(traj: Trajectory, out: str | os.PathLike[str], *, case: str = "",
                 dpi: int = 120) -> None:
    """Each motor's torque against its limits over time, one column per arm; for the pair a
    last row with each hand's grip forces (and the force limit when there is one)."""
    arms = traj.hands
    pair = len(arms) > 1
    n_rows = 3 + (1 if pair else 0)
    fig = new_figure((5.2 * len(arms), 2.0 * n_rows + 0.9))
    axes = fig.subplots(n_rows, len(arms), sharex=True, squeeze=False)
    limits = traj.bounds.torque_limits
    for col, arm in enumerate(arms):
        names = [a for a in traj.actuators if a.startswith(f"{arm}_")]
        for row, name in enumerate(names[:3]):
            k = traj.actuators.index(name)
            ax = axes[row, col]
            ax.plot(traj.t, traj.tau[:, k], color="C0", lw=1.2, label="planned torque")
            _limit_lines(ax, float(limits[k]), "motor limit (±, per motor)")
            ax.set_ylim(-1.12 * float(limits[k]), 1.12 * float(limits[k]))  # limits off the frame
            ax.set_ylabel(f"{name} [N m]\nlimit ±{float(limits[k]):g}", fontsize=8)
            ax.grid(True, lw=0.3)
        if pair:
            ax = axes[3, col]
            h = traj.hands.index(arm)
            for c, comp in enumerate(("fx", "fz")):
                ax.plot(traj.t, traj.grip[:, 3 * h + c], lw=1.1, label=f"grip {comp}", color=f"C{c + 1}")
            if traj.bounds.force_limit is not None:
                _limit_lines(ax, traj.bounds.force_limit, f"force limit ±{traj.bounds.force_limit:g} N")
            ax.set_ylabel(f"{arm} grip [N]", fontsize=8)
            legend_once(ax, fontsize=7, loc="best")
            ax.grid(True, lw=0.3)
        axes[-1, col].set_xlabel("t [s]")
    legend_once(fig, axes=[a for a in axes[:3].ravel()], fontsize=8, ncols=2, loc="outside lower center")
    fig.suptitle(_title(traj, case) + f"; max |tau|/limit = {traj.max_torque_ratio:.4f}", fontsize=9)
    save_figure(fig, out, dpi=dpi)


def save_replay_torques(traj: Any, rep: Any, joint_names: tuple[str, ...], out: str | os.PathLike[str],
                        *, title: str = "", dpi: int = 110) -> None:
    """One panel per motor: planned torque, the torque MuJoCo applied (feedforward + PD,
    clipped), the limits; a last panel with the joint tracking error. The pair's right wrist
    is no joint of its own (the chain closes there; robots/mjcf/pair): its angle follows from
    the others, psi_r = theta_l + phi_l + psi_l - theta_r - phi_r + pi, and so does its error,
    drawn dashed and named so."""
    motors = traj.actuators
    n_arms = len(traj.hands)
    rows = 3 + 1
    fig = new_figure((5.0 * n_arms, 1.9 * rows + 1.1))
    axes = fig.subplots(rows, n_arms, sharex=True, squeeze=False)
    err = rep.qpos - rep.ref.q
    for col, arm in enumerate(traj.hands):
        names = [m for m in motors if m.startswith(f"{arm}_")]
        for row, name in enumerate(names[:3]):
            k = motors.index(name)
            ax = axes[row, col]
            limit = float(rep.limits[k])
            ax.plot(traj.t, traj.tau[:, k], color="0.55", lw=1.6, label="planned")
            ax.plot(rep.t[:-1], rep.ctrl[:, k], color="C0", lw=0.9,
                    label="applied in MuJoCo (feedforward + PD, clipped)")
            _limit_lines(ax, limit, "motor limit (±, value on each y label)")
            lo, hi = ax.get_ylim()  # the limits off the frame; a PD peak beyond them stays shown
            ax.set_ylim(min(lo, -1.12 * limit), max(hi, 1.12 * limit))
            ax.set_ylabel(f"{name} [N m]\nlimit ±{limit:g}", fontsize=8)
            ax.grid(True, lw=0.3)
        ax = axes[3, col]
        cols = [j for j, joint in enumerate(joint_names) if joint.startswith(f"{arm}_")]
        for j in cols:
            ax.plot(rep.t, 1e3 * err[:, j], lw=0.9, label=joint_names[j])
        psi = f"{arm}_psi"
        if psi in motors and psi not in joint_names and len(joint_names) == 5:
            e = err[:, 0] + err[:, 1] + err[:, 2] - err[:, 3] - err[:, 4]
            ax.plot(rep.t, 1e3 * e, lw=0.9, ls="--", color="C2",
                    label=f"{psi}: no joint (loop closure), from the others")
        ax.set_ylabel(f"{arm} q - q_ref [mrad]", fontsize=8)
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    legend_once(fig, axes=list(axes[:3].ravel()), fontsize=8, ncols=3, loc="outside lower center")
    fig.suptitle(title or f"{traj.system}, payload {traj.payload:g} kg: replay", fontsize=9)
    save_figure(fig, out, dpi=dpi)


def save_contact_replay(rep: Any, out: str | os.PathLike[str], *, title: str = "",
                        force_limit: float | None = None, dpi: int = 110) -> None:
    """The contact replay (sim/contact.py) per pad: the normal force f_n and the force across
    the bar f . n that MuJoCo's contacts carried against the plan's, the moment about the grip
    point, and the slip along the pad face with the +-1 mm limit; `force_limit`: the plan's
    squeeze limit F, drawn on the f_n panels."""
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
            if sim == "f_n" and force_limit is not None:
                ax.axhline(force_limit, color=LIMIT_COLOUR, lw=0.9, ls="--",
                           label=f"squeeze limit F = {force_limit:g} N")
            ax.set_ylabel(f"{hand} {label}", fontsize=8)
            ax.grid(True, lw=0.3)
            if row == 0:
                ax.legend(fontsize=7, loc="best")
        ax = axes[len(rows), col]
        ax.plot(rep.t, 1e3 * rep.slip[:, col], color="C0", lw=0.9, label="slip along the face")
        _limit_lines(ax, 1e3 * SLIP_LIMIT_M, f"slip limit ±{1e3 * SLIP_LIMIT_M:g} mm")
        legend_once(ax, fontsize=7, loc="best")
        ax.set_ylabel(f"{hand} slip [mm]", fontsize=8)
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
    fig.suptitle((title or (f"contact replay, {rep.payload:g} kg, MuJoCo mu {rep.friction_sim:g} "
                            f"(plan {rep.friction_plan:g}, grip reserve {rep.grip_reserve:g})"))
                 + f"\nthe stiff contacts chatter from step to step; their {1e3 * FORCE_WINDOW_S:g} ms "
                   "means are what follows the plan", fontsize=9)
    save_figure(fig, out, dpi=dpi)


def save_payload_bars(cases: Sequence[str], systems: Sequence[str],
                      ours_lb: Mapping[tuple[str, str], float],
                      paper_lb: Mapping[tuple[str, str], float],
                      out: str | os.PathLike[str], *, names: Mapping[str, str] | None = None,
                      dpi: int = 120) -> None:
    """Grouped bars (log scale): our maximum payload [lb] beside the paper's, per case and
    system; keys (case, system); a missing key leaves its bar out. `names`: the words for each
    system key in the legend (default: the key). The legend sits below the axes, and the y
    range leaves room above the tallest bar."""
    names = names or {}
    fig = new_figure((8.0, 4.8))
    ax = fig.add_subplot()
    width = 0.8 / (2 * len(systems))
    xs = np.arange(len(cases))
    for k, system in enumerate(systems):
        for j, (values, hatch, who) in enumerate(((ours_lb, "", "ours"),
                                                  (paper_lb, "//", "paper"))):
            pos = xs + (2 * k + j - len(systems) + 0.5) * width
            h = [values.get((c, system), np.nan) for c in cases]
            ax.bar(pos, h, width, color=f"C{k}", hatch=hatch, edgecolor="k", lw=0.4,
                   alpha=1.0 if who == "ours" else 0.55, label=f"{names.get(system, system)}, {who}")
    values = [v for v in (*ours_lb.values(), *paper_lb.values()) if np.isfinite(v) and v > 0]
    if values:  # a log axis: a factor of 2 above the tallest bar, of 2 below the lowest
        ax.set_ylim(min(values) / 2.0, 2.0 * max(values))
    ax.set_xticks(xs, list(cases))
    ax.set_yscale("log")
    ax.set_ylabel("maximum payload [lb]")
    ax.set_title("Maximum payload: ours (solid) and the paper's (hatched)", fontsize=9)
    ax.grid(True, axis="y", lw=0.3, which="both")
    fig.legend(fontsize=7, ncols=len(systems), loc="outside lower center")
    save_figure(fig, out, dpi=dpi)

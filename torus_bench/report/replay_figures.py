"""Figures of a replay: planned and applied motor torques against the limits, and tracking errors.

matplotlib's object API on the Agg canvas (no pyplot, no display), imported inside the
function; PNGs are written atomically. The phase plane of the plan comes from
`torus_bench.report.figures.save_phase_plane`.
"""

from __future__ import annotations

import os
from typing import Any

from torus_bench.report.files import atomic_path


def save_replay_torques(traj: Any, rep: Any, joint_names: tuple[str, ...], out: str | os.PathLike[str],
                        *, title: str = "", dpi: int = 110) -> None:
    """One panel per motor: planned torque, the torque MuJoCo applied (feedforward + PD,
    clipped), the limits; a last panel with the joint tracking error."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    motors = traj.actuators
    n_arms = len(traj.hands)
    rows = 3 + 1
    fig = Figure(figsize=(5.0 * n_arms, 1.9 * rows + 0.7), layout="constrained")
    FigureCanvasAgg(fig)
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
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)

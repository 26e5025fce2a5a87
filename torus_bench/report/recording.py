"""Rerun recordings of a validated case: planned against simulated, one shared timeline.

Import cost: Rerun is imported inside the functions only. A recording is written straight to an
`.rrd` file (no viewer), atomically, with a blueprint that lays out the views:

    world/planned/{left_arm,right_arm,bar}, world/sim/...   arms and bar in the x-z plane
    world/path                                              the bar centre's path (static)
    joints/<joint>/{planned,sim}                            joint angles [rad]
    torque/<motor>/{planned,applied,limit_hi,limit_lo}      motor torques [N m]
    grip/<hand>/<fx|fz|m>/{planned,sim[,bound_hi,bound_lo]} hands' wrenches on the bar
    phase/{mvc,trajectory,now}                              the (s, s') phase plane
    saturation/{plan,sim,theory}                            active-bound counts

Timeline "time" (seconds from the start of the motion). Planned series are logged at the
plan's fine samples (a segment join appears twice, at the same time), simulated ones at every
replay step, and the 3-D frames at FRAME_RATE. The phase plane is drawn in 3-D with x = s and
z = s' scaled so that both span [0, 1] (the view's name says so).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import OutputError
from torus_bench.model.system import System
from torus_bench.report.colours import ARM_RGB, BAR_RGB, LIMIT_RGB
from torus_bench.report.files import atomic_path
from torus_bench.sim.contact import HANDS as CONTACT_HANDS  # the pads' order in a ContactReplay
from torus_bench.sim.reference import ReferenceSignal

TIMELINE = "time"
FRAME_RATE = 100.0  # [1/s] 3-D frames of the arms
MVC_VIEW_FACTOR = 2.5  # the phase plane shows the MVC up to this multiple of the top speed
FOV_Y = 55.0  # [deg] vertical field of view of Rerun 0.41's 3-D view (fits its screenshots)
PHASE_WIDTH = 1.4  # the phase plane is drawn 1.4 wide (s) by 1 high (s'), like a plot
GHOST_OFFSET = 0.015  # [m] the planned ghost is drawn this far behind (+y) the simulated arms
GHOST_RADIUS, SIM_RADIUS = 0.016, 0.008  # [m] so the simulated arm stays in front of the ghost

# Colours. Planned: a wide, pale band; simulated (MuJoCo): a thin, dark line of the same hue on
# top of it (the two agree to well under a line width, so the band shows the plan, the line the
# replay). Each joint (and its motor) has its own hue; bounds and limits are red everywhere.
JOINT_RGB = {"theta": (31, 119, 180), "phi": (255, 127, 14), "psi": (44, 160, 44)}
GRIP_RGB = {"fx": (31, 119, 180), "fz": (255, 127, 14), "m": (148, 103, 189)}
LIMIT_RGBA = (*LIMIT_RGB, 255)
PLANNED_RGBA = (185, 185, 185, 255)  # 3-D: the planned arms, a wide light-grey ghost
# the arms' colours of every figure (report/colours.py): left blue, right red, bar goldenrod
SIM_RGBA = {**{arm: (*rgb, 255) for arm, rgb in ARM_RGB.items()}, "bar": (*BAR_RGB, 255)}
_COLOUR_NAME = {"left": "blue", "right": "red"}
PAD_RGBA = (60, 60, 60, 255)  # the contact replay's pads, dark grey
# the pads of robots/mjcf/pair_contact: a box 10 mm deep behind the face, 60 mm across
PAD_DEPTH, PAD_HALF_WIDTH = 0.010, 0.030  # [m]
VIEW_NAME_MAX = 56  # characters of a view name Rerun shows whole in a 1400 px wide window
PHASE_RGBA = {"trajectory": (31, 119, 180, 255), "mvc": (214, 39, 40, 255),
              "controllable": (120, 120, 120, 255), "axes": (90, 90, 90, 255)}



def _band(rgb: tuple[int, ...]) -> tuple[int, int, int, int]:
    return (rgb[0], rgb[1], rgb[2], 110)


def _line(rgb: tuple[int, ...]) -> tuple[int, int, int, int]:
    return (int(0.75 * rgb[0]), int(0.75 * rgb[1]), int(0.75 * rgb[2]), 255)


def _joint_rgb(name: str) -> tuple[int, int, int]:
    return JOINT_RGB.get(name.rsplit("_", 1)[-1], (100, 100, 100))


@dataclass(frozen=True)
class RecordingInfo:
    """What was written: file, entity paths with the number of rows logged on each, frames."""

    path: Path
    entities: dict[str, int] = field(default_factory=dict)
    frames: int = 0

    def as_dict(self) -> dict[str, object]:
        return {"path": str(self.path), "frames": self.frames, "entities": dict(self.entities)}


def arm_points(system: System, q: np.ndarray) -> dict[str, np.ndarray]:
    """Polylines (K, n, 3) per arm (base, elbow, wrist) and of the bar (left end, right end),
    by MuJoCo kinematics at joint samples q (K, nv)."""
    import mujoco

    m = system.mj_model
    d = mujoco.MjData(m)
    parts: dict[str, list[int | tuple[str, int]]] = {}
    for arm in system.arms:
        parts[f"{arm}_arm"] = [("body", m.body(f"{arm}_K").id), ("body", m.body(f"{arm}_L").id),
                               ("site", m.site(f"{arm}_wrist").id)]
    parts["bar"] = [("site", m.site("bar_left_end").id), ("site", m.site("bar_right_end").id)]
    out = {name: np.empty((len(q), len(items), 3)) for name, items in parts.items()}
    for k, qk in enumerate(q):
        d.qpos[:] = qk
        mujoco.mj_kinematics(m, d)
        for name, items in parts.items():
            for j, (kind, idx) in enumerate(items):  # type: ignore[misc]
                out[name][k, j] = d.xpos[idx] if kind == "body" else d.site_xpos[idx]
    return out


def camera_xz(lo: np.ndarray, hi: np.ndarray, *, aspect: float = 1.3,
              margin: float = 1.15) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Eye position and look target of a camera on the -y side looking along +y (so x points
    right and z up on screen) that frames the x-z box [lo, hi] (x, z) in a view of the given
    width / height, with the Rerun view's vertical field of view FOV_Y."""
    cx, cz = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    half_w, half_h = 0.5 * margin * (hi[0] - lo[0]), 0.5 * margin * (hi[1] - lo[1])
    tan = np.tan(np.radians(FOV_Y) / 2.0)
    dist = max(half_h / tan, half_w / (tan * aspect), 0.2)
    return (float(cx), float(-dist), float(cz)), (float(cx), 0.0, float(cz))


def _arm_joints(system: System, arm: str) -> list[str]:
    return [j for j in system.joint_names if j.startswith(f"{arm}_")]


def _blueprint(system: System, traj: Any, rep: Any | None, world_box: tuple[np.ndarray, np.ndarray],
               phase_box: tuple[np.ndarray, np.ndarray], contact: Any | None = None) -> Any:
    """Left: the arms in the x-z plane, the phase plane, the active-bound count, the case text.
    Right: joint angles per arm and the tracking error; one torque plot per motor (grid); grip
    wrenches per hand; with a contact replay the pads' forces and slip. All time series share
    the timeline, which the time panel opens on. Rerun's plots have no axis titles: the unit
    and the colour key are in each view's name, short enough (VIEW_NAME_MAX characters) to be
    read whole at 1400 px; the case text repeats the key."""
    import rerun as rr
    import rerun.blueprint as rrb

    def xz_view(origin: str, name: str, box: tuple[np.ndarray, np.ndarray], spacing: float,
                aspect: float) -> Any:
        position, target = camera_xz(*box, aspect=aspect)
        # the grid lies in a plane just behind the drawing (y = +0.05), so it does not cover it
        grid = rrb.LineGrid3D(visible=True, spacing=spacing, plane=rr.components.Plane3D((0, 1, 0), 0.05),
                              color=(200, 200, 200, 120), stroke_width=1.0)
        return rrb.Spatial3DView(origin=origin, name=name, line_grid=grid,
                                 eye_controls=rrb.EyeControls3D(position=position, look_target=target,
                                                                eye_up=(0.0, 0.0, 1.0)))

    # legends hidden: Rerun draws them over the data, in a corner; the names carry the key
    no_legend = rrb.PlotLegend(visible=False)
    key = "θ blue, φ orange, ψ green"
    joints = {arm: rrb.TimeSeriesView(origin="joints", plot_legend=no_legend,
                                      contents=[f"$origin/{j}/**" for j in _arm_joints(system, arm)],
                                      name=f"{arm} joint angles [rad]: {key}")
              for arm in system.arms}
    tracking = {}
    if rep is not None:  # the peak in the name: small plots show no labels on their y axis
        err = 1e3 * np.abs(np.nan_to_num(rep.qpos - rep.ref.q, nan=np.inf))
        for arm in system.arms:
            cols = [system.joint_names.index(j) for j in _arm_joints(system, arm)]
            tracking[arm] = rrb.TimeSeriesView(
                origin="tracking", plot_legend=no_legend,
                contents=[f"$origin/{system.joint_names[c]}" for c in cols],
                name=f"{arm} tracking error [mrad], peak {float(np.max(err[:, cols])):.3g}")
    limits = system.model_torque_limits
    torques = {
        motor: rrb.TimeSeriesView(origin=f"torque/{motor}", plot_legend=no_legend,
                                  name=f"{motor} torque [N m]: {np.min(traj.tau[:, k]):.3g} to "
                                       f"{np.max(traj.tau[:, k]):.3g}, limit ±{float(limits[k]):g}",
                                  axis_y=rrb.ScalarAxis(range=(-1.1 * float(limits[k]),
                                                               1.1 * float(limits[k]))))
        for k, motor in enumerate(traj.actuators)
    }
    bound = traj.bounds.force_limit
    grips = {}
    for h, hand in enumerate(traj.hands):
        values = traj.grip[:, 3 * h:3 * h + 3]
        lo, hi = float(np.min(values, initial=0.0)), float(np.max(values, initial=0.0))
        if bound is not None:
            lo, hi = min(lo, -bound), max(hi, bound)
        pad = 0.08 * max(hi - lo, 1.0)
        grips[hand] = rrb.TimeSeriesView(
            origin=f"grip/{hand}", plot_legend=no_legend, axis_y=rrb.ScalarAxis(range=(lo - pad, hi + pad)),
            name=f"{hand} grip: fx blue, fz orange [N], m purple [N m]" if bound is None
            else f"{hand} grip: fx blue, fz orange [N] (±{bound:g} red), m [N m]")
    n_max = int(max(np.max(traj.active_count, initial=0), traj.min_active_theory,
                    np.max(rep.active, initial=0) if rep is not None else 0))
    saturation = rrb.TimeSeriesView(origin="saturation", plot_legend=no_legend,
                                    name=f"active bounds; theory ≥ 1 + p - d = {traj.min_active_theory} red",
                                    axis_y=rrb.ScalarAxis(range=(-0.2, n_max + 0.5)))
    # Two plot columns at most: narrower plots lose their time-axis labels (steps of 10^n).
    arms = list(system.arms)
    if len(arms) == 2:
        rows = [[joints[a] for a in arms]]
        rows += [[torques[f"{a}_{j}"] for a in arms] for j in ("theta", "phi", "psi")]
        rows += [[grips[a] for a in arms if a in grips], [tracking.get(a) for a in arms]]
        if contact is not None:
            rows += [[rrb.TimeSeriesView(origin=f"contact/{hand}", plot_legend=no_legend,
                                         contents=["$origin/f_n/**", "$origin/f_t/**"],
                                         name=f"{hand} pad force [N]: f_n blue, f.n orange")
                      for hand in CONTACT_HANDS]]
            rows += [[rrb.TimeSeriesView(
                origin=f"contact/{hand}", plot_legend=no_legend, contents=["$origin/slip_mm"],
                name=f"{hand} pad slip [mm], peak {1e3 * float(np.nanmax(np.abs(contact.slip[:, h]))):.3g}")
                for h, hand in enumerate(CONTACT_HANDS)]]
    else:
        a = arms[0]
        rows = [[joints[a], tracking.get(a)], [torques[f"{a}_theta"], torques[f"{a}_phi"]],
                [torques[f"{a}_psi"], *grips.values()]]
    plots = [rrb.Horizontal(*views) for row in rows if (views := [v for v in row if v is not None])]
    arm_key = ", ".join(f"{arm} {_COLOUR_NAME[arm]}" for arm in arms)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                xz_view("world", f"x-z [m]: MuJoCo {arm_key}; plan grey" if rep is not None
                        else f"x-z [m]: plan, {arm_key}", world_box, 0.1, 1.2),
                xz_view("phase", "phase plane s' [1/s] over s: plan blue, MVC red", phase_box,
                        0.1, 1.2),
                saturation,
                rrb.TextDocumentView(origin="description", name="case"),
                row_shares=[3.0, 2.5, 1.3, 0.9],
            ),
            rrb.Vertical(*plots),
            column_shares=[1, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),  # open on the motion's time
        collapse_panels=True,
    )


def view_names(blueprint: Any) -> list[str]:
    """The names of every view of a blueprint (for tests: each must be read whole)."""
    out: list[str] = []

    def walk(part: Any) -> None:
        if hasattr(part, "contents") and isinstance(part.contents, list | tuple):
            for c in part.contents:
                walk(c)
        if hasattr(part, "origin") and getattr(part, "name", None) is not None:
            out.append(str(part.name))

    walk(blueprint.root_container)
    return out


def _description(title: str, system: System, traj: Any, rep: Any | None,
                 contact: Any | None = None) -> str:
    lines = [f"**{title}**: {traj.system}, payload {traj.payload:g} kg, planner {traj.planner}, "
             f"N = {traj.gridpoints}, T = {traj.duration:.4f} s"
             + (f", force limit {traj.bounds.force_limit:g} N" if traj.bounds.force_limit is not None
                else ""),
             "Plots: pale band = plan, thin line = MuJoCo (feedforward + PD), red = limits and "
             "bounds; joints and motors θ blue, φ orange, ψ green; grip fx blue, fz orange, "
             "m purple. Time [s] from the start of the motion.",
             "Phase plane: the trajectory (blue), the maximum velocity curve (red; drawn along the "
             "top edge where it is off the top), the upper end of the controllable set (grey)."]
    if rep is None:
        lines[1] = ("Plan only (no replay). Plots: pale band = plan, red = limits and bounds. "
                    "Time [s] from the start of the motion.")
    if "right_psi" in traj.actuators and "right_psi" not in system.joint_names:
        lines.append("The pair has no right_psi joint: the right wrist is the chain's closing "
                     "link, so right_psi appears as a torque, not as a joint angle.")
    if contact is not None:
        lines.append(f"Contact replay: the bar held by the pads' friction (MuJoCo mu "
                     f"{contact.friction_sim:g}, plan mu {contact.friction_plan:g}, grip reserve "
                     f"{contact.grip_reserve:g}); x-z view: the pads dark grey, that replay's bar "
                     f"black.")
    return "\n\n".join(lines)


def record_case(path: str | os.PathLike[str], system: System, traj: Any, rep: Any | None = None,
                *, title: str = "", frame_rate: float = FRAME_RATE,
                contact: Any | None = None) -> RecordingInfo:
    """Write the recording of one case (plan `traj`, replay `rep` or None) to `path` (.rrd);
    `contact`: the case's contact replay (sim/contact.py), logged under contact/."""
    import rerun as rr


    target = Path(path)
    # geometry first: the blueprint's cameras frame it
    frames = np.minimum(np.arange(0.0, traj.duration + 0.5 / frame_rate, 1.0 / frame_rate),
                        traj.duration)
    ref = ReferenceSignal(traj).at(frames)
    planned = arm_points(system, ref.q)
    simulated = None
    if rep is not None:
        idx = np.clip(np.round(frames / rep.timestep).astype(int), 0, len(rep.t) - 1)
        simulated = arm_points(system, np.nan_to_num(rep.qpos[idx]))
    xz = np.concatenate([pts.reshape(-1, 3)[:, [0, 2]] for pts in planned.values()])
    world_box = (xz.min(axis=0), xz.max(axis=0))
    phase = _PhasePlane.of(traj)

    rec = rr.RecordingStream("torus_bench", recording_id=title or target.stem)
    # only the motion's own time: without these the viewer opened on the log clock (dates of
    # 1696 to 2243 with every plot empty) until it had read the whole file
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    log = _Log(rec)
    with atomic_path(target) as tmp:
        rec.save(str(tmp), default_blueprint=_blueprint(system, traj, rep, world_box, phase.box,
                                                        contact))
        _log_case_text(log, title or target.stem, system, traj, rep, contact)
        _log_joints(log, system, traj, rep)
        if rep is not None:
            _log_tracking_error(log, system, rep)
        _log_torques(log, system, traj, rep)
        _log_grips(log, traj, rep)
        _log_saturation(log, traj, rep)
        if contact is not None:
            _log_contact(log, contact)
        _log_phase_plane(log, phase, traj)
        _log_world(log, system, planned)
        _log_frames(log, frames, planned, simulated, phase, ref)
        if contact is not None:
            _log_pads(log, frames, planned, contact)
        rec.flush()
        rec.disconnect()
    return RecordingInfo(target, log.entities, int(frames.size))


class _Log:
    """One recording stream and the number of rows logged on each entity."""

    def __init__(self, rec: Any) -> None:
        self.rec = rec
        self.entities: dict[str, int] = {}

    def count(self, entity: str, rows: int = 1) -> None:
        self.entities[entity] = self.entities.get(entity, 0) + rows

    def series(self, entity: str, t: np.ndarray, values: np.ndarray) -> None:
        import rerun as rr

        self.rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))],
                              columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
        self.count(entity, int(len(t)))

    def style(self, entity: str, color: tuple[int, ...], name: str, width: float = 1.5) -> None:
        import rerun as rr

        self.rec.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[width]), static=True)

    def planned_style(self, entity: str, rgb: tuple[int, ...], name: str) -> None:
        self.style(entity, _band(rgb), name, 5.0)

    def sim_style(self, entity: str, rgb: tuple[int, ...], name: str) -> None:
        self.style(entity, _line(rgb), name, 1.5)


@dataclass(frozen=True)
class _PhasePlane:
    """The (s, s') phase plane drawn in the x-z plane: x = PHASE_WIDTH (s - s0) / (s1 - s0),
    z = s' / top, with top the plan's top speed or, when shown, the MVC up to MVC_VIEW_FACTOR
    times that."""

    s0: float
    s1: float
    top: float
    s_grid: np.ndarray
    sd_grid: np.ndarray
    mvc: np.ndarray | None  # sqrt of the MVC on s_grid, NaN where there is none

    @staticmethod
    def of(traj: Any) -> _PhasePlane:
        top = max(float(np.max(traj.sd)), 1e-12)
        s_grid, sd_grid = traj.phase_plane()
        mvc = None
        if traj.mvc is not None:
            x_mvc = np.asarray(traj.mvc, float)
            mvc = np.where(x_mvc >= 0.0, np.sqrt(np.clip(x_mvc, 0.0, None)), np.nan)
            finite = mvc[np.isfinite(mvc)]
            if finite.size:
                top = max(top, min(float(finite.max()), MVC_VIEW_FACTOR * top))
        return _PhasePlane(float(traj.grid_s[0]), float(traj.grid_s[-1]), top, s_grid, sd_grid, mvc)

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """What the phase plane's camera frames (x, z)."""
        return np.array([-0.08, -0.16]), np.array([PHASE_WIDTH + 0.08, 1.08])

    def xyz(self, s: np.ndarray, sd: np.ndarray) -> np.ndarray:
        return np.column_stack([PHASE_WIDTH * (s - self.s0) / (self.s1 - self.s0), np.zeros_like(s),
                                sd / self.top])

    def strips(self, s: np.ndarray, sd: np.ndarray, *, clip: bool = False) -> list[np.ndarray]:
        """The curve split where it is undefined and, unless `clip` (then drawn along the top
        edge, so the curve stays in one piece), where it leaves the view (above the shown top)."""
        if clip:
            sd = np.minimum(sd, self.top)
        ok = np.isfinite(sd) & (sd <= self.top * (1.0 + 1e-9))
        cuts = np.flatnonzero(np.diff(ok.astype(int))) + 1
        pieces = zip(np.split(s, cuts), np.split(sd, cuts), np.split(ok, cuts), strict=True)
        return [self.xyz(a, b) for a, b, k in pieces if k[0] and a.size > 1]


def _log_case_text(log: _Log, title: str, system: System, traj: Any, rep: Any | None,
                   contact: Any | None) -> None:
    """The "case" text panel."""
    import rerun as rr

    log.rec.log("description", rr.TextDocument(_description(title, system, traj, rep, contact),
                                               media_type=rr.MediaType.MARKDOWN), static=True)


def _log_joints(log: _Log, system: System, traj: Any, rep: Any | None) -> None:
    """joints/<joint>/{planned,sim} [rad]."""
    for j, joint in enumerate(system.joint_names):
        base, rgb = f"joints/{joint}", _joint_rgb(joint)
        log.planned_style(f"{base}/planned", rgb, f"{joint} plan")
        log.series(f"{base}/planned", traj.t, traj.q[:, j])
        if rep is not None:
            log.sim_style(f"{base}/sim", rgb, f"{joint} MuJoCo")
            log.series(f"{base}/sim", rep.t, rep.qpos[:, j])


def _log_tracking_error(log: _Log, system: System, rep: Any) -> None:
    """tracking/<joint>: MuJoCo - plan [mrad] at every replay state."""
    for j, joint in enumerate(system.joint_names):
        log.style(f"tracking/{joint}", _line(_joint_rgb(joint)), joint, 1.2)
        log.series(f"tracking/{joint}", rep.t, 1e3 * (rep.qpos[:, j] - rep.ref.q[:, j]))


def _ends(traj: Any) -> np.ndarray:
    """Start and end time: constant lines (limits, bounds) are drawn between them."""
    return np.array([0.0, traj.duration])


def _log_torques(log: _Log, system: System, traj: Any, rep: Any | None) -> None:
    """torque/<motor>/{planned,applied,limit_hi,limit_lo} [N m]."""
    ends = _ends(traj)
    for k, motor in enumerate(traj.actuators):
        base, rgb = f"torque/{motor}", _joint_rgb(motor)
        limit = float(system.model_torque_limits[k])
        log.planned_style(f"{base}/planned", rgb, "plan")
        log.series(f"{base}/planned", traj.t, traj.tau[:, k])
        for sign, name in ((1.0, "limit_hi"), (-1.0, "limit_lo")):
            log.style(f"{base}/{name}", LIMIT_RGBA, f"limit {sign * limit:+g}", 1.2)
            log.series(f"{base}/{name}", ends, np.full(2, sign * limit))
        if rep is not None:
            log.sim_style(f"{base}/applied", rgb, "applied (ff + PD, clipped)")
            log.series(f"{base}/applied", rep.t[:-1], rep.ctrl[:, k])


def _log_grips(log: _Log, traj: Any, rep: Any | None) -> None:
    """grip/<hand>/<fx|fz|m>/{planned,sim[,bound_hi,bound_lo]}: the hands' wrenches on the bar."""
    ends = _ends(traj)
    bound = traj.bounds.force_limit
    for h, hand in enumerate(traj.hands):
        for c, comp in enumerate(("fx", "fz", "m")):
            base, rgb = f"grip/{hand}/{comp}", GRIP_RGB[comp]
            unit = "N m" if comp == "m" else "N"
            log.planned_style(f"{base}/planned", rgb, f"{comp} plan [{unit}]")
            log.series(f"{base}/planned", traj.t, traj.grip[:, 3 * h + c])
            if rep is not None:
                log.sim_style(f"{base}/sim", rgb, f"{comp} MuJoCo [{unit}]")
                log.series(f"{base}/sim", rep.t[:-1], rep.grip[:, 3 * h + c])
            if bound is not None and comp != "m":
                for sign, name in ((1.0, "bound_hi"), (-1.0, "bound_lo")):
                    log.style(f"{base}/{name}", LIMIT_RGBA, f"force limit ±{bound:g} N", 1.2)
                    log.series(f"{base}/{name}", ends, np.full(2, sign * bound))


def _log_contact(log: _Log, rep: Any) -> None:
    """contact/<hand>/{f_n,f_t}/{planned,sim}, contact/<hand>/slip_mm: the pads' contact forces
    on the bar against the plan's, and the slip along each pad face [mm]."""
    t = rep.t[:-1]
    for h, hand in enumerate(CONTACT_HANDS):
        for name, sim, plan, rgb in (("f_n", rep.f_n, rep.f_n_ref, (31, 119, 180)),
                                     ("f_t", rep.f_t, rep.f_t_ref, (255, 127, 14))):
            base = f"contact/{hand}/{name}"
            label = "f_n" if name == "f_n" else "f.n"
            log.planned_style(f"{base}/planned", rgb, f"{label} plan [N]")
            log.series(f"{base}/planned", t, plan[:, h])
            log.sim_style(f"{base}/sim", rgb, f"{label} MuJoCo [N]")
            log.series(f"{base}/sim", t, np.nan_to_num(sim[:, h]))
        log.sim_style(f"contact/{hand}/slip_mm", (214, 39, 40), "slip [mm]")
        log.series(f"contact/{hand}/slip_mm", rep.t, 1e3 * np.nan_to_num(rep.slip[:, h]))


def _log_saturation(log: _Log, traj: Any, rep: Any | None) -> None:
    """saturation/{plan,sim,theory}: active-bound counts."""
    log.planned_style("saturation/plan", (31, 119, 180), "active bounds, plan")
    log.series("saturation/plan", traj.t, traj.active_count)
    log.style("saturation/theory", (*LIMIT_RGBA[:3], 90), "1 + p - d", 8.0)
    log.series("saturation/theory", _ends(traj), np.full(2, float(traj.min_active_theory)))
    if rep is not None:
        log.sim_style("saturation/sim", (31, 119, 180), "active bounds, MuJoCo")
        log.series("saturation/sim", rep.t[:-1], rep.active)


def _log_phase_plane(log: _Log, phase: _PhasePlane, traj: Any) -> None:
    """The static part of the phase plane: phase/{trajectory,mvc,mvc_none,controllable_hi,
    axes,ticks} (the moving marker phase/now is logged with the frames)."""
    import rerun as rr

    rec, s_grid = log.rec, phase.s_grid
    rec.log("phase", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("phase/trajectory", rr.LineStrips3D([phase.xyz(s_grid, phase.sd_grid)],
                                                colors=[PHASE_RGBA["trajectory"]], radii=[0.006]),
            static=True)
    log.count("phase/trajectory")
    if phase.mvc is not None:
        ok = np.isfinite(phase.mvc)
        # clipped at the top: cut there, the curve looked like two curves (a bug)
        rec.log("phase/mvc", rr.LineStrips3D(phase.strips(s_grid, phase.mvc, clip=True),
                                             colors=[PHASE_RGBA["mvc"]], radii=[0.006]), static=True)
        log.count("phase/mvc")
        if not ok.all():
            rec.log("phase/mvc_none", rr.Points3D(phase.xyz(s_grid[~ok], np.zeros(int(np.sum(~ok)))),
                                                  colors=[PHASE_RGBA["mvc"]], radii=[0.012]),
                    static=True)
    hi = traj.info.get("controllable_hi") if isinstance(traj.info, dict) else None
    ctrl_sd = None
    if isinstance(hi, np.ndarray) and hi.shape == s_grid.shape:
        ctrl_sd = np.sqrt(np.maximum(hi, 0.0))
        rec.log("phase/controllable_hi", rr.LineStrips3D(phase.strips(s_grid, ctrl_sd),
                                                         colors=[PHASE_RGBA["controllable"]],
                                                         radii=[0.003]), static=True)
    axes = np.array([[[0, 0, 0], [PHASE_WIDTH + 0.04, 0, 0]], [[0, 0, 0], [0, 0, 1.04]]])
    rec.log("phase/axes", rr.LineStrips3D(axes, colors=[PHASE_RGBA["axes"]], radii=[0.003]),
            static=True)
    s0, s1, top = phase.s0, phase.s1, phase.top
    ticks_s = [s0, 0.5 * (s0 + s1), s1]
    ticks_sd = [float(np.max(traj.sd)), top] if top > 1.05 * float(np.max(traj.sd)) else [top]
    tick_pts = [[PHASE_WIDTH * (s - s0) / (s1 - s0), 0.0, -0.04] for s in ticks_s]
    tick_pts += [[-0.05, 0.0, v / top] for v in ticks_sd]
    labels = [f"s={s:.3g}" for s in ticks_s] + [f"s'={v:.3g} 1/s" for v in ticks_sd]
    rec.log("phase/ticks", rr.Points3D(tick_pts, labels=labels, colors=[PHASE_RGBA["axes"]],
                                       radii=[0.008], show_labels=True), static=True)


def _log_world(log: _Log, system: System, planned: dict[str, np.ndarray]) -> None:
    """The static part of the x-z plane: axes, the planned ghost's offset, the bar centre's
    path and the arms' bases."""
    import rerun as rr

    rec = log.rec
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/planned", rr.Transform3D(translation=(0.0, GHOST_OFFSET, 0.0)), static=True)
    centre = 0.5 * (planned["bar"][:, 0] + planned["bar"][:, 1])
    rec.log("world/path", rr.LineStrips3D([centre], colors=[(120, 120, 120, 255)], radii=[0.003]),
            static=True)
    log.count("world/path")
    bases = [planned[f"{arm}_arm"][0, 0] for arm in system.arms]
    rec.log("world/bases", rr.Points3D(bases, labels=[f"{arm} base" for arm in system.arms],
                                       colors=[(60, 60, 60, 255)], radii=[0.02], show_labels=True),
            static=True)


def _log_frames(log: _Log, frames: np.ndarray, planned: dict[str, np.ndarray],
                simulated: dict[str, np.ndarray] | None, phase: _PhasePlane, ref: Any) -> None:
    """The moving parts at the frame times: world/planned/*, world/sim/* and phase/now."""
    import rerun as rr

    rec = log.rec
    for f, t in enumerate(frames):
        rec.set_time(TIMELINE, duration=float(t))
        for name, pts in planned.items():
            rec.log(f"world/planned/{name}", rr.LineStrips3D([pts[f]], colors=[PLANNED_RGBA],
                                                             radii=[GHOST_RADIUS]))
            log.count(f"world/planned/{name}")
        if simulated is not None:
            for name, pts in simulated.items():
                color = SIM_RGBA["bar"] if name == "bar" else SIM_RGBA[name.split("_")[0]]
                rec.log(f"world/sim/{name}", rr.LineStrips3D([pts[f]], colors=[color],
                                                         radii=[SIM_RADIUS]))
                log.count(f"world/sim/{name}")
        rec.log("phase/now", rr.Points3D(phase.xyz(ref.s[f:f + 1], ref.sd[f:f + 1]),
                                         colors=[PHASE_RGBA["trajectory"]], radii=[0.02]))
        log.count("phase/now")

def check_recording(path: str | os.PathLike[str]) -> int:
    """The number of data chunks of a readable .rrd; OutputError with the reason in one line
    when it is not a Rerun recording (an empty or foreign file, or one without data), so that
    `view` refuses it instead of opening an empty viewer. Reads the whole file (~30 ms for a
    validate case)."""
    # Rerun's own log would add a line per broken frame: the one line is ours (if Rerun was
    # imported before, its logger is already set and this changes nothing)
    os.environ.setdefault("RUST_LOG", "error")
    import rerun as rr


    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "no footer": still readable, by a whole-file scan
            n = sum(1 for _ in rr.chunk.RrdReader(str(path)).stream().to_chunks())
    except (RuntimeError, ValueError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        reason = reason.replace(f"Failed to read RRD file at {path}: ", "")
        raise OutputError(f"{path}: not a readable Rerun recording ({reason})") from None
    if n == 0:
        raise OutputError(f"{path}: a Rerun recording without any data")
    return n


def read_recording(path: str | os.PathLike[str]) -> dict[str, list[Any]]:
    """The data chunks of an .rrd grouped by entity path (no leading '/'; pyarrow record
    batches), for tests and inspection, via `rr.chunk.RrdReader(path).stream().to_chunks()`."""
    import rerun as rr

    out: dict[str, list[Any]] = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream().to_chunks():
        entity = str(chunk.entity_path).lstrip("/")
        out.setdefault(entity, []).append(chunk.to_record_batch())
    return out


def scalar_series(batches: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], value) of a Scalars entity read by `read_recording`, sorted by time (stable:
    repeated times keep their logged order)."""
    times, values = [], []
    for b in batches:
        names = b.schema.names
        if TIMELINE not in names or "Scalars:scalars" not in names:
            continue
        t = b.column(TIMELINE).cast("int64").to_numpy()
        v = b.column("Scalars:scalars").to_pylist()
        times.append(t * 1e-9)
        values.append(np.array([x[0] if x else np.nan for x in v], dtype=float))
    if not times:
        return np.zeros(0), np.zeros(0)
    t_all, v_all = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t_all, kind="stable")
    return t_all[order], v_all[order]


def _pad_outline(end: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Closed outline (5, 3) in the x-z plane of a pad whose face is at the bar end `end` (3,),
    the pad lying behind the face along `outward` (a unit vector of the x-z plane)."""
    across = np.array([-outward[2], 0.0, outward[0]])
    face = [end + PAD_HALF_WIDTH * across, end - PAD_HALF_WIDTH * across]
    back = [p + PAD_DEPTH * outward for p in face[::-1]]
    return np.array([*face, *back, face[0]])


def _log_pads(log: _Log, frames: np.ndarray, planned: dict[str, np.ndarray], rep: Any) -> None:
    """world/contact/{left_pad,right_pad,bar} at the frame times: the pads on the planned bar
    ends (they follow the hands, which track the plan) and the bar as the contact replay moved
    it (its centre pose (x, z, alpha) at the frame's nearest state), so a slip shows."""
    import rerun as rr

    rec = log.rec
    idx = np.clip(np.round(frames / rep.timestep).astype(int), 0, len(rep.t) - 1)
    half = 0.5 * float(np.linalg.norm(planned["bar"][0, 1] - planned["bar"][0, 0]))
    for f, t in enumerate(frames):
        rec.set_time(TIMELINE, duration=float(t))
        left_end, right_end = planned["bar"][f, 0], planned["bar"][f, 1]
        u = (right_end - left_end) / max(float(np.linalg.norm(right_end - left_end)), 1e-12)
        for name, end, outward in (("left_pad", left_end, -u), ("right_pad", right_end, u)):
            rec.log(f"world/contact/{name}", rr.LineStrips3D([_pad_outline(end, outward)],
                                                             colors=[PAD_RGBA], radii=[0.005]))
            log.count(f"world/contact/{name}")
        x, z, a = (float(v) for v in np.nan_to_num(rep.pose[idx[f]]))
        d = np.array([np.cos(a), 0.0, np.sin(a)]) * half
        c = np.array([x, -0.01, z])  # just in front of the other bars
        rec.log("world/contact/bar", rr.LineStrips3D([[c - d, c + d]], colors=[(20, 20, 20, 255)],
                                                     radii=[0.003]))
        log.count("world/contact/bar")

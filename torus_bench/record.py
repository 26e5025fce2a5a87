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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.atomic import atomic_path
from torus_bench.model import System

TIMELINE = "time"
FRAME_RATE = 100.0  # [1/s] 3-D frames of the arms
PLANNED_RGBA = (150, 150, 150, 200)
SIM_RGBA = {"left": (70, 110, 200, 255), "right": (60, 160, 90, 255), "bar": (220, 140, 50, 255)}
MVC_VIEW_FACTOR = 2.5  # the phase plane shows the MVC up to this multiple of the top speed


@dataclass(frozen=True)
class RecordingInfo:
    """What was written: file, entity paths with the number of rows logged on each, frames."""

    path: Path
    entities: dict[str, int] = field(default_factory=dict)
    frames: int = 0

    def to_dict(self) -> dict[str, object]:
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


def _blueprint(hands: tuple[str, ...]) -> Any:
    import rerun.blueprint as rrb

    eye = rrb.EyeControls3D(position=(0.0, -3.2, 0.35), look_target=(0.0, 0.0, 0.35),
                            eye_up=(0.0, 0.0, 1.0))
    phase_eye = rrb.EyeControls3D(position=(0.5, -2.2, 0.5), look_target=(0.5, 0.0, 0.5),
                                  eye_up=(0.0, 0.0, 1.0))
    plots = [
        rrb.TimeSeriesView(origin="joints", name="joint angles [rad]: planned vs simulated"),
        rrb.TimeSeriesView(origin="torque", name="motor torques [N m] with limits"),
        rrb.TimeSeriesView(origin="grip", name="grip wrenches on the bar [N, N m]"),
        rrb.TimeSeriesView(origin="saturation", name="active bounds (theory: 1 + p - d)"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="x-z plane: planned (grey) vs simulated",
                                  eye_controls=eye),
                rrb.Spatial3DView(origin="phase", name="phase plane: s / s_end (x) vs s' / top (z)",
                                  eye_controls=phase_eye),
            ),
            rrb.Vertical(*plots),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def record_case(path: str | os.PathLike[str], system: System, traj: Any, rep: Any | None = None,
                *, title: str = "", frame_rate: float = FRAME_RATE) -> RecordingInfo:
    """Write the recording of one case (plan `traj`, replay `rep` or None) to `path` (.rrd)."""
    import rerun as rr

    target = Path(path)
    entities: dict[str, int] = {}
    rec = rr.RecordingStream("torus_bench", recording_id=title or target.stem)
    with atomic_path(target) as tmp:
        rec.save(str(tmp), default_blueprint=_blueprint(traj.hands))

        def series(entity: str, t: np.ndarray, values: np.ndarray) -> None:
            rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))],
                             columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
            entities[entity] = entities.get(entity, 0) + int(len(t))

        def style(entity: str, color: tuple[int, ...], name: str, width: float = 1.5) -> None:
            rec.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[width]), static=True)

        rec.log("description", rr.TextDocument(title or target.stem), static=True)
        # --- joints, torques, grips, saturation -------------------------------------
        t_plan = traj.t
        t_sim = rep.t if rep is not None else None
        t_step = rep.t[:-1] if rep is not None else None
        for j, joint in enumerate(system.joint_names):
            base = f"joints/{joint}"
            style(f"{base}/planned", PLANNED_RGBA, f"{joint} planned")
            series(f"{base}/planned", t_plan, traj.q[:, j])
            if rep is not None:
                style(f"{base}/sim", SIM_RGBA["bar"], f"{joint} simulated", 1.0)
                series(f"{base}/sim", t_sim, rep.qpos[:, j])
        ends = np.array([0.0, traj.duration])
        for k, motor in enumerate(traj.actuators):
            base = f"torque/{motor}"
            limit = float(system.model_torque_limits[k])
            style(f"{base}/planned", PLANNED_RGBA, f"{motor} planned")
            series(f"{base}/planned", t_plan, traj.tau[:, k])
            for sign, name in ((1.0, "limit_hi"), (-1.0, "limit_lo")):
                style(f"{base}/{name}", (200, 40, 40, 255), f"{motor} limit", 1.0)
                series(f"{base}/{name}", ends, np.full(2, sign * limit))
            if rep is not None:
                style(f"{base}/applied", SIM_RGBA["left"], f"{motor} applied (clipped)", 1.0)
                series(f"{base}/applied", t_step, rep.ctrl[:, k])
        bound = traj.bounds.force_limit
        for h, hand in enumerate(traj.hands):
            for c, comp in enumerate(("fx", "fz", "m")):
                base = f"grip/{hand}/{comp}"
                style(f"{base}/planned", PLANNED_RGBA, f"{hand} {comp} planned")
                series(f"{base}/planned", t_plan, traj.grip[:, 3 * h + c])
                if rep is not None:
                    style(f"{base}/sim", SIM_RGBA["right"], f"{hand} {comp} MuJoCo", 1.0)
                    series(f"{base}/sim", t_step, rep.grip[:, 3 * h + c])
                if bound is not None and comp != "m":
                    for sign, name in ((1.0, "bound_hi"), (-1.0, "bound_lo")):
                        style(f"{base}/{name}", (200, 40, 40, 255), f"force limit {bound:g} N", 1.0)
                        series(f"{base}/{name}", ends, np.full(2, sign * bound))
        style("saturation/plan", PLANNED_RGBA, "active bounds, plan")
        series("saturation/plan", t_plan, traj.active_count)
        style("saturation/theory", (200, 40, 40, 255), "1 + p - d", 1.0)
        series("saturation/theory", ends, np.full(2, float(traj.min_active_theory)))
        if rep is not None:
            style("saturation/sim", SIM_RGBA["left"], "active bounds, replay", 1.0)
            series("saturation/sim", t_step, rep.active)

        # --- phase plane (static curves, moving marker) -----------------------------
        s0, s1 = float(traj.grid_s[0]), float(traj.grid_s[-1])
        top = max(float(np.max(traj.sd)), 1e-12)

        def phase_xyz(s: np.ndarray, sd: np.ndarray) -> np.ndarray:
            return np.column_stack([(s - s0) / (s1 - s0), np.zeros_like(s), sd / top])

        s_grid, sd_grid = traj.phase_plane()
        rec.log("phase/trajectory", rr.LineStrips3D([phase_xyz(s_grid, sd_grid)], colors=[(40, 90, 200)],
                                                     radii=[0.004]), static=True)
        entities["phase/trajectory"] = 1
        if traj.mvc is not None:
            mvc = np.sqrt(np.clip(np.asarray(traj.mvc, float), 0.0, None))
            mvc = np.minimum(mvc, MVC_VIEW_FACTOR * top)
            rec.log("phase/mvc", rr.LineStrips3D([phase_xyz(s_grid, mvc)], colors=[(200, 40, 40)],
                                                  radii=[0.004]), static=True)
            entities["phase/mvc"] = 1
        axes = np.array([[[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [0, 0, 1]]], dtype=float)
        rec.log("phase/axes", rr.LineStrips3D(axes, colors=[(120, 120, 120)], radii=[0.002],
                                              labels=["s", "s'"]), static=True)

        # --- arms in the x-z plane -----------------------------------------------------
        frames = np.arange(0.0, traj.duration + 0.5 / frame_rate, 1.0 / frame_rate)
        frames = np.minimum(frames, traj.duration)
        from torus_bench.sim.reference import ReferenceSignal

        ref = ReferenceSignal(traj).at(frames)
        planned = arm_points(system, ref.q)
        simulated = None
        if rep is not None:
            idx = np.clip(np.round(frames / rep.timestep).astype(int), 0, len(rep.t) - 1)
            simulated = arm_points(system, np.nan_to_num(rep.qpos[idx]))
        centre = 0.5 * (planned["bar"][:, 0] + planned["bar"][:, 1])
        rec.log("world/path", rr.LineStrips3D([centre], colors=[(120, 120, 120)], radii=[0.003]),
                static=True)
        entities["world/path"] = 1
        for f, t in enumerate(frames):
            rec.set_time(TIMELINE, duration=float(t))
            for name, pts in planned.items():
                rec.log(f"world/planned/{name}", rr.LineStrips3D([pts[f]], colors=[PLANNED_RGBA],
                                                                 radii=[0.012]))
                entities[f"world/planned/{name}"] = entities.get(f"world/planned/{name}", 0) + 1
            if simulated is not None:
                for name, pts in simulated.items():
                    color = SIM_RGBA["bar"] if name == "bar" else SIM_RGBA[name.split("_")[0]]
                    rec.log(f"world/sim/{name}", rr.LineStrips3D([pts[f]], colors=[color], radii=[0.008]))
                    entities[f"world/sim/{name}"] = entities.get(f"world/sim/{name}", 0) + 1
            rec.log("phase/now", rr.Points3D(phase_xyz(ref.s[f:f + 1], ref.sd[f:f + 1]),
                                             colors=[(40, 90, 200)], radii=[0.02]))
            entities["phase/now"] = entities.get("phase/now", 0) + 1
        rec.flush()
        rec.disconnect()
    return RecordingInfo(target, entities, int(frames.size))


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

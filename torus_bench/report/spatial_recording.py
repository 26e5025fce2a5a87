"""Rerun recordings of a validated spatial case (URDF arms in 3-D): planned against simulated.

Rerun is imported inside the functions only. Written straight to an `.rrd` (no viewer),
atomically, with a blueprint laying out the views:

    world/sim/<arm>/<link>          the arm's STL meshes (example-robot-data's collision
                                    meshes, `rr.Asset3D`), posed per link from MuJoCo's motion
    world/planned/<arm>/<link>      the same meshes, pale and translucent: the planned pose
    world/{sim,planned}/object      the held box (`rr.Boxes3D` in the object frame)
    torque/<joint>/{planned,applied,limit_hi,limit_lo}   feedforward, applied torque, limits [N m]
    tracking/<joint>                q - q_ref [rad]
    phase/{trajectory,now}          the (s, s') phase plane (2-D)

Timeline "time" [s] from the start of the motion; the 3-D frames at FRAME_RATE, the series at
every replay step. URDF visuals are .dae files, which Asset3D cannot read: the STL collision
meshes stand in (the shapes MuJoCo simulates).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import OutputError
from torus_bench.model.spatial import OBJECT_FRAME, SpatialSystem
from torus_bench.model.system_file import load_system_file
from torus_bench.model.urdf import PACKAGE_PREFIX, urdf_file
from torus_bench.planning.spatial_reference import path_parameter
from torus_bench.report.files import atomic_path
from torus_bench.report.recording import TIMELINE, RecordingInfo
from torus_bench.resources import robot_data_dir

FRAME_RATE = 30.0  # [1/s] 3-D frames
MESH_EXTENSIONS = (".stl", ".obj", ".glb", ".gltf")  # what rr.Asset3D reads
SIM_ALBEDO = (210, 210, 215, 255)
GHOST_ALBEDO = (120, 200, 255, 70)  # the planned pose: a translucent light-blue ghost
OBJECT_RGBA = {"sim": (230, 150, 50, 255), "planned": (120, 200, 255, 90)}
PLANNED_RGBA, APPLIED_RGBA, LIMIT_RGBA = (120, 170, 230, 255), (20, 60, 140, 255), (214, 39, 40, 255)


@dataclass(frozen=True)
class LinkMesh:
    """One mesh of an arm's link: the Pinocchio frame of the link, the mesh file and its
    placement in that frame (4 x 4, the URDF's <origin>; scale per axis)."""

    arm: str
    link: str
    frame: str
    file: Path
    placement: np.ndarray
    scale: np.ndarray


def _origin(element: ET.Element | None) -> np.ndarray:
    import pinocchio as pin

    T = np.eye(4)
    if element is None:
        return T
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    r, p, y = (float(v) for v in element.get("rpy", "0 0 0").split())
    T[:3, :3] = pin.rpy.rpyToMatrix(r, p, y)
    T[:3, 3] = xyz
    return T


def link_meshes(system: SpatialSystem) -> list[LinkMesh]:
    """Every link's mesh Rerun can show (the URDF's visual mesh if Asset3D reads it, else its
    collision mesh), with the Pinocchio frame that carries it."""
    spec = load_system_file(system.file)
    model = system.pin_model
    out = []
    for arm in spec.arms:
        root = ET.parse(urdf_file(arm, spec.file)).getroot()
        for link in root.iter("link"):
            frame = f"{arm.name}_{link.get('name')}"
            if not model.existFrame(frame):
                continue
            for kind in ("visual", "collision"):
                found = None
                for part in link.findall(kind):
                    mesh = part.find("geometry/mesh")
                    if mesh is None:
                        continue
                    name = mesh.get("filename", "").replace(PACKAGE_PREFIX, f"{robot_data_dir()}/")
                    if Path(name).suffix.lower() in MESH_EXTENSIONS and Path(name).is_file():
                        scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
                        found = LinkMesh(arm.name, str(link.get("name")), frame, Path(name),
                                         _origin(part.find("origin")), scale)
                        out.append(found)
                if found is not None:
                    break
    return out


def frame_poses(system: SpatialSystem, q: np.ndarray, frames: list[str]) -> np.ndarray:
    """World poses (K, len(frames), 4, 4) of Pinocchio frames at joint samples q (K, nv)."""
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    ids = [model.getFrameId(f) for f in frames]
    out = np.empty((len(q), len(ids), 4, 4))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        for j, i in enumerate(ids):
            out[k, j] = data.oMf[i].homogeneous
    return out


def camera(points: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Eye position and look target of a 3-D view that frames `points` (n, 3) [m]: from the
    front (-y), to the right and above, far enough for Rerun's field of view."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
    direction = np.array([0.6, -1.0, 0.45]) / np.linalg.norm([0.6, -1.0, 0.45])
    eye = centre + 2.6 * radius * direction
    return tuple(float(v) for v in eye), tuple(float(v) for v in centre)


def _blueprint(system: SpatialSystem, eye: tuple[tuple[float, ...], tuple[float, ...]],
               phase_box: tuple[tuple[float, float], tuple[float, float]]) -> Any:
    import rerun.blueprint as rrb

    torques = [rrb.TimeSeriesView(origin=f"torque/{j}", name=f"torque {j} [N m]")
               for j in system.joint_names]
    world = rrb.Spatial3DView(origin="world", name="arms (ghost: planned)",
                              eye_controls=rrb.EyeControls3D(position=eye[0], look_target=eye[1],
                                                             eye_up=(0.0, 0.0, 1.0)))
    phase = rrb.Spatial2DView(origin="phase", name="phase plane (s, s')",
                              visual_bounds=rrb.VisualBounds2D(x_range=phase_box[0],
                                                               y_range=phase_box[1]))
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(world, rrb.Horizontal(phase, rrb.TimeSeriesView(origin="tracking",
                                                                     name="q - q_ref [rad]")),
                     row_shares=[3, 2]),
        rrb.Grid(*torques), column_shares=[3, 2]), collapse_panels=True)


def record_spatial_case(path: str | os.PathLike[str], system: SpatialSystem, motion: Any,
                        plan: Any, rep: Any | None = None, *, title: str = "",
                        frame_rate: float = FRAME_RATE) -> RecordingInfo:
    """Write the recording of one spatial case to `path` (.rrd).

    Args:
        path: the .rrd file (written atomically).
        system: the SpatialSystem of the case (its payload).
        motion: the PlannedMotion (planning/spatial_reference.py); plan: its SpatialPlan
            (s, x for the phase plane); rep: the SpatialReplay or None (plan only).
        title: shown in the recording; frame_rate: 3-D frames per second.

    Returns:
        RecordingInfo (file, rows per entity, frames).

    Raises:
        OutputError: the file cannot be written.
    """
    import rerun as rr

    target = Path(path)
    frames_t = np.minimum(np.arange(0.0, motion.duration + 0.5 / frame_rate, 1.0 / frame_rate),
                          motion.duration)
    meshes = link_meshes(system)
    frames = sorted({m.frame for m in meshes}) + [OBJECT_FRAME]
    poses = {"planned": frame_poses(system, motion.at(frames_t).q, frames)}
    if rep is not None:
        idx = np.clip(np.round(frames_t / rep.timestep).astype(int), 0, len(rep.t) - 1)
        poses["sim"] = frame_poses(system, np.nan_to_num(rep.qpos[idx]), frames)
    entities: dict[str, int] = {}

    def count(entity: str, rows: int = 1) -> None:
        entities[entity] = entities.get(entity, 0) + rows

    rec = rr.RecordingStream("torus_bench", recording_id=title or target.stem)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)

    def time_of(t: np.ndarray) -> list[Any]:
        return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))]

    try:
        with atomic_path(target) as tmp:
            rec.save(str(tmp), default_blueprint=_blueprint(
                system, camera(poses["planned"][:, :, :3, 3].reshape(-1, 3)), _phase_box(plan)))
            rec.log("description", rr.TextDocument(
                f"{title or target.stem}: {system!r}; plan {motion.duration:.4f} s; the ghost is "
                "the planned pose, the solid arms MuJoCo's replay"), static=True)
            rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            half = 0.5 * system.object_size
            for kind, pose in poses.items():
                albedo = SIM_ALBEDO if kind == "sim" else GHOST_ALBEDO
                for mesh in meshes:
                    entity = f"world/{kind}/{mesh.arm}/{mesh.link}"
                    rec.log(entity + "/mesh", rr.Asset3D(path=mesh.file, albedo_factor=albedo),
                            rr.Transform3D(translation=mesh.placement[:3, 3],
                                           mat3x3=mesh.placement[:3, :3] * mesh.scale[None, :]),
                            static=True)
                    j = frames.index(mesh.frame)
                    rec.send_columns(entity, indexes=time_of(frames_t),
                                     columns=rr.Transform3D.columns(
                                         translation=pose[:, j, :3, 3], mat3x3=pose[:, j, :3, :3]))
                    count(entity, len(frames_t))
                entity = f"world/{kind}/object"
                rec.log(entity + "/box", rr.Boxes3D(half_sizes=[half], colors=[OBJECT_RGBA[kind]],
                                                    fill_mode="solid"), static=True)
                rec.send_columns(entity, indexes=time_of(frames_t), columns=rr.Transform3D.columns(
                    translation=pose[:, -1, :3, 3], mat3x3=pose[:, -1, :3, :3]))
                count(entity, len(frames_t))
            _log_series(rec, count, system, motion, rep, time_of)
            _log_phase(rec, count, plan, motion, frames_t, time_of)
            rec.flush()
            rec.disconnect()
    except OSError as exc:
        raise OutputError(f"{target}: cannot write the recording ({exc})") from None
    return RecordingInfo(target, entities, int(frames_t.size))


def _log_series(rec: Any, count: Any, system: SpatialSystem, motion: Any, rep: Any | None,
                time_of: Any) -> None:
    """Per joint: the planned feedforward, the applied torque, the limits; the tracking error."""
    import rerun as rr

    if rep is not None:
        t, planned, applied = rep.t[:-1], rep.tau_ff, rep.ctrl
    else:
        t = np.linspace(0.0, motion.duration, 400)
        planned, applied = motion.at(t).tau, None
    limits = system.torque_limits
    for j, name in enumerate(system.joint_names):
        base = f"torque/{name}"
        series = [("planned", planned[:, j], PLANNED_RGBA, 4.0)]
        if applied is not None:
            series.append(("applied", applied[:, j], APPLIED_RGBA, 1.5))
        ends = np.array([t[0], t[-1]])  # a limit is constant: its two ends draw it
        series += [("limit_hi", np.full(2, limits[j]), LIMIT_RGBA, 1.0),
                   ("limit_lo", np.full(2, -limits[j]), LIMIT_RGBA, 1.0)]
        for key, values, colour, width in series:
            times = ends if key.startswith("limit") else t
            rec.log(f"{base}/{key}", rr.SeriesLines(colors=[colour], names=[key], widths=[width]),
                    static=True)
            rec.send_columns(f"{base}/{key}", indexes=time_of(times),
                             columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
            count(f"{base}/{key}", len(times))
        if rep is not None:
            rec.send_columns(f"tracking/{name}", indexes=time_of(rep.t),
                             columns=rr.Scalars.columns(
                                 scalars=np.nan_to_num(rep.qpos[:, j] - rep.q_ref[:, j])))
            count(f"tracking/{name}", len(rep.t))


def _phase_scale(plan: Any) -> float:
    """s' is drawn scaled so that both axes of the phase plane span alike."""
    sd = np.sqrt(np.maximum(plan.x, 0.0))
    return float((plan.s[-1] - plan.s[0]) / max(float(sd.max()), 1e-12))


def _phase_box(plan: Any) -> tuple[tuple[float, float], tuple[float, float]]:
    """The phase plane's view bounds (x: s, y: -scaled s', Rerun's 2-D y points down)."""
    span = float(plan.s[-1] - plan.s[0])
    return ((float(plan.s[0]) - 0.08 * span, float(plan.s[-1]) + 0.08 * span),
            (-1.1 * span, 0.1 * span))


def _log_phase(rec: Any, count: Any, plan: Any, motion: Any, frames_t: np.ndarray,
               time_of: Any) -> None:
    """The planned (s, s') curve (static) and the point of the moment (per frame); y down in a
    2-D view, so s' is drawn negated."""
    import rerun as rr

    sd = np.sqrt(np.maximum(plan.x, 0.0))
    scale = _phase_scale(plan)
    rec.log("phase/trajectory", rr.LineStrips2D([np.column_stack([plan.s, -scale * sd])],
                                                colors=[PLANNED_RGBA]), static=True)
    count("phase/trajectory")
    s, sdot, _ = path_parameter(plan, frames_t)
    rec.send_columns("phase/now", indexes=time_of(frames_t), columns=rr.Points2D.columns(
        positions=np.column_stack([s, -scale * sdot])))
    count("phase/now", len(frames_t))

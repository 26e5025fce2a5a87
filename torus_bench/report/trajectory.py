"""Writing a planned Trajectory to files: NPZ (every array, lossless) and CSV (one row per sample).

Both files carry the same metadata: the result (planner, system, payload, duration, bounds, ...),
the settings that produced it (path file, gravity, grid, ...) and the versions of torus-bench
and the libraries underneath, so that a file can be traced back to what made it. Files are
written atomically (torus_bench.report.files): a reader never sees half a file.

NPZ keys: the Trajectory's arrays by field name (`t`, `s`, `sd`, `sdd`, `q`, `qd`, `qdd`, `tau`,
`grip`, `ratios`, `active_count`, `grid_s`, `grid_x`, `grid_u`, `mvc` when known), each arm's
`arm_q_<arm>` / `arm_qd_<arm>`, and `meta`: the metadata as one JSON string.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping

import numpy as np

from torus_bench.planning.trajectory import Trajectory
from torus_bench.provenance import versions
from torus_bench.report.figures import save_phase_plane, save_torques
from torus_bench.report.files import (
    atomic_path,
    json_safe,
    output_folder,
    with_versions,
    write_json,
    write_text_atomic,
)

FORMAT = "torus-bench trajectory"
FORMAT_VERSION = 1
ARRAY_FIELDS: tuple[str, ...] = (
    "t", "s", "sd", "sdd", "q", "qd", "qdd", "tau", "grip", "ratios", "active_count",
    "grid_s", "grid_x", "grid_u",
)
WRENCH_COMPONENTS: tuple[str, ...] = ("fx", "fz", "m")
JOINTS: tuple[str, ...] = ("theta", "phi", "psi")


def trajectory_metadata(traj: Trajectory, settings: Mapping[str, object] | None = None
                        ) -> dict[str, object]:
    """The scalar facts of a trajectory, the settings and the library versions (JSON-ready)."""
    meta: dict[str, object] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "planner": traj.planner,
        "system": traj.system,
        "payload_kg": traj.payload,
        "duration_s": traj.duration,
        "gridpoints": traj.gridpoints,
        "fine": traj.fine,
        "samples": int(traj.t.size),
        "solve_time_s": traj.solve_time,
        "max_ratio": traj.max_ratio,
        "max_torque_ratio": traj.max_torque_ratio,
        "max_force_n": traj.max_force,
        "saturated_fraction": traj.saturated_fraction,
        "min_active_theory": traj.min_active_theory,
        "bounds": traj.bounds.as_dict(),
        "actuators": list(traj.actuators),
        "hands": list(traj.hands),
        "row_names": list(traj.row_names),
        "timings_s": dict(traj.timings),
        "settings": dict(settings or {}),
        "versions": versions(),
    }
    return json_safe(meta)  # type: ignore[return-value]


def write_npz(traj: Trajectory, path: str | os.PathLike[str],
              settings: Mapping[str, object] | None = None) -> None:
    """Every array of `traj` plus the metadata (key `meta`, JSON) into one .npz, atomically."""
    arrays: dict[str, np.ndarray] = {name: np.asarray(getattr(traj, name)) for name in ARRAY_FIELDS}
    if traj.mvc is not None:
        arrays["mvc"] = np.asarray(traj.mvc)
    for arm in traj.arm_q:
        arrays[f"arm_q_{arm}"] = np.asarray(traj.arm_q[arm])
        arrays[f"arm_qd_{arm}"] = np.asarray(traj.arm_qd[arm])
    arrays["meta"] = np.array(json.dumps(trajectory_metadata(traj, settings)))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]


def read_npz(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """(arrays, metadata) of a file written by write_npz (no pickles are loaded)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k != "meta"}
        meta = json.loads(str(data["meta"]))
    return arrays, meta


def csv_columns(traj: Trajectory) -> list[str]:
    """Column names of the CSV: time and path state, each arm's joints, torques, grips, count."""
    cols = ["t", "s", "sd", "sdd"]
    for arm in traj.arm_q:
        cols += [f"{arm}_{j}" for j in JOINTS]
        cols += [f"{arm}_{j}_d" for j in JOINTS]
    cols += [f"tau_{a}" for a in traj.actuators]
    cols += [f"grip_{h}_{c}" for h in traj.hands for c in WRENCH_COMPONENTS]
    cols.append("active_count")
    return cols


def csv_text(traj: Trajectory, settings: Mapping[str, object] | None = None) -> str:
    """The CSV: '# key: value' comment lines (metadata as JSON), a header, one row per sample.

    Units: t [s], s [-], sd [1/s], sdd [1/s^2], angles [rad], rates [rad/s], tau [N m],
    grip fx, fz [N], m [N m]. A segment join appears twice (same t, each side's s'').
    """
    meta = trajectory_metadata(traj, settings)
    buf = io.StringIO()
    for key, value in meta.items():
        buf.write(f"# {key}: {json.dumps(value)}\n")
    parts = [traj.t[:, None], traj.s[:, None], traj.sd[:, None], traj.sdd[:, None]]
    for arm in traj.arm_q:
        parts += [traj.arm_q[arm], traj.arm_qd[arm]]
    parts += [traj.tau, traj.grip, traj.active_count[:, None].astype(float)]
    table = np.hstack(parts)
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(csv_columns(traj))
    n_float = table.shape[1] - 1
    for row in table:
        writer.writerow([f"{v:.17g}" for v in row[:n_float]] + [str(int(row[-1]))])
    return buf.getvalue()


def write_csv(traj: Trajectory, path: str | os.PathLike[str],
              settings: Mapping[str, object] | None = None) -> None:
    write_text_atomic(path, csv_text(traj, settings))


def read_csv(path: str | os.PathLike[str]) -> tuple[list[str], np.ndarray, dict[str, object]]:
    """(column names, table (M, columns), metadata) of a file written by write_csv."""
    meta: dict[str, object] = {}
    with open(path, encoding="utf-8", newline="") as fh:
        lines = fh.readlines()
    body = []
    for line in lines:
        if line.startswith("# "):
            key, _, value = line[2:].partition(": ")
            meta[key] = json.loads(value)
        else:
            body.append(line)
    reader = csv.reader(body)
    header = next(reader)
    rows = list(reader)
    return header, np.array(rows, dtype=float).reshape(len(rows), len(header)), meta


PLAN_FILES: dict[str, str] = {
    "trajectory_npz": "trajectory.npz",
    "trajectory_csv": "trajectory.csv",
    "phase_plane_png": "phase_plane.png",
    "torques_png": "torques.png",
    "summary_json": "summary.json",
}


def write_plan_outputs(out: str | os.PathLike[str], traj: Trajectory | None,
                       summary: Mapping[str, object], settings: Mapping[str, object]
                       ) -> dict[str, str]:
    """The files of `torus-bench plan --out DIR`: trajectory.npz, trajectory.csv,
    phase_plane.png, torques.png and summary.json into `out` (created), each atomically;
    returns {what: file}. An infeasible result (traj None) writes only summary.json."""
    out = output_folder(out)
    written: dict[str, str] = {}
    if traj is not None:
        write_npz(traj, out / PLAN_FILES["trajectory_npz"], settings)
        write_csv(traj, out / PLAN_FILES["trajectory_csv"], settings)
        case = str(summary.get("path_name") or "")  # the path's name: what was planned
        save_phase_plane(traj, out / PLAN_FILES["phase_plane_png"], case=case)
        save_torques(traj, out / PLAN_FILES["torques_png"], case=case)
        written = {k: str(out / v) for k, v in PLAN_FILES.items()}
    else:
        written = {"summary_json": str(out / PLAN_FILES["summary_json"])}
    record = with_versions({**summary, "out": written, "settings": dict(settings)})
    write_json(out / PLAN_FILES["summary_json"], record)
    return written

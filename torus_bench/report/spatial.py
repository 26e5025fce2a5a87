"""Writing a plan of a URDF system (`torus-bench plan --system panda --out DIR`): the planned
motion on its grid as NPZ (lossless) and CSV (one row per grid point), and summary.json, each
atomically (report/files.py). Both trajectory files carry the same metadata as the planar
ones: the result, the settings and the versions of the libraries underneath.

Columns / keys: t [s], s [-], sd = s' [1/s], sdd = s'' [1/s^2] (the segment that starts at
the point; the last point the last segment's) and, where the plan knows its joints, q_<joint>
[rad], qd_<joint> [rad/s], qdd_<joint> [rad/s^2] and tau_<joint> [N m]. Figures:
phase_plane.png (s' over s) and torques.png (|tau| / limit over t).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence

import numpy as np

from torus_bench.provenance import versions
from torus_bench.report.figures import new_figure, save_figure
from torus_bench.report.files import (
    atomic_path,
    json_safe,
    output_folder,
    with_versions,
    write_json,
    write_text_atomic,
)

FORMAT = "torus-bench spatial trajectory"
FORMAT_VERSION = 1
SPATIAL_PLAN_FILES = {"trajectory_npz": "trajectory.npz", "trajectory_csv": "trajectory.csv",
                      "phase_plane_png": "phase_plane.png", "torques_png": "torques.png",
                      "summary_json": "summary.json"}


def _metadata(summary: Mapping[str, object], settings: Mapping[str, object]) -> dict[str, object]:
    keep = ("planner", "system", "payload", "duration", "gridpoints", "max_ratio", "path",
            "path_name", "gravity")
    return {"format": FORMAT, "format_version": FORMAT_VERSION,
            "result": json_safe({k: summary.get(k) for k in keep}),
            "settings": json_safe(dict(settings)), "versions": versions()}


def _columns(samples: Mapping[str, np.ndarray], joints: Sequence[str]) -> tuple[list[str], np.ndarray]:
    names = ["t", "s", "sd", "sdd"]
    parts = [np.asarray(samples[k], dtype=float)[:, None] for k in names]
    for key, fmt in (("q", "{}"), ("qd", "{}_d"), ("qdd", "{}_dd"), ("tau", "tau_{}")):
        if key in samples:
            names += [fmt.format(j) for j in joints]
            parts.append(np.asarray(samples[key], dtype=float))
    return names, np.hstack(parts)


def spatial_csv_text(samples: Mapping[str, np.ndarray], joints: Sequence[str],
                     meta: Mapping[str, object]) -> str:
    """'# key: value' metadata lines, a header, one row per grid point (17 digits)."""
    buf = io.StringIO()
    for key, value in meta.items():
        buf.write(f"# {key}: {json.dumps(value)}\n")
    names, table = _columns(samples, joints)
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    for row in table:
        writer.writerow([f"{v:.17g}" for v in row])
    return buf.getvalue()


def save_spatial_figures(samples: Mapping[str, np.ndarray], joints: Sequence[str],
                         torque_limits: np.ndarray, phase_png: str | os.PathLike[str],
                         torques_png: str | os.PathLike[str], *, title: str = "") -> None:
    """phase_plane.png (s' over s on the planning grid) and, when the samples hold torques,
    torques.png (each motor's |tau| / limit over t, the limit at 1); atomically."""
    fig = new_figure((6.4, 3.6))
    ax = fig.add_subplot()
    ax.plot(samples["s"], samples["sd"], color="C0", lw=1.2, label="planned s'")
    ax.set_xlabel("s [-]")
    ax.set_ylabel("s' [1/s]")
    ax.grid(True, lw=0.3)
    ax.set_title(title, fontsize=9)
    save_figure(fig, phase_png)
    if "tau" not in samples:
        return
    fig = new_figure((6.4, 3.8))
    ax = fig.add_subplot()
    ratio = np.abs(np.asarray(samples["tau"])) / np.asarray(torque_limits, dtype=float)
    for k, name in enumerate(joints):
        ax.plot(samples["t"], ratio[:, k], lw=1.0, label=name)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="motor limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|tau| / limit (planning grid)")
    ax.set_ylim(0.0, 1.1)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=6, ncols=2, loc="best")
    ax.set_title(title, fontsize=9)
    save_figure(fig, torques_png)


def write_spatial_plan_outputs(out: str | os.PathLike[str], samples: Mapping[str, np.ndarray] | None,
                               joints: Sequence[str], torque_limits: np.ndarray,
                               summary: Mapping[str, object],
                               settings: Mapping[str, object]) -> dict[str, str]:
    """trajectory.npz, trajectory.csv, phase_plane.png, torques.png (when the samples hold
    torques) and summary.json into `out` (created), each atomically; an infeasible plan
    (samples None) writes only summary.json. Returns {what: file}.

    Raises:
        OutputError when a file cannot be written.
    """
    folder = output_folder(out)
    written = {k: str(folder / v) for k, v in SPATIAL_PLAN_FILES.items()}
    if samples is not None:
        meta = _metadata(summary, settings)
        arrays = {k: np.asarray(v) for k, v in samples.items()}
        arrays["joints"] = np.array(list(joints))
        arrays["meta"] = np.array(json.dumps(meta))
        with atomic_path(written["trajectory_npz"]) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]
        write_text_atomic(written["trajectory_csv"], spatial_csv_text(samples, joints, meta))
        title = f"{summary.get('path_name')}: {summary.get('system')}, {summary.get('payload')} kg, " \
                f"duration {summary.get('duration'):.4f} s"
        save_spatial_figures(samples, joints, torque_limits, written["phase_plane_png"],
                             written["torques_png"], title=title)
        if "tau" not in samples:
            del written["torques_png"]
    else:
        written = {"summary_json": written["summary_json"]}
    write_json(written["summary_json"], with_versions({**summary, "out": written,
                                                       "settings": dict(settings)}))
    return written

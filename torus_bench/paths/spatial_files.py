"""Reading path files of the spatial kinds (format: docs/paths.md, "Spatial paths"):
`kind = "joint"` (rows of joint angles) into JointPath and `kind = "se3"` (the object frame's
positions and rotation vectors) into ObjectPath; `kind = "planar"` (or no kind) is
paths/files.py's.

Every problem is a PathFileError naming the file, the line when it can be found, the key and
the reason; a path that parses but the system cannot follow is a PathCheckError (file, arm, s).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import PathCheckError, PathError, PathFileError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system_file import system_beside
from torus_bench.paths.files import KINDS, load_path, toml_string
from torus_bench.paths.ik import IKSettings
from torus_bench.paths.joint import JointPath
from torus_bench.paths.path import BSplinePath
from torus_bench.paths.se3 import MAX_ROTATION_STEP, ObjectPath
from torus_bench.paths.spline import MAX_DEGREE, MIN_DEGREE
from torus_bench.paths.system_joints import check_spatial_path
from torus_bench.tomlfile import Table, parse_table, read_table

COMMON_KEYS = ("kind", "name", "description", "degree", "system")
JOINT_KEYS = COMMON_KEYS + ("control_points",)
SE3_KEYS = COMMON_KEYS + ("positions", "rotations", "start")

AnyPath = BSplinePath | JointPath | ObjectPath


def load_spatial_path(file: str | os.PathLike[str], system: Any = None, *, check: bool = True,
                      settings: IKSettings | None = None) -> AnyPath:
    """Read a path file of any kind; with check, verify that `system` (a SpatialSystem; default:
    the file's `system` key, built at its default payload) can follow it.

    Returns a JointPath, an ObjectPath, or for a planar file its BSplinePath (checked as
    paths.files.load_path does).

    Raises:
        PathFileError (file:line [key]) for a malformed file, PathCheckError (file, arm, s)
        for one the system cannot follow.
    """
    name = os.fspath(file)
    top = read_table(Path(file), PathFileError)
    if top.choice("kind", KINDS, "planar") == "planar":
        return load_path(file, check=check)
    path, system_name = _from_table(top)
    if system is None and system_name is not None:
        system = build_spatial_system(system_beside(system_name, Path(file).parent))
    if system is not None:
        _against_system(top, path, system)
        if check:
            try:
                check_spatial_path(path, system, settings)
            except PathError as exc:
                raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=name) from None
    return path


def path_kind(file: str | os.PathLike[str]) -> str:
    """The kind of a path file ("planar", "joint" or "se3"); PathFileError if it has none of
    them or cannot be read."""
    return read_table(Path(file), PathFileError).choice("kind", KINDS, "planar")


def file_system(file: str | os.PathLike[str]) -> str | None:
    """The `system` a spatial path file names (None when it names none); a system file's
    relative path is relative to the path file's folder."""
    top = read_table(Path(file), PathFileError)
    if "system" not in top:
        return None
    return system_beside(top.string("system", nonempty=True), Path(file).parent)


def parse_spatial_path(text: str, *, file: str | None = None,
                       system: Any = None) -> JointPath | ObjectPath:
    """Parse the text of a joint or se3 path file (no reachability check); with `system`, also
    check the row lengths and [start] arms against it."""
    top = parse_table(text, PathFileError, file)
    path, _ = _from_table(top)
    if system is not None:
        _against_system(top, path, system)
    return path


def _from_table(top: Table) -> tuple[JointPath | ObjectPath, str | None]:
    kind = top.choice("kind", KINDS, "planar")
    if kind == "planar":
        raise top.fail("a planar path (no kind, or kind = \"planar\"): read it with "
                       "torus_bench.paths.files.load_path", "kind")
    top.only(JOINT_KEYS if kind == "joint" else SE3_KEYS)
    name = top.string("name", nonempty=True)
    description = top.string("description", "").strip()
    system = top.string("system", nonempty=True) if "system" in top else None
    degree = top.integer("degree", 3, minimum=MIN_DEGREE, maximum=MAX_DEGREE)
    try:
        if kind == "joint":
            cp = _rows(top, "control_points", None, degree)
            return JointPath(cp, degree, name=name, description=description), system
        p = _rows(top, "positions", 3, degree)
        r = _rows(top, "rotations", 3, degree)
        if len(p) != len(r):
            raise top.fail(f"positions has {len(p)} rows and rotations {len(r)}: one of each "
                           "per control point", "rotations")
        steps = np.linalg.norm(np.diff(r, axis=0), axis=1)
        if steps.size and steps.max() > MAX_ROTATION_STEP:
            i = int(np.argmax(steps))
            raise top.fail(f"rotations[{i}] and rotations[{i + 1}] differ by {steps[i]:.4f} rad "
                           "(more than pi): write the rotation vectors continuous, adding points "
                           "for a large turn", "rotations")
        return ObjectPath(p, r, degree, name=name, description=description,
                          start=_start(top)), system
    except PathError as exc:  # validated above; keep the file context if something slipped
        raise top.fail(exc.reason, None) from None


def _rows(top: Table, key: str, width: int | None, degree: int) -> np.ndarray:
    raw = top.get(key)
    if raw is None:
        raise top.missing(key)
    what = f"[{', '.join('xyz')}]" if width == 3 and key == "positions" else "a row"
    if not isinstance(raw, list) or not raw:
        raise top.fail(f"{key} must be a list of rows of numbers, got {raw!r}", key)
    width = width or (len(raw[0]) if isinstance(raw[0], list) else 0)
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != width or width == 0:
            n = len(row) if isinstance(row, list) else "not a list"
            raise top.fail(f"{key}[{i}] must be {what} of {width} numbers like {key}[0], got "
                           f"{n} ({row!r})", key)
        for v in row:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise top.fail(f"{key}[{i}] holds a non-number: {v!r}", key)
            if not math.isfinite(v):
                raise top.fail(f"{key}[{i}] is not finite: {row!r}", key)
    if len(raw) < degree + 1:
        raise top.fail(f"too few rows: a degree-{degree} B-spline needs at least {degree + 1}, "
                       f"got {len(raw)}", key)
    return np.array(raw, dtype=float)


def _start(top: Table) -> dict[str, list[float]]:
    if "start" not in top:
        return {}
    if not isinstance(top.get("start"), dict):
        raise top.fail(f"start must be a table of joint angles per arm, got {top.get('start')!r}",
                       "start")
    table = top.table("start")
    out = {}
    for arm in table:
        q = table.get(arm)
        if not isinstance(q, list) or not q or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in q):
            raise table.fail(f"start.{arm} must be a list of finite joint angles [rad], got "
                             f"{q!r}", arm)
        out[arm] = [float(v) for v in q]
    return out


def _against_system(top: Table, path: JointPath | ObjectPath, system: Any) -> None:
    """Row lengths and [start] arms that do not fit the system, as file errors."""
    if isinstance(path, JointPath):
        if path.n_joints != system.nv:
            raise top.fail(f"control_points rows have {path.n_joints} joint angles, system "
                           f"{system.name!r} has {system.nv} joints: "
                           f"{', '.join(system.joint_names)}", "control_points")
        return
    table = top.table("start")
    for arm, q in path.start.items():
        if arm not in system.arms:
            raise table.fail(f"unknown arm {arm!r} in [start]; system {system.name!r} has: "
                             f"{', '.join(system.arms)}", arm)
        n = len(system.arm_joints[arm])
        if len(q) != n:
            raise table.fail(f"start.{arm} has {len(q)} joint angles, the arm has {n}", arm)


def spatial_path_to_toml(path: JointPath | ObjectPath, *, system: str | None = None,
                         comment: str = "") -> str:
    """The text of a path file for a joint or object path (parse_spatial_path reads it back to
    the same numbers: floats by repr).

    Args:
        path: the JointPath or ObjectPath.
        system: the `system` key to write (None: none).
        comment: lines written as TOML comments at the top.

    Returns:
        The file's text.
    """
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    kind = "joint" if isinstance(path, JointPath) else "se3"
    lines += [f'kind = "{kind}"', f"name = {toml_string(path.name)}"]
    if path.description:
        lines.append(f"description = {toml_string(path.description)}")
    if system is not None:
        lines.append(f"system = {toml_string(system)}")
    lines.append(f"degree = {path.degree}")

    def rows(key: str, values: np.ndarray) -> None:
        lines.append(f"{key} = [")
        lines.extend("  [" + ", ".join(repr(float(v)) for v in row) + "],"
                     for row in np.asarray(values, dtype=float))
        lines.append("]")

    if isinstance(path, JointPath):
        rows("control_points", path.control_points)
    else:
        rows("positions", path.positions)
        rows("rotations", path.rotations)
        if path.start:
            lines += ["", "[start]"]
            lines += [f"{arm} = [{', '.join(repr(float(v)) for v in q)}]"
                      for arm, q in path.start.items()]
    return "\n".join(lines) + "\n"

"""Reading TOML path files (format: docs/paths.md) into BSplinePath, with file-level errors.

Every problem is a PathFileError naming the file, the line when it can be found, the key and
the reason; a path that parses but cannot be followed is a PathCheckError (s and arm).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import PathCheckError, PathError, PathFileError
from torus_bench.model import kinematics as kin
from torus_bench.paths.path import MAX_DEGREE, MIN_DEGREE, BSplinePath, check_path
from torus_bench.tomlfile import Table, parse_table, read_table

REQUIRED_KEYS = ("name", "control_points")
OPTIONAL_KEYS = ("description", "degree", "elbow", "alpha_unit", "kind")
# Path kinds of a path file's `kind` key: planar (the default) here, the others in
# paths/spatial_files.py.
KINDS = ("planar", "joint", "se3")
ALPHA_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

# Consecutive control points whose alpha differs by more than this are almost certainly an
# angle written wrapped (e.g. 3.1 then -3.1): the bar would spin nearly a full turn.
MAX_ALPHA_STEP = math.pi



def load_path(file: str | os.PathLike[str], *, check: bool = True) -> BSplinePath:
    """Read and validate a path file (format: docs/paths.md).

    Args:
        file: the TOML path file.
        check: also verify that both arms can follow it (reach, singularity margin, jumps).

    Returns:
        The BSplinePath.

    Raises:
        PathFileError (file:line [key]: a malformed file), PathCheckError (s, arm: a path an
        arm cannot follow).
    """
    name = os.fspath(file)
    path = _from_table(read_table(Path(file), PathFileError))
    if check:
        try:
            check_path(path)
        except PathError as exc:
            raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=name) from None
    return path


def parse_path(text: str, *, file: str | None = None) -> BSplinePath:
    """Parse the text of a path file (no reachability check)."""
    return _from_table(parse_table(text, PathFileError, file))


def _from_table(top: Table) -> BSplinePath:
    kind = top.choice("kind", KINDS, "planar")
    if kind != "planar":
        raise top.fail(f"a {kind!r} path is a spatial path, not a planar one: read it with "
                       "torus_bench.paths.spatial_files.load_spatial_path", "kind")
    top.only(REQUIRED_KEYS + OPTIONAL_KEYS)
    top.require(*REQUIRED_KEYS)
    name = top.string("name", nonempty=True)
    description = top.string("description", "")
    degree = top.integer("degree", 3)
    if not MIN_DEGREE <= degree <= MAX_DEGREE:
        raise top.fail(
            f"degree must be from {MIN_DEGREE} to {MAX_DEGREE} (the planners need a continuous "
            f"first derivative), got {degree}", "degree",
        )
    unit = top.get("alpha_unit", "rad")
    if unit not in ALPHA_UNITS:
        raise top.fail(f"alpha_unit must be one of: {', '.join(ALPHA_UNITS)}; got {unit!r}",
                       "alpha_unit")

    cp = _control_points(top.get("control_points"), degree, top.fail)
    cp[:, 2] *= ALPHA_UNITS[unit]
    steps = np.abs(np.diff(cp[:, 2]))
    if steps.size and steps.max() > MAX_ALPHA_STEP:
        i = int(np.argmax(steps))
        raise top.fail(
            f"alpha jumps by {steps[i]:.4f} rad from control_points[{i}] to "
            f"control_points[{i + 1}] (more than pi): write alpha unwrapped (continuous), "
            "adding points for a large rotation", "control_points",
        )

    elbow: dict[str, int] = {}
    if "elbow" in top:
        if not isinstance(top.get("elbow"), dict):
            raise top.fail(f"elbow must be a table with keys left/right, got {top.get('elbow')!r}",
                           "elbow")
        table = top.table("elbow")
        for arm in table:
            branch = table.get(arm)
            if arm not in kin.ARMS:
                raise table.fail(f"unknown arm {arm!r} in [elbow]; choose one of: left, right", arm)
            if isinstance(branch, bool) or branch not in (1, -1):
                raise table.fail(f"elbow.{arm} must be +1 or -1, got {branch!r}", arm)
            elbow[arm] = int(branch)

    try:
        return BSplinePath(cp, degree, name=name, description=description.strip(), elbow=elbow)
    except PathError as exc:  # validated above; keep the file context if something slipped
        raise top.fail(exc.reason, None) from None


def _control_points(raw: Any, degree: int, fail: Any) -> np.ndarray:
    key = "control_points"
    if not isinstance(raw, list):
        raise fail(f"control_points must be a list of [x, z, alpha], got {raw!r}", key)
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != 3:
            raise fail(
                f"control_points[{i}] must be [x, z, alpha] (3 numbers), got {row!r}", key
            )
        for v in row:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise fail(f"control_points[{i}] holds a non-number: {v!r}", key)
            if not math.isfinite(v):
                raise fail(f"control_points[{i}] is not finite: {row!r}", key)
    if len(raw) < degree + 1:
        raise fail(
            f"too few control points: a degree-{degree} B-spline needs at least {degree + 1}, "
            f"got {len(raw)}", key,
        )
    return np.array(raw, dtype=float)


# --- writing: the text of a path file (report.paths writes it) ---

def toml_string(text: str) -> str:
    """A TOML basic string (one line; quotes, backslashes and control characters escaped)."""
    out = []
    for ch in text:
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def path_to_toml(path: BSplinePath, *, comment: str = "") -> str:
    """The text of a path file for `path` (alpha in rad, elbow table when the path has one)."""
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    lines += [f"name = {toml_string(path.name)}"]
    if path.description:
        lines.append(f"description = {toml_string(path.description)}")
    lines += [f"degree = {path.degree}", 'alpha_unit = "rad"', "control_points = ["]
    for row in np.asarray(path.control_points, dtype=float):
        lines.append("  [" + ", ".join(repr(float(v)) for v in row) + "],")
    lines.append("]")
    if path.elbow:
        lines += ["", "[elbow]"] + [f"{arm} = {int(b)}" for arm, b in sorted(path.elbow.items())]
    return "\n".join(lines) + "\n"

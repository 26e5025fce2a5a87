"""Writing a BSplinePath as a TOML path file (format: docs/paths.md) that `load_path` reads
back to the same control points, bit for bit (floats written with repr)."""

from __future__ import annotations

import os

import numpy as np

from torus_bench.report.files import write_text_atomic
from torus_bench.paths.path import BSplinePath


def _toml_string(text: str) -> str:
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
    lines += [f"name = {_toml_string(path.name)}"]
    if path.description:
        lines.append(f"description = {_toml_string(path.description)}")
    lines += [f"degree = {path.degree}", 'alpha_unit = "rad"', "control_points = ["]
    for row in np.asarray(path.control_points, dtype=float):
        lines.append("  [" + ", ".join(repr(float(v)) for v in row) + "],")
    lines.append("]")
    if path.elbow:
        lines += ["", "[elbow]"] + [f"{arm} = {int(b)}" for arm, b in sorted(path.elbow.items())]
    return "\n".join(lines) + "\n"


def write_path_file(path: BSplinePath, file: str | os.PathLike[str], *, comment: str = "") -> None:
    """Write `path` to `file` atomically."""
    write_text_atomic(file, path_to_toml(path, comment=comment))

"""A table of bad path files, shared by the API tests and the CLI tests.

Each entry: the file text, the error class, a regex the message must match (the reason),
and what the error must carry (line, key, arm, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from torus_bench.errors import PathCheckError, PathFileError
from torus_bench.model import kinematics as kin

GOOD_POINTS = "[[0.0, 0.5, 0.0], [0.0, 0.55, 0.0], [0.0, 0.6, 0.0], [0.0, 0.65, 0.0]]"
HEAD = 'name = "bad"\n'


@dataclass(frozen=True)
class BadFile:
    id: str
    text: str
    error: type[Exception]
    match: str  # regex on str(error)
    line: int | None = None  # PathFileError.line expected (None: not checked)
    key: str | None = None
    arm: str | None = None  # PathCheckError.arm expected
    s: float | None = None  # PathCheckError.s expected (approx); nan = any value but present


def _points(rows: list[tuple[float, float, float]]) -> str:
    return "control_points = [" + ", ".join(f"[{x!r}, {z!r}, {a!r}]" for x, z, a in rows) + "]\n"


def _linear(a: tuple[float, float, float], b: tuple[float, float, float]) -> str:
    """Six control points of a clamped cubic that is exactly linear in s in [0, 3]."""
    greville = (0.0, 1 / 9, 1 / 3, 2 / 3, 8 / 9, 1.0)
    return _points([tuple(p + (q - p) * g for p, q in zip(a, b, strict=True))
                    for g in greville])  # type: ignore[misc]


# Bar centre height at which the (centred, level) bar puts each wrist at exactly full reach.
_HX = 0.5 * kin.BAR_LENGTH - kin.BASE_X["right"]  # wrist x offset from its shoulder: 0.131 m
_Z_STRETCHED = math.sqrt(kin.REACH_MAX**2 - _HX**2)
# Height at which |sin phi| = 0.03: valid IK, but below the 0.05 singularity tolerance.
_R_NEAR = math.sqrt(kin.LINK_K**2 + kin.LINK_L**2 + 2 * kin.LINK_K * kin.LINK_L * math.cos(0.03))
_Z_NEAR = math.sqrt(_R_NEAR**2 - _HX**2)

NAN = float("nan")

BAD_FILES: tuple[BadFile, ...] = (
    BadFile("toml-unterminated", HEAD + "control_points = [[0, 0.5, 0],\n", PathFileError,
            r"unterminated.toml:2: malformed TOML: Invalid value \(at end of document\)", line=2),
    BadFile("toml-no-value", 'description = "x"\nname =\n', PathFileError,
            r"no-value.toml:2: malformed TOML: Invalid value \(column 7\)", line=2),
    BadFile("unknown-key", HEAD + "speed = 3.0\ncontrol_points = " + GOOD_POINTS + "\n",
            PathFileError, r"unknown key 'speed'", line=2, key="speed"),
    BadFile("missing-control-points", HEAD, PathFileError,
            r"missing required key 'control_points'"),
    BadFile("missing-name", "control_points = " + GOOD_POINTS + "\n", PathFileError,
            r"missing required key 'name'"),
    BadFile("empty-name", 'name = " "\ncontrol_points = ' + GOOD_POINTS + "\n", PathFileError,
            r"name must be a non-empty string", line=1, key="name"),
    BadFile("too-few-points", HEAD + "control_points = [[0, 0.5, 0], [0, 0.6, 0], [0, 0.7, 0]]\n",
            PathFileError, r"too few control points: a degree-3 B-spline needs at least 4, got 3",
            key="control_points"),
    BadFile("nan", HEAD + "control_points = [[0, 0.5, 0], [0, nan, 0], [0, 0.6, 0], [0, 0.7, 0]]\n",
            PathFileError, r"control_points\[1\] is not finite"),
    BadFile("inf", HEAD + "control_points = [[0, 0.5, 0], [0, 0.6, 0], [inf, 0.6, 0], [0, 0.7, 0]]\n",
            PathFileError, r"control_points\[2\] is not finite"),
    BadFile("short-row", HEAD + "control_points = [[0, 0.5, 0], [0, 0.6], [0, 0.6, 0], [0, 0.7, 0]]\n",
            PathFileError, r"control_points\[1\] must be \[x, z, alpha\] \(3 numbers\)"),
    BadFile("non-number", HEAD + 'control_points = [[0, 0.5, 0], [0, "up", 0], [0, 0.6, 0], [0, 0.7, 0]]\n',
            PathFileError, r"control_points\[1\] holds a non-number: 'up'"),
    BadFile("points-not-list", HEAD + "control_points = 4\n", PathFileError,
            r"control_points must be a list"),
    BadFile("degree-1", HEAD + "degree = 1\ncontrol_points = " + GOOD_POINTS + "\n", PathFileError,
            r"degree must be from 2 to 5", line=2, key="degree"),
    BadFile("degree-float", HEAD + "degree = 2.5\ncontrol_points = " + GOOD_POINTS + "\n",
            PathFileError, r"degree must be an integer, got 2.5", key="degree"),
    BadFile("elbow-zero", HEAD + "control_points = " + GOOD_POINTS + "\n[elbow]\nleft = 0\n",
            PathFileError, r"elbow.left must be \+1 or -1, got 0", line=4, key="elbow.left"),
    BadFile("elbow-unknown-arm", HEAD + "control_points = " + GOOD_POINTS + "\n[elbow]\nmiddle = 1\n",
            PathFileError, r"unknown arm 'middle' in \[elbow\]; choose one of: left, right"),
    BadFile("alpha-unit", HEAD + 'alpha_unit = "grad"\ncontrol_points = ' + GOOD_POINTS + "\n",
            PathFileError, r"alpha_unit must be one of: rad, deg", key="alpha_unit"),
    BadFile("alpha-wrapped-jump", HEAD + "control_points = [[0, 0.5, 3.0], [0, 0.55, 3.1], "
            "[0, 0.6, -3.1], [0, 0.65, -3.0]]\n", PathFileError,
            r"alpha jumps by 6.2\d* rad from control_points\[1\] to control_points\[2\]"),
    BadFile("out-of-reach", HEAD + _linear((0.0, 0.6, 0.0), (0.0, 1.25, 0.0)), PathCheckError,
            r"left arm, s = 2\.\d+: out of reach: wrist 1\.12\d+ m from the shoulder, beyond "
            r"K \+ L", arm="left", s=NAN),
    BadFile("through-stretched", HEAD + "degree = 2\n" + _points(
                [(0.0, 0.6, 0.0), (0.0, 2 * _Z_STRETCHED - 0.6, 0.0), (0.0, 0.6, 0.0)]),
            PathCheckError, r"left arm, s = 0\.5: passes through the elbow singularity \(arm "
            r"fully stretched, phi = 0\): the elbow branch would flip", arm="left", s=0.5),
    BadFile("through-folded", HEAD + _linear((0.031, kin.REACH_MIN, 0.0), (0.231, kin.REACH_MIN, 0.0)),
            PathCheckError, r"left arm, s = 1\.5: passes through the elbow singularity \(arm "
            r"fully folded, phi = pi\)", arm="left", s=1.5),
    BadFile("near-stretched", HEAD + _linear((0.0, 0.6, 0.0), (0.0, _Z_NEAR, 0.0)),
            PathCheckError, r"left arm, s = 3: too close to the elbow singularity \(arm nearly "
            r"stretched, phi = 0\): \|sin phi\| = 0\.0300 < 0\.05", arm="left", s=3.0),
)

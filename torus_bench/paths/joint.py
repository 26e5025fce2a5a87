"""Joint-space paths q(s) of a system (e.g. one 7-joint Panda): a clamped uniform B-spline of
rows of joint angles, s in [0, n_ctrl - degree], as for planar paths, and their check against
the system's joint ranges.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from scipy.interpolate import BSpline, PPoly

from torus_bench.errors import PathError
from torus_bench.paths.spline import ParametrisedPath, check_degree, clamped_spline


class JointPath(ParametrisedPath):
    """q(s): joint angles [rad] (one column per joint), clamped uniform B-spline of `degree`.

    `check_joint_ranges` checks the curve itself against joint ranges, exactly (each joint's
    extremes from the roots of its derivative on every polynomial piece).
    """

    def __init__(self, control_points: np.ndarray, degree: int = 3, *, name: str = "joint",
                 description: str = "") -> None:
        degree = check_degree(degree)
        cp = np.asarray(control_points, dtype=float)
        if cp.ndim != 2 or cp.shape[1] < 1:
            raise PathError(f"control points must have shape (n, joints), got {cp.shape}")
        if cp.shape[0] < degree + 1:
            raise PathError(f"too few control points: a degree-{degree} B-spline needs at "
                            f"least {degree + 1}, got {cp.shape[0]}")
        if not np.isfinite(cp).all():
            i = int(np.argmax(~np.isfinite(cp).all(axis=1)))
            raise PathError(f"control point {i} is not finite: {cp[i].tolist()}")
        self.name, self.description, self.degree = name, description, degree
        self.control_points = cp.copy()
        self.control_points.setflags(write=False)
        self.s_start, self.s_end = 0.0, float(cp.shape[0] - degree)
        self._spline = clamped_spline(cp, degree)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    @property
    def n_joints(self) -> int:
        return int(self.control_points.shape[1])

    def greville(self) -> np.ndarray:
        """s at each control point (the mean of its degree interior knots): where it acts most."""
        t, k = self._spline.t, self.degree
        return np.array([t[i + 1:i + k + 1].mean() for i in range(len(self.control_points))])

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q_s, q_ss, each (n, joints), at s (n,) in range."""
        s = self.check_s(s)
        return self._spline(s), self._d1(s), self._d2(s)

    def derivative(self, s: np.ndarray, order: int, joint: int | None = None, *,
                   checked: bool = False) -> np.ndarray:
        """q (order 0), q_s (1) or q_ss (2) at s (n,) in range: (n, joints), or (n,) of one
        `joint` (the same numbers as its column): one of evaluate's three, where a caller needs
        only some (the fine check: q where it runs inverse dynamics, one joint's q_s where its
        speed is near its bound). checked: s is a float array that check_s returned or that
        lies between values it returned (the fine check's samples, ~25 calls per check: 11 us
        each saved)."""
        if not checked:
            s = self.check_s(s)
        if joint is None:
            return (self._spline, self._d1, self._d2)[order](s)
        return self._columns[order][joint](s)

    @functools.cached_property
    def _columns(self) -> tuple[tuple[BSpline, ...], ...]:
        """Per joint, q, q_s, q_ss as splines of their own (scalar coefficients)."""
        return tuple(tuple(BSpline(f.t, f.c[:, j], f.k, extrapolate=f.extrapolate)
                           for j in range(self.n_joints))
                     for f in (self._spline, self._d1, self._d2))

    def __repr__(self) -> str:
        return (f"JointPath(name={self.name!r}, degree={self.degree}, "
                f"n_ctrl={len(self.control_points)}, joints={self.n_joints}, "
                f"s=[{self.s_start:g}, {self.s_end:g}])")


def extremes(path: JointPath) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The exact minimum and maximum of every joint over the whole path and where they are:
    (q_min, s_min, q_max, s_max), each (joints,), from the roots of q_s per polynomial piece."""
    n = path.n_joints
    out = np.empty((4, n))
    spline = path._spline
    for j in range(n):
        piece = BSpline(spline.t, spline.c[:, j], spline.k, extrapolate=False)
        roots = PPoly.from_spline(piece.derivative()).roots(extrapolate=False)
        s = np.concatenate([[path.s_start, path.s_end], np.unique(spline.t),
                            roots[np.isfinite(roots)]])
        s = s[(s >= path.s_start) & (s <= path.s_end)]
        q = piece(s)
        i_min, i_max = int(np.argmin(q)), int(np.argmax(q))
        out[:, j] = q[i_min], s[i_min], q[i_max], s[i_max]
    return out[0], out[1], out[2], out[3]


def check_joint_ranges(path: JointPath, lower: np.ndarray, upper: np.ndarray,
                       joint_names: Sequence[str], *, arm: str | None = None) -> None:
    """PathError (joint, s, reason) unless the path has one column per joint and every joint
    stays in [lower, upper] along the whole curve (exact: `extremes`)."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if path.n_joints != len(joint_names):
        raise PathError(f"the path has {path.n_joints} joint columns, the system "
                        f"{len(joint_names)} joints ({', '.join(joint_names)})", arm=arm)
    q_min, s_min, q_max, s_max = extremes(path)
    for j, name in enumerate(joint_names):
        if q_min[j] < lower[j]:
            raise PathError(f"joint {name} leaves its range: {q_min[j]:.6g} rad is below its "
                            f"lower limit {lower[j]:.6g} rad", s=float(s_min[j]), arm=arm)
        if q_max[j] > upper[j]:
            raise PathError(f"joint {name} leaves its range: {q_max[j]:.6g} rad is above its "
                            f"upper limit {upper[j]:.6g} rad", s=float(s_max[j]), arm=arm)

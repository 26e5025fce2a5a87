"""Joint-space paths q(s) of a system (e.g. one 7-joint Panda): a clamped uniform B-spline of
rows of joint angles, s in [0, n_ctrl - degree], as for planar paths, and their check against
the system's joint ranges.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from torus_bench.errors import PathError
from torus_bench.paths.spline import ParametrisedPath, check_degree, clamped_spline


class JointPath(ParametrisedPath):
    """q(s): joint angles [rad] (one column per joint), clamped uniform B-spline of `degree`.

    The curve lies in the convex hull of its control points, so control points inside a box of
    joint ranges keep the whole curve inside it: `check_joint_ranges` checks exactly that.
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

    def __repr__(self) -> str:
        return (f"JointPath(name={self.name!r}, degree={self.degree}, "
                f"n_ctrl={len(self.control_points)}, joints={self.n_joints}, "
                f"s=[{self.s_start:g}, {self.s_end:g}])")


def check_joint_ranges(path: JointPath, lower: np.ndarray, upper: np.ndarray,
                       joint_names: Sequence[str], *, arm: str | None = None) -> None:
    """PathError (joint, s, reason) unless every control point lies in [lower, upper] (then
    the whole curve does: convex hull) and the path has one column per joint."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if path.n_joints != len(joint_names):
        raise PathError(f"the path has {path.n_joints} joint columns, the system "
                        f"{len(joint_names)} joints ({', '.join(joint_names)})", arm=arm)
    cp = path.control_points
    below, above = cp < lower, cp > upper
    bad = below | above
    if bad.any():
        i, j = np.argwhere(bad)[0]
        side = "below its lower" if below[i, j] else "above its upper"
        limit = lower[j] if below[i, j] else upper[j]
        raise PathError(
            f"joint {joint_names[j]} leaves its range: control_points[{i}] = {cp[i, j]:.6g} rad "
            f"is {side} limit {limit:.6g} rad", s=float(path.greville()[i]), arm=arm)

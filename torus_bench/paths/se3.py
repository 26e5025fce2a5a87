"""Object paths in 3-D: the pose X(s) in SE(3) of the held object's frame in the world.

Positions [m] and rotation vectors [rad] at the control points are two clamped uniform
B-splines (s in [0, n_ctrl - degree], as for planar paths); the rotation is R(s) = exp([r(s)]).
`evaluate` gives p, p_s, p_ss and R with the angular velocity w = J_l(r) r_s and its
derivative w_s per unit s, world frame, exactly (paths/so3.py). Optional starting joint
angles per arm pick the IK's branch at s = 0 (paths/ik.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.interpolate import BSpline

from torus_bench.errors import PathError
from torus_bench.paths import so3
from torus_bench.paths.spline import ParametrisedPath, check_degree, clamped_spline

# Consecutive rotation vectors further apart than this are almost surely one rotation written
# in two ways (r and r - 2 pi r / |r| near |r| = pi): the spline would spin the box about.
MAX_ROTATION_STEP = math.pi  # [rad]


@dataclass(frozen=True)
class PoseSamples:
    """The object frame at s (n,): origin p and its s-derivatives (n, 3) [m], rotation R
    (n, 3, 3), angular velocity w and its derivative w_s per unit s (n, 3), world frame."""

    s: np.ndarray
    p: np.ndarray
    p_s: np.ndarray
    p_ss: np.ndarray
    R: np.ndarray
    w: np.ndarray
    w_s: np.ndarray

    def twist(self) -> np.ndarray:
        """(n, 6): (p_s, w), the velocity per unit s in Pinocchio's LOCAL_WORLD_ALIGNED order."""
        return np.hstack([self.p_s, self.w])

    def acceleration(self) -> np.ndarray:
        """(n, 6): (p_ss, w_s), the classical acceleration of the frame origin per unit s^2."""
        return np.hstack([self.p_ss, self.w_s])


def _rows(value: np.ndarray, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise PathError(f"{what} must have shape (n, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        i = int(np.argmax(~np.isfinite(arr).all(axis=1)))
        raise PathError(f"{what}[{i}] is not finite: {arr[i].tolist()}")
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


class ObjectPath(ParametrisedPath):
    """X(s) = (R(s), p(s)) of the object frame in the world, s in [0, n_ctrl - degree]."""

    def __init__(self, positions: np.ndarray, rotations: np.ndarray, degree: int = 3, *,
                 name: str = "se3", description: str = "",
                 start: Mapping[str, Sequence[float]] | None = None) -> None:
        degree = check_degree(degree)
        p, r = _rows(positions, "positions"), _rows(rotations, "rotations")
        if len(p) != len(r):
            raise PathError(f"positions has {len(p)} rows, rotations {len(r)}: one of each per "
                            "control point")
        if len(p) < degree + 1:
            raise PathError(f"too few control points: a degree-{degree} B-spline needs at "
                            f"least {degree + 1}, got {len(p)}")
        steps = np.linalg.norm(np.diff(r, axis=0), axis=1)
        if steps.size and steps.max() > MAX_ROTATION_STEP:
            i = int(np.argmax(steps))
            raise PathError(
                f"rotations[{i}] and rotations[{i + 1}] differ by {steps[i]:.4f} rad (more than "
                "pi): write the rotation vectors continuous, adding points for a large turn")
        starts: dict[str, tuple[float, ...]] = {}
        for arm, given in (start or {}).items():
            q = np.asarray(given, dtype=float)
            if q.ndim != 1 or q.size == 0 or not np.isfinite(q).all():
                raise PathError(f"start angles of arm {arm!r} must be finite numbers, got "
                                f"{q.tolist()}", arm=arm)
            starts[arm] = tuple(q.tolist())
        self.name, self.description, self.degree = name, description, degree
        self.positions, self.rotations = p, r
        self.start: Mapping[str, tuple[float, ...]] = MappingProxyType(starts)
        self.s_start, self.s_end = 0.0, float(len(p) - degree)
        self._p = clamped_spline(p, degree)
        self._r = clamped_spline(r, degree)
        self._p1, self._p2 = self._p.derivative(1), self._p.derivative(2)
        self._r1, self._r2 = self._r.derivative(1), self._r.derivative(2)

    def evaluate(self, s: np.ndarray) -> PoseSamples:
        """The pose and its first two s-derivatives at s (n,) in range."""
        s = self.check_s(s)
        rot, w, w_s = so3.angular_rates(self._r(s), self._r1(s), self._r2(s))
        return PoseSamples(s=s, p=self._p(s), p_s=self._p1(s), p_ss=self._p2(s), R=rot, w=w,
                           w_s=w_s)

    def piece(self, j: int) -> Callable[[np.ndarray], PoseSamples]:
        """The pose along the j-th polynomial piece (s in [j, j + 1]) continued as that same
        polynomial beyond its ends: for interpolating a function of it there without the jump
        of higher derivatives at the knots (s not range-checked)."""
        if not 0 <= j < self.s_end:
            raise PathError(f"piece {j} outside the path's {int(self.s_end)} pieces")

        def local(spline: BSpline) -> BSpline:
            i, k = j + self.degree, self.degree  # the knot interval [t_i, t_i+1] = [j, j + 1]
            return BSpline.construct_fast(spline.t[i - k:i + k + 2], spline.c[i - k:i + 1], k,
                                          extrapolate=True)

        p, r = local(self._p), local(self._r)
        p1, p2, r1, r2 = p.derivative(1), p.derivative(2), r.derivative(1), r.derivative(2)

        def pose(s: np.ndarray) -> PoseSamples:
            s = np.atleast_1d(np.asarray(s, dtype=float))
            rot, w, w_s = so3.angular_rates(r(s), r1(s), r2(s))
            return PoseSamples(s=s, p=p(s), p_s=p1(s), p_ss=p2(s), R=rot, w=w, w_s=w_s)

        return pose

    def rotation_vectors(self, s: np.ndarray) -> np.ndarray:
        """r(s) (n, 3) [rad]: the spline of rotation vectors itself."""
        return self._r(self.check_s(s))

    def __repr__(self) -> str:
        return (f"ObjectPath(name={self.name!r}, degree={self.degree}, "
                f"n_ctrl={len(self.positions)}, s=[{self.s_start:g}, {self.s_end:g}])")

"""What every path shares: a parameter s in [s_start, s_end] with its checks and grids, and the
clamped uniform B-spline (interior knots at the integers) of planar, joint and object paths.
"""

from __future__ import annotations

import abc
import math

import numpy as np
from scipy.interpolate import BSpline

from torus_bench.errors import PathError

# Reference grid for the whole-path checks: at least this many samples, more for long paths.
CHECK_SAMPLES_MIN = 2001
CHECK_SAMPLES_PER_UNIT_S = 400

MIN_DEGREE, MAX_DEGREE = 2, 5


def check_moves(rates: np.ndarray) -> None:
    """PathError when a path does not move: its derivative is zero at every sample (all its
    control points the same). Nothing bounds s' then but the planners' numerical cap on s'^2,
    whose 0.00104 s per unit of s `plan` reported as a time-optimal duration."""
    if not np.any(rates):
        raise PathError("the path does not move (every control point is the same pose): there "
                        "is no motion to plan")


class ParametrisedPath(abc.ABC):
    """A path over s in [s_start, s_end]: the checks of s and the grids every path kind uses."""

    name: str
    description: str = ""
    s_start: float
    s_end: float

    def check_s(self, s: np.ndarray) -> np.ndarray:
        """s as a 1-D float array clipped into range; PathError for NaN or s outside it."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise PathError(f"s must be a 1-D array, got shape {s.shape}")
        if not np.isfinite(s).all():
            raise PathError("s must be finite", s=float(s[~np.isfinite(s)][0]))
        tol = 1e-12 * max(1.0, abs(self.s_end - self.s_start))
        outside = (s < self.s_start - tol) | (s > self.s_end + tol)
        if outside.any():
            raise PathError(
                f"s outside the path's range [{self.s_start:g}, {self.s_end:g}]",
                s=float(s[np.argmax(outside)]),
            )
        return np.clip(s, self.s_start, self.s_end)

    def grid(self, n: int) -> np.ndarray:
        """n evenly spaced values of s from s_start to s_end."""
        return np.linspace(self.s_start, self.s_end, n)

    def breakpoints(self) -> np.ndarray:
        """The interior knots of the path's clamped uniform B-spline (the integers strictly
        inside (s_start, s_end)): where its highest derivative jumps, so a bound's row along
        the path is only piecewise smooth there."""
        return np.arange(math.floor(self.s_start) + 1.0, math.ceil(self.s_end), dtype=float)

    def check_grid(self) -> np.ndarray:
        """The dense grid the whole-path checks run on."""
        span = self.s_end - self.s_start
        n = max(CHECK_SAMPLES_MIN, int(math.ceil(span * CHECK_SAMPLES_PER_UNIT_S)) + 1)
        return self.grid(n)


def check_degree(degree: object) -> int:
    """The degree of a path's B-spline: an integer from MIN_DEGREE to MAX_DEGREE."""
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer):
        raise PathError(f"degree must be an integer, got {degree!r}")
    if not MIN_DEGREE <= degree <= MAX_DEGREE:
        raise PathError(
            f"degree must be from {MIN_DEGREE} to {MAX_DEGREE} (the planners need a "
            f"continuous first derivative), got {degree}"
        )
    return int(degree)


def clamped_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Knots of a clamped uniform B-spline: interior knots at the integers, s in
    [0, n_ctrl - degree]."""
    n_seg = n_ctrl - degree
    return np.concatenate([
        np.zeros(degree), np.arange(n_seg + 1, dtype=float), np.full(degree, float(n_seg))
    ])


def clamped_spline(control_points: np.ndarray, degree: int) -> BSpline:
    """The clamped uniform B-spline through `control_points` (n, d) (no extrapolation)."""
    return BSpline(clamped_knots(len(control_points), degree), control_points, degree,
                   extrapolate=False)

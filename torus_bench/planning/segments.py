"""Per-segment LP rows shared by the planners (toppra's "interpolation" discretisation).

On segment i, s in [s_i, s_i+1], u is constant and x = s'^2 grows linearly: x_i+1 = x_i + 2 d_i u.
The bounds are imposed at both ends with the segment's own u, so the torque the plan commands
is within its limits at every grid point from both sides; between them it deviates by
O(d^2) (measured on a 10x finer grid by the trajectory check). Variables of a segment LP:
z = (u, x, y_a, y_b): y_a the free internal-force coordinates at s_i, y_b at s_i+1.
Rows are scaled by the bound, so every row reads  -1 <= row <= 1.

The segment rows C, l, u are made when first read: the compiled planners (`ra`, `ni` on their
kernels, copp, toppra) plan on the (u, x) polygons of the point rows and read only `delta`, and
building C for N = 1000 on one Panda (1000 x 42 x 2) was 5% of a plan's time (issue 23).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from torus_bench.planning.problem import PathDynamics


@dataclass(frozen=True)
class SegmentRows:
    """Point rows Cp (n, r, 2+k), lp, up (n, r) at the n samples, the segment lengths delta
    (N,) = (n - 1,); the N segments' rows C (N, 2r, 2+2k), l, u (N, 2r) from them, made when
    first read (kept: do not write into them)."""

    delta: np.ndarray  # (N,) segment lengths in s
    Cp: np.ndarray
    lp: np.ndarray
    up: np.ndarray
    k: int

    @property
    def n_segments(self) -> int:
        return int(self.delta.size)

    @cached_property
    def C(self) -> np.ndarray:
        """(N, 2r, 2+2k): the rows at s_i in (u, x, y_a), those at s_i+1 in (u, x_i, y_b)."""
        Pn, k, delta = self.Cp, self.k, self.delta
        r = Pn.shape[1]
        C = np.zeros((delta.size, 2 * r, 2 + 2 * k))
        a, b = Pn[:-1], Pn[1:]
        C[:, :r, 0] = a[:, :, 0]
        C[:, :r, 1] = a[:, :, 1]
        C[:, :r, 2:2 + k] = a[:, :, 2:]
        C[:, r:, 0] = b[:, :, 0] + 2.0 * delta[:, None] * b[:, :, 1]
        C[:, r:, 1] = b[:, :, 1]
        C[:, r:, 2 + k:] = b[:, :, 2:]
        return C

    @cached_property
    def l(self) -> np.ndarray:  # noqa: E743 - l, u as in the LP literature (E741)
        """(N, 2r): the lower bounds of C's rows, lp at both ends (-1 - the scaled offsets)."""
        return np.concatenate([self.lp[:-1], self.lp[1:]], axis=1)

    @cached_property
    def u(self) -> np.ndarray:
        """(N, 2r): the upper bounds of C's rows, up at both ends (1 - the scaled offsets)."""
        return np.concatenate([self.up[:-1], self.up[1:]], axis=1)


def segment_rows(pd: PathDynamics) -> SegmentRows:
    """The scaled point rows of `pd` and its segments (the segments' C, l, u on first read)."""
    n, r, c = pd.P.shape
    Pn = (pd.P.reshape(n, r * c) / np.repeat(pd.hi, c)).reshape(n, r, c)  # P / hi, along rows
    p0n = pd.p0 / pd.hi
    return SegmentRows(delta=np.diff(pd.s), Cp=Pn, lp=-1.0 - p0n, up=1.0 - p0n, k=pd.k)

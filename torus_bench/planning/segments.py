"""Per-segment LP rows shared by the planners (toppra's "interpolation" discretisation).

On segment i, s in [s_i, s_i+1], u is constant and x = s'^2 grows linearly: x_i+1 = x_i + 2 d_i u.
The bounds are imposed at both ends with the segment's own u, so the torque the plan commands
is within its limits at every grid point from both sides; between them it deviates by
O(d^2) (measured on a 10x finer grid by the trajectory check). Variables of a segment LP:
z = (u, x, y_a, y_b): y_a the free internal-force coordinates at s_i, y_b at s_i+1.
Rows are scaled by the bound, so every row reads  -1 <= row <= 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.planning.problem import PathDynamics


@dataclass(frozen=True)
class SegmentRows:
    """C (N, 2r, 2+2k), l, u (N, 2r) for the N segments; point rows Cp (n, r, 2+k), lp, up."""

    delta: np.ndarray  # (N,) segment lengths in s
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    Cp: np.ndarray
    lp: np.ndarray
    up: np.ndarray
    k: int

    @property
    def n_segments(self) -> int:
        return int(self.delta.size)


def segment_rows(pd: PathDynamics) -> SegmentRows:
    Pn = pd.P / pd.hi[None, :, None]
    p0n = pd.p0 / pd.hi[None, :]
    k = pd.k
    delta = np.diff(pd.s)
    n_seg = delta.size
    r = pd.n_rows
    C = np.zeros((n_seg, 2 * r, 2 + 2 * k))
    a, b = Pn[:-1], Pn[1:]
    C[:, :r, 0] = a[:, :, 0]
    C[:, :r, 1] = a[:, :, 1]
    C[:, :r, 2:2 + k] = a[:, :, 2:]
    C[:, r:, 0] = b[:, :, 0] + 2.0 * delta[:, None] * b[:, :, 1]
    C[:, r:, 1] = b[:, :, 1]
    C[:, r:, 2 + k:] = b[:, :, 2:]
    off = np.concatenate([p0n[:-1], p0n[1:]], axis=1)
    return SegmentRows(delta=delta, C=C, l=-1.0 - off, u=1.0 - off, Cp=Pn, lp=-1.0 - p0n,
                       up=1.0 - p0n, k=k)

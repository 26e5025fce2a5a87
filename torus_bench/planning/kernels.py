"""Compiled (numba) kernels for the sequential passes of the planners `ra` and `ni`.

Everything here works on plain float64 arrays: the feasible polygon of (u, x) = (s'', s'^2) at
each grid point, F[j] [u, x]^T <= g[j] (rows 0..count[j]-1; torus_bench.planning.projection.polygons),
and the segment lengths d. The feasible (u, x_i) set of segment i is exactly

    S_i = {(u, x): (u, x) in Poly_i,  (u, x + 2 d_i u) in Poly_i+1,  0 <= x <= x_cap}

(the free internal forces at both ends are independent, so they project out per end). Every
segment LP of the planners is then a 2-variable LP: S_i is built by clipping a box with the
half-planes (Sutherland-Hodgman), and an objective is read off its vertices; an LP with x
fixed is an interval of u. `prepare` clips each polygon once up front (from |u| <= BOX): its
bounding box starts every S_i close around its u-range, and rows that cannot bind are dropped.

Tolerances. Every row is relaxed by RELAX = 1e-9 (rows are in units of their bounds, O(1);
targets on x relative to 1 + |x|): the accuracy to which the ProxSuite engine
(torus_bench.planning.lp.LPSolver, eps_abs = 1e-9) meets its rows. Without it, a payload exactly at a
threshold (a pose held at exactly its limit) leaves a polygon that is a single point, and the
exact answer (only rest is controllable there: the motion halts) differs from the ProxSuite
engine's, which passes such a pose. The test that rest is feasible, which snaps a lower end
that is round-off around 0 to 0, uses the engine's feasibility tolerance FEAS = 1e-7 as its
rest LP does.

Compile time (the first run after an install pays it; planning/warmup.py). These habits keep
it down without changing a result: an int that a loop carries into a kernel call starts as
int(np.int64(0)), not 0, and no literal (True, 0) is passed to a compiled callee (numba compiles
the callee once more for each literal); arrays are copied element by element, not by slice
assignment (that compiles numba's shape-mismatch message, string formatting included: ~2 s of
CPU for the first); arrays are made by np.empty only, one form per dtype (np.empty(shape),
np.empty(shape, np.int64), np.empty(shape, np.bool_): a positional dtype), and filled by loops
where their start value matters: np.zeros / np.ones / np.full / *_like, or a dtype= keyword,
each compile numba's allocation again per shape type and per caller kind (~50 ms each, ~40 of
them in the planar pair's groups); helpers only kernels call are `inner` (torus_bench/jit.py:
no CPython wrapper). Measured: docs/benchmarks.md, "Compile cost".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from torus_bench.jit import inner, kernel
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.projection import polygons

BOX = 1e8  # half-width of the starting box in u (toppra's seidel bounds u there too)
CLIP_TOL = 1e-12  # a vertex within this (relative) of a line counts as inside
FEAS = 1e-7  # the ProxSuite engine's feasibility tolerance (LPSolver.feas_tol), row units
RELAX = 1e-9  # every row relaxed by this (row units; x targets by RELAX (1 + |x|))
CONST = 1e-14  # a row with |coefficient of u| below this is a constant in 1-D problems
# A row whose line stays this far (relative) outside its polygon at every vertex is left out:
# far above RELAX and FEAS, so that no relaxation the kernels use can make it bind.
PRUNE_TOL = 1e-6

# Verdict codes of the passes (0: success); the planner turns them into InfeasibleError.
OK = 0
RA_NO_STATE = 1  # no state at s_i can reach the goal
RA_NO_START = 2  # rest at s_start is not controllable
RA_HALT = 3  # only rest is controllable at an interior point
RA_LOST = 4  # the forward pass lost the controllable set
NI_NO_JOIN = 1  # the max-acceleration curve cannot join the min-acceleration curve to the goal
NI_STUCK = 2  # the max-acceleration curve is stuck
NI_NO_SWITCH = 3  # no switching point found
SW_JOIN, SW_TANGENT, SW_LADDER = 0, 1, 2  # kinds of switching points


@dataclass(frozen=True)
class KernelPolygons:
    """The (u, x) polygons as the kernels take them (contiguous float64 F, g, int64 count), rows
    that stay PRUNE_TOL away from the polygon dropped, and each polygon's bounding box
    box[j] = (u_lo, u_hi, x_hi) with every row relaxed by RELAX (x_hi = -1: empty; x_hi is the
    maximum velocity curve)."""

    s: np.ndarray
    F: np.ndarray
    g: np.ndarray
    count: np.ndarray
    box: np.ndarray
    scale: float = 1.0  # the kernels' x and u are s'^2 / scale and s'' / scale (x_scale)

    @property
    def mvc(self) -> np.ndarray:
        """The maximum velocity curve [s'^2] (-1 where a polygon is empty)."""
        mvc = self.box[:, 2].copy()
        mvc[mvc > 0.0] *= self.scale
        return mvc

    def segments(self, d: np.ndarray) -> Segments:
        """The kernels' view of these polygons joined by segments of lengths `d` (n - 1,)."""
        return Segments(self.F, self.g, self.count, self.box, np.ascontiguousarray(d, dtype=np.float64))


class Segments(NamedTuple):
    """What defines every segment's set S_i, as one value the kernels take (a tuple of arrays:
    numba passes it as it passed the arrays one by one, and unpacks it for free)."""

    F: np.ndarray  # (n, r, 2): polygon j is F[j, k] [u, x] <= g[j, k], k < cnt[j]
    g: np.ndarray  # (n, r)
    cnt: np.ndarray  # (n,) int64: rows of each polygon
    box: np.ndarray  # (n, 3): each polygon's (u_lo, u_hi, x_hi), see KernelPolygons
    d: np.ndarray  # (n - 1,): segment lengths [m]


def kernel_polygons(pd: PathDynamics, x_cap: float) -> KernelPolygons:
    """The polygons of `pd` (projection.polygons) prepared for the kernels, in the units of
    x_scale (x_cap: the cap in those units)."""
    poly = polygons(pd)
    F = np.ascontiguousarray(poly.F, dtype=np.float64)
    g = np.ascontiguousarray(poly.g, dtype=np.float64)
    count = np.ascontiguousarray(poly.count, dtype=np.int64)
    scale = x_scale(F, g)
    if scale != 1.0:
        F = F * scale  # [u, x] = scale [u~, x~]: the rows in the scaled units, g unchanged
    F, g, count, box = prepare(F, g, count, x_cap)
    return KernelPolygons(poly.s, F, g, count, box, scale)


SCALE_BELOW = 1e-3  # [s'^2 in s units] a path slower than this everywhere is planned scaled


def x_scale(F: np.ndarray, g: np.ndarray) -> float:
    """1, or a power of two near the path's s'^2 when that is below SCALE_BELOW (the median
    over the grid of each polygon's tightest speed-only row, x <= g / a1). The clipping's
    vertices carry an absolute round-off of ~eps times the box (x up to x_cap), and the
    targets' tolerance is RELAX (1 + |x|): both fine at s'^2 ~ 1, not at ~1e-7 (a UR10 at
    1e-3 rad/s: prepare dropped the speed rows as far from a polygon they bound, and ra, ni
    planned 900x the speed limit), so such a path is planned in x / scale (and u / scale),
    where it is ~1. A power of two keeps every scaled number exact; faster paths keep 1, so
    their answers are unchanged bit for bit."""
    a1 = F[..., 1]
    pure = (a1 > 0.0) & (F[..., 0] == 0.0)  # the padding past `count` is 0 <= 1: never pure
    bound = np.divide(g, a1, out=np.full(g.shape, np.inf), where=pure).min(axis=1)
    bound = bound[(bound > 0.0) & (bound < np.inf)]
    if bound.size == 0:
        return 1.0
    typical = float(np.median(bound))
    return 1.0 if typical >= SCALE_BELOW else float(2.0 ** np.floor(np.log2(typical)))


def count_lps(solver: LPSolver, n: int) -> None:
    """Count the segment LPs a kernel solved in the solver's statistics (key "kernel")."""
    solver.stats.extra["kernel"] = solver.stats.extra.get("kernel", 0) + int(n)


# --- 2-variable LPs: polygon clipping -------------------------------------------------------

@inner
def _push(W: np.ndarray, m: int, u: float, x: float) -> int:
    if m > 0 and W[m - 1, 0] == u and W[m - 1, 1] == x:
        return m
    if m >= W.shape[0]:
        return m
    W[m, 0] = u
    W[m, 1] = x
    return m + 1


@inner
def clip(V: np.ndarray, n: int, W: np.ndarray, a0: float, a1: float, b: float) -> int:
    """W[:m] = the convex polygon V[:n] cut by a0 u + a1 x <= b; returns m (0: empty)."""
    if n == 0:
        return 0
    if a0 == 0.0 and a1 == 0.0:  # a constant row: all or nothing
        if b >= 0.0:
            for k in range(n):
                W[k, 0] = V[k, 0]
                W[k, 1] = V[k, 1]
            return n
        return 0
    m = int(np.int64(0))  # not a literal 0: module docstring, compile time
    u1, x1 = V[0, 0], V[0, 1]
    s1 = b - a0 * u1 - a1 * x1
    in1 = s1 >= -CLIP_TOL * (abs(b) + abs(a0 * u1) + abs(a1 * x1))
    for k in range(n):
        u0, x0, s0, in0 = u1, x1, s1, in1
        k2 = k + 1 if k + 1 < n else 0
        u1, x1 = V[k2, 0], V[k2, 1]
        s1 = b - a0 * u1 - a1 * x1
        in1 = s1 >= -CLIP_TOL * (abs(b) + abs(a0 * u1) + abs(a1 * x1))
        if in0:
            m = _push(W, m, u0, x0)
        if in0 != in1:
            den = s0 - s1
            t = s0 / den if den != 0.0 else 0.0
            t = min(max(t, 0.0), 1.0)
            m = _push(W, m, u0 + t * (u1 - u0), x0 + t * (x1 - x0))
    if m > 1 and W[m - 1, 0] == W[0, 0] and W[m - 1, 1] == W[0, 1]:
        m -= 1
    return m


@inner
def _clip_into(V: np.ndarray, n: int, W: np.ndarray, a0: float, a1: float, b: float) -> int:
    """V[:n] cut in place (W is scratch)."""
    m = clip(V, n, W, a0, a1, b)
    for k in range(m):
        V[k, 0] = W[k, 0]
        V[k, 1] = W[k, 1]
    return m


@inner
def _box(V: np.ndarray, x_cap: float, u_lo: float, u_hi: float) -> int:
    V[0, 0], V[0, 1] = u_lo, 0.0
    V[1, 0], V[1, 1] = u_hi, 0.0
    V[2, 0], V[2, 1] = u_hi, x_cap
    V[3, 0], V[3, 1] = u_lo, x_cap
    return int(np.int64(4))  # not a literal 4: module docstring, compile time


@inner
def _tight_box(V: np.ndarray, n: int, x_cap: float) -> int:
    """Restart from a box just around the u-range of V[:n]: a vertex cut from an edge of length
    L carries an error ~eps L, and the first pass (edges 2 BOX long) leaves ~1e-8 in row units."""
    u_lo, u_hi = np.inf, -np.inf
    for k in range(n):
        u_lo = min(u_lo, V[k, 0])
        u_hi = max(u_hi, V[k, 0])
    pad = 0.1 * (u_hi - u_lo) + 1.0
    return _box(V, x_cap, max(u_lo - pad, -BOX), min(u_hi + pad, BOX))


@kernel
def polygon_lp(A: np.ndarray, b: np.ndarray, x_cap: float, V: np.ndarray, W: np.ndarray) -> int:
    """V[:n] = {(u, x): A [u, x] <= b, |u| <= BOX, 0 <= x <= x_cap}; returns n (0: empty)."""
    n = _box(V, x_cap, -BOX, BOX)
    for rep in range(2):
        for j in range(A.shape[0]):
            n = _clip_into(V, n, W, A[j, 0], A[j, 1], b[j])
            if n == 0:
                return 0
        if rep == 0:
            n = _tight_box(V, n, x_cap)
    return n


@kernel
def max_dot(V: np.ndarray, n: int, cu: float, cx: float) -> tuple[float, float, float]:
    """max of cu u + cx x over the vertices V[:n]: (value, u, x); -inf when n = 0."""
    best, bu, bx = -np.inf, np.nan, np.nan
    for k in range(n):
        val = cu * V[k, 0] + cx * V[k, 1]
        if val > best:
            best, bu, bx = val, V[k, 0], V[k, 1]
    return best, bu, bx


@inner
def _target_polygon(seg: Segments, i: int, t_lo: float, t_hi: float, x_cap: float, V: np.ndarray,
                    W: np.ndarray) -> int:
    """V[:n] = S_i with t_lo <= x + 2 d_i u <= t_hi, rows relaxed by RELAX (t_lo = -inf,
    t_hi = inf: no target). S_i is clipped from a box just around the u-ranges of both polygons
    (S_i lies in both; see _tight_box for why not from the big box). One function, not S_i's
    and the target's: `seg` is unpacked once per call (each unpacking costs reference counts)."""
    F, g, cnt, box, d = seg
    if box[i, 2] < 0.0 or box[i + 1, 2] < 0.0:
        return 0
    u_lo = max(box[i, 0], box[i + 1, 0])
    u_hi = min(box[i, 1], box[i + 1, 1])
    if u_lo > u_hi:  # disjoint: the rows below decide (within their relaxation)
        u_lo, u_hi = u_hi, u_lo
    pad = 0.1 * (u_hi - u_lo) + 1.0
    n = _box(V, x_cap, max(u_lo - pad, -BOX), min(u_hi + pad, BOX))
    two_d = 2.0 * d[i]
    for j in range(cnt[i]):
        n = _clip_into(V, n, W, F[i, j, 0], F[i, j, 1], g[i, j] + RELAX)
        if n == 0:
            return 0
    for j in range(cnt[i + 1]):
        a0, a1 = F[i + 1, j, 0], F[i + 1, j, 1]
        n = _clip_into(V, n, W, a0 + two_d * a1, a1, g[i + 1, j] + RELAX)
        if n == 0:
            return 0
    if t_hi < np.inf:
        n = _clip_into(V, n, W, 2.0 * d[i], 1.0, t_hi + RELAX * (1.0 + abs(t_hi)))
    if n > 0 and t_lo > -np.inf:
        n = _clip_into(V, n, W, -2.0 * d[i], -1.0, -t_lo + RELAX * (1.0 + abs(t_lo)))
    return n


@inner
def _scratch(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cap = 2 * (2 * F.shape[1] + 8) + 8
    return np.empty((cap, 2)), np.empty((cap, 2))


# --- 1-D problems: x fixed, an interval of u --------------------------------------------------

@inner
def _u_interval(seg: Segments, i: int, x: float, t_lo: float, t_hi: float, tol: float,
                x_tol: float = -1.0) -> tuple[float, float]:
    """Bounds [lo, hi] on u with (u, x) in S_i and t_lo <= x + 2 d u <= t_hi, every row relaxed
    by tol, the target by tol (1 + |t|) (lo > hi: empty; a failing constant row: (inf, -inf)).
    `x_tol` (>= 0; default tol): the relaxation of the rows at s_i that do not depend on u (a
    speed limit): the forward pass's x_i came from the step before, which may have put it on
    such a row relaxed by tol, in a different sum (x + 2 d u), so tol again would decide on
    round-off (a UR10 at 1e-3 rad/s: 2e-16 over, the pass lost its set)."""
    F, g, cnt, _, d = seg
    if x_tol < 0.0:
        x_tol = tol
    lo, hi = -np.inf, np.inf
    two_d = 2.0 * d[i]
    for side in range(2):
        j_pt = i + side
        for j in range(cnt[j_pt]):
            a1 = F[j_pt, j, 1]
            a0 = F[j_pt, j, 0] + (two_d * a1 if side == 1 else 0.0)
            r = g[j_pt, j] + tol - a1 * x
            if abs(a0) <= CONST:
                if r < (tol - x_tol if side == 0 else 0.0):
                    return np.inf, -np.inf
            elif a0 > 0.0:
                hi = min(hi, r / a0)
            else:
                lo = max(lo, r / a0)
    if t_hi < np.inf:
        hi = min(hi, (t_hi + tol * (1.0 + abs(t_hi)) - x) / two_d)
    if t_lo > -np.inf:
        lo = max(lo, (t_lo - tol * (1.0 + abs(t_lo)) - x) / two_d)
    return lo, hi


@inner
def _segment_ok(seg: Segments, i: int, x_i: float, x_next: float, tol: float) -> bool:
    """Can segment i go from x_i to x_next (u fixed by both) within the rows (+ tol)?"""
    F, g, cnt, _, d = seg
    u = (x_next - x_i) / (2.0 * d[i])
    for j in range(cnt[i]):
        if F[i, j, 0] * u + F[i, j, 1] * x_i > g[i, j] + tol:
            return False
    for j in range(cnt[i + 1]):
        if F[i + 1, j, 0] * u + F[i + 1, j, 1] * x_next > g[i + 1, j] + tol:
            return False
    return True


# --- maximum velocity curve -------------------------------------------------------------------

@kernel
def prepare(F: np.ndarray, g: np.ndarray, cnt: np.ndarray, x_cap: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each polygon (rows relaxed by RELAX, 0 <= x <= x_cap) clipped once: its bounding box
    (u_lo, u_hi, x_hi; x_hi = -1 where empty: the maximum velocity curve, to ~1e-8 relative)
    and its rows without those that stay PRUNE_TOL outside it (an empty polygon keeps all).
    Returns (F, g, count, box)."""
    n, r, _ = F.shape
    V, W = _scratch(F)
    box = np.empty((n, 3))
    F2 = np.empty((n, r, 2))  # np.empty and loops, not np.zeros / np.ones: module docstring
    g2 = np.empty((n, r))
    cnt2 = np.empty(n, np.int64)  # every polygon sets its count
    for j in range(n):
        for k in range(r):  # the rows past the count: 0 <= 1
            F2[j, k, 0], F2[j, k, 1], g2[j, k] = 0.0, 0.0, 1.0
        # one pass from the big box: its vertices carry ~1e-8 of round-off (see _tight_box),
        # far inside the box's padding and PRUNE_TOL; emptiness is decided in this pass anyway
        m = _box(V, x_cap, -BOX, BOX)
        for k in range(cnt[j]):
            m = _clip_into(V, m, W, F[j, k, 0], F[j, k, 1], g[j, k] + RELAX)
            if m == 0:
                break
        if m == 0:
            box[j, 0], box[j, 1], box[j, 2] = 0.0, 0.0, -1.0
            for k in range(cnt[j]):  # a loop, not a slice: module docstring, compile time
                F2[j, k, 0], F2[j, k, 1], g2[j, k] = F[j, k, 0], F[j, k, 1], g[j, k]
            cnt2[j] = cnt[j]
            continue
        u_lo, u_hi, x_hi = np.inf, -np.inf, 0.0
        for v in range(m):
            u_lo = min(u_lo, V[v, 0])
            u_hi = max(u_hi, V[v, 0])
            x_hi = max(x_hi, V[v, 1])
        box[j, 0], box[j, 1], box[j, 2] = u_lo, u_hi, x_hi
        c = 0
        for k in range(cnt[j]):
            a0, a1, b = F[j, k, 0], F[j, k, 1], g[j, k] + RELAX
            worst, scale = -np.inf, 1.0 + abs(b)
            for v in range(m):
                worst = max(worst, a0 * V[v, 0] + a1 * V[v, 1] - b)
                scale = max(scale, 1.0 + abs(b) + abs(a0 * V[v, 0]) + abs(a1 * V[v, 1]))
            if worst >= -PRUNE_TOL * scale:
                F2[j, c, 0], F2[j, c, 1], g2[j, c] = a0, a1, g[j, k]
                c += 1
        cnt2[j] = c
    return F2, g2, cnt2, box


# --- ra: reachability analysis ----------------------------------------------------------------

@kernel
def ra_backward(seg: Segments, x_cap: float, shrink: float, near_zero: float, x_start: float = 0.0,
                x_end: float = 0.0) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Controllable sets K_i = [lo_i, hi_i] of the goal x = x_end: (lo, hi, code, index),
    mirroring ReachabilityPlanner.controllable_sets (SHRINK margins, rest snapped to 0 when the
    lower end is round-off around a feasible rest, 'halt' detection, x_start in K_0)."""
    n_seg = seg.d.size
    lo = np.empty(n_seg + 1)
    hi = np.empty(n_seg + 1)
    for i in range(n_seg + 1):
        lo[i], hi[i] = 0.0, 0.0
    lo[n_seg] = x_end
    hi[n_seg] = x_end
    V, W = _scratch(seg.F)
    for i in range(n_seg - 1, -1, -1):
        n = _target_polygon(seg, i, lo[i + 1], hi[i + 1], x_cap, V, W)
        if n == 0:
            return lo, hi, RA_NO_STATE, i
        x_hi = max(max_dot(V, n, 0.0, 1.0)[0], 0.0)
        x_lo = min(max(-max_dot(V, n, 0.0, -1.0)[0], 0.0), x_hi)
        if 0.0 < x_lo <= near_zero * (1.0 + x_hi):
            rl, rh = _u_interval(seg, i, 0.0, lo[i + 1], hi[i + 1], FEAS)
            if rl <= rh:
                x_lo = 0.0  # round-off around a true zero: rest is in K_i
        hi[i] = max(x_lo, x_hi * (1.0 - shrink))
        lo[i] = min(hi[i], x_lo * (1.0 + shrink))
    if not lo[0] * (1.0 - 2.0 * shrink) <= x_start <= hi[0] * (1.0 + 2.0 * shrink):
        return lo, hi, RA_NO_START, 0
    for i in range(1, n_seg):
        if hi[i] <= 0.0:
            return lo, hi, RA_HALT, i
    return lo, hi, OK, -1


@kernel
def ra_forward(seg: Segments, lo: np.ndarray, hi: np.ndarray, x_start: float = 0.0, x_end: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Greedy forward pass from x_start: the largest u that keeps x_i+1 in K_i+1:
    (x, u, code, index)."""
    d = seg.d
    n_seg = d.size
    x = np.empty(n_seg + 1)
    u = np.empty(n_seg)
    for i in range(n_seg):
        x[i], u[i] = 0.0, 0.0
    x[n_seg] = 0.0
    x[0] = min(max(x_start, lo[0]), hi[0])
    for i in range(n_seg):
        u_lo, ui = _u_interval(seg, i, x[i], lo[i + 1], hi[i + 1], RELAX, 2.0 * RELAX)  # largest u
        if not u_lo <= ui:
            return x, u, RA_LOST, i
        x[i + 1] = min(max(x[i] + 2.0 * d[i] * ui, lo[i + 1]), hi[i + 1])
        u[i] = (x[i + 1] - x[i]) / (2.0 * d[i])
    x[-1] = x_end
    u[-1] = (x[-1] - x[-2]) / (2.0 * d[-1])
    return x, u, OK, -1


# --- ni: numerical integration with switching points ------------------------------------------

@inner
def _back_step(seg: Segments, i: int, x_next: float, x_cap: float, V: np.ndarray, W: np.ndarray
               ) -> float:
    """The largest x_i from which x_i+1 = x_next is reached on segment i (nan: none)."""
    n = _target_polygon(seg, i, x_next, x_next, x_cap, V, W)
    if n == 0:
        return np.nan
    return max(max_dot(V, n, 0.0, 1.0)[0], 0.0)


@inner
def _extreme(seg: Segments, i: int, cu: float, cx: float, x_cap: float, V: np.ndarray, W: np.ndarray
             ) -> tuple[float, float, float]:
    """max cu u + cx x over S_i: (value, u, x); -inf when empty."""
    n = _target_polygon(seg, i, -np.inf, np.inf, x_cap, V, W)
    return max_dot(V, n, cu, cx)


@inner
def ni_candidates(seg: Segments, x_cap: float, rel: float) -> tuple[np.ndarray, np.ndarray]:
    """Switching-point candidates (cand, dead), as IntegrationPlanner._candidates."""
    d = seg.d
    n_seg = d.size
    V, W = _scratch(seg.F)
    top = np.empty(n_seg)
    reach = np.empty(n_seg)
    for j in range(n_seg):
        val, _, xt = _extreme(seg, j, 0.0, 1.0, x_cap, V, W)
        top[j] = xt if val > -np.inf else -np.inf
        val, ur, xr = _extreme(seg, j, 2.0 * d[j], 1.0, x_cap, V, W)
        reach[j] = xr + 2.0 * d[j] * ur if val > -np.inf else -np.inf
    cand = top.copy()
    for j in range(1, n_seg):
        cand[j] = min(top[j], reach[j - 1])
    dead = np.empty(n_seg, np.bool_)
    for j in range(n_seg):
        dead[j] = False
    for j in range(n_seg):
        if np.isfinite(cand[j]):
            cand[j] = cand[j] * (1.0 - rel)
        else:
            cand[j] = -np.inf
            dead[j] = True
            continue
        xs = max(cand[j], 0.0)
        umin, u_hi = _u_interval(seg, j, xs, -np.inf, np.inf, RELAX)  # the smallest u
        next_min = xs + 2.0 * d[j] * umin if umin <= u_hi else np.inf
        top_next = top[j + 1] if j + 1 < n_seg else np.inf
        if next_min > top_next * (1.0 + rel) + 1e-12:
            dead[j] = True
    return cand, dead


@kernel
def ni_plan(seg: Segments, x_cap: float, rel: float, meet: float, ok_tol: float
            ) -> tuple[np.ndarray, np.ndarray, int, int, np.ndarray, np.ndarray, np.ndarray, int, int]:
    """IntegrationPlanner.plan's passes: (x, back, code, index, sw_index, sw_kind, sw_x, n_sw,
    n_lp), n_lp the number of segment LPs (2-D and 1-D) solved.

    ok_tol: tolerance of the check that a segment can join two given states (1e-9 for an arm,
    whose rows the ProxSuite engine tests directly; FEAS for the pair, an LP there)."""
    d = seg.d
    n_seg = d.size
    V, W = _scratch(seg.F)
    back = np.empty(n_seg + 1)
    for i in range(n_seg):
        back[i] = np.inf
    back[-1] = 0.0
    n_lp = 0
    for i in range(n_seg - 1, -1, -1):
        n_lp += 1
        xi = _back_step(seg, i, back[i + 1], x_cap, V, W)
        if np.isnan(xi):
            break
        back[i] = xi
    x = np.empty(n_seg + 1)
    sw_i = np.empty(n_seg + 1, np.int64)
    sw_k = np.empty(n_seg + 1, np.int64)
    sw_x = np.empty(n_seg + 1)
    for idx in range(n_seg + 1):
        x[idx], sw_i[idx], sw_k[idx], sw_x[idx] = 0.0, 0, 0, 0.0
    n_sw = 0
    curve = np.empty(n_seg + 1)
    have_cand = False
    cands = np.empty(0)
    dead = np.empty(0, np.bool_)
    i = int(np.int64(0))  # not a literal 0: module docstring, compile time
    while i < n_seg:
        n_lp += 1
        u_lo, u = _u_interval(seg, i, x[i], -np.inf, np.inf, RELAX)  # the largest u
        if u_lo <= u:
            x_next = max(x[i] + 2.0 * d[i] * u, 0.0)
            if x_next >= back[i + 1]:  # met the curve from the goal: switch to it
                if not _segment_ok(seg, i, x[i], back[i + 1], ok_tol):
                    return x, back, NI_NO_JOIN, i, sw_i, sw_k, sw_x, n_sw, n_lp
                for idx in range(i + 1, n_seg + 1):  # a loop, not a slice: module docstring, compile time
                    x[idx] = back[idx]
                sw_i[n_sw], sw_k[n_sw], sw_x[n_sw] = i, SW_JOIN, np.nan
                n_sw += 1
                break
            x[i + 1] = x_next
            i += 1
            continue
        low, _, _ = _extreme(seg, i, 0.0, -1.0, x_cap, V, W)
        lowest = -low
        if low == -np.inf or x[i] < lowest * (1.0 - rel):
            return x, back, NI_STUCK, i, sw_i, sw_k, sw_x, n_sw, n_lp
        # ladder search for the switching point
        if not have_cand:
            cands, dead = ni_candidates(seg, x_cap, rel)
            have_cand = True
            n_lp += 3 * n_seg
        found = -1
        k_end = 0
        for j in range(i, n_seg):
            if dead[j]:
                continue
            curve[j] = cands[j]
            ok_j = False
            k = j - 1
            while k >= 0:
                n_lp += 1
                xk = _back_step(seg, k, curve[k + 1], x_cap, V, W)
                if np.isnan(xk):
                    break
                if k < i and xk >= x[k] * (1.0 - meet) and _segment_ok(seg, k, x[k], curve[k + 1],
                                                                      ok_tol):
                    ok_j = True
                    break
                curve[k] = xk
                k -= 1
            if ok_j:
                found = j
                k_end = k + 1
                break
        if found < 0:
            return x, back, NI_NO_SWITCH, i, sw_i, sw_k, sw_x, n_sw, n_lp
        for idx in range(k_end, found + 1):
            x[idx] = curve[idx]
        sw_i[n_sw] = found
        sw_k[n_sw] = SW_TANGENT if found == i else SW_LADDER
        sw_x[n_sw] = cands[found]
        n_sw += 1
        i = found
    x[-1] = 0.0
    return x, back, OK, -1, sw_i, sw_k, sw_x, n_sw, n_lp

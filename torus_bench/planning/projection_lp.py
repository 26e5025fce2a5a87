"""The exact (u, x) polygon of each sample by support-function LPs (Bretl and Lall, 2008), for
many free coordinates: the pair of URDF arms has k = 6 and ~50 rows, where the circuit
enumeration of planning/projection.py (C(r, k + 1) subsets) does not scale.

At a sample the lifted set is {(u, x, y): -1 <= Pn (u, x, y) + p0n <= 1} (rows scaled by their
bounds) within |u| <= BOX, 0 <= x <= X_CAP. Its projection on (u, x) is a convex polygon Q,
and one LP, max d . (u, x) over the lifted set, gives a point of Q on its supporting line of
normal d. Start from START_DIRECTIONS normals; the convex hull of the points found (the inner
polygon) lies in Q, and the supporting lines found (the outer polygon) contain it. Each edge
of the inner polygon whose normal has not been tried is tried: either the support in that
direction lies on the edge's line (within TOL: the edge is an edge of Q) or a new point lies
beyond it and splits the edge. When every edge is settled, inner and outer agree within TOL,
and the inner polygon's edges are the rows returned (inside Q: conservative by at most TOL).

Rows are unit normals in (u, x) (g - F z in u, x units, not in fractions of a bound as the
circuit strips of projection.py: the planners' relaxations of ~1e-9 are far below what
matters either way). Points within X_SNAP of x = 0 are put on it, so that rest stays inside.
All rows enter the LPs, also those without y (joint speed and acceleration limits): they
cut the polygon of the torque and grip rows to a few edges (5-7 instead of ~30 on the
transfer at 30 kg: 18 LPs per sample instead of 71), and the polygon is the exact projection
of the whole set. The LPs run in rounds over all samples at once (every open
edge of every sample in one call): first the compiled dual simplex (planning/support_kernels.py,
each answer a vertex certified by its multipliers, an empty set by a Farkas combination), then
what it leaves in one ProxSuite batch (lp.solve_batch: each answer certified, HiGHS where not).
The kernel took the transfer at 35 kg, N = 200, from 3.6 s to 0.18 s (2514 of 2516 LPs;
docs/benchmarks.md, "The pair's planners on object paths").
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from torus_bench.errors import SolverError
from torus_bench.planning import support_kernels as sk
from torus_bench.planning.lp import INF, LPBatch, LPSolver, solve_batch
from torus_bench.planning.problem import PathDynamics

# as planners.base.X_CAP and projection.BOX (not imported: both import this module, through
# projection.polygons)
X_CAP = 1e6
BOX = 1e8
START_DIRECTIONS = 8  # evenly spread normals tried first
# An edge is an edge of the projection when the support along its normal exceeds the edge's
# line by at most TOL (1 + |h|), in (u, x) units along a unit normal: the LPs meet their rows
# to ~1e-9, so a smaller TOL would split edges on round-off.
TOL = 1e-8
# The LPs' optimality certificate (lp.LPSolver.gap_tol), relative, as TOL: ProxSuite's answers
# that do not certify to this go to HiGHS (1e-9 sent 14% of the LPs there, 1e-8 2%, measured
# on the transfer path at 30 kg).
GAP_TOL = 1e-8
X_SNAP = 1e-9  # [x units] support points this close to x = 0 (the LPs' accuracy) are put on it
MAX_LPS = 400  # per sample: a polygon of ~200 edges; more means the LPs do not settle
BATCH = 500  # LPs per ProxSuite batch
# An edge within these of a row without y (unit normals: angle [rad], relative offset) is it
SAME_ANGLE = 1e-6
SAME_OFFSET = 1e-7


def _hull(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of points (m, 2), counter-clockwise (Andrew's monotone chain);
    collinear and repeated points dropped."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    scale = max(1.0, float(np.abs(points).max()))

    def cross(o: int, a: int, b: int) -> float:
        return float((points[a, 0] - points[o, 0]) * (points[b, 1] - points[o, 1])
                     - (points[a, 1] - points[o, 1]) * (points[b, 0] - points[o, 0]))

    def chain(idx: list[int]) -> list[int]:
        out: list[int] = []
        for i in idx:
            while len(out) >= 2 and cross(out[-2], out[-1], i) <= 1e-14 * scale * scale:
                out.pop()
            out.append(i)
        return out

    idx = [int(i) for i in order]
    lower, upper = chain(idx), chain(idx[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=int)


@dataclass
class _Sample:
    """One sample's state in the rounds: the support points found, the lines tried, and the
    inner polygon's edges (point indices) known to be edges of the projection."""

    points: list[np.ndarray] = field(default_factory=list)
    lines: list[tuple[np.ndarray, float]] = field(default_factory=list)  # (unit normal, h)
    settled: set[tuple[int, int]] = field(default_factory=set)
    empty: bool = False
    done: bool = False
    segment_tried: bool = False
    rows: tuple[np.ndarray, np.ndarray] | None = None  # the result (F, g)
    n_lp: int = 0

    def add(self, point: np.ndarray) -> bool:
        scale = 1.0 + float(np.abs(point).max())
        if point[1] <= X_SNAP:
            # on the box's x >= 0 within the LP's accuracy: exactly there, so that rest
            # (x = 0) stays inside (a point at x = 1e-11 made the goal unreachable)
            point = np.array([point[0], 0.0])
        if any(float(np.abs(point - p).max()) <= 1e-12 * scale for p in self.points):
            return False
        self.points.append(point)
        return True

    def open_edges(self) -> list[tuple[int, int]] | None:
        """The inner polygon's edges not yet settled (None: the points span no polygon)."""
        if len(self.points) < 3:
            return None
        pts = np.array(self.points)
        hull = _hull(pts)
        if hull.size < 3:
            return None
        edges = [(int(i), int(j)) for i, j in zip(hull, np.roll(hull, -1), strict=True)]
        todo = [e for e in edges if e not in self.settled]
        if not todo:
            F = np.array([_normal(pts[i], pts[j]) for i, j in edges])
            g = np.array([float(F[r] @ pts[i]) for r, (i, _) in enumerate(edges)])
            self.rows, self.done = (F, g), True
        return todo


def _round(requests: list[tuple[int, np.ndarray]], Pn: np.ndarray, p0n: np.ndarray,
           solver: LPSolver) -> list[tuple[np.ndarray, float] | None]:
    """The supports (point, h) (None: empty set) of the requests (sample, unit normal), all at
    once: the compiled dual simplex first (planning/support_kernels.py: a vertex certified by
    its multipliers), ProxSuite's batch for what it leaves (every answer certified, doubtful
    ones settled one by one)."""
    if not requests:
        return []
    idx = np.array([j for j, _ in requests], dtype=np.int64)
    D = np.array([d for _, d in requests])
    points, status, _ = sk.support_batch(Pn, p0n, idx, np.ascontiguousarray(D), BOX, X_CAP)
    done = status != sk.FAILED
    out: list[tuple[np.ndarray, float] | None] = [
        (points[t, :2].copy(), float(D[t] @ points[t, :2])) if status[t] == sk.OK else None
        for t in range(idx.size)]  # None: EMPTY, proven (or FAILED, settled below)
    rest = np.flatnonzero(~done)
    solver.stats.extra["support kernel"] = solver.stats.extra.get("support kernel", 0) + int(done.sum())
    for t, res in zip(rest, _round_lps(idx[rest], D[rest], Pn, p0n, solver), strict=True):
        out[t] = res
    return out


def _round_lps(idx: np.ndarray, D: np.ndarray, Pn: np.ndarray, p0n: np.ndarray,
               solver: LPSolver) -> list[tuple[np.ndarray, float] | None]:
    """The supports of (sample idx[i], unit normal D[i]) by ProxSuite's batch (lp.solve_batch:
    every answer certified, HiGHS where not)."""
    K, nz = idx.size, Pn.shape[2]
    if K == 0:
        return []
    cost = np.zeros((K, nz))
    cost[:, :2] = -D
    lb = np.full((K, nz), -INF)
    ub = np.full((K, nz), INF)
    lb[:, 0], ub[:, 0], lb[:, 1], ub[:, 1] = -BOX, BOX, 0.0, X_CAP
    out: list[tuple[np.ndarray, float] | None] = []
    for start in range(0, K, BATCH):
        part = slice(start, start + BATCH)
        j = idx[part]
        results = solve_batch(LPBatch(cost[part], Pn[j], -1.0 - p0n[j], 1.0 - p0n[j], lb[part],
                                      ub[part]), solver)
        for res, d in zip(results, D[part], strict=True):
            out.append((np.asarray(res.point[:2]), float(d @ res.point[:2])) if res.feasible
                       else None)
    return out


def lifted_polygons(Pn: np.ndarray, p0n: np.ndarray, solver: LPSolver, tol: float = TOL
                    ) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """The projection of every sample's lifted set -1 <= Pn z + p0n <= 1 (n, r, nz): per
    sample (F (m, 2), g (m,)) (F = [[0, 0]], g = [-1] when empty), and the number of LPs.
    Rounds over all samples at once: first START_DIRECTIONS normals, then every open edge of
    each inner polygon (module docstring)."""
    n = Pn.shape[0]
    state = [_Sample() for _ in range(n)]
    angles = 2.0 * math.pi * np.arange(START_DIRECTIONS) / START_DIRECTIONS
    first = [np.array([math.cos(a), math.sin(a)]) for a in angles]
    requests: list[tuple[int, np.ndarray]] = [(j, d) for j in range(n) for d in first]
    edges: list[tuple[int, int] | None] = [None] * len(requests)
    n_lp = 0
    while requests:
        got = _round(requests, Pn, p0n, solver)
        n_lp += len(requests)
        for (j, d), edge, res in zip(requests, edges, got, strict=True):
            st = state[j]
            st.n_lp += 1
            if res is None:
                if edge is not None:
                    raise SolverError("support LP of the projection became infeasible")
                st.empty = st.done = True
                continue
            point, h = res
            st.lines.append((d, h))
            if edge is None:
                st.add(point)
            elif h - float(d @ st.points[edge[0]]) <= tol * (1.0 + abs(h)) or not st.add(point):
                st.settled.add(edge)  # on the edge's line (or a known point: round-off)
        requests, edges = [], []
        for j, st in enumerate(state):
            if st.done:
                continue
            if st.n_lp > MAX_LPS:
                raise SolverError(f"the projection did not settle in {MAX_LPS} LPs at sample {j}")
            todo = st.open_edges()
            if todo is None:
                if len(st.points) >= 2 and not st.segment_tried:
                    # a segment so far: its two normals too (exact lines if it is one)
                    st.segment_tried = True
                    seg = np.array(st.points)
                    far = int(np.argmax(np.linalg.norm(seg - seg[0], axis=1)))
                    normal = _normal(seg[0], seg[far])
                    for d in (normal, -normal):
                        requests.append((j, d))
                        edges.append(None)
                    continue
                st.done = True  # a segment or a point: finished below
                continue
            pts = st.points
            for e in todo:
                requests.append((j, _normal(pts[e[0]], pts[e[1]])))
                edges.append(e)
    out = []
    for st in state:
        if st.empty:
            out.append((np.zeros((1, 2)), np.array([-1.0])))
        elif st.rows is not None:
            out.append(st.rows)
        else:  # degenerate: the supporting lines of every direction tried
            out.append((np.array([d for d, _ in st.lines]), np.array([h for _, h in st.lines])))
    return out, n_lp


def _normal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit outward normal of the edge a -> b of a counter-clockwise polygon."""
    e = b - a
    return np.array([e[1], -e[0]]) / math.hypot(float(e[0]), float(e[1]))


# Polygons already made, by the exact bytes of a sample's rows (and TOL): a pure function's
# memo, so `ni`, `toppra` and `copp` on one problem, and a refined grid's old samples, reuse
# them (values are never written to; at most CACHE_SIZE samples, oldest dropped first).
CACHE_SIZE = 50_000
_CACHE: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def clear_cache() -> None:
    """Forget every polygon made (benchmarks time the projection itself)."""
    with _CACHE_LOCK:
        _CACHE.clear()


def _cached_polygons(Pn: np.ndarray, p0n: np.ndarray, solver: LPSolver, tol: float
                     ) -> list[tuple[np.ndarray, np.ndarray]]:
    keys = [hashlib.blake2b(Pn[j].tobytes() + p0n[j].tobytes() + np.float64(tol).tobytes()
                            + str(Pn[j].shape).encode(), digest_size=20).digest()
            for j in range(Pn.shape[0])]
    with _CACHE_LOCK:
        found = [_CACHE.get(k) for k in keys]
    todo = [j for j, f in enumerate(found) if f is None]
    if todo:
        made, _ = lifted_polygons(Pn[todo], p0n[todo], solver, tol)
        with _CACHE_LOCK:
            for j, (F, g) in zip(todo, made, strict=True):
                F.setflags(write=False)
                g.setflags(write=False)
                found[j] = _CACHE[keys[j]] = (F, g)
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
    return [f for f in found if f is not None]


def support_rows(pd: PathDynamics, tol: float = TOL, solver: LPSolver | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact feasible (u, x) set at every sample of `pd` (any k), by support-function LPs
    (module docstring), as projection.Polygons' F (n, m, 2), g (n, m), count (n,), padded to
    one row count (0 <= 1). Call it through projection.polygons (pd.projection == "support")."""
    solver = solver or LPSolver(gap_tol=GAP_TOL)
    Pn = np.ascontiguousarray(pd.P / pd.hi[None, :, None])
    p0n = np.ascontiguousarray(pd.p0 / pd.hi[None, :])
    lifted = _cached_polygons(Pn, p0n, solver, tol)
    # An edge on a row without y (a joint speed or acceleration limit) is that row itself:
    # it replaces the LPs' copy, whose round-off tilts it (a speed limit tilted by 1e-12 over
    # a u-range of 100 let copp and ni ride below it: 2e-5 longer on the rotate path).
    y_free = np.all(pd.P[:, :, 2:] == 0.0, axis=(0, 2))
    Fs, gs = [], []
    for j, (F, g) in enumerate(lifted):
        c_f, d_f = Pn[j, y_free, :2], p0n[j, y_free]
        raw_F = np.concatenate([c_f, -c_f])
        raw_g = np.concatenate([1.0 - d_f, 1.0 + d_f])
        norm = np.linalg.norm(raw_F, axis=1)
        live = norm > 0.0
        unit_F = raw_F[live] / norm[live, None]
        unit_g = raw_g[live] / norm[live]
        same = ((np.abs(F[:, None, :] - unit_F[None, :, :]).max(axis=2) <= SAME_ANGLE)
                & (np.abs(g[:, None] - unit_g[None, :]) <= SAME_OFFSET * (1.0 + np.abs(g[:, None]))))
        keep = ~same.any(axis=1) if unit_F.size else np.ones(len(g), dtype=bool)
        Fs.append(np.concatenate([F[keep], raw_F]))
        gs.append(np.concatenate([g[keep], raw_g]))
    m = max(len(g) for g in gs)
    F_out = np.zeros((pd.n, m, 2))
    g_out = np.ones((pd.n, m))  # padding: 0 <= 1
    count = np.zeros(pd.n, dtype=np.int64)
    for j, (F, g) in enumerate(zip(Fs, gs, strict=True)):
        F_out[j, :len(g)] = F
        g_out[j, :len(g)] = g
        count[j] = len(g)
    return F_out, g_out, count

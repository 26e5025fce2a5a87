"""The exact set of feasible (u, x) = (s'', s'^2) at each sample, with the free y eliminated.

At a sample the bounded rows read  -1 <= Pu u + Px x + Py y + p0 <= 1  (scaled by their bounds),
y in R^k free. A combination mu of the rows with mu^T Py = 0 gives a valid strip in (u, x):

    |mu^T (Pu u + Px x + p0)| <= sum_j |mu_j|,

and by Farkas' lemma the intersection of all such strips is the projection. It suffices to take
the elementary vectors (circuits) of ker(Py^T): minimal supports, at most k + 1 rows (the dual
of the zonotope view, where the strips are the facets of the box's image). For every
(k + 1)-subset of rows, the null vector of its k x (k + 1) block is the cofactor vector (k + 1
determinants of k x k); when the block has rank k this is that subset's circuit, and every
circuit of smaller support appears in some rank-k subset as long as Py has rank k (checked).
Rank-deficient subsets give a cofactor vector of round-off size: dropped.

Rows that do not involve y at all (joint speed and acceleration limits) are their own strips:
they are kept out of the subsets (they would only multiply them) and added as they are.

The 2 C(r, k+1) half-planes are then pruned to the polygon's edges by clipping a box, one
half-plane at a time, vectorised over samples. For k = 0 (a single arm) the rows are the set.
The default engine does all of it compiled, one sample at a time, each strip pruned as soon as
it is made (projection_kernels.project_polygons; docs/benchmarks.md for the times).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError, UnknownChoiceError
from torus_bench.planning import projection_kernels as pk
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.projection_lp import support_rows

BOX = 1e8  # [u, x units] half-width of the starting box (toppra's seidel bounds u, x there too)
DROP_TOL = 1e-9  # cofactor vector below this (relative to Hadamard's bound) = rank-deficient subset
RANK_TOL = 1e-9  # Py must have rank k: smallest singular value > RANK_TOL * largest
CLIP_TOL = 1e-12  # a vertex within this (relative) of a line counts as inside


@dataclass(frozen=True)
class Polygons:
    """F [u, x]^T <= g at each sample: F (n, m, 2), g (n, m). Rows are scaled so that g - F z is
    in units of the bounds (fraction of a limit). Rows past `count` are padding (0 <= 1); an
    empty polygon is the single row 0 <= -1."""

    s: np.ndarray
    F: np.ndarray
    g: np.ndarray
    count: np.ndarray

    @property
    def n(self) -> int:
        return int(self.s.size)

    @property
    def empty(self) -> np.ndarray:
        return np.any((self.g < 0) & np.all(self.F == 0, axis=2), axis=1)

    def margin(self, ux: np.ndarray) -> np.ndarray:
        """min over rows of g - F [u, x] for points ux (n, M, 2): > 0 inside, < 0 outside."""
        return np.min(self.g[:, None, :] - np.einsum("nmc,npc->npm", self.F, ux), axis=2)


def row_polygons(pd: PathDynamics) -> Polygons:
    """The bounded rows themselves as half-planes (only for k = 0: no free variable)."""
    if pd.k != 0:
        raise LimitError(f"{pd.system} has {pd.k} free internal-force coordinates: use project()")
    n, r, c = pd.P.shape
    # [Pn, -Pn] and [1 - p0n, 1 + p0n] written in place, the division along the last axis: the
    # same numbers as concatenating (bit for bit), with no temporaries, which cost the plan of
    # one Panda (r = 21, N = 1000) 1.5 MB of fresh pages (issue 23)
    F = np.empty((n, 2, r * c))
    np.divide(pd.P.reshape(n, r * c), np.repeat(pd.hi, c), out=F[:, 0])
    np.negative(F[:, 0], out=F[:, 1])
    g = np.empty((n, 2, r))
    p0n = pd.p0 / pd.hi
    np.subtract(1.0, p0n, out=g[:, 0])
    np.add(1.0, p0n, out=g[:, 1])
    return Polygons(pd.s.copy(), F.reshape(n, 2 * r, c), g.reshape(n, 2 * r), np.full(n, 2 * r))


def polygons(pd: PathDynamics) -> Polygons:
    """The feasible (u, x) set at every sample: rows for an arm, the projection for the pair."""
    if pd.polygons is not None:
        return pd.polygons
    if pd.k == 0:
        return row_polygons(pd)
    if pd.projection == "support":
        F, g, count = support_rows(pd)
        return Polygons(pd.s.copy(), F, g, count)
    return project(pd)


ENGINES: tuple[str, ...] = ("kernel", "numpy")  # compiled (projection_kernels) or the numpy reference


def circuit_strips(pd: PathDynamics, engine: str = "kernel") -> tuple[np.ndarray, np.ndarray]:
    """All half-planes H z <= h (n, q, 2), (n, q) from the circuits of the rows' y-blocks."""
    k = pd.k
    Pn_all = pd.P / pd.hi[None, :, None]
    p0n_all = pd.p0 / pd.hi[None, :]
    y_free = _y_free(pd)
    Pn, p0n = Pn_all[:, ~y_free], p0n_all[:, ~y_free]
    n, r, _ = Pn.shape
    Py = Pn[:, :, 2:]
    Py = Py / np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)  # y columns: unit size
    if k > 0:
        _check_rank(pd.s, rank_deficient(Py, screen=engine == "kernel"), k)
    # Subsets within the first rows (the torques) first: their polygon is a small superset
    # that retires most other candidates at once (see _edge_rows).
    subsets = circuit_subsets(r, k)  # (q, k + 1)
    if engine == "kernel":
        H, h = pk.circuit_strips(np.ascontiguousarray(Pn), np.ascontiguousarray(p0n),
                                 np.ascontiguousarray(Py), subsets)
    else:
        H, h = _circuit_strips_numpy(Pn, p0n, Py, subsets)
    if y_free.any():  # rows without internal forces (joint limits) are half-planes as they are
        c_f, d_f = Pn_all[:, y_free, :2], p0n_all[:, y_free]
        H = np.concatenate([H, np.stack([c_f, -c_f], axis=2).reshape(n, -1, 2)], axis=1)
        h = np.concatenate([h, np.stack([1.0 - d_f, 1.0 + d_f], axis=2).reshape(n, -1)], axis=1)
    return H, h


def _y_free(pd: PathDynamics) -> np.ndarray:
    """Rows (r,) that involve no y at any sample (joint limits); none for k = 0."""
    return np.all(pd.P[:, :, 2:] == 0.0, axis=(0, 2)) if pd.k > 0 else np.zeros(pd.n_rows, bool)


@functools.cache
def circuit_subsets(r: int, k: int) -> np.ndarray:
    """The (k + 1)-subsets of r rows (q, k + 1) int64, each sorted, ordered by their largest row
    (stable: lexicographic within), so that the subsets of the first rows come first. Cached:
    do not write into it."""
    return np.array(sorted(itertools.combinations(range(r), k + 1), key=max),
                    dtype=np.int64).reshape(-1, k + 1)


def rank_deficient(Py: np.ndarray, screen: bool = True) -> np.ndarray:
    """Per sample, whether Py (n, r, k) (unit columns) has rank < k: smallest singular value
    <= RANK_TOL * largest. With `screen`, the compiled Cauchy-Binet bound
    (projection_kernels.rank_unsure) certifies full rank where it can and the SVD decides only
    the rest (the same verdicts; the SVD of every sample cost 1.6 ms at N = 500)."""
    bad = np.zeros(Py.shape[0], dtype=bool)
    if Py.shape[2] == 0:
        return bad
    unsure = np.ones(Py.shape[0], dtype=bool)
    if screen:
        unsure = pk.rank_unsure(np.ascontiguousarray(Py, dtype=np.float64))
    if unsure.any():
        sv = np.linalg.svd(Py[unsure], compute_uv=False)
        bad[unsure] = sv[:, -1] <= RANK_TOL * sv[:, 0]
    return bad


def _check_rank(s: np.ndarray, bad: np.ndarray, k: int) -> None:
    """LimitError at the first sample where the y-block lost rank."""
    if np.any(bad):
        j = int(np.argmax(bad))
        raise LimitError(f"the free internal forces at s = {s[j]:.4g} are not all seen by "
                         f"a bounded row (rank of the row block < {k}): projection undefined")


def _circuit_strips_numpy(Pn: np.ndarray, p0n: np.ndarray, Py: np.ndarray, subsets: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """The numpy reference of projection_kernels.circuit_strips."""
    n = Pn.shape[0]
    M = Py[:, subsets]  # (n, q, k + 1, k)
    mu = _cofactors(M)
    norms = np.linalg.norm(M, axis=3)  # (n, q, k + 1)
    hadamard = np.prod(norms, axis=2)[..., None] / norms.clip(min=1e-300)
    keep = np.max(np.abs(mu), axis=2) > DROP_TOL * np.max(hadamard, axis=2)
    e = np.sum(np.abs(mu), axis=2)
    mu = np.where(keep[..., None], mu / np.where(keep, e, 1.0)[..., None], 0.0)
    c = np.einsum("nqj,nqjc->nqc", mu, Pn[:, subsets, :2])  # (n, q, 2)
    d = np.einsum("nqj,nqj->nq", mu, p0n[:, subsets])
    # Both sides of strip i are rows 2i, 2i + 1; dropped subsets become 0 <= 1 (never binding).
    H = np.stack([c, -c], axis=2).reshape(n, -1, 2)
    h = np.stack([np.where(keep, 1.0 - d, 1.0), np.where(keep, 1.0 + d, 1.0)], axis=2).reshape(n, -1)
    return H, h


def _cofactors(M: np.ndarray) -> np.ndarray:
    """mu (..., k + 1) with mu^T M = 0 for M (..., k + 1, k): signed k x k minors."""
    k = M.shape[-1]
    if k == 3:  # det(a, b, c) = a . (b x c), without LAPACK's per-matrix overhead
        m = [M[..., i, :] for i in range(4)]

        def det(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
            return np.einsum("...i,...i->...", a, np.cross(b, c))

        return np.stack([det(m[1], m[2], m[3]), -det(m[0], m[2], m[3]),
                         det(m[0], m[1], m[3]), -det(m[0], m[1], m[2])], axis=-1)
    mu = np.empty(M.shape[:-1])
    for j in range(k + 1):
        mu[..., j] = (-1) ** j * (np.linalg.det(np.delete(M, j, axis=-2)) if k > 0 else 1.0)
    return mu


def project(pd: PathDynamics, engine: str = "kernel") -> Polygons:
    """The exact projection onto (u, x) of the lifted set at every sample, redundant rows
    removed; `engine` "kernel" (compiled, the default) or "numpy" (the reference)."""
    if engine not in ENGINES:
        raise UnknownChoiceError("projection engine", engine, ENGINES)
    if engine == "kernel":
        return _project_kernel(pd)
    H, h = circuit_strips(pd, engine)
    p = pd.n_motor_rows if pd.n_motor_rows is not None else pd.T.shape[1]
    edges = _edge_rows(H, h, first=2 * math.comb(p, pd.k + 1) if p > pd.k else H.shape[1])
    return _gather(pd.s, H, h, edges)


def _project_kernel(pd: PathDynamics) -> Polygons:
    """project() on the fused kernel (projection_kernels.project_polygons): circuits, pruning
    and gather in one compiled pass; the samples whose rank the kernel's screen leaves open are
    decided by the SVD here, as circuit_strips decides them."""
    if pd.k != 3:  # the fused kernel is written for the pair's y in R^3: the two-pass kernels
        H, h = circuit_strips(pd, "kernel")
        labels, count = pk.edge_rows(H, h)
        return _gather(pd.s, H, h, [None if c < 0 else labels[i, :c] for i, c in enumerate(count)])
    P = np.ascontiguousarray(pd.P, dtype=np.float64)
    y_free = pk.y_free_rows(P)  # as _y_free, compiled
    used, free = np.flatnonzero(~y_free), np.flatnonzero(y_free)
    p0 = np.ascontiguousarray(pd.p0, dtype=np.float64)
    hi = np.ascontiguousarray(pd.hi, dtype=np.float64)
    F, g, count, unsure = pk.project_polygons(P, p0, hi, used, free, circuit_subsets(used.size, pd.k))
    if unsure.any():
        Py = P[unsure][:, used, 2:] / hi[None, used, None]
        Py = Py / np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)
        bad = np.zeros(pd.n, dtype=bool)
        bad[unsure] = rank_deficient(Py, screen=False)
        _check_rank(pd.s, bad, pd.k)
    return Polygons(pd.s.copy(), F, g, count)


def _edge_rows(H: np.ndarray, h: np.ndarray, first: int) -> list[np.ndarray | None]:
    """For each sample, the indices of the half-planes that bound the polygon; None where the
    polygon is empty. Cutting planes: clip a box by the most violated half-plane of each sample
    until none is violated. A half-plane that holds at every vertex of the current polygon holds
    on every later (smaller) one: it leaves the candidates for good. Rows [0, first) are cut
    first, then all the others join."""
    n, q, _ = H.shape
    box = np.array([[-BOX, -BOX], [BOX, -BOX], [BOX, BOX], [-BOX, BOX]])
    V = np.broadcast_to(box, (n, 4, 2)).copy()  # vertices, counter-clockwise
    L = np.full((n, 4), -1)  # L[:, i]: the row of the edge from V[:, i] to V[:, i + 1] (-1: box)
    cnt = np.full(n, 4)
    rows = np.arange(n)
    scale = (np.linalg.norm(H, axis=2) + np.abs(h)).clip(min=1e-300)
    # Candidates per sample, compacted as they die: index, normalised row (hx, hy | h).
    Hx, Hy, hs = H[..., 0] / scale, H[..., 1] / scale, h / scale
    cand = np.broadcast_to(np.arange(first), (n, first))
    cx, cy, ch = Hx[:, :first], Hy[:, :first], hs[:, :first]
    for _ in range(q + 2):
        worst = np.full(cand.shape, -np.inf)
        for v in range(V.shape[1]):  # padding vertices repeat vertex 0
            worst = np.maximum(worst, cx * V[:, v, 0:1] + cy * V[:, v, 1:2] - ch)
        worst = worst / (1.0 + np.abs(V).max(axis=(1, 2)))[:, None]
        live = (worst > CLIP_TOL) & (cnt > 0)[:, None]
        if not live.any():
            if first == q:
                break
            cand = np.concatenate([cand, np.broadcast_to(np.arange(first, q), (n, q - first))], axis=1)
            cx, cy, ch = (np.concatenate([c, a[:, first:]], axis=1)
                          for c, a in ((cx, Hx), (cy, Hy), (ch, hs)))
            first = q
            continue
        pick = np.argmax(np.where(live, worst, -np.inf), axis=1)
        j = cand[rows, pick]
        active = live[rows, pick]
        a = np.where(active[:, None], H[rows, j], 0.0)  # inactive samples: 0 <= 1, no cut
        b = np.where(active, h[rows, j], 1.0)
        V, L, cnt = _clip(V, L, cnt, a, b, j)
        live[rows, pick] = False
        order = np.argsort(~live, axis=1, kind="stable")[:, : max(1, int(live.sum(axis=1).max()))]
        cand, cx, cy, ch = (np.take_along_axis(arr, order, axis=1) for arr in (cand, cx, cy, ch))
    else:
        raise RuntimeError("polygon clipping did not converge")
    out: list[np.ndarray | None] = []
    for i in range(n):
        labels = L[i, : cnt[i]]
        out.append(np.unique(labels[labels >= 0]) if cnt[i] > 0 else None)
    return out


def _clip(V: np.ndarray, L: np.ndarray, cnt: np.ndarray, a: np.ndarray, b: np.ndarray,
          label: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sutherland-Hodgman: cut each convex polygon (V, L, cnt) by a z <= b; label the new edge."""
    n, m, _ = V.shape
    idx = np.arange(m)
    valid = idx[None, :] < cnt[:, None]
    nxt = np.where(idx[None, :] + 1 < cnt[:, None], idx[None, :] + 1, 0)
    s = b[:, None] - np.einsum("nc,nmc->nm", a, V)
    scale = np.abs(b)[:, None] + np.abs(a[:, None, 0] * V[:, :, 0]) + np.abs(a[:, None, 1] * V[:, :, 1])
    inside = s >= -CLIP_TOL * scale
    s_n = np.take_along_axis(s, nxt, axis=1)
    in_n = np.take_along_axis(inside, nxt, axis=1)
    V_n = np.take_along_axis(V, nxt[..., None], axis=1)
    cross = inside != in_n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(s / (s - s_n), 0.0, 1.0)
    t = np.where(cross, t, 0.0)
    P = V + t[..., None] * (V_n - V)
    # Two candidate slots per old edge: its start (if inside), then the crossing point.
    cand_V = np.stack([V, P], axis=2).reshape(n, 2 * m, 2)
    cand_L = np.stack([L, np.where(inside, label[:, None], L)], axis=2).reshape(n, 2 * m)
    keep = (np.stack([inside, cross], axis=2) & valid[..., None]).reshape(n, 2 * m)
    new_cnt = keep.sum(axis=1)
    m_new = max(int(new_cnt.max(initial=0)), 1)
    pos = np.cumsum(keep, axis=1) - 1
    Vo = np.zeros((n, m_new, 2))
    Lo = np.full((n, m_new), -1)
    ri, ci = np.nonzero(keep)
    Vo[ri, pos[ri, ci]] = cand_V[ri, ci]
    Lo[ri, pos[ri, ci]] = cand_L[ri, ci]
    pad = np.arange(m_new)[None, :] >= new_cnt[:, None]
    Vo = np.where(pad[..., None], Vo[:, :1], Vo)  # padding repeats vertex 0 (max over V unchanged)
    return Vo, Lo, new_cnt


def _gather(s: np.ndarray, H: np.ndarray, h: np.ndarray, edges: list[np.ndarray | None]
            ) -> Polygons:
    n = s.size
    m = max(1, max((e.size for e in edges if e is not None), default=1))
    F = np.zeros((n, m, 2))
    g = np.ones((n, m))
    count = np.zeros(n, dtype=int)
    for i, e in enumerate(edges):
        if e is None:  # empty polygon: 0 <= -1
            g[i, 0] = -1.0
            count[i] = 1
            continue
        F[i, : e.size] = H[i, e]
        g[i, : e.size] = h[i, e]
        count[i] = e.size
    return Polygons(s.copy(), F, g, count)


def n_circuit_rows(r: int, k: int) -> int:
    """How many half-planes circuit_strips() yields before pruning."""
    return 2 * math.comb(r, k + 1)

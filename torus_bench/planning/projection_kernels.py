"""Compiled (numba) kernels of the projection (torus_bench.planning.projection).

`project_polygons` (the pair, k = 3) makes the polygons in one pass per sample: the circuits
from a table of triple determinants, each strip offered to the clipped box as soon as it is
made, the edge rows written out as F, g. The two-pass kernels it replaced for project() stay:
`circuit_strips` (every strip materialised; circuit_strips(pd), the static ratios of
planners.base) and `edge_rows` (its pruning; project() for k other than 3), and they are the
fused kernel's reference in tests/planning/test_projection.py (the same rows, bit for bit).
The numpy versions in projection.py stay as the reference (`project(pd, engine="numpy")`).
Rows are clipped in index order, which puts the torque-only subsets first (circuit subsets
are sorted by their largest row).

Same rules as the numpy code: a subset whose cofactor vector is below DROP_TOL of Hadamard's
bound is rank-deficient and dropped; strips are normalised by sum |mu|; pruning clips a box
(|u|, |x| <= BOX) by every half-plane that cuts the current polygon (Sutherland-Hodgman, each
edge labelled with its row); a row that holds at every vertex is only tested, not clipped.

Compile time: as in planning/kernels.py (its docstring), counters that a loop carries into a
kernel call start as int(np.int64(0)), arrays are copied by loops, not slice assignments, and
made by np.empty (one form per dtype) and filled by loops, not np.zeros / np.ones / np.full.
The k x k determinants (k >= 4) and the minimax's least squares are our own loops (`lu_det`,
`lstsq_min_norm`: LU with partial pivoting, a one-sided Jacobi SVD with gelsd's minimum-norm
answer), not numba's np.linalg: those compiled in ~3.5 s of the circuits group's ~10.5 s of CPU
(tests/planning/test_small_linalg.py checks them against numpy's).
"""

from __future__ import annotations

import numpy as np

from torus_bench.jit import inner, kernel

BOX = 1e8
DROP_TOL = 1e-9
RANK_TOL = 1e-9  # as projection.RANK_TOL (the fused kernel's rank screen)
CLIP_TOL = 1e-12
EDGE_TOL = 1e-9  # relative length below which an edge is a vertex


@inner
def _det3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


# --- small dense linear algebra (k <= ~6): loops, so that numba's np.linalg (LAPACK calls and
# their error messages, ~5 s of the circuits group's compile CPU) is not compiled -------------

EPS = np.finfo(np.float64).eps
JACOBI_SWEEPS = 60  # one-sided Jacobi converges in ~6-10 sweeps for k <= 6; a safety cap


@kernel
def lu_det(w: np.ndarray, k: int) -> float:
    """det of the k x k block w[:k, :k] by LU with partial pivoting (as LAPACK getrf), in
    place: w is overwritten. 0 when a pivot column is exactly zero (numpy's det: 0 too)."""
    det = 1.0
    for j in range(k):
        p, big = j, abs(w[j, j])
        for i in range(j + 1, k):
            if abs(w[i, j]) > big:
                p, big = i, abs(w[i, j])
        if big == 0.0:
            return 0.0
        if p != j:
            for c in range(k):
                w[j, c], w[p, c] = w[p, c], w[j, c]
            det = -det
        det *= w[j, j]
        for i in range(j + 1, k):
            f = w[i, j] / w[j, j]
            for c in range(j + 1, k):
                w[i, c] -= f * w[j, c]
    return det


@kernel
def small_det(a: np.ndarray) -> float:
    """det of the square matrix a (copied; lu_det)."""
    k = a.shape[0]
    w = np.empty((k, k))
    for i in range(k):
        for c in range(k):
            w[i, c] = a[i, c]
    return lu_det(w, k)


@kernel
def lstsq_min_norm(A: np.ndarray, b: np.ndarray, m: int) -> np.ndarray:
    """The minimum-norm least-squares solution x (k,) of A[:m] x = b[:m] (A (>= m, k)), as
    LAPACK gelsd gives it, by a one-sided (Hestenes) Jacobi SVD: rotations V orthogonalise the
    columns of W = A V (W = U S), then x = sum over kept j of V_j (W_j . b) / |W_j|^2. Singular
    values below EPS max(m, k) s_max count as zero (numpy.linalg.lstsq's default rcond; the
    rank-deficient A of tight rows that leave y underdetermined). m = 0 or A = 0: x = 0."""
    k = A.shape[1]
    W = np.empty((max(m, 1), max(k, 1)))
    V = np.empty((max(k, 1), max(k, 1)))
    for i in range(m):
        for c in range(k):
            W[i, c] = A[i, c]
    for c in range(k):
        for j in range(k):
            V[c, j] = 1.0 if c == j else 0.0
    tol = EPS * max(m, 1)  # columns count as orthogonal below this cosine
    for _sweep in range(JACOBI_SWEEPS):
        rotated = False
        for p in range(k - 1):
            for q in range(p + 1, k):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for i in range(m):
                    alpha += W[i, p] * W[i, p]
                    beta += W[i, q] * W[i, q]
                    gamma += W[i, p] * W[i, q]
                if gamma == 0.0 or abs(gamma) <= tol * np.sqrt(alpha) * np.sqrt(beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)  # the rotation that zeroes W_p . W_q
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.hypot(1.0, zeta))
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for i in range(m):
                    wp, wq = W[i, p], W[i, q]
                    W[i, p] = cs * wp - sn * wq
                    W[i, q] = sn * wp + cs * wq
                for i in range(k):
                    vp, vq = V[i, p], V[i, q]
                    V[i, p] = cs * vp - sn * vq
                    V[i, q] = sn * vp + cs * vq
        if not rotated:
            break
    sigma = np.empty(max(k, 1))
    smax = 0.0
    for c in range(k):
        acc = 0.0
        for i in range(m):
            acc += W[i, c] * W[i, c]
        sigma[c] = np.sqrt(acc)
        smax = max(smax, sigma[c])
    cut = EPS * max(m, k) * smax
    x = np.empty(k)
    for c in range(k):
        x[c] = 0.0
    for c in range(k):
        if sigma[c] > cut:
            ub = 0.0
            for i in range(m):
                ub += W[i, c] * b[i]
            f = ub / (sigma[c] * sigma[c])
            for j in range(k):
                x[j] += V[j, c] * f
    return x


@inner
def _minor(M: np.ndarray, skip: int, k: int, rows: np.ndarray) -> float:
    """det of the k x k matrix M without row `skip` (M is (k + 1, k)); `rows` is scratch."""
    if k == 0:
        return 1.0
    if k == 1:
        return M[1 - skip, 0]
    if k == 2:
        i, j = (1, 2) if skip == 0 else ((0, 2) if skip == 1 else (0, 1))
        return M[i, 0] * M[j, 1] - M[i, 1] * M[j, 0]
    if k == 3:
        i, j, m = (1, 2, 3) if skip == 0 else ((0, 2, 3) if skip == 1 else
                                                ((0, 1, 3) if skip == 2 else (0, 1, 2)))
        return _det3(M[i], M[j], M[m])
    r = 0
    for i in range(k + 1):
        if i != skip:
            for c in range(k):  # a loop, not a slice: compile time, module docstring
                rows[r, c] = M[i, c]
            r += 1
    return lu_det(rows, k)


@inner
def _circuit(Py: np.ndarray, i: int, subset: np.ndarray, col: np.ndarray, M: np.ndarray,
             scratch: np.ndarray, norms: np.ndarray, mu: np.ndarray) -> float:
    """The circuit of the rows `subset` of Py[i] (columns divided by `col`): mu (the signed
    k x k cofactors, normalised to sum |mu| = 1) written into `mu`; returns the largest |mu|
    before normalising relative to Hadamard's bound, 0 when the subset is rank-deficient
    (below DROP_TOL: dropped)."""
    kp1 = subset.size
    k = kp1 - 1
    for a in range(kp1):
        acc = 0.0
        for c in range(k):
            M[a, c] = Py[i, subset[a], c] / col[c]
            acc += M[a, c] * M[a, c]
        norms[a] = np.sqrt(acc)
    big, had, e = 0.0, 0.0, 0.0
    for a in range(kp1):
        mu[a] = (-1.0 if a % 2 else 1.0) * _minor(M, a, k, scratch)
        big = max(big, abs(mu[a]))
        e += abs(mu[a])
        prod = 1.0
        for b in range(kp1):
            if b != a:
                prod *= norms[b]
        had = max(had, prod)
    if not big > DROP_TOL * had:
        return 0.0
    for a in range(kp1):
        mu[a] /= e
    return big / e


@inner
def _circuit3(det: np.ndarray, tri: np.ndarray, rnorm: np.ndarray, subsets: np.ndarray, s: int,
              mu: np.ndarray) -> float:
    """_circuit for k = 3 from the table of triple determinants `det` (_triples; tri from
    _triple_index) and the rows' norms: mu (normalised) written into `mu`; returns the largest
    |mu| relative to sum |mu|, 0 when the subset is rank-deficient (dropped)."""
    big, e, had = 0.0, 0.0, 0.0
    for a in range(4):
        m_a = det[tri[s, a]]
        mu[a] = -m_a if a % 2 else m_a
        big = max(big, abs(m_a))
        e += abs(m_a)
        prod = 1.0
        for b in range(4):
            if b != a:
                prod *= rnorm[subsets[s, b]]
        had = max(had, prod)
    if not big > DROP_TOL * had:
        return 0.0
    for a in range(4):
        mu[a] /= e
    return big / e


@kernel
def circuit_strips(Pn: np.ndarray, p0n: np.ndarray, Py: np.ndarray, subsets: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """H (n, 2 q, 2), h (n, 2 q): both sides of the strip |mu^T (Pu u + Px x + p0)| <= 1 of each
    subset (rows 2 i, 2 i + 1); dropped (rank-deficient) subsets give 0 <= 1."""
    n = Pn.shape[0]
    q, kp1 = subsets.shape
    k = kp1 - 1
    H = np.empty((n, 2 * q, 2))
    h = np.empty((n, 2 * q))
    M = np.empty((kp1, k))
    scratch = np.empty((max(k, 1), max(k, 1)))
    mu = np.empty(kp1)
    norms = np.empty(kp1)
    ones = np.empty(max(k, 1))
    for c in range(max(k, 1)):  # np.empty and loops, not np.ones / np.zeros: module docstring
        ones[c] = 1.0
    for i in range(n):
        for j in range(2 * q):  # a dropped subset: 0 <= 1
            H[i, j, 0], H[i, j, 1], h[i, j] = 0.0, 0.0, 1.0
        for s in range(q):
            if _circuit(Py, i, subsets[s], ones, M, scratch, norms, mu) == 0.0:
                continue
            cu = 0.0
            cx = 0.0
            d = 0.0
            for a in range(kp1):
                row = subsets[s, a]
                w = mu[a]
                cu += w * Pn[i, row, 0]
                cx += w * Pn[i, row, 1]
                d += w * p0n[i, row]
            H[i, 2 * s, 0], H[i, 2 * s, 1], h[i, 2 * s] = cu, cx, 1.0 - d
            H[i, 2 * s + 1, 0], H[i, 2 * s + 1, 1], h[i, 2 * s + 1] = -cu, -cx, 1.0 + d
    return H, h


@inner
def _clip_labelled(V: np.ndarray, L: np.ndarray, m: int, W: np.ndarray, WL: np.ndarray,
                   row: tuple[float, float, float], label: int) -> int:
    """V[:m] (edge k from V[k] to V[k+1] lies on row L[k]) cut by row = (a0, a1, b), the line
    a0 u + a1 x <= b, into W, WL; the new edge gets `label`. Returns the new vertex count
    (0: empty)."""
    a0, a1, b = row
    out = 0
    for v in range(m):
        w = v + 1 if v + 1 < m else 0
        s0 = b - a0 * V[v, 0] - a1 * V[v, 1]
        s1 = b - a0 * V[w, 0] - a1 * V[w, 1]
        in0 = s0 >= -CLIP_TOL * (abs(b) + abs(a0 * V[v, 0]) + abs(a1 * V[v, 1]))
        in1 = s1 >= -CLIP_TOL * (abs(b) + abs(a0 * V[w, 0]) + abs(a1 * V[w, 1]))
        if in0:
            W[out, 0], W[out, 1] = V[v, 0], V[v, 1]
            WL[out] = L[v]
            out += 1
        if in0 != in1:
            den = s0 - s1
            t = min(max(s0 / den if den != 0.0 else 0.0, 0.0), 1.0)
            W[out, 0] = V[v, 0] + t * (V[w, 0] - V[v, 0])
            W[out, 1] = V[v, 1] + t * (V[w, 1] - V[v, 1])
            WL[out] = label if in0 else L[v]
            out += 1
    return out


@inner
def _drop_short_edges(W: np.ndarray, WL: np.ndarray, m: int, V: np.ndarray, L: np.ndarray,
                      eps: float) -> int:
    """Copy W[:m] into V, dropping edges shorter than eps (a vertex on the cutting line makes
    a zero-length edge whose row does not bound the polygon). Returns the new count."""
    out = 0
    for v in range(m):
        w = v + 1 if v + 1 < m else 0
        if m > 1 and abs(W[w, 0] - W[v, 0]) <= eps and abs(W[w, 1] - W[v, 1]) <= eps:
            continue  # edge v -> w has no length: keep w (and its edge) only
        V[out, 0], V[out, 1] = W[v, 0], W[v, 1]
        L[out] = WL[v]
        out += 1
    return out if out > 0 else min(m, 1)


@kernel
def edge_rows(H: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each sample, the rows bounding the polygon: labels (n, q) (first count[i] valid,
    sorted, unique) and count (n,) (-1: empty polygon)."""
    n, q, _ = H.shape
    labels = np.full((n, q), -1, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    cap = q + 8
    V = np.empty((cap, 2))
    W = np.empty((cap, 2))
    L = np.empty(cap, dtype=np.int64)
    WL = np.empty(cap, dtype=np.int64)
    for i in range(n):
        V[0, 0], V[0, 1], V[1, 0], V[1, 1] = -BOX, -BOX, BOX, -BOX
        V[2, 0], V[2, 1], V[3, 0], V[3, 1] = BOX, BOX, -BOX, BOX
        L[:4] = -1
        m = int(np.int64(4))  # not a literal 4: compile time, module docstring
        for j in range(q):
            a0, a1, b = H[i, j, 0], H[i, j, 1], h[i, j]
            scale = np.sqrt(a0 * a0 + a1 * a1) + abs(b)
            if scale < 1e-300:
                continue
            if a0 == 0.0 and a1 == 0.0:
                if b < 0.0:
                    m = 0
                    break
                continue
            worst = -np.inf
            vmax = 0.0
            for v in range(m):
                worst = max(worst, a0 * V[v, 0] + a1 * V[v, 1] - b)
                vmax = max(vmax, abs(V[v, 0]), abs(V[v, 1]))
            if not worst / scale / (1.0 + vmax) > CLIP_TOL:
                continue
            m = _clip_labelled(V, L, m, W, WL, (a0, a1, b), j)
            m = _drop_short_edges(W, WL, m, V, L, CLIP_TOL * (1.0 + vmax))
            if m == 0:
                break
        if m == 0:
            count[i] = -1
            continue
        # an edge shorter than EDGE_TOL of the polygon's size is a vertex that several lines
        # pass through: those rows do not bound the polygon (round-off leaves such slivers)
        vmax = 0.0
        for v in range(m):
            vmax = max(vmax, abs(V[v, 0]), abs(V[v, 1]))
        for v in range(m):
            w = v + 1 if v + 1 < m else 0
            if m > 2 and np.hypot(V[w, 0] - V[v, 0], V[w, 1] - V[v, 1]) <= EDGE_TOL * (1.0 + vmax):
                L[v] = -1
        seen = np.sort(L[:m])
        c = 0
        for v in range(m):
            if seen[v] >= 0 and (c == 0 or labels[i, c - 1] != seen[v]):
                labels[i, c] = seen[v]
                c += 1
        count[i] = c
    return labels, count


@kernel
def capacity_circuits(a0: np.ndarray, a1: np.ndarray, Py: np.ndarray, subsets: np.ndarray,
                      cap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 1-D projection: max m over (m, y) with -1 <= a0 + m a1 + Py y <= 1, per pose.

    a0, a1 (n, r), Py (n, r, k) (rows scaled by their bounds). Each circuit mu of Py's rows
    gives |mu.a0 + m mu.a1| <= sum |mu| (Farkas, as for the 2-D projection), an interval of m;
    the capacity is the smallest upper end (clipped to `cap`). Returns (upper (n,), lower (n,),
    binding (n, r) bool: the rows of the circuits (their support) within 1e-9 of the smallest
    upper end); the
    pose cannot be held by any m in [-cap, cap] where lower > upper."""
    n, r = a0.shape
    q, kp1 = subsets.shape
    k = kp1 - 1
    upper = np.empty(n)  # np.empty and loops, not np.full / np.zeros: module docstring
    lower = np.empty(n)
    binding = np.empty((n, r), np.bool_)
    ends = np.empty(q)  # every pose sets every subset's end
    support = np.empty((q, kp1), np.bool_)  # rows of subset s with mu != 0
    for s in range(q):
        for a in range(kp1):
            support[s, a] = False
    M = np.empty((kp1, max(k, 1)))
    scratch = np.empty((max(k, 1), max(k, 1)))
    mu = np.empty(kp1)
    norms = np.empty(kp1)
    ones = np.empty(max(k, 1))
    for c in range(max(k, 1)):
        ones[c] = 1.0
    rnorm = np.empty(r)
    if k == 3:  # the C(r, 3) determinants once per pose (see minimax_circuits)
        pairs, start, tri = _triple_index(r, subsets)
        det = np.empty(max(start[-1], 1))
    else:
        pairs = np.empty((0, 2), np.int64)
        start = np.empty(1, np.int64)
        start[0] = 0
        tri = np.empty((0, 4), np.int64)
        det = np.empty(1)
    for i in range(n):
        upper[i], lower[i] = cap, -cap
        for j in range(r):
            binding[i, j] = False
        if k == 3:
            for j in range(r):
                rnorm[j] = np.sqrt(Py[i, j, 0] ** 2 + Py[i, j, 1] ** 2 + Py[i, j, 2] ** 2)
            _triples(Py[i], pairs, start, det)
        for s in range(q):
            ends[s] = np.inf
            if k == 3:
                big = _circuit3(det, tri, rnorm, subsets, s, mu)
            else:
                big = _circuit(Py, i, subsets[s], ones, M, scratch, norms, mu)
            if big == 0.0:
                continue
            for a in range(kp1):
                support[s, a] = abs(mu[a]) > DROP_TOL * big
            c0, c1 = 0.0, 0.0
            for a in range(kp1):
                c0 += mu[a] * a0[i, subsets[s, a]]
                c1 += mu[a] * a1[i, subsets[s, a]]
            if abs(c1) < 1e-300:  # a constant strip: holds or not whatever m is
                if abs(c0) > 1.0 + 1e-12:
                    upper[i], lower[i] = -np.inf, np.inf
                continue
            lo_s, hi_s = (-1.0 - c0) / c1, (1.0 - c0) / c1
            if c1 < 0:
                lo_s, hi_s = hi_s, lo_s
            ends[s] = hi_s
            upper[i] = min(upper[i], hi_s)
            lower[i] = max(lower[i], lo_s)
        if upper[i] < cap:
            tol = 1e-9 * max(1.0, abs(upper[i]))
            for s in range(q):
                if ends[s] <= upper[i] + tol:
                    for a in range(kp1):
                        if support[s, a]:
                            binding[i, subsets[s, a]] = True
    return upper, lower, binding


@kernel
def minimax_circuits(c: np.ndarray, Py: np.ndarray, subsets: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """min over y of max_j |c_j + Py_j y| per sample, with a y attaining it, from the circuits.

    c (n, r), Py (n, r, k). LP duality: the minimum t equals max over circuits mu (sum |mu| =
    1) of |mu^T c|. Every circuit attaining t is an optimal dual vertex, so by complementary
    slackness each row of its support sits at +-t (sign of mu_a mu^T c) in every optimal y:
    those equations, from all circuits within 1e-9 of t, are solved for y by least squares.
    Returns (t (n,), y (n, k), ok (n,), tight (n, r), target (n, r)): ok False where the y
    found does not attain t (the tight rows leave y underdetermined and the minimum-norm choice
    breaks another row): the caller solves the rest of the problem on the tight rows' affine
    set (planners.base.minimax_by_circuits)."""
    n, r = c.shape
    q, kp1 = subsets.shape
    k = kp1 - 1
    t = np.empty(n)
    y = np.empty((n, k))
    ok = np.empty(n, np.bool_)
    M = np.empty((kp1, max(k, 1)))
    scratch = np.empty((max(k, 1), max(k, 1)))
    mus = np.empty((q, kp1))  # signed, normalised mu of each subset (0: dropped)
    mu = np.empty(kp1)
    vals = np.empty(q)
    norms = np.empty(kp1)
    col = np.empty(max(k, 1))
    targets = np.empty((n, r))
    tights = np.empty((n, r), np.bool_)
    target = np.empty(r)
    tight = np.empty(r, np.bool_)
    for s in range(q):  # np.empty and loops, not np.zeros / np.full: module docstring
        for a in range(kp1):
            mus[s, a] = 0.0
    for j in range(r):
        target[j] = 0.0
    A = np.empty((r, k))  # the tight rows' equations (lstsq_min_norm reads the first m)
    rhs = np.empty(r)
    Y = np.empty((r, 3))
    rnorm = np.empty(r)
    if k == 3:
        pairs, start, tri = _triple_index(r, subsets)
        det = np.empty(max(start[-1], 1))
    else:
        pairs = np.empty((0, 2), np.int64)
        start = np.empty(1, np.int64)
        start[0] = 0
        tri = np.empty((0, 4), np.int64)
        det = np.empty(1)
    for i in range(n):
        t[i] = 0.0
        ok[i] = False
        for cc in range(k):
            y[i, cc] = 0.0
        for j in range(r):
            targets[i, j] = 0.0
            tights[i, j] = False
        for cc in range(k):  # column scales (the drop test is relative to unit columns)
            acc = 0.0
            for j in range(r):
                acc += Py[i, j, cc] * Py[i, j, cc]
            col[cc] = max(np.sqrt(acc), 1e-300)
        best = -1.0
        if k == 3:  # the C(r, 3) determinants once, each circuit's cofactors read from them
            for j in range(r):
                acc = 0.0
                for cc in range(3):
                    Y[j, cc] = Py[i, j, cc] / col[cc]
                    acc += Y[j, cc] * Y[j, cc]
                rnorm[j] = np.sqrt(acc)
            _triples(Y, pairs, start, det)
        for s in range(q):
            vals[s] = -1.0
            if k == 3:
                big = _circuit3(det, tri, rnorm, subsets, s, mu)
            else:
                big = _circuit(Py, i, subsets[s], col, M, scratch, norms, mu)
            if big == 0.0:
                continue
            v = 0.0
            for a in range(kp1):
                mus[s, a] = mu[a] if abs(mu[a]) > DROP_TOL * big else 0.0
                v += mus[s, a] * c[i, subsets[s, a]]
            if v < 0:
                for a in range(kp1):
                    mus[s, a] = -mus[s, a]
            vals[s] = abs(v)
            best = max(best, abs(v))
        if best < 0:
            continue
        t[i] = best
        for j in range(r):
            tight[j] = False
        for s in range(q):
            if vals[s] >= best * (1.0 - 1e-9) - 1e-15:
                for a in range(kp1):
                    if mus[s, a] != 0.0:
                        row = subsets[s, a]
                        tight[row] = True
                        target[row] = best if mus[s, a] > 0 else -best
        m = int(np.int64(0))  # not a literal 0: lstsq_min_norm compiled once, module docstring
        for j in range(r):
            if tight[j]:
                for cc in range(k):
                    A[m, cc] = Py[i, j, cc]
                rhs[m] = target[j] - c[i, j]
                m += 1
        sol = lstsq_min_norm(A, rhs, m)
        worst = 0.0
        for j in range(r):
            val = c[i, j]
            for cc in range(k):
                val += Py[i, j, cc] * sol[cc]
            worst = max(worst, abs(val))
        for cc in range(k):  # loops, not slices: compile time, module docstring
            y[i, cc] = sol[cc]
        ok[i] = worst <= best * (1.0 + 1e-9) + 1e-12
        for j in range(r):
            tights[i, j] = tight[j]
            targets[i, j] = target[j]
    return t, y, ok, tights, targets


# --- the fused projection: circuits and pruning in one pass per sample ------------------------

HADAMARD_CAP = 6.0  # > 3^(3/2): the largest product of three row norms of a unit-column (r, 3) block
RANK_SCREEN = 3.0  # sqrt(det Py^T Py) > RANK_SCREEN * RANK_TOL certifies rank 3 (see _triples)


@inner
def _triple_index(r: int, subsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For k = 3: the (a < b < c) triples of r rows grouped by their pair (b, c): pairs (p, 2),
    for each pair the first triple start (p + 1) (triple t of pair p is (a, b, c), a = t -
    start[p]), and for each 4-subset (a, b, c, d) the triples of its four cofactors
    tri (q, 4): (b, c, d), (a, c, d), (a, b, d), (a, b, c)."""
    npair = r * (r - 1) // 2
    pairs = np.empty((npair, 2), np.int64)
    start = np.empty(npair + 1, np.int64)
    idx3 = np.empty(r * r * r, np.int64)  # triple (a, b, c) at (a r + b) r + c
    for a in range(r * r * r):
        idx3[a] = -1
    p, t = 0, 0
    for b in range(r):
        for c in range(b + 1, r):
            pairs[p, 0], pairs[p, 1] = b, c
            start[p] = t
            for a in range(b):
                idx3[(a * r + b) * r + c] = t
                t += 1
            p += 1
    start[npair] = t
    q = subsets.shape[0]
    tri = np.empty((q, 4), np.int64)
    for s in range(q):
        a, b, c, d = subsets[s, 0], subsets[s, 1], subsets[s, 2], subsets[s, 3]
        tri[s, 0], tri[s, 1] = idx3[(b * r + c) * r + d], idx3[(a * r + c) * r + d]
        tri[s, 2], tri[s, 3] = idx3[(a * r + b) * r + d], idx3[(a * r + b) * r + c]
    return pairs, start, tri


@inner
def _triples(Y: np.ndarray, pairs: np.ndarray, start: np.ndarray, det: np.ndarray) -> float:
    """det[t] = det(Y[a], Y[b], Y[c]) for every triple (the same arithmetic as _det3: the cross
    product b x c once per pair, dotted with each a < b). Returns sum det^2 = det(Y^T Y)
    (Cauchy-Binet). With unit columns, sum sv^2 = 3 bounds sv_1 <= sqrt(3) and sv_1 sv_2 <= 3/2,
    so sv_3 / sv_1 >= sqrt(det Y^T Y) / 2.6: above RANK_SCREEN * RANK_TOL the rank is certified
    (each det is exact to ~1e-16 absolute, far below the 3e-9 at stake)."""
    gram = 0.0
    for p in range(pairs.shape[0]):
        b, c = pairs[p, 0], pairs[p, 1]
        x0 = Y[b, 1] * Y[c, 2] - Y[b, 2] * Y[c, 1]
        x1 = Y[b, 0] * Y[c, 2] - Y[b, 2] * Y[c, 0]
        x2 = Y[b, 0] * Y[c, 1] - Y[b, 1] * Y[c, 0]
        t = start[p]
        for a in range(b):
            v = Y[a, 0] * x0 - Y[a, 1] * x1 + Y[a, 2] * x2
            det[t] = v
            gram += v * v
            t += 1
    return gram


@inner
def _cuts(a0: float, a1: float, b: float, worst: float, vmax: float) -> bool:
    """edge_rows' test of a z <= b, a != 0, whose largest a z - b over the vertices is `worst`
    (<= 0: holds at every vertex, and the test is false too)."""
    if not worst > 0.0:
        return False
    scale = np.sqrt(a0 * a0 + a1 * a1) + abs(b)
    return scale >= 1e-300 and worst / scale / (1.0 + vmax) > CLIP_TOL


@inner
def _bbox(V: np.ndarray, m: int) -> tuple[float, float, float, float]:
    """(u_min, u_max, x_min, x_max) of the vertices V[:m]."""
    u0, u1, x0, x1 = np.inf, -np.inf, np.inf, -np.inf
    for v in range(m):
        u0, u1 = min(u0, V[v, 0]), max(u1, V[v, 0])
        x0, x1 = min(x0, V[v, 1]), max(x1, V[v, 1])
    return u0, u1, x0, x1


@kernel
def project_polygons(P: np.ndarray, p0: np.ndarray, hi: np.ndarray, used: np.ndarray,
                     free: np.ndarray, subsets: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The polygons of projection.project in one pass per sample: circuit_strips, edge_rows and
    the gather fused, with the same arithmetic (the same rows, bit for bit).

    P (n, r, 2 + k), p0 (n, r), hi (r,) the raw rows; `used` the rows with y (their
    4-subsets `subsets`, sorted by their largest row), `free` those without (their own strips,
    offered last). k = 3 only (the pair; projection.project takes the two-pass kernels for
    other k): the C(r, 3) triple determinants are made once per sample and each circuit's four
    cofactors read from them. Each strip is offered to the clipped box as soon as it is made,
    so the torque-only subsets shrink the polygon first and most later strips are only tested
    against the polygon's bounding box.

    Returns F (n, m, 2), g (n, m), count (n,) as projection.Polygons holds them (an empty
    polygon is the single row 0 <= -1), and unsure (n,): samples whose rank of the unit-column
    y-block the screen of _triples does not certify: the caller decides them with the SVD
    (RANK_TOL)."""
    n = P.shape[0]
    r, nf = used.size, free.size
    q, kp1 = subsets.shape
    k = 3
    if kp1 != 4 or P.shape[2] != 5:
        raise ValueError("project_polygons: k = 3 only (4-subsets of the rows, 5 columns)")
    cap = 2 * q + 2 * nf + 8
    pairs, start, tri = _triple_index(r, subsets)
    det = np.empty(max(start[-1], 1))
    Pu, Px, d0 = np.empty(r), np.empty(r), np.empty(r)
    Y = np.empty((r, k))
    norms = np.empty(r)
    col = np.empty(k)
    SU, SX, SD = np.empty(q + nf), np.empty(q + nf), np.empty(q + nf)
    mu = np.empty(4)
    V, W = np.empty((cap, 2)), np.empty((cap, 2))
    L, WL = np.empty(cap, np.int64), np.empty(cap, np.int64)
    new = np.empty(cap, np.int64)
    seen = np.empty(cap, np.int64)
    width = 16
    EF = np.empty((n, width, 2))  # the edge rows; entries past count[i] are never read
    Eg = np.empty((n, width))
    count = np.empty(n, np.int64)  # every sample sets its count and unsure
    unsure = np.empty(n, np.bool_)
    for i in range(n):
        for a in range(r):  # the rows scaled by their bounds, the y columns to unit size
            j = used[a]
            Pu[a], Px[a], d0[a] = P[i, j, 0] / hi[j], P[i, j, 1] / hi[j], p0[i, j] / hi[j]
        for c in range(k):
            acc = 0.0
            for a in range(r):
                v = P[i, used[a], 2 + c] / hi[used[a]]
                acc += v * v
            col[c] = max(np.sqrt(acc), 1e-300)
        for a in range(r):
            acc = 0.0
            for c in range(k):
                Y[a, c] = P[i, used[a], 2 + c] / hi[used[a]] / col[c]
                acc += Y[a, c] * Y[a, c]
            norms[a] = np.sqrt(acc)
        unsure[i] = not np.sqrt(_triples(Y, pairs, start, det)) > RANK_SCREEN * RANK_TOL
        V[0, 0], V[0, 1], V[1, 0], V[1, 1] = -BOX, -BOX, BOX, -BOX
        V[2, 0], V[2, 1], V[3, 0], V[3, 1] = BOX, BOX, -BOX, BOX
        L[0], L[1], L[2], L[3] = -1, -1, -1, -1
        m = 4
        u0, u1, x0, x1 = -BOX, BOX, -BOX, BOX  # the polygon's bounding box
        vmax = BOX
        eps_min = np.inf  # the smallest eps of the short-edge tests so far (the box's edges: long)
        for s in range(q + nf):
            if s >= q:  # rows without y: half-planes as they are, after all the circuits
                j = free[s - q]
                cu, cx, d = P[i, j, 0] / hi[j], P[i, j, 1] / hi[j], p0[i, j] / hi[j]
            else:
                # _circuit's arithmetic on the triple table
                big, e = 0.0, 0.0
                for a in range(4):
                    v = det[tri[s, a]]
                    mu[a] = -v if a % 2 else v
                    big = max(big, abs(mu[a]))
                    e += abs(mu[a])
                # Hadamard's bound is below HADAMARD_CAP (unit columns: every row norm is
                # at most sqrt(3) + round-off), so a cofactor above DROP_TOL * HADAMARD_CAP
                # passes the drop test without it
                if not big > DROP_TOL * HADAMARD_CAP:
                    had = 0.0
                    for a in range(4):
                        prod = 1.0
                        for b in range(4):
                            if b != a:
                                prod *= norms[subsets[s, b]]
                        had = max(had, prod)
                    if not big > DROP_TOL * had:
                        continue
                for a in range(4):
                    mu[a] /= e
                cu, cx, d = 0.0, 0.0, 0.0
                for a in range(4):
                    row = subsets[s, a]
                    w = mu[a]
                    cu += w * Pu[row]
                    cx += w * Px[row]
                    d += w * d0[row]
            SU[s], SX[s], SD[s] = cu, cx, d
            # Rows 2 s (cu u + cx x <= 1 - d) and 2 s + 1 (-cu u - cx x <= 1 + d) in that order,
            # as edge_rows offers them. The bounding box's corners bound cu u + cx x over the
            # vertices exactly (rounding is monotone), so a strip clear of the box is passed
            # without visiting the vertices.
            b1, b2 = 1.0 - d, 1.0 + d
            if cu == 0.0 and cx == 0.0:  # a constant row: 0 <= 1 -/+ d
                if (abs(b1) >= 1e-300 and b1 < 0.0) or (abs(b2) >= 1e-300 and b2 < 0.0):
                    m = 0
                    break
                continue
            top = cu * (u1 if cu >= 0.0 else u0) + cx * (x1 if cx >= 0.0 else x0)
            bot = cu * (u0 if cu >= 0.0 else u1) + cx * (x0 if cx >= 0.0 else x1)
            if not (top - b1 > 0.0 or -bot - b2 > 0.0):
                continue
            hi_v, lo_v = -np.inf, np.inf
            for v in range(m):
                val = cu * V[v, 0] + cx * V[v, 1]
                hi_v = max(hi_v, val)
                lo_v = min(lo_v, val)
            for side in range(2):
                if side == 0:
                    a0, a1, b, worst, label = cu, cx, b1, hi_v - b1, 2 * s
                else:
                    a0, a1, b, worst, label = -cu, -cx, b2, -lo_v - b2, 2 * s + 1
                if not _cuts(a0, a1, b, worst, vmax):
                    continue
                # _clip_labelled (the same arithmetic, each vertex's slack computed once)
                # into W, the crossing points marked new
                s1 = b - a0 * V[0, 0] - a1 * V[0, 1]
                in1 = s1 >= -CLIP_TOL * (abs(b) + abs(a0 * V[0, 0]) + abs(a1 * V[0, 1]))
                s_first, in_first = s1, in1
                out, nnew = int(np.int64(0)), int(np.int64(0))  # not literal 0s: compile time, module doc
                for v in range(m):
                    s0, in0 = s1, in1
                    w = v + 1 if v + 1 < m else 0
                    if w == 0:
                        s1, in1 = s_first, in_first
                    else:
                        s1 = b - a0 * V[w, 0] - a1 * V[w, 1]
                        in1 = s1 >= -CLIP_TOL * (abs(b) + abs(a0 * V[w, 0]) + abs(a1 * V[w, 1]))
                    if in0:
                        W[out, 0], W[out, 1] = V[v, 0], V[v, 1]
                        WL[out] = L[v]
                        out += 1
                    if in0 != in1:
                        den = s0 - s1
                        t = min(max(s0 / den if den != 0.0 else 0.0, 0.0), 1.0)
                        W[out, 0] = V[v, 0] + t * (V[w, 0] - V[v, 0])
                        W[out, 1] = V[v, 1] + t * (V[w, 1] - V[v, 1])
                        WL[out] = label if in0 else L[v]
                        new[nnew] = out
                        nnew += 1
                        out += 1
                # _drop_short_edges: an edge between two old vertices passed that test before
                # with an eps at least this one (eps_min), so only edges at a crossing point
                # can fail it; when none does the drop copies W as it is: swap the buffers.
                eps = CLIP_TOL * (1.0 + vmax)
                short = eps > eps_min or out == 0
                if not short and out > 1:
                    for a in range(nnew):
                        j = new[a]
                        for v in (j - 1 if j > 0 else out - 1, j):
                            w = v + 1 if v + 1 < out else 0
                            if abs(W[w, 0] - W[v, 0]) <= eps and abs(W[w, 1] - W[v, 1]) <= eps:
                                short = True
                eps_min = min(eps_min, eps)
                if short:
                    m = _drop_short_edges(W, WL, out, V, L, eps)
                    if m == 0:
                        break
                    u0, u1, x0, x1 = _bbox(V, m)
                    lo_v = np.inf
                    for v in range(m):
                        lo_v = min(lo_v, cu * V[v, 0] + cx * V[v, 1])
                else:  # copy back, the bounding box and the lower side's extreme on the way
                    u0, u1, x0, x1, lo_v = np.inf, -np.inf, np.inf, -np.inf, np.inf
                    for v in range(out):
                        wu, wx = W[v, 0], W[v, 1]
                        V[v, 0], V[v, 1], L[v] = wu, wx, WL[v]
                        u0, u1, x0, x1 = min(u0, wu), max(u1, wu), min(x0, wx), max(x1, wx)
                        lo_v = min(lo_v, cu * wu + cx * wx)
                    m = out
                vmax = max(-u0, u1, -x0, x1)
            if m == 0:
                break
        if m == 0:  # empty polygon: 0 <= -1
            EF[i, 0, 0], EF[i, 0, 1], Eg[i, 0] = 0.0, 0.0, -1.0
            count[i] = 1
            continue
        # as edge_rows: an edge shorter than EDGE_TOL of the polygon's size is a vertex
        u0, u1, x0, x1 = _bbox(V, m)
        vmax = max(-u0, u1, -x0, x1)
        for v in range(m):
            w = v + 1 if v + 1 < m else 0
            if m > 2 and np.hypot(V[w, 0] - V[v, 0], V[w, 1] - V[v, 1]) <= EDGE_TOL * (1.0 + vmax):
                L[v] = -1
        for v in range(m):  # the labels sorted (insertion: a few dozen at most; np.sort compiles slowly)
            lab = L[v]
            a = v
            while a > 0 and seen[a - 1] > lab:
                seen[a] = seen[a - 1]
                a -= 1
            seen[a] = lab
        c = 0
        last = -1
        for v in range(m):
            lab = seen[v]
            if lab >= 0 and lab != last:
                if c == width:  # grow the output (loops, not slices: they compile faster)
                    EF2, Eg2 = np.empty((n, 2 * width, 2)), np.empty((n, 2 * width))
                    for i2 in range(n):
                        for c2 in range(width):
                            EF2[i2, c2, 0], EF2[i2, c2, 1] = EF[i2, c2, 0], EF[i2, c2, 1]
                            Eg2[i2, c2] = Eg[i2, c2]
                    EF, Eg = EF2, Eg2
                    width *= 2
                st = lab // 2
                if lab % 2 == 0:
                    EF[i, c, 0], EF[i, c, 1], Eg[i, c] = SU[st], SX[st], 1.0 - SD[st]
                else:
                    EF[i, c, 0], EF[i, c, 1], Eg[i, c] = -SU[st], -SX[st], 1.0 + SD[st]
                last = lab
                c += 1
        count[i] = c
    m_out = 1
    for i in range(n):
        m_out = max(m_out, count[i])
    F = np.empty((n, m_out, 2))
    g = np.empty((n, m_out))
    for i in range(n):  # past count[i]: the rows 0 <= 1
        for c in range(m_out):
            if c < count[i]:
                F[i, c, 0], F[i, c, 1], g[i, c] = EF[i, c, 0], EF[i, c, 1], Eg[i, c]
            else:
                F[i, c, 0], F[i, c, 1], g[i, c] = 0.0, 0.0, 1.0
    return F, g, count, unsure


@kernel
def y_free_rows(P: np.ndarray) -> np.ndarray:
    """Rows (r,) of P (n, r, 2 + k) whose y-part is 0 at every sample (joint limits)."""
    n, r, nz = P.shape
    free = np.empty(r, np.bool_)
    for j in range(r):
        free[j] = True
    for i in range(n):
        for j in range(r):
            if free[j]:
                for c in range(2, nz):
                    if P[i, j, c] != 0.0:
                        free[j] = False
    return free


@kernel
def rank_unsure(Py: np.ndarray) -> np.ndarray:
    """Samples of Py (n, r, k), unit columns, whose rank k the screen of _triples does not
    certify (every sample for k not 3): the SVD decides those."""
    n, r, k = Py.shape
    unsure = np.empty(n, np.bool_)
    for i in range(n):
        unsure[i] = True
    if k != 3:
        return unsure
    pairs, start, _ = _triple_index(r, np.empty((0, 4), np.int64))
    det = np.empty(max(start[-1], 1))
    Y = np.empty((r, 3))
    for i in range(n):
        for a in range(r):  # loops, not a slice: compile time, module docstring
            for c in range(3):
                Y[a, c] = Py[i, a, c]
        unsure[i] = not np.sqrt(_triples(Y, pairs, start, det)) > RANK_SCREEN * RANK_TOL
    return unsure

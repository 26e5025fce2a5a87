"""Compiled (numba) support LPs of the pair's projection (planning/projection_lp.py).

One support LP, max d . (u, x) over the lifted set {z = (u, x, y): -1 <= Pn z + p0n <= 1,
|u| <= box, 0 <= x <= x_cap}, written as G z <= h with M = 2 r + 4 one-sided rows, solved by
the dual simplex on vertices (n = 2 + k active rows, k = 6 for the Panda pair): it starts from
a basis that is always dual feasible (the box row of u and of x on the side of d, their
multipliers d's components, and k rows whose y-blocks are independent, multipliers 0), lets
the most violated row enter, the ratio test on the multipliers choose the leaving row, until
no row is violated. Bland's rule (smallest indices) after BLAND_AFTER pivots: no cycling.

The answer is a vertex with its multipliers, so the kernel certifies it itself: every row
within FEAS_TOL (rows scaled to their bounds, relative to 1 + |h|) and every multiplier
>= -DUAL_TOL (c = B^T lambda holds by construction: primal and dual feasible, complementary).
An empty set is proven by Farkas: the entering row q violated by more than EMPTY_TOL and
g_q = B^T alpha with every alpha_i <= 0, so w = (1 at q, -alpha on the basis) >= 0 has
w^T G = 0 and w^T h = h_q - g_q . z < 0 (status EMPTY). What it cannot certify (a singular
basis, a doubtful emptiness, no end within MAX_PIVOTS) is returned with status FAILED and goes
to the certified LPs of planning/lp.py: the kernel speeds the projection up, it never decides
an answer that is not proven.
"""

from __future__ import annotations

import numpy as np

from torus_bench.jit import inner, kernel

OK = 0
FAILED = 1
EMPTY = 2  # the lifted set is empty, proven by a Farkas combination of the rows
MAX_PIVOTS = 200  # ~10 on the Panda pair's LPs; more means degenerate cycling or round-off
BLAND_AFTER = 50
FEAS_TOL = 1e-10  # scaled rows (bounds 1): the vertex's worst violation, relative to 1 + |h|
DUAL_TOL = 1e-12  # multipliers of a unit cost
# An empty set is proven only when the row the Farkas combination holds is violated by more
# than this (relative to 1 + |h|, rows scaled to their bounds): 1e-7 is planning/lp.py's
# feasibility tolerance; what lies between FEAS_TOL and this goes to the certified LPs.
EMPTY_TOL = 1e-7
PIVOT_TOL = 1e-12  # relative to the largest |entry|: smaller ratio-test entries are zero
SINGULAR = 1e-13  # LU pivot relative to the row's scale: a singular basis


@inner
def _lu(B: np.ndarray, LU: np.ndarray, piv: np.ndarray) -> bool:
    """LU = the factors of B with partial pivoting (rows swapped as piv); False if singular."""
    n = B.shape[0]
    scale = 0.0
    for i in range(n):
        piv[i] = i
        for j in range(n):
            LU[i, j] = B[i, j]
            scale = max(scale, abs(B[i, j]))
    if scale == 0.0:
        return False
    for col in range(n):
        p = col
        for i in range(col + 1, n):
            if abs(LU[i, col]) > abs(LU[p, col]):
                p = i
        if abs(LU[p, col]) <= SINGULAR * scale:
            return False
        if p != col:
            for j in range(n):
                LU[col, j], LU[p, j] = LU[p, j], LU[col, j]
            piv[col], piv[p] = piv[p], piv[col]
        for i in range(col + 1, n):
            f = LU[i, col] / LU[col, col]
            LU[i, col] = f
            for j in range(col + 1, n):
                LU[i, j] -= f * LU[col, j]
    return True


@inner
def _solve(LU: np.ndarray, piv: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = B^-1 b from _lu's factors (P B = L U)."""
    n = LU.shape[0]
    for i in range(n):
        s = b[piv[i]]
        for j in range(i):
            s -= LU[i, j] * out[j]
        out[i] = s
    for i in range(n - 1, -1, -1):
        s = out[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * out[j]
        out[i] = s / LU[i, i]


@inner
def _solve_t(LU: np.ndarray, piv: np.ndarray, c: np.ndarray, out: np.ndarray,
             tmp: np.ndarray) -> None:
    """out = B^-T c from _lu's factors (B^T = U^T L^T P)."""
    n = LU.shape[0]
    for i in range(n):  # U^T w = c
        s = c[i]
        for j in range(i):
            s -= LU[j, i] * tmp[j]
        tmp[i] = s / LU[i, i]
    for i in range(n - 1, -1, -1):  # L^T v = w
        s = tmp[i]
        for j in range(i + 1, n):
            s -= LU[j, i] * tmp[j]
        tmp[i] = s
    for i in range(n):  # out = P^T v
        out[piv[i]] = tmp[i]


@inner
def _y_basis(Py: np.ndarray, chosen: np.ndarray) -> bool:
    """k rows of Py (r, k) with independent y-blocks (greedy pivoted Gram-Schmidt) into
    chosen; False when Py has rank < k."""
    r, k = Py.shape
    R = Py.copy()
    scale = 0.0
    for i in range(r):
        for j in range(k):
            scale = max(scale, abs(R[i, j]))
    if scale == 0.0:
        return k == 0
    used = np.empty(r, np.bool_)  # np.empty and loops, not np.zeros / np.full: compile time
    for i in range(r):  # (planning/kernels.py's docstring)
        used[i] = False
    for step in range(k):
        best, bi = 0.0, -1
        for i in range(r):
            if used[i]:
                continue
            s = 0.0
            for j in range(k):
                s += R[i, j] * R[i, j]
            if s > best:
                best, bi = s, i
        if bi < 0 or np.sqrt(best) <= 1e-9 * scale:
            return False
        used[bi] = True
        chosen[step] = bi
        nb = np.sqrt(best)
        for i in range(r):
            if used[i]:
                continue
            dot = 0.0
            for j in range(k):
                dot += R[i, j] * R[bi, j]
            f = dot / (nb * nb)
            for j in range(k):
                R[i, j] -= f * R[bi, j]
    return True


@inner
def support_lp(G: np.ndarray, h: np.ndarray, norm: np.ndarray, c: np.ndarray, W: np.ndarray,
               z: np.ndarray) -> tuple[int, int]:
    """max c . z s.t. G z <= h by the dual simplex from the dual-feasible basis W (n,) (row
    indices, modified in place); z (n,) receives the vertex. Returns (status, pivots).
    norm: the rows' norms (violations are compared per unit normal)."""
    M, n = G.shape
    B = np.empty((n, n))
    LU = np.empty((n, n))
    piv = np.empty(n, np.int64)
    hw = np.empty(n)
    lam = np.empty(n)
    alpha = np.empty(n)
    tmp = np.empty(n)
    inW = np.empty(M, np.bool_)
    for i in range(M):
        inW[i] = False
    for i in range(n):
        inW[W[i]] = True
    for it in range(MAX_PIVOTS + 1):
        for i in range(n):
            hw[i] = h[W[i]]
            for j in range(n):
                B[i, j] = G[W[i], j]
        if not _lu(B, LU, piv):
            return FAILED, it
        _solve(LU, piv, hw, z)
        _solve_t(LU, piv, c, lam, tmp)
        bland = it >= BLAND_AFTER
        q, worst = -1, 0.0
        for i in range(M):
            if inW[i] or norm[i] == 0.0:
                continue
            s = -h[i]
            for j in range(n):
                s += G[i, j] * z[j]
            v = s / norm[i]
            if v > FEAS_TOL * (1.0 + abs(h[i]) / norm[i]):
                if bland:
                    q = i
                    break
                if v > worst:
                    q, worst = i, v
        if q < 0:  # primal feasible: optimal if the multipliers are (they start so)
            for i in range(n):
                if lam[i] < -DUAL_TOL:
                    return FAILED, it
            return OK, it
        if it == MAX_PIVOTS:
            return FAILED, it
        _solve_t(LU, piv, G[q], alpha, tmp)
        amax = 0.0
        for i in range(n):
            amax = max(amax, abs(alpha[i]))
        p, best = -1, np.inf
        for i in range(n):
            if alpha[i] > PIVOT_TOL * amax:
                ratio = max(lam[i], 0.0) / alpha[i]
                if p < 0 or ratio < best - 1e-15 * (1.0 + best):
                    p, best = i, ratio
                elif ratio <= best + 1e-15 * (1.0 + best):
                    if (bland and W[i] < W[p]) or (not bland and alpha[i] > alpha[p]):
                        p, best = i, ratio
        if p < 0:  # no multiplier limits the entering row: empty, if Farkas proves it
            for i in range(n):
                if alpha[i] > 0.0:
                    return FAILED, it
            excess = -h[q]
            for j in range(n):
                excess += G[q, j] * z[j]
            if excess > EMPTY_TOL * (1.0 + abs(h[q])):
                return EMPTY, it
            return FAILED, it
        inW[W[p]] = False
        W[p] = q
        inW[q] = True
    return FAILED, MAX_PIVOTS


@kernel
def support_batch(Pn: np.ndarray, p0n: np.ndarray, idx: np.ndarray, D: np.ndarray,
                  box: float, x_cap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The support LPs (sample idx[i], unit normal D[i]) of the lifted sets -1 <= Pn z + p0n
    <= 1 (n_samples, r, nz) within |u| <= box, 0 <= x <= x_cap: (points (K, nz), status (K,),
    pivots (K,)). A sample's G, h and start rows are made once for its consecutive requests."""
    K = idx.size
    _, r, nz = Pn.shape
    k = nz - 2
    M = 2 * r + 4
    points = np.empty((K, nz))  # np.empty and loops, not np.zeros / np.full: compile time
    status = np.empty(K, np.int64)
    pivots = np.empty(K, np.int64)
    for t in range(K):
        status[t], pivots[t] = FAILED, 0
        for col in range(nz):
            points[t, col] = 0.0
    G = np.empty((M, nz))  # a sample's rows are all written before its first LP
    h = np.empty(M)
    norm = np.empty(M)
    chosen = np.empty(k, np.int64)
    W = np.empty(nz, np.int64)
    c = np.empty(nz)
    z = np.empty(nz)
    for col in range(nz):
        W[col], z[col] = 0, 0.0
    current, has_basis = -1, False
    for t in range(K):
        j = idx[t]
        if j != current:
            current = j
            for i in range(r):
                s = 0.0
                for col in range(nz):
                    G[i, col] = Pn[j, i, col]
                    G[r + i, col] = -Pn[j, i, col]
                    s += Pn[j, i, col] * Pn[j, i, col]
                h[i] = 1.0 - p0n[j, i]
                h[r + i] = 1.0 + p0n[j, i]
                norm[i] = norm[r + i] = np.sqrt(s)
            for i in range(4):
                for col in range(nz):
                    G[2 * r + i, col] = 0.0
                norm[2 * r + i] = 1.0
            G[2 * r, 0], h[2 * r] = 1.0, box  # u <= box
            G[2 * r + 1, 0], h[2 * r + 1] = -1.0, box  # -u <= box
            G[2 * r + 2, 1], h[2 * r + 2] = 1.0, x_cap  # x <= x_cap
            G[2 * r + 3, 1], h[2 * r + 3] = -1.0, 0.0  # -x <= 0
            has_basis = _y_basis(np.ascontiguousarray(Pn[j, :, 2:]), chosen)
        if not has_basis:
            continue
        for col in range(nz):
            c[col] = 0.0
        c[0], c[1] = D[t, 0], D[t, 1]
        W[0] = 2 * r if D[t, 0] >= 0.0 else 2 * r + 1
        W[1] = 2 * r + 2 if D[t, 1] >= 0.0 else 2 * r + 3
        for i in range(k):
            W[2 + i] = chosen[i]
        st, piv = support_lp(G, h, norm, c, W, z)
        status[t], pivots[t] = st, piv
        if st == OK:
            for col in range(nz):
                points[t, col] = z[col]
    return points, status, pivots

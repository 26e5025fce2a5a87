"""The fine check's minimax LPs by the compiled dual simplex of support_kernels.py, certified,
with ProxSuite / HiGHS (planners.base.minimax_ratios) where the kernel cannot certify.

Per sample, min over (y, t) of t s.t. -t <= c + Cy y <= t (r rows with y, k = 6 on the Panda
pair): as max c' z over z = (y, t) with G z <= h, G = [[Cy, -1], [-Cy, -1]], h = [-c, c]. The
start basis is always dual feasible: both sides of one row i (their multipliers 1/2 and 1/2 sum
to the cost (0, -1)) and k - 1 more rows whose y-blocks are independent with Cy_i (support_kernels
._y_basis; multipliers 0); it is nonsingular, the two sides of row i spanning (Cy_i, 0) and
(0, 1). support_lp ends only at a vertex within FEAS_TOL of every row with every multiplier
>= -DUAL_TOL: primal and dual feasible, complementary, so optimal (a certified answer, tighter
than the check's CHECK_GAP of 1e-6). What it cannot certify (a rank-deficient Cy, a singular
basis, MAX_PIVOTS) goes to minimax_ratios. The t returned is the one the returned y attains
(max |c + Cy y|, recomputed), as minimax_ratios' contract.
"""

from __future__ import annotations

import numpy as np

from torus_bench.jit import kernel
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.planners.base import minimax_ratios
from torus_bench.planning.support_kernels import FAILED, OK, _y_basis, support_lp


@kernel
def minimax_batch(Cy: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """min_y max_i |c[j, i] + Cy[j, i] . y| per sample j (Cy (n, r, k), c (n, r)): (y (n, k),
    status (n,): OK or FAILED, pivots (n,))."""
    n, r, k = Cy.shape
    nz = k + 1
    M = 2 * r
    y = np.empty((n, k))  # np.empty and loops, not np.zeros / np.full: compile time
    status = np.empty(n, np.int64)  # (planning/kernels.py's docstring)
    pivots = np.empty(n, np.int64)
    for j in range(n):
        status[j], pivots[j] = FAILED, 0
        for col in range(k):
            y[j, col] = 0.0
    G = np.empty((M, nz))  # a sample's rows are all written before its LP
    h = np.empty(M)
    norm = np.empty(M)
    chosen = np.empty(k, np.int64)
    W = np.empty(nz, np.int64)
    cost = np.empty(nz)
    z = np.empty(nz)
    for col in range(nz):
        W[col], cost[col], z[col] = 0, 0.0, 0.0
    cost[k] = -1.0  # max -t
    for j in range(n):
        for i in range(r):
            s = 1.0
            for col in range(k):
                G[i, col] = Cy[j, i, col]
                G[r + i, col] = -Cy[j, i, col]
                s += Cy[j, i, col] * Cy[j, i, col]
            G[i, k] = G[r + i, k] = -1.0
            h[i] = -c[j, i]
            h[r + i] = c[j, i]
            norm[i] = norm[r + i] = np.sqrt(s)
        if not _y_basis(np.ascontiguousarray(Cy[j]), chosen):
            continue
        W[0], W[1] = chosen[0], r + chosen[0]
        for i in range(1, k):
            W[1 + i] = chosen[i]
        st, piv = support_lp(G, h, norm, cost, W, z)
        status[j], pivots[j] = st, piv
        if st == OK:
            for col in range(k):
                y[j, col] = z[col]
    return y, status, pivots


def minimax_certified(Cp: np.ndarray, up: np.ndarray, fixed: np.ndarray, solver: LPSolver,
                      gap_tol: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """minimax_ratios' (t, y) (the same arguments: scaled rows Cp (n, r, 2 + k), up (n, r),
    (u, x) in fixed (n, 2)) by the compiled kernel, and by minimax_ratios (to `gap_tol`) at the
    samples it does not certify; the third value: how many those were."""
    n, r, nz = Cp.shape
    if nz == 2:
        t, y = minimax_ratios(Cp, up, fixed, solver, gap_tol)
        return t, y, 0
    c = np.einsum("nrk,nk->nr", Cp[:, :, :2], fixed) + (1.0 - up)
    Cy = np.ascontiguousarray(Cp[:, :, 2:])
    y, status, _ = minimax_batch(Cy, np.ascontiguousarray(c))
    open_ = np.flatnonzero(status != OK)
    if open_.size:
        _, y[open_] = minimax_ratios(Cp[open_], up[open_], fixed[open_], solver, gap_tol)
    t = np.max(np.abs(c + np.einsum("nrk,nk->nr", Cy, y)), axis=1)
    return t, y, int(open_.size)

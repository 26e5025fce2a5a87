"""Small dense LPs with ProxSuite, checked: a status code alone never decides feasibility.

    minimise c^T z   subject to   l <= C z <= u,   lb <= z <= ub

ProxSuite (H = 0) solves these fast, but its infeasibility verdict is unreliable (measured:
with eps_primal_inf = 1e-4, 180 of 500 feasible path LPs came back infeasible; docs/planners.md,
"LPs"). Every answer is verified (bounds and rows, to `feas_tol` scaled by the row's size);
a doubtful one is settled: a verdict "infeasible" by a phase-1 LP with slacks, which is always
feasible (infeasible iff its optimal slack sum is > tol); an answer that is not solved or not
certified, or a phase-1 answer that is itself doubtful, by scipy's HiGHS. `stats` counts how
often each path was taken (tests/test_lp.py forces each one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linprog

from torus_bench.errors import SolverError

INF = 1e20  # ProxSuite treats |bound| >= 1e20 as absent
MAX_ITER_IN = 60
CONSTANT_ROW = 1e-12  # rows are scaled to bounds of order 1: smaller coefficients are zero


@dataclass(frozen=True, slots=True)
class LP:
    """One LP: minimise c^T z subject to l <= C z <= u, lb <= z <= ub (|bound| >= INF: absent)."""

    c: np.ndarray  # (n,)
    C: np.ndarray  # (m, n)
    l: np.ndarray  # (m,)
    u: np.ndarray  # (m,)
    lb: np.ndarray  # (n,)
    ub: np.ndarray  # (n,)


@dataclass(frozen=True)
class LPBatch:
    """k independent LPs of one shape, stacked along the first axis (see LP)."""

    costs: np.ndarray  # (k, n)
    Cs: np.ndarray  # (k, m, n)
    ls: np.ndarray  # (k, m)
    us: np.ndarray  # (k, m)
    lbs: np.ndarray  # (k, n)
    ubs: np.ndarray  # (k, n)

    def problem(self, i: int) -> LP:
        """LP i of the batch (views, no copies)."""
        return LP(self.costs[i], self.Cs[i], self.ls[i], self.us[i], self.lbs[i], self.ubs[i])


@dataclass(frozen=True)
class LPResult:
    feasible: bool
    z: np.ndarray | None  # optimal point when feasible
    value: float  # c^T z, +inf when infeasible
    method: str  # "proxsuite", "phase1", "highs", "constant row"
    violation: float = 0.0  # worst scaled violation of the returned point

    @property
    def point(self) -> np.ndarray:
        """z of a feasible result; callers ask only after checking `feasible`."""
        assert self.z is not None, f"an infeasible LP ({self.method}) has no point"
        return self.z


@dataclass
class LPStats:
    solved: int = 0
    phase1: int = 0
    highs: int = 0
    infeasible: int = 0
    extra: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, int]:
        return {"proxsuite": self.solved, "phase1": self.phase1, "highs": self.highs,
                "infeasible": self.infeasible} | dict(self.extra)


def violation(C: np.ndarray, l: np.ndarray, u: np.ndarray, lb: np.ndarray, ub: np.ndarray,
              z: np.ndarray) -> float:
    """Worst absolute violation of rows and bounds (callers scale rows so bounds are O(1))."""
    r = C @ z
    worst = max(float(np.max(l - r, initial=0.0)), float(np.max(r - u, initial=0.0)))
    return max(worst, float(np.max(lb - z, initial=0.0)), float(np.max(z - ub, initial=0.0)))


class LPSolver:
    """Reuses one ProxSuite QP object per problem shape (n, n_in)."""

    def __init__(self, feas_tol: float = 1e-7, gap_tol: float = 1e-4, eps_abs: float = 1e-9,
                 max_iter: int = 200, rho: float = 1e-6) -> None:
        self.feas_tol = feas_tol
        self.gap_tol = gap_tol
        self.rho = rho
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self._qps: dict[tuple[int, int], Any] = {}  # proxqp.dense.QP objects (untyped)
        self._last_infeasible = False
        self.stats = LPStats()

    def configure(self, qp: Any) -> None:  # a proxqp.dense.QP (untyped)
        """The settings every QP object gets (single or in a batch)."""
        st = qp.settings
        st.eps_abs = self.eps_abs
        st.eps_rel = 0.0
        st.verbose = False
        st.max_iter = self.max_iter
        # inner iterations per outer one: a few of the grip-bounded LPs took 4000+ inner
        # iterations (0.1 s each); bounded, they end uncertified and HiGHS decides
        st.max_iter_in = MAX_ITER_IN
        st.default_rho = self.rho
        # the default 1e-4 called every pair LP infeasible; only answers decide (see above)
        st.eps_primal_inf = 1e-10
        st.eps_dual_inf = 1e-10

    def _qp(self, n: int, m: int) -> tuple[Any, bool]:
        from proxsuite import proxqp

        key = (n, m)
        qp = self._qps.get(key)
        fresh = qp is None
        if fresh:
            qp = proxqp.dense.QP(n, 0, m, True)
            self.configure(qp)
            self._qps[key] = qp
        return qp, fresh

    def _prox(self, c: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
        from proxsuite import proxqp

        n, m = C.shape[1], C.shape[0]
        qp, fresh = self._qp(n, m)
        if fresh:
            qp.init(np.zeros((n, n)), c, None, None, C, l, u, lb, ub)
        else:
            qp.update(g=c, C=C, l=l, u=u, l_box=lb, u_box=ub)
        qp.solve()
        warm = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        if fresh:
            # Consecutive LPs along a path are alike: starting from the previous answer halves
            # the iterations (14 -> 6 measured). Only after a first solve: before, it segfaults.
            qp.settings.initial_guess = warm
        elif qp.results.info.status != proxqp.PROXQP_SOLVED:
            # a poor start (the previous LP of this shape was another kind) can stall it: once
            # more from scratch, still far cheaper than HiGHS
            qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
            qp.settings.initial_guess = warm
        status = qp.results.info.status
        self._last_infeasible = status == proxqp.PROXQP_PRIMAL_INFEASIBLE
        return status == proxqp.PROXQP_SOLVED, np.array(qp.results.x), np.array(qp.results.z)

    def solve(self, c: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> LPResult:
        # A row with (near) zero coefficients is a constant: it decides feasibility by itself,
        # and left in, it stalled ProxSuite for seconds (an infeasible 2-variable LP, 8.6 s).
        flat = np.abs(C).max(axis=1) <= CONSTANT_ROW
        if flat.any():
            if np.any(l[flat] > self.feas_tol) or np.any(u[flat] < -self.feas_tol):
                self.stats.infeasible += 1
                return LPResult(False, None, float("inf"), "constant row")
            keep = ~flat
            C, l, u = C[keep], l[keep], u[keep]
        ok, z, dual = self._prox(c, C, l, u, lb, ub)
        return self._accept_or_settle(ok, z, dual, LP(c, C, l, u, lb, ub), self._last_infeasible)

    def certified(self, lp: LP, z: np.ndarray, dual: np.ndarray, gap_tol: float | None = None
                  ) -> float | None:
        """The violation of z when z is feasible and certified optimal by its multipliers.

        Weak duality: with c + C^T d_r + d_b = 0, every feasible point has c^T z >= D =
        -sum(d+ u + d- l) over rows and box, so c^T z - D bounds how far z is from optimal.
        Written with few numpy calls: it runs once per LP and, written naively, cost as much as
        the solve. NaN anywhere fails the `<=` tests.

        Args:
            lp: the LP z answers.
            z: ProxSuite's point.
            dual: its multipliers, rows first, then the box.
            gap_tol: the relative duality gap allowed (None: the solver's; inf: any feasible z).

        Returns:
            The worst violation of z (<= feas_tol), or None when z is not certified.
        """
        c, C, l, u, lb, ub = lp.c, lp.C, lp.l, lp.u, lp.lb, lp.ub
        r = C @ z
        viol = max((l - r).max(), (r - u).max(), (lb - z).max(), (z - ub).max(), 0.0)
        if not viol <= self.feas_tol:
            return None
        if gap_tol == float("inf"):  # the caller needs a feasible point, not the optimum
            return float(viol)
        m = r.size
        dr, db = dual[:m], dual[m:]
        residual = np.abs(c + C.T @ dr + db).max()
        value = float(c @ z)
        bound = -(np.maximum(dr, 0.0) @ u + np.minimum(dr, 0.0) @ l
                  + np.maximum(db, 0.0) @ ub + np.minimum(db, 0.0) @ lb)
        # the box alone also bounds c^T z from below (e.g. min x with x >= 0)
        box = np.maximum(c, 0.0) @ lb + np.minimum(c, 0.0) @ ub
        if abs(box) < INF:
            bound = max(bound, box)
        if not (residual <= self.feas_tol * (1.0 + np.abs(c).max())
                and abs(value - bound) <= (gap_tol or self.gap_tol) * (1.0 + abs(value))):
            return None
        return float(viol)

    def _accept_or_settle(self, ok: bool, z: np.ndarray, dual: np.ndarray, lp: LP,
                          said_infeasible: bool = False, gap_tol: float | None = None) -> LPResult:
        if ok:
            viol = self.certified(lp, z, dual, gap_tol)
            if viol is not None:
                self.stats.solved += 1
                return LPResult(True, z, float(lp.c @ z), "proxsuite", viol)
        why = "uncertified" if ok else ("said infeasible" if said_infeasible else "not solved")
        self.stats.extra[why] = self.stats.extra.get(why, 0) + 1
        return self._settle(lp.c, lp.C, lp.l, lp.u, lp.lb, lp.ub, said_infeasible)

    def _settle(self, c: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,
                lb: np.ndarray, ub: np.ndarray, said_infeasible: bool = False) -> LPResult:
        """Doubtful answer. A verdict "infeasible" is checked by a phase-1 LP (infeasible iff
        its optimal slack sum is > tol); anything else not certified goes to HiGHS, which
        gives both the exact verdict and the optimum."""
        if said_infeasible:
            self.stats.phase1 += 1
            slack = self.phase1_slack(C, l, u, lb, ub)
            if slack is not None and slack > 100 * self.feas_tol:
                self.stats.infeasible += 1
                return LPResult(False, None, float("inf"), "phase1")
        return self._highs(c, C, l, u, lb, ub)

    def phase1_slack(self, C: np.ndarray, l: np.ndarray, u: np.ndarray, lb: np.ndarray,
                     ub: np.ndarray) -> float | None:
        """min sum(s) s.t. l - s <= C z <= u + s, s >= 0, bounds on z kept (always feasible).

        Rows are scaled by 1 + |bound| so the slack sum is dimensionless. Returns None when
        ProxSuite does not solve it (then the caller asks HiGHS)."""
        m, n = C.shape
        scale = 1.0 + np.minimum(np.abs(np.where(l <= -INF, 0.0, l)) + np.abs(np.where(u >= INF, 0.0, u)),
                                 1e12)
        Cs = C / scale[:, None]
        ls = np.where(l <= -INF, -INF, l / scale)
        us = np.where(u >= INF, INF, u / scale)
        # rows: Cs z + s >= ls  and  Cs z - s <= us
        big = np.block([[Cs, np.eye(m)], [Cs, -np.eye(m)]])
        lo = np.concatenate([ls, np.full(m, -INF)])
        hi = np.concatenate([np.full(m, INF), us])
        lbz = np.concatenate([np.where(np.isfinite(lb), lb, -INF), np.zeros(m)])
        ubz = np.concatenate([np.where(np.isfinite(ub), ub, INF), np.full(m, INF)])
        cost = np.concatenate([np.zeros(n), np.ones(m)])
        ok, z, dual = self._prox(cost, big, lo, hi, lbz, ubz)
        self._last_infeasible = False
        if not ok or self.certified(LP(cost, big, lo, hi, lbz, ubz), z, dual) is None:
            return None
        return float(np.sum(z[n:]))

    def _highs(self, c: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,
               lb: np.ndarray, ub: np.ndarray) -> LPResult:
        self.stats.highs += 1
        rows_u = u < INF
        rows_l = l > -INF
        A_ub = np.vstack([C[rows_u], -C[rows_l]])
        b_ub = np.concatenate([u[rows_u], -l[rows_l]])
        bounds = [(None if b <= -INF else b, None if t >= INF else t) for b, t in zip(lb, ub, strict=True)]
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if res.status == 2:
            self.stats.infeasible += 1
            return LPResult(False, None, float("inf"), "highs")
        if res.status != 0:
            raise SolverError(f"HiGHS could not settle an LP: {res.message}")
        z = np.asarray(res.x)
        return LPResult(True, z, float(c @ z), "highs", violation(C, l, u, lb, ub, z))


def solve_batch(batch: LPBatch, solver: LPSolver, num_threads: int = 2, gap_tol: float | None = None
                ) -> list[LPResult]:
    """Independent LPs of one shape, solved in parallel by ProxSuite; each answer verified and
    doubtful ones settled one by one (phase-1 / HiGHS) with `solver`.

    Args:
        batch: the LPs, stacked.
        solver: the settings every QP gets, the settler of doubtful answers and the stats.
        num_threads: ProxSuite's threads for the batch.
        gap_tol: overrides the solver's optimality tolerance where a near-optimal feasible
            point is all that is needed (inf: any certified feasible point).

    Returns:
        One checked result per LP, in the batch's order.

    Raises:
        SolverError: HiGHS could not settle a doubtful LP.
    """
    from proxsuite import proxqp

    costs, Cs, ls, us, lbs, ubs = batch.costs, batch.Cs, batch.ls, batch.us, batch.lbs, batch.ubs
    k, m, n = Cs.shape
    # BatchQP has no box option: the bounds on z join the rows (C = [C; I]).
    eye = np.eye(n)
    qps = proxqp.dense.BatchQP()
    H = np.zeros((n, n))
    for i in range(k):
        qp = qps.init_qp_in_place(n, 0, m + n)
        solver.configure(qp)  # eps_primal_inf must be set on each QP of a batch
        qp.init(H, costs[i], None, None, np.vstack([Cs[i], eye]),
                np.concatenate([ls[i], np.maximum(lbs[i], -INF)]),
                np.concatenate([us[i], np.minimum(ubs[i], INF)]))
    proxqp.dense.solve_in_parallel(qps, num_threads=num_threads)
    out: list[LPResult] = []
    for i in range(k):
        qp = qps.get(i)
        z = np.array(qp.results.x)
        status = qp.results.info.status
        ok = status == proxqp.PROXQP_SOLVED
        # the batch carried the box as rows [C; I]: its multipliers come in the same order
        out.append(solver._accept_or_settle(ok, z, np.array(qp.results.z), batch.problem(i),
                                            status == proxqp.PROXQP_PRIMAL_INFEASIBLE, gap_tol))
    return out

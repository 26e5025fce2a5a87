"""Planner `copp`: a second baseline, copp-py's TOPP2-RA (Rust reachability analysis) on the same
problem as `ra` and `toppra`.

Same grid (pd.s), same bounds: at each grid point the feasible (u, x) = (s'', s'^2) set is the
polygon F [u, x]^T <= g of torus_bench.planning.projection (an arm's rows directly, the exact projection
of the lifted rows for the pair), given to copp as its generic second-order rows
acc_a a + acc_b b <= acc_max with copp's a = s'^2 = x and b = s'' = u, i.e.
acc_a = F[..., 1], acc_b = F[..., 0], acc_max = g (rows in fractions of their bounds, as `ra`
scales them), and the first-order bound a <= X_CAP of the other planners.

Discretisation: copp's TOPP2 is not collocation. On interval k its b is
(a_k+1 - a_k) / (2 d_k), and the second-order rows of BOTH end stations are imposed with that b
(copp's `Constraints.exceed_topp2` audits exactly this, and the RA passes enforce it): the rows
of s_i with (u_i, x_i) and of s_i+1 with (u_i, x_i + 2 d_i u_i), the Interpolation scheme of
toppra and the segment rows of `ra` (torus_bench.planning.segments). The durations agree with
`ra` to about 1e-6 (ra shrinks each controllable set by 1e-7); see tests/test_copp_baseline.py.

copp-py is a dependency of the package; should it be missing, `get_planner("copp")`
raises MissingPackageError naming the package. copp's infeasibility reports (CoppError) become
InfeasibleError; any other CoppError is a SolverError.
"""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np

from torus_bench.errors import MissingPackageError, SolverError
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.planners.base import X_CAP, PhaseProfile, Planner, infeasible
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.projection import Polygons, polygons
from torus_bench.planning.segments import SegmentRows

PACKAGE = "copp-py"  # the PyPI name; the import name is copp_py


try:
    import copp_py as copp
except ModuleNotFoundError as exc:
    raise MissingPackageError(
        f"planner 'copp' needs the package {PACKAGE!r} (import name copp_py), which is "
        f"not installed: pip install {PACKAGE}") from exc

# _UNEXPORTED: copp-py 0.2.3's stub of copp_py.solver.topp2_ra imports Problem and Options without
# re-exporting them (no `X as X`), though the module's runtime __all__ lists both: mypy sees no such
# attributes. The two ignores below say so (attr-defined); Any where the type would be named.
_INDEX = re.compile(r"(?:idx_s\s*=\s*|index\s+)(\d+)")


def constraints(poly: Polygons) -> copp.Constraints:
    """copp's constraint buffer for the polygons: one station per grid point."""
    n = poly.n
    con = copp.Constraints(1, capacity=n)
    con.append_s(poly.s)
    con.add_constraint_2nd(np.ascontiguousarray(poly.F[:, :, 1]), np.ascontiguousarray(poly.F[:, :, 0]),
                           np.ascontiguousarray(poly.g), 0)
    con.add_constraint_1st(np.full((n, 1), X_CAP), 0)
    return con


def failure_index(message: str, n: int) -> int:
    """The station copp names in its infeasibility report (clipped to a segment index), else 0."""
    found = _INDEX.search(message)
    return min(int(found.group(1)), n - 2) if found else 0


class CoppPlanner(Planner):
    name = "copp"

    def __init__(self, solver: LPSolver | None = None, lp: str = "kernel") -> None:
        super().__init__(solver, lp)  # lp: the engine of the locating LPs only (copp solves itself)
        self.options = copp.solver.topp2_ra.Options()  # type: ignore[attr-defined]  # _UNEXPORTED

    def _problem(self, pd: PathDynamics) -> tuple[Polygons, Any, float]:  # Any: see _UNEXPORTED
        t0 = time.perf_counter()
        poly = polygons(pd)
        t_proj = time.perf_counter() - t0
        problem = copp.solver.topp2_ra.Problem(  # type: ignore[attr-defined]  # _UNEXPORTED
            constraints(poly), (0, pd.n - 1), (pd.x_start, pd.x_end))
        return poly, problem, t_proj

    def _fail(self, pd: PathDynamics, rows: SegmentRows, exc: Exception) -> Exception:
        text = str(exc)
        if isinstance(exc, copp.CoppError) and "infeasib" in text.lower():
            i = failure_index(text, pd.n)
            return infeasible(pd, rows, i, self, self.solver, f"copp: {text}")
        return SolverError(f"copp: {type(exc).__name__}: {text}")

    def plan(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        poly, problem, t_proj = self._problem(pd)
        t1 = time.perf_counter()
        try:
            a = np.asarray(copp.solver.topp2_ra.solve(problem, self.options), dtype=float)
        except copp.CoppError as exc:
            raise self._fail(pd, rows, exc) from exc
        t2 = time.perf_counter()
        if a.shape != (pd.n,) or not np.all(np.isfinite(a)):
            raise SolverError(f"copp returned a profile of shape {a.shape} with non-finite values")
        x = np.maximum(a, 0.0)
        x[0], x[-1] = pd.x_start, pd.x_end
        u = np.diff(x) / (2.0 * np.diff(pd.s))
        info = {"polygon_rows": poly.count,
                "timings": {"projection": t_proj, "copp": t2 - t1}}
        return PhaseProfile(self.name, pd.s.copy(), x, u, info=info)

    def check_feasible(self, pd: PathDynamics, rows: SegmentRows) -> None:
        """The verdict from copp's backward pass alone (rest at s_start controllable)."""
        _, problem, _ = self._problem(pd)
        try:
            reach = copp.solver.reach_set2.backward(problem, self.options)
        except copp.CoppError as exc:
            raise self._fail(pd, rows, exc) from exc
        lo, hi = np.asarray(reach.a_min), np.asarray(reach.a_max)
        if not lo[0] * (1.0 - 1e-9) <= pd.x_start <= hi[0] * (1.0 + 1e-9):
            raise infeasible(pd, rows, 0, self, self.solver,
                             f"copp: cannot start at s'^2 = {pd.x_start:.4g}: s'^2 in "
                             f"[{lo[0]:.4g}, {hi[0]:.4g}]")
        halted = np.flatnonzero(hi[1:-1] <= 0.0)
        if halted.size:
            i = int(halted[0]) + 1
            raise infeasible(pd, rows, i, self, self.solver,
                             f"the motion comes to a halt at s = {pd.s[i]:.4f} (s' = 0 on a segment)")

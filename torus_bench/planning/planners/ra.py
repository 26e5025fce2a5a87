"""Planner `ra`: reachability analysis (TOPP-RA) with lifted LPs in (u, x, y) solved by ProxSuite.

Backward pass: the controllable sets K_i = [lo_i, hi_i] of x = s'^2 from which the goal
(x = x_end at s_end, 0 for rest) can be reached: two LPs per segment (min and max x subject to
the segment's bounds and x + 2 d u in K_i+1). Forward pass: from x_0 = x_start, the greedy
largest u that keeps x_i+1 in K_i+1. One ProxSuite QP object is reused per LP shape; every
answer is verified and doubtful feasibility settled by a phase-1 LP (see torus_bench.planning.lp).
With lp = "kernel" (the default) both passes run compiled on the exact (u, x) polygons instead
(torus_bench.planning.kernels).
"""

from __future__ import annotations

import numpy as np

from torus_bench.planning import kernels
from torus_bench.planning.lp import INF
from torus_bench.planning.planners.base import X_CAP, PhaseProfile, Planner, infeasible, static_ratios
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.segments import SegmentRows

# The computed sets are shrunk by this relative margin, so that a point of K_i, even with the
# LP's own error (~1e-8), can always reach K_i+1 in the forward pass.
SHRINK = 1e-7
NEAR_ZERO = 1e-6  # a lower end this close to 0 (relative) is tested for rest by its own LP


class ReachabilityPlanner(Planner):
    name = "ra"

    def _rest_ok(self, C: np.ndarray, l: np.ndarray, u: np.ndarray, lb: np.ndarray,
                 ub: np.ndarray) -> bool:
        """Is x = 0 (standing still) feasible for this segment LP?"""
        lb0, ub0 = lb.copy(), ub.copy()
        lb0[1] = ub0[1] = 0.0
        return self.solver.solve(np.zeros(lb.size), C, l, u, lb0, ub0).feasible

    def plan(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        if self.lp == "kernel":
            return self._plan_kernel(pd, rows)
        lo, hi = self.controllable_sets(pd, rows)
        return self._forward(pd, rows, lo, hi)

    def check_feasible(self, pd: PathDynamics, rows: SegmentRows) -> None:
        """The verdict alone: rest-to-rest is feasible iff rest at s_start is controllable,
        so the forward pass is not needed (half of the LPs)."""
        self.sets(pd, rows)

    def sets(self, pd: PathDynamics, rows: SegmentRows) -> tuple[np.ndarray, np.ndarray]:
        """The backward pass alone, on this planner's LP engine: the controllable sets
        K_i = [lo_i, hi_i] (a feasible verdict); raises InfeasibleError like `plan`."""
        if self.lp == "kernel":
            return self._kernel_sets(pd, rows, kernels.kernel_polygons(pd, X_CAP))
        return self.controllable_sets(pd, rows)

    def controllable_sets(self, pd: PathDynamics, rows: SegmentRows) -> tuple[np.ndarray, np.ndarray]:
        """K_i = [lo_i, hi_i] of s'^2 at every grid point; raises InfeasibleError when the goal
        cannot be reached from rest at the start."""
        solver = self.solver
        n_seg = rows.n_segments
        nz = 2 + 2 * rows.k
        lo = np.zeros(n_seg + 1)
        hi = np.zeros(n_seg + 1)
        lo[-1] = hi[-1] = pd.x_end  # boundary speed at the goal (0: rest)
        lb = np.full(nz, -INF)
        ub = np.full(nz, INF)
        lb[1], ub[1] = 0.0, X_CAP
        c_max = np.zeros(nz)
        c_max[1] = -1.0
        # Where both ends of a segment can be held at rest and rest is controllable at the
        # next point, rest is controllable here too (u = 0): no LP needed for lo_i. A ratio
        # below 1 is proven by its (verified) primal point: optimality is not needed here,
        # and a pose wrongly thought unholdable only costs the LP below.
        holdable = static_ratios(pd, rows, solver, gap_tol=float("inf")) <= 1.0 - 1e-6
        for i in range(n_seg - 1, -1, -1):
            step = np.zeros(nz)
            step[0], step[1] = 2.0 * rows.delta[i], 1.0
            C = np.vstack([rows.C[i], step])
            l_ = np.append(rows.l[i], lo[i + 1])
            u_ = np.append(rows.u[i], hi[i + 1])
            top = solver.solve(c_max, C, l_, u_, lb, ub)
            if not top.feasible:
                raise infeasible(pd, rows, i, self, solver,
                                 f"no state at s = {pd.s[i]:.4f} can reach the goal")
            x_hi = top.point[1]
            if lo[i + 1] == 0.0 and holdable[i] and holdable[i + 1]:
                x_lo = 0.0
            else:
                bottom = solver.solve(-c_max, C, l_, u_, lb, ub)
                x_lo = min(bottom.point[1], x_hi) if bottom.feasible else x_hi
            if 0.0 < x_lo <= NEAR_ZERO * (1.0 + x_hi) and self._rest_ok(C, l_, u_, lb, ub):
                x_lo = 0.0  # LP round-off around a true zero: rest is in K_i, checked exactly
            hi[i] = max(x_lo, x_hi * (1.0 - SHRINK))
            lo[i] = min(hi[i], x_lo * (1.0 + SHRINK))
        if not lo[0] * (1.0 - 2.0 * SHRINK) <= pd.x_start <= hi[0] * (1.0 + 2.0 * SHRINK):
            start = "from rest" if pd.x_start == 0.0 else f"at s' = {pd.x_start ** 0.5:.6g} 1/s"
            raise infeasible(pd, rows, 0, self, solver,
                             f"cannot start {start}: controllable speeds at s_start are "
                             f"s'^2 in [{lo[0]:.4g}, {hi[0]:.4g}]")
        halted = np.flatnonzero(hi[1:-1] <= 0.0)
        if halted.size:  # only rest is controllable there: the motion would stop for good
            i = int(halted[0]) + 1
            raise infeasible(pd, rows, i, self, solver,
                             f"the motion comes to a halt at s = {pd.s[i]:.4f} (s' = 0 on a segment)")
        return lo, hi

    def _forward(self, pd: PathDynamics, rows: SegmentRows, lo: np.ndarray, hi: np.ndarray
                 ) -> PhaseProfile:
        """Greedy forward pass: the largest s'' that keeps the next state controllable."""
        solver = self.solver
        n_seg = rows.n_segments
        nz = 2 + 2 * rows.k
        x = np.zeros(n_seg + 1)
        x[0] = min(max(pd.x_start, lo[0]), hi[0])  # boundary speed (within the LP's shrink)
        u = np.zeros(n_seg)
        nzf = nz - 1  # forward LP: x_i is fixed, variables (u, y_a, y_b)
        lbf = np.full(nzf, -INF)
        ubf = np.full(nzf, INF)
        c_u = np.zeros(nzf)
        c_u[0] = -1.0
        for i in range(n_seg):
            C_full = rows.C[i]
            shift = C_full[:, 1] * x[i]
            step = np.zeros(nzf)
            step[0] = 1.0  # the row x_i + 2 d u in K_i+1, divided by 2 d (well scaled for the LP)
            two_d = 2.0 * rows.delta[i]
            C = np.vstack([np.delete(C_full, 1, axis=1), step])
            l_ = np.append(rows.l[i] - shift, (lo[i + 1] - x[i]) / two_d)
            u_ = np.append(rows.u[i] - shift, (hi[i + 1] - x[i]) / two_d)
            res = solver.solve(c_u, C, l_, u_, lbf, ubf)
            if not res.feasible:
                raise infeasible(pd, rows, i, self, solver,
                                 f"forward pass lost the controllable set at s = {pd.s[i]:.4f}")
            u[i] = res.point[0]
            x[i + 1] = min(max(x[i] + 2.0 * rows.delta[i] * u[i], lo[i + 1]), hi[i + 1])
            u[i] = (x[i + 1] - x[i]) / (2.0 * rows.delta[i])
        x[-1] = pd.x_end
        u[-1] = (x[-1] - x[-2]) / (2.0 * rows.delta[-1])
        return PhaseProfile(self.name, pd.s.copy(), x, u,
                       info={"controllable_lo": lo, "controllable_hi": hi})

    def _kernel_sets(self, pd: PathDynamics, rows: SegmentRows, poly: kernels.KernelPolygons
                     ) -> tuple[np.ndarray, np.ndarray]:
        sc = poly.scale  # a power of two: x / sc * sc is x
        lo, hi, code, i = kernels.ra_backward(poly.segments(rows.delta), X_CAP, SHRINK, NEAR_ZERO,
                                              pd.x_start / sc, pd.x_end / sc)
        lo, hi = lo * sc, hi * sc
        kernels.count_lps(self.solver, rows.n_segments)
        if code == kernels.RA_NO_STATE:
            raise infeasible(pd, rows, i, self, self.solver,
                             f"no state at s = {pd.s[i]:.4f} can reach the goal")
        if code == kernels.RA_NO_START:
            start = "from rest" if pd.x_start == 0.0 else f"at s' = {pd.x_start ** 0.5:.6g} 1/s"
            raise infeasible(pd, rows, 0, self, self.solver,
                             f"cannot start {start}: controllable speeds at s_start are "
                             f"s'^2 in [{lo[0]:.4g}, {hi[0]:.4g}]")
        if code == kernels.RA_HALT:
            raise infeasible(pd, rows, i, self, self.solver,
                             f"the motion comes to a halt at s = {pd.s[i]:.4f} (s' = 0 on a segment)")
        return lo, hi

    def _plan_kernel(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        poly = kernels.kernel_polygons(pd, X_CAP)
        lo, hi = self._kernel_sets(pd, rows, poly)
        sc = poly.scale
        x, u, code, i = kernels.ra_forward(poly.segments(rows.delta), lo / sc, hi / sc,
                                           pd.x_start / sc, pd.x_end / sc)
        x, u = x * sc, u * sc
        if code != kernels.OK:
            raise infeasible(pd, rows, i, self, self.solver,
                             f"forward pass lost the controllable set at s = {pd.s[i]:.4f}")
        mvc = poly.mvc
        kernels.count_lps(self.solver, rows.n_segments + pd.n)
        return PhaseProfile(self.name, pd.s.copy(), x, u, mvc=mvc,
                       info={"controllable_lo": lo, "controllable_hi": hi})

"""Planner `ni`: the paper's numerical integration with switching points (Bobrow et al. 1985,
as used by TORUS), on the same segment discretisation and LPs (ProxSuite) as `ra`.

1. The maximum velocity curve (MVC): one LP in x = s'^2 per grid point (no bisection).
2. The minimum-acceleration curve, integrated backward from rest at the goal.
3. The maximum-acceleration curve, integrated forward from rest at the start, until it meets
   the backward curve. Where it cannot go on (it hit the MVC), a switching point is searched
   ahead along the path (a ladder search): at each candidate s_j the highest state from which
   the path can continue is taken, and the minimum-acceleration curve integrated backward from
   it must come down to meet the forward curve without hitting the MVC itself; the first
   candidate that does is the switching point, and the forward integration resumes there.
   Tangent points (the curve touches the MVC), singular points (the bounds on s'' become
   indeterminate and the motion slides along the MVC) and discontinuities of the MVC (at
   knots) are all met this way, because every step is an LP on the real bounds rather than a
   formula for s''(s, x).
A forward curve that falls below the smallest speed at which a pose can be passed is stuck:
the payload is too heavy (InfeasibleError with that s*).

With lp = "kernel" (the default) the same passes run compiled on the exact (u, x) polygons
(torus_bench.planning.kernels.ni_plan), with the same margins and verdicts.
"""

from __future__ import annotations

import numpy as np

from torus_bench.planning import kernels
from torus_bench.planning.lp import INF, LPBatch, LPResult, solve_batch
from torus_bench.planning.planners.base import (
    X_CAP,
    PhaseProfile,
    Planner,
    infeasible,
    maximum_velocity_curve,
)
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.segments import SegmentRows

REL = 1e-7  # relative margin on targets, against LP round-off
# Curves closer than this (relative) have met: sliding along the MVC, the backward curve from
# the next candidate runs within LP round-off of the forward one and must not be mistaken
# for passing below it (that would search back to s_start for every candidate).
MEET = 1e-6


class IntegrationPlanner(Planner):
    name = "ni"

    def _lp(self, rows: SegmentRows, i: int, cost: np.ndarray, extra: np.ndarray | None = None,
            lo: float = 0.0, hi: float = 0.0) -> LPResult:
        nz = rows.C.shape[2]
        lb = np.full(nz, -INF)
        ub = np.full(nz, INF)
        lb[1], ub[1] = 0.0, X_CAP
        C, l, u = rows.C[i], rows.l[i], rows.u[i]
        if extra is not None:
            C = np.vstack([C, extra])
            l = np.append(l, lo)
            u = np.append(u, hi)
        return self.solver.solve(cost, C, l, u, lb, ub)

    def _max_u(self, rows: SegmentRows, i: int, x: float) -> float | None:
        """Largest s'' on segment i starting at s'^2 = x (None: no motion from x)."""
        nz = rows.C.shape[2]
        C = np.delete(rows.C[i], 1, axis=1)
        shift = rows.C[i][:, 1] * x
        c = np.zeros(nz - 1)
        c[0] = -1.0
        res = self.solver.solve(c, C, rows.l[i] - shift, rows.u[i] - shift,
                                np.full(nz - 1, -INF), np.full(nz - 1, INF))
        return float(res.point[0]) if res.feasible else None

    def _back_step(self, rows: SegmentRows, i: int, x_next: float) -> float | None:
        """Integrate minimum acceleration backward over segment i: the largest x_i from which
        x_i+1 = x_next is reached (None when x_next cannot be reached from s_i at all)."""
        nz = rows.C.shape[2]
        step = np.zeros(nz)
        step[0], step[1] = 2.0 * rows.delta[i], 1.0
        c = np.zeros(nz)
        c[1] = -1.0
        res = self._lp(rows, i, c, step, x_next, x_next)
        return float(res.point[1]) if res.feasible else None

    def _segment_ok(self, rows: SegmentRows, i: int, x_i: float, x_next: float) -> bool:
        """Can segment i go from s'^2 = x_i to x_next (u fixed by both) within the bounds?"""
        u = (x_next - x_i) / (2.0 * rows.delta[i])
        C = rows.C[i]
        fixed = C[:, 0] * u + C[:, 1] * x_i
        if rows.k == 0:
            r = fixed
            return bool(np.all(r >= rows.l[i] - 1e-9) and np.all(r <= rows.u[i] + 1e-9))
        ny = C.shape[1] - 2
        res = self.solver.solve(np.zeros(ny), C[:, 2:], rows.l[i] - fixed, rows.u[i] - fixed,
                                np.full(ny, -INF), np.full(ny, INF))
        return res.feasible

    def _extreme_x(self, rows: SegmentRows, i: int, sign: float) -> float | None:
        """max (sign=+1) or min (sign=-1) of x_i over states that can move on segment i."""
        nz = rows.C.shape[2]
        c = np.zeros(nz)
        c[1] = -sign
        res = self._lp(rows, i, c)
        return float(res.point[1]) if res.feasible else None

    def _candidates(self, rows: SegmentRows) -> tuple[np.ndarray, np.ndarray]:
        """Switching-point candidates on the MVC, for every grid point at once (parallel LPs).

        cand_j: the highest state at s_j that can move on (segment j) and be reached (segment
        j-1). dead_j: from cand_j even the strongest deceleration overshoots the next
        segment's highest state, so no switching point can sit there (the MVC falls faster
        than the motors can brake): the ladder search skips it without integrating.
        """
        n_seg, _, nz = rows.C.shape
        lb = np.full((n_seg, nz), -INF)
        ub = np.full((n_seg, nz), INF)
        lb[:, 1], ub[:, 1] = 0.0, X_CAP
        c_top = np.zeros((n_seg, nz))
        c_top[:, 1] = -1.0
        c_reach = np.zeros((n_seg, nz))
        c_reach[:, 0], c_reach[:, 1] = -2.0 * rows.delta, -1.0
        both = solve_batch(LPBatch(np.concatenate([c_top, c_reach]), np.concatenate([rows.C, rows.C]),
                                   np.concatenate([rows.l, rows.l]), np.concatenate([rows.u, rows.u]),
                                   np.concatenate([lb, lb]), np.concatenate([ub, ub])), self.solver)
        top = np.array([r.point[1] if r.feasible else -np.inf for r in both[:n_seg]])
        reach = np.array([r.point[1] + 2.0 * rows.delta[j] * r.point[0] if r.feasible else -np.inf
                          for j, r in enumerate(both[n_seg:])])
        cand = top.copy()
        cand[1:] = np.minimum(top[1:], reach[:-1])
        cand = np.where(np.isfinite(cand), cand * (1.0 - REL), -np.inf)
        # strongest deceleration from cand_j: min u with x fixed at cand_j
        ok = np.isfinite(cand)
        xs = np.where(ok, np.maximum(cand, 0.0), 0.0)
        Cf = np.delete(rows.C, 1, axis=2)
        shift = rows.C[:, :, 1] * xs[:, None]
        c_u = np.zeros((n_seg, nz - 1))
        c_u[:, 0] = 1.0
        res = solve_batch(LPBatch(c_u, Cf, rows.l - shift, rows.u - shift, np.full((n_seg, nz - 1), -INF),
                                  np.full((n_seg, nz - 1), INF)), self.solver)
        next_min = np.array([xs[j] + 2.0 * rows.delta[j] * r.point[0] if r.feasible else np.inf
                             for j, r in enumerate(res)])
        top_next = np.append(top[1:], np.inf)
        dead = ~ok | (next_min > top_next * (1.0 + REL) + 1e-12)
        return cand, dead

    def plan(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        # the compiled ni pass integrates from and to rest; boundary speeds use the LP passes
        if self.lp == "kernel" and pd.x_start == 0.0 and pd.x_end == 0.0:
            return self._plan_kernel(pd, rows)
        n_seg = rows.n_segments
        mvc = maximum_velocity_curve(rows, self.solver)
        # 2. backward from the goal; +inf where the backward curve could not get (it hit the MVC)
        back = np.full(n_seg + 1, np.inf)
        back[-1] = pd.x_end  # boundary speed at the goal (0: rest)
        for i in range(n_seg - 1, -1, -1):
            xi = self._back_step(rows, i, back[i + 1])
            if xi is None:
                break
            back[i] = xi
        # 3. forward with switching points
        x = np.zeros(n_seg + 1)
        x[0] = pd.x_start  # boundary speed at the start (0: rest)
        switches: list[dict[str, object]] = []
        self._cand: tuple[np.ndarray, np.ndarray] | None = None  # computed when first needed
        i = 0
        while i < n_seg:
            u = self._max_u(rows, i, x[i])
            if u is not None:
                x_next = max(x[i] + 2.0 * rows.delta[i] * u, 0.0)
                if x_next >= back[i + 1]:  # met the curve from the goal: switch to it
                    if not self._segment_ok(rows, i, x[i], back[i + 1]):
                        # the states that can still stop at the goal need more speed than
                        # the maximum-acceleration curve has here: it cannot get onto them
                        raise infeasible(pd, rows, i, self, self.solver,
                                         f"the maximum-acceleration curve cannot join the "
                                         f"minimum-acceleration curve to the goal at "
                                         f"s = {pd.s[i]:.4f}")
                    x[i + 1:] = back[i + 1:]
                    switches.append({"s": float(pd.s[i]), "kind": "max->min acceleration"})
                    break
                x[i + 1] = x_next
                i += 1
                continue
            lowest = self._extreme_x(rows, i, -1.0)
            if lowest is None or x[i] < lowest * (1.0 - REL):
                raise infeasible(pd, rows, i, self, self.solver,
                                 f"the maximum-acceleration curve is stuck at s = {pd.s[i]:.4f}")
            i = self._switch(pd, rows, x, i, switches)
        x[-1] = pd.x_end
        u = np.diff(x) / (2.0 * rows.delta)
        return PhaseProfile(self.name, pd.s.copy(), x, u, mvc=mvc,
                       info={"switching_points": switches, "backward_curve": back})

    def _switch(self, pd: PathDynamics, rows: SegmentRows, x: np.ndarray, i: int,
                switches: list[dict[str, object]]) -> int:
        """Ladder search for the switching point after the forward curve hit the MVC at i.

        Writes the backward curve into x and returns the index to resume forward from."""
        n_seg = rows.n_segments
        if self._cand is None:
            self._cand = self._candidates(rows)
        cands, dead = self._cand
        for j in range(i, n_seg):
            if dead[j]:
                continue
            cand = float(cands[j])
            curve = {j: cand}
            ok = False
            k = j - 1
            while k >= 0:
                xk = self._back_step(rows, k, curve[k + 1])
                if xk is None:
                    break
                if (k < i and xk >= x[k] * (1.0 - MEET)
                        and self._segment_ok(rows, k, x[k], curve[k + 1])):
                    ok = True  # the backward curve came down onto the forward one
                    break
                curve[k] = xk
                k -= 1
            if not ok:
                continue
            for idx, val in curve.items():
                x[idx] = val
            kind = "tangent/singular" if j == i else "ladder"
            switches.append({"s": float(pd.s[j]), "kind": f"switching point ({kind})",
                             "x": float(cand)})
            return j
        raise infeasible(pd, rows, i, self, self.solver,
                         f"no switching point found after s = {pd.s[i]:.4f}")

    def _plan_kernel(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        poly = kernels.kernel_polygons(pd, X_CAP)
        # the check that a segment joins two given states: rows directly for an arm, an LP
        # (feasibility tolerance) for the pair, as in _segment_ok
        ok_tol = 1e-9 if rows.k == 0 else self.solver.feas_tol
        x, back, code, i, sw_i, sw_k, sw_x, n_sw, n_lp = kernels.ni_plan(
            poly.segments(rows.delta), X_CAP, REL, MEET, ok_tol)
        x, back, sw_x = x * poly.scale, back * poly.scale, sw_x * poly.scale  # x_scale's units
        kernels.count_lps(self.solver, n_lp + pd.n)
        if code == kernels.NI_NO_JOIN:
            # Where the forward and the goal's curve meet tangentially (a velocity-limited arc
            # of the MVC), the join test decides on round-off: the kernel's and the LPs' u
            # differ by ~1e-9 and one of them can fail the test the other passes (case 1, left
            # arm, |q'| <= 5 rad/s, N = 100). The LP passes decide such a problem.
            self.solver.stats.extra["ni kernel -> lp"] = self.solver.stats.extra.get(
                "ni kernel -> lp", 0) + 1
            engine = self.lp
            self.lp = "proxsuite"
            try:
                return self.plan(pd, rows)
            finally:
                self.lp = engine
        if code == kernels.NI_STUCK:
            raise infeasible(pd, rows, i, self, self.solver,
                             f"the maximum-acceleration curve is stuck at s = {pd.s[i]:.4f}")
        if code == kernels.NI_NO_SWITCH:
            raise infeasible(pd, rows, i, self, self.solver,
                             f"no switching point found after s = {pd.s[i]:.4f}")
        switches: list[dict[str, object]] = []
        for j, kind, xj in zip(sw_i[:n_sw], sw_k[:n_sw], sw_x[:n_sw], strict=True):
            if kind == kernels.SW_JOIN:
                switches.append({"s": float(pd.s[j]), "kind": "max->min acceleration"})
            else:
                name = "tangent/singular" if kind == kernels.SW_TANGENT else "ladder"
                switches.append({"s": float(pd.s[j]), "kind": f"switching point ({name})",
                                 "x": float(xj)})
        u = np.diff(x) / (2.0 * rows.delta)
        mvc = poly.mvc
        return PhaseProfile(self.name, pd.s.copy(), x, u, mvc=mvc,
                       info={"switching_points": switches, "backward_curve": back})

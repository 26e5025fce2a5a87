"""Planner `toppra`: the baseline, toppra's TOPP-RA (seidel, Interpolation) on the same problem.

Same grid (pd.s), same bounds: at each grid point the feasible (u, x) set is a polygon
F [u, x]^T <= g (torque rows directly for an arm, the exact projection of the lifted rows for
the pair, torus_bench.planning.projection), fed as toppra's canonical linear constraint
a u + b x + c = v, F v <= g with v = F [u, x] - g and F = I. With the Interpolation scheme
toppra imposes the polygon at s_i with (u_i, x_i) and at s_i+1 with (u_i, x_i + 2 d_i u_i),
exactly the segment rows of the other planners. toppra's None/return codes become
InfeasibleError.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint as tc
from toppra.algorithm.algorithm import ParameterizationReturnCode
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

from torus_bench.planning.planners.base import X_CAP, PhaseProfile, Planner, infeasible
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.projection import Polygons, polygons
from torus_bench.planning.segments import SegmentRows

SEIDEL_BOX = 1e8  # seidel's fixed bounds on u and x (VAR_MIN, VAR_MAX in its source)


class PolygonConstraint(tc.LinearConstraint):
    """F_i [u, x]^T <= g_i at the grid points `s`, and only there (toppra asks for its gridpoints:
    they must be `s`)."""

    def __init__(self, poly: Polygons) -> None:
        super().__init__()
        self.poly = poly
        self.dof = 2
        self.identical = True  # F = I and g = 0 at every grid point
        self.set_discretization_type(tc.DiscretizationType.Interpolation)
        self._format_string = f"    {poly.F.shape[1]} rows per grid point\n"

    def compute_constraint_params(self, path: Any, gridpoints: np.ndarray, *args: Any, **kwargs: Any
                                  ) -> tuple[np.ndarray | None, ...]:
        if not np.array_equal(np.asarray(gridpoints), self.poly.s):
            raise ValueError("toppra evaluated the constraint off the planner's grid")
        F, g = _unit_rows(self.poly.F, self.poly.g)
        m = g.shape[1]
        # a u + b x + c = v with v_j = F_j [u, x] - g_j; F = I, 0 bound: identical at every s.
        # x in [0, X_CAP] as for the other planners (seidel alone would accept x < 0). The
        # helper passes its 6th and 7th arguments through; toppra reads them as (ubound, xbound).
        xbound = np.tile([0.0, X_CAP], (self.poly.n, 1))
        return canlinear_colloc_to_interpolate(F[:, :, 0], F[:, :, 1], -g, np.eye(m), np.zeros(m),
                                               None, xbound, self.poly.s, identical=True)


class ToppraPlanner(Planner):
    name = "toppra"

    def plan(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        t0 = time.perf_counter()
        poly = polygons(pd)
        t1 = time.perf_counter()
        path = toppra.SplineInterpolator(pd.s, pd.q)
        inst = toppra.algorithm.TOPPRA([PolygonConstraint(poly)], path, gridpoints=pd.s,
                                       solver_wrapper="seidel")
        sdd, sd, _, K = inst.compute_parameterization(pd.x_start ** 0.5, pd.x_end ** 0.5,
                                                      return_data=True)
        t2 = time.perf_counter()
        code = inst.problem_data.return_code
        if code != ParameterizationReturnCode.Ok or sd is None:
            i = _failure_index(K, sd)
            raise infeasible(pd, rows, i, self, self.solver,
                             f"toppra: {code.value} (gave up at s = {pd.s[i]:.4f})")
        x = np.asarray(sd, dtype=float) ** 2
        x[-1] = pd.x_end
        u = np.diff(x) / (2.0 * np.diff(pd.s))
        info = {"controllable_lo": K[:, 0], "controllable_hi": K[:, 1], "polygon_rows": poly.count,
                "toppra_sdd": np.asarray(sdd, dtype=float),
                "timings": {"projection": t1 - t0, "toppra": t2 - t1}}
        return PhaseProfile(self.name, pd.s.copy(), x, u, info=info)


def _unit_rows(F: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows with unit normals: seidel's tolerances are absolute (1e-10) and it walks along a
    violated row's line with a step bounded by 1e10, so rows must be O(1) in (u, x). A row with no
    normal is padding (0 <= 1) when it holds, else u <= -2 VAR_MAX (empty within seidel's box)."""
    norm = np.linalg.norm(F, axis=2)
    flat = norm < 1e-12
    Fn = F / np.where(flat, 1.0, norm)[..., None]
    gn = g / np.where(flat, 1.0, norm)
    dead = flat & (g < 0)
    Fn[flat] = 0.0
    gn[flat] = 1.0
    Fn[dead, 0] = 1.0
    gn[dead] = -2.0 * SEIDEL_BOX
    return Fn, gn


def _failure_index(K: np.ndarray | None, sd: np.ndarray | None) -> int:
    """Where toppra gave up: the last grid point without a controllable set (NaN or empty: toppra
    does not check lo <= hi) in the backward pass, else the first without a velocity (forward
    pass), else the start."""
    if K is not None:
        bad = np.isnan(K).any(axis=1) | (K[:, 1] < K[:, 0])
        if bad.any():
            return int(np.flatnonzero(bad).max())
    if sd is not None and np.isnan(sd).any():
        return max(0, int(np.flatnonzero(np.isnan(sd)).min()) - 1)
    return 0

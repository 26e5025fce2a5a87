"""Quick checks before any planning: problems too large to compute, and payloads no motion can
carry, rejected in milliseconds instead of minutes of LPs (issue 12, item 5).

The limits, with the numbers that decide them:

- MAX_GRIDPOINTS: memory grows linearly with the grid, about 66 kB per grid point (the pair with
  grip bounds, the largest problem: peak RSS 0.42 GB at N = 2000, 0.82 GB at 8000, 1.59 GB at
  20000 with the fine-grid check at 10x; time about 1.6 ms per point, mostly that check). At
  50 000 points that is about 3.3 GB and 80 s; 3 000 000 would need about 200 GB.
- MAX_PAYLOAD_KG: no system here holds more than a few tens of kg (static capacity, studies/
  payload.py; its search cap STATIC_CAP_KG is 1e5 kg). Up to 1e20 kg the planners still answer
  "infeasible" in under a second; at 1e100 kg the minimax LPs lose their scaling (ProxSuite
  reports a large t infeasible) and near 1e308 the dynamics overflow (mass * acceleration is
  inf). 1e6 kg keeps every row below about 1e9 times its bound: far from both.
- MAX_ABS_GRAVITY: |g| <= 1000 m/s^2 (about 100 g), for the same reason (the weight m g).
- MIN_BOUND: torque and grip force bounds >= 1e-6 (N m, N): every row is divided by its bound,
  and with 1e-300 the rows reach 1e300 and the LPs fail ("projection undefined", minimax LP
  "infeasible"); at 1e-6 a 10 N m torque is 1e7 bounds, inside the range where the LPs still
  answer (payload 1e20 kg, rows near 1e16, was answered correctly).
- MAX_TORQUE_LIMIT: the smallest torque limit <= 1e5 N m (the models' are 452 N m at most). The
  planners cap s'^2 at X_CAP = 1e6, a numerical guard, not a bound: with every limit 1e308 N m
  the "optimal" duration was that cap's 0.003 s on case1; at 1e5 N m the plan is about 0.02 s,
  clear of it. Single large limits are fine (a test frees all but the shoulder with 226 kN m).

`check_ends` is exact, not a heuristic: at the first and the last grid point s'^2 is fixed (the
boundary speeds, 0 from rest), so a motion exists only if some s'' and internal forces y meet
every row there. min over (s'', y) of max |row| / bound is an LP; by duality it is read off the
circuits of the free columns (planners.base.circuit_ratios, with s'' as one more free column).
Above 1 + ENDS_MARGIN no planner can succeed; the margin leaves the threshold to the planners so
that the payload search's verdicts near the maximum are the planners' own.
"""

from __future__ import annotations

import math

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError, PayloadError
from torus_bench.model.system import System
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.planners.base import minimax_by_circuits
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.segments import SegmentRows

MAX_GRIDPOINTS = 50_000
BYTES_PER_GRIDPOINT = 66_000  # measured, the pair with grip bounds (see above)
MAX_PAYLOAD_KG = 1e6
MAX_ABS_GRAVITY = 1e3
MIN_BOUND = 1e-6
MAX_TORQUE_LIMIT = 1e5
ENDS_MARGIN = 1e-3


def grid_size_error(gridpoints: int) -> str | None:
    """Why a grid size is too large to plan (None: it is not)."""
    if gridpoints > MAX_GRIDPOINTS:
        return (f"at most {MAX_GRIDPOINTS} grid points (about {BYTES_PER_GRIDPOINT / 1e3:.0f} kB each: "
                f"{gridpoints} would need about {_gb(gridpoints)} GB, {MAX_GRIDPOINTS} needs "
                f"{_gb(MAX_GRIDPOINTS)} GB), got {gridpoints}")
    return None


def _gb(n: int) -> str:
    return f"{n * BYTES_PER_GRIDPOINT / 1e9:.3g}"


def check_problem(system: System, gridpoints: int, bounds: Bounds | None = None) -> None:
    """Sizes and magnitudes that no planner can handle: LimitError / PayloadError at once."""
    force_limit = None if bounds is None else bounds.force_limit
    moment_limit = None if bounds is None else bounds.moment_limit
    why = grid_size_error(int(gridpoints))
    if why is not None:
        raise LimitError(f"gridpoints: {why}")
    if system.payload > MAX_PAYLOAD_KG:
        raise PayloadError(system.payload, maximum=MAX_PAYLOAD_KG)
    if not abs(system.gravity) <= MAX_ABS_GRAVITY:
        raise LimitError(f"gravity must be within +-{MAX_ABS_GRAVITY:g} m/s^2, got {system.gravity!r}")
    small = [f"{a} {v:g} N m" for a, v in zip(system.actuator_names, system.torque_limits, strict=True)
             if 0 < v < MIN_BOUND]
    small += [f"{what} {v:g}" for what, v in (("force limit", force_limit), ("moment limit", moment_limit))
              if v is not None and 0 < v < MIN_BOUND]
    if float(np.min(system.torque_limits)) > MAX_TORQUE_LIMIT:  # one large limit is fine (tests)
        raise LimitError(f"at least one torque limit must be <= {MAX_TORQUE_LIMIT:g} N m (with every "
                         f"motor above it the planners' cap on s'^2 would decide the duration), got "
                         f"{', '.join(f'{v:g}' for v in system.torque_limits)} N m")
    if small:
        raise LimitError(f"bounds must be >= {MIN_BOUND:g} (rows are divided by them), "
                         f"got {', '.join(small)}")


def end_ratios(pd: PathDynamics, rows: SegmentRows, solver: LPSolver) -> tuple[np.ndarray, np.ndarray]:
    """min over (s'', y) of max |row| / bound at the first and last grid point with s'^2 at the
    boundary values: (ratios (2,), the minimising z = (u, x, y) per end (2, 2 + k))."""
    idx = np.array([0, pd.n - 1])
    Cp, up = rows.Cp[idx], rows.up[idx]
    x = np.array([pd.x_start, pd.x_end])
    const = Cp[:, :, 1] * x[:, None] + (1.0 - up)  # row value at u = 0, y = 0
    # (u, x) -> (0, 0) fixed; the free columns are (u, y)
    free = np.concatenate([np.zeros(Cp.shape[:2] + (2,)), Cp[:, :, :1], Cp[:, :, 2:]], axis=2)
    # exact from the circuits of the free columns (compiled); LPs only where they leave it open
    try:
        with np.errstate(all="ignore"):
            ratios, w = minimax_by_circuits(free, 1.0 - const, np.zeros((2, 2)), solver)
    except (RuntimeError, np.linalg.LinAlgError):  # badly scaled: no verdict here, planners decide
        return np.zeros(2), np.zeros((2, free.shape[2] - 1))
    z = np.concatenate([w[:, :1], x[:, None], w[:, 1:]], axis=1)
    return ratios, z


def check_ends(pd: PathDynamics, rows: SegmentRows, planner: str, solver: LPSolver,
               locate: bool = True) -> None:
    """InfeasibleError when the first or the last pose cannot be held at its boundary speed by
    any s'' and internal forces (typically a payload far above the capacity); with locate=False
    no bounds are named (as the planners do for a search)."""
    if not (np.all(np.isfinite(rows.Cp[[0, -1]])) and np.all(np.isfinite(rows.up[[0, -1]]))):
        raise LimitError("the dynamics along the path are not finite (inputs too large)")
    ratios, z = end_ratios(pd, rows, solver)
    for which, k, j in (("start", 0, 0), ("end", 1, pd.n - 1)):
        if ratios[k] > 1.0 + ENDS_MARGIN:
            value = np.abs(rows.Cp[j] @ z[k] + (1.0 - rows.up[j]))
            top = float(np.max(value))
            blocking = [pd.row_names[i] for i in np.flatnonzero(value >= top * (1 - 1e-6))] if locate else []
            ratio = f"{ratios[k]:.4g}" if math.isfinite(ratios[k]) else "inf"
            raise InfeasibleError(
                f"the {which} pose cannot be held: the best s'' and internal forces there still need "
                f"{ratio} times a bound; checked before {planner} ran", s_star=float(pd.s[j]),
                bounds=blocking, planner=planner)

"""One call from (system, path, bounds) to a checked Trajectory."""

from __future__ import annotations

import time

from torus_bench.errors import LimitError
from torus_bench.lp import LPSolver
from torus_bench.model import System
from torus_bench.path import WorkpiecePath
from torus_bench.planners.base import get_planner, maximum_velocity_curve
from torus_bench.planners.segments import segment_rows
from torus_bench.problem import Bounds, path_dynamics
from torus_bench.trajectory import Trajectory, build_trajectory

DEFAULT_GRIDPOINTS = 500
MIN_GRIDPOINTS = 3


def plan(system: System, path: WorkpiecePath, *, planner: str = "ra",
         gridpoints: int = DEFAULT_GRIDPOINTS, force_limit: float | None = None,
         moment_limit: float | None = None, elbow: dict[str, int] | None = None,
         fine: int = 10, solver: LPSolver | None = None) -> Trajectory:
    """Rest-to-rest time-optimal motion along `path` at the system's payload.

    `gridpoints` grid points (segments = gridpoints - 1). `solve_time` covers the dynamics
    along the path and the planner's LPs; the fine-grid check is extra. Raises
    InfeasibleError (s*, blocking bounds) when the payload cannot be carried.
    """
    if int(gridpoints) != gridpoints or gridpoints < MIN_GRIDPOINTS:
        raise LimitError(f"gridpoints must be an integer >= {MIN_GRIDPOINTS}, got {gridpoints!r}")
    if int(fine) != fine or fine < 1:
        raise LimitError(f"fine must be an integer >= 1, got {fine!r}")
    solver = solver or LPSolver()
    chosen = get_planner(planner, solver)
    bounds = Bounds.for_system(system, force_limit, moment_limit)
    t0 = time.perf_counter()
    pd = path_dynamics(system, path, path.grid(int(gridpoints)), bounds, elbow)
    rows = segment_rows(pd)
    t1 = time.perf_counter()
    profile = chosen.plan(pd, rows)
    t2 = time.perf_counter()
    mvc = profile.mvc if profile.mvc is not None else maximum_velocity_curve(rows, solver)
    profile = type(profile)(profile.planner, profile.s, profile.x, profile.u, mvc, profile.info)
    traj = build_trajectory(system, path, pd, rows, profile, bounds, fine=int(fine),
                            solve_time=t2 - t0, solver=solver, elbow=elbow,
                            timings={"dynamics": t1 - t0, "planner": t2 - t1,
                                     "check": time.perf_counter() - t2})
    return traj

"""One call from (system, path, bounds) to a checked Trajectory.

Bounds: the motor limits, and for the pair a grip model (planning/grip.py): `grip` in
GRIP_MODELS, `force_limit`, `moment_limit`, `friction` (cone)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.system import System
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.grip import DEFAULT_GRIP
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.planners.base import PhaseProfile, get_planner, infeasible, maximum_velocity_curve
from torus_bench.planning.problem import Bounds, PathDynamics, path_dynamics
from torus_bench.planning.segments import SegmentRows, segment_rows
from torus_bench.planning.trajectory import Trajectory, build_trajectory, segment_times

DEFAULT_GRIDPOINTS = 500
MIN_GRIDPOINTS = 3


@dataclass(frozen=True)
class Solution:
    """A planner's profile on the grid, with the problem it solved (no fine-grid check yet)."""

    profile: PhaseProfile
    dynamics: PathDynamics
    rows: SegmentRows
    bounds: Bounds
    timings: dict[str, float]

    @property
    def duration(self) -> float:
        return float(np.sum(segment_times(self.profile.s, self.profile.x)))

    @property
    def solve_time(self) -> float:
        return self.timings["dynamics"] + self.timings["planner"]


def solve(system: System, path: WorkpiecePath, *, planner: str = "ra",
          gridpoints: int = DEFAULT_GRIDPOINTS, force_limit: float | None = None,
          moment_limit: float | None = None, elbow: dict[str, int] | None = None,
          solver: LPSolver | None = None, grip: str = DEFAULT_GRIP,
          friction: float | None = None, pad_half_height: float | None = None) -> Solution:
    """Plan on the grid only: the profile and its duration. Raises InfeasibleError."""
    _check_gridpoints(gridpoints)
    solver = solver or LPSolver()
    chosen = get_planner(planner, solver)
    bounds = Bounds.for_system(system, force_limit, moment_limit, grip, friction, pad_half_height)
    t0 = time.perf_counter()
    pd = path_dynamics(system, path, path.grid(int(gridpoints)), bounds, elbow)
    rows = segment_rows(pd)
    t1 = time.perf_counter()
    profile = chosen.plan(pd, rows)
    t2 = time.perf_counter()
    still = np.flatnonzero((profile.x[:-1] <= 0.0) & (profile.x[1:] <= 0.0))
    if still.size:  # at the payload's threshold a planner may creep to a halt: that is stuck
        i = int(still[0])
        raise infeasible(pd, rows, i, profile.planner, solver,
                         f"the motion comes to a halt at s = {pd.s[i]:.4f} (s' = 0 on a segment)")
    return Solution(profile, pd, rows, bounds, {"dynamics": t1 - t0, "planner": t2 - t1})


def check_feasible(system: System, path: WorkpiecePath, *, planner: str = "ra",
                   gridpoints: int = DEFAULT_GRIDPOINTS, force_limit: float | None = None,
                   moment_limit: float | None = None, elbow: dict[str, int] | None = None,
                   solver: LPSolver | None = None, locate: bool = True, grip: str = DEFAULT_GRIP,
                   friction: float | None = None, pad_half_height: float | None = None) -> None:
    """The feasibility verdict only (for searches): raises InfeasibleError, like `solve`;
    with locate=False its s* is where the planner failed and no bounds are named (cheaper)."""
    _check_gridpoints(gridpoints)
    solver = solver or LPSolver()
    bounds = Bounds.for_system(system, force_limit, moment_limit, grip, friction, pad_half_height)
    pd = path_dynamics(system, path, path.grid(int(gridpoints)), bounds, elbow)
    chosen = get_planner(planner, solver)
    chosen.locate = locate
    chosen.check_feasible(pd, segment_rows(pd))


def _check_gridpoints(gridpoints: int) -> None:
    if isinstance(gridpoints, bool) or int(gridpoints) != gridpoints or gridpoints < MIN_GRIDPOINTS:
        raise LimitError(f"gridpoints must be an integer >= {MIN_GRIDPOINTS}, got {gridpoints!r}")


def plan(system: System, path: WorkpiecePath, *, planner: str = "ra",
         gridpoints: int = DEFAULT_GRIDPOINTS, force_limit: float | None = None,
         moment_limit: float | None = None, elbow: dict[str, int] | None = None,
         fine: int = 10, solver: LPSolver | None = None, grip: str = DEFAULT_GRIP,
         friction: float | None = None, pad_half_height: float | None = None) -> Trajectory:
    """Rest-to-rest time-optimal motion along `path` at the system's payload.

    `gridpoints` grid points (segments = gridpoints - 1). `solve_time` covers the dynamics
    along the path and the planner's LPs; the maximum velocity curve (when the planner did not
    compute it) and the fine-grid check are extra. Raises InfeasibleError (s*, blocking
    bounds) when the payload cannot be carried.
    """
    if isinstance(fine, bool) or int(fine) != fine or fine < 1:
        raise LimitError(f"fine must be an integer >= 1, got {fine!r}")
    solver = solver or LPSolver()
    sol = solve(system, path, planner=planner, gridpoints=gridpoints, force_limit=force_limit,
                moment_limit=moment_limit, elbow=elbow, solver=solver, grip=grip, friction=friction,
                pad_half_height=pad_half_height)
    t2 = time.perf_counter()
    profile = sol.profile
    if profile.mvc is None:
        profile = PhaseProfile(profile.planner, profile.s, profile.x, profile.u,
                          maximum_velocity_curve(sol.rows, solver), profile.info)
    timings = dict(sol.timings)
    traj = build_trajectory(system, path, sol.dynamics, sol.rows, profile, sol.bounds,
                            fine=int(fine), solve_time=sol.solve_time, solver=solver,
                            elbow=elbow, timings=timings)
    timings["check"] = time.perf_counter() - t2
    traj.timings.update(timings)
    traj.info["lp_stats"] = solver.stats.as_dict()
    return traj

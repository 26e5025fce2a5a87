"""One call from (system, path, bounds) to a checked Trajectory.

With the `linear` motor model the envelope's tangent cuts (planning.limits) are refined here,
around any planner: plan once with `peak` motors, put each sample's tangent point at the
planned s'^2, plan again, and repeat until the duration stops changing (REFINE_TOL). A plan
made with cuts at x0 is feasible for the true envelope, and it is feasible again for the cuts
at its own x (they are exact there, up to the no-load speed), so after the first linear plan
the durations can only fall (to the LPs' own tolerance). If the first tangent points (the peak
plan's, capped at a quarter of the no-load s'^2) leave no feasible motion, the refinement
tries them capped at the no-load s'^2, then tangents at the floor (nearly the peak limits at
rest); the first and last sample's cuts sit at the boundary speeds throughout. The boundary
speeds are judged before planning on cuts at those speeds, which equal the envelope there.

Bounds: the motor limits, and for the pair a grip model (planning/grip.py): `grip` in
GRIP_MODELS, `force_limit`, `moment_limit`, `friction` (cone).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from torus_bench.errors import InfeasibleError, LimitCheckError, LimitError
from torus_bench.model.system import System
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.bounds import Bounds, BoundsLike
from torus_bench.planning.limits import EXACT_CAP, TANGENT_CAP, motor_rows
from torus_bench.planning.lp import INF, LPBatch, LPSolver, solve_batch
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.planners.base import PhaseProfile, get_planner, infeasible, maximum_velocity_curve
from torus_bench.planning.planners.ra import ReachabilityPlanner
from torus_bench.planning.prechecks import check_ends, check_problem
from torus_bench.planning.problem import PathDynamics, path_dynamics, with_tangents
from torus_bench.planning.segments import SegmentRows, segment_rows
from torus_bench.planning.trajectory import CHECK_TOL, Solution, Trajectory, build_trajectory, segment_times

DEFAULT_GRIDPOINTS = 500
MIN_GRIDPOINTS = 3
# The default grid of `plan`: doubled from DEFAULT_GRIDPOINTS until two grids' durations agree
# within DURATION_TOL (measured on random curved paths: the duration converges at first order
# from above, +0.2% to +2.6% at N = 500, so the finer grid is then within ~DURATION_TOL).
DURATION_TOL = 2.5e-3
MAX_DEFAULT_GRIDPOINTS = 4000
# Refinement of the fine-grid check: split the segments whose rows exceed 1 + REFINE_TARGET
# (below CHECK_TOL, so that a round leaves a margin) until every row is within 1 + CHECK_TOL.
REFINE_TARGET = 5e-4
REFINE_FACTOR = 8  # the refined grid may grow to this many times the starting one ...
MAX_REFINED_GRIDPOINTS = 20000  # ... and never beyond this
MAX_REFINE_ROUNDS = 16
REFINE_TOL = 1e-7  # linear motors: stop refining the tangent points when the duration moves less
REFINE_MAX = 30  # ... or after this many linear plans
# The true envelope's MVC at an end (for the message of a boundary speed above it): stop the
# tangent iterations when s'^2 rises less than this (relative), or after this many.
ENVELOPE_TOL = 1e-10
ENVELOPE_ITERATIONS = 50


def solve(system: System, path: WorkpiecePath, bounds: BoundsLike = None, *, planner: str = "ra",
          gridpoints: int = DEFAULT_GRIDPOINTS, grid: np.ndarray | None = None,
          options: PlanOptions | None = None) -> Solution:
    """Plan on the grid only: the profile and its duration (no fine-grid check).

    Args:
        system: the system at its payload.
        path: the workpiece path.
        bounds: a Bounds value, a sequence of Bound objects, or None (the system's motors and
            default joint limits; planning.bounds).
        planner: a registered planner (planners.base.planner_names()).
        gridpoints: evenly spaced grid points; `grid`: the points s themselves instead
            (increasing, from s_start to s_end; e.g. a refined grid).
        options: elbow branches, LP solver and engine (PlanOptions).

    Returns:
        The Solution (profile, dynamics, rows, bounds, timings).

    Raises:
        InfeasibleError (s*, the blocking bounds), LimitError, PayloadError.
    """
    options = options or PlanOptions()
    _check_gridpoints(gridpoints if grid is None else len(grid))
    bounds = as_bounds(system, bounds)
    check_problem(system, gridpoints if grid is None else len(grid), bounds)
    solver = options.solver or LPSolver()
    elbow = options.elbow
    chosen = get_planner(planner, solver)
    chosen.lp = options.lp
    t0 = time.perf_counter()
    s = path.grid(int(gridpoints)) if grid is None else _checked_grid(path, grid)
    pd = path_dynamics(system, path, s, bounds, elbow)
    rows = segment_rows(pd)
    pd, rows = drop_redundant_joint_rows(pd, rows, bounds, solver)
    t1 = time.perf_counter()
    linear = bounds.motion_limits(system.name).linear
    # linear motors: the ends judged on cuts at their own boundary speeds, exact there
    ends_pd = with_tangents(pd, bounds, *_boundary_tangents(pd)) if linear else pd
    ends_rows = segment_rows(ends_pd) if linear else rows
    check_boundary_speeds(ends_pd, ends_rows, chosen.name, solver, bounds if linear else None)
    check_ends(ends_pd, ends_rows, chosen.name, solver)  # end poses no s'' can hold: infeasible at once
    if linear:
        pd, rows, profile = _refine_tangents(system, path, pd, bounds, chosen, elbow, solver)
    else:
        profile = chosen.plan(pd, rows)
    t2 = time.perf_counter()
    still = np.flatnonzero((profile.x[:-1] <= 0.0) & (profile.x[1:] <= 0.0))
    if still.size:  # at the payload's threshold a planner may creep to a halt: that is stuck
        i = int(still[0])
        raise infeasible(pd, rows, i, profile.planner, solver,
                         f"the motion comes to a halt at s = {pd.s[i]:.4f} (s' = 0 on a segment)")
    return Solution(profile, pd, rows, bounds, {"dynamics": t1 - t0, "planner": t2 - t1})


def drop_redundant_joint_rows(pd: PathDynamics, rows: SegmentRows, bounds: Bounds, solver: LPSolver
                              ) -> tuple[PathDynamics, SegmentRows]:
    """Joint speed/acceleration rows that cannot bind anywhere are left out of the LPs, so a
    limit that never binds changes nothing (not even the LPs' round-off). A row cannot bind
    when it holds over the whole feasible set of the other rows with PEAK motors (a superset
    of every tangent cut's set): speed rows where q_s^2 x_mvc <= v^2 at every sample, x_mvc
    that set's maximum velocity curve; acceleration rows where |q_s| max|u| + |q_ss| x_mvc
    <= a, max|u| that set's extreme s''. The fine-grid check still judges every limit."""
    is_joint = np.array([n.endswith((" speed", " acceleration")) for n in pd.row_names])
    if not is_joint.any():
        return pd, rows
    m = pd.n_motor_rows if pd.n_motor_rows is not None else pd.T.shape[1]
    other = ~is_joint
    other[:m] = False
    base = replace(pd, P=np.concatenate([pd.T, pd.P[:, other]], axis=1),
                    p0=np.concatenate([pd.t0, pd.p0[:, other]], axis=1),
                    hi=np.concatenate([bounds.torque_limits, pd.hi[other]]),
                    row_names=tuple(f"{a} torque" for a in pd.actuators)
                    + tuple(np.array(pd.row_names)[other]), n_motor_rows=pd.T.shape[1])
    brows = segment_rows(base)
    mvc = np.maximum(maximum_velocity_curve(brows, solver), 0.0)
    n, _, nz = brows.Cp.shape
    cost = np.zeros((2 * n, nz))
    cost[:n, 0], cost[n:, 0] = 1.0, -1.0
    lb = np.full((2 * n, nz), -INF)
    ub = np.full((2 * n, nz), INF)
    lb[:, 1], ub[:, 1] = 0.0, np.tile(mvc, 2)
    res = solve_batch(LPBatch(cost, np.concatenate([brows.Cp, brows.Cp]),
                              np.concatenate([brows.lp, brows.lp]),
                              np.concatenate([brows.up, brows.up]), lb, ub), solver)
    u_abs = np.array([abs(r.point[0]) if r.feasible else np.inf for r in res])
    u_abs = np.maximum(u_abs[:n], u_abs[n:]) * (1.0 + 1e-6) + 1e-9
    keep = np.ones(pd.n_rows, bool)
    for i in np.flatnonzero(is_joint):
        P = pd.P[:, i]
        reach = (P[:, 1] * mvc * (1.0 + 1e-6) if pd.row_names[i].endswith(" speed")
                 else np.abs(P[:, 0]) * u_abs + np.abs(P[:, 1]) * mvc * (1.0 + 1e-6))
        keep[i] = not np.all(reach <= pd.hi[i] * (1.0 - 1e-6))
    if keep.all():
        return pd, rows
    out = replace(pd, P=pd.P[:, keep], p0=pd.p0[:, keep], hi=pd.hi[keep],
                   row_names=tuple(np.array(pd.row_names)[keep]))
    return out, segment_rows(out)


def check_boundary_speeds(pd: PathDynamics, rows: SegmentRows, planner: str, solver: LPSolver,
                           bounds: Bounds | None = None) -> None:
    """A boundary speed above the maximum velocity curve at its end cannot be met by any
    planner: say so before planning (InfeasibleError naming the bounds that cap s' there).
    Linear motors (`bounds` given): `pd` must have its ends' cuts at the boundary speeds
    (_boundary_tangents), so the verdict at x is the true envelope's (the cut is exact at x and
    conservative elsewhere: x is under the cut's MVC iff some s'' meets the envelope at x);
    the cap named is the true envelope's MVC there (_envelope_mvc)."""
    for which, j, x in (("start", 0, pd.x_start), ("end", pd.n - 1, pd.x_end)):
        if x <= 0.0:
            continue
        mvc = _point_mvc(rows.Cp[j:j + 1], rows.lp[j:j + 1], rows.up[j:j + 1], rows.k, solver)
        if x > mvc * (1.0 + 1e-9):
            if bounds is not None and mvc >= 0.0:
                mvc = _envelope_mvc(pd, bounds, j, mvc, solver)
            cap = "no motion at all" if mvc < 0 else f"s' <= {max(mvc, 0.0) ** 0.5:.6g} 1/s"
            raise InfeasibleError(
                f"{which} speed s' = {x ** 0.5:.6g} 1/s is above the maximum velocity curve at "
                f"s = {pd.s[j]:.4f} ({cap})", s_star=float(pd.s[j]),
                bounds=_capping_rows(pd, rows, j, x, solver), planner=planner)


def _boundary_tangents(pd: PathDynamics) -> tuple[np.ndarray, np.ndarray]:
    """Tangent points and caps that cut the linear envelope at the boundary speeds at the first
    and last sample (exact there, up to the no-load speed: limits.EXACT_CAP), the floor between."""
    x0 = np.zeros(pd.n)
    x0[0], x0[-1] = pd.x_start, pd.x_end
    cap = np.full(pd.n, TANGENT_CAP)
    cap[[0, -1]] = EXACT_CAP
    return x0, cap


def _point_mvc(Cp: np.ndarray, lp: np.ndarray, up: np.ndarray, k: int, solver: LPSolver) -> float:
    """The maximum velocity curve of one sample's scaled rows (1, r, 2 + k)."""
    return float(maximum_velocity_curve(SegmentRows(np.zeros(0), Cp, lp, up, k), solver)[0])


def _envelope_mvc(pd: PathDynamics, bounds: Bounds, j: int, x: float, solver: LPSolver) -> float:
    """The TRUE linear envelope's maximum velocity curve at sample j, from a feasible s'^2 x
    below it: cut at x, take that cut's MVC, cut there, ... Each MVC is feasible for the
    envelope (the cuts are conservative) and for the next cut (exact at its own x), so the
    iterates rise to a point where the cut touches the envelope with its slope (sequential
    linearisation of sqrt: quadratic once the binding rows settle)."""
    limits = bounds.motion_limits(pd.system)
    m = pd.n_motor_rows
    assert pd.motor_s is not None and m is not None
    other = pd.P[j:j + 1, m:] / pd.hi[None, m:, None], pd.p0[j:j + 1, m:] / pd.hi[None, m:]
    for _ in range(ENVELOPE_ITERATIONS):
        motors = motor_rows(limits, bounds.torque_limits, pd.actuators, pd.T[j:j + 1], pd.t0[j:j + 1],
                            pd.motor_s[j:j + 1], np.array([x]), EXACT_CAP)
        Cp = np.concatenate([motors.P / motors.hi[None, :, None], other[0]], axis=1)
        p0 = np.concatenate([motors.p0 / motors.hi[None, :], other[1]], axis=1)
        nxt = _point_mvc(Cp, -1.0 - p0, 1.0 - p0, pd.k, solver)
        if not nxt > x * (1.0 + ENVELOPE_TOL):
            return max(x, nxt)
        x = nxt
    return x


def _capping_rows(pd: PathDynamics, rows: SegmentRows, j: int, x: float, solver: LPSolver) -> list[str]:
    """Rows that exceed their bound at s'^2 = x for the best u (and y) at sample j."""
    n, r, nz = rows.Cp[j:j + 1].shape
    ones = np.ones((1, r, 1))
    Cy = np.delete(rows.Cp[j:j + 1], 1, axis=2)  # variables (u, y), x fixed
    c = rows.Cp[j:j + 1, :, 1] * x + (1.0 - rows.up[j:j + 1])
    C = np.concatenate([np.concatenate([Cy, -ones], axis=2), np.concatenate([Cy, ones], axis=2)], axis=1)
    lo = np.concatenate([np.full((1, r), -INF), -c], axis=1)
    hi = np.concatenate([-c, np.full((1, r), INF)], axis=1)
    lb = np.full((1, nz), -INF)
    lb[0, -1] = 0.0
    cost = np.zeros((1, nz))
    cost[0, -1] = 1.0
    res = solve_batch(LPBatch(cost, C, lo, hi, lb, np.full((1, nz), INF)), solver)[0]
    if not res.feasible:
        return []
    z = np.insert(res.point[:-1], 1, x)
    ratio = np.abs(rows.Cp[j] @ z + (1.0 - rows.up[j]))
    return [pd.row_names[i] for i in np.flatnonzero(ratio >= res.point[-1] * (1 - 1e-6))]


def _refine_tangents(system: System, path: WorkpiecePath, pd: PathDynamics, bounds: Bounds,
                     chosen, elbow: dict[str, int] | None, solver: LPSolver
                     ) -> tuple[PathDynamics, SegmentRows, PhaseProfile]:
    """The linear motor envelope: tangent cuts at the planned s'^2, refined to a fixed point.
    The first cuts: at the peak plan's s'^2 capped at TANGENT_CAP, then (if they leave no
    motion) capped at the no-load s'^2, then the floor; the ends always at their boundary
    speeds (_boundary_tangents). Later cuts sit at a linear plan's s'^2, a speed the motors
    really run at: exact up to the no-load speed (EXACT_CAP)."""
    peak_pd = path_dynamics(system, path, pd.s, bounds.with_motor_model(system.name, "peak"), elbow)
    ends, _ = _boundary_tangents(pd)
    starts: list[tuple[str, np.ndarray, float]] = []
    try:
        x_peak = chosen.plan(peak_pd, segment_rows(peak_pd)).x
        starts += [("peak plan", x_peak, TANGENT_CAP), ("peak plan, no-load cap", x_peak, EXACT_CAP)]
    except InfeasibleError:
        pass
    starts.append(("floor", ends, TANGENT_CAP))
    history: list[float] = []
    best: tuple[PathDynamics, SegmentRows, PhaseProfile] | None = None
    start, x0, guess_cap = starts.pop(0)
    for _ in range(REFINE_MAX):
        cap: float | np.ndarray = EXACT_CAP
        if best is None:  # a guess: the ends at their boundary speeds, capped at the no-load s'^2
            x0 = x0.copy()
            x0[[0, -1]] = ends[[0, -1]]
            cap = np.full(pd.n, guess_cap)
            cap[[0, -1]] = EXACT_CAP
        cut = with_tangents(pd, bounds, x0, cap)
        rows = segment_rows(cut)
        try:
            profile = chosen.plan(cut, rows)
        except InfeasibleError:
            if best is not None:
                break  # not in exact arithmetic (the last plan is feasible here): keep it
            if not starts:
                raise
            start, x0, guess_cap = starts.pop(0)
            continue
        duration = float(np.sum(segment_times(profile.s, profile.x)))
        history.append(duration)
        best = (cut, rows, profile)  # feasible for the true envelope; durations only fall
        if len(history) > 1 and abs(history[-2] - duration) <= REFINE_TOL * duration:
            break
        x0 = profile.x
    assert best is not None
    cut, rows, profile = best
    info = dict(profile.info)
    info["motor_refinement"] = {"start": start, "durations": history, "plans": len(history),
                                "converged": len(history) > 1
                                and abs(history[-2] - history[-1]) <= REFINE_TOL * history[-1]}
    return cut, rows, PhaseProfile(profile.planner, profile.s, profile.x, profile.u, profile.mvc, info)


def check_feasible(system: System, path: WorkpiecePath, bounds: BoundsLike = None, *,
                   planner: str = "ra", gridpoints: int = DEFAULT_GRIDPOINTS, locate: bool = True,
                   options: PlanOptions | None = None) -> None:
    """The feasibility verdict only (for searches): raises InfeasibleError, like `solve`;
    with locate=False its s* is where the planner failed and no bounds are named (cheaper).
    Arguments as `solve`."""
    options = options or PlanOptions()
    _check_gridpoints(gridpoints)
    bounds = as_bounds(system, bounds)
    check_problem(system, gridpoints, bounds)
    solver = options.solver or LPSolver()
    options = replace(options, solver=solver)
    if bounds.motion_limits(system.name).linear:  # the verdict needs the refined cuts
        solve(system, path, bounds, planner=planner, gridpoints=gridpoints, options=options)
        return
    elbow = options.elbow
    lp = options.lp
    pd = path_dynamics(system, path, path.grid(int(gridpoints)), bounds, elbow)
    chosen = get_planner(planner, solver)
    chosen.locate = locate
    chosen.lp = lp
    rows = segment_rows(pd)
    check_boundary_speeds(pd, rows, chosen.name, solver)  # peak motors only here (linear: solve)
    check_ends(pd, rows, chosen.name, solver, locate)
    chosen.check_feasible(pd, rows)


def dynamics_verdict(pd: PathDynamics, *, planner: str = "ra", locate: bool = False,
                     options: PlanOptions | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The feasibility verdict of `planner` on given path dynamics (e.g. a PayloadFamily's at
    one payload, no Pinocchio): raises InfeasibleError. With `locate`, the end poses are
    checked first and the error names s* and the blocking bounds; without, `ra` returns its
    controllable sets (lo, hi) of s'^2 per grid point (how close the verdict is to the
    threshold), other planners None.

    Raises:
        InfeasibleError, UnknownChoiceError (planner).
    """
    options = options or PlanOptions()
    rows = segment_rows(pd)
    chosen = get_planner(planner, options.solver)
    chosen.lp = options.lp
    chosen.locate = locate
    if locate:
        check_ends(pd, rows, chosen.name, chosen.solver)
    elif isinstance(chosen, ReachabilityPlanner):
        return chosen.sets(pd, rows)
    chosen.check_feasible(pd, rows)
    return None


def as_bounds(system: System, bounds: BoundsLike) -> Bounds:
    """`bounds` as one Bounds value for `system` (Bounds.of)."""
    return Bounds.of(system, bounds)


def _check_gridpoints(gridpoints: int) -> None:
    if isinstance(gridpoints, bool) or int(gridpoints) != gridpoints or gridpoints < MIN_GRIDPOINTS:
        raise LimitError(f"gridpoints must be an integer >= {MIN_GRIDPOINTS}, got {gridpoints!r}")


def _checked_grid(path: WorkpiecePath, grid: np.ndarray) -> np.ndarray:
    s = path.check_s(np.asarray(grid, dtype=float))
    if not (np.all(np.diff(s) > 0) and s[0] == path.s_start and s[-1] == path.s_end):
        raise LimitError("a grid must increase strictly from the path's s_start to its s_end")
    return s


def plan(system: System, path: WorkpiecePath, bounds: BoundsLike = None, *, planner: str = "ra",
         gridpoints: int | None = None, fine: int = 10, refine: bool = True,
         options: PlanOptions | None = None) -> Trajectory:
    """Time-optimal motion along `path` at the system's payload, checked on a finer grid.

    The grid: `gridpoints` evenly spaced points, or by default (None) the smallest of
    DEFAULT_GRIDPOINTS, 2x, 4x, ... whose duration agrees with the next finer grid's within
    DURATION_TOL (the scheme converges at first order from above, so the finer one is then
    within about that of the converged optimum; capped at MAX_DEFAULT_GRIDPOINTS). Then the
    check: inverse dynamics at `fine` samples per segment, every bounded row; with `refine`,
    every segment where a row exceeds 1 + REFINE_TARGET is split at its midpoint and the
    problem planned again, until every row holds within 1 + CHECK_TOL or the grid would exceed
    `options.max_gridpoints` (default: REFINE_FACTOR x the starting grid, at most
    MAX_REFINED_GRIDPOINTS): then LimitCheckError (an InfeasibleError: where, which bound, how
    far). `info["refinement"]` reports the grids, durations and ratios of every round.

    Args:
        system: the system at its payload.
        path: the workpiece path.
        bounds: a Bounds value, a sequence of Bound objects, or None (the system's motors and
            default joint limits).
        planner: a registered planner (planners.base.planner_names()).
        gridpoints: the planning grid (None: converged, see above).
        fine: check samples per segment; refine: split segments where the check fails.
        options: elbow branches, LP solver and engine, refinement cap (PlanOptions).

    Returns:
        The checked Trajectory.

    Raises:
        InfeasibleError (s*, blocking bounds) when the payload cannot be carried; its subclass
        LimitCheckError when the check cannot be met; LimitError, PayloadError for bad input.
    """
    if isinstance(fine, bool) or int(fine) != fine or fine < 1:
        raise LimitError(f"fine must be an integer >= 1, got {fine!r}")
    options = options or PlanOptions()
    solver = options.solver or LPSolver()
    options = replace(options, solver=solver)
    bounds = as_bounds(system, bounds)
    elbow = options.elbow
    max_gridpoints = options.max_gridpoints
    t_start = time.perf_counter()
    convergence: list[dict[str, float]] = []
    if gridpoints is None:
        sol, convergence = _converged_grid(system, path, bounds, planner, options)
    else:
        _check_gridpoints(gridpoints)
        sol = solve(system, path, bounds, planner=planner, gridpoints=int(gridpoints), options=options)
    start_n = sol.profile.s.size
    cap = max_gridpoints if max_gridpoints is not None else min(
        MAX_REFINED_GRIDPOINTS, max(REFINE_FACTOR * start_n, start_n + 1))
    rounds: list[dict[str, float]] = []  # gridpoints an int
    while True:
        t2 = time.perf_counter()
        traj = _checked(system, path, sol, fine, solver, elbow)
        ratios = traj.ratios  # bound_ratios() at build time
        worst = float(np.max(ratios)) if ratios.size else 0.0
        rounds.append({"gridpoints": int(sol.profile.s.size), "duration": sol.duration,
                       "max_ratio": worst, "check_s": time.perf_counter() - t2})
        if worst <= 1.0 + CHECK_TOL or not refine:
            break
        seg = np.arange(ratios.shape[0]) // (int(fine) + 1)
        bad = np.unique(seg[ratios.max(axis=1) > 1.0 + REFINE_TARGET])
        s_old = sol.profile.s
        s_new = np.union1d(s_old, 0.5 * (s_old[bad] + s_old[bad + 1]))
        if s_new.size > cap or len(rounds) > MAX_REFINE_ROUNDS:
            i, j = np.unravel_index(int(np.argmax(ratios)), ratios.shape)
            raise LimitCheckError(traj.row_names[j], worst, float(traj.s[i]), CHECK_TOL,
                                  int(s_old.size), planner=planner)
        sol = solve(system, path, bounds, planner=planner, grid=s_new, options=options)
    traj.timings.update(sol.timings)
    traj.timings["check"] = float(sum(r["check_s"] for r in rounds))
    traj.timings["total"] = time.perf_counter() - t_start
    traj.info["lp_stats"] = solver.stats.as_dict()
    traj.info["refinement"] = {
        "rounds": rounds, "grid_convergence": convergence, "initial_gridpoints": start_n,
        "gridpoints": int(sol.profile.s.size),
        "duration_change": (rounds[-1]["duration"] - rounds[0]["duration"]) / rounds[0]["duration"],
    }
    return traj


def _converged_grid(system: System, path: WorkpiecePath, bounds: Bounds, planner: str,
                    options: PlanOptions) -> tuple[Solution, list[dict[str, float]]]:
    """The default grid: N = DEFAULT_GRIDPOINTS doubled until the duration agrees with 2N's
    within DURATION_TOL (or 2N would pass MAX_DEFAULT_GRIDPOINTS); returns 2N's solution."""
    n = DEFAULT_GRIDPOINTS
    sol = solve(system, path, bounds, planner=planner, gridpoints=n, options=options)
    history = [{"gridpoints": float(n), "duration": sol.duration}]
    while 2 * n <= MAX_DEFAULT_GRIDPOINTS:
        finer = solve(system, path, bounds, planner=planner, gridpoints=2 * n, options=options)
        history.append({"gridpoints": float(2 * n), "duration": finer.duration})
        change = (sol.duration - finer.duration) / finer.duration
        sol, n = finer, 2 * n
        if abs(change) <= DURATION_TOL:
            break
    return sol, history


def _checked(system: System, path: WorkpiecePath, sol: Solution, fine: int, solver: LPSolver,
             elbow: dict[str, int] | None) -> Trajectory:
    """The trajectory of a solution, sampled `fine` times per segment and checked."""
    profile = sol.profile
    if profile.mvc is None:
        profile = PhaseProfile(profile.planner, profile.s, profile.x, profile.u,
                               maximum_velocity_curve(sol.rows, solver), profile.info)
    return build_trajectory(system, path, replace(sol, profile=profile), fine=int(fine),
                            options=PlanOptions(elbow=elbow, solver=solver))

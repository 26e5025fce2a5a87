"""Planning for URDF systems (issue 22, first slice): one arm of a SpatialSystem along a joint
path, on the same rows, planners and bound objects as the planar systems.

Along q(s) with u = s'', x = s'^2 the arm's torques are tau = a u + b x + c with a = M q_s,
b = M q_ss + C(q, q_s) q_s, c = g(q) (one compiled RNEA pass for all three,
planning.problem.path_coefficients; Pinocchio's three rnea where a joint is not revolute),
every joint with its own motor (B = I, k = 0 free coordinates). The bounds are the URDF's efforts,
its velocity limits and the system file's acceleration limits, as bound objects
(planning/bounds): motor torques, joint speeds, joint accelerations. The plan is checked on a
grid `fine` times finer by inverse dynamics of the motion itself (rnea at (q, q', q'')) and
the grid refined where a bound breaks between grid points, as planning.pipeline.plan does.
The pair of arms holding the box along an object path (6 internal-wrench coordinates) is
planned by the same entry point, plan_spatial, on planning/spatial_pair.py's dynamics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from torus_bench.errors import InfeasibleError, LimitCheckError, LimitError, UnknownChoiceError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.limits import MotionLimits
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.planning.bounds import (
    Bound,
    Bounds,
    CheckSamples,
    HandWrenches,
    JointAccelerations,
    JointSpeeds,
    MotorTorques,
    PathTerms,
)
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.payload_family import PayloadFamily
from torus_bench.planning.pipeline import (
    MAX_REFINE_ROUNDS,
    REFINE_FACTOR,
    REFINE_TARGET,
    check_boundary_speeds,
)
from torus_bench.planning.planners.base import LP_ENGINES, PhaseProfile, get_planner, infeasible
from torus_bench.planning.planners.ra import ReachabilityPlanner
from torus_bench.planning.problem import PathDynamics, path_coefficients
from torus_bench.planning.projection import polygons
from torus_bench.planning.segments import segment_rows
from torus_bench.planning.spatial_pair import arms_only, pair_fine_check, pair_path_dynamics
from torus_bench.planning.trajectory import CHECK_TOL, segment_times

DEFAULT_GRIDPOINTS = 1000
# The pair's `ra` when not told (issue 23, benchmarks/bench_pair.py, docs/benchmarks.md): its
# lifted per-segment LPs by ProxSuite ("proxsuite"), or the compiled kernel on the exact (u, x)
# polygons of the support-function projection ("kernel"): whichever was measured faster. Since
# the projection's compiled support LPs (planning/support_kernels.py) that is the kernel:
# projection + kernel took 0.31 (N = 200) and 0.39 (N = 1000) of the lifted LPs' time, median
# over 8 object paths at 50% and 95% of their maximum payloads (2026-12-22).
PAIR_RA_LP = "kernel"


def pair_engine(planner: str, lp: str | None) -> str:
    """The LP engine a pair's planner runs on: `lp` as given (one of LP_ENGINES), else the
    pair's `ra` on PAIR_RA_LP and every other planner on the kernel. "proxsuite" for `ra` or
    `ni`: the lifted LPs in (u, x, y), no projection; otherwise the polygons.

    Raises:
        UnknownChoiceError: `lp` not in LP_ENGINES.
    """
    if lp is None:
        return PAIR_RA_LP if planner == "ra" else "kernel"
    if lp not in LP_ENGINES:
        raise UnknownChoiceError("lp", lp, LP_ENGINES)
    return lp


def needs_polygons(planner: str, engine: str) -> bool:
    """Does this planner on this engine plan a pair on the projected (u, x) polygons?"""
    return not (planner in ("ra", "ni") and engine == "proxsuite")


def spatial_bounds(system: SpatialSystem, force_limit: float | None = None,
                   moment_limit: float | None = None) -> Bounds:
    """The system's own limits as Bounds: URDF efforts (peak motors), URDF velocity limits,
    the system file's acceleration limits (inf: none), rest to rest; for a pair, optionally
    each hand's wrench on the object inside a box in its hand frame (HandWrenches:
    `force_limit` [N] per force component, `moment_limit` [N m] per moment component).

    Raises:
        LimitError: a grip limit for a single arm, or not a finite number > 0.
    """
    n = system.nv
    limits = MotionLimits(joints=system.joint_names, motors=system.actuator_names,
                          velocity=system.velocity_limits, acceleration=system.acceleration_limits,
                          motor_model="peak", no_load_speed=np.full(n, math.inf))
    bounds = Bounds(system.torque_limits, limits=limits)
    if force_limit is None and moment_limit is None:
        return bounds
    if len(system.arms) < 2:
        raise LimitError("grip bounds apply to a pair: a single arm holds the object rigidly "
                         "and its grip carries the whole load")
    return bounds.with_extra(HandWrenches(force_limit, moment_limit))


def spatial_path_dynamics(system: SpatialSystem, path: JointPath, s: np.ndarray,
                          bounds: Bounds) -> PathDynamics:
    """The rows at samples s of a joint path for one arm (k = 0)."""
    if len(system.arms) != 1:
        raise LimitError(f"{system.name}: two arms holding the box plan object paths "
                         "(planning.spatial_pair.pair_path_dynamics, through plan_spatial)")
    if not isinstance(path, JointPath) or path.n_joints != system.nv:
        raise LimitError(f"{system.name} plans joint paths of {system.nv} joints")
    s = path.check_s(s)
    q, q_s, q_ss = path.evaluate(s)
    n, nv = q.shape
    rhs = path_coefficients(system, q, q_s, q_ss)  # compiled RNEA, Pinocchio's where not revolute
    T, t0 = rhs[:, :, :2], rhs[:, :, 2]  # views: nothing writes into a PathDynamics
    none = np.zeros((n, 0, 2))
    terms = PathTerms(T=T, t0=t0, G=none, g0=np.zeros((n, 0)), alpha=np.zeros(n), hands=system.arms,
                      joint_q_s=q_s, joint_q_ss=q_ss, motor_s=q_s)
    items = bounds.items(system.name, system.actuator_names, system.arms)
    blocks = [b.rows(terms) for b in items]
    lim = bounds.motion_limits(system.name)
    X = np.zeros((n, 3))
    return PathDynamics(
        system=system.name, s=s, k=0, T=T, t0=t0, G=none, g0=np.zeros((n, 0)), Lf=none,
        lf0=np.zeros((n, 0)), P=np.concatenate([r.P for r in blocks], axis=1),
        p0=np.concatenate([r.p0 for r in blocks], axis=1),
        hi=np.concatenate([r.hi for r in blocks]).astype(float),
        row_names=tuple(name for r in blocks for name in r.names), actuators=system.actuator_names,
        hands=system.arms, q=q, q_s=q_s, q_ss=q_ss, arm_q={system.arms[0]: (q, q_s, q_ss)},
        X=X, X_s=X, X_ss=X, A=np.broadcast_to(np.eye(nv), (n, nv, nv)), rhs=rhs,  # B = I, read-only
        motor_s=q_s, n_motor_rows=sum(len(r.names) for r, b in zip(blocks, items, strict=True)
                                      if isinstance(b, MotorTorques)),
        x_start=lim.start_speed ** 2, x_end=lim.end_speed ** 2,
    )


@dataclass(frozen=True)
class SpatialPlan:
    """A time-optimal motion of URDF arms along a joint path (one arm) or an object path (a
    pair): the planning grid's s, x = s'^2 and u = s'' per segment, the duration [s], and the
    fine-grid check: the largest |row|/bound of every true bound (`max_ratio`, at `worst`) by
    inverse dynamics at `fine` samples per segment. `timings` [s]: dynamics (rows), projection
    (the pair's polygons, for ni / toppra / copp), planner, check, summed over the refinement
    rounds. `bounds`: what it was planned and checked under (spatial_samples re-solves the
    pair's internal wrench within them)."""

    planner: str
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    duration: float
    max_ratio: float
    worst: str
    fine: int
    timings: dict[str, float] = field(default_factory=dict)
    bounds: Bounds | None = None  # the bounds it was planned and checked under
    rounds: int = 0  # refinement rounds the fine check asked for (0: the first grid held)
    info: dict[str, object] = field(default_factory=dict)  # the last round planner's (ra's sets)

    def as_dict(self) -> dict[str, object]:
        return {"planner": self.planner, "gridpoints": int(self.s.size), "duration": self.duration,
                "max_ratio": self.max_ratio, "worst": self.worst, "fine": self.fine,
                "timings": dict(self.timings), "rounds": self.rounds}


def plan_spatial(system: SpatialSystem, path: JointPath | ObjectPath, bounds: Bounds | None = None,
                 *, planner: str = "ra", gridpoints: int = DEFAULT_GRIDPOINTS,
                 fine: int = 10, lp: str | None = None) -> SpatialPlan:
    """Plan URDF arms along a path and check the plan on a finer grid.

    One arm follows a joint path (k = 0). A pair holding the object follows an object path
    (planning/spatial_pair.py: k = 6 internal-wrench coordinates): `ra` runs its compiled
    kernel on the exact (u, x) polygons of support-function LPs (planning/projection_lp.py)
    that `ni`, `toppra` and `copp` plan on, the same polygons for all, or with lp =
    "proxsuite" solves its lifted per-segment LPs in (u, x, y_a, y_b) by ProxSuite (certified,
    HiGHS where not) (pair_engine: the default is PAIR_RA_LP). The check chooses its own
    internal wrench at the segments' ends, interpolates it, and re-solves it at the fine
    samples where the interpolated one breaks a bound (spatial_pair.pair_fine_check).

    Args:
        system: a SpatialSystem (build_spatial_system("panda") or ("panda-pair")).
        path: a JointPath with one column per joint (one arm), or an ObjectPath (a pair).
        bounds: None: the system's own limits (spatial_bounds).
        planner: a registered planner; gridpoints: the planning grid; fine: check samples per
            segment.
        lp: a pair's LP engine of `ra` / `ni` (pair_engine; None: the default); one arm: the
            kernel, whatever is given.

    Returns:
        The SpatialPlan.

    Raises:
        InfeasibleError (s*, blocking bounds), LimitCheckError, LimitError (a path the system
        does not plan), PathError (an object path the arms cannot follow), UnknownChoiceError
        (lp).
    """
    bounds = bounds or spatial_bounds(system)
    engine = pair_engine(planner, lp)
    grid = path.grid(int(gridpoints))
    timings = {"dynamics": 0.0, "projection": 0.0, "planner": 0.0, "check": 0.0}
    pair = len(system.arms) == 2
    dynamics: Callable[[np.ndarray], PathDynamics]
    check: Callable[[PhaseProfile], tuple[np.ndarray, list[str]]]
    if pair:
        if not isinstance(path, ObjectPath):
            raise LimitError(f"{system.name} holds an object: it plans object paths "
                             "(kind = \"se3\")")
        obj, free, solver = path, arms_only(system), LPSolver()

        def dynamics(grid: np.ndarray) -> PathDynamics:
            return pair_path_dynamics(system, obj, grid, bounds, free)

        def check(prof: PhaseProfile) -> tuple[np.ndarray, list[str]]:
            return pair_fine_check(system, obj, bounds, prof, fine, free, solver)
    else:
        if not isinstance(path, JointPath):
            raise LimitError(f"{system.name}: one arm plans joint paths; object paths need a pair")
        joint, solver, engine = path, LPSolver(), "kernel"

        def dynamics(grid: np.ndarray) -> PathDynamics:
            return spatial_path_dynamics(system, joint, grid, bounds)

        def check(prof: PhaseProfile) -> tuple[np.ndarray, list[str]]:
            return fine_check(system, joint, bounds, prof.s, prof.x, prof.u, fine)
    rounds = 0
    for rounds in range(MAX_REFINE_ROUNDS + 1):  # noqa: B007 - the last value is reported
        t0 = time.perf_counter()
        pd = dynamics(grid)
        t1 = time.perf_counter()
        if pair and needs_polygons(planner, engine):
            pd = replace(pd, polygons=polygons(pd))  # once: every planner on polygons takes these
        t2 = time.perf_counter()
        chosen = get_planner(planner, solver, engine)
        rows = segment_rows(pd)
        if rounds == 0 and (pd.x_start > 0.0 or pd.x_end > 0.0):  # as planar plans: s* at the end
            check_boundary_speeds(pd, rows, chosen.name, solver)  # whose MVC is below the speed
        profile = chosen.plan(pd, rows)
        t3 = time.perf_counter()
        seg_ratio, names = check(profile)
        t4 = time.perf_counter()
        for key, dt in zip(timings, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            timings[key] += dt
        worst = float(seg_ratio.max())
        if worst <= 1.0 + CHECK_TOL:
            break
        refined = refine_grid(grid, seg_ratio.max(axis=1) - 1.0, path.breakpoints())
        if refined.size > REFINE_FACTOR * int(gridpoints):
            i, j = (int(v) for v in np.unravel_index(int(np.argmax(seg_ratio)), seg_ratio.shape))
            raise LimitCheckError(names[j], worst, float(grid[i]), CHECK_TOL, int(grid.size),
                                  planner=planner)
        grid = refined
    j = int(np.argmax(seg_ratio.max(axis=0)))
    duration = float(np.sum(segment_times(profile.s, profile.x)))
    return SpatialPlan(profile.planner, profile.s, profile.x, profile.u, duration, worst, names[j],
                       int(fine), timings, bounds, rounds, dict(profile.info))


# Refinement (issue 23): every segment whose fine check exceeds 1 + REFINE_TARGET is split at
# once, into parts sized by its excess e: a bound's excess between grid points scales as d^2
# with the segment's length d where the path is smooth, so ceil(sqrt(e / REFINE_TARGET)) equal
# parts bring it to about REFINE_TARGET. At a knot of the path's spline its third derivative
# jumps, the rows (q'' x + q' u, and the torques through them) have a kink there, and the
# excess is first order in d: halving such a segment left it at 1.80e-3 -> 1.80e-3 (random-panda
# seed 26) and seed 83 took 3 rounds of midpoints (4.6e-3 -> 1.15e-3 -> 1.15e-3 -> 2.5e-4); so
# a knot inside a split segment becomes a grid point too. Measured on random-panda (100 paths,
# N = 1000): rounds 0: 88, 1: 12 (midpoints: up to 3), durations within 1e-6 of the midpoint
# rule's; docs/benchmarks.md.


def split_counts(excess: np.ndarray) -> np.ndarray:
    """The number of equal parts to split each segment into, from its check's excess (the
    largest |row|/bound - 1 on the segment's fine samples): 1 where it is within
    1 + REFINE_TARGET, else ceil(sqrt(excess / REFINE_TARGET)) (at least 2).

    Args:
        excess: (N,) per segment, max ratio - 1 (<= 0: within the bound).

    Returns:
        (N,) int >= 1.
    """
    parts = np.ones(excess.shape, dtype=int)
    bad = excess > REFINE_TARGET
    parts[bad] = np.maximum(np.ceil(np.sqrt(excess[bad] / REFINE_TARGET)), 2).astype(int)
    return parts


def refine_grid(grid: np.ndarray, excess: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """The grid with every segment split into split_counts(excess) equal parts, all at once,
    and the path's knots inside the split segments added.

    Args:
        grid: (N + 1,) increasing s; excess: (N,) per segment, max ratio - 1; knots: the
            path's spline knots (ParametrisedPath.breakpoints).

    Returns:
        The refined grid (increasing, the old points kept; the grid itself when no segment
        exceeds 1 + REFINE_TARGET).
    """
    parts = split_counts(excess)
    bad = np.flatnonzero(parts > 1)
    if bad.size == 0:
        return grid
    m = parts[bad]
    seg = np.repeat(bad, m - 1)
    j = np.arange(seg.size) - np.repeat(np.cumsum(m - 1) - (m - 1), m - 1) + 1  # 1 .. m - 1
    new = grid[seg] + (j / np.repeat(m, m - 1)) * (grid[seg + 1] - grid[seg])
    k = np.searchsorted(grid, knots, side="right") - 1  # the segment holding each knot
    inside = (k >= 0) & (k < excess.size) & (grid[np.clip(k, 0, grid.size - 1)] < knots)
    held = knots[inside][np.isin(k[inside], bad)]
    return np.union1d(grid, np.concatenate([new, held]))


@dataclass(frozen=True)
class SpatialSolve:
    """A plan on the planning grid alone (no fine check, no refinement): what a user of a
    TOPP library gets back. `timings` [s]: "dynamics" (path sampling, rnea passes, the bounds'
    rows, the segment rows), "planner" (the planner's pass)."""

    planner: str
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    duration: float
    timings: dict[str, float] = field(default_factory=dict)
    info: dict[str, object] = field(default_factory=dict)  # the planner's (its own timings)


def solve_spatial(system: SpatialSystem, path: JointPath | ObjectPath, bounds: Bounds | None = None, *,
                  planner: str = "ra", gridpoints: int = DEFAULT_GRIDPOINTS,
                  lp: str | None = None) -> SpatialSolve:
    """Plan on the grid only: the rows and the planner of `plan_spatial`'s first round (one arm
    on a joint path, a pair on an object path).

    Args:
        system, path, bounds, planner, gridpoints, lp: as plan_spatial.

    Returns:
        The SpatialSolve (profile, duration [s], timings [s]: a pair's projection is part of
        "dynamics").

    Raises:
        InfeasibleError, LimitError, UnknownChoiceError: as plan_spatial.
    """
    bounds = bounds or spatial_bounds(system)
    t0 = time.perf_counter()
    engine = pair_engine(planner, lp) if len(system.arms) > 1 else "kernel"
    pd = spatial_dynamics(system, path, path.grid(int(gridpoints)), bounds)
    if len(system.arms) > 1 and needs_polygons(planner, engine):  # the pair's polygons, once
        pd = replace(pd, polygons=polygons(pd))
    rows = segment_rows(pd)
    t1 = time.perf_counter()
    profile = get_planner(planner, LPSolver(), engine).plan(pd, rows)
    t2 = time.perf_counter()
    duration = float(np.sum(segment_times(profile.s, profile.x)))
    return SpatialSolve(profile.planner, profile.s, profile.x, profile.u, duration,
                        {"dynamics": t1 - t0, "planner": t2 - t1}, dict(profile.info))


def spatial_dynamics(system: SpatialSystem, path: JointPath | ObjectPath, s: np.ndarray,
                     bounds: Bounds) -> PathDynamics:
    """The rows at samples s that plan_spatial's first round plans on: one arm on a joint path
    (spatial_path_dynamics), a pair on an object path (spatial_pair.pair_path_dynamics).

    Raises:
        LimitError for a path the system does not plan.
    """
    if len(system.arms) == 1:
        if not isinstance(path, JointPath):
            raise LimitError(f"{system.name}: one arm plans joint paths; object paths need a pair")
        return spatial_path_dynamics(system, path, s, bounds)
    if not isinstance(path, ObjectPath):
        raise LimitError(f"{system.name} holds an object: it plans object paths (kind = \"se3\")")
    return pair_path_dynamics(system, path, s, bounds, arms_only(system))


def spatial_payload_family(system: SpatialSystem, path: JointPath | ObjectPath, s: np.ndarray,
                           bounds: Bounds) -> PayloadFamily:
    """spatial_dynamics at every payload from two passes (at 0 and 1 kg): the rows are affine
    in the box's mass (planning/payload_family.py's docstring); `.at(m)` the rows of
    system.with_payload(m) without Pinocchio."""
    return PayloadFamily.of(lambda m: spatial_dynamics(system.with_payload(m), path, s, bounds))


def grid_verdict(system: SpatialSystem, pd: PathDynamics, *, planner: str = "ra",
                 locate: bool = False, lp: str | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The feasibility verdict of `planner` on the rows pd of `system` (e.g. a
    spatial_payload_family's at one payload): what plan_spatial's first round decides, on its
    LP engine, without the forward pass, the fine check or refinement. `ra` returns its
    controllable sets (lo, hi) of s'^2 per grid point, the others None.

    Args:
        system: the SpatialSystem the rows are of; pd: its rows; planner: a registered planner;
        locate: name s* as the hardest pose to hold at rest and its blocking bounds (static LPs
            along the path: costly on the pair), else s* is where the planner failed.
        lp: a pair's LP engine (pair_engine; None: the default, as plan_spatial).

    Raises:
        InfeasibleError.
    """
    engine = pair_engine(planner, lp) if len(system.arms) > 1 else "kernel"
    if len(system.arms) > 1 and needs_polygons(planner, engine) and pd.polygons is None:
        pd = replace(pd, polygons=polygons(pd))
    solver = LPSolver()
    chosen = get_planner(planner, solver, engine)
    chosen.locate = locate
    rows = segment_rows(pd)
    if pd.x_start > 0.0 or pd.x_end > 0.0:  # as plan_spatial: a boundary speed above the MVC
        check_boundary_speeds(pd, rows, chosen.name, solver)
    if isinstance(chosen, ReachabilityPlanner):
        return chosen.sets(pd, rows)
    chosen.check_feasible(pd, rows)
    return None


def locate_infeasible(pd: PathDynamics, error: InfeasibleError) -> InfeasibleError:
    """What grid_verdict(pd, locate=True) raises, from the unlocated error of the same rows:
    s* the pose at or after where the planner failed that is hardest to hold at rest, and its
    blocking bounds (planners.base.infeasible: static LPs along the path), without running the
    planner again. An error that names bounds already, or whose s* is not a grid point of pd,
    is returned as it is."""
    i = int(np.searchsorted(pd.s, error.s_star))
    if error.bounds or i >= pd.s.size or pd.s[i] != error.s_star:
        return error
    return infeasible(pd, segment_rows(pd), i, error.planner or "ra", LPSolver(), error.reason)


# The fine check samples densely only where a bound is near (issue 23). Every segment gets
# PROBES (its ends and middle): the path there (q, q_s, q_ss) and Pinocchio's rnea of the motion.
# Torques: a per-segment estimate from the probes (each probe's |tau| raised by
# |tau(0) + tau(1) - 2 tau(1/2)| per joint: twice what a quadratic through the probes can
# overshoot them by; at N = 1000 a segment is 1/1000 of the path and the cubic remainder is far
# below that), dense rnea only in the segments whose estimate exceeds 1 - NEAR or that hold a
# knot of the spline (tau has a kink there: random-panda seed 78's joint 4 at s = 1, estimate
# 0.05088 < 0.05090 sampled, before the knot rule); on the random Panda paths no torque was
# within 10% of its bound on 99% of the segments (unloaded, the arm is speed- and
# acceleration-limited). JOINT BOUNDS: on a cubic spline between knots q_s is a
# quadratic in s, x linear and u constant, so q_s and q'' = q_s u + q_ss x are the quadratics
# through their probe values (exactly, up to round-off) and max |q'| <= max|q_s| sqrt(max x),
# max |q''| = the quadratic's max: bounds of the continuous maxima, so of the samples' too
# (raised by BOUND_MARGIN for round-off); a segment with a knot inside, or x clipped at 0
# inside, or a spline above cubic gets no bound (inf: sampled). Only the (segment, joint)
# entries whose bound exceeds 1 - NEAR are sampled, each from its joint's own spline (the same
# numbers as the full evaluation). On the 100 suite paths (N = 1000) 95% of the entries were
# proven far (estimate - sample maximum up to 0.03, estimate / sample maximum >= 1 + 1e-10, torques
# included), and plan_spatial gave the same answers as before; the checked answer took 0.81x its
# time before (docs/benchmarks.md), the rnea at 3 probes per segment now half of the check. Far entries hold
# their bound, not the sampled maximum: a time-optimal plan has a row at ~1 at every grid
# point, so an entry below 1 - NEAR holds neither the check's maximum nor a row to refine, and
# the verdicts, maxima and refinements are those of sampling everything (screen=False).
NEAR = 1e-2
BOUND_MARGIN = 1e-9  # relative; the quadratics' round-off is ~1e-15


def fine_check(system: SpatialSystem, path: JointPath, bounds: Bounds, s: np.ndarray,
               x: np.ndarray, u: np.ndarray, fine: int, *, screen: bool = True
               ) -> tuple[np.ndarray, list[str]]:
    """(the largest |row|/bound per segment and bound (N, r), the bounds' names) of the true
    bounds on `fine` + 1 samples per segment of the profile (x on the grid s, u per segment),
    by rnea of the motion itself.

    screen: samples densely only the entries near their bound (NEAR, above): torques by rnea
    in the segments whose probe estimate is near, joint speeds and accelerations per joint in
    the segments whose polynomial bound is near; the other entries hold their estimate (above
    the true values). False: every bound at every sample (rnea at every sample)."""
    items = bounds.items(system.name, system.actuator_names, system.arms)
    names = [n for b in items for n in b.check_names(system.arms)]
    check = _FineCheck(system, path, path.check_s(s), x, u, fine)  # samples lie between these
    if not screen or fine < 2:
        every = check.samples(np.arange(u.size), dense=True)
        ratios = np.hstack([b.ratios(every) for b in items])
        return ratios.reshape(u.size, fine + 1, -1).max(axis=1), names
    return np.hstack(check.screened(items)), names


@dataclass(frozen=True)
class _FineCheck:
    """The fine check's samples of one profile: all of some segments, or their probes."""

    system: SpatialSystem
    path: JointPath
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    fine: int

    @property
    def probes(self) -> np.ndarray:
        """The sample columns rnea and the polynomial bounds start from: ends and middle."""
        return np.array([0, self.fine // 2, self.fine])

    def motion(self, segs: np.ndarray, cols: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, x, u) at the sample columns `cols` (None: all fine + 1) of segments `segs`,
        segment by segment: the same numbers wherever a sample is taken."""
        s, x, u = self.s, self.x, self.u
        theta = np.linspace(0.0, 1.0, self.fine + 1)
        theta = theta if cols is None else theta[cols]
        seg = np.repeat(segs, theta.size)
        s_f = s[seg] + np.tile(theta, segs.size) * (s[seg + 1] - s[seg])
        x_f = np.maximum(x[seg] + 2.0 * u[seg] * (s_f - s[seg]), 0.0)
        return np.clip(s_f, s[0], s[-1]), x_f, u[seg]

    def samples(self, segs: np.ndarray, dense: bool, cols: np.ndarray | None = None
                ) -> CheckSamples:
        """The motion at those samples, tau by rnea (dense) or left out (no columns)."""
        return self._kinematics(segs, dense, cols)[0]

    def _kinematics(self, segs: np.ndarray, dense: bool, cols: np.ndarray | None = None
                    ) -> tuple[CheckSamples, np.ndarray]:
        """samples, and q_s at them."""
        s_f, x_f, u_f = self.motion(segs, cols)
        q_s = self.path.derivative(s_f, 1, checked=True)
        qd = q_s * np.sqrt(x_f)[:, None]
        qdd = q_s * u_f[:, None] + self.path.derivative(s_f, 2, checked=True) * x_f[:, None]
        tau = (rnea_batch(self.system, self.path.derivative(s_f, 0, checked=True), qd, qdd) if dense
               else np.zeros((s_f.size, 0)))
        return CheckSamples(tau=tau, motor_speed=qd, grip=np.zeros((s_f.size, 0)),
                            bar_angle=None, hands=self.system.arms, joint_qd=qd,
                            joint_qdd=qdd), q_s

    def screened(self, items: tuple[Bound, ...]) -> list[np.ndarray]:
        """Per bound (N, r_b): entries near their bound exact, the others their estimate."""
        nseg, k, cols = self.u.size, self.fine + 1, self.probes
        probe, q_s = self._kinematics(np.arange(nseg), True, cols)
        t3 = probe.tau.reshape(nseg, 3, -1)
        bend = np.abs(t3[:, 0] + t3[:, 2] - 2.0 * t3[:, 1])  # (nseg, nv) [N m]
        raised = replace(probe, tau=(np.sign(t3) * (np.abs(t3) + bend[:, None, :])).reshape(
            nseg * 3, -1))
        joint = self._joint_bounds(probe, q_s)
        every: tuple[np.ndarray, ...] = ()  # (s, x, u) at every sample, once needed
        out: list[np.ndarray] = []
        for b in items:
            if isinstance(b, MotorTorques):
                r = b.ratios(raised).reshape(nseg, 3, -1).max(axis=1)
                near = np.flatnonzero((r.max(axis=1) > 1.0 - NEAR) | self.knotted())
                if near.size:
                    r[near] = b.ratios(self.samples(near, True)).reshape(
                        near.size, k, -1).max(axis=1)
            elif isinstance(b, JointSpeeds | JointAccelerations):
                r = b.ratios(joint)  # (nseg, r_b) bounds of the segments' maxima
                every = every or self.motion(np.arange(nseg))
                for row in range(r.shape[1]):
                    near = np.flatnonzero(r[:, row] > 1.0 - NEAR)
                    if near.size:
                        at = (near[:, None] * k + np.arange(k)).ravel()
                        r[near, row] = self._row(b, row, tuple(v[at] for v in every)).reshape(
                            near.size, k).max(axis=1)
            elif not b.check_names(self.system.arms):  # no rows (rest to rest)
                r = np.zeros((nseg, 0))
            else:  # any other bound: every sample
                r = b.ratios(self.samples(np.arange(nseg), False)).reshape(
                    nseg, k, -1).max(axis=1)
            out.append(r)
        return out

    def _row(self, b: JointSpeeds | JointAccelerations, row: int,
             motion: tuple[np.ndarray, ...]) -> np.ndarray:
        """Row `row` of a joint bound at samples (s, x, u), from its joint alone."""
        s_f, x_f, u_f = motion
        j = int(b.limited[row])
        q_s = self.path.derivative(s_f, 1, j, checked=True)
        if isinstance(b, JointSpeeds):
            return b.row_ratio(row, q_s * np.sqrt(x_f))
        return b.row_ratio(row, q_s * u_f + self.path.derivative(s_f, 2, j, checked=True) * x_f)

    def knotted(self) -> np.ndarray:
        """(nseg,) bool: a knot of the path's spline strictly inside the segment."""
        s, knots = self.s, self.path.breakpoints()
        k = np.searchsorted(s, knots, side="right") - 1
        inside = (k >= 0) & (k < self.u.size) & (s[np.clip(k, 0, self.u.size)] < knots)
        out = np.zeros(self.u.size, dtype=bool)
        out[k[inside]] = True
        return out

    def _joint_bounds(self, probe: CheckSamples, q_s: np.ndarray) -> CheckSamples:
        """Per segment (nseg rows): bounds of max |q'| and max |q''| over the segment from
        the probes and q_s there (JOINT BOUNDS, above); inf where the motion is not a
        quadratic between them: a knot inside, x clipped at 0 inside, a spline above cubic."""
        s, x, u = self.s, self.x, self.u
        nseg, m = u.size, (self.fine // 2) / self.fine
        x3 = np.maximum(x[:-1, None] + 2.0 * u[:, None] * (s[1:] - s[:-1])[:, None]
                        * np.array([0.0, m, 1.0]), 0.0)
        grow = 1.0 + BOUND_MARGIN
        qd = grow * quadratic_max(q_s.reshape(nseg, 3, -1), m) * np.sqrt(x3.max(axis=1))[:, None]
        qdd = grow * quadratic_max(probe.joint_qdd.reshape(nseg, 3, -1), m)
        cut = self.knotted() | (np.minimum(x[:-1], x[:-1] + 2.0 * u * (s[1:] - s[:-1])) < 0.0)
        if self.path.degree > 3:
            cut[:] = True
        qd[cut], qdd[cut] = np.inf, np.inf
        return CheckSamples(tau=np.zeros((nseg, 0)), motor_speed=qd, grip=np.zeros((nseg, 0)),
                            bar_angle=None, hands=self.system.arms, joint_qd=qd, joint_qdd=qdd)


def quadratic_max(p: np.ndarray, m: float) -> np.ndarray:
    """max |p(t)| over t in [0, 1] of the quadratic through p(0), p(m), p(1) (p: (n, 3, j),
    0 < m < 1), per (n, j): the larger end or the vertex where it lies inside."""
    p0, pm, p1 = p[:, 0], p[:, 1], p[:, 2]
    c = (pm - p0 - (p1 - p0) * m) / (m * m - m)
    b = p1 - p0 - c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(c != 0.0, -b / (2.0 * c), -1.0)
    inside = (t > 0.0) & (t < 1.0)
    vertex = np.where(inside, np.abs(p0 + t * (b + c * t)), 0.0)
    return np.maximum(np.maximum(np.abs(p0), np.abs(p1)), vertex)

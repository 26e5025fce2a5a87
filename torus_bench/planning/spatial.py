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
from torus_bench.planning.bounds import Bounds, CheckSamples, HandWrenches, MotorTorques, PathTerms
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.payload_family import PayloadFamily
from torus_bench.planning.pipeline import MAX_REFINE_ROUNDS, REFINE_FACTOR, REFINE_TARGET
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
    HiGHS where not) (pair_engine: the default is PAIR_RA_LP). The check re-solves the internal wrench at
    every fine sample (spatial_pair.pair_fine_check).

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
        profile = chosen.plan(pd, segment_rows(pd))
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
    chosen = get_planner(planner, LPSolver(), engine)
    chosen.locate = locate
    rows = segment_rows(pd)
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


# The fine check spends inverse dynamics where a torque bound is near (issue 23): rnea first at
# PROBES of every segment (its ends and middle), a per-segment estimate of the torque rows from
# them (each probe's |tau| raised by |tau(0) + tau(1) - 2 tau(1/2)| per joint: twice what a
# quadratic through the probes can overshoot them by; at N = 1000 a segment is 1/1000 of the
# path and the cubic remainder is far below that), and dense rnea only in the segments whose
# estimate exceeds 1 - NEAR. Speed and acceleration rows need no inverse dynamics: judged at
# every sample. On the random Panda paths no torque was within 10% of its bound on 99% of the
# segments (the arm is speed- and acceleration-limited unloaded): rnea at 3 instead of 11
# samples per segment. A time-optimal plan has a row at ~1 at every grid point, so a segment
# whose torques are below 1 - NEAR cannot hold the check's maximum or a row above it.
NEAR = 1e-2


def fine_check(system: SpatialSystem, path: JointPath, bounds: Bounds, s: np.ndarray,
               x: np.ndarray, u: np.ndarray, fine: int, *, screen: bool = True
               ) -> tuple[np.ndarray, list[str]]:
    """(the largest |row|/bound per segment and bound (N, r), the bounds' names) of the true
    bounds on `fine` + 1 samples per segment of the profile (x on the grid s, u per segment),
    by rnea of the motion itself.

    screen: rnea densely only in the segments where a torque bound is near (NEAR, above); the
    other segments' torque entries are their probe estimate (above the true values), every
    other bound is judged at every sample. False: rnea at every sample."""
    theta = np.linspace(0.0, 1.0, fine + 1)
    seg = np.repeat(np.arange(u.size), fine + 1)
    s_f = s[seg] + np.tile(theta, u.size) * (s[seg + 1] - s[seg])
    x_f = np.maximum(x[seg] + 2.0 * u[seg] * (s_f - s[seg]), 0.0)
    u_f = u[seg]
    q, q_s, q_ss = path.evaluate(np.clip(s_f, s[0], s[-1]))
    qd = q_s * np.sqrt(x_f)[:, None]
    qdd = q_s * u_f[:, None] + q_ss * x_f[:, None]
    items = bounds.items(system.name, system.actuator_names, system.arms)
    names = [n for b in items for n in b.check_names(system.arms)]

    def samples(tau: np.ndarray, idx: np.ndarray | slice) -> CheckSamples:
        return CheckSamples(tau=tau, motor_speed=qd[idx], grip=np.zeros((tau.shape[0], 0)),
                            bar_angle=None, hands=system.arms, joint_qd=qd[idx],
                            joint_qdd=qdd[idx])

    needs_tau = [isinstance(b, MotorTorques) for b in items]  # the rows rnea judges
    if not screen or fine < 2 or not any(needs_tau):
        tau = rnea_batch(system, q, qd, qdd)
        ratios = np.hstack([b.ratios(samples(tau, slice(None))) for b in items])
        return ratios.reshape(u.size, fine + 1, -1).max(axis=1), names
    k, nseg, nv = fine + 1, u.size, qd.shape[1]
    cols = np.array([0, fine // 2, fine])
    probe = (np.arange(nseg)[:, None] * k + cols).ravel()
    tau = np.zeros((s_f.size, nv))
    tau[probe] = rnea_batch(system, q[probe], qd[probe], qdd[probe])
    t3 = tau[probe].reshape(nseg, 3, nv)
    bend = np.abs(t3[:, 0] + t3[:, 2] - 2.0 * t3[:, 1])  # (nseg, nv) [N m]
    raised = (np.sign(t3) * (np.abs(t3) + bend[:, None, :])).reshape(-1, nv)
    estimate = [b.ratios(samples(raised, probe)).reshape(nseg, 3, -1).max(axis=1)
                for b, t in zip(items, needs_tau, strict=True) if t]
    near = np.flatnonzero(np.max([e.max(axis=1) for e in estimate], axis=0) > 1.0 - NEAR)
    if near.size:
        rest = (near[:, None] * k + np.setdiff1d(np.arange(k), cols)).ravel()
        tau[rest] = rnea_batch(system, q[rest], qd[rest], qdd[rest])
    out, est = [], iter(estimate)
    for b, t in zip(items, needs_tau, strict=True):
        r = b.ratios(samples(tau, slice(None))).reshape(nseg, k, -1).max(axis=1)
        if t:  # far segments: the estimate (their samples off the probes hold tau = 0)
            exact = r[near]
            r = next(est)
            r[near] = exact
        out.append(r)
    return np.hstack(out), names

"""Maximum payload along a path: the largest bar mass whose rest-to-rest time-optimal motion
is feasible (the paper's Sec. 6), and the static holding capacity at every pose.

Dynamic maximum: a bracket [feasible, infeasible] of the planner's feasibility verdict
(`planning.solve` raises InfeasibleError or returns a profile), narrowed to `tol_kg`. The
planners' LP verdicts are verified and doubtful ones settled by HiGHS (torus_bench/lp.py), so
a verdict is an answer, not a guess. The bracket comes from statics: every pose of the path
can be held at rest with a payload below the smallest static capacity, so a slow enough
motion exists there (a good first feasible guess), and often the dynamic maximum is that
capacity (to the grid), so the payload just above it is tried next; a moving system may pass
poses it could not hold at rest, so the dynamic maximum can exceed that minimum, and the
bracket is widened by planner evaluations until it holds a feasible and an infeasible payload.

Narrowing: bisection, except where a feasible verdict of `ra` measures how close it is to the
threshold (`controllable_margin`: where a pose must be passed with s' above a lower end, the
controllable set [lo, hi] closes as the payload grows, linearly near the threshold); two such
margins give a secant estimate of the threshold, and the payload on tol's grid just below it
is tried (then the one just above). The estimate only chooses the next payload: the bracket's
ends are always verdicts, and three estimated steps that together do not halve the bracket
are followed by a bisection step, so the answer is the same as bisection's (the largest
feasible payload on tol's grid, when feasibility is monotone in the payload) in at most about
four times its verdicts (three estimates per halving; seen on random curved paths: at most
4/3 of them, usually fewer).

Static capacity: at u = s'' = 0, x = s'^2 = 0 every bounded row (motor torque, grip force
component) is affine in the payload m and in the free internal-force coordinates y, because
the bar's mass enters the equations of motion linearly. So the capacity of one pose is an LP
in (m, y): maximise m subject to the rows; closed form for a single arm (k = 0), scipy's
HiGHS for the pair.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from torus_bench.errors import InfeasibleError, SolverError, UnknownChoiceError
from torus_bench.model.system import System, build_system
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.grip import DEFAULT_GRIP
from torus_bench.planning.payload_family import PayloadFamily
from torus_bench.planning.problem import Bounds, path_dynamics
from torus_bench.planning.solve import check_feasible, plan
from torus_bench.progress import Progress

if TYPE_CHECKING:
    from torus_bench.planning.trajectory import Trajectory

LB_PER_KG = 1.0 / 0.45359237
DEFAULT_GRIDPOINTS = 400
DEFAULT_TOL_KG = 0.01
STATIC_CAP_KG = 1e5  # a pose whose rows never bind below this is reported as unbounded (inf)
MAX_EVALUATIONS = 80
# How the bracket is narrowed to tol_kg: the secant on ra's margins with bisection as the
# safeguard (the default), or plain bisection (the reference it agrees with).
NARROWING = ("secant", "bisect")



def kg_to_lb(kg: float) -> float:
    return kg * LB_PER_KG


# --- statics ------------------------------------------------------------------------------

@dataclass(frozen=True)
class StaticCapacity:
    """Largest payload [kg] each grid pose can hold at rest (np.inf: not limited below
    STATIC_CAP_KG; negative: cannot hold even the empty bar), with the binding bounds."""

    s: np.ndarray
    capacity_kg: np.ndarray
    bounds: tuple[tuple[str, ...], ...]
    # Capacity from the rows no motion can change (their u, x and y coefficients vanish, e.g.
    # the wrist torque holding a level bar that does not rotate): above it no planner is needed.
    fixed_capacity_kg: np.ndarray | None = None
    fixed_bounds: tuple[tuple[str, ...], ...] = ()

    def fixed_violation(self, m: float) -> tuple[float, tuple[str, ...]] | None:
        """(s, bounds) of a pose whose motion-independent rows cannot carry m, else None."""
        if self.fixed_capacity_kg is None:
            return None
        bad = np.flatnonzero(self.fixed_capacity_kg < m)
        if bad.size == 0:
            return None
        j = int(bad[np.argmin(self.fixed_capacity_kg[bad])])
        return float(self.s[j]), self.fixed_bounds[j]

    @property
    def index_min(self) -> int:
        return int(np.argmin(self.capacity_kg))

    @property
    def min_kg(self) -> float:
        return float(self.capacity_kg[self.index_min])

    @property
    def s_min(self) -> float:
        return float(self.s[self.index_min])

    @property
    def bounds_min(self) -> tuple[str, ...]:
        return self.bounds[self.index_min]

    @property
    def ends_kg(self) -> float:
        """The smaller capacity of the two end poses, where the motion is at rest."""
        return float(min(self.capacity_kg[0], self.capacity_kg[-1]))


FIXED_ROW_TOL = 1e-10  # |coefficient| of u, x, y (rows scaled by their bound) counted as 0


def _affine_rows(system: System, path: WorkpiecePath, s: np.ndarray, bounds: Bounds,
                 elbow: dict[str, int] | None, family: PayloadFamily | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]:
    """Rows at rest as a0 + m a1 + Py y (each scaled by its bound): (a0, a1, Py, names, fixed),
    fixed (n, r): rows whose u, x and y coefficients vanish at every payload.

    Evaluated at payloads 0 and 1 kg (from `family` when given, on its grid); the y-columns
    must not depend on m (checked)."""
    if family is not None:
        pd0, pd1 = family.at(0.0), family.at(1.0)
    else:
        pd0 = path_dynamics(system.with_payload(0.0), path, s, bounds, elbow)
        pd1 = path_dynamics(system.with_payload(1.0), path, s, bounds, elbow)
    hi = pd0.hi[None, :]
    a0 = pd0.p0 / hi
    a1 = (pd1.p0 - pd0.p0) / hi
    Py0 = pd0.P[:, :, 2:] / hi[:, :, None]
    Py1 = pd1.P[:, :, 2:] / hi[:, :, None]
    if not np.allclose(Py0, Py1, rtol=1e-9, atol=1e-12):
        raise SolverError("static capacity: the internal-force directions depend on the payload")
    coef = np.maximum(np.abs(pd0.P / hi[:, :, None]).max(axis=2),
                      np.abs(pd1.P / hi[:, :, None]).max(axis=2))
    return a0, a1, Py0, pd0.row_names, coef < FIXED_ROW_TOL


def _capacity_single(a0: np.ndarray, a1: np.ndarray) -> tuple[float, np.ndarray]:
    """max m with -1 <= a0 + m a1 <= 1 (rows of one pose): (m, binding rows mask)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(a1 > 0, (1.0 - a0) / a1, np.where(a1 < 0, (-1.0 - a0) / a1, np.inf))
    m = float(np.min(up))
    return m, up <= m + 1e-9 * max(1.0, abs(m))


def _capacity_lp(a0: np.ndarray, a1: np.ndarray, Py: np.ndarray) -> tuple[float, np.ndarray]:
    """max m over (m, y) with -1 <= a0 + m a1 + Py y <= 1 (HiGHS): (m, binding rows mask)."""
    from scipy.optimize import linprog

    k = Py.shape[1]
    A = np.hstack([a1[:, None], Py])
    res = linprog(np.r_[-1.0, np.zeros(k)], A_ub=np.vstack([A, -A]),
                  b_ub=np.r_[1.0 - a0, 1.0 + a0],
                  bounds=[(-STATIC_CAP_KG, STATIC_CAP_KG)] + [(None, None)] * k, method="highs")
    if res.status != 0:
        raise SolverError(f"static capacity LP: HiGHS failed: {res.message}")
    m = float(res.x[0])
    if m >= STATIC_CAP_KG * (1 - 1e-9):
        return math.inf, np.zeros(a0.size, dtype=bool)
    # binding rows: those with a nonzero multiplier (the ones that stop m from growing)
    marg = np.asarray(res.ineqlin.marginals)
    r = a0.size
    return m, (np.abs(marg[:r]) + np.abs(marg[r:])) > 1e-9


def _capacity_circuits(a0: np.ndarray, a1: np.ndarray, Py: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """max m over (m, y) with -1 <= a0 + m a1 + Py y <= 1 at every pose at once, by the circuits
    of Py's rows (planning/projection_kernels.py; `_capacity_lp` is the HiGHS form of the same
    LP, kept as the independent check in the tests): (capacities, binding rows)."""
    import itertools

    from torus_bench.planning import projection_kernels as pk

    n, r, k = Py.shape
    scale = np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)  # as the projection does
    subsets = np.array(list(itertools.combinations(range(r), k + 1)), dtype=np.int64)
    upper, lower, binding = pk.capacity_circuits(np.ascontiguousarray(a0), np.ascontiguousarray(a1),
                                                 np.ascontiguousarray(Py / scale), subsets,
                                                 STATIC_CAP_KG)
    bad = np.flatnonzero(lower > upper * (1 + 1e-12) + 1e-12)
    if bad.size:
        raise SolverError(f"static capacity: no payload in [-{STATIC_CAP_KG:g}, {STATIC_CAP_KG:g}] kg "
                          f"holds pose {int(bad[0])} (rows contradict each other)")
    caps = np.where(upper >= STATIC_CAP_KG * (1 - 1e-9), np.inf, upper)
    binding[~np.isfinite(caps)] = False
    return caps, binding


def static_capacity(system: System, path: WorkpiecePath, *, gridpoints: int = DEFAULT_GRIDPOINTS,
                    force_limit: float | None = None, moment_limit: float | None = None,
                    elbow: dict[str, int] | None = None, s: np.ndarray | None = None,
                    family: PayloadFamily | None = None, limits: object = None,
                    grip: str = DEFAULT_GRIP, friction: float | None = None,
                    pad_half_height: float | None = None,
                    grip_reserve: float | None = None) -> StaticCapacity:
    """Static holding capacity [kg] at each pose of `path` (grid of `gridpoints`, or `s`, or
    the grid of `family`, whose dynamics are then used), under the grip model `grip`."""
    bounds = Bounds.for_system(system, force_limit, moment_limit, limits,  # type: ignore[arg-type]
                               grip=grip, friction=friction, pad_half_height=pad_half_height,
                               grip_reserve=grip_reserve)
    if family is not None:
        s = family.s
    s = path.grid(int(gridpoints)) if s is None else path.check_s(s)
    a0, a1, Py, names, fixed = _affine_rows(system, path, s, bounds, elbow, family)
    caps = np.empty(s.size)
    binding: list[tuple[str, ...]] = []
    fixed_caps = np.full(s.size, np.inf)
    fixed_binding: list[tuple[str, ...]] = []
    if Py.shape[2] > 0:  # the pair: all poses at once on the compiled circuits (1-D projection)
        lp_caps, lp_bind = _capacity_circuits(a0, a1, Py)
    for j in range(s.size):
        rows = np.flatnonzero(fixed[j])
        names_j: tuple[str, ...] = ()
        if rows.size:
            m, mask = _capacity_single(a0[j, rows], a1[j, rows])
            fixed_caps[j] = m
            names_j = tuple(names[rows[i]] for i in np.flatnonzero(mask))
        fixed_binding.append(names_j)
        if Py.shape[2] == 0:
            m, mask = _capacity_single(a0[j], a1[j])
        else:
            m, mask = lp_caps[j], lp_bind[j]
        caps[j] = m
        binding.append(tuple(names[i] for i in np.flatnonzero(mask)))
    return StaticCapacity(s=s, capacity_kg=caps, bounds=tuple(binding),
                          fixed_capacity_kg=fixed_caps, fixed_bounds=tuple(fixed_binding))


# --- dynamic maximum ----------------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """One verdict of the search: payload [kg], feasible or s* and the blocking bounds."""

    payload: float
    feasible: bool
    s_star: float | None
    bounds: tuple[str, ...]
    seconds: float
    by: str = "planner"  # "planner", or "statics": a motion-independent bound decided it
    # feasible `ra` verdicts: controllable_margin (1: no lower end of a controllable set
    # binds; -> 0 at the threshold), else None
    margin: float | None = None


@dataclass(frozen=True)
class PayloadResult:
    """The largest feasible payload (a verified-feasible value) and the smallest infeasible
    payload found above it (`infeasible_above`, within `tol_kg`)."""

    system: str
    path_name: str
    planner: str
    gridpoints: int
    force_limit: float | None
    tol_kg: float
    max_payload: float  # [kg] largest payload found feasible
    infeasible_above: float  # [kg] smallest payload found infeasible (> max_payload)
    limiting_s: float  # s* where the system gets stuck at infeasible_above
    limiting_bounds: tuple[str, ...]
    duration_at_max: float  # [s] time-optimal duration at max_payload (on the grid)
    static_capacity_kg: float  # smallest static holding capacity along the path [kg]
    static_capacity_s: float  # where it is smallest
    static_capacity_bounds: tuple[str, ...]  # the bounds that bind there
    static_ends_kg: float  # the smaller capacity of the two end poses (at rest there)
    history: tuple[Evaluation, ...] = field(repr=False)
    search_time: float = 0.0  # [s] wall time of the whole search, statics included
    limits: dict[str, object] | None = None  # MotionLimits.as_dict() searched with
    grip: str = DEFAULT_GRIP  # the grip model (planning/grip.py)
    friction: float | None = None
    pad_half_height: float | None = None  # cone: None = the bar's half-thickness
    grip_reserve: float | None = None  # cone: share of friction/tipping left unused
    # the checked plan at max_payload: its largest |row|/bound on the fine grid (<= 1 + 1e-3)
    # and the grid it was planned on (refined where the check needed it)
    max_ratio_at_max: float = math.nan
    checked_gridpoints: int = 0

    @property
    def max_payload_lb(self) -> float:
        return kg_to_lb(self.max_payload)

    @property
    def evaluations(self) -> int:
        """Payloads tried by the search (planner calls, plus the ones settled by statics)."""
        return len(self.history)

    @property
    def planner_calls(self) -> int:
        return sum(e.by == "planner" for e in self.history)

    @property
    def dynamic_over_static(self) -> float:
        """max_payload / smallest static capacity (> 1: the motion passes poses it could not
        hold at rest)."""
        if self.static_capacity_kg <= 0 or not math.isfinite(self.static_capacity_kg):
            return math.nan
        return self.max_payload / self.static_capacity_kg

    def as_dict(self) -> dict[str, object]:
        return {
            "system": self.system, "path_name": self.path_name, "planner": self.planner,
            "gridpoints": self.gridpoints, "force_limit": self.force_limit, "tol_kg": self.tol_kg,
            "limits": self.limits,
            "grip": self.grip, "friction": self.friction, "pad_half_height": self.pad_half_height,
            "grip_reserve": self.grip_reserve,
            "max_payload": self.max_payload, "max_payload_lb": self.max_payload_lb,
            "infeasible_above": self.infeasible_above,
            "limiting_s": self.limiting_s, "limiting_bounds": list(self.limiting_bounds),
            "duration_at_max": self.duration_at_max, "evaluations": self.evaluations,
            "planner_calls": self.planner_calls,
            "static_capacity_kg": self.static_capacity_kg,
            "static_capacity_lb": kg_to_lb(self.static_capacity_kg),
            "static_capacity_s": self.static_capacity_s,
            "static_capacity_bounds": list(self.static_capacity_bounds),
            "static_ends_kg": self.static_ends_kg,
            "dynamic_over_static": self.dynamic_over_static,
            "search_time": self.search_time,
            "max_ratio_at_max": self.max_ratio_at_max, "checked_gridpoints": self.checked_gridpoints,
            "history": [
                {"payload": e.payload, "feasible": e.feasible,
                 "s_star": e.s_star, "bounds": list(e.bounds), "seconds": e.seconds,
                 "by": e.by, "margin": e.margin}
                for e in self.history
            ],
        }


class _Search:
    """Planner calls with a log, each on `system` at its payload (a new value)."""

    def __init__(self, system: System, path: WorkpiecePath, *, planner: str, gridpoints: int,
                 force_limit: float | None, moment_limit: float | None,
                 elbow: dict[str, int] | None, progress: Progress | None,
                 static: StaticCapacity, family: PayloadFamily | None = None,
                 limits: object = None, grip: str = DEFAULT_GRIP, friction: float | None = None,
                 pad_half_height: float | None = None,
                 grip_reserve: float | None = None) -> None:
        self.system, self.path, self.static, self.family = system, path, static, family
        self.kwargs = dict(planner=planner, gridpoints=gridpoints, force_limit=force_limit,
                           moment_limit=moment_limit, elbow=elbow, limits=limits, grip=grip,
                           friction=friction, pad_half_height=pad_half_height,
                           grip_reserve=grip_reserve)
        self.progress = progress
        self.history: list[Evaluation] = []
        self.errors: dict[float, InfeasibleError] = {}
        self.reference_hi: np.ndarray | None = None  # controllable_margin's scale

    def locate_at(self, m: float) -> InfeasibleError:
        """The full infeasibility verdict at payload m: where the system gets stuck and which
        bounds block it (the search itself skipped that work)."""
        err = self.errors[m]
        if self.history and any(e.payload == m and e.by == "statics" for e in self.history):
            return err
        if self.family is not None:  # the same verdict, located, on the family's dynamics
            from torus_bench.planning.planners.base import get_planner
            from torus_bench.planning.prechecks import check_ends
            from torus_bench.planning.segments import segment_rows

            pd = self.family.at(m)
            rows = segment_rows(pd)
            chosen = get_planner(str(self.kwargs["planner"]))
            try:
                check_ends(pd, rows, chosen.name, chosen.solver)
                chosen.check_feasible(pd, rows)
            except InfeasibleError as exc:
                return exc
        try:
            check_feasible(self.system.with_payload(m), self.path,
                           **self.kwargs)  # type: ignore[arg-type]
        except InfeasibleError as exc:
            return exc
        return err

    def feasible(self, m: float) -> bool:
        return self.verdict(m)[0]

    def margins(self) -> list[tuple[float, float]]:
        """(payload, margin) of the feasible verdicts with a margin so far."""
        return [(e.payload, e.margin) for e in self.history if e.feasible and e.margin is not None]

    def verdict(self, m: float) -> tuple[bool, float | None]:
        """(feasible at payload m, controllable_margin of a feasible `ra` verdict or None)."""
        if len(self.history) >= MAX_EVALUATIONS:
            raise SolverError(f"payload search: no bracket after {MAX_EVALUATIONS} planner calls")
        t0 = time.perf_counter()
        fixed = self.static.fixed_violation(m)
        try:
            if fixed is not None:
                raise InfeasibleError("a bound no motion can change is exceeded at rest",
                                      s_star=fixed[0], bounds=fixed[1],
                                      planner=str(self.kwargs["planner"]))
            # s* and the blocking bounds are located once, at the end (`locate_at`)
            margin = None
            if self.family is not None:  # the dynamics at m without Pinocchio
                margin = self._check_family(m)
            else:
                check_feasible(self.system.with_payload(m), self.path, locate=False,
                               **self.kwargs)  # type: ignore[arg-type]
        except InfeasibleError as exc:
            ev = Evaluation(m, False, exc.s_star, exc.bounds, time.perf_counter() - t0,
                            "planner" if fixed is None else "statics")
            self.errors[m] = exc
        else:
            ev = Evaluation(m, True, None, (), time.perf_counter() - t0, margin=margin)
        self.history.append(ev)
        if self.progress is not None:
            verdict = ("feasible" if ev.feasible
                       else f"infeasible at s* = {ev.s_star:.4f}"
                       + (" (statics)" if ev.by == "statics" else ""))
            n = len(self.history)
            self.progress(n, None, f"  [{n:2d}] {self.system.name} {m:10.4f} kg: {verdict} "
                                   f"({ev.seconds:.2f} s)")
        return ev.feasible, ev.margin


    def _check_family(self, m: float) -> float | None:
        """check_feasible(locate=False) on the family's dynamics at m; `ra`'s backward pass
        also gives the controllable_margin of a feasible verdict (the others: None)."""
        from torus_bench.planning.planners.base import get_planner
        from torus_bench.planning.planners.ra import ReachabilityPlanner
        from torus_bench.planning.segments import segment_rows

        pd = self.family.at(m)  # type: ignore[union-attr]
        chosen = get_planner(str(self.kwargs["planner"]))
        chosen.locate = False
        rows = segment_rows(pd)
        if isinstance(chosen, ReachabilityPlanner):
            lo, hi = chosen.sets(pd, rows)
            if self.reference_hi is None:
                self.reference_hi = hi
            return controllable_margin(lo, hi, self.reference_hi)
        chosen.check_feasible(pd, rows)
        return None


def controllable_margin(lo: np.ndarray, hi: np.ndarray, reference_hi: np.ndarray) -> float:
    """How far a feasible verdict is from the threshold: min over the interior grid points of
    (hi_i - lo_i) / reference_hi_i, K_i = [lo_i, hi_i] the controllable sets of s'^2 and
    reference_hi the upper ends at a smaller payload (the search's first feasible verdict),
    clipped to [0, 1]. A heavier bar shrinks the sets, and at the threshold one closes: its
    lower end meets its upper end (a pose that must be passed fast enough, e.g. one the system
    cannot hold at rest) or the upper end falls to 0 (the motion would have to halt). Case 1's
    pair, N = 400: 0.88, 0.52, 0.20, 0.052, 0.0054 at 140.5, 140.77, 141.0, 141.1, 141.13 kg
    (threshold 141.13, linear from ~140.4 kg); random path 0's pair, upper end to 0: linear
    within 2% over the last 0.3 kg."""
    ref, h, lo_ = reference_hi[1:-1], hi[1:-1], lo[1:-1]
    ok = ref > 0.0
    if not ok.any():
        return 1.0
    return float(np.clip(np.min((h[ok] - lo_[ok]) / ref[ok]), 0.0, 1.0))


def _grid_round(m: float, tol: float) -> float:
    """Payloads on the grid of tol (0.01 kg): readable and reproducible."""
    return round(round(m / tol) * tol, 10)


def max_payload(system: str | System, path: WorkpiecePath, force_limit: float | None = None, *,
                planner: str = "ra", gridpoints: int = DEFAULT_GRIDPOINTS,
                tol_kg: float = DEFAULT_TOL_KG, moment_limit: float | None = None,
                elbow: dict[str, int] | None = None, progress: Progress | None = None,
                static: StaticCapacity | None = None, reuse_dynamics: bool = True,
                limits: object = None, grip: str = DEFAULT_GRIP, friction: float | None = None,
                pad_half_height: float | None = None, grip_reserve: float | None = None,
                narrowing: str = "secant") -> PayloadResult:
    """Largest payload [kg] carried rest to rest along `path` in minimum time, to `tol_kg`.

    `system` is a name ('left', 'right', 'pair') or a System (at any payload: the search makes its own).
    reuse_dynamics: build the path dynamics once for all payloads (torus_bench.payload_family:
    two Pinocchio passes) and give the verdicts those; False calls path_dynamics per payload.
    Assumes that feasibility is monotone in the payload near the threshold (a heavier bar
    never helps the motors). Raises InfeasibleError if even payload 0 cannot be carried.
    `limits`: a LimitSpec/MotionLimits (joint limits, motor model, boundary speeds); with the
    `linear` motor model the verdicts need the tangent refinement of `solve`, so the path
    dynamics are rebuilt per payload (reuse_dynamics is ignored).
    `narrowing`: "secant" (estimates from `ra`'s controllable_margin where it has one,
    bisection otherwise) or "bisect" (plain bisection); both return the same payloads.
    """
    if not (math.isfinite(tol_kg) and tol_kg > 0):
        raise ValueError(f"tol_kg must be > 0, got {tol_kg!r}")
    if narrowing not in NARROWING:
        raise UnknownChoiceError("narrowing", narrowing, NARROWING)
    t_start = time.perf_counter()
    sysm = build_system(system) if isinstance(system, str) else system
    bounds = Bounds.for_system(sysm, force_limit, moment_limit, limits,  # type: ignore[arg-type]
                               grip=grip, friction=friction, pad_half_height=pad_half_height,
                               grip_reserve=grip_reserve)
    limits = bounds.limits
    if bounds.motion_limits(sysm.name).linear:
        reuse_dynamics = False
    family = None
    if reuse_dynamics:
        family = PayloadFamily.build(sysm, path, path.grid(int(gridpoints)), bounds, elbow)
    if static is None:
        static = static_capacity(sysm, path, gridpoints=gridpoints, force_limit=force_limit,
                                 moment_limit=moment_limit, elbow=elbow, family=family,
                                 limits=limits, grip=grip, friction=friction,
                                 pad_half_height=pad_half_height,
                                 grip_reserve=grip_reserve)
    search = _Search(sysm, path, planner=planner, gridpoints=gridpoints,
                     force_limit=force_limit, moment_limit=moment_limit, elbow=elbow,
                     progress=progress, static=static, family=family, limits=limits,
                     grip=grip, friction=friction, pad_half_height=pad_half_height,
                     grip_reserve=grip_reserve)
    lo, hi = _bracket(search, static, tol_kg)
    if narrowing == "secant":
        lo, hi = _narrow(lo, hi, tol_kg, search.verdict, search.margins())
    else:
        lo, hi = _narrow(lo, hi, tol_kg, lambda m: (search.feasible(m), None))
    # The grid verdicts decided the search; the answer is a CHECKED plan: the motion at the
    # maximum is planned and checked on the fine grid (refined where a bound is exceeded
    # between grid points, planning.solve.plan). Where that fails (exactly at the threshold
    # the forward pass can halt; on a curved path a bound can break between grid points
    # beyond what refinement repairs) the payload steps down, and the checked verdicts are
    # bisected to tol_kg between the last checked success and failure.
    kw = dict(planner=planner, gridpoints=gridpoints, force_limit=force_limit,
              moment_limit=moment_limit, elbow=elbow, limits=limits, grip=grip,
              friction=friction, pad_half_height=pad_half_height,
              grip_reserve=grip_reserve)
    traj, lo, hi = _checked_maximum(sysm, path, search, lo, hi, tol_kg, kw)
    duration_at_max = traj.duration
    err = search.locate_at(hi)
    return PayloadResult(
        system=sysm.name, path_name=getattr(path, "name", "path"), planner=planner,
        gridpoints=int(gridpoints), force_limit=force_limit, tol_kg=tol_kg,
        max_payload=lo, infeasible_above=hi, limiting_s=err.s_star, limiting_bounds=err.bounds,
        duration_at_max=duration_at_max,
        static_capacity_kg=static.min_kg, static_capacity_s=static.s_min,
        static_capacity_bounds=static.bounds_min, static_ends_kg=static.ends_kg,
        history=tuple(search.history), search_time=time.perf_counter() - t_start,
        limits=None if limits is None else limits.as_dict(),
        grip=grip, friction=friction, pad_half_height=pad_half_height,
        grip_reserve=bounds.grip_reserve if grip == "cone" else None,
        max_ratio_at_max=traj.max_ratio, checked_gridpoints=traj.gridpoints,
    )


def _checked_maximum(sysm: System, path: WorkpiecePath, search: _Search, lo: float, hi: float,
                     tol: float, kw: dict[str, object]) -> tuple[Trajectory, float, float]:
    """(checked plan at lo, lo, hi): lo the largest payload (to tol) whose plan passes the
    fine-grid check, hi a failing one above it."""
    def checked(m: float) -> Trajectory | None:
        try:
            return plan(sysm.with_payload(m), path, **kw)  # type: ignore[arg-type]
        except InfeasibleError as exc:
            search.errors[m] = exc
            return None

    traj = checked(lo)
    if traj is not None:
        return traj, lo, hi
    step = tol
    while traj is None:  # step down, doubling, to a checked success
        if lo <= 0.0:
            raise search.errors[lo]
        hi, lo = lo, _grid_round(max(lo - step, 0.0), tol)
        traj, step = checked(lo), 2.0 * step
    best = {lo: traj}

    def passes(m: float) -> bool:  # the checked verdict, keeping each passing plan
        found = checked(m)
        if found is not None:
            best[m] = found
        return found is not None

    lo, hi = _narrow(lo, hi, tol, lambda m: (passes(m), None))
    return best[lo], lo, hi


def _narrow(lo: float, hi: float, tol: float,
            verdict: Callable[[float], tuple[bool, float | None]],
            margins: list[tuple[float, float]] | None = None) -> tuple[float, float]:
    """Narrow a feasible lo and an infeasible hi to within tol (trial payloads on tol's grid).

    verdict(m) = (feasible, margin): a margin in [0, 1) of a feasible verdict (falling to 0 at
    the threshold, `controllable_margin`) is kept with the `margins` known before; the two
    largest feasible payloads with a margin give a secant estimate of the threshold, and the
    trial is the payload on tol's grid just below it (just above lo when that is lo itself).
    Safeguards: an estimate outside (lo, hi), a margin that does not fall, or three estimated
    trials in a row that leave more than half of the bracket give a bisection step (three:
    the estimates approach the threshold from below, and the third is typically lo + tol,
    the test that ends the search). The ends are always verdicts: the result is bisection's
    when the verdict is monotone in m."""
    known = sorted(p for p in (margins or []) if p[1] < 1.0)
    width, estimated = hi - lo, 0
    while hi - lo > tol * (1 + 1e-9):
        mid = _secant_trial(lo, hi, tol, known) if estimated < 3 else None
        if mid is None:
            mid, estimated, width = _grid_round(0.5 * (lo + hi), tol), 0, hi - lo
            if mid <= lo or mid >= hi:
                mid = 0.5 * (lo + hi)
        else:
            estimated += 1
        ok, margin = verdict(mid)
        if ok:
            lo = mid
            if margin is not None and margin < 1.0:
                known = sorted([*known, (mid, margin)])
        else:
            hi = mid
        if hi - lo <= 0.5 * width:  # the estimates earn their place: no bisection owed
            estimated, width = 0, hi - lo
    return lo, hi


def _secant_trial(lo: float, hi: float, tol: float, known: list[tuple[float, float]]
                  ) -> float | None:
    """The grid payload just below the secant root of the two largest known margins <= lo
    (lo + tol when that root is within tol above lo), or None (no estimate inside (lo, hi))."""
    below = [p for p in known if p[0] <= lo]
    if len(below) < 2:
        return None
    (m1, r1), (m2, r2) = below[-2], below[-1]
    if not r1 > r2:
        return None
    root = m2 + r2 * (m2 - m1) / (r1 - r2)
    if not math.isfinite(root):
        return None
    trial = _grid_round(max(math.floor(root / tol + 1e-9) * tol, lo + tol), tol)
    return trial if lo < trial < hi else None


def _bracket(search: _Search, static: StaticCapacity, tol: float) -> tuple[float, float]:
    """A feasible lo and an infeasible hi, starting from the static capacity."""
    guess = static.min_kg
    if not math.isfinite(guess):
        guess = 100.0
    # A step of a few percent: the dynamic maximum is usually within it of the static one.
    step = max(0.02 * abs(guess), 4 * tol)
    lo_try = _grid_round(max(guess - tol, 0.0), tol)
    # The dynamic maximum is often the static one to the grid's accuracy: the weakest pose is
    # an end pose (held at rest there), or a bound that motion barely changes binds all along
    # (the pair's 200 N grip force); so the payload just above it is tried first (on the
    # paper suite and random curved paths 3 verdicts then decide where bisection from a 2%
    # step took 7-8; where the motion does carry more, it costs one verdict).
    if search.feasible(lo_try):
        lo = lo_try
        hi = _grid_round(lo + 2 * tol, tol)
        if not search.feasible(hi):
            return lo, hi
        lo, hi = hi, _grid_round(hi + step, tol)
        while search.feasible(hi):
            lo, step = hi, 2.0 * step
            hi = _grid_round(lo + step, tol)
        return lo, hi
    hi = lo_try
    while True:
        if hi <= 0.0:
            err = search.errors[hi]
            raise InfeasibleError(f"{search.system.name} cannot move along the path even with "
                                  "payload 0", s_star=err.s_star, bounds=err.bounds,
                                  planner=err.planner)
        lo = _grid_round(max(hi - step, 0.0), tol)
        if search.feasible(lo):
            return lo, hi
        hi, step = lo, 2.0 * step

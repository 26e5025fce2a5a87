"""Maximum payload along a path: the largest bar mass whose rest-to-rest time-optimal motion
is feasible (the paper's Sec. 6), and the static holding capacity at every pose.

Dynamic maximum: a bracket [feasible, infeasible] of the planner's feasibility verdict
(`planning.pipeline` raises InfeasibleError or returns a profile), narrowed to `tol_kg`. The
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
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from torus_bench.errors import InfeasibleError, SolverError, UnknownChoiceError
from torus_bench.model.system import System, build_system
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.bounds import Bounds, BoundsLike
from torus_bench.planning.grip import DEFAULT_GRIP
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.payload_family import PayloadFamily
from torus_bench.planning.pipeline import check_feasible, dynamics_verdict, plan
from torus_bench.planning.statics import DEFAULT_GRIDPOINTS, StaticCapacity, static_capacity
from torus_bench.progress import Progress

if TYPE_CHECKING:
    from torus_bench.planning.trajectory import Trajectory

LB_PER_KG = 1.0 / 0.45359237
DEFAULT_TOL_KG = 0.01
MAX_EVALUATIONS = 80
# How the bracket is narrowed to tol_kg: the secant on ra's margins with bisection as the
# safeguard (the default), or plain bisection (the reference it agrees with).
NARROWING = ("secant", "bisect")
P = TypeVar("P")  # a checked plan: planar Trajectory, URDF SpatialPlan



def kg_to_lb(kg: float) -> float:
    return kg * LB_PER_KG


# --- dynamic maximum ----------------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """One verdict of the search: payload [kg], feasible or s* and the blocking bounds."""

    payload: float
    feasible: bool
    s_star: float | None
    bounds: tuple[str, ...]
    seconds: float
    # "planner", or "statics": a motion-independent bound decided it; the URDF search
    # (studies.spatial): "grid" (a grid verdict on the rows) or "checked" (plan_spatial)
    by: str = "planner"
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

    def __init__(self, system: System, path: WorkpiecePath, bounds: Bounds, *, settings: SearchSettings,
                 static: StaticCapacity, family: PayloadFamily | None,
                 progress: Progress | None) -> None:
        self.system, self.path, self.bounds = system, path, bounds
        self.settings, self.static, self.family = settings, static, family
        self.planner = settings.planner
        self.options = PlanOptions(elbow=settings.elbow)
        self.progress = progress
        self.history: list[Evaluation] = []
        self.errors: dict[float, InfeasibleError] = {}
        self.reference_hi: np.ndarray | None = None  # controllable_margin's scale

    def _check(self, m: float, locate: bool) -> None:
        check_feasible(self.system.with_payload(m), self.path, self.bounds, planner=self.planner,
                       gridpoints=self.settings.gridpoints, locate=locate, options=self.options)

    def locate_at(self, m: float) -> InfeasibleError:
        """The full infeasibility verdict at payload m: where the system gets stuck and which
        bounds block it (the search itself skipped that work)."""
        err = self.errors[m]
        if self.history and any(e.payload == m and e.by == "statics" for e in self.history):
            return err
        if self.family is not None:  # the same verdict, located, on the family's dynamics
            try:
                dynamics_verdict(self.family.at(m), planner=self.planner, locate=True)
            except InfeasibleError as exc:
                return exc
        try:
            self._check(m, locate=True)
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
                                      s_star=fixed[0], bounds=fixed[1], planner=self.planner)
            # s* and the blocking bounds are located once, at the end (`locate_at`)
            margin = None
            if self.family is not None:  # the dynamics at m without Pinocchio
                margin = self._check_family(m)
            else:
                self._check(m, locate=False)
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
        """The verdict (locate=False) on the family's dynamics at m; `ra`'s backward pass also
        gives the controllable_margin of a feasible verdict (the others: None)."""
        sets = dynamics_verdict(self.family.at(m), planner=self.planner)  # type: ignore[union-attr]
        if sets is None:
            return None
        lo, hi = sets
        if self.reference_hi is None:
            self.reference_hi = hi
        return controllable_margin(lo, hi, self.reference_hi)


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


@dataclass(frozen=True)
class SearchSettings:
    """How the payload search plans: `planner` on `gridpoints` points, to `tol_kg` [kg];
    elbow branches; `narrowing` "secant" (estimates from `ra`'s controllable_margin where it
    has one, bisection otherwise) or "bisect" (plain bisection), both give the same payloads;
    `reuse_dynamics`: build the path dynamics once for all payloads (planning.payload_family:
    two Pinocchio passes; ignored with linear motors, whose verdicts need the tangent
    refinement of `solve`)."""

    planner: str = "ra"
    gridpoints: int = DEFAULT_GRIDPOINTS
    tol_kg: float = DEFAULT_TOL_KG
    elbow: dict[str, int] | None = None
    narrowing: str = "secant"
    reuse_dynamics: bool = True
    static: StaticCapacity | None = None  # the path's static capacity if already known

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tol_kg) and self.tol_kg > 0):
            raise ValueError(f"tol_kg must be > 0, got {self.tol_kg!r}")
        if self.narrowing not in NARROWING:
            raise UnknownChoiceError("narrowing", self.narrowing, NARROWING)


def max_payload(system: str | System, path: WorkpiecePath, bounds: BoundsLike = None, *,
                planner: str = "ra", gridpoints: int = DEFAULT_GRIDPOINTS,
                tol_kg: float = DEFAULT_TOL_KG, progress: Progress | None = None,
                settings: SearchSettings | None = None) -> PayloadResult:
    """Largest payload [kg] carried rest to rest along `path` in minimum time, to `tol_kg`.

    Assumes that feasibility is monotone in the payload near the threshold (a heavier bar
    never helps the motors).

    Args:
        system: a name ('left', 'right', 'pair') or a System (at any payload: the search makes
            its own).
        path: the workpiece path.
        bounds: a Bounds value, a sequence of Bound objects, or None (the system's defaults).
        planner, gridpoints, tol_kg: the planner, its grid and the answer's resolution [kg]
            (shorthands of `settings`' fields; `settings` wins where given).
        progress: called with each verdict.
        settings: SearchSettings (elbow, narrowing, reuse_dynamics, a known static capacity).

    Returns:
        The PayloadResult: the maximum, the infeasible payload above it, where and why.

    Raises:
        InfeasibleError if even payload 0 cannot be carried; LimitError, ValueError,
        UnknownChoiceError for bad settings.
    """
    if isinstance(bounds, int | float) and not isinstance(bounds, bool):
        raise TypeError("max_payload's third argument is the bounds (planning.bounds.Bounds, "
                        "e.g. Bounds.for_system(system, force_limit=200.0)), not a number")
    settings = settings or SearchSettings(planner=planner, gridpoints=int(gridpoints), tol_kg=tol_kg)
    t_start = time.perf_counter()
    sysm = build_system(system) if isinstance(system, str) else system
    bounds = Bounds.of(sysm, bounds)
    tol_kg = settings.tol_kg
    reuse = settings.reuse_dynamics and not bounds.motion_limits(sysm.name).linear
    family = None
    if reuse:
        family = PayloadFamily.build(sysm, path, path.grid(int(settings.gridpoints)), bounds,
                                     settings.elbow)
    static = settings.static
    if static is None:
        static = static_capacity(sysm, path, bounds, gridpoints=settings.gridpoints,
                                 family=family, elbow=settings.elbow)
    search = _Search(sysm, path, bounds, settings=settings, static=static, family=family,
                     progress=progress)
    lo, hi = _bracket(search, static, tol_kg)
    if settings.narrowing == "secant":
        lo, hi = _narrow(lo, hi, tol_kg, search.verdict, search.margins())
    else:
        lo, hi = _narrow(lo, hi, tol_kg, lambda m: (search.feasible(m), None))
    # The grid verdicts decided the search; the answer is a CHECKED plan: the motion at the
    # maximum is planned and checked on the fine grid (refined where a bound is exceeded
    # between grid points, planning.pipeline.plan). Where that fails (exactly at the threshold
    # the forward pass can halt; on a curved path a bound can break between grid points
    # beyond what refinement repairs) the payload steps down, and the checked verdicts are
    # bisected to tol_kg between the last checked success and failure.
    traj, lo, hi = _checked_maximum(search, lo, hi, tol_kg)
    err = search.locate_at(hi)
    model = bounds.grip_model
    return PayloadResult(
        system=sysm.name, path_name=getattr(path, "name", "path"), planner=settings.planner,
        gridpoints=int(settings.gridpoints), force_limit=bounds.force_limit, tol_kg=tol_kg,
        max_payload=lo, infeasible_above=hi, limiting_s=err.s_star, limiting_bounds=err.bounds,
        duration_at_max=traj.duration,
        static_capacity_kg=static.min_kg, static_capacity_s=static.s_min,
        static_capacity_bounds=static.bounds_min, static_ends_kg=static.ends_kg,
        history=tuple(search.history), search_time=time.perf_counter() - t_start,
        limits=None if bounds.limits is None else bounds.limits.as_dict(),
        grip=model.name, friction=model.friction, pad_half_height=model.pad_half_height,
        grip_reserve=model.grip_reserve if model.name == "cone" else None,
        max_ratio_at_max=traj.max_ratio, checked_gridpoints=traj.gridpoints,
    )


def _checked_maximum(search: _Search, lo: float, hi: float, tol: float
                     ) -> tuple[Trajectory, float, float]:
    """(checked plan at lo, lo, hi): lo the largest payload (to tol) whose plan passes the
    fine-grid check, hi a failing one above it."""
    def checked(m: float) -> Trajectory | None:
        try:
            return plan(search.system.with_payload(m), search.path, search.bounds,
                        planner=search.planner, gridpoints=search.settings.gridpoints,
                        options=search.options)
        except InfeasibleError as exc:
            search.errors[m] = exc
            return None

    return checked_search(checked, lo, hi, tol, search.errors)


def checked_search(checked: Callable[[float], P | None], lo: float, hi: float, tol: float,
                   errors: dict[float, InfeasibleError]) -> tuple[P, float, float]:
    """(checked plan at lo, lo, hi) from the grid verdicts' bracket [lo, hi]: `checked(m)` is
    the checked plan at payload m or None (then it has put its InfeasibleError in `errors`).
    Where lo's fails, the payload steps down from it by steps that double to a checked
    success, and the checked verdicts are bisected to tol between it and the last failure.

    Raises:
        the InfeasibleError of payload 0 when even its checked plan fails.
    """
    found = checked(lo)
    if found is not None:
        return found, lo, hi
    step = tol
    while found is None:  # step down, doubling, to a checked success
        if lo <= 0.0:
            raise errors[lo]
        hi, lo = lo, _grid_round(max(lo - step, 0.0), tol)
        found, step = checked(lo), 2.0 * step
    best = {lo: found}

    def passes(m: float) -> bool:  # the checked verdict, keeping each passing plan
        plan_m = checked(m)
        if plan_m is not None:
            best[m] = plan_m
        return plan_m is not None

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

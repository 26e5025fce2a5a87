"""Studies on URDF systems (robots/systems/*.toml): which systems are spatial, the bounds a
user's options give them, the samples of a plan, and the maximum payload.

The planning itself is planning.spatial (one door into the core): plan_spatial for a checked
plan, grid_verdict on spatial_payload_family's rows (affine in the payload: two passes for all
payloads) for the search's verdicts; a payload is a new system value, `system.with_payload(m)`,
planned with the same bounds. The search assumes,
as studies.payload does, that feasibility is monotone in the payload near the threshold.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError, UnknownChoiceError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.limits import check_rate_range
from torus_bench.model.spatial import SpatialSystem
from torus_bench.model.system import SYSTEMS
from torus_bench.model.system_file import system_file_names
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.planning.bounds import Bounds, CheckSamples, MotorTorques
from torus_bench.planning.prechecks import MAX_PAYLOAD_KG, MAX_TORQUE_LIMIT, MIN_BOUND
from torus_bench.planning.spatial import (
    SpatialPlan,
    fine_check,
    grid_verdict,
    locate_infeasible,
    plan_spatial,
    solve_spatial,
    spatial_bounds,
    spatial_payload_family,
)
from torus_bench.planning.spatial_pair import Profile, rest_ratio
from torus_bench.planning.trajectory import segment_times
from torus_bench.progress import Progress
from torus_bench.studies.payload import (
    DEFAULT_TOL_KG,
    Evaluation,
    _narrow,
    checked_search,
    controllable_margin,
    kg_to_lb,
)

# The first upper guess of the payload bracket [kg] (a Panda is rated 3 kg); doubled while
# feasible, up to planning.prechecks.MAX_PAYLOAD_KG.
FIRST_GUESS_KG = 4.0
# The first widening step past payload_guess, as a fraction of it: on random-panda's paths the
# maxima were 1.005-1.16x the guess (panda_reach 1.07, panda_wave 1.22).
GUESS_STEP = 0.05
# The pair's guess (payload_guess): poses held at rest, the secant's stop and its step cap
# (~0.3 s a pass over 40 segments' ends at a load of 7).
REST_POSES = 41
REST_TOL = 2e-3
REST_STEPS = 8
MAX_EVALUATIONS = 80  # doubling to MAX_PAYLOAD_KG and bisecting to 1e-6 kg take under 40


def system_kind(name: str) -> str:
    """"planar" for the paper's systems (left, right, pair), "spatial" for a system file's
    name (robots/systems: panda, panda-pair, ...) or a path to a system file (*.toml).

    Raises:
        UnknownChoiceError naming every system there is.
    """
    if name in SYSTEMS:
        return "planar"
    if name.endswith(".toml") or name in system_file_names():
        return "spatial"
    raise UnknownChoiceError("system", name, SYSTEMS + system_file_names())


def spatial_names() -> tuple[str, ...]:
    """The URDF systems of robots/systems, by name."""
    return system_file_names()


def _per_joint(system: SpatialSystem, option: str, value: float | tuple[float, ...] | None,
               default: np.ndarray) -> np.ndarray:
    """One value for every joint or one per joint (inf: none), each > 0 and in the range the
    planners resolve (model.limits.RATE_RANGES, as for the planar systems: 1e-6 rad/s was an
    'infeasible' answer for a motion that is only slow)."""
    if value is None:
        return default
    values = np.full(system.nv, float(value)) if isinstance(value, int | float) else (
        np.asarray(value, dtype=float))
    if values.shape != (system.nv,):
        raise LimitError(f"{option}: {system.name} has {system.nv} joints "
                         f"({', '.join(system.joint_names)}), got {values.size} values")
    if np.isnan(values).any() or (values <= 0).any():
        raise LimitError(f"{option} must be > 0 (inf: none), got {values.tolist()}")
    check_rate_range(option.removeprefix("--").replace("-", " "), values)
    return values


def spatial_plan_bounds(system: SpatialSystem, *, torque_limits: list[float] | None = None,
                        force_limit: float | None = None, moment_limit: float | None = None,
                        joint_velocity: float | tuple[float, ...] | None = None,
                        joint_acceleration: float | tuple[float, ...] | None = None,
                        start_speed: float = 0.0, end_speed: float = 0.0) -> Bounds:
    """The bounds of a URDF system from a user's options (None: the system's own limits,
    planning.spatial.spatial_bounds).

    Args:
        system: the SpatialSystem.
        torque_limits: [N m], one per joint (default: the URDF's efforts).
        force_limit, moment_limit: bounds on each hand's grip force [N] / moment [N m]
            components (two or more arms only).
        joint_velocity, joint_acceleration: [rad/s], [rad/s^2]: one for every joint or one per
            joint (default: the URDF's / the system file's).
        start_speed, end_speed: the path speed s' at the ends [1/s] (default rest to rest).

    Returns:
        The Bounds value.

    Raises:
        LimitError for a bad number, a count that does not fit the joints, or a grip bound on
        a single arm.
    """
    for name, value in (("--force-limit", force_limit), ("--moment-limit", moment_limit)):
        if value is None:
            continue
        if len(system.arms) < 2:
            raise LimitError(f"{name} bounds the hands' grip of a pair of arms: {system.name} is "
                             "one arm holding the box rigidly (its grip carries the whole load)")
        if not (math.isfinite(value) and value > 0):
            raise LimitError(f"{name} must be a finite value > 0, got {value!r}")
    for name, value in (("--start-speed", start_speed), ("--end-speed", end_speed)):
        if not (math.isfinite(value) and value >= 0):
            raise LimitError(f"{name} must be a finite path speed >= 0 [1/s], got {value!r}")
    base = spatial_bounds(system, force_limit, moment_limit)  # the hands' wrench: HandWrenches
    lim = base.motion_limits(system.name)
    lim = replace(lim, velocity=_per_joint(system, "--joint-velocity-limit", joint_velocity,
                                           lim.velocity),
                  acceleration=_per_joint(system, "--joint-acceleration-limit", joint_acceleration,
                                          lim.acceleration),
                  start_speed=float(start_speed), end_speed=float(end_speed))
    tau = base.torque_limits
    if torque_limits is not None:
        tau = np.asarray(torque_limits, dtype=float)
        if tau.shape != (system.nv,):
            raise LimitError(f"--torque-limits: {system.name} has {system.nv} motors, got "
                             f"{tau.size} values")
        if not (np.isfinite(tau).all() and (tau > 0).all()):
            raise LimitError(f"--torque-limits must be finite and > 0 [N m], got {tau.tolist()}")
        # the planar systems' magnitudes (planning/prechecks.py check_problem): rows are divided
        # by their bounds, and with no bound below the planners' cap on s'^2 the cap decides
        if (tau < MIN_BOUND).any():
            raise LimitError(f"bounds must be >= {MIN_BOUND:g} (rows are divided by them), got "
                             f"torque limits {', '.join(f'{v:g}' for v in tau[tau < MIN_BOUND])} N m")
        if tau.min() > MAX_TORQUE_LIMIT and np.isinf(lim.velocity).all() \
                and np.isinf(lim.acceleration).all():
            raise LimitError(f"at least one torque limit must be <= {MAX_TORQUE_LIMIT:g} N m, or a "
                             "joint speed or acceleration limit finite (with none the planners' "
                             f"cap on s'^2 would decide the duration), got {tau.min():g} N m and up")
    return replace(base, torque_limits=tau, limits=lim)


def plan_samples(plan: Profile, path: Any, system: SpatialSystem) -> dict[str, np.ndarray]:
    """The planned motion on its grid: t [s], s, s' [1/s], s'' [1/s^2] (per grid point: the
    next segment's; the last the previous one's) and, for a joint path, q, q', q'' per joint
    and the motor torques tau [N m] (inverse dynamics of that motion)."""
    t = np.concatenate([[0.0], np.cumsum(segment_times(plan.s, plan.x))])
    sd = np.sqrt(np.maximum(plan.x, 0.0))
    sdd = np.append(plan.u, plan.u[-1]) if plan.u.size else np.zeros_like(plan.s)
    out = {"t": t, "s": plan.s, "sd": sd, "sdd": sdd}
    if isinstance(path, JointPath):
        q, q_s, q_ss = path.evaluate(plan.s)
        qd, qdd = q_s * sd[:, None], q_s * sdd[:, None] + q_ss * plan.x[:, None]
        out.update(q=q, qd=qd, qdd=qdd, tau=rnea_batch(system, q, qd, qdd))
    elif getattr(plan, "q", None) is not None:  # a plan that carries its joint motion
        out["q"] = np.asarray(plan.q)  # type: ignore[attr-defined]
    return out


def bound_peaks(system: SpatialSystem, path: Any, bounds: Bounds,
                plan: SpatialPlan) -> dict[str, float] | None:
    """The largest |row|/bound of every bound on the plan's fine grid, by name (one arm on a
    joint path: planning.spatial.fine_check at every sample, since the screened check holds
    estimates where a bound is far; otherwise what the plan carries, or None)."""
    if isinstance(path, JointPath) and len(system.arms) == 1:
        ratios, names = fine_check(system, path, bounds, plan.s, plan.x, plan.u, plan.fine,
                                   screen=False)
        return {n: float(r) for n, r in zip(names, ratios.max(axis=0), strict=True)}
    peaks = getattr(plan, "bound_ratios", None)
    return None if peaks is None else {str(k): float(v) for k, v in dict(peaks).items()}


# --- maximum payload -----------------------------------------------------------------------

@dataclass(frozen=True)
class SpatialPayloadResult:
    """The largest payload [kg] found feasible (plan_spatial returned a checked plan) and the
    smallest found infeasible above it (`infeasible_above`, within `tol_kg`: by a grid verdict
    or a checked plan; None when MAX_PAYLOAD_KG itself was feasible), where and why it is
    infeasible there. `history`: every verdict, by "grid" (planning.spatial.grid_verdict on
    the payload family's rows) or "checked" (plan_spatial)."""

    system: str
    path_name: str
    planner: str
    gridpoints: int
    tol_kg: float
    max_payload: float
    infeasible_above: float | None
    limiting_s: float | None
    limiting_bounds: tuple[str, ...]
    duration_at_max: float
    max_ratio_at_max: float
    checked_gridpoints: int
    history: tuple[Evaluation, ...] = field(repr=False)
    search_time: float = 0.0
    bounds: dict[str, object] | None = None

    @property
    def evaluations(self) -> int:
        """Payloads judged: grid verdicts and checked plans."""
        return len(self.history)

    @property
    def grid_verdicts(self) -> int:
        return sum(e.by == "grid" for e in self.history)

    @property
    def checked_plans(self) -> int:
        """plan_spatial calls (1 where the checked plan at the grid's maximum passes)."""
        return sum(e.by == "checked" for e in self.history)

    def as_dict(self) -> dict[str, object]:
        return {
            "system": self.system, "path_name": self.path_name, "planner": self.planner,
            "gridpoints": self.gridpoints, "tol_kg": self.tol_kg,
            "max_payload": self.max_payload, "max_payload_lb": kg_to_lb(self.max_payload),
            "infeasible_above": self.infeasible_above, "limiting_s": self.limiting_s,
            "limiting_bounds": list(self.limiting_bounds), "duration_at_max": self.duration_at_max,
            "max_ratio_at_max": self.max_ratio_at_max,
            "checked_gridpoints": self.checked_gridpoints, "evaluations": self.evaluations,
            "planner_calls": self.evaluations, "grid_verdicts": self.grid_verdicts,
            "checked_plans": self.checked_plans, "search_time": self.search_time,
            "bounds": self.bounds,
            "history": [{"payload": e.payload, "feasible": e.feasible, "s_star": e.s_star,
                         "bounds": list(e.bounds), "seconds": e.seconds, "by": e.by,
                         "margin": e.margin} for e in self.history],
        }


def payload_guess(system: SpatialSystem, path: Any, bounds: Bounds,
                  plan: Profile | None) -> float | None:
    """A first estimate [kg] of the maximum payload. A pair on an object path: the payload at
    which holding the object at rest along the path breaks a bound (_pair_rest_capacity). One
    arm on a joint path, from the payload-0 plan: the larger of the largest payloads whose
    torques stay within the torque bounds (a) at rest at every grid pose of the path and (b)
    along the plan's motion (torques are affine in the payload along a fixed motion, and the
    ratios convex in it). Only a place for the first bracket: the time-optimal motion changes
    with the payload, a moving arm can pass poses it could not hold at rest (random-panda seed
    2: rest 4.26 kg, maximum 4.95 kg), and (b) is far below the maximum where the unloaded arm
    is speed-limited.

    Args:
        system: the SpatialSystem at payload 0; path: its JointPath (one arm) or ObjectPath
            (a pair); bounds: the search's; plan: a motion at payload 0 (one arm: s, x, u,
            e.g. solve_spatial's; the pair: not used).

    Returns:
        The estimate [kg], in [0, MAX_PAYLOAD_KG], or None (another system or path kind).
    """
    if isinstance(path, ObjectPath) and len(system.arms) == 2:
        return _pair_rest_capacity(system, path, bounds)
    if not (isinstance(path, JointPath) and len(system.arms) == 1) or plan is None:
        return None
    items = [b for b in bounds.items(system.name, system.actuator_names, system.arms)
             if isinstance(b, MotorTorques)]
    if not items:
        return None
    motion = plan_samples(plan, path, system)
    q, qd, qdd = motion["q"], motion["qd"], motion["qdd"]
    zero = np.zeros_like(q)
    unit = system.with_payload(1.0)
    best = 0.0
    for v, a in ((zero, zero), (qd, qdd)):
        tau0 = rnea_batch(system, q, v, a)
        per_kg = rnea_batch(unit, q, v, a) - tau0

        def ratio(m: float, tau0: np.ndarray = tau0, per_kg: np.ndarray = per_kg,
                  v: np.ndarray = v, a: np.ndarray = a) -> float:
            samples = CheckSamples(tau=tau0 + m * per_kg, motor_speed=v,
                                   grip=np.zeros((q.shape[0], 0)), bar_angle=None,
                                   hands=system.arms, joint_qd=v, joint_qdd=a)
            return max(float(b.ratios(samples).max()) for b in items)

        if ratio(0.0) > 1.0:
            continue
        lo_m, hi_m = 0.0, float(MAX_PAYLOAD_KG)
        if ratio(hi_m) <= 1.0:
            return hi_m
        for _ in range(40):  # {m: ratio <= 1} is an interval from 0 (convex ratios)
            mid = 0.5 * (lo_m + hi_m)
            lo_m, hi_m = (mid, hi_m) if ratio(mid) <= 1.0 else (lo_m, mid)
        best = max(best, lo_m)
    return best


def _pair_rest_capacity(system: SpatialSystem, path: ObjectPath, bounds: Bounds) -> float | None:
    """The pair's estimate for payload_guess: the payload at which holding the object at rest
    at REST_POSES poses of the path first breaks a bound, by the pair's own check
    (planning.spatial_pair.rest_ratio: the internal wrench chosen at every pose). Its worst
    ratio is convex in the payload (a convex function of (m, y) minimised over y) and nearly
    linear (gravity is affine in m): secant steps from 0 and 4 kg, kept inside the bracket they
    find, to within REST_TOL of 1 (measured on lift, transfer, rotate: 34.23, 33.01, 34.18 kg;
    maxima 36.04, 33.47, 34.25). None if the empty hands cannot hold every pose at rest."""
    s = path.grid(REST_POSES)

    def ratio(m: float) -> float:
        return rest_ratio(system.with_payload(m), path, bounds, s)

    a, ra = 0.0, ratio(0.0)
    if ra > 1.0:
        return None
    b = math.inf
    m, rm = float(FIRST_GUESS_KG), ratio(float(FIRST_GUESS_KG))
    prev = (a, ra)
    for _ in range(REST_STEPS):
        if abs(rm - 1.0) <= REST_TOL:
            return m
        if rm <= 1.0:
            a, ra = m, rm
        else:
            b = m
        (m0, r0), prev = prev, (m, rm)
        trial = m + (1.0 - rm) * (m - m0) / (rm - r0) if rm != r0 else math.nan
        if not (a < trial < b) or not math.isfinite(trial):  # keep inside the bracket
            trial = 0.5 * (a + b) if math.isfinite(b) else 2.0 * a
        m, rm = min(trial, float(MAX_PAYLOAD_KG)), ratio(min(trial, float(MAX_PAYLOAD_KG)))
    return a


def _grid(m: float, tol: float) -> float:
    """Payloads on the grid of tol: readable and reproducible (as studies.payload)."""
    return round(round(m / tol) * tol, 10)


class _SpatialSearch:
    """The search's verdicts with a log: grid verdicts on the payload family's rows
    (planning.spatial.grid_verdict, no Pinocchio per payload) and checked plans (plan_spatial
    at system.with_payload(m))."""

    def __init__(self, system: SpatialSystem, path: Any, bounds: Bounds, *, planner: str,
                 gridpoints: int, progress: Progress | None) -> None:
        self.system, self.path, self.bounds = system, path, bounds
        self.planner, self.gridpoints, self.progress = planner, int(gridpoints), progress
        self.family = spatial_payload_family(system, path, path.grid(self.gridpoints), bounds)
        self.history: list[Evaluation] = []
        self.errors: dict[float, InfeasibleError] = {}
        self.located: set[float] = set()  # payloads whose error names s* and the bounds
        self.reference_hi: np.ndarray | None = None  # controllable_margin's scale

    def _log(self, ev: Evaluation) -> None:
        self.history.append(ev)
        if self.progress is not None:
            said = "feasible" if ev.feasible else f"infeasible at s* = {ev.s_star:.4f}"
            n = len(self.history)
            self.progress(n, None, f"  [{n:2d}] {self.system.name} {ev.payload:10.4f} kg: {said} "
                                   f"({ev.by}, {ev.seconds:.2f} s)")

    def verdict(self, m: float) -> tuple[bool, float | None]:
        """(feasible on the grid at payload m, `ra`'s controllable_margin or None)."""
        if len(self.history) >= MAX_EVALUATIONS:  # cannot happen with the caps above: a guard
            raise LimitError(f"payload search: {MAX_EVALUATIONS} verdicts without converging")
        t0 = time.perf_counter()
        margin = None
        try:
            sets = grid_verdict(self.system, self.family.at(m), planner=self.planner)
        except InfeasibleError as exc:
            self.errors[m] = exc
            ev = Evaluation(m, False, exc.s_star, exc.bounds, time.perf_counter() - t0, by="grid")
        else:
            if sets is not None:
                if self.reference_hi is None:  # the first feasible verdict: payload 0
                    self.reference_hi = sets[1]
                margin = controllable_margin(sets[0], sets[1], self.reference_hi)
            ev = Evaluation(m, True, None, (), time.perf_counter() - t0, by="grid", margin=margin)
        self._log(ev)
        return ev.feasible, margin

    def feasible(self, m: float) -> bool:
        return self.verdict(m)[0]

    def margins(self) -> list[tuple[float, float]]:
        return [(e.payload, e.margin) for e in self.history
                if e.feasible and e.margin is not None]

    def checked(self, m: float) -> SpatialPlan | None:
        """The checked plan at payload m, or None (its located error kept in `errors`)."""
        t0 = time.perf_counter()
        try:
            found = plan_spatial(self.system.with_payload(m), self.path, self.bounds,
                                 planner=self.planner, gridpoints=self.gridpoints)
        except InfeasibleError as exc:
            self.errors[m] = exc
            self.located.add(m)
            self._log(Evaluation(m, False, exc.s_star, exc.bounds, time.perf_counter() - t0,
                                 by="checked"))
            return None
        self._log(Evaluation(m, True, None, (), time.perf_counter() - t0, by="checked"))
        return found

    def locate(self, m: float) -> InfeasibleError:
        """The error at an infeasible payload m naming s* and the blocking bounds (the grid
        verdicts skipped that work): the same as plan_spatial's first round there."""
        if m not in self.located:
            self.errors[m] = locate_infeasible(self.family.at(m), self.errors[m])
            self.located.add(m)
        return self.errors[m]


def max_spatial_payload(system: SpatialSystem, path: Any, bounds: Bounds | None = None, *,
                        planner: str = "ra", gridpoints: int = 400,
                        tol_kg: float = DEFAULT_TOL_KG,
                        progress: Progress | None = None) -> SpatialPayloadResult:
    """Largest box mass [kg] a URDF system carries along `path` (rest to rest, or the bounds'
    boundary speeds) in a checked time-optimal motion, to `tol_kg`.

    As studies.payload.max_payload: the rows are built for all payloads at once
    (planning.spatial.spatial_payload_family: affine in the box's mass, two passes), the
    search decides on grid verdicts of `planner` on them (planning.spatial.grid_verdict: what
    plan_spatial's first round decides), and only the answer is a checked plan (plan_spatial
    at system.with_payload(m): forward pass, fine check, refinement); where that fails the
    payload steps down and the checked verdicts are bisected (studies.payload.checked_search).
    The first bracket comes from payload_guess (one arm: the payload-0 motion on the grid); it
    is widened by steps that double until a payload is infeasible, and narrowed to tol_kg by
    studies.payload's secant on `ra`'s controllable margins with bisection as the safeguard.
    Estimates only choose the next payload: the bracket's ends are always verdicts.

    Args:
        system: the SpatialSystem (at any payload: the search makes its own values).
        path: what plan_spatial takes for this system (a JointPath for one arm).
        bounds: None: the system's own limits (planning.spatial.spatial_bounds).
        planner, gridpoints: plan_spatial's; tol_kg: the final bracket's width [kg].
        progress: called with each verdict (done, None, message).

    Returns:
        The SpatialPayloadResult.

    Raises:
        InfeasibleError if even payload 0 cannot be carried; LimitError (a path or bound the
        system does not take), ValueError for a bad tol_kg.
    """
    if not (math.isfinite(tol_kg) and tol_kg > 0):
        raise ValueError(f"tol_kg must be > 0, got {tol_kg!r}")
    bounds = bounds or spatial_bounds(system)
    t_start = time.perf_counter()
    search = _SpatialSearch(system, path, bounds, planner=planner, gridpoints=gridpoints,
                            progress=progress)
    feasible = search.feasible
    if not feasible(0.0):
        raise search.locate(0.0)
    empty = system.with_payload(0.0)
    rest = None if len(system.arms) > 1 else solve_spatial(empty, path, bounds, planner=planner,
                                                           gridpoints=int(gridpoints))
    guess = payload_guess(empty, path, bounds, rest)  # type: ignore[arg-type]
    lo, hi = 0.0, math.inf
    if guess is not None and guess >= tol_kg:
        first = min(_grid(math.floor(guess / tol_kg) * tol_kg, tol_kg), MAX_PAYLOAD_KG)
        step = max(GUESS_STEP * first, 2.0 * tol_kg)
        if feasible(first):
            lo = first
        else:
            hi = first
            while lo == 0.0 and hi > tol_kg:  # step down, doubling, to a feasible payload
                trial = _grid(max(hi - step, 0.0), tol_kg)
                if trial <= 0.0:
                    break
                if feasible(trial):
                    lo = trial
                else:
                    hi, step = trial, 2.0 * step
    else:
        step = max(FIRST_GUESS_KG, tol_kg)
    while not math.isfinite(hi):  # widen, doubling the step, until a payload is infeasible
        if lo >= MAX_PAYLOAD_KG:
            break
        trial = min(_grid(lo + step, tol_kg), MAX_PAYLOAD_KG)
        if feasible(trial):
            lo, step = trial, 2.0 * step
        else:
            hi = trial
    if math.isfinite(hi):
        lo, hi = _narrow(lo, hi, tol_kg, search.verdict, search.margins())
    # The grid verdicts decided; the answer is a checked plan (a bound can break between grid
    # points beyond what refinement repairs, or the refined grid's verdict differ).
    best, lo, hi = checked_search(search.checked, lo, hi, tol_kg, search.errors)
    err = search.locate(hi) if math.isfinite(hi) else None
    return SpatialPayloadResult(
        system=system.name, path_name=getattr(path, "name", "path"), planner=planner,
        gridpoints=int(gridpoints), tol_kg=tol_kg, max_payload=lo,
        infeasible_above=hi if math.isfinite(hi) else None,
        limiting_s=None if err is None else err.s_star,
        limiting_bounds=() if err is None else err.bounds,
        duration_at_max=best.duration, max_ratio_at_max=best.max_ratio,
        checked_gridpoints=int(best.s.size), history=tuple(search.history),
        search_time=time.perf_counter() - t_start, bounds=bounds.as_dict(),
    )

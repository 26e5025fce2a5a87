"""Studies on URDF systems (robots/systems/*.toml): which systems are spatial, the bounds a
user's options give them, the samples of a plan, and the maximum payload by bisection.

The planning itself is planning.spatial.plan_spatial (one door into the core); a payload is a
new system value, `system.with_payload(m)`, planned with the same bounds. The search assumes,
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
from torus_bench.model.spatial import SpatialSystem
from torus_bench.model.system import SYSTEMS
from torus_bench.model.system_file import system_file_names
from torus_bench.paths.joint import JointPath
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.prechecks import MAX_PAYLOAD_KG
from torus_bench.planning.spatial import SpatialPlan, fine_check, plan_spatial, spatial_bounds
from torus_bench.planning.trajectory import segment_times
from torus_bench.progress import Progress
from torus_bench.studies.payload import DEFAULT_TOL_KG, Evaluation, kg_to_lb

# The first upper guess of the payload bracket [kg] (a Panda is rated 3 kg); doubled while
# feasible, up to planning.prechecks.MAX_PAYLOAD_KG.
FIRST_GUESS_KG = 4.0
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
    """One value for every joint or one per joint (inf: none), each > 0."""
    if value is None:
        return default
    values = np.full(system.nv, float(value)) if isinstance(value, int | float) else (
        np.asarray(value, dtype=float))
    if values.shape != (system.nv,):
        raise LimitError(f"{option}: {system.name} has {system.nv} joints "
                         f"({', '.join(system.joint_names)}), got {values.size} values")
    if np.isnan(values).any() or (values <= 0).any():
        raise LimitError(f"{option} must be > 0 (inf: none), got {values.tolist()}")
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
    return replace(base, torque_limits=tau, limits=lim)


def plan_samples(plan: SpatialPlan, path: Any, system: SpatialSystem) -> dict[str, np.ndarray]:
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
    joint path: planning.spatial.fine_check; otherwise what the plan carries, or None)."""
    if isinstance(path, JointPath) and len(system.arms) == 1:
        ratios, names = fine_check(system, path, bounds, plan.s, plan.x, plan.u, plan.fine)
        return {n: float(r) for n, r in zip(names, ratios.max(axis=0), strict=True)}
    peaks = getattr(plan, "bound_ratios", None)
    return None if peaks is None else {str(k): float(v) for k, v in dict(peaks).items()}


# --- maximum payload -----------------------------------------------------------------------

@dataclass(frozen=True)
class SpatialPayloadResult:
    """The largest payload [kg] found feasible (plan_spatial returned a checked plan) and the
    smallest found infeasible above it (`infeasible_above`, within `tol_kg`; None when
    MAX_PAYLOAD_KG itself was feasible), where and why it is infeasible there."""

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
        return len(self.history)

    def as_dict(self) -> dict[str, object]:
        return {
            "system": self.system, "path_name": self.path_name, "planner": self.planner,
            "gridpoints": self.gridpoints, "tol_kg": self.tol_kg,
            "max_payload": self.max_payload, "max_payload_lb": kg_to_lb(self.max_payload),
            "infeasible_above": self.infeasible_above, "limiting_s": self.limiting_s,
            "limiting_bounds": list(self.limiting_bounds), "duration_at_max": self.duration_at_max,
            "max_ratio_at_max": self.max_ratio_at_max,
            "checked_gridpoints": self.checked_gridpoints, "evaluations": self.evaluations,
            "planner_calls": self.evaluations, "search_time": self.search_time,
            "bounds": self.bounds,
            "history": [{"payload": e.payload, "feasible": e.feasible, "s_star": e.s_star,
                         "bounds": list(e.bounds), "seconds": e.seconds} for e in self.history],
        }


def _grid(m: float, tol: float) -> float:
    """Payloads on the grid of tol: readable and reproducible (as studies.payload)."""
    return round(round(m / tol) * tol, 10)


def max_spatial_payload(system: SpatialSystem, path: Any, bounds: Bounds | None = None, *,
                        planner: str = "ra", gridpoints: int = 400,
                        tol_kg: float = DEFAULT_TOL_KG,
                        progress: Progress | None = None) -> SpatialPayloadResult:
    """Largest box mass [kg] a URDF system carries along `path` (rest to rest, or the bounds'
    boundary speeds) in a checked time-optimal motion, to `tol_kg`, by bisection on
    `system.with_payload(m)` planned with plan_spatial.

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
    history: list[Evaluation] = []
    plans: dict[float, SpatialPlan] = {}
    errors: dict[float, InfeasibleError] = {}

    def feasible(m: float) -> bool:
        if len(history) >= MAX_EVALUATIONS:  # cannot happen with the caps above: a guard
            raise LimitError(f"payload search: {MAX_EVALUATIONS} plans without converging")
        t0 = time.perf_counter()
        try:
            plans[m] = plan_spatial(system.with_payload(m), path, bounds, planner=planner,
                                    gridpoints=int(gridpoints))
        except InfeasibleError as exc:
            errors[m] = exc
            ev = Evaluation(m, False, exc.s_star, exc.bounds, time.perf_counter() - t0)
        else:
            ev = Evaluation(m, True, None, (), time.perf_counter() - t0)
        history.append(ev)
        if progress is not None:
            verdict = "feasible" if ev.feasible else f"infeasible at s* = {ev.s_star:.4f}"
            n = len(history)
            progress(n, None, f"  [{n:2d}] {system.name} {m:10.4f} kg: {verdict} "
                              f"({ev.seconds:.2f} s)")
        return ev.feasible

    if not feasible(0.0):
        raise errors[0.0]
    lo, hi = 0.0, _grid(max(FIRST_GUESS_KG, tol_kg), tol_kg)
    while feasible(hi):  # widen the bracket until it holds an infeasible payload
        lo = hi
        if hi >= MAX_PAYLOAD_KG:
            hi = math.inf
            break
        hi = min(_grid(2.0 * hi, tol_kg), MAX_PAYLOAD_KG)
    while math.isfinite(hi) and hi - lo > tol_kg * (1.0 + 1e-9):
        mid = _grid(0.5 * (lo + hi), tol_kg)
        if not lo < mid < hi:
            break
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    best = plans[lo]
    err = errors.get(hi)
    return SpatialPayloadResult(
        system=system.name, path_name=getattr(path, "name", "path"), planner=planner,
        gridpoints=int(gridpoints), tol_kg=tol_kg, max_payload=lo,
        infeasible_above=hi if math.isfinite(hi) else None,
        limiting_s=None if err is None else err.s_star,
        limiting_bounds=() if err is None else err.bounds,
        duration_at_max=best.duration, max_ratio_at_max=best.max_ratio,
        checked_gridpoints=int(best.s.size), history=tuple(history),
        search_time=time.perf_counter() - t_start, bounds=bounds.as_dict(),
    )


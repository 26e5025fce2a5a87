"""Path optimisation on the URDF systems: the object path of a pair (or the joint path of one
arm) made faster by moving its interior control points, the ends and the rotations fixed.

The search is studies.optimize's (its Objective and run_method: the cache, the budget, the
penalties, the best seen, scipy's methods), with these differences:

- Variables: the interior control points' positions [m] of an ObjectPath (3 per point; the
  rotation vectors stay), or the interior rows of a JointPath [rad] (one per joint).
- The box: each coordinate within +-BOX_M (object paths) or +-BOX_RAD (joint paths) of the
  initial control point (BOUND units of UNIT_M / UNIT_RAD). 0.05 m is one typical spacing of
  the random object paths' control points (paths.spatial_random.STEP_M) and a fifth of the
  region where their box centre stays reachable with margins (spatial_random.BOX, 0.24 m the
  smallest edge): large enough to reshape a move, small enough that most candidates keep the
  arms' IK margins. 0.1 rad is as large a change of a joint path's shape.
- The objective: the duration [s] of plan_spatial's CHECKED plan (fine-grid check, grid
  refined where needed) at the system's payload; every evaluation is one plan, the budget
  counts them. A candidate the arms cannot follow (IK, joint ranges, singularity margin,
  loop closure: paths.system_joints.check_spatial_path, what load_spatial_path checks) or
  cannot plan (InfeasibleError, LimitCheckError) is infeasible: a penalty, counted in
  `unreachable` / `infeasible`.
The best candidate seen is kept (the initial path is evaluated first), so the result is never
slower than the initial path, and its plan is the checked one that gave its duration.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError, PathError, UnknownChoiceError
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.spatial_files import parse_spatial_path, spatial_path_to_toml
from torus_bench.paths.system_joints import check_spatial_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.spatial import SpatialPlan, plan_spatial, spatial_bounds
from torus_bench.progress import Progress
from torus_bench.studies.optimize import BOUND, METHODS, Objective, run_method

DEFAULT_METHOD = "nelder-mead"
BOX_M = 0.05  # [m] each interior position coordinate within +- this of its initial value
BOX_RAD = 0.1  # [rad] each interior joint angle within +- this
UNIT_M, UNIT_RAD = BOX_M / BOUND, BOX_RAD / BOUND  # one optimisation variable unit
DEFAULT_FINE = 10  # plan_spatial's check samples per segment (its default)


@dataclass(frozen=True)
class SpatialOptimizeResult:
    """Initial and best path, their checked durations [s] (plan_spatial at `gridpoints`,
    `fine`), the best plan's largest |row|/bound on the fine grid, and the search's counts."""

    system: str
    payload: float  # [kg]
    planner: str
    gridpoints: int
    fine: int
    method: str
    box: float  # [m] or [rad]: each moved coordinate within +- box of its initial value
    initial_path: JointPath | ObjectPath
    path: JointPath | ObjectPath
    initial_duration: float
    duration: float
    max_ratio: float  # of the best plan's fine-grid check (<= 1 + CHECK_TOL)
    worst_bound: str
    evaluations: int  # plans (cache hits not counted)
    unreachable: int  # candidates the arms cannot follow
    infeasible: int  # candidates followed but not planned within the bounds
    elapsed: float  # [s]
    best_history: tuple[float, ...] = field(repr=False)
    message: str = ""
    plan: SpatialPlan | None = field(default=None, repr=False)  # the best path's checked plan

    @property
    def reduction_percent(self) -> float:
        return 100.0 * (self.initial_duration - self.duration) / self.initial_duration

    def as_dict(self) -> dict[str, object]:
        def points(p: JointPath | ObjectPath) -> list[list[float]]:
            return (p.positions if isinstance(p, ObjectPath) else p.control_points).tolist()

        return {
            "system": self.system, "payload": self.payload, "planner": self.planner,
            "gridpoints": self.gridpoints, "fine": self.fine, "method": self.method,
            "kind": "se3" if isinstance(self.path, ObjectPath) else "joint", "box": self.box,
            "box_unit": "m" if isinstance(self.path, ObjectPath) else "rad",
            "initial_duration": self.initial_duration, "duration": self.duration,
            "reduction_percent": self.reduction_percent, "max_ratio": self.max_ratio,
            "worst_bound": self.worst_bound, "evaluations": self.evaluations,
            "unreachable": self.unreachable, "infeasible": self.infeasible,
            "rejected": self.unreachable + self.infeasible, "elapsed": self.elapsed,
            "message": self.message, "initial_control_points": points(self.initial_path),
            "control_points": points(self.path), "best_history": list(self.best_history),
        }


class _SpatialObjective(Objective):
    progress_every = 1  # a plan takes ~0.1-1 s: say each

    def __init__(self, system: SpatialSystem, path: JointPath | ObjectPath, bounds: Bounds, *,
                 planner: str, gridpoints: int, budget: int, progress: Progress | None,
                 method: str) -> None:
        super().__init__(system, path, bounds, planner=planner,  # type: ignore[arg-type]
                         gridpoints=gridpoints, budget=budget, progress=progress, method=method)
        self.fine = DEFAULT_FINE
        self.unit = UNIT_M if isinstance(path, ObjectPath) else UNIT_RAD
        self.plans: dict[bytes, SpatialPlan] = {}
        self.unreachable = self.infeasible = 0

    def start_points(self, path: Any) -> np.ndarray:
        return np.asarray(path.positions if isinstance(path, ObjectPath) else path.control_points)

    def candidate(self, v: np.ndarray, name: str | None = None, description: str | None = None
                  ) -> Any:
        pts = self.cp0.copy()
        pts[1:-1] += np.asarray(v, dtype=float).reshape(pts[1:-1].shape) * self.unit
        p: Any = self.path
        name = p.name if name is None else name
        description = p.description if description is None else description
        if isinstance(p, ObjectPath):
            return ObjectPath(pts, p.rotations, p.degree, name=name, description=description,
                              start=dict(p.start))
        return JointPath(pts, p.degree, name=name, description=description)

    def duration(self, v: np.ndarray) -> float | None:
        try:
            cand = self.candidate(v)
            check_spatial_path(cand, self.system)  # what load_spatial_path checks of the file
        except PathError as exc:
            self.unreachable += 1
            self.last_error = exc
            return None
        try:
            plan = plan_spatial(self.system, cand, self.bounds,  # type: ignore[arg-type]
                                planner=self.planner, gridpoints=self.gridpoints, fine=self.fine)
        except (InfeasibleError, PathError, LimitError) as exc:
            self.infeasible += isinstance(exc, InfeasibleError)
            self.unreachable += isinstance(exc, PathError)
            self.last_error = exc
            return None
        self.plans[np.round(np.clip(v, -BOUND, BOUND), 12).tobytes()] = plan
        return plan.duration


def optimize_spatial_path(system: SpatialSystem, path: JointPath | ObjectPath,
                          bounds: Bounds | None = None, *, planner: str = "ra",
                          gridpoints: int = 300, method: str = DEFAULT_METHOD, budget: int = 100,
                          progress: Progress | None = None) -> SpatialOptimizeResult:
    """Minimise the checked duration of `system` (at its payload) over the interior control
    points of `path` (positions of an object path for a pair, joint rows for one arm).

    Args:
        system: a SpatialSystem at its payload.
        path: an ObjectPath (two or more arms) or a JointPath (one arm; every B-spline of
            degree >= 2 has an interior control point); followable as given.
        bounds: None: the system's own limits (planning.spatial.spatial_bounds).
        planner, gridpoints: plan_spatial's (checked with DEFAULT_FINE samples per segment).
        method: one of studies.optimize.METHODS; budget: plans (>= 1).
        progress: called after every plan (done, budget, message).

    Returns:
        The SpatialOptimizeResult (its `path` the best seen, `plan` its checked plan).

    Raises:
        InfeasibleError: the initial path cannot be planned at the payload (s*, bounds).
        PathError: the initial path cannot be followed (file, arm, s).
        LimitError, UnknownChoiceError: a bad budget, method, or a path kind the system does
            not plan.
    """
    if method not in METHODS:
        raise UnknownChoiceError("method", method, METHODS)
    if isinstance(budget, bool) or int(budget) != budget or budget < 1:
        raise LimitError(f"budget must be an integer >= 1 plan, got {budget!r}")
    pair = len(system.arms) >= 2
    if pair and not isinstance(path, ObjectPath):
        raise LimitError(f"{system.name} holds an object: it optimises object paths (kind = \"se3\")")
    if not pair and not isinstance(path, JointPath):
        raise LimitError(f"{system.name} is one arm: it optimises joint paths (kind = \"joint\")")
    bounds = bounds or spatial_bounds(system)
    obj = _SpatialObjective(system, path, bounds, planner=planner, gridpoints=int(gridpoints),
                            budget=int(budget), progress=progress, method=method)
    n = obj.cp0[1:-1].size
    obj(np.zeros(n))  # the initial path: raises its own error if it cannot be planned
    message = run_method(obj, method, n)
    key = np.round(np.clip(obj.best_v, -BOUND, BOUND), 12).tobytes()
    best_plan = obj.plans[key]
    best = obj.candidate(obj.best_v, f"{path.name}-optimised",
                         f"{path.name} with its interior control points moved by torus-bench "
                         f"optimize ({method}, {planner}, N = {int(gridpoints)}) for "
                         f"{system.name} at {system.payload:g} kg.")
    if progress is not None:
        progress(obj.calls, int(budget), f"  {method}: {obj.initial:.4f} s -> {obj.best:.4f} s "
                 f"({100 * (1 - obj.best / obj.initial):.1f}% faster) in {obj.calls} plans, "
                 f"{time.perf_counter() - obj.t0:.1f} s")
    return SpatialOptimizeResult(
        system=system.name, payload=float(system.payload), planner=planner,
        gridpoints=int(gridpoints), fine=DEFAULT_FINE, method=method,
        box=BOX_M if isinstance(path, ObjectPath) else BOX_RAD, initial_path=path, path=best,
        initial_duration=obj.initial, duration=obj.best, max_ratio=best_plan.max_ratio,
        worst_bound=best_plan.worst, evaluations=obj.calls, unreachable=obj.unreachable,
        infeasible=obj.infeasible, elapsed=time.perf_counter() - obj.t0,
        best_history=tuple(obj.best_history), message=message, plan=best_plan)


def replan_spatial(result: SpatialOptimizeResult, system: SpatialSystem,
                   bounds: Bounds | None = None) -> SpatialPlan:
    """The best path written as a path file's text, read back (parse_spatial_path, checked as
    load_spatial_path checks) and planned again at the result's settings: its duration is the
    reported one (floats are written by repr).

    Raises:
        PathError, InfeasibleError: the file does not load or plan (a bug, not an answer).
    """
    path = parse_spatial_path(spatial_path_to_toml(result.path), system=system)
    check_spatial_path(path, system)
    return plan_spatial(system.with_payload(result.payload), path, bounds, planner=result.planner,
                        gridpoints=result.gridpoints, fine=result.fine)

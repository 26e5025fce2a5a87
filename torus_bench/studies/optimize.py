"""Path optimisation (the paper's Sec. 4): minimise the time-optimal duration over the interior
B-spline control points, the end poses fixed.

The variables are offsets of the interior control points from the initial path, scaled
(`SCALE`: 0.05 m for x and z, 0.1 rad for alpha), so that one unit moves a point by a
visible amount in each coordinate. The objective is the planner's duration on its grid; a
candidate that leaves the workspace, comes too close to an elbow singularity or cannot carry
the payload is given a penalty (`penalty`), never an exception. The best candidate seen is
kept, so the result is never slower than the initial path (which is evaluated first).

Methods (scipy.optimize.minimize): 'nelder-mead' and 'powell' (derivative-free) and
'l-bfgs-b' with forward finite differences (a quasi-Newton method like the paper's DFP).
Every method gets the same budget of planner calls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError, PathError, UnknownChoiceError
from torus_bench.model.system import System, build_system
from torus_bench.paths.files import parse_path, path_to_toml
from torus_bench.paths.path import BSplinePath, check_path
from torus_bench.planning.bounds import Bounds, BoundsLike
from torus_bench.planning.grip import GripModel
from torus_bench.planning.pipeline import plan, solve
from torus_bench.planning.trajectory import CHECK_TOL

if TYPE_CHECKING:
    from torus_bench.planning.trajectory import Trajectory
from torus_bench.progress import Progress

METHODS: tuple[str, ...] = ("nelder-mead", "powell", "l-bfgs-b")
DEFAULT_METHOD = "nelder-mead"
DEFAULT_GRIDPOINTS = 300
DEFAULT_BUDGET = 300  # planner calls
SCALE = np.array([0.05, 0.05, 0.1])  # [m, m, rad] per unit of an optimisation variable
BOUND = 4.0  # |offset| <= BOUND units (0.2 m, 0.4 rad) from the initial control point
FD_STEP = 1e-2  # finite-difference step for l-bfgs-b [units]: above the grid's noise
SIMPLEX_STEP = 0.5  # Nelder-Mead initial simplex edge [units]
PENALTY_FACTOR = 3.0  # an unusable candidate costs this many initial durations ...
PENALTY_SLOPE = 0.5  # ... plus this many per unit of distance from the initial path

# Our own planner drives the optimiser since its passes are compiled (faster than toppra on the
# identical problem, docs/benchmarks.md); any registered planner can be chosen instead.
DEFAULT_PLANNER = "ra"


def default_planner() -> str:
    """The planner in the optimiser's loop when none is given: `ra`."""
    return DEFAULT_PLANNER


@dataclass(frozen=True)
class OptimizeResult:
    """Initial and optimised path and duration [s] (both by `planner` on `gridpoints`)."""

    system: str
    payload: float  # [kg]
    force_limit: float | None
    planner: str
    gridpoints: int
    method: str
    initial_path: BSplinePath
    path: BSplinePath
    initial_duration: float
    duration: float
    evaluations: int  # planner calls (cache hits not counted)
    rejected: int  # candidates that were unreachable or infeasible (penalised)
    elapsed: float  # [s] wall time
    best_history: tuple[float, ...] = field(repr=False)  # best duration after each call
    message: str = ""
    bounds: Bounds | None = None  # the bounds optimised with (None: the system's defaults)
    # the chosen path's plan checked on the fine grid (refined where needed): its duration [s]
    # and largest |row|/bound (<= 1 + 1e-3)
    checked_duration: float = math.nan
    checked_max_ratio: float = math.nan

    @property
    def limits(self) -> object:
        """The joint limits, motor model and boundary speeds optimised with (MotionLimits)."""
        return None if self.bounds is None else self.bounds.limits

    @property
    def grip_model(self) -> GripModel:
        return GripModel() if self.bounds is None else self.bounds.grip_model

    @property
    def reduction(self) -> float:
        """(initial - optimised) / initial, >= 0."""
        return (self.initial_duration - self.duration) / self.initial_duration

    @property
    def reduction_percent(self) -> float:
        return 100.0 * self.reduction

    @property
    def improved(self) -> bool:
        return self.duration < self.initial_duration

    def as_dict(self) -> dict[str, object]:
        return {
            "system": self.system, "payload": self.payload, "force_limit": self.force_limit,
            "grip": self.grip_model.name, "friction": self.grip_model.friction,
            "moment_limit": self.grip_model.moment_limit,
            "pad_half_height": self.grip_model.pad_half_height,
            "grip_reserve": self.grip_model.grip_reserve if self.grip_model.name == "cone" else None,
            "planner": self.planner, "gridpoints": self.gridpoints, "method": self.method,
            "initial_duration": self.initial_duration, "duration": self.duration,
            "checked_duration": self.checked_duration, "checked_max_ratio": self.checked_max_ratio,
            "reduction_percent": self.reduction_percent, "evaluations": self.evaluations,
            "rejected": self.rejected, "elapsed": self.elapsed, "message": self.message,
            "initial_control_points": self.initial_path.control_points.tolist(),
            "control_points": self.path.control_points.tolist(),
            "best_history": list(self.best_history),
        }


class _BudgetSpent(Exception):
    """Raised inside the objective to stop scipy when the budget of planner calls is spent."""


class Objective:
    """The duration of a candidate path as scipy minimises it: variables in units of SCALE
    (|v| <= BOUND) offset the interior control points; a cache, the budget of planner calls
    (BudgetSpent past it), penalties for unusable candidates, the best seen. Subclasses
    (studies.optimize_spatial) override `start_points`, `candidate` and `duration`."""

    progress_every = 10  # a progress line every this many calls (and after the first)

    def __init__(self, system: System, path: BSplinePath, bounds: Bounds, *, planner: str,
                 gridpoints: int, budget: int, progress: Progress | None, method: str) -> None:
        self.system, self.path, self.bounds = system, path, bounds
        self.cp0 = np.asarray(self.start_points(path), dtype=float)
        self.n_interior = self.cp0.shape[0] - 2
        self.planner, self.gridpoints = planner, gridpoints
        self.budget, self.progress, self.method = budget, progress, method
        self.cache: dict[bytes, float] = {}
        self.calls = 0
        self.rejected = 0
        self.last_error: Exception | None = None
        self.initial = math.inf
        self.best = math.inf
        self.best_v = np.zeros(self.cp0[1:-1].size)
        self.feasible: list[tuple[float, np.ndarray]] = []  # (grid duration, v) of every usable one
        self.best_history: list[float] = []
        self.t0 = time.perf_counter()

    def start_points(self, path: BSplinePath) -> np.ndarray:
        """The points the variables move (rows; the first and last stay)."""
        return np.asarray(path.control_points)

    def candidate(self, v: np.ndarray) -> BSplinePath:
        cp = self.cp0.copy()
        cp[1:-1] += np.asarray(v, dtype=float).reshape(self.n_interior, 3) * SCALE
        return BSplinePath(cp, self.path.degree, name=self.path.name,
                           description=self.path.description, elbow=dict(self.path.elbow))

    def duration(self, v: np.ndarray) -> float | None:
        """The planner's duration, or None for an unusable candidate."""
        try:
            candidate = self.candidate(v)
            check_path(candidate)  # both arms: the file must load (load_path checks the same)
            return solve(self.system, candidate, self.bounds, planner=self.planner,
                         gridpoints=self.gridpoints).duration
        except (InfeasibleError, PathError, LimitError) as exc:
            self.last_error = exc
            return None

    def __call__(self, v: np.ndarray) -> float:
        v = np.clip(np.asarray(v, dtype=float), -BOUND, BOUND)
        key = np.round(v, 12).tobytes()
        if key in self.cache:
            return self.cache[key]
        if self.calls >= self.budget:
            raise _BudgetSpent
        self.calls += 1
        t = self.duration(v)
        if t is None:
            self.rejected += 1
            if not math.isfinite(self.initial):  # the initial path: its own error, with s*
                exc = self.last_error
                if not isinstance(exc, InfeasibleError):
                    raise exc  # bad input (grid, bounds), not an answer
                raise InfeasibleError(f"the initial path cannot carry the payload: {exc.reason}",
                                      s_star=exc.s_star, bounds=exc.bounds,
                                      planner=self.planner)
            value = self.initial * (PENALTY_FACTOR + PENALTY_SLOPE * float(np.linalg.norm(v)))
        else:
            value = t
            self.feasible.append((t, v.copy()))
            if not math.isfinite(self.initial):
                self.initial = t
            if t < self.best:
                self.best, self.best_v = t, v.copy()
        self.cache[key] = value
        self.best_history.append(self.best)
        if self.progress is not None and (self.calls % self.progress_every == 0
                                              or self.calls == 1):
            self.progress(self.calls, None, f"  {self.method} [{self.calls:3d}/{self.budget}] best "
                          f"{self.best:.4f} s ({100 * (1 - self.best / self.initial):+.1f}%), "
                          f"{self.rejected} rejected, {time.perf_counter() - self.t0:.1f} s")
        return value


MAX_CHECKED = 8  # candidates checked on the fine grid, fastest first, before the initial path


def _checked_best(obj: Objective, system: System) -> tuple[tuple[float, np.ndarray] | None, Trajectory]:
    """The fastest candidate faster than the initial path whose plan passes the fine-grid check
    ((grid duration, v), its checked trajectory); (None, the initial path's) when none does.
    Raises the initial path's error if even it fails the check."""
    better = sorted((c for c in obj.feasible if c[0] < obj.initial), key=lambda c: c[0])
    for cand in better[:MAX_CHECKED]:
        try:
            return cand, plan(system, obj.candidate(cand[1]), obj.bounds, planner=obj.planner,
                              gridpoints=obj.gridpoints)
        except InfeasibleError:
            continue
    return None, plan(system, obj.path, obj.bounds, planner=obj.planner, gridpoints=obj.gridpoints)


def run_method(obj: Objective, method: str, n: int) -> str:
    """Minimise `obj` over n variables from 0 with scipy's `method` within +-BOUND; the
    message of scipy, or that the budget was spent."""
    # here: scipy's Bounds would shadow planning.bounds.Bounds at module level
    from scipy.optimize import Bounds, minimize

    x0 = np.zeros(n)
    bounds = Bounds(np.full(n, -BOUND), np.full(n, BOUND))
    try:
        if method == "nelder-mead":
            simplex = np.vstack([x0, SIMPLEX_STEP * np.eye(n)])
            res = minimize(obj, x0, method="Nelder-Mead", bounds=bounds,
                           options={"initial_simplex": simplex, "maxfev": obj.budget,
                                    "xatol": 1e-3, "fatol": 1e-5})
        elif method == "powell":
            res = minimize(obj, x0, method="Powell", bounds=bounds,
                           options={"maxfev": obj.budget, "xtol": 1e-3, "ftol": 1e-5})
        else:
            res = minimize(obj, x0, method="L-BFGS-B", bounds=bounds,
                           options={"maxfun": obj.budget, "eps": FD_STEP})
    except _BudgetSpent:
        return f"budget of {obj.budget} planner calls spent"
    return str(res.message)


def optimize_path(system: str | System, path: BSplinePath, bounds: BoundsLike = None, *,
                  planner: str | None = None,
                  gridpoints: int = DEFAULT_GRIDPOINTS, method: str = DEFAULT_METHOD,
                  budget: int = DEFAULT_BUDGET, progress: Progress | None = None) -> OptimizeResult:
    """Minimise the duration of `system` (at its payload) over the interior control points of
    `path`.

    Args:
        system: a System at its payload, or a name (payload 0); path: a B-spline path with
            interior control points; bounds: a Bounds value, a sequence of Bound objects or None.
        planner: the planner in the loop (None: `ra`); gridpoints: its grid.
        method: one of METHODS; budget: planner calls; progress: called every 10 calls.

    Returns:
        The OptimizeResult, its chosen path's plan checked on the fine grid.

    Raises:
        InfeasibleError when the initial path cannot carry the payload; PathError,
        LimitError, UnknownChoiceError for bad input.
    """
    if method not in METHODS:
        raise UnknownChoiceError("method", method, METHODS)
    if not isinstance(path, BSplinePath):
        raise PathError("path optimisation needs a B-spline path (control points)")
    if path.control_points.shape[0] < 3:
        raise PathError("the path has no interior control point to move")
    if isinstance(budget, bool) or int(budget) != budget or budget < 1:
        raise LimitError(f"budget must be an integer >= 1, got {budget!r}")
    planner = planner or default_planner()
    sysm = build_system(system) if isinstance(system, str) else system
    payload = sysm.payload
    bounds = Bounds.of(sysm, bounds)
    obj = Objective(sysm, path, bounds, planner=planner, gridpoints=int(gridpoints),
                     budget=int(budget), progress=progress, method=method)
    obj(np.zeros(3 * obj.n_interior))  # the initial path: raises if it is infeasible
    message = run_method(obj, method, 3 * obj.n_interior)
    # The answer is a CHECKED plan: the fastest candidates are planned and checked on the fine
    # grid (refined where a bound breaks between grid points) until one passes.
    chosen, checked = _checked_best(obj, sysm)
    best = path
    grid_duration = obj.initial
    if chosen is not None:
        cand = obj.candidate(chosen[1])
        grid_duration = chosen[0]
        best = BSplinePath(cand.control_points, cand.degree, name=f"{path.name}-optimised",
                           description=f"{path.name} with its interior control points moved "
                                       f"by torus-bench optimize ({method}, {planner}, "
                                       f"N = {int(gridpoints)}) for {sysm.name} at "
                                       f"{float(payload):g} kg.",
                           elbow=dict(path.elbow))
    if progress is not None:
        progress(obj.calls, None, f"  {method}: {obj.initial:.4f} s -> {obj.best:.4f} s "
                 f"({100 * (1 - obj.best / obj.initial):.1f}% faster) in {obj.calls} calls, "
                 f"{time.perf_counter() - obj.t0:.1f} s")
    return OptimizeResult(
        system=sysm.name, payload=float(payload), force_limit=bounds.force_limit, planner=planner,
        gridpoints=int(gridpoints), method=method, initial_path=path, path=best,
        initial_duration=obj.initial, duration=grid_duration,
        checked_duration=checked.duration, checked_max_ratio=checked.max_ratio,
        evaluations=obj.calls, rejected=obj.rejected, elapsed=time.perf_counter() - obj.t0,
        best_history=tuple(obj.best_history), message=message, bounds=bounds,
    )


def compare_methods(system: str | System, path: BSplinePath, *,
                    methods: tuple[str, ...] = METHODS, progress: Progress | None = None,
                    **kwargs: object) -> dict[str, OptimizeResult]:
    """Run each method with the same budget and settings (optimize_path's keyword arguments)
    on `system` at its payload: {method: result}."""
    sysm = build_system(system) if isinstance(system, str) else system
    return {m: optimize_path(sysm, path, method=m, progress=progress, **kwargs)  # type: ignore[arg-type]
            for m in methods}


@dataclass(frozen=True)
class Replan:
    """The optimised path read back from its TOML text and planned again (with the fine-grid
    check): its duration must equal the reported one."""

    planner: str
    gridpoints: int
    duration: float
    max_ratio: float  # the trajectory's own fine-grid check (<= 1 + 1e-3 passes)
    within_limits: bool

    def as_dict(self) -> dict[str, object]:
        return {"planner": self.planner, "gridpoints": self.gridpoints, "duration": self.duration,
                "max_ratio": self.max_ratio, "within_limits": self.within_limits}


def replan(result: OptimizeResult, *, planner: str | None = None,
           system: System | None = None) -> Replan:
    """Write the optimised path as a path file's text, read it back as `load_path` would
    (parse + check), and plan it at the result's payload (by `planner`, default the result's)."""
    path = parse_path(path_to_toml(result.path))
    check_path(path)
    planner = planner or result.planner
    sysm = (system or build_system(result.system)).with_payload(result.payload)
    traj = plan(sysm, path, result.bounds, planner=planner, gridpoints=result.gridpoints)
    return Replan(planner, result.gridpoints, traj.duration, traj.max_ratio,
                  traj.max_ratio <= 1.0 + CHECK_TOL)

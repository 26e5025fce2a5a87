"""Planners side by side on a suite: every path x system x planner on the identical problem.

A *problem* is one case of a suite on one system at the suite's payload (`left`, `right`,
`pair`, and the pair again with the grip-force limit where the case has one), with the case's
joint/motor limits and boundary speeds (`[case.limits]`) and, for the force-limited pair, its
grip model: every planner gets the identical problem. Overrides (the CLI's `--grip`,
`--joint-velocity-limit`, ...) replace them for every case; rows record them. Each planner
plans it on the same grid; a *row* holds what it found: duration, median solve time over the
repeats (dynamics along the path + the planner; planners interleaved per repeat so that load
on the machine hits them alike), the fine-grid check (max |tau|/tau_max, max |row|/bound),
the saturated fraction, and the relative difference of its duration to the best planner's.

`check_rows` is the verdict: planners must agree on feasibility and, when feasible, on the
duration within `duration_tolerance(N)`; no plan may exceed its bounds by more than
`CHECK_TOL` on the fine grid; a planner that fails with an error fails the comparison.

Rendering (JSON, CSV, Markdown, a fixed-width text table, a bar chart PNG) is in
torus_bench.report.compare; the planning core is imported inside `run_compare`.
"""

from __future__ import annotations

import importlib.util
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

from torus_bench.errors import InfeasibleError, LimitError, TorusBenchError, UnknownChoiceError
from torus_bench.model.grip import DEFAULT_GRIP, check_grip_model, check_grip_reserve
from torus_bench.model.limits import LimitSpec, override_limits
from torus_bench.model.system import System, build_system
from torus_bench.planning import planner_names, require_planner
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import MIN_GRIDPOINTS, plan, solve
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.progress import Progress

if TYPE_CHECKING:
    from torus_bench.paths.suite import Suite

AGREEMENT_TOL = 5e-3  # planners' durations agree within 0.5% at N >= AGREEMENT_MIN_N
AGREEMENT_MIN_N = 500
def _default_planners() -> tuple[str, ...]:
    """ra, ni, toppra, and copp (the second baseline) when copp-py is installed."""
    return ("ra", "ni", "toppra") + (("copp",) if importlib.util.find_spec("copp_py") else ())


DEFAULT_PLANNERS: tuple[str, ...] = _default_planners()
STATUSES = ("feasible", "infeasible", "error")



def duration_tolerance(gridpoints: int) -> float:
    """Allowed relative difference of a planner's duration to the best one.

    0.5% at N >= 500 (the issue's tolerance); on coarser grids it grows like 1/N (the
    discretisation error of the planners' different integration schemes is O(1/N)), so that
    quick runs at N = 100 allow 2.5%. All planners here solve the same segment LPs and
    agree far closer in practice (1e-6 measured)."""
    return AGREEMENT_TOL * max(1.0, AGREEMENT_MIN_N / float(gridpoints))


@dataclass(frozen=True)
class Problem:
    """One case of a suite on one system at one payload (and maybe the grip-force limit with
    its grip model), with the case's limits (None: the system's defaults)."""

    case: str
    path_file: str
    system: str
    payload_kg: float
    force_limit_n: float | None = None
    limits: LimitSpec | None = None
    grip: str = DEFAULT_GRIP
    friction: float | None = None
    pad_half_height: float | None = None
    moment_limit_nm: float | None = None
    grip_reserve: float | None = None

    @property
    def label(self) -> str:
        """'case1 pair' or 'case1 pair F<=200N' (+ ' cone mu=0.5'): unique within a suite."""
        extra = f" F<={self.force_limit_n:g}N" if self.force_limit_n is not None else ""
        if self.grip != DEFAULT_GRIP:
            extra += f" {self.grip}" + (f" mu={self.friction:g}" if self.friction is not None else "")
            extra += f" reserve={self.grip_reserve:g}" if self.grip_reserve else ""
        return f"{self.case} {self.system}{extra}"

    def bounds(self, system: System) -> Bounds:
        """The problem's bounds for `system`: force limit, grip model, limits. Raises
        LimitError, UnknownChoiceError."""
        return Bounds.for_system(system, self.force_limit_n, self.moment_limit_nm, self.limits,
                                 grip=self.grip, friction=self.friction,
                                 pad_half_height=self.pad_half_height,
                                 grip_reserve=self.grip_reserve)


GRIP_OVERRIDES = ("grip", "friction", "pad_half_height", "moment_limit", "grip_reserve")


def suite_problems(suite: Suite, *, limits: Mapping[str, Any] | None = None,
                   grip: Mapping[str, Any] | None = None) -> list[Problem]:
    """Every case x system of the suite, in suite order; the force-limited pair follows the pair.

    `limits`: LimitSpec fields that replace the cases' (`joint_velocity`, `start_speed`, ...);
    `grip`: grip keyword arguments (GRIP_OVERRIDES) that replace the force-limited pair's (a new
    `grip` model drops the case's friction and pad unless given too). Checked before any
    planning: bad values raise LimitError, UnknownChoiceError."""
    limits, grip = dict(limits or {}), dict(grip or {})
    unknown = set(grip) - set(GRIP_OVERRIDES)
    if unknown:
        raise ValueError(f"unknown grip overrides {sorted(unknown)}")
    if grip and not any(c.force_limit_n is not None for c in suite.cases):
        raise LimitError(f"--grip, --friction, --pad-half-height and --moment-limit apply to the "
                         f"force-limited pair runs; suite {suite.name!r} has none (force_limit_n)")
    out: list[Problem] = []
    for case in suite.cases:
        spec = override_limits(case.limits, limits)
        for system in ("left", "right", "pair"):
            if system in case.payloads_kg:
                out.append(Problem(case.name, str(case.path_file), system, case.payloads_kg[system],
                                   limits=spec))
        if case.force_limit_n is not None and case.force_limited_payload_kg is not None:
            kw = case.grip_kwargs()
            if "grip" in grip:
                kw.update(friction=None, pad_half_height=None, grip_reserve=None)
            kw.update(grip)
            check_grip_model(kw["grip"], case.force_limit_n, kw["moment_limit"], kw["friction"],
                             math.inf if kw["pad_half_height"] is None else kw["pad_half_height"])
            check_grip_reserve(kw["grip_reserve"], kw["grip"])
            out.append(Problem(case.name, str(case.path_file), "pair", case.force_limited_payload_kg,
                               case.force_limit_n, spec, kw["grip"], kw["friction"],
                               kw["pad_half_height"], kw["moment_limit"], kw["grip_reserve"]))
    for p in out:  # lists per joint must fit the system; bad input before any work
        if p.limits is not None:
            p.limits.resolve(p.system)
    return out


@dataclass(frozen=True)
class Row:
    """What one planner found on one problem. Times in s; ratios |value|/bound (1 = at it)."""

    case: str
    system: str
    payload_kg: float
    force_limit_n: float | None
    planner: str
    gridpoints: int
    status: str  # one of STATUSES
    grip: str = DEFAULT_GRIP  # the force-limited pair's grip model
    friction: float | None = None
    pad_half_height: float | None = None
    moment_limit_nm: float | None = None
    grip_reserve: float | None = None
    limits: LimitSpec | None = None  # joint/motor limits, boundary speeds (None: defaults)
    duration_s: float | None = None
    rel_diff: float | None = None  # (duration - best) / best over the problem's feasible rows
    solve_time_s: float = math.nan  # median over the repeats (dynamics + planner)
    dynamics_time_s: float = math.nan  # median: path dynamics and segment rows
    planner_time_s: float = math.nan  # median: the planner alone
    solve_times_s: tuple[float, ...] = ()
    max_torque_ratio: float | None = None  # fine grid
    max_ratio: float | None = None  # fine grid, every bounded row (torques, grip forces)
    max_force_n: float | None = None  # pair only
    saturated_fraction: float | None = None
    stuck_at: float | None = None  # s* when infeasible
    blocking_bounds: tuple[str, ...] = ()
    message: str | None = None  # the infeasibility or error message
    path_file: str = ""
    lp_stats: Mapping[str, int] = field(default_factory=dict)

    @property
    def problem(self) -> Problem:
        return Problem(self.case, self.path_file, self.system, self.payload_kg, self.force_limit_n,
                       self.limits, self.grip, self.friction, self.pad_half_height,
                       self.moment_limit_nm, self.grip_reserve)


@dataclass(frozen=True)
class Disagreement:
    """A reason the comparison fails: kind is 'duration', 'feasibility', 'limit' or 'error'."""

    problem: str
    kind: str
    detail: str


def with_relative_differences(rows: Sequence[Row]) -> list[Row]:
    """The rows with rel_diff set: each feasible duration against the best of its problem."""
    best: dict[Problem, float] = {}
    for r in rows:
        if r.status == "feasible" and r.duration_s is not None:
            best[r.problem] = min(best.get(r.problem, math.inf), r.duration_s)
    return [replace(r, rel_diff=(r.duration_s - best[r.problem]) / best[r.problem])
            if r.status == "feasible" and r.duration_s is not None and best[r.problem] > 0 else r
            for r in rows]


def check_rows(rows: Sequence[Row], tolerance: float,
               limit_tol: float | None = None) -> list[Disagreement]:
    """Why the rows fail the comparison (empty: they pass).

    Per problem: every planner feasible or every planner infeasible; feasible durations within
    `tolerance` (relative) of the best; every plan's fine-grid max |row|/bound <= 1 + limit_tol
    (default: the trajectory's own CHECK_TOL, 1e-3); no planner failing with an error.
    Relative differences are recomputed from the durations.
    """
    if limit_tol is None:
        limit_tol = CHECK_TOL
    out: list[Disagreement] = []
    rows = with_relative_differences(rows)
    by_problem: dict[Problem, list[Row]] = {}
    for r in rows:
        by_problem.setdefault(r.problem, []).append(r)
    for problem, group in by_problem.items():
        label = problem.label
        for r in group:
            if r.status == "error":
                out.append(Disagreement(label, "error", f"{r.planner}: {r.message}"))
        feasible = [r for r in group if r.status == "feasible"]
        infeasible = [r for r in group if r.status == "infeasible"]
        if feasible and infeasible:
            out.append(Disagreement(
                label, "feasibility",
                f"feasible for {', '.join(r.planner for r in feasible)}, infeasible for "
                f"{', '.join(f'{r.planner} (s* = {r.stuck_at:.4f})' for r in infeasible)}"))
        for r in feasible:
            if r.rel_diff is not None and r.rel_diff > tolerance:
                out.append(Disagreement(
                    label, "duration",
                    f"{r.planner}: {r.duration_s:.6f} s is {100 * r.rel_diff:.3f}% above the best "
                    f"(allowed {100 * tolerance:.3g}%)"))
            if r.max_ratio is None or not r.max_ratio <= 1.0 + limit_tol:
                out.append(Disagreement(
                    label, "limit",
                    f"{r.planner}: max |row|/bound = {r.max_ratio} on the fine grid "
                    f"(allowed 1 + {limit_tol:g})"))
    return out


@dataclass(frozen=True)
class Comparison:
    suite: str
    suite_file: str
    planners: tuple[str, ...]
    gridpoints: int
    repeats: int
    tolerance: float
    limit_tolerance: float
    rows: tuple[Row, ...]
    disagreements: tuple[Disagreement, ...]
    wall_time_s: float = math.nan
    machine: Mapping[str, object] = field(default_factory=dict)

    @property
    def agree(self) -> bool:
        return not self.disagreements

    def problems(self) -> list[Problem]:
        seen: dict[Problem, None] = {}
        for r in self.rows:
            seen.setdefault(r.problem, None)
        return list(seen)

    def as_dict(self) -> dict[str, object]:
        return {
            "suite": self.suite, "suite_file": self.suite_file, "planners": list(self.planners),
            "gridpoints": self.gridpoints, "repeats": self.repeats, "tolerance": self.tolerance,
            "limit_tolerance": self.limit_tolerance, "agree": self.agree,
            "problems": len(self.problems()), "wall_time_s": self.wall_time_s,
            "machine": dict(self.machine),
            "rows": [row_dict(r) for r in self.rows],
            "disagreements": [asdict(d) for d in self.disagreements],
        }


def row_dict(r: Row) -> dict[str, object]:
    d = asdict(r)
    d["problem"] = r.problem.label
    d["solve_times_s"] = list(r.solve_times_s)
    d["blocking_bounds"] = list(r.blocking_bounds)
    d["lp_stats"] = dict(r.lp_stats)
    d["limits"] = None if r.limits is None else r.limits.as_dict()
    return d


def machine_info() -> dict[str, object]:
    """nproc, CPU model, Python, load average: what a timing needs next to it."""
    info: dict[str, object] = {"python": sys.version.split()[0], "platform": platform.platform(),
                               "nproc": os.cpu_count()}
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    if hasattr(os, "getloadavg"):
        info["loadavg"] = [round(v, 2) for v in os.getloadavg()]
    return info


def parse_planners(text: str) -> tuple[str, ...]:
    """'ra,ni,toppra' -> ('ra', 'ni', 'toppra'); unknown names raise UnknownChoiceError, a
    planner whose package is missing MissingPackageError: before any work, as `plan` does,
    not as an error row per problem."""
    names = tuple(p.strip() for p in text.split(",") if p.strip())
    if not names:
        raise LimitError(f"--planners needs at least one planner, got {text!r}")
    if len(set(names)) != len(names):
        raise LimitError(f"--planners lists a planner twice: {text!r}")
    for p in names:
        if p not in planner_names():
            raise UnknownChoiceError("planner", p, planner_names())
        require_planner(p)
    return names


def run_compare(suite: Suite, planners: Sequence[str] = DEFAULT_PLANNERS, *,
                gridpoints: int = AGREEMENT_MIN_N, repeats: int = 3,
                tolerance: float | None = None, progress: Progress | None = None,
                limits: Mapping[str, Any] | None = None,
                grip: Mapping[str, Any] | None = None) -> Comparison:
    """Plan every problem of `suite` with every planner; see the module docstring.

    The first repeat plans with the fine-grid check (`planning.plan`); further repeats only
    solve on the grid (`planning.pipeline`) for the timing.

    Args:
        suite: the cases (paths, systems, payloads).
        planners: registered planner names.
        gridpoints: the grid of every plan; repeats: timed solves per planner and problem.
        tolerance: allowed relative duration difference (None: `duration_tolerance`).
        progress: called per planner call.
        limits, grip: overrides of every case's limits and grip model (`suite_problems`).

    Returns:
        The Comparison: a row per problem and planner, and the disagreements.

    Raises:
        The path and model errors of bad input (LimitError, UnknownChoiceError, PathError).
        Infeasibility is an answer (a row), and so is any other TorusBenchError of a planner
        (status 'error', which fails the check).
    """
    if isinstance(gridpoints, bool) or int(gridpoints) != gridpoints or gridpoints < MIN_GRIDPOINTS:
        raise LimitError(f"gridpoints must be an integer >= {MIN_GRIDPOINTS}, got {gridpoints!r}")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise LimitError(f"repeats must be an integer >= 1, got {repeats!r}")
    planners = parse_planners(",".join(planners))
    tol = duration_tolerance(gridpoints) if tolerance is None else float(tolerance)
    if not (math.isfinite(tol) and tol >= 0):
        raise LimitError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    problems = suite_problems(suite, limits=limits, grip=grip)
    paths = {c.name: c.load_path() for c in suite.cases}  # bad paths fail before any planning
    t_start = time.perf_counter()
    _warm_up(planners, paths[suite.cases[0].name], build_system)
    total, done = len(problems) * len(planners) * repeats, 0
    rows: list[Row] = []
    for problem in problems:
        system = build_system(problem.system, problem.payload_kg)
        path = paths[problem.case]
        runs: dict[str, list[_Run]] = {p: [] for p in planners}
        for rep in range(repeats):
            for name in planners:
                if progress is not None:
                    progress(done, total, f"{problem.label} {name}")
                runs[name].append(_run_once(system, path, name, gridpoints, problem,
                                            check=rep == 0))
                done += 1
        rows.extend(_row(problem, name, gridpoints, runs[name]) for name in planners)
    if progress is not None:
        progress(total, total, "done")
    rows = with_relative_differences(rows)
    return Comparison(
        suite=suite.name, suite_file=str(suite.file), planners=planners, gridpoints=int(gridpoints),
        repeats=int(repeats), tolerance=tol, limit_tolerance=CHECK_TOL, rows=tuple(rows),
        disagreements=tuple(check_rows(rows, tol)), wall_time_s=time.perf_counter() - t_start,
        machine=machine_info(),
    )


@dataclass(frozen=True)
class _Run:
    """One planner call: the timing, and (first repeat) the checked trajectory's numbers."""

    status: str
    dynamics: float
    planner: float
    result: Mapping[str, object]


def _warm_up(planners: Sequence[str], path: object, build: Callable[..., object]) -> None:
    """Import each planner's modules and touch its code paths once on a tiny grid, so that the
    first timed call does not pay for imports (toppra's import alone is ~0.5 s)."""
    system = build("left", 0.0)
    for name in planners:
        try:
            solve(system, path, planner=name, gridpoints=20)  # type: ignore[arg-type]
        except TorusBenchError:
            pass  # only the imports matter here; a real failure shows in the timed runs


def _run_once(system: object, path: object, planner: str, gridpoints: int,
              problem: Problem, *, check: bool) -> _Run:
    t0 = time.perf_counter()
    try:
        if check:
            traj = plan(system, path, problem.bounds(system), planner=planner,  # type: ignore[arg-type]
                        gridpoints=gridpoints)
            timings = traj.timings
            result: dict[str, object] = {
                "duration_s": traj.duration, "max_torque_ratio": traj.max_torque_ratio,
                "max_ratio": traj.max_ratio, "max_force_n": traj.max_force,
                "saturated_fraction": traj.saturated_fraction,
                "lp_stats": dict(traj.info.get("lp_stats", {})),  # type: ignore[call-overload]
            }
        else:
            sol = solve(system, path, problem.bounds(system), planner=planner,  # type: ignore[arg-type]
                        gridpoints=gridpoints)
            timings, result = sol.timings, {"duration_s": sol.duration}
    except InfeasibleError as exc:
        elapsed = time.perf_counter() - t0
        return _Run("infeasible", math.nan, elapsed, {
            "stuck_at": exc.s_star, "blocking_bounds": tuple(exc.bounds), "message": str(exc)})
    except TorusBenchError as exc:
        elapsed = time.perf_counter() - t0
        return _Run("error", math.nan, elapsed, {"message": f"{type(exc).__name__}: {exc}"})
    return _Run("feasible", timings["dynamics"], timings["planner"], result)


def _median(values: Iterable[float]) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return statistics.median(vals) if vals else math.nan


def _row(problem: Problem, planner: str, gridpoints: int, runs: Sequence[_Run]) -> Row:
    first = runs[0]
    totals = [r.planner + (r.dynamics if math.isfinite(r.dynamics) else 0.0) for r in runs]
    common = dict(case=problem.case, system=problem.system, payload_kg=problem.payload_kg,
                  force_limit_n=problem.force_limit_n, grip=problem.grip, friction=problem.friction,
                  pad_half_height=problem.pad_half_height, moment_limit_nm=problem.moment_limit_nm,
                  grip_reserve=problem.grip_reserve, limits=problem.limits,
                  planner=planner, gridpoints=gridpoints,
                  path_file=problem.path_file, solve_time_s=_median(totals),
                  dynamics_time_s=_median(r.dynamics for r in runs),
                  planner_time_s=_median(r.planner for r in runs), solve_times_s=tuple(totals))
    statuses = {r.status for r in runs}
    if len(statuses) > 1:  # a planner that changes its mind between repeats is an error
        return Row(status="error", message=f"repeats gave {', '.join(sorted(statuses))}", **common)
    res = first.result
    if first.status == "feasible":
        return Row(status="feasible", duration_s=float(res["duration_s"]),  # type: ignore[arg-type]
                   max_torque_ratio=res["max_torque_ratio"],  # type: ignore[arg-type]
                   max_ratio=res["max_ratio"], max_force_n=res["max_force_n"],  # type: ignore[arg-type]
                   saturated_fraction=res["saturated_fraction"],  # type: ignore[arg-type]
                   lp_stats=res["lp_stats"], **common)  # type: ignore[arg-type]
    return Row(status=first.status, stuck_at=res.get("stuck_at"),  # type: ignore[arg-type]
               blocking_bounds=res.get("blocking_bounds", ()),  # type: ignore[arg-type]
               message=res.get("message"), **common)  # type: ignore[arg-type]

"""Planners side by side on a generated suite (issue 23): N seeded random paths
(paths/random_suite.py), every planner on the identical problem of each path, in this process
or on the sweep engine's Dask cluster.

Per path and planner a *row*: the verdict (feasible / infeasible / error), the duration of the
checked plan (plan + refinement + fine check: `plan_spatial`, planning.plan for the planar
systems) and its fine-grid max |row|/bound and refinement rounds, the time of that checked
answer, and the median over `repeats` of the bare solve (path sampling, dynamics, rows and the
planner, no fine check: `solve_spatial`, planning.pipeline) with its two parts. `toppra-native`
is toppra's own pipeline on the same spline (planning/toppra_native.py; one arm only): its
solve time is its whole pipeline, its duration the one on its grid, and its fine-grid ratio is
reported by our check of its profile but not judged (toppra has no refinement).

`check_suite_rows` is the verdict: on every path all planners give the same verdict; where all
are feasible every duration is within `duration_tolerance(N)` (0.5% at N >= 500) of the best;
no checked plan exceeds its bounds by more than CHECK_TOL; no planner fails with an error.
`summarise` gives the per-planner table: median and p90 solve time, durations relative to the
best, disagreements, failures.

Compute only: the table, figure and parquet rows are report.compare_suite's.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError, TorusBenchError, UnknownChoiceError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system import build_system
from torus_bench.paths.random_suite import RandomSuite
from torus_bench.planning import planner_names, require_planner
from torus_bench.planning.pipeline import MIN_GRIDPOINTS, plan, solve
from torus_bench.planning.spatial import fine_check, plan_spatial, solve_spatial, spatial_bounds
from torus_bench.planning.toppra_native import NAME as NATIVE
from torus_bench.planning.toppra_native import toppra_native
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.progress import Progress, tell
from torus_bench.studies.compare import DEFAULT_PLANNERS, duration_tolerance, machine_info

STATUSES = ("feasible", "infeasible", "error")
WARM_GRIDPOINTS = 50  # the warm-up plan per planner and process: imports, compiled kernels


@dataclass(frozen=True)
class SuiteRow:
    """What one planner found on one path. Times [s]; ratios |value|/bound (1 = at it)."""

    suite: str
    path: str
    seed: int
    system: str
    planner: str
    gridpoints: int
    status: str  # one of STATUSES
    duration_s: float | None = None  # the checked plan's (toppra-native: its own grid's)
    rel_diff: float | None = None  # (duration - best) / best over the path's feasible rows
    solve_time_s: float = math.nan  # median over the repeats: dynamics + planner, no check
    dynamics_time_s: float = math.nan  # median: path sampling, dynamics, rows
    planner_time_s: float = math.nan  # median: the planner alone
    library_time_s: float | None = None  # median: the library's own solve (copp's Rust, toppra's)
    checked_time_s: float | None = None  # the checked answer: plan + refinement + fine check
    max_ratio: float | None = None  # fine grid, every bound
    worst: str | None = None  # the bound at max_ratio
    rounds: int | None = None  # refinement rounds of the checked plan
    final_gridpoints: int | None = None
    stuck_at: float | None = None
    message: str | None = None
    solve_times_s: tuple[float, ...] = ()


@dataclass(frozen=True)
class SuiteDisagreement:
    """Why a path fails the comparison: kind 'duration', 'feasibility', 'limit' or 'error'."""

    path: str
    planner: str
    kind: str
    detail: str


@dataclass(frozen=True)
class PlannerSummary:
    """One line of the suite's table: a planner over all paths. Times [s]."""

    planner: str
    paths: int
    feasible: int
    median_solve_s: float
    p90_solve_s: float
    median_planner_s: float
    median_checked_s: float | None
    median_rel_diff: float | None  # duration / best - 1 over the paths where all are feasible
    max_rel_diff: float | None
    disagreements: int  # paths where this planner disagrees
    failures: int  # error rows
    max_rounds: int | None

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class SuiteComparison:
    suite: RandomSuite
    planners: tuple[str, ...]
    gridpoints: int
    repeats: int
    tolerance: float
    rows: tuple[SuiteRow, ...]
    disagreements: tuple[SuiteDisagreement, ...]
    summary: tuple[PlannerSummary, ...]
    workers: int = 0  # Dask workers (0: this process)
    wall_time_s: float = math.nan
    machine: Mapping[str, object] = field(default_factory=dict)

    @property
    def agree(self) -> bool:
        return not self.disagreements

    def as_dict(self) -> dict[str, object]:
        return {
            "suite": self.suite.name, "suite_file": self.suite.file,
            "generator": self.suite.generator, "system": self.suite.system,
            "paths": len({r.path for r in self.rows}), "planners": list(self.planners),
            "gridpoints": self.gridpoints, "repeats": self.repeats, "tolerance": self.tolerance,
            "limit_tolerance": CHECK_TOL, "agree": self.agree, "workers": self.workers,
            "wall_time_s": self.wall_time_s, "machine": dict(self.machine),
            "summary": [s.as_dict() for s in self.summary],
            "disagreements": [asdict(d) for d in self.disagreements],
            "rows": [suite_row_dict(r) for r in self.rows],
        }


def suite_row_dict(r: SuiteRow) -> dict[str, object]:
    d = asdict(r)
    d["solve_times_s"] = list(r.solve_times_s)
    return d


def suite_planners(suite: RandomSuite, text: str | None = None) -> tuple[str, ...]:
    """The planners to run: `text` ('ra,toppra-native'), else the suite's, else the default
    ones (+ toppra-native for one arm). Raises UnknownChoiceError, LimitError (a name twice,
    toppra-native where it cannot run), MissingPackageError (a baseline's package)."""
    if text is not None:
        names = tuple(p.strip() for p in text.split(",") if p.strip())
        if not names:
            raise LimitError(f"--planners needs at least one planner, got {text!r}")
    elif suite.planners:
        names = suite.planners
    else:
        names = DEFAULT_PLANNERS + ((NATIVE,) if suite.generator == "joint" else ())
    if len(set(names)) != len(names):
        raise LimitError(f"the planners list one twice: {', '.join(names)}")
    for p in names:
        if p == NATIVE:
            if suite.generator != "joint":
                raise LimitError(f"{NATIVE} (toppra's own pipeline) plans one URDF arm on a joint "
                                 f"path; suite {suite.name} is {suite.generator} paths of "
                                 f"{suite.system}")
            continue
        if p not in planner_names():
            raise UnknownChoiceError("planner", p, (*planner_names(), NATIVE))
        require_planner(p)
    return names


@dataclass(frozen=True)
class PathTask:
    """One path of a suite with every planner: picklable (a Dask task); the worker generates
    the path from the suite's spec and the seed."""

    suite: RandomSuite
    seed: int
    planners: tuple[str, ...]
    gridpoints: int
    repeats: int


# --- one path -----------------------------------------------------------------------------

_WARM: set[tuple[str, str]] = set()  # (system, planner) warmed up in this process
_SYSTEMS: dict[tuple[str, float | None], Any] = {}  # built systems of this process (values)


def _system(suite: RandomSuite) -> Any:
    key = (suite.system, suite.payload_kg)
    if key not in _SYSTEMS:
        if suite.spatial:
            _SYSTEMS[key] = build_spatial_system(suite.system)
        else:
            _SYSTEMS[key] = build_system(suite.system, suite.payload_kg or 0.0)
    return _SYSTEMS[key]


def warm_up(suite: RandomSuite, planners: Sequence[str], path: Any = None) -> None:
    """Plan `path` (default: the suite's first) once on a coarse grid with every planner, so
    that no timed call pays for imports or compiling (once per process and planner).

    Raises:
        LimitError and the other errors of a suite this build cannot plan (e.g. a pair of URDF
        arms before planning/spatial.py plans pairs): before any timed work.
    """
    system = _system(suite)
    todo = [p for p in planners if (suite.system, p) not in _WARM]
    if not todo:
        return
    path = path if path is not None else suite.path(suite.seed, system)
    for name in todo:
        try:
            _solve(suite, system, path, name, WARM_GRIDPOINTS)
        except InfeasibleError:
            pass  # only the imports and the kernels matter here
        _WARM.add((suite.system, name))


def _solve(suite: RandomSuite, system: Any, path: Any, planner: str, n: int
           ) -> tuple[float, float, float, float | None]:
    """(dynamics, planner, duration, the library's own solve or None) [s] of the bare solve."""
    if planner == NATIVE:
        nat = toppra_native(system, path, n)
        return nat.timings["setup"], nat.timings["solve"], nat.duration, nat.timings["solve"]
    if suite.spatial:
        sol = solve_spatial(system, path, planner=planner, gridpoints=n)
        timings, duration, info = sol.timings, sol.duration, sol.info
    else:
        planar = solve(system, path, planner=planner, gridpoints=n)
        timings, duration, info = planar.timings, planar.duration, planar.profile.info
    own = info.get("timings", {})
    lib = own.get(planner) if isinstance(own, dict) else None  # "copp", "toppra": the library
    return timings["dynamics"], timings["planner"], duration, lib


def _checked(suite: RandomSuite, system: Any, path: Any, planner: str, n: int) -> dict[str, Any]:
    """The checked answer's numbers: duration, max_ratio, worst, rounds, final_gridpoints."""
    if planner == NATIVE:
        nat = toppra_native(system, path, n)
        ratio, names = fine_check(system, path, spatial_bounds(system), nat.s, nat.x, nat.u, 10)
        j = int(np.argmax(ratio.max(axis=0)))
        return {"duration_s": nat.duration, "max_ratio": float(ratio.max()), "worst": names[j],
                "final_gridpoints": int(nat.s.size), "checked_time_s": None}
    t0 = time.perf_counter()
    if suite.spatial:
        sp = plan_spatial(system, path, planner=planner, gridpoints=n)
        out: dict[str, Any] = {"duration_s": sp.duration, "max_ratio": sp.max_ratio,
                               "worst": sp.worst, "rounds": sp.rounds,
                               "final_gridpoints": int(sp.s.size)}
    else:
        traj = plan(system, path, planner=planner, gridpoints=n)
        out = {"duration_s": traj.duration, "max_ratio": traj.max_ratio,
               "final_gridpoints": int(np.asarray(traj.s).size)}
    out["checked_time_s"] = time.perf_counter() - t0
    return out


def run_path(task: PathTask) -> list[SuiteRow]:
    """Every planner's row on one path (planners interleaved per repeat, their order rotated,
    so that load on the machine hits them alike). Never raises for what a planner gets wrong:
    infeasible and error rows are answers."""
    suite = task.suite
    system = _system(suite)
    path = suite.path(task.seed, system)
    warm_up(suite, task.planners, path)
    name = getattr(path, "name", f"seed-{task.seed}")
    common = dict(suite=suite.name, path=name, seed=task.seed, system=suite.system,
                  gridpoints=task.gridpoints)
    checked: dict[str, dict[str, Any]] = {}
    samples: dict[str, list[tuple[float, float, float | None]]] = {p: [] for p in task.planners}
    failed: dict[str, SuiteRow] = {}
    for rep in range(task.repeats):
        k = rep % len(task.planners)
        for p in task.planners[k:] + task.planners[:k]:
            if p in failed:
                continue
            try:
                if rep == 0:
                    checked[p] = _checked(suite, system, path, p, task.gridpoints)
                dyn, pl, _, lib = _solve(suite, system, path, p, task.gridpoints)
                samples[p].append((dyn, pl, lib))
            except InfeasibleError as exc:
                failed[p] = SuiteRow(planner=p, status="infeasible", stuck_at=exc.s_star,
                                     message=str(exc), **common)  # type: ignore[arg-type]
            except TorusBenchError as exc:
                failed[p] = SuiteRow(planner=p, status="error",
                                     message=f"{type(exc).__name__}: {exc}",
                                     **common)  # type: ignore[arg-type]
    rows = []
    for p in task.planners:
        if p in failed:
            rows.append(failed[p])
            continue
        s = samples[p]
        libs = [v[2] for v in s if v[2] is not None]
        rows.append(SuiteRow(
            planner=p, status="feasible", solve_time_s=statistics.median(v[0] + v[1] for v in s),
            dynamics_time_s=statistics.median(v[0] for v in s),
            planner_time_s=statistics.median(v[1] for v in s),
            library_time_s=statistics.median(libs) if libs else None,
            solve_times_s=tuple(v[0] + v[1] for v in s), **checked[p],
            **common))  # type: ignore[arg-type]
    return rows


# --- the verdict and the table ------------------------------------------------------------

def with_relative_differences(rows: Sequence[SuiteRow]) -> list[SuiteRow]:
    """The rows with rel_diff set: each feasible duration against the best of its path."""
    best: dict[str, float] = {}
    for r in rows:
        if r.status == "feasible" and r.duration_s is not None:
            best[r.path] = min(best.get(r.path, math.inf), r.duration_s)
    return [replace(r, rel_diff=(r.duration_s - best[r.path]) / best[r.path])
            if r.status == "feasible" and r.duration_s is not None and best[r.path] > 0 else r
            for r in rows]


def check_suite_rows(rows: Sequence[SuiteRow], tolerance: float,
                     limit_tol: float = CHECK_TOL) -> list[SuiteDisagreement]:
    """Why the rows fail the comparison (empty: they pass); see the module docstring.
    A verdict that differs from the majority's of its path (ties: the infeasible ones) is the
    planner's disagreement. Relative differences are recomputed from the durations."""
    out: list[SuiteDisagreement] = []
    by_path: dict[str, list[SuiteRow]] = {}
    for r in with_relative_differences(rows):
        by_path.setdefault(r.path, []).append(r)
    for path, group in by_path.items():
        for r in group:
            if r.status == "error":
                out.append(SuiteDisagreement(path, r.planner, "error", r.message or ""))
        verdicts = [r for r in group if r.status in ("feasible", "infeasible")]
        n_feasible = sum(r.status == "feasible" for r in verdicts)
        if 0 < n_feasible < len(verdicts):
            majority = "feasible" if n_feasible > len(verdicts) - n_feasible else "infeasible"
            for r in verdicts:
                if r.status != majority:
                    out.append(SuiteDisagreement(
                        path, r.planner, "feasibility",
                        f"{r.planner}: {r.status}, the others {majority}"
                        + (f" (s* = {r.stuck_at:.4f})" if r.stuck_at is not None else "")))
        elif n_feasible == len(verdicts) == len(group):
            for r in group:
                if r.rel_diff is not None and r.rel_diff > tolerance:
                    out.append(SuiteDisagreement(
                        path, r.planner, "duration",
                        f"{r.planner}: {r.duration_s:.6f} s is {100 * r.rel_diff:.3f}% above the "
                        f"best (allowed {100 * tolerance:.3g}%)"))
        for r in group:
            if r.status == "feasible" and r.planner != NATIVE and not (
                    r.max_ratio is not None and r.max_ratio <= 1.0 + limit_tol):
                out.append(SuiteDisagreement(
                    path, r.planner, "limit",
                    f"{r.planner}: max |row|/bound = {r.max_ratio} on the fine grid (allowed 1 + "
                    f"{limit_tol:g})"))
    return out


def _quantile(values: Sequence[float], q: float) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.quantile(vals, q)) if vals else math.nan


def summarise(rows: Sequence[SuiteRow], planners: Sequence[str],
              disagreements: Sequence[SuiteDisagreement]) -> list[PlannerSummary]:
    """The per-planner table; relative durations only over the paths where all are feasible."""
    rows = with_relative_differences(rows)
    all_feasible = {p for p in {r.path for r in rows}
                    if all(r.status == "feasible" for r in rows if r.path == p)}
    out = []
    for p in planners:
        mine = [r for r in rows if r.planner == p]
        ok = [r for r in mine if r.status == "feasible"]
        rel = [r.rel_diff for r in ok if r.path in all_feasible and r.rel_diff is not None]
        checked = [r.checked_time_s for r in ok if r.checked_time_s is not None]
        rounds = [r.rounds for r in ok if r.rounds is not None]
        out.append(PlannerSummary(
            planner=p, paths=len(mine), feasible=len(ok),
            median_solve_s=_quantile([r.solve_time_s for r in ok], 0.5),
            p90_solve_s=_quantile([r.solve_time_s for r in ok], 0.9),
            median_planner_s=_quantile([r.planner_time_s for r in ok], 0.5),
            median_checked_s=_quantile(checked, 0.5) if checked else None,
            median_rel_diff=float(np.median(rel)) if rel else None,
            max_rel_diff=max(rel) if rel else None,
            disagreements=len({d.path for d in disagreements if d.planner == p}),
            failures=sum(r.status == "error" for r in mine),
            max_rounds=max(rounds) if rounds else None))
    return out


def run_compare_suite(suite: RandomSuite, planners: Sequence[str] | None = None, *,
                      paths: int | None = None, gridpoints: int | None = None, repeats: int = 1,
                      tolerance: float | None = None, client: Any = None,
                      progress: Progress | None = None) -> SuiteComparison:
    """Every planner on every path of a generated suite; see the module docstring.

    Args:
        suite: the spec (paths/random_suite.load_random_suite).
        planners: names (None: suite_planners' default).
        paths: the first `paths` seeds only (None: the suite's count); gridpoints: the grid
            (None: the suite's); repeats: timed bare solves per planner and path.
        tolerance: allowed relative duration difference (None: duration_tolerance(N)).
        client: a distributed.Client (studies.sweep.open_client): one task per path on its
            workers; None: in this process.
        progress: called per path.

    Returns:
        The SuiteComparison.

    Raises:
        LimitError (bad counts; a suite this build cannot plan, e.g. a pair of URDF arms before
        planning/spatial.py plans pairs: raised by the warm-up before any timed work),
        UnknownChoiceError, PathError.
    """
    names = suite_planners(suite, ",".join(planners) if planners is not None else None)
    n_paths = suite.paths if paths is None else paths
    if isinstance(n_paths, bool) or int(n_paths) != n_paths or not 1 <= n_paths <= suite.paths:
        raise LimitError(f"paths must be an integer from 1 to the suite's {suite.paths}, got {paths!r}")
    n = suite.gridpoints if gridpoints is None else gridpoints
    if isinstance(n, bool) or int(n) != n or n < MIN_GRIDPOINTS:
        raise LimitError(f"gridpoints must be an integer >= {MIN_GRIDPOINTS}, got {gridpoints!r}")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise LimitError(f"repeats must be an integer >= 1, got {repeats!r}")
    tol = duration_tolerance(int(n)) if tolerance is None else float(tolerance)
    if not (math.isfinite(tol) and tol >= 0):
        raise LimitError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    t_start = time.perf_counter()
    tell(progress, 0, int(n_paths), "warming up (imports, compiled kernels)")
    warm_up(suite, names)  # a suite this build cannot plan fails here, in one line
    tasks = [PathTask(suite, seed, names, int(n), int(repeats))
             for seed in suite.seeds()[: int(n_paths)]]
    rows: list[SuiteRow] = []
    workers = 0
    if client is None:
        for i, task in enumerate(tasks):
            rows.extend(run_path(task))
            tell(progress, i + 1, len(tasks), rows[-1].path)
    else:
        from distributed import as_completed

        workers = len(client.scheduler_info()["workers"])
        futures = [client.submit(run_path, t, pure=False, key=f"suite-{suite.name}-{t.seed}-{n}")
                   for t in tasks]
        by_seed: dict[int, list[SuiteRow]] = {}
        try:
            for i, fut in enumerate(as_completed(futures)):
                got = fut.result()
                by_seed[got[0].seed] = got
                tell(progress, i + 1, len(tasks), got[0].path)
        finally:
            client.cancel([f for f in futures if not f.done()])
        rows = [r for t in tasks for r in by_seed[t.seed]]  # suite order, not finishing order
    rows = with_relative_differences(rows)
    dis = check_suite_rows(rows, tol)
    return SuiteComparison(
        suite=suite, planners=names, gridpoints=int(n), repeats=int(repeats), tolerance=tol,
        rows=tuple(rows), disagreements=tuple(dis), summary=tuple(summarise(rows, names, dis)),
        workers=workers, wall_time_s=time.perf_counter() - t_start, machine=machine_info())

"""Sweeps: one study (max payload, plan, compare) over every combination of paths, systems and
bounds a spec names, run on Dask (an in-process LocalCluster by default, or an existing
cluster by address).

- `load_spec(file)`: the TOML spec (format in the README, "Sweeps"), checked by tomlfile.Table
  with file:line [key] errors (SweepSpecError).
- `SweepSpec.generated_paths()`: the line family of `[lines]` (torus_bench.paths.lines); the
  CLI writes them to DIR/paths/ (report.sweep) before `tasks()` reads them back, so every row
  names a file it can be re-run from alone.
- `SweepSpec.tasks(path_files)`: one `SweepTask` per row; its `task_id` is a hash of the
  settings and of the path file's text, so a re-run recognises what it has done. The pair's
  force-limited rows run once per grip model of `grip` (and per friction of `friction` for
  `cone`); `[limits]` (joint/motor limits, boundary speeds: a validation profile's keys) apply
  to every row. Grip, friction and limits enter the hash only when not the default, so the
  ids of sweeps made before them are unchanged.
- `run_task(task)`: one row (a dict of RESULT_COLUMNS). Anything a task raises becomes a row
  with status "error" and the message: a bad path never stops a sweep.
- `run_sweep(tasks, client, on_row=...)`: submits the tasks not in `done`, hands each row to
  `on_row` as soon as it finishes (as_completed), so a caller that writes it loses nothing when
  the run is killed. A worker that dies mid-task is Dask's to handle: the scheduler re-runs
  the task on another worker (distributed's `allowed-failures`).

Compute only: files are report.sweep's (the writer is passed in as `on_row`).
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import math
import os
import socket
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from torus_bench.errors import DataFileError, LimitError, PathCheckError, PathError, SweepSpecError
from torus_bench.model.grip import DEFAULT_GRIP, GRIP_MODELS, check_grip_reserve
from torus_bench.model.limits import LimitSpec, limit_spec_from_table
from torus_bench.paths.lines import GridRange, LineSpec, line_family
from torus_bench.paths.path import BSplinePath
from torus_bench.progress import Progress, tell
from torus_bench.tomlfile import Table, read_table

STUDIES = ("max_payload", "plan", "compare")
DEFAULT_PLANNER = "ra"
DEFAULT_GRIDPOINTS = 300
DEFAULT_TOL_KG = 0.01
DEFAULT_COMPARE_PLANNERS = ("ra", "toppra")
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

TOP_KEYS = ("name", "study", "paths", "systems", "force_limits", "payloads", "planner", "planners",
            "gridpoints", "tol_kg", "lines", "grip", "friction", "grip_reserve", "limits")
LINE_KEYS = ("x", "z", "directions", "length", "alpha", "angle_unit")

# One row per task; the parquet schema (report.sweep) has exactly these columns.
RESULT_COLUMNS = (
    "task_id", "study", "path_name", "path_file", "system", "force_limit", "grip", "friction",
    "grip_reserve", "limits", "payload", "planner",
    "gridpoints", "tol_kg", "feasible", "max_payload", "duration", "limiting_s",
    "limiting_bounds", "static_capacity", "line_x", "line_z", "line_direction", "line_length",
    "line_alpha", "status", "error", "error_type", "message", "elapsed", "worker", "versions",
)


@dataclass(frozen=True)
class SweepTask:
    """Everything one row needs, picklable; `path_text` travels with the task, so a worker on
    another machine needs no shared file system."""

    study: str
    path_name: str
    path_file: str
    path_text: str
    system: str
    force_limit: float | None
    payload: float | None
    planner: str
    gridpoints: int
    tol_kg: float
    line: LineSpec | None = None
    grip: str | None = None  # the force-limited pair's grip model (None: no grip bound)
    friction: float | None = None  # cone only
    limits: LimitSpec | None = None  # joint/motor limits, boundary speeds (None: defaults)
    grip_reserve: float | None = None  # cone only: the plans' grip reserve

    @property
    def settings(self) -> dict[str, Any]:
        """What decides the row's numbers (the task id hashes it; grip, friction and limits
        only when set and not the default, so older sweeps keep their ids)."""
        out = {"study": self.study, "path_name": self.path_name,
               "path_sha256": hashlib.sha256(self.path_text.encode()).hexdigest(),
               "system": self.system, "force_limit": self.force_limit, "payload": self.payload,
               "planner": self.planner, "gridpoints": self.gridpoints, "tol_kg": self.tol_kg}
        if self.grip not in (None, DEFAULT_GRIP):
            out["grip"] = self.grip
        if self.friction is not None:
            out["friction"] = self.friction
        if self.grip_reserve:
            out["grip_reserve"] = self.grip_reserve
        if self.limits is not None:
            out["limits"] = self.limits.to_dict()
        return out

    def bounds(self, system: Any) -> Any:
        """The row's bounds for `system` (planning.bounds.Bounds): force limit, grip, limits."""
        from torus_bench.planning.bounds import Bounds

        return Bounds.for_system(system, self.force_limit, None, self.limits,
                                 grip=self.grip or DEFAULT_GRIP, friction=self.friction,
                                 grip_reserve=self.grip_reserve)

    @property
    def task_id(self) -> str:
        text = json.dumps(self.settings, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class SweepSpec:
    name: str
    study: str
    file: str
    path_files: tuple[str, ...]  # files named by `paths` (globs expanded), absolute
    systems: tuple[str, ...]
    force_limits: tuple[float, ...]
    payloads: tuple[float, ...]
    planner: str
    planners: tuple[str, ...]
    gridpoints: int
    tol_kg: float
    lines: tuple[LineSpec, ...] = ()
    line_settings: dict[str, Any] = field(default_factory=dict)
    grips: tuple[str, ...] = (DEFAULT_GRIP,)
    frictions: tuple[float, ...] = ()
    limits: LimitSpec | None = None
    grip_reserve: float | None = None  # the cone rows' grip reserve

    def generated_paths(self) -> list[BSplinePath]:
        return [line.path() for line in self.lines]

    def combos(self) -> list[tuple[str, float | None, str | None, float | None]]:
        """(system, force_limit, grip, friction): every system unbounded, the pair also per
        force limit x grip model (x friction for `cone`)."""
        out: list[tuple[str, float | None, str | None, float | None]] = [
            (s, None, None, None) for s in self.systems]
        if "pair" in self.systems:
            for f in self.force_limits:
                for g in self.grips:
                    out += [("pair", f, g, mu) for mu in (self.frictions if g == "cone" else (None,))]
        return out

    def tasks(self, generated_files: Sequence[str | os.PathLike[str]] = ()) -> list[SweepTask]:
        """One task per row: every path x (system, bound) x payload (plan, compare) x planner
        (compare). `generated_files`: where the `[lines]` paths were written, in their order."""
        if len(generated_files) != len(self.lines):
            raise ValueError(f"{len(self.lines)} generated paths but {len(generated_files)} files")
        sources: list[tuple[str, LineSpec | None]] = [(f, None) for f in self.path_files]
        sources += [(os.path.abspath(f), ln) for f, ln in zip(generated_files, self.lines, strict=True)]
        payloads: tuple[float | None, ...] = self.payloads if self.study != "max_payload" else (None,)
        planners = self.planners if self.study == "compare" else (self.planner,)
        out = []
        for file, line in sources:
            try:
                text = Path(file).read_text(encoding="utf-8")
            except OSError as exc:
                raise SweepSpecError(f"cannot read path file {file}: {exc.strerror or exc}",
                                     file=self.file) from None
            name = line.name if line is not None else _path_name(text, file)
            for system, force, grip, mu in self.combos():
                for payload in payloads:
                    for planner in planners:
                        out.append(SweepTask(self.study, name, file, text, system, force, payload,
                                             planner, self.gridpoints, self.tol_kg, line, grip, mu,
                                             self.limits,
                                             self.grip_reserve if grip == "cone" else None))
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "study": self.study, "file": self.file,
                "path_files": list(self.path_files), "systems": list(self.systems),
                "force_limits": list(self.force_limits), "payloads": list(self.payloads),
                "planner": self.planner, "planners": list(self.planners),
                "gridpoints": self.gridpoints, "tol_kg": self.tol_kg, "lines": self.line_settings,
                "generated_paths": len(self.lines), "grip": list(self.grips),
                "friction": list(self.frictions), "grip_reserve": self.grip_reserve,
                "limits": None if self.limits is None else self.limits.to_dict()}


def _path_name(text: str, file: str) -> str:
    from torus_bench.paths.files import parse_path

    try:
        return parse_path(text, file=file).name
    except (PathError, DataFileError):
        return Path(file).stem  # the task will report what is wrong with it


# --- the spec -----------------------------------------------------------------------------

def load_spec(file: str | os.PathLike[str]) -> SweepSpec:
    """Read and check a sweep spec; paths and globs are relative to the spec's folder."""
    from torus_bench.model.system import SYSTEMS
    from torus_bench.planning import planner_names

    top = read_table(Path(file), SweepSpecError)
    top.only(TOP_KEYS)
    name = top.string("name", nonempty=True)
    study = top.choice("study", STUDIES, what="study")
    systems = tuple(_strings(top, "systems", choices=SYSTEMS, what="system"))
    if not systems:
        raise top.fail("systems must name at least one system", "systems")
    force_limits = tuple(_numbers(top, "force_limits", [], positive=True))
    if force_limits and "pair" not in systems:
        raise top.fail("force_limits bound the pair's grip: add \"pair\" to systems", "force_limits")
    if study == "max_payload":
        if "payloads" in top:
            raise top.fail("payloads are for study plan or compare (max_payload searches it)",
                           "payloads")
        payloads: tuple[float, ...] = ()
    else:
        payloads = tuple(_numbers(top, "payloads", [], minimum=0.0))
        if not payloads:
            raise top.fail(f"study {study} needs payloads (a list of masses [kg])", "payloads")
    planner = top.choice("planner", planner_names(), DEFAULT_PLANNER, what="planner")
    if "planners" in top and study != "compare":
        raise top.fail("planners is for study compare (use planner)", "planners")
    planners = tuple(_strings(top, "planners", default=list(DEFAULT_COMPARE_PLANNERS),
                              choices=planner_names(), what="planner"))
    gridpoints = top.integer("gridpoints", DEFAULT_GRIDPOINTS, minimum=3)
    tol_kg = top.number("tol_kg", DEFAULT_TOL_KG, positive=True)
    grips, frictions = _grips(top, force_limits)
    reserve = None
    if "grip_reserve" in top:
        if "cone" not in grips:
            raise top.fail("grip_reserve is for the 'cone' grip model: add \"cone\" to grip",
                           "grip_reserve")
        try:
            reserve = check_grip_reserve(top.number("grip_reserve"), "cone")
        except LimitError as exc:
            raise top.fail(str(exc), "grip_reserve") from None
    limits = limit_spec_from_table(top.table("limits"), systems)

    base = Path(file).resolve().parent
    path_files: list[str] = []
    for pattern in _strings(top, "paths", default=[]):
        full = pattern if os.path.isabs(pattern) else str(base / pattern)
        matches = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
        matches = [m for m in matches if os.path.isfile(m)]
        if not matches:
            raise top.fail(f"paths: {pattern!r} matches no file (relative to {base})", "paths")
        path_files += [os.path.abspath(m) for m in matches if os.path.abspath(m) not in path_files]

    lines: tuple[LineSpec, ...] = ()
    settings: dict[str, Any] = {}
    if "lines" in top:
        lines, settings = _lines(top.table("lines", LINE_KEYS))
    if not path_files and not lines:
        raise top.fail("a sweep needs paths = [...] or a [lines] table", None)
    return SweepSpec(name=name, study=study, file=os.fspath(file), path_files=tuple(path_files),
                     systems=systems, force_limits=force_limits, payloads=payloads,
                     planner=planner, planners=planners, gridpoints=gridpoints, tol_kg=tol_kg,
                     lines=lines, line_settings=settings, grips=grips, frictions=frictions,
                     limits=limits, grip_reserve=reserve)


def _grips(top: Table, force_limits: Sequence[float]) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """`grip` (grip models of the force-limited pair rows, default ["world"]) and `friction`
    (the coefficients of the `cone` rows: required by it, only with it)."""
    grips = tuple(_strings(top, "grip", default=[DEFAULT_GRIP], choices=GRIP_MODELS,
                           what="grip model"))
    if not grips:
        raise top.fail("grip must name at least one grip model", "grip")
    if "grip" in top and not force_limits:
        raise top.fail("grip models bound the force-limited pair rows: add force_limits", "grip")
    frictions = tuple(_numbers(top, "friction", [], positive=True))
    if "cone" in grips and not frictions:
        raise top.fail("grip model 'cone' needs friction = [MU, ...]", "grip")
    if frictions and "cone" not in grips:
        raise top.fail("friction is for the 'cone' grip model: add \"cone\" to grip", "friction")
    return grips, frictions


def _lines(t: Table) -> tuple[tuple[LineSpec, ...], dict[str, Any]]:
    t.require("x", "z", "directions", "length")
    unit = ANGLE_UNITS[t.choice("angle_unit", tuple(ANGLE_UNITS), "rad", what="angle_unit")]
    ranges = {}
    for key in ("x", "z"):
        raw = t.get(key)
        if (not isinstance(raw, list) or len(raw) != 3
                or any(isinstance(v, bool) or not isinstance(v, int | float) for v in raw)
                or isinstance(raw[2], float)):
            raise t.fail(f"{key} must be [min, max, count] (metres, metres, an integer), got {raw!r}",
                         key)
        try:
            ranges[key] = GridRange(float(raw[0]), float(raw[1]), int(raw[2]))
        except LimitError as exc:
            raise t.fail(f"{key}: {exc}", key) from None
    directions = [d * unit for d in _numbers(t, "directions", None)]
    if not directions:
        raise t.fail("directions must list at least one angle", "directions")
    length = t.number("length", positive=True)
    alpha = t.number("alpha", 0.0) * unit
    settings = {"x": [ranges["x"].start, ranges["x"].stop, ranges["x"].count],
                "z": [ranges["z"].start, ranges["z"].stop, ranges["z"].count],
                "directions_rad": directions, "length": length, "alpha_rad": alpha}
    return tuple(line_family(ranges["x"], ranges["z"], directions, length, alpha)), settings


def _strings(t: Table, key: str, default: Any = None, *, choices: Sequence[str] | None = None,
             what: str | None = None) -> list[str]:
    raw = t.get(key, default)
    if raw is None:
        raise t.fail(f"missing required key {key!r}", None)
    if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
        raise t.fail(f"{key} must be a list of strings, got {raw!r}", key)
    for v in raw:
        if choices is not None and v not in choices:
            raise t.fail(f"unknown {what or key} {v!r}; choose one of: {', '.join(choices)}", key)
    if len(set(raw)) != len(raw):
        raise t.fail(f"{key} lists a value twice: {raw!r}", key)
    return list(raw)


def _numbers(t: Table, key: str, default: Any, *, positive: bool = False,
             minimum: float | None = None) -> list[float]:
    raw = t.get(key, default)
    if raw is None:
        raise t.fail(f"missing required key {key!r}", None)
    if not isinstance(raw, list):
        raise t.fail(f"{key} must be a list of numbers, got {raw!r}", key)
    out = []
    for v in raw:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise t.fail(f"{key} must hold finite numbers, got {v!r}", key)
        if (positive and v <= 0) or (minimum is not None and v < minimum):
            bound = "> 0" if positive else f">= {minimum:g}"
            raise t.fail(f"{key} must hold numbers {bound}, got {v!r}", key)
        out.append(float(v))
    if len(set(out)) != len(out):
        raise t.fail(f"{key} lists a value twice: {raw!r}", key)
    return out


# --- one task -----------------------------------------------------------------------------

def _system(name: str) -> Any:
    """The system at payload 0: a value (a task makes its own at another payload, so tasks
    on the threads of one worker share nothing they change); the MJCF is parsed once per
    process."""
    from torus_bench.model.system import build_system

    return build_system(name)


def _load(task: SweepTask) -> BSplinePath:
    """The path as `load_path(task.path_file)` would give it, from the text the task carries."""
    from torus_bench.paths.files import parse_path
    from torus_bench.paths.path import check_path

    path = parse_path(task.path_text, file=task.path_file)
    try:
        check_path(path)
    except PathError as exc:
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=task.path_file) from None
    return path


def empty_row(task: SweepTask) -> dict[str, Any]:
    from torus_bench.provenance import versions

    row: dict[str, Any] = dict.fromkeys(RESULT_COLUMNS)
    row.update(task_id=task.task_id, study=task.study, path_name=task.path_name,
               path_file=task.path_file, system=task.system, force_limit=task.force_limit,
               grip=task.grip, friction=task.friction, grip_reserve=task.grip_reserve,
               limits=None if task.limits is None else json.dumps(task.limits.to_dict(), sort_keys=True),
               payload=task.payload, planner=task.planner, gridpoints=task.gridpoints,
               tol_kg=task.tol_kg, limiting_bounds=[],
               worker=f"{socket.gethostname()}:{os.getpid()}",
               versions=json.dumps(versions(), sort_keys=True))
    if task.line is not None:
        row.update(line_x=task.line.x, line_z=task.line.z, line_direction=task.line.direction,
                   line_length=task.line.length, line_alpha=task.line.alpha)
    return row


def run_task(task: SweepTask) -> dict[str, Any]:
    """The row of one task; never raises for what the task itself gets wrong (error row)."""
    from torus_bench.errors import InfeasibleError

    t0 = time.perf_counter()
    row = empty_row(task)
    try:
        path = _load(task)
        system = _system(task.system)
        if task.study == "max_payload":
            _max_payload_row(row, system, path, task)
        else:
            _plan_row(row, system, path, task)
        row["status"] = "ok"
    except InfeasibleError as exc:  # an answer: the system cannot do it
        row.update(status="ok", feasible=False, limiting_s=exc.s_star,
                   limiting_bounds=list(exc.bounds), message=str(exc))
        if task.study == "max_payload":
            row["max_payload"] = None
    except Exception as exc:  # noqa: BLE001 - a row says what went wrong; the sweep goes on
        row.update(status="error", error=str(exc) or repr(exc), error_type=type(exc).__name__)
    row["elapsed"] = time.perf_counter() - t0
    return row


def _max_payload_row(row: dict[str, Any], system: Any, path: BSplinePath, task: SweepTask) -> None:
    from torus_bench.studies.payload import max_payload

    res = max_payload(system, path, task.bounds(system), planner=task.planner,
                      gridpoints=task.gridpoints, tol_kg=task.tol_kg)
    row.update(feasible=True, max_payload=res.max_payload, duration=res.duration_at_max,
               limiting_s=res.limiting_s, limiting_bounds=list(res.limiting_bounds),
               static_capacity=_finite(res.static_capacity_kg))


def _plan_row(row: dict[str, Any], system: Any, path: BSplinePath, task: SweepTask) -> None:
    from torus_bench.planning.solve import plan

    traj = plan(system.with_payload(float(task.payload)), path, task.bounds(system),
                planner=task.planner, gridpoints=task.gridpoints)
    row.update(feasible=True, duration=traj.duration)


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


# --- on Dask ------------------------------------------------------------------------------

@dataclass
class SweepRun:
    """What `run_sweep` did: counts and wall time [s]."""

    tasks: int
    skipped: int
    done: int = 0
    failed: int = 0
    elapsed: float = 0.0
    workers: int = 0
    scheduler: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None, *,
                dashboard: bool = False, timeout: float = 60.0) -> Iterator[Any]:
    """A distributed.Client: on the cluster at `scheduler` (tcp://HOST:PORT), or on a new
    in-process LocalCluster on 127.0.0.1 with `workers` processes (default: one per core),
    one thread each (the planners are CPU-bound Python). Everything started is shut down."""
    from distributed import Client, LocalCluster

    from torus_bench.errors import LimitError

    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise LimitError(f"workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None:
        if workers is not None:
            raise LimitError("--workers is for the embedded cluster; an existing cluster "
                             "(--scheduler) has the workers it has")
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise LimitError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = int(workers) if workers is not None else (os.cpu_count() or 1)
    # the scheduler's HTTP server (the dashboard when asked for) on a free loopback port: the
    # default 8787 may be another cluster's
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0" if dashboard else None,
                           scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    try:
        client = Client(cluster, timeout=timeout)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def run_sweep(tasks: Sequence[SweepTask], client: Any, *,
              on_row: Callable[[dict[str, Any]], None], done: set[str] | frozenset[str] = frozenset(),
              progress: Progress | None = None) -> SweepRun:
    """Run the tasks whose id is not in `done` on `client`; `on_row(row)` as each finishes."""
    from distributed import as_completed

    t0 = time.perf_counter()
    todo = [t for t in tasks if t.task_id not in done]
    ids = [t.task_id for t in todo]
    if len(set(ids)) != len(ids):
        raise ValueError("two tasks with the same settings (task id): the spec names a path twice")
    info = client.scheduler_info()
    run = SweepRun(tasks=len(tasks), skipped=len(tasks) - len(todo), workers=len(info["workers"]),
                   scheduler=str(info.get("address", "")))
    tell(progress, 0, len(todo), f"{len(todo)} tasks ({run.skipped} done before) on "
                                 f"{run.workers} workers")
    futures = client.map(run_task, todo, key=[f"sweep-task-{i}" for i in ids], pure=False)
    try:
        for fut in as_completed(futures):
            row = fut.result()
            on_row(row)
            run.done += 1
            run.failed += row["status"] == "error"
            tell(progress, run.done, len(todo), _describe(row))
            fut.release()
    finally:
        client.cancel(futures)
    run.elapsed = time.perf_counter() - t0
    return run


def run_local(tasks: Sequence[SweepTask], *, on_row: Callable[[dict[str, Any]], None]) -> None:
    """The same tasks in a plain loop in this process (the benchmark's reference)."""
    for task in tasks:
        on_row(run_task(task))


def _describe(row: dict[str, Any]) -> str:
    who = row["system"] + (f" F<={row['force_limit']:g}" if row["force_limit"] is not None else "")
    if row.get("grip") not in (None, DEFAULT_GRIP):
        who += f" {row['grip']}" + (f" mu={row['friction']:g}" if row.get("friction") is not None else "")
        who += f" reserve={row['grip_reserve']:g}" if row.get("grip_reserve") else ""
    if row["status"] == "error":
        what = f"error: {row['error_type']}"
    elif row["study"] == "max_payload":
        what = f"{row['max_payload']:.2f} kg" if row["feasible"] else "cannot carry 0 kg"
    else:
        what = f"{row['duration']:.3f} s" if row["feasible"] else "infeasible"
    return f"{row['path_name']} {who}: {what}"

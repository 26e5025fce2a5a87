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
import itertools
import json
import logging
import math
import os
import signal
import socket
import threading
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from multiprocessing import resource_tracker
from pathlib import Path
from typing import Any

import psutil  # a dependency of distributed

from torus_bench.errors import (
    DataFileError,
    InfeasibleError,
    LimitError,
    PathCheckError,
    PathError,
    SweepSpecError,
)
from torus_bench.model.grip import DEFAULT_GRIP, GRIP_MODELS
from torus_bench.model.grip_keys import read_grip_keys
from torus_bench.model.limits import LimitSpec, limit_spec_from_table
from torus_bench.model.system import build_system
from torus_bench.paths.files import parse_path
from torus_bench.paths.lines import GridRange, LineSpec, line_family
from torus_bench.paths.path import BSplinePath, check_path
from torus_bench.paths.spatial_files import parse_spatial_path
from torus_bench.planning import planner_names
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.planning.prechecks import grid_size_error
from torus_bench.progress import Progress, duration_text, tell
from torus_bench.provenance import versions
from torus_bench.studies.payload import max_payload
from torus_bench.studies.sweep_spatial import (
    check_spatial_keys,
    file_kind,
    pair_sources,
    random_paths,
    read_random,
    read_systems,
    spatial_row,
    system_sha256,
)
from torus_bench.tomlfile import Table, read_table

STUDIES = ("max_payload", "plan", "compare")
DEFAULT_PLANNER = "ra"
DEFAULT_GRIDPOINTS = 300
DEFAULT_TOL_KG = 0.01
DEFAULT_COMPARE_PLANNERS = ("ra", "toppra")
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

# Caps on what a spec or an option can ask for, measured on the 2-core dev machine (load 2-7):
# a max_payload task of 0.15 m moves at N = 60, tol 0.05 kg took 0.19-0.85 s (median 0.4 s,
# 36 rows, kernels compiled), finer grids and plans of long paths longer. MAX_TASKS at
# TASK_S each is about 14 core-hours, 400 times the README's lines sweep (240 tasks); the
# main process keeps every row (a few kB) and writes a row file per task.
TASK_S = 0.5
MAX_TASKS = 100_000
# A worker process held 340-490 MB (RSS after its tasks, the pair and one arm built): 256 of
# them need about 125 GB, more than any one machine here; a bigger cluster is --scheduler's.
WORKER_MEMORY_MB = 500
MAX_WORKERS = 256


def task_count_error(tasks: int) -> str | None:
    """Why a sweep of `tasks` tasks is too large to run (None: it is not)."""
    if tasks <= MAX_TASKS:
        return None
    return (f"{tasks} tasks is more than the {MAX_TASKS} a sweep may have (about {TASK_S:g} s "
            f"each on one core at N = 60, more on finer grids: {tasks} would take about "
            f"{duration_text(tasks * TASK_S)} on one core, {MAX_TASKS} about "
            f"{duration_text(MAX_TASKS * TASK_S)})")

TOP_KEYS = ("name", "study", "paths", "systems", "force_limits", "payloads", "planner", "planners",
            "gridpoints", "tol_kg", "lines", "grip", "friction", "grip_reserve", "limits",
            "random")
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
    system_sha256: str | None = None  # URDF systems: their system file's hash (None: planar)

    @property
    def spatial(self) -> bool:
        """A URDF system's task (studies.sweep_spatial)."""
        return self.system_sha256 is not None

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
            out["limits"] = self.limits.as_dict()
        if self.system_sha256 is not None:
            out["system_sha256"] = self.system_sha256
        return out

    def bounds(self, system: Any) -> Any:
        """The row's bounds for `system` (planning.bounds.Bounds): force limit, grip, limits."""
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
    kind: str = "planar"  # or "spatial": URDF systems (studies.sweep_spatial)
    path_kinds: dict[str, str] = field(default_factory=dict)  # spatial: file -> joint / se3
    random_count: int = 0  # spatial: seeded random paths per system ([random])
    random_seed: int = 0

    def generated_spatial_paths(self) -> list[tuple[str, Any]]:
        """(system, path) of the `[random]` paths: `random_count` per system, seeds from
        `random_seed` (PathError when a seed draws no usable path)."""
        return [(system, path) for system in self.systems
                for path in random_paths(system, self.random_count, self.random_seed)]

    def _spatial_sources(self, random_files: Sequence[tuple[str, str]] = ()
                         ) -> list[tuple[str, str]]:
        """(file, system) of every spatial row's path: the spec's files with the systems of
        their kind, each random file with the system it was drawn for."""
        sources: list[tuple[str, str | None]] = [(f, None) for f in self.path_files]
        sources += [(os.path.abspath(f), system) for f, system in random_files]
        return pair_sources(sources, self.systems, self.path_kinds)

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

    @property
    def task_count(self) -> int:
        """len(self.tasks(...)), without reading a file."""
        if self.kind == "spatial":
            return ((len(self._spatial_sources()) + self.random_count * len(self.systems))
                    * (len(self.payloads) if self.study != "max_payload" else 1))
        return ((len(self.path_files) + len(self.lines)) * len(self.combos())
                * (len(self.payloads) if self.study != "max_payload" else 1)
                * (len(self.planners) if self.study == "compare" else 1))

    def tasks(self, generated_files: Sequence[str | os.PathLike[str]] = (),
              random_files: Sequence[tuple[str, str]] = ()) -> list[SweepTask]:
        """One task per row: every path x (system, bound) x payload (plan, compare) x planner
        (compare). `generated_files`: where the `[lines]` paths were written, in their order;
        `random_files`: (file, system) of the `[random]` paths (spatial sweeps)."""
        if self.kind == "spatial":
            return self._spatial_tasks(random_files)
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

    def _spatial_tasks(self, random_files: Sequence[tuple[str, str]]) -> list[SweepTask]:
        if len(random_files) != self.random_count * len(self.systems):
            raise ValueError(f"{self.random_count * len(self.systems)} random paths but "
                             f"{len(random_files)} files")
        payloads: tuple[float | None, ...] = self.payloads if self.study != "max_payload" else (None,)
        hashes = {system: system_sha256(system) for system in self.systems}
        out = []
        for file, system in self._spatial_sources(random_files):
            text = _read(file, self.file)
            name = _path_name(text, file)
            out += [SweepTask(self.study, name, file, text, system, None, payload, self.planner,
                              self.gridpoints, self.tol_kg, system_sha256=hashes[system])
                    for payload in payloads]
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "study": self.study, "file": self.file,
                "path_files": list(self.path_files), "systems": list(self.systems),
                "force_limits": list(self.force_limits), "payloads": list(self.payloads),
                "planner": self.planner, "planners": list(self.planners),
                "gridpoints": self.gridpoints, "tol_kg": self.tol_kg, "lines": self.line_settings,
                "generated_paths": len(self.lines), "grip": list(self.grips),
                "friction": list(self.frictions), "grip_reserve": self.grip_reserve,
                "limits": None if self.limits is None else self.limits.as_dict(),
                "kind": self.kind, "random": {"count": self.random_count, "seed": self.random_seed}}


def _read(file: str, spec_file: str) -> str:
    try:
        return Path(file).read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepSpecError(f"cannot read path file {file}: {exc.strerror or exc}",
                             file=spec_file) from None


def _path_name(text: str, file: str) -> str:
    try:
        if tomllib.loads(text).get("kind", "planar") != "planar":
            return parse_spatial_path(text, file=file).name
        return parse_path(text, file=file).name
    except (PathError, DataFileError, tomllib.TOMLDecodeError):
        return Path(file).stem  # the task will report what is wrong with it


# --- the spec -----------------------------------------------------------------------------

def load_spec(file: str | os.PathLike[str]) -> SweepSpec:
    """Read and check a sweep spec; paths and globs are relative to the spec's folder."""
    top = read_table(Path(file), SweepSpecError)
    top.only(TOP_KEYS)
    name = top.string("name", nonempty=True)
    study = top.choice("study", STUDIES, what="study")
    base = Path(file).resolve().parent
    systems, kind = read_systems(top, base)
    if kind == "spatial":
        check_spatial_keys(top, study)
    elif "random" in top:
        raise top.fail("[random] draws paths for URDF systems; the planar systems have [lines]",
                       "random")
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
    if (why := grid_size_error(gridpoints)) is not None:
        raise top.fail(f"gridpoints: {why}", "gridpoints")
    tol_kg = top.number("tol_kg", DEFAULT_TOL_KG, positive=True)
    grips, frictions = _grips(top, force_limits)
    if "grip_reserve" in top and "cone" not in grips:
        raise top.fail("grip_reserve is for the 'cone' grip model: add \"cone\" to grip",
                       "grip_reserve")
    # the cone rows' reserve, read as a suite case's or a profile's (model.grip_keys); `grip`
    # and `friction` are lists here (a grid of rows): _grips
    reserve = read_grip_keys(top, ("grip_reserve",), reserve_for="cone").grip_reserve
    limits = limit_spec_from_table(top.table("limits"), systems) if kind == "planar" else None

    path_files: list[str] = []
    for pattern in _strings(top, "paths", default=[]):
        full = pattern if os.path.isabs(pattern) else str(base / pattern)
        matches = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
        # a glob beside the spec (paths = ["*.toml"]) matches the spec too: it is no path file
        matches = [m for m in matches if os.path.isfile(m)
                   and not (glob.has_magic(full) and os.path.samefile(m, file))]
        if not matches:
            raise top.fail(f"paths: {pattern!r} matches no file (relative to {base})", "paths")
        path_files += [os.path.abspath(m) for m in matches if os.path.abspath(m) not in path_files]

    lines: tuple[LineSpec, ...] = ()
    settings: dict[str, Any] = {}
    if "lines" in top:
        lines, settings = _lines(top.table("lines", LINE_KEYS))
    count, seed = read_random(top)
    kinds = {f: file_kind(top, f) for f in path_files} if kind == "spatial" else {}
    if not path_files and not lines and not count:
        raise top.fail("a sweep needs paths = [...] or a [lines] table" if kind == "planar"
                       else "a sweep needs paths = [...] or a [random] table", None)
    spec = SweepSpec(name=name, study=study, file=os.fspath(file), path_files=tuple(path_files),
                     systems=systems, force_limits=force_limits, payloads=payloads,
                     planner=planner, planners=planners, gridpoints=gridpoints, tol_kg=tol_kg,
                     lines=lines, line_settings=settings, grips=grips, frictions=frictions,
                     limits=limits, grip_reserve=reserve, kind=kind, path_kinds=kinds,
                     random_count=count, random_seed=seed)
    if kind == "spatial" and path_files and not spec._spatial_sources():
        raise top.fail("paths: no system in systems plans these paths (joint paths need a "
                       "one-arm system, se3 paths two or more arms)", "paths")
    if (why := task_count_error(spec.task_count)) is not None:
        raise top.fail(why, None)
    return spec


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
    # each line is at least one task: refuse a family too large before building it
    lines = ranges["x"].count * ranges["z"].count * len(directions)
    if (why := task_count_error(lines)) is not None:
        raise t.fail(f"[lines] x, z, directions: {lines} lines: {why}", "x")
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
        raise t.missing(key)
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
        raise t.missing(key)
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
    return build_system(name)


def _load(task: SweepTask) -> BSplinePath:
    """The path as `load_path(task.path_file)` would give it, from the text the task carries."""
    path = parse_path(task.path_text, file=task.path_file)
    try:
        check_path(path)
    except PathError as exc:
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=task.path_file) from None
    return path


def empty_row(task: SweepTask) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(RESULT_COLUMNS)
    row.update(task_id=task.task_id, study=task.study, path_name=task.path_name,
               path_file=task.path_file, system=task.system, force_limit=task.force_limit,
               grip=task.grip, friction=task.friction, grip_reserve=task.grip_reserve,
               limits=None if task.limits is None else json.dumps(task.limits.as_dict(), sort_keys=True),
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
    t0 = time.perf_counter()
    row = empty_row(task)
    try:
        if task.spatial:  # a URDF system: studies.sweep_spatial
            spatial_row(row, task)
        elif task.study == "max_payload":
            _max_payload_row(row, _system(task.system), _load(task), task)
        else:
            _plan_row(row, _system(task.system), _load(task), task)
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
    res = max_payload(system, path, task.bounds(system), planner=task.planner,
                      gridpoints=task.gridpoints, tol_kg=task.tol_kg)
    row.update(feasible=True, max_payload=res.max_payload, duration=res.duration_at_max,
               limiting_s=res.limiting_s, limiting_bounds=list(res.limiting_bounds),
               static_capacity=_finite(res.static_capacity_kg))


def _plan_row(row: dict[str, Any], system: Any, path: BSplinePath, task: SweepTask) -> None:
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


# Closing the embedded cluster: a graceful close normally takes ~1 s; a busy or confused nanny
# (distributed once hung > 10 min after a KeyboardInterrupt) is cut off after this, and worker
# processes still alive then are killed (after KILL_WAIT_S for SIGTERM, then SIGKILL).
CLOSE_TIMEOUT_S = 10.0
KILL_WAIT_S = 3.0
QUIET_KILL_S = 1.0  # after an interrupt: a graceful close of idle workers takes ~0.3 s
# tasks handed to the cluster at a time: enough that no worker waits for the next one
IN_FLIGHT_PER_WORKER, MIN_IN_FLIGHT = 4, 16


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[list[int]]:
    """Inside: SIGINT is blocked in this thread and a SIGINT that arrives is recorded (the
    yielded list gets its number), not raised; the caller raises KeyboardInterrupt afterwards.

    Why: threads and processes started inside inherit the blocked mask, so the embedded
    cluster's event loop and every worker process it spawns (restarts too) never see SIGINT. A
    terminal's Ctrl-C goes to the whole process group; the workers used to raise
    KeyboardInterrupt each (tracebacks on stderr, a nanny that hung) while this process alone
    can shut them down in order. Recording instead of raising keeps a Ctrl-C during start-up
    from leaving a half-built cluster nobody closes."""

    # multiprocessing starts its resource tracker with the first process and then UNBLOCKs
    # SIGINT in the thread that spawned it (not restoring the mask): start it now, unmasked
    resource_tracker.ensure_running()
    pending: list[int] = []
    main = threading.current_thread() is threading.main_thread()
    old = signal.getsignal(signal.SIGINT) if main else None
    if main:
        signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield pending
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a blocked SIGINT is handled now
        if main:  # None: a handler installed from C, which Python cannot put back
            signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)


def _worker_processes(cluster: Any) -> list[Any]:
    """The cluster's worker processes and their children (psutil.Process), as far as known."""
    out = []
    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(getattr(getattr(nanny, "process", None), "process", None), "pid", None)
        if pid is None:
            continue
        try:
            proc = psutil.Process(pid)
            out += [proc, *proc.children(recursive=True)]
        except psutil.Error:
            continue  # gone already
    return out


def _close_cluster(client: Any, cluster: Any, *, quiet: bool) -> None:
    """Close the client and the embedded cluster within CLOSE_TIMEOUT_S, then kill any worker
    process left. quiet (after an interrupt or an error): distributed's loggers are silenced
    during the shutdown (its warnings about cancelled tasks and closing comms are noise then),
    a further SIGINT does not cut the shutdown short, and workers still alive after
    QUIET_KILL_S are killed (their tasks are worthless now: rows are written by this process;
    a worker busy in a task otherwise holds the close up until the nanny kills it, ~4 s)."""
    with contextlib.ExitStack() as stack:
        if quiet:
            stack.enter_context(_sigint_deferred())
            dist = logging.getLogger("distributed")
            stack.callback(dist.setLevel, dist.level)
            dist.setLevel(logging.CRITICAL + 1)
        procs = _worker_processes(cluster)
        if quiet:
            killer = threading.Timer(QUIET_KILL_S, _kill, (procs,))
            killer.daemon = True
            killer.start()
            stack.callback(killer.cancel)
        try:
            for part in (client, cluster):
                if part is None:
                    continue
                try:
                    part.close(timeout=CLOSE_TIMEOUT_S)
                except Exception:  # noqa: BLE001 - a close that fails or times out: kill below
                    if not quiet:
                        raise
        finally:
            _kill(procs + _worker_processes(cluster))  # and a worker restarted meanwhile


def _kill(procs: list[Any]) -> None:
    """SIGTERM the processes still alive, SIGKILL those alive KILL_WAIT_S later."""
    alive = []
    for p in procs:
        with contextlib.suppress(psutil.Error):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
    for sig in ("terminate", "kill"):
        for p in alive:
            with contextlib.suppress(psutil.Error):
                getattr(p, sig)()
        _, alive = psutil.wait_procs(alive, timeout=KILL_WAIT_S)
        if not alive:
            return


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None, *,
                dashboard: bool = False, timeout: float = 60.0) -> Iterator[Any]:
    """A distributed.Client: on the cluster at `scheduler` (tcp://HOST:PORT), or on a new
    in-process LocalCluster on 127.0.0.1 with `workers` processes (default: one per core),
    one thread each (the planners are CPU-bound Python). Everything started is shut down,
    also on KeyboardInterrupt: quietly, within about CLOSE_TIMEOUT_S + 2 KILL_WAIT_S, and no
    worker process is left (the workers ignore SIGINT: see _sigint_deferred)."""
    from distributed import Client, LocalCluster


    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise LimitError(f"workers must be an integer >= 1, got {workers!r}")
    if workers is not None and workers > MAX_WORKERS:
        raise LimitError(f"workers must be at most {MAX_WORKERS} (each worker process holds "
                         f"about {WORKER_MEMORY_MB} MB: {workers} would need about "
                         f"{workers * WORKER_MEMORY_MB / 1000:.1f} GB), got {workers}")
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
    with _sigint_deferred() as interrupted:
        # the scheduler's HTTP server (the dashboard when asked for) on a free loopback port:
        # the default 8787 may be another cluster's. silence_logs: the workers' WARNING lines
        # (a cancelled task, a closing comm) are not our progress; errors still show
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0" if dashboard else None,
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR)
        try:
            client = Client(cluster, timeout=timeout)
        except BaseException:  # e.g. the scheduler did not answer in time
            _close_cluster(None, cluster, quiet=True)
            raise
    ok = False
    try:
        if interrupted:  # Ctrl-C during the start: now that there is a cluster to close
            raise KeyboardInterrupt
        yield client
        ok = True
    finally:
        _close_cluster(client, cluster, quiet=not ok)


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
    # a bounded window of tasks on the cluster, not all at once: cancelling 78 000 futures
    # after a Ctrl-C kept the client's event loop busy for minutes (and the process alive)
    window = max(IN_FLIGHT_PER_WORKER * run.workers, MIN_IN_FLIGHT)
    queue = iter(todo)
    in_flight: set[Any] = set()
    finished = as_completed()

    def submit(n: int) -> None:
        for task in itertools.islice(queue, n):
            fut = client.submit(run_task, task, key=f"sweep-task-{task.task_id}", pure=False)
            in_flight.add(fut)
            finished.add(fut)

    try:
        submit(window)
        for fut in finished:
            row = fut.result()
            in_flight.discard(fut)
            on_row(row)
            run.done += 1
            run.failed += row["status"] == "error"
            tell(progress, run.done, len(todo), _describe(row))
            fut.release()
            submit(1)
    finally:
        if in_flight:
            client.cancel(list(in_flight))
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

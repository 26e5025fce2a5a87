"""The URDF systems' part of a sweep (studies.sweep): which spec keys they take, the seeded
random paths a spec asks for, and one task's row.

A spatial sweep names URDF systems (`panda`, `panda-pair`, or a system file's path, relative to
the spec) and spatial path files (`kind = "joint"` for a one-arm system, `kind = "se3"` for two
or more arms: each file is paired with the systems of its kind) and/or `[random]` paths
(`count` seeded paths per system from paths.spatial_random, seeds `seed`, `seed` + 1, ...).
Studies `plan` (plan_spatial at each payload) and `max_payload` (max_spatial_payload); the
system's own limits (spatial_bounds). The task carries the system's name or file and the path's
text, never a model: the worker builds its SpatialSystem (the URDF parsed once per process).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from torus_bench.errors import PathCheckError, PathError, PathFileError, SystemFileError, UnknownChoiceError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system import SYSTEMS
from torus_bench.model.system_file import load_system_file, system_beside, system_file_path
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.spatial_files import parse_spatial_path, path_kind
from torus_bench.paths.spatial_random import random_joint_path, random_object_path
from torus_bench.paths.system_joints import check_spatial_path
from torus_bench.planning.spatial import plan_spatial
from torus_bench.studies.spatial import max_spatial_payload, spatial_names
from torus_bench.tomlfile import Table

SPATIAL_STUDIES = ("plan", "max_payload")
# the planar rows' keys: a spatial spec that names one is told so in one line
PLANAR_KEYS = ("force_limits", "grip", "friction", "grip_reserve", "limits", "lines")
RANDOM_KEYS = ("count", "seed")
MAX_RANDOM_PATHS = 1000  # per system: each is drawn with IK checks in the main process (~1 s)


def read_systems(top: Table, base: Path) -> tuple[tuple[str, ...], str]:
    """The spec's `systems` and their kind ("planar" or "spatial"): a system file's path is
    made absolute (relative to `base`, the spec's folder) and read. One line (top.fail) for an
    unknown name, a bad system file, or planar and spatial systems mixed."""
    raw = top.get("systems")
    if raw is None:
        raise top.missing("systems")
    if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
        raise top.fail(f"systems must be a list of strings, got {raw!r}", "systems")
    out: list[str] = []
    kinds = set()
    for name in raw:
        if name in SYSTEMS:
            kinds.add("planar")
            out.append(name)
            continue
        if not name.endswith(".toml") and name not in spatial_names():
            raise top.fail(str(UnknownChoiceError("system", name, SYSTEMS + spatial_names())),
                           "systems")
        full = system_beside(name, base)
        try:
            load_system_file(full)
        except (SystemFileError, UnknownChoiceError, OSError) as exc:
            raise top.fail(f"system {name!r}: {exc}", "systems") from None
        kinds.add("spatial")
        out.append(os.path.abspath(full) if full.endswith(".toml") else full)
    if len(set(out)) != len(out):
        raise top.fail(f"systems lists a system twice: {raw!r}", "systems")
    if not out:
        raise top.fail("systems must name at least one system", "systems")
    if len(kinds) > 1:
        raise top.fail("systems mixes the planar systems (" + ", ".join(SYSTEMS) + ") with URDF "
                       "systems: their paths and bounds differ; write one spec for each", "systems")
    return tuple(out), kinds.pop()


def check_spatial_keys(top: Table, study: str) -> None:
    """One line for what a spatial sweep does not take: study compare, the planar rows' keys."""
    if study not in SPATIAL_STUDIES:
        raise top.fail(f"study {study} runs on the planar systems; URDF systems take "
                       f"{' or '.join(SPATIAL_STUDIES)}", "study")
    for key in PLANAR_KEYS:
        if key in top:
            raise top.fail(f"{key} is for the planar systems ({', '.join(SYSTEMS)}); the URDF "
                           "systems are planned under their own limits", key)


def read_random(top: Table) -> tuple[int, int]:
    """`[random]`: (count per system, first seed); (0, 0) without the table."""
    if "random" not in top:
        return 0, 0
    t = top.table("random", RANDOM_KEYS)
    count = t.integer("count", minimum=1, maximum=MAX_RANDOM_PATHS)
    return count, t.integer("seed", 0, minimum=0)


def arm_count(system: str) -> int:
    """How many arms a URDF system has (from its file; no model is built)."""
    return len(load_system_file(system).arms)


def paths_for(system: str, kind: str) -> bool:
    """Whether `system` plans paths of `kind`: joint paths for one arm, se3 for two or more."""
    return (kind == "joint") == (arm_count(system) == 1)


def file_kind(top: Table, file: str) -> str:
    """The kind of a spatial sweep's path file; one line for a planar or unreadable one."""
    try:
        kind = path_kind(file)
    except PathFileError as exc:
        raise top.fail(f"paths: {exc}", "paths") from None
    if kind == "planar":
        raise top.fail(f"paths: {file} is a planar path file; URDF systems follow joint paths "
                       "(kind = \"joint\") or object paths (kind = \"se3\")", "paths")
    return kind


def random_paths(system: str, count: int, seed: int) -> list[JointPath | ObjectPath]:
    """`count` seeded random paths for `system`: joint paths for one arm, object paths (kept
    when every arm's IK passes with a margin) for more. Raises PathError when a seed draws none."""
    sysm = build_spatial_system(system)
    make = random_joint_path if len(sysm.arms) == 1 else random_object_path
    return [make(seed + i, sysm) for i in range(count)]


def system_sha256(system: str) -> str:
    """The hash of a URDF system's file (a changed file is a new task)."""
    return hashlib.sha256(system_file_path(system).read_bytes()).hexdigest()


def spatial_row(row: dict[str, Any], task: Any) -> None:
    """Fill `row` for a spatial task (studies.sweep.SweepTask): the path parsed from its text
    and checked for the system (PathCheckError: file, arm, s), then planned or searched.
    InfeasibleError propagates (the caller's row says where and why)."""
    system = build_spatial_system(task.system)
    path = parse_spatial_path(task.path_text, file=task.path_file, system=system)
    try:
        check_spatial_path(path, system)
    except PathError as exc:
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=task.path_file) from None
    if task.study == "max_payload":
        res = max_spatial_payload(system, path, planner=task.planner,
                                  gridpoints=task.gridpoints, tol_kg=task.tol_kg)
        row.update(feasible=True, max_payload=res.max_payload, duration=res.duration_at_max,
                   limiting_s=res.limiting_s, limiting_bounds=list(res.limiting_bounds))
    else:
        plan = plan_spatial(system.with_payload(float(task.payload)), path, planner=task.planner,
                            gridpoints=task.gridpoints)
        row.update(feasible=True, duration=plan.duration)


def pair_sources(sources: Sequence[tuple[str, str | None]], systems: Sequence[str],
                 kinds: dict[str, str]) -> list[tuple[str, str]]:
    """(file, system) for every spec path file with every system of its kind, and every random
    path file with the system it was drawn for (`sources`: (file, that system or None))."""
    out = []
    for file, drawn_for in sources:
        for system in systems:
            if drawn_for == system or (drawn_for is None and paths_for(system, kinds[file])):
                out.append((file, system))
    return out

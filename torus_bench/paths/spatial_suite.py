"""Suites of URDF systems (`kind = "spatial"`, e.g. validation/suites/spatial.toml): path files
of the spatial kinds (joint, se3) with the system and payload to run each on.

Schema:
    name, description, kind = "spatial"
    [[case]] path (a joint or se3 path file, relative to the suite), optional name (default:
             the file's stem), system (default: the path file's `system`), payload_kg [kg],
             optional max_payload_kg (what the suite's author measured, for the record)

The planar suites (paths/suite.py) have no `kind`; `is_spatial_suite` tells them apart.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from torus_bench.errors import SuiteFileError, TorusBenchError
from torus_bench.model.system_file import system_beside
from torus_bench.paths.spatial_files import AnyPath, file_system, load_spatial_path, path_kind
from torus_bench.paths.suite import case_path_file, named_case, read_cases, suite_file
from torus_bench.tomlfile import Table, read_table

SPATIAL_KIND = "spatial"
SUITE_KEYS = ("name", "description", "kind", "case")
CASE_KEYS = ("path", "name", "system", "payload_kg", "max_payload_kg")


@dataclass(frozen=True)
class SpatialCase:
    """One path of a spatial suite: the system to run it on and its payload [kg]."""

    name: str
    path_file: Path
    system: str
    payload_kg: float
    max_payload_kg: float | None = None

    def load_path(self, system: object = None) -> AnyPath:
        """The path, checked against `system` (default: the case's, at its default payload)."""
        return load_spatial_path(self.path_file, system)


@dataclass(frozen=True)
class SpatialSuite:
    name: str
    description: str
    file: Path
    cases: tuple[SpatialCase, ...]

    def case(self, name: str) -> SpatialCase:
        """The case named `name`; UnknownChoiceError naming the cases."""
        return named_case(self.cases, name)


def is_spatial_suite(name_or_file: str | os.PathLike[str]) -> bool:
    """Whether a suite (a name in validation/suites or a file) is of the spatial kind; False
    when it cannot be read (the planar reader then says why)."""
    try:
        file = suite_file(name_or_file)
        return bool(read_table(file, SuiteFileError).get("kind") == SPATIAL_KIND)
    except TorusBenchError:  # the planar loader then reports the bad name or file in one line
        return False


def load_spatial_suite(name_or_file: str | os.PathLike[str]) -> SpatialSuite:
    """Read a spatial suite.

    Args:
        name_or_file: a name in validation/suites ('spatial') or a .toml file.

    Returns:
        The SpatialSuite.

    Raises:
        UnknownChoiceError (no such name), SuiteFileError (file:line [key]).
    """
    file = suite_file(name_or_file)
    top = read_table(file, SuiteFileError)
    top.only(SUITE_KEYS)
    if top.get("kind") != SPATIAL_KIND:
        raise top.fail(f"a spatial suite has kind = {SPATIAL_KIND!r}", "kind")
    cases = read_cases(top, lambda c: _case(c, file.parent))
    return SpatialSuite(name=top.string("name", file.stem),
                        description=top.string("description", "").strip(), file=file, cases=cases)


def _case(raw: Table, folder: Path) -> SpatialCase:
    raw.only(CASE_KEYS)
    path_file = case_path_file(raw, folder)
    if path_kind(path_file) == "planar":
        raise raw.fail("a spatial suite runs joint and se3 path files, not planar ones", "path")
    system = (system_beside(raw.string("system", nonempty=True), folder) if "system" in raw
              else file_system(path_file))
    if system is None:
        raise raw.fail("no system: give `system` here or in the path file", "system")
    raw.require("payload_kg")
    return SpatialCase(
        name=raw.string("name", path_file.stem, nonempty=True), path_file=path_file,
        system=system, payload_kg=raw.number("payload_kg", minimum=0.0),
        max_payload_kg=raw.number("max_payload_kg", minimum=0.0) if "max_payload_kg" in raw
        else None)

"""Generated suites (issue 23): N seeded random paths from a spec in validation/suites/, for
`torus-bench compare --suite random-panda` and benchmarks/bench_panda.py.

Schema (a suite file with a `generator` key; unknown keys are one line with file:line [key]):
    name, description
    generator = "joint" | "object" | "planar"
        joint:  one arm of a URDF system on COPP's protocol (paths/spatial_random.random_joint_path:
                cubic splines through random waypoints inside 80% of every joint's range)
        object: the box of a two-arm URDF system on a random reachable walk
                (paths/spatial_random.random_object_path)
        planar: the paper's planar systems on random curved bar paths (paths/random.random_path)
    system      a URDF system name or file, relative to the suite (joint, object), or a planar
                system (planar)
    paths       how many (seeds seed, seed + 1, ...); seed (default 0)
    gridpoints  the planning grid (default 1000)
    payload_kg  planar only (the system's payload; URDF systems: the system file's)
    planners    optional: the default planners of the suite
Same spec, same paths.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from torus_bench import resources
from torus_bench.errors import SuiteFileError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system_file import system_beside
from torus_bench.paths.random import random_path
from torus_bench.paths.spatial_random import random_joint_path, random_object_path
from torus_bench.paths.suite import suite_file
from torus_bench.tomlfile import read_table

GENERATORS = ("joint", "object", "planar")
KEYS = ("name", "description", "generator", "system", "paths", "seed", "gridpoints", "payload_kg",
        "planners")
MAX_PATHS = 10_000  # a spec's `paths`; --paths may only shrink it
DEFAULT_GRIDPOINTS = 1000


@dataclass(frozen=True)
class RandomSuite:
    """A generated suite: `paths` seeded random paths of `generator` for `system` (a value:
    picklable, it travels to Dask workers, which generate their own paths from it)."""

    name: str
    description: str
    file: str
    generator: str
    system: str
    paths: int
    seed: int = 0
    gridpoints: int = DEFAULT_GRIDPOINTS
    payload_kg: float | None = None
    planners: tuple[str, ...] = ()

    @property
    def spatial(self) -> bool:
        """True for URDF systems (planning/spatial.py), False for the planar systems."""
        return self.generator != "planar"

    def seeds(self) -> tuple[int, ...]:
        return tuple(range(self.seed, self.seed + self.paths))

    def path(self, seed: int, system: Any = None) -> Any:
        """The path of `seed` (a JointPath, ObjectPath or BSplinePath); `system` the built
        system (None: built here). Raises PathError (no path inside the ranges)."""
        if self.generator == "planar":
            return random_path(seed)
        system = system if system is not None else build_spatial_system(self.system)
        if self.generator == "joint":
            return random_joint_path(seed, system)
        return random_object_path(seed, system)


def is_generated_suite(name_or_file: str | os.PathLike[str]) -> bool:
    """True when `name_or_file` names a suite file with a `generator` key (a generated suite);
    False for a path suite (paths/suite.py) and for names that are no file (load_suite says
    which exist)."""
    text = os.fspath(name_or_file)
    file = Path(text) if text.endswith(".toml") or "/" in text or os.sep in text else (
        resources.suites_dir() / f"{text}.toml")
    if not file.is_file():
        return False
    try:
        return "generator" in read_table(file, SuiteFileError)
    except SuiteFileError:
        return False  # load_suite reports the malformed file


def load_random_suite(name_or_file: str | os.PathLike[str]) -> RandomSuite:
    """Read a generated suite's spec.

    Args:
        name_or_file: a name in validation/suites ('random-panda') or a .toml file.

    Returns:
        The RandomSuite.

    Raises:
        UnknownChoiceError (no such name), SuiteFileError (file:line [key]).
    """
    file = suite_file(name_or_file)
    top = read_table(file, SuiteFileError)
    top.only(KEYS)
    top.require("generator", "system", "paths")
    generator = top.choice("generator", GENERATORS)
    system = system_beside(top.string("system", nonempty=True), file.parent)
    planners = top.get("planners", [])
    if not isinstance(planners, list) or not all(isinstance(p, str) and p for p in planners):
        raise top.fail(f"planners must be a list of planner names, got {planners!r}", "planners")
    payload = top.number("payload_kg", minimum=0.0) if "payload_kg" in top else None
    if payload is not None and generator != "planar":
        raise top.fail("payload_kg is for planar suites; a URDF system's payload is its "
                       "system file's", "payload_kg")
    return RandomSuite(
        name=top.string("name", file.stem), description=top.string("description", "").strip(),
        file=str(file), generator=generator, system=system,
        paths=top.integer("paths", minimum=1, maximum=MAX_PATHS), seed=top.integer("seed", 0),
        gridpoints=top.integer("gridpoints", DEFAULT_GRIDPOINTS, minimum=2),
        payload_kg=payload, planners=tuple(planners))

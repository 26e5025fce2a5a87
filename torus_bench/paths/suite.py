"""Benchmark suites: TOML files naming path files and the payloads to run on them.

Schema (docs/paths.md, "Suite files"):
    name, description
    [[case]] path (relative to the suite file), payloads_kg = {left, right, pair},
             optional name, force_limit_n + force_limited_payload_kg, paper_max_payload_lb,
             the force-limited pair's grip model (grip, friction, pad_half_height,
             moment_limit_nm), and [case.limits] (joint speed/acceleration limits, motor model,
             boundary speeds: the keys of a validation profile's [limits]) for every system
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Protocol, TypedDict, TypeVar

from torus_bench import resources
from torus_bench.errors import SuiteFileError, UnknownChoiceError
from torus_bench.model.grip import DEFAULT_GRIP
from torus_bench.model.grip_keys import GRIP_KEYS, read_grip_keys
from torus_bench.model.limits import LimitSpec, limit_spec_from_table
from torus_bench.model.system import SYSTEMS
from torus_bench.paths.files import load_path
from torus_bench.paths.path import BSplinePath
from torus_bench.tomlfile import Table, named_file, read_table

PAPER_KEYS: tuple[str, ...] = (*SYSTEMS, "pair_force_limited")
SUITE_KEYS = ("name", "description", "case")
CASE_KEYS = (
    "path", "name", "payloads_kg", "force_limit_n", "force_limited_payload_kg",
    "paper_max_payload_lb", "limits", *GRIP_KEYS,
)



@dataclass(frozen=True)
class SuiteCase:
    """One path of a suite and what to run on it."""

    name: str
    path_file: Path
    payloads_kg: Mapping[str, float]  # system -> payload [kg]; the systems to run
    force_limit_n: float | None = None  # also run the pair with |grip force| <= this [N]
    force_limited_payload_kg: float | None = None
    paper_max_payload_lb: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType({})
    )
    limits: LimitSpec | None = None  # [case.limits], every system of the case (None: defaults)
    grip: str = DEFAULT_GRIP  # the force-limited pair's grip model (planning/grip.py)
    friction: float | None = None
    pad_half_height: float | None = None  # None: the bar's half-thickness
    grip_reserve: float | None = None  # cone: share of friction/tipping left unused
    moment_limit_nm: float | None = None

    def grip_kwargs(self) -> dict[str, object]:
        """The force-limited pair's grip keyword arguments of plan / max_payload."""
        return {"grip": self.grip, "friction": self.friction,
                "pad_half_height": self.pad_half_height,
                "grip_reserve": self.grip_reserve, "moment_limit": self.moment_limit_nm}

    def load_path(self, *, check: bool = True) -> BSplinePath:
        return load_path(self.path_file, check=check)


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    file: Path
    cases: tuple[SuiteCase, ...]

    def case(self, name: str) -> SuiteCase:
        """The case named `name`; UnknownChoiceError naming the cases."""
        return named_case(self.cases, name)


class _Named(Protocol):
    @property
    def name(self) -> str: ...


CaseT = TypeVar("CaseT", bound=_Named)


def named_case(cases: Sequence[CaseT], name: str) -> CaseT:
    """The case of `cases` named `name` (planar and spatial suites); UnknownChoiceError naming
    the cases."""
    for c in cases:
        if c.name == name:
            return c
    raise UnknownChoiceError("case", name, [c.name for c in cases])


def read_cases(top: Table, read: Callable[[Table], CaseT]) -> tuple[CaseT, ...]:
    """The suite's [[case]] tables, each read by `read` (at least one; names unique)."""
    if "case" not in top:
        raise top.fail("a suite needs at least one [[case]] table", "case")
    tables = top.tables("case", minimum=1)
    cases = tuple(read(c) for c in tables)
    for table, case in zip(tables, cases, strict=True):
        if "/" in case.name or "\\" in case.name or case.name.strip(".") == "":
            # the name is the stem of the case's files (validate's recordings and figures)
            raise table.fail(f"case name {case.name!r} names the case's files: no '/' or '\\', "
                             "not '.' or '..'", "name")
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise top.fail(f"duplicate case names: {', '.join(dup)}", "case")
    return cases


def case_path_file(raw: Table, folder: Path) -> Path:
    """A case's `path`: a path file relative to the suite's folder, resolved; it must exist."""
    if not isinstance(raw.get("path"), str):
        raise raw.fail("missing or non-string 'path' (a path file, relative to the suite)", "path")
    path_file = (folder / raw.get("path")).resolve()
    if not path_file.is_file():
        raise raw.fail(f"path file not found: {path_file}", "path")
    return path_file


def available_suites() -> tuple[str, ...]:
    """Names of the suites shipped in validation/suites."""
    return tuple(sorted(p.stem for p in resources.suites_dir().glob("*.toml")))


def suite_file(name_or_file: str | os.PathLike[str]) -> Path:
    """A suite name ('paper') or a path to a suite TOML file."""
    return named_file(name_or_file, resources.suites_dir(), "suite", available_suites)


def load_suite(name_or_file: str | os.PathLike[str]) -> Suite:
    """Read a suite of cases (paths, systems, payloads, bounds).

    Args:
        name_or_file: a name in validation/suites ('paper', 'bench') or a .toml file.

    Returns:
        The Suite.

    Raises:
        UnknownChoiceError (no such name), SuiteFileError (file:line [key]).
    """
    file = suite_file(name_or_file)
    top = read_table(file, SuiteFileError)
    if "generator" in top:  # a generated suite (paths/random_suite.py): its paths are seeds
        raise top.fail(f"{file.stem} is a generated suite (random paths from seeds), not a list "
                       f"of path files: run it with `torus-bench compare --suite {file.stem}`",
                       "generator")
    if top.get("kind") == "spatial":  # URDF systems' cases (paths/spatial_suite.py)
        raise top.fail(f"{file.stem} is a spatial suite (URDF systems, kind = \"spatial\"): "
                       f"`torus-bench validate --suite {os.fspath(name_or_file)}` replays it in "
                       "MuJoCo; `compare` and `paths` take planar suites and generated ones "
                       "(docs/spatial.md)",
                       "kind")
    top.only(SUITE_KEYS)
    name = top.string("name", file.stem)
    description = top.string("description", "")
    cases = read_cases(top, lambda c: _case(c, file.parent))
    return Suite(name=name, description=description.strip(), file=file, cases=cases)


def _case(raw: Table, folder: Path) -> SuiteCase:
    raw.only(CASE_KEYS)
    path_file = case_path_file(raw, folder)
    name = raw.string("name", path_file.stem, nonempty=True)
    if not isinstance(raw.get("payloads_kg"), dict):
        raise raw.fail(f"payloads_kg must be a table with keys among {', '.join(SYSTEMS)}",
                       "payloads_kg")
    payloads = _masses(raw.table("payloads_kg"), SYSTEMS)
    if not payloads:
        raise raw.fail("payloads_kg must name at least one system (left, right, pair)",
                       "payloads_kg")
    limit = raw.number("force_limit_n", positive=True) if "force_limit_n" in raw else None
    limited = (raw.number("force_limited_payload_kg", positive=True)
               if "force_limited_payload_kg" in raw else None)
    if (limit is None) != (limited is None):
        raise raw.fail("force_limit_n and force_limited_payload_kg go together")
    paper = _masses(raw.table("paper_max_payload_lb"), PAPER_KEYS)
    systems = sorted(set(payloads) | ({"pair"} if limit is not None else set()))
    return SuiteCase(
        name=name, path_file=path_file, payloads_kg=MappingProxyType(payloads),
        force_limit_n=limit, force_limited_payload_kg=limited,
        paper_max_payload_lb=MappingProxyType(paper),
        limits=limit_spec_from_table(raw.table("limits"), systems), **_grip(raw, limit),
    )


class _Grip(TypedDict, total=False):
    """The grip fields of a SuiteCase as a case table gives them (none when it names no grip key)."""

    grip: str
    friction: float | None
    pad_half_height: float | None
    grip_reserve: float | None
    moment_limit_nm: float | None


def _grip(raw: Table, force_limit: float | None) -> _Grip:
    """The force-limited pair's grip model: grip, friction, pad_half_height [m],
    grip_reserve, moment_limit_nm [N m], checked as the planner checks them
    (model.grip_keys, the reader the profiles and sweep specs share)."""
    given = [k for k in GRIP_KEYS if k in raw]
    if not given:
        return {}
    if force_limit is None:
        raise raw.fail(f"{given[0]} is the grip model of the force-limited pair run: it needs "
                       f"force_limit_n and force_limited_payload_kg", given[0])
    keys = read_grip_keys(raw, GRIP_KEYS, force_limit=force_limit, check_model=True)
    return _Grip(grip=keys.grip, friction=keys.friction, pad_half_height=keys.pad_half_height,
                 grip_reserve=keys.grip_reserve, moment_limit_nm=keys.moment_limit)


def _masses(table: Table, keys: tuple[str, ...]) -> dict[str, float]:
    out = {}
    for key in table:
        if key not in keys:
            raise table.fail(f"unknown system {key!r}; choose one of: {', '.join(keys)}", None)
        out[key] = table.number(key, minimum=0.0)
    return out

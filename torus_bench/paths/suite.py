"""Benchmark suites: TOML files naming path files and the payloads to run on them.

Schema (docs/paths.md, "Suite files"):
    name, description
    [[case]] path (relative to the suite file), payloads_kg = {left, right, pair},
             optional name, force_limit_n + force_limited_payload_kg, paper_max_payload_lb
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from torus_bench import resources
from torus_bench.errors import SuiteFileError, UnknownChoiceError
from torus_bench.paths.files import load_path
from torus_bench.paths.path import BSplinePath
from torus_bench.tomlfile import named_file, read_toml

SYSTEMS: tuple[str, ...] = ("left", "right", "pair")
PAPER_KEYS: tuple[str, ...] = (*SYSTEMS, "pair_force_limited")
SUITE_KEYS = ("name", "description", "case")
CASE_KEYS = (
    "path", "name", "payloads_kg", "force_limit_n", "force_limited_payload_kg",
    "paper_max_payload_lb",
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

    def load_path(self, *, check: bool = True) -> BSplinePath:
        return load_path(self.path_file, check=check)


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    file: Path
    cases: tuple[SuiteCase, ...]

    def case(self, name: str) -> SuiteCase:
        for c in self.cases:
            if c.name == name:
                return c
        raise UnknownChoiceError("case", name, [c.name for c in self.cases])


def available_suites() -> tuple[str, ...]:
    """Names of the suites shipped in validation/suites."""
    return tuple(sorted(p.stem for p in resources.suites_dir().glob("*.toml")))


def suite_file(name_or_file: str | os.PathLike[str]) -> Path:
    """A suite name ('paper') or a path to a suite TOML file."""
    return named_file(name_or_file, resources.suites_dir(), "suite", available_suites)


def load_suite(name_or_file: str | os.PathLike[str]) -> Suite:
    """Read a suite by name or file; raises UnknownChoiceError or SuiteFileError."""
    file = suite_file(name_or_file)
    fname = os.fspath(file)
    data = read_toml(file, SuiteFileError)

    def fail(reason: str, key: str | None = None) -> SuiteFileError:
        return SuiteFileError(reason, file=fname, key=key)

    _only_keys(data, SUITE_KEYS, "", fail)
    name = data.get("name", file.stem)
    description = data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise fail("name and description must be strings")
    raw_cases = data.get("case", [])
    if not isinstance(raw_cases, list) or not raw_cases:
        raise fail("a suite needs at least one [[case]] table", "case")
    cases = tuple(_case(i, c, file.parent, fail) for i, c in enumerate(raw_cases))
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise fail(f"duplicate case names: {', '.join(dup)}", "case")
    return Suite(name=name, description=description.strip(), file=file, cases=cases)


def _only_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str, fail: Any) -> None:
    for key in table:
        if key not in allowed:
            raise fail(f"unknown key {key!r}; allowed keys: {', '.join(allowed)}", where + key)


def _case(i: int, raw: Any, folder: Path, fail: Any) -> SuiteCase:
    where = f"case[{i}]."
    if not isinstance(raw, dict):
        raise fail("each case must be a table", where[:-1])
    _only_keys(raw, CASE_KEYS, where, fail)
    if not isinstance(raw.get("path"), str):
        raise fail("missing or non-string 'path' (a path file, relative to the suite)",
                   where + "path")
    path_file = (folder / raw["path"]).resolve()
    if not path_file.is_file():
        raise fail(f"path file not found: {path_file}", where + "path")
    name = raw.get("name", path_file.stem)
    if not isinstance(name, str) or not name:
        raise fail(f"name must be a non-empty string, got {name!r}", where + "name")
    payloads = _masses(raw.get("payloads_kg"), SYSTEMS, where + "payloads_kg", fail)
    if not payloads:
        raise fail("payloads_kg must name at least one system (left, right, pair)",
                   where + "payloads_kg")
    limit = _optional_positive(raw, "force_limit_n", where, fail)
    limited = _optional_positive(raw, "force_limited_payload_kg", where, fail)
    if (limit is None) != (limited is None):
        raise fail("force_limit_n and force_limited_payload_kg go together", where[:-1])
    paper = _masses(raw.get("paper_max_payload_lb", {}), PAPER_KEYS,
                    where + "paper_max_payload_lb", fail)
    return SuiteCase(
        name=name, path_file=path_file, payloads_kg=MappingProxyType(payloads),
        force_limit_n=limit, force_limited_payload_kg=limited,
        paper_max_payload_lb=MappingProxyType(paper),
    )


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def _masses(raw: Any, keys: tuple[str, ...], where: str, fail: Any) -> dict[str, float]:
    if not isinstance(raw, dict):
        leaf = where.rsplit(".", 1)[-1]
        raise fail(f"{leaf} must be a table with keys among {', '.join(keys)}", where)
    out = {}
    for key, value in raw.items():
        if key not in keys:
            raise fail(f"unknown system {key!r}; choose one of: {', '.join(keys)}", where)
        v = _number(value)
        if v is None or v < 0:
            raise fail(f"{key} must be a finite number >= 0, got {value!r}", where)
        out[key] = v
    return out


def _optional_positive(raw: Mapping[str, Any], key: str, where: str, fail: Any) -> float | None:
    if key not in raw:
        return None
    v = _number(raw[key])
    if v is None or v <= 0:
        raise fail(f"{key} must be a finite number > 0, got {raw[key]!r}", where + key)
    return v

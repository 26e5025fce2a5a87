"""The one reader of the grip keys the TOML dialects share (model/grip_keys.py): a suite file's
[[case]], a validation profile's [plan] and a sweep spec read them through it, so the same bad
key gives the same reason in each, with the file, line and key."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from torus_bench.errors import DataFileError, ProfileError, SuiteFileError, SweepSpecError
from torus_bench.model.grip_keys import GRIP_KEYS, read_grip_keys
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.resources import repo_root
from torus_bench.studies.sweep import load_spec
from torus_bench.studies.validate import load_profile
from torus_bench.tomlfile import parse_table

CASE1 = (repo_root() / "validation" / "paths" / "case1.toml").as_posix()


def _suite(tmp_path: Path, grip_lines: str) -> Path:
    f = tmp_path / "suite.toml"
    f.write_text(f'name = "s"\n[[case]]\npath = "{CASE1}"\npayloads_kg = {{ pair = 20.0 }}\n'
                 f'force_limit_n = 200.0\nforce_limited_payload_kg = 5.0\n{grip_lines}',
                 encoding="utf-8")
    return f


def _profile(tmp_path: Path, grip_lines: str) -> Path:
    f = tmp_path / "profile.toml"
    f.write_text(f'name = "p"\nsuite = "paper"\n[plan]\n{grip_lines}', encoding="utf-8")
    return f


def _sweep(tmp_path: Path, grip_lines: str) -> Path:
    f = tmp_path / "spec.toml"
    lines = grip_lines.replace('grip = "cone"', 'grip = ["cone"]').replace(
        "friction = 0.5", "friction = [0.5]")
    f.write_text(f'name = "w"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["{CASE1}"]\n'
                 f'force_limits = [200.0]\n{lines}', encoding="utf-8")
    return f


DIALECTS: dict[str, tuple[Callable[[Path, str], Path], Callable[[Path], object], type, str]] = {
    "suite": (_suite, load_suite, SuiteFileError, "case[0]."),
    "profile": (_profile, load_profile, ProfileError, "plan."),
    "sweep": (_sweep, load_spec, SweepSpecError, ""),
}


@pytest.mark.parametrize("dialect", sorted(DIALECTS))
@pytest.mark.parametrize(("value", "reason"), [
    ("1.5", "grip reserve must be a fraction in [0, 1), got 1.5"),
    ("-0.1", "grip reserve must be a fraction in [0, 1), got -0.1"),
    ('"a lot"', "grip_reserve must be a finite number, got 'a lot'"),
])
def test_a_bad_grip_reserve_reads_the_same_in_every_dialect(tmp_path: Path, dialect: str,
                                                            value: str, reason: str) -> None:
    write, load, error, prefix = DIALECTS[dialect]
    f = write(tmp_path, f'grip = "cone"\nfriction = 0.5\ngrip_reserve = {value}\n')
    with pytest.raises(error) as exc:
        load(f)
    e = exc.value
    assert isinstance(e, DataFileError)
    assert (e.file, e.key, e.reason) == (str(f), f"{prefix}grip_reserve", reason), str(e)
    assert e.line == f.read_text().splitlines().index(f"grip_reserve = {value}") + 1


@pytest.mark.parametrize("dialect", ["profile", "suite"])
def test_an_unknown_grip_model_reads_the_same_in_suite_and_profile(tmp_path: Path,
                                                                   dialect: str) -> None:
    """(A sweep's grip is a list: its own reader, with the same reason.) On main the profile
    said "unknown grip 'glue'", the suite "unknown grip model 'glue'"."""
    write, load, error, prefix = DIALECTS[dialect]
    f = write(tmp_path, 'grip = "glue"\n')
    with pytest.raises(error) as exc:
        load(f)
    assert exc.value.key == f"{prefix}grip"
    assert exc.value.reason == "unknown grip model 'glue'; choose one of: world, bar, cone"


@pytest.mark.parametrize("dialect", sorted(DIALECTS))
def test_a_good_grip_reserve_is_read_in_every_dialect(tmp_path: Path, dialect: str) -> None:
    write, load, _, _ = DIALECTS[dialect]
    got = load(write(tmp_path, 'grip = "cone"\nfriction = 0.5\ngrip_reserve = 0.25\n'))
    reserve = {"suite": lambda s: s.cases[0].grip_reserve, "profile": lambda p: p.grip_reserve,
               "sweep": lambda w: w.grip_reserve}[dialect](got)
    assert reserve == 0.25


def _table(text: str):
    return parse_table(text, SuiteFileError, "t.toml")


def test_the_reader_gives_what_bounds_for_system_takes() -> None:
    keys = read_grip_keys(_table('grip = "cone"\nfriction = 0.6\npad_half_height = 0.02\n'
                                 'grip_reserve = 0.1\nmoment_limit_nm = 30.0\n'),
                          force_limit=200.0, check_model=True)
    assert keys.given == GRIP_KEYS
    bounds = Bounds.for_system("pair", 200.0, **keys.bounds_kwargs())
    assert bounds.grip_model.as_dict() == {
        "grip": "cone", "force_limit": 200.0, "moment_limit": 30.0, "friction": 0.6,
        "pad_half_height": 0.02, "grip_reserve": 0.1}
    # nothing given: the defaults (the world grip, no reserve)
    assert read_grip_keys(_table("")).bounds_kwargs() == {
        "grip": "world", "friction": None, "pad_half_height": None, "grip_reserve": None,
        "moment_limit": None}


def test_the_model_check_and_the_keys_a_dialect_allows() -> None:
    cone = _table('grip = "cone"\n')  # no friction
    assert read_grip_keys(cone).grip == "cone"  # values only: the force limit is not known here
    with pytest.raises(SuiteFileError, match=r"t\.toml:1 \[grip\]: .*needs a friction"):
        read_grip_keys(cone, force_limit=200.0, check_model=True)
    # a reserve on the world grip: only where it is checked for the table's own grip
    reserve = _table("grip_reserve = 0.1\n")
    assert read_grip_keys(reserve, reserve_for="cone").grip_reserve == 0.1
    with pytest.raises(SuiteFileError, match=r"\[grip_reserve\]: .*applies to the 'cone'"):
        read_grip_keys(reserve)
    # keys outside `keys` are not read (a sweep's grip is a list)
    assert read_grip_keys(_table('grip = ["cone"]\ngrip_reserve = 0.1\n'), ("grip_reserve",),
                          reserve_for="cone").given == ("grip_reserve",)
    with pytest.raises(ValueError, match="not grip keys"):
        read_grip_keys(reserve, ("grip_reserve", "force_limit_n"))

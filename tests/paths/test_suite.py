"""Suite files: per-case [case.limits] and the force-limited pair's grip keys, checked when the
suite is read, with file:line [key] errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from torus_bench.errors import SuiteFileError
from torus_bench.paths.suite import load_suite
from torus_bench.resources import repo_root

CASE1 = (repo_root() / "validation" / "paths" / "case1.toml").as_posix()

SUITE = f"""\
name = "opts"

[[case]]
path = "{CASE1}"
payloads_kg = {{ left = 2.0 }}

[[case]]
name = "limited"
path = "{CASE1}"
payloads_kg = {{ pair = 20.0 }}
force_limit_n = 200.0
force_limited_payload_kg = 5.0
grip = "cone"
friction = 0.5
moment_limit_nm = 30.0

[case.limits]
joint_velocity_rad_s = 2.0
joint_acceleration_rad_s2 = [50.0, 60.0, 70.0, 50.0, 60.0, 70.0]
start_speed = 0.1
"""


def write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "suite.toml"
    f.write_text(text, encoding="utf-8")
    return f


def test_case_limits_and_grip(tmp_path: Path) -> None:
    suite = load_suite(write(tmp_path, SUITE))
    plain, limited = suite.cases
    assert plain.limits is None and plain.grip == "world" and plain.friction is None
    assert limited.limits is not None
    assert limited.limits.joint_velocity == 2.0 and limited.limits.start_speed == 0.1
    assert limited.limits.joint_acceleration == (50.0, 60.0, 70.0, 50.0, 60.0, 70.0)
    assert limited.grip_kwargs() == {"grip": "cone", "friction": 0.5, "pad_half_height": None,
                                     "grip_reserve": None, "moment_limit": 30.0}


@pytest.mark.parametrize(("old", "new", "line", "key", "message"), [
    ("start_speed = 0.1", "start_speed = 0.1\nspeed = 3.0", 21, "case[1].limits.speed",
     "unknown key 'speed'"),
    ("start_speed = 0.1", "motor_model = \"quadratic\"", 20, "case[1].limits.motor_model",
     "unknown motor model 'quadratic'"),
    ("joint_velocity_rad_s = 2.0", "joint_velocity_rad_s = -2.0", 18,
     "case[1].limits.joint_velocity_rad_s", "must be a finite number > 0"),
    # a list per joint of one arm does not fit the pair's six joints
    ("[50.0, 60.0, 70.0, 50.0, 60.0, 70.0]", "[50.0, 60.0, 70.0]", 17, "case[1].limits",
     "3 values for 6 entries"),
    ("grip = \"cone\"", "grip = \"glue\"", 13, "case[1].grip", "unknown grip model 'glue'"),
    ("friction = 0.5\n", "", 13, "case[1].grip", "needs a friction coefficient"),
    ("friction = 0.5", "friction = 0.0", 14, "case[1].friction", "must be a finite number > 0"),
    ("grip = \"cone\"", "grip = \"world\"", 13, "case[1].grip", "applies to the 'cone'"),
    ("moment_limit_nm = 30.0", "moment_limit = 30.0", 15, "case[1].moment_limit",
     "unknown key 'moment_limit'"),
    ("force_limit_n = 200.0\nforce_limited_payload_kg = 5.0\n", "", 11, "case[1].grip",
     "needs force_limit_n"),
])
def test_bad_case_options_name_file_line_and_key(tmp_path: Path, old: str, new: str, line: int,
                                                 key: str, message: str) -> None:
    assert old in SUITE
    f = write(tmp_path, SUITE.replace(old, new))
    with pytest.raises(SuiteFileError) as exc:
        load_suite(f)
    e = exc.value
    assert (e.file, e.line, e.key) == (str(f), line, key), str(e)
    assert message in e.reason
    assert str(e).startswith(f"{f}:{line} [{key}]: ")


def test_a_spatial_suite_given_to_a_planar_command_says_which_command_runs_it(
        tmp_path: Path) -> None:
    """`compare` / `paths` on a suite of URDF cases said "unknown key 'kind'; allowed keys:
    name, description, case", as if the file were wrong; it is a suite for `validate`."""
    with pytest.raises(SuiteFileError, match=r"spatial.toml:\d+ \[kind\]: spatial is a spatial "
                       r"suite .*`torus-bench validate --suite spatial` replays it"):
        load_suite("spatial")
    file = tmp_path / "mine.toml"
    file.write_text('name = "mine"\nkind = "planar"\n')  # any other kind: still an unknown key
    with pytest.raises(SuiteFileError, match=r"unknown key 'kind'; allowed keys"):
        load_suite(file)


@pytest.mark.parametrize("name", ["a/b", "..", "c\\\\d"])
def test_a_case_name_that_cannot_name_files_is_refused(tmp_path: Path, name: str) -> None:
    """A case's name is the stem of its recording and figures: 'a/b' made validate plan the
    case, then stop with 'cannot write .../figures/a/b.left_phase.png'."""
    case1 = repo_root() / "validation" / "paths" / "case1.toml"
    file = tmp_path / "odd.toml"
    text = f'name = "odd"\n[[case]]\nname = "{name}"\npath = "{case1}"\npayloads_kg = {{ left = 2.0 }}\n'
    file.write_text(text)
    with pytest.raises(SuiteFileError, match=r"odd.toml:3 \[case\[0\].name\]: case name .* names the "
                       "case's files"):
        load_suite(file)
    file.write_text(text.replace(f'"{name}"', '"fast case.v2"'))  # dots and spaces are fine
    assert load_suite(file).cases[0].name == "fast case.v2"

"""Data files (suites, validation profiles) by name or file: clear errors with file and line."""

from __future__ import annotations

from pathlib import Path

import pytest

from torus_bench.errors import ProfileError, SuiteFileError, UnknownChoiceError
from torus_bench.paths.suite import load_suite
from torus_bench.studies.validate import load_profile


@pytest.mark.parametrize(("load", "error"), [(load_suite, SuiteFileError), (load_profile, ProfileError)])
def test_malformed_toml_names_file_and_line(tmp_path: Path, load, error) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\ndescription = "ok"\n[tolerance\nplan_ratio = 1.0\n', encoding="utf-8")
    with pytest.raises(error) as exc:
        load(bad)
    assert exc.value.line == 3
    assert f"{bad}:3" in str(exc.value) and "malformed TOML" in str(exc.value)


@pytest.mark.parametrize(("load", "error"), [(load_suite, SuiteFileError), (load_profile, ProfileError)])
def test_missing_file(tmp_path: Path, load, error) -> None:
    with pytest.raises(error, match="no such file"):
        load(tmp_path / "none.toml")


@pytest.mark.parametrize("load", [load_suite, load_profile])
def test_unknown_name_lists_the_choices(load) -> None:
    with pytest.raises(UnknownChoiceError, match="choose one of: .*paper"):
        load("papr")


def test_a_key_written_below_a_table_header_is_found_there(tmp_path: Path) -> None:
    """TOML puts every key after `[elbow]` into that table: a path file with its control points
    below it said only "missing required key 'control_points'" (they are right there)."""
    from torus_bench.errors import PathFileError
    from torus_bench.paths.files import load_path

    text = ('name = "x"\n[elbow]\nleft = -1\n'
            'control_points = [[-0.3, 0.3, 0.0], [-0.1, 0.3, 0.0], [0.1, 0.3, 0.0], [0.3, 0.3, 0.0]]\n')
    file = tmp_path / "below.toml"
    file.write_text(text)
    with pytest.raises(PathFileError, match=r"below.toml:4 \[elbow.control_points\]: missing required "
                       r"key 'control_points': it is written below \[elbow\], so TOML puts it in "
                       r"that table; write control_points above \[elbow\]$"):
        load_path(file)
    file.write_text(text.replace("control_points", "points"))  # truly missing: the plain line
    with pytest.raises(PathFileError, match=r"below.toml: missing required key 'control_points'$"):
        load_path(file)
    head, rest = text.split("[elbow]\n")
    left, points = rest.splitlines()
    file.write_text(f"{head}{points}\n[elbow]\n{left}\n")  # above the header: read
    assert load_path(file).name == "x"


def test_a_key_below_an_array_of_tables_names_its_entry() -> None:
    from torus_bench.tomlfile import Table

    def error(reason: str, **where: object) -> ValueError:
        return ValueError(f"{where['key']}: {reason}")

    table = Table({"case": [{"path": "a.toml"}, {"path": "b.toml", "systems": ["left"]}]},
                  text="", file=None, error=error)
    with pytest.raises(ValueError, match=r"^case\[1\].systems: .* written below \[\[case\]\]"):
        table.require("systems")

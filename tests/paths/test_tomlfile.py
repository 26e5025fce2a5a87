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

"""`torus-bench sweep SPEC` without --out writes under the current folder's runs/<the spec's
name> (so that the same command resumes), never beside the spec; a name that is no folder
name is bad input. The cluster is replaced by a stub here: tests/studies/test_sweep.py runs
real ones."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from torus_bench.cli.main import main  # noqa: E402
from torus_bench.studies import sweep as sweep_study  # noqa: E402

SPEC = """\
name = "{name}"
study = "max_payload"
systems = ["left"]
gridpoints = 40

[lines]
x = [-0.1, 0.1, 2]
z = [0.6, 0.6, 1]
directions = [0.0]
length = 0.2
"""


@pytest.fixture
def no_cluster(monkeypatch: pytest.MonkeyPatch) -> None:
    @contextlib.contextmanager
    def open_client(*args: object, **kwargs: object) -> Iterator[None]:
        yield None

    def run_sweep(tasks: list, client: None, **kwargs: object) -> sweep_study.SweepRun:
        return sweep_study.SweepRun(tasks=len(tasks), skipped=0)

    monkeypatch.setattr(sweep_study, "open_client", open_client)
    monkeypatch.setattr(sweep_study, "run_sweep", run_sweep)


def test_default_out_is_runs_spec_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       no_cluster: None) -> None:
    specs = tmp_path / "specs"
    specs.mkdir()
    (specs / "tiny.toml").write_text(SPEC.format(name="tiny"))
    cwd = tmp_path / "here"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    assert main(["sweep", str(specs / "tiny.toml"), "--quiet", "--json"]) == 0
    assert (cwd / "runs" / "tiny" / "sweep.json").is_file()
    assert len(list((cwd / "runs" / "tiny" / "paths").glob("*.toml"))) == 2
    assert sorted(p.name for p in specs.iterdir()) == ["tiny.toml"]  # nothing beside the spec


@pytest.mark.parametrize("name", ["../up", "a/b", ".."])
def test_a_name_that_is_no_folder_needs_out(name: str, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch, no_cluster: None,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "spec.toml").write_text(SPEC.format(name=name))
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "spec.toml", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a folder name: give --out DIR" in err[0], err
    assert not (tmp_path / "runs").exists() and not (tmp_path.parent / "up").exists()
    assert main(["sweep", "spec.toml", "--quiet", "--out", "elsewhere"]) == 0

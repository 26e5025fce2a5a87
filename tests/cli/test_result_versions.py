"""Every result file a subcommand writes with --out records the versions of torus-bench and
its libraries (report/files.py with_versions): plan's, optimize's, compare's and map's
summaries held only their settings, so a result could not be traced back to what made it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from torus_bench.cli.main import main
from torus_bench.provenance import VERSIONED_PACKAGES
from torus_bench.resources import repo_root

PATHS = repo_root() / "validation" / "paths"
CASE1 = str(PATHS / "case1.toml")
REACH = str(PATHS / "spatial" / "panda_reach.toml")
COMMANDS = {
    "plan planar": ["plan", CASE1, "--system", "left", "--payload", "2", "--gridpoints", "40"],
    "plan planar infeasible": ["plan", CASE1, "--system", "left", "--payload", "500",
                               "--gridpoints", "40"],
    "plan panda": ["plan", REACH, "--system", "panda", "--payload", "1", "--gridpoints", "40"],
    "optimize planar": ["optimize", CASE1, "--system", "left", "--payload", "2", "--gridpoints",
                        "30", "--budget", "2"],
    "optimize panda": ["optimize", REACH, "--system", "panda", "--payload", "1", "--gridpoints",
                       "30", "--budget", "2"],
    "compare": ["compare", "--suite", "SUITE", "--gridpoints", "30", "--planners", "ra"],
    "compare random-panda": ["compare", "--suite", "random-panda", "--paths", "1",
                             "--gridpoints", "30", "--planners", "ra"],
    "map": ["map", "--system", "left", "--x=0:0:1", "--z=0.5:0.5:1"],
}


@pytest.mark.parametrize("name", COMMANDS)
def test_every_json_result_records_the_versions(name: str, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    suite = tmp_path / "suite.toml"
    suite.write_text(f'name = "one"\n[[case]]\npath = "{CASE1}"\npayloads_kg = {{ left = 2.0 }}\n')
    argv = [str(suite) if a == "SUITE" else a for a in COMMANDS[name]]
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out), "--quiet"] if name.startswith(("optimize", "compare"))
                else [*argv, "--out", str(out)])
    capsys.readouterr()
    assert code in (0, 2)
    files = sorted(out.glob("*.json"))
    assert files
    for file in files:
        recorded = json.loads(file.read_text()).get("versions")
        assert recorded is not None, f"{file.name} of `{name}` records no versions"
        assert set(recorded) == {label for _, label in VERSIONED_PACKAGES}
        assert recorded["torus_bench"] is not None

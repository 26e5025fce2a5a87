"""`torus-bench path` on spatial path files: the margins per arm, JSON, and refusals in one
line with exit status 1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from torus_bench.cli.main import main
from torus_bench.resources import repo_root

SPATIAL = repo_root() / "validation" / "paths" / "spatial"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_object_path_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["path", str(SPATIAL / "lift.toml"), "--json"], capsys)
    assert code == 0 and err == ""
    report = json.loads(out)
    assert report["kind"] == "se3" and report["system"] == "panda-pair"
    assert report["length_m"] == pytest.approx(0.35, abs=1e-9)
    assert set(report["arms"]) == {"left", "right"}
    for arm in report["arms"].values():
        assert arm["max_position_error_m"] < 1e-9 and arm["min_sigma"] > 0.05
    assert report["loop_closure_m"] < 1e-9
    code, out, _ = _run(["path", str(SPATIAL / "lift.toml")], capsys)
    assert code == 0 and "loop closure" in out and "left_panda_joint" in out


def test_joint_path_report_and_refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["path", str(SPATIAL / "panda_reach.toml")], capsys)
    assert code == 0 and "kind joint, system panda" in out
    bad = tmp_path / "bad.toml"
    bad.write_text((SPATIAL / "panda_reach.toml").read_text().replace(
        "[0.5,     0.31,   0.2,    -0.936,", "[0.5,     0.31,   0.2,    0.2,"))
    for argv in (["path", str(bad)],  # joint 4 above its upper limit at the end
                 ["path", str(SPATIAL / "panda_reach.toml"), "--system", "panda-pair"],
                 ["path", str(repo_root() / "validation" / "paths" / "case1.toml"), "--system",
                  "panda"]):
        code, out, err = _run(argv, capsys)
        assert code == 1 and out == "" and err.count("\n") == 1, err
    code, _, err = _run(["path", str(bad)], capsys)
    assert f"{bad}: arm arm, s = 3: joint arm_panda_joint4 leaves its range" in err

"""`torus-bench plan`: the contract of issue 4 item 8 (JSON keys, exit 0 / 2 / 1, one-line
errors), the readable summary, --gravity / --torque-limits, and the files --out writes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.pipeline import plan
from torus_bench.report.trajectory import csv_columns, read_csv, read_npz, write_csv, write_npz
from torus_bench.resources import repo_root

CASE1 = str(repo_root() / "validation" / "paths" / "case1.toml")
CONTRACT_KEYS = ("feasible", "duration", "planner", "system", "payload", "gridpoints",
                 "solve_time", "max_torque_ratio", "max_force", "stuck_at", "saturated_fraction")
LEFT = ["plan", CASE1, "--system", "left", "--payload", "2", "--gridpoints", "60"]


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict]:
    code, out, err = run([*argv, "--json"], capsys)
    assert err == ""
    return code, json.loads(out)


def test_feasible_json_matches_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    code, data = run_json(LEFT, capsys)
    assert code == 0
    assert set(CONTRACT_KEYS) <= set(data)
    assert data["feasible"] is True and data["stuck_at"] is None and data["max_force"] is None
    assert (data["planner"], data["system"], data["payload"], data["gridpoints"]) == ("ra", "left", 2.0, 60)
    assert data["blocking_bounds"] == [] and data["within_limits"] is True
    assert 0.0 < data["saturated_fraction"] <= 1.0 and data["solve_time"] > 0.0
    traj = plan(build_system("left", 2.0), load_path(CASE1), gridpoints=60)
    assert data["duration"] == pytest.approx(traj.duration, rel=1e-12)  # [s]
    assert data["max_torque_ratio"] == pytest.approx(traj.max_torque_ratio, rel=1e-9)
    assert sum(data["lp"].values()) > 0


def test_infeasible_json_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, data = run_json(["plan", CASE1, "--system", "right", "--payload", "500",
                           "--gridpoints", "50"], capsys)
    assert code == 2
    assert set(CONTRACT_KEYS) <= set(data)
    assert data["feasible"] is False and data["duration"] is None
    assert data["max_torque_ratio"] is None and data["saturated_fraction"] is None
    assert 0.0 <= data["stuck_at"] <= 3.0
    assert data["blocking_bounds"] and "infeasible" in data["message"]


def test_infeasible_summary_says_it_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", CASE1, "--system", "left", "--payload", "500",
                          "--gridpoints", "50"], capsys)
    assert code == 2 and err == ""
    lines = out.strip().splitlines()
    assert len(lines) == 2  # the problem, then the verdict
    assert lines[1].strip().startswith("infeasible: stuck at s* = ")


def test_pair_json_reports_grip_force(capsys: pytest.CaptureFixture[str]) -> None:
    code, data = run_json(["plan", CASE1, "--system", "pair", "--payload", "5",
                           "--gridpoints", "80", "--force-limit", "200"], capsys)
    assert code == 0
    assert data["force_limit"] == 200.0
    assert 150.0 < data["max_force"] <= 200.0 * (1 + 1e-3)  # [N] the bound is active
    assert data["min_active_theory"] == 4


def test_readable_summary(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(LEFT, capsys)
    assert code == 0 and err == ""
    assert "duration" in out and "left_theta" in out and "fine-grid check" in out
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)


def test_gravity_and_torque_limits_options(capsys: pytest.CaptureFixture[str]) -> None:
    _, base = run_json(LEFT, capsys)
    code, data = run_json([*LEFT, "--gravity", "0", "--torque-limits", "452,2260,678"], capsys)
    assert code == 0
    assert data["gravity"] == 0.0 and data["torque_limits"] == [452.0, 2260.0, 678.0]
    assert data["duration"] < base["duration"]  # [s] no gravity, stronger elbow and wrist


BAD_INPUT = {
    "gridpoints-2": [*LEFT, "--gridpoints", "2"],
    "gridpoints-text": [*LEFT, "--gridpoints", "many"],
    "negative-force-limit": ["plan", CASE1, "--system", "pair", "--payload", "2", "--force-limit", "-5"],
    "force-limit-single-arm": [*LEFT, "--force-limit", "200"],
    "unknown-planner": [*LEFT, "--planner", "bobrow"],
    "unknown-system": ["plan", CASE1, "--system", "lft", "--payload", "2"],
    "missing-payload": ["plan", CASE1, "--system", "left"],
    "negative-payload": ["plan", CASE1, "--system", "left", "--payload", "-1"],
    "nan-payload": ["plan", CASE1, "--system", "left", "--payload", "nan"],
    "torque-limit-count": [*LEFT, "--torque-limits", "1,2"],
    "torque-limit-text": [*LEFT, "--torque-limits", "1,x,3"],
    "torque-limit-negative": [*LEFT, "--torque-limits", "1,-2,3"],
    "unknown-option": [*LEFT, "--fast"],
    "missing-file": ["plan", "no/such/path.toml", "--system", "left", "--payload", "2"],
}


@pytest.mark.parametrize("argv", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_exit_1_one_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = main([*argv, "--json"])
    except SystemExit as exc:  # argparse-level errors exit from inside main
        code = exc.code  # type: ignore[assignment]
    out, err = capsys.readouterr()
    assert code == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("torus-bench plan: error: ") and "Traceback" not in err


def test_out_writes_trajectory_and_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run" / "nested"
    code, data = run_json([*LEFT, "--out", str(out)], capsys)
    assert code == 0
    files = data["out"]
    assert set(files) == {"trajectory_npz", "trajectory_csv", "phase_plane_png", "torques_png",
                          "summary_json"}
    for f in files.values():
        assert Path(f).is_file()
    for png in ("phase_plane_png", "torques_png"):
        assert Path(files[png]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*tmp*"))  # no temp files left behind
    summary = json.loads(Path(files["summary_json"]).read_text())
    assert summary["duration"] == data["duration"] and summary["settings"]["path_file"] == CASE1

    arrays, meta = read_npz(files["trajectory_npz"])
    assert meta["duration_s"] == data["duration"]
    assert meta["settings"]["gridpoints"] == 60 and meta["settings"]["system"] == "left"
    from torus_bench.provenance import VERSIONED_PACKAGES

    assert set(meta["versions"]) == {label for _, label in VERSIONED_PACKAGES}
    assert {"torus_bench", "numpy", "pinocchio", "proxsuite", "mujoco"} <= set(meta["versions"])
    assert meta["versions"]["torus_bench"] is not None
    assert meta["versions"]["numpy"] == np.__version__
    assert arrays["tau"].shape == (59 * 11, 3) and arrays["grid_s"].shape == (60,)
    header, table, cmeta = read_csv(files["trajectory_csv"])
    assert cmeta["versions"] == meta["versions"]
    np.testing.assert_array_equal(table[:, header.index("t")], arrays["t"])
    np.testing.assert_array_equal(table[:, header.index("tau_left_psi")], arrays["tau"][:, 2])


def test_out_on_infeasible_writes_the_summary_only(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, data = run_json(["plan", CASE1, "--system", "left", "--payload", "500",
                           "--gridpoints", "40", "--out", str(tmp_path)], capsys)
    assert code == 2
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
    assert json.loads((tmp_path / "summary.json").read_text())["stuck_at"] == data["stuck_at"]


def test_trajectory_files_round_trip(tmp_path: Path) -> None:
    traj = plan(build_system("right", 1.0), load_path(CASE1), gridpoints=20)
    settings = {"note": "round trip", "gridpoints": 20}
    write_npz(traj, tmp_path / "t.npz", settings)
    write_csv(traj, tmp_path / "t.csv", settings)
    arrays, meta = read_npz(tmp_path / "t.npz")
    for name in ("t", "s", "sd", "sdd", "q", "qd", "qdd", "tau", "grip", "ratios", "grid_x"):
        np.testing.assert_array_equal(arrays[name], getattr(traj, name))
    np.testing.assert_array_equal(arrays["arm_q_right"], traj.arm_q["right"])
    assert meta["settings"] == settings
    assert meta["bounds"]["torque_limits"] == traj.bounds.torque_limits.tolist()
    header, table, _ = read_csv(tmp_path / "t.csv")
    assert header == csv_columns(traj)
    np.testing.assert_array_equal(table[:, header.index("right_phi")], traj.arm_q["right"][:, 1])
    np.testing.assert_array_equal(table[:, header.index("grip_right_m")], traj.grip[:, 2])


def test_subprocess_contract_and_no_pyplot(tmp_path: Path) -> None:
    """The installed entry point's module as a program: exit 2 + JSON on stdout; --out does not
    import matplotlib.pyplot (the plots use the Agg canvas)."""
    script = (
        "import sys\n"
        "from torus_bench.cli.main import main\n"
        f"rc = main({[*LEFT[:-1], '20', '--json', '--out', str(tmp_path)]!r})\n"
        "print('pyplot' if 'matplotlib.pyplot' in sys.modules else 'no pyplot', file=sys.stderr)\n"
        "sys.exit(rc)\n"
    )
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=False, env=env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["feasible"] is True
    assert proc.stderr.strip() == "no pyplot"
    proc = subprocess.run([sys.executable, "-m", "torus_bench.cli.main", "plan", CASE1, "--system", "left",
                           "--payload", "500", "--gridpoints", "20", "--json"],
                          capture_output=True, text=True, check=False, env=env)
    assert proc.returncode == 2 and proc.stderr == ""
    assert json.loads(proc.stdout)["feasible"] is False

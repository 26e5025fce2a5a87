"""`plan`, `payload`, `optimize` with joint limits, boundary speeds and motor models: the JSON
fields, the exit codes and one-line errors for bad inputs."""

from __future__ import annotations

import json

import pytest

from torus_bench.cli.main import main
from torus_bench.resources import repo_root

CASE1 = str(repo_root() / "validation" / "paths" / "case1.toml")
LEFT = ["plan", CASE1, "--system", "left", "--payload", "2", "--gridpoints", "60"]


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_json_reports_limits(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run([*LEFT, "--json"], capsys)
    free = json.loads(out)
    code, out, err = run([*LEFT, "--joint-velocity-limit", "5", "--joint-acceleration-limit", "inf,inf,80",
                          "--start-speed", "0.5", "--end-speed", "0.2", "--json"], capsys)
    data = json.loads(out)
    assert code == 0 and err == ""
    for key in ("max_joint_speed", "max_joint_acceleration", "start_speed", "end_speed", "motor_model"):
        assert key in data
    assert (data["start_speed"], data["end_speed"], data["motor_model"]) == (0.5, 0.2, "peak")
    assert data["max_joint_speed"] <= 5.0 * (1 + 1e-3) < free["max_joint_speed"]
    assert data["joint_acceleration_per_joint"]["left_psi"] <= 80.0 * (1 + 1e-3)
    assert data["limits"]["joint_velocity_limit"]["left_phi"] == 5.0
    assert data["limits"]["joint_acceleration_limit"]["left_theta"] is None
    assert data["duration"] > free["duration"]


def test_plan_linear_motor(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run([*LEFT, "--motor-model", "linear", "--no-load-speed", "15,20,30", "--json"], capsys)
    data = json.loads(out)
    assert code == 0 and data["motor_model"] == "linear" and data["within_limits"] is True
    assert data["motor_refinement"]["converged"] is True
    assert data["limits"]["no_load_speed"] == {"left_theta": 15.0, "left_phi": 20.0, "left_psi": 30.0}
    code, out, _ = run([*LEFT, "--motor-model", "linear"], capsys)
    assert code == 0 and "linear torque-speed envelope" in out


@pytest.mark.parametrize(("extra", "needle"), [
    (["--joint-velocity-limit", "-1"], "must be > 0"),
    (["--joint-velocity-limit", "0"], "must be > 0"),
    (["--joint-acceleration-limit", "nan"], "must be > 0"),
    (["--joint-velocity-limit", "1,2"], "2 values for 3"),
    (["--no-load-speed", "1,2,3,4", "--motor-model", "linear"], "4 values for 3"),
    (["--no-load-speed", "x"], "comma-separated numbers"),
    (["--start-speed", "-1"], "start speed"),
])
def test_bad_limit_inputs_one_line_exit_1(extra: list[str], needle: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run([*LEFT, *extra], capsys)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_start_speed_above_mvc_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run([*LEFT, "--start-speed", "100", "--json"], capsys)
    data = json.loads(out)
    assert code == 2 and data["feasible"] is False and data["stuck_at"] == 0.0
    assert "above the maximum velocity curve" in data["message"]
    code, out, err = run([*LEFT, "--start-speed", "100"], capsys)
    assert code == 2 and "above the maximum velocity curve" in out


def test_pair_list_has_six_joints(capsys: pytest.CaptureFixture[str]) -> None:
    base = ["plan", CASE1, "--system", "pair", "--payload", "20", "--gridpoints", "30"]
    code, _, err = run([*base, "--joint-velocity-limit", "1,2,3,4,5"], capsys)
    assert code == 1 and "5 values for 6" in err and "right_psi" in err


def test_payload_with_velocity_limit(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["payload", CASE1, "--system", "left", "--gridpoints", "40", "--tol", "0.5", "--quiet", "--json"]
    code, out, _ = run(argv, capsys)
    free = json.loads(out)
    code, out, _ = run([*argv, "--joint-velocity-limit", "3", "--motor-model", "linear"], capsys)
    data = json.loads(out)
    assert code == 0 and data["limits"]["motor_model"] == "linear"
    assert data["duration_at_max"] > free["duration_at_max"]
    code, _, err = run([*argv, "--joint-velocity-limit", "0"], capsys)
    assert code == 1 and "must be > 0" in err


README_LINEAR = ["plan", CASE1, "--system", "left", "--payload", "5", "--joint-velocity-limit", "3",
                 "--motor-model", "linear", "--start-speed", "0.5"]


def test_readme_linear_motor_example_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    """The README's DC-motor example plans (main refused it: its precheck judged the envelope by
    the cuts at the floor, s' <= 0.055 1/s), as it does with peak motors, and no faster."""
    durations = {}
    for model in ("linear", "peak"):
        argv = [a if a != "linear" else model for a in README_LINEAR]
        code, out, _ = run([*argv, "--json"], capsys)
        data = json.loads(out)
        assert code == 0 and data["within_limits"] is True and data["start_speed"] == 0.5
        durations[model] = data["duration"]
    assert durations["peak"] * (1 - 1e-6) <= durations["linear"] <= 1.05 * durations["peak"]


@pytest.mark.parametrize(("which", "outside", "cap"), [("start", 16.5, "16.1422"), ("end", 27.0, "26.1934")])
def test_boundary_speed_above_the_true_envelope_exit_2(which: str, outside: float, cap: str,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """Case 1, left, 5 kg, DC motors (no joint limits): the envelope's MVC at the start is
    s' = 16.1422 1/s and at the end 26.1934 (tests/planning/test_linear_boundary_speeds.py
    checks such caps against an independent reference). 2% above: exit 2 with the message
    naming that cap; 10% below the start's: it plans; peak motors plan 2% above it."""
    base = ["plan", CASE1, "--system", "left", "--payload", "5", "--gridpoints", "200",
            "--motor-model", "linear"]
    code, out, _ = run([*base, f"--{which}-speed", str(outside)], capsys)
    assert code == 2 and f"{which} speed s' = {outside:g} 1/s is above the maximum velocity curve" in out
    assert f"(s' <= {cap} 1/s)" in out
    if which == "start":
        code, out, _ = run([*base, "--start-speed", "14.5"], capsys)
        assert code == 0 and "duration" in out
        code, out, _ = run([*base[:-1], "peak", "--start-speed", str(outside)], capsys)
        assert code == 0 and "duration" in out

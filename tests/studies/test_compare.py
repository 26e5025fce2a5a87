"""torus-bench compare: the JSON contract (one row per problem and planner, files in --out),
agreement of the three planners on a small suite, and a verdict that can fail: a planner
whose profile is slowed down, a feasibility split, a limit violation, a planner error."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.paths.files import load_path
from torus_bench.paths.suite import load_suite
from torus_bench.planning import pipeline as planning
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.planners.base import PhaseProfile, Planner
from torus_bench.studies.compare import (
    Row,
    check_rows,
    duration_tolerance,
    suite_problems,
    with_relative_differences,
)

ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "validation" / "paths" / "case1.toml"
N = 100  # coarse grid: seconds, not minutes

SUITE = f"""
name = "mini"
description = "case 1 on one arm and the pair, and a payload no arm can lift"

[[case]]
path = "{CASE1.as_posix()}"
payloads_kg = {{ left = 2.0, pair = 20.0 }}

[[case]]
name = "heavy"
path = "{CASE1.as_posix()}"
payloads_kg = {{ left = 500.0 }}
"""


@pytest.fixture
def suite_file(tmp_path: Path) -> Path:
    f = tmp_path / "mini.toml"
    f.write_text(SUITE, encoding="utf-8")
    return f


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["compare", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_compare_json_one_row_per_problem_and_planner(suite_file: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "out"
    code, out, err = run_cli(["--suite", str(suite_file), "--gridpoints", str(N), "--repeats", "1",
                              "--json", "--out", str(out_dir)], capsys)
    assert code == 0, err
    data = json.loads(out)
    from torus_bench.studies.compare import DEFAULT_PLANNERS

    planners = list(DEFAULT_PLANNERS)  # ra, ni, toppra (+ copp when copp-py is installed)
    assert planners[:3] == ["ra", "ni", "toppra"]
    assert data["planners"] == planners and data["gridpoints"] == N and data["agree"] is True
    assert data["disagreements"] == []
    problems = ["case1 left", "case1 pair", "heavy left"]
    assert data["problems"] == len(problems)
    pairs = [(r["problem"], r["planner"]) for r in data["rows"]]
    assert sorted(pairs) == sorted((p, q) for p in problems for q in planners)  # each exactly once

    by = {(r["problem"], r["planner"]): r for r in data["rows"]}
    for problem in ("case1 left", "case1 pair"):
        rows = [by[problem, p] for p in planners]
        assert all(r["status"] == "feasible" for r in rows)
        durations = np.array([r["duration_s"] for r in rows])
        assert np.ptp(durations) / durations.min() < 1e-4  # the identical problem, three planners
        assert min(r["rel_diff"] for r in rows) == 0.0
        for r in rows:
            assert r["rel_diff"] == pytest.approx((r["duration_s"] - durations.min()) / durations.min())
            assert r["max_ratio"] <= 1.0 + data["limit_tolerance"]
            assert 0.9 < r["max_torque_ratio"] <= r["max_ratio"]  # time-optimal: some motor at its limit
            assert 0.0 < r["saturated_fraction"] <= 1.0
            assert r["solve_time_s"] > 0 and len(r["solve_times_s"]) == 1
            assert r["solve_time_s"] == pytest.approx(r["dynamics_time_s"] + r["planner_time_s"])
    s_end = float(load_path(CASE1).grid(2)[-1])
    for p in planners:  # infeasible is an answer, the same from every planner
        r = by["heavy left", p]
        assert r["status"] == "infeasible" and r["duration_s"] is None
        assert 0.0 <= r["stuck_at"] <= s_end and r["blocking_bounds"]

    files = data["out"]
    assert set(files) == {"json", "csv", "markdown", "png"}
    assert json.loads(Path(files["json"]).read_text())["rows"] == data["rows"]
    with open(files["csv"], newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(data["rows"])
    assert {(r["problem"], r["planner"]) for r in table} == set(pairs)
    md = Path(files["markdown"]).read_text()
    assert md.count("\n| ") == 1 + len(data["rows"]) and "agree:" in md
    assert Path(files["png"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(Path(f).name for f in files.values())
    assert "compare [" in err  # the progress bar ran on stderr


class SlowedPlanner(Planner):
    """A planner's profile with s'^2 scaled by `factor` < 1: still within every bound (a convex
    combination with rest), but slower by 1/sqrt(factor)."""

    def __init__(self, inner: Planner, factor: float) -> None:
        super().__init__(inner.solver)
        self.inner, self.factor, self.name = inner, factor, inner.name

    def plan(self, pd, rows) -> PhaseProfile:  # type: ignore[no-untyped-def]
        p = self.inner.plan(pd, rows)
        return PhaseProfile(p.planner, p.s, p.x * self.factor, p.u * self.factor, None, dict(p.info))


def test_compare_fails_when_one_planner_is_slower(suite_file: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    real = planning.get_planner

    def get_planner(name: str, solver=None) -> Planner:  # type: ignore[no-untyped-def]
        chosen = real(name, solver)
        return SlowedPlanner(chosen, 0.9) if name == "ni" else chosen

    monkeypatch.setattr(planning, "get_planner", get_planner)
    code, out, err = run_cli(["--suite", str(suite_file), "--planners", "ra,ni", "--gridpoints",
                              str(N), "--repeats", "1", "--json", "--quiet"], capsys)
    assert code == 3
    data = json.loads(out)
    assert data["agree"] is False
    found = {(d["problem"], d["kind"]) for d in data["disagreements"]}
    assert found == {("case1 left", "duration"), ("case1 pair", "duration")}  # no limit broken
    assert all("ni:" in d["detail"] for d in data["disagreements"])
    by = {(r["problem"], r["planner"]): r for r in data["rows"]}
    assert by["case1 left", "ni"]["rel_diff"] == pytest.approx(1 / math.sqrt(0.9) - 1, rel=1e-3)
    assert by["case1 left", "ra"]["rel_diff"] == 0.0
    assert "disagreement" in err and "compare [" not in err  # --quiet: no progress bar


def _row(planner: str, status: str = "feasible", duration: float | None = 1.0,
         max_ratio: float | None = 1.0, **kw: object) -> Row:
    return Row(case="c", system="left", payload_kg=1.0, force_limit_n=None, planner=planner,
               gridpoints=500, status=status, duration_s=duration if status == "feasible" else None,
               max_ratio=max_ratio if status == "feasible" else None, **kw)  # type: ignore[arg-type]


def test_check_rows_verdicts() -> None:
    tol = duration_tolerance(500)
    assert tol == 0.005 and duration_tolerance(1000) == 0.005 and duration_tolerance(100) == 0.025
    agree = [_row("ra", duration=1.0), _row("ni", duration=1.004), _row("toppra", duration=1.0)]
    assert check_rows(agree, tol) == []
    assert [r.rel_diff for r in with_relative_differences(agree)] == pytest.approx([0, 0.004, 0])
    slow = [_row("ra", duration=1.0), _row("ni", duration=1.006)]
    assert [(d.kind, d.problem) for d in check_rows(slow, tol)] == [("duration", "c left")]
    over = [_row("ra", max_ratio=1.0011), _row("ni", max_ratio=1.0009)]
    assert [d.kind for d in check_rows(over, tol)] == ["limit"]
    assert "ra:" in check_rows(over, tol)[0].detail
    split = [_row("ra"), _row("ni", "infeasible", stuck_at=0.4)]
    assert [d.kind for d in check_rows(split, tol)] == ["feasibility"]
    both = [_row("ra", "infeasible", stuck_at=0.4), _row("ni", "infeasible", stuck_at=0.41)]
    assert check_rows(both, tol) == []  # agreeing on infeasibility is agreement
    failed = [_row("ra"), _row("ni", "error", message="SolverError: boom")]
    assert [d.kind for d in check_rows(failed, tol)] == ["error"]
    other = [_row("ra", duration=1.0), replace(_row("ni", duration=2.0), case="d")]
    assert check_rows(other, tol) == []  # durations are compared within a problem only


def test_suite_problems_include_the_force_limited_pair() -> None:
    labels = [p.label for p in suite_problems(load_suite("paper"))]
    assert labels[:4] == ["case1 left", "case1 right", "case1 pair", "case1 pair F<=200N"]
    assert len(labels) == 3 * 3 + 1 and len(set(labels)) == len(labels)


@pytest.mark.parametrize("args", [
    ["--planners", "ra,xyz"],
    ["--planners", "ra,ra"],
    ["--gridpoints", "2"],
    ["--gridpoints", "many"],
    ["--repeats", "0"],
    ["--suite", "no_such_suite"],
    ["--frobnicate"],
])
def test_compare_bad_input_one_line_exit_1(args: list[str], suite_file: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    argv = args if "--suite" in args else ["--suite", str(suite_file), *args]
    try:
        code = main(["compare", "--quiet", *argv])
    except SystemExit as exc:  # argparse errors exit from inside the parser
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and "error" in err


OPTIONS_SUITE = f"""
name = "options"

[[case]]
name = "free"
path = "{CASE1.as_posix()}"
payloads_kg = {{ left = 2.0 }}

[[case]]
name = "slow"
path = "{CASE1.as_posix()}"
payloads_kg = {{ left = 2.0 }}
[case.limits]
joint_velocity_rad_s = 6.0

[[case]]
name = "held"
path = "{CASE1.as_posix()}"
payloads_kg = {{ pair = 20.0 }}
force_limit_n = 200.0
force_limited_payload_kg = 5.0
grip = "cone"
friction = 0.5
"""


@pytest.fixture
def options_suite(tmp_path: Path) -> Path:
    f = tmp_path / "options.toml"
    f.write_text(OPTIONS_SUITE, encoding="utf-8")
    return f


def test_case_limits_and_grip_are_the_problem_of_every_planner(options_suite: Path) -> None:
    from torus_bench.studies.compare import row_dict, run_compare

    comp = run_compare(load_suite(options_suite), gridpoints=N, repeats=1)
    data = {"rows": [row_dict(r) for r in comp.rows]}
    # The planners agree on every problem (feasibility, durations). The cone's rows overshoot
    # on the fine grid by a discretisation error of the coarse grid (1.5% at N = 100, 0.17% at
    # N = 300, like 1/N^2), the same for every planner: only those are flagged at this N.
    assert {(d.problem, d.kind) for d in comp.disagreements} <= {("held pair F<=200N cone mu=0.5", "limit")}
    by = {(r["problem"], r["planner"]): r for r in data["rows"]}
    assert {p for p, _ in by} == {"free left", "slow left", "held pair", "held pair F<=200N cone mu=0.5"}
    for planner in ("ra", "ni", "toppra"):
        free, slow = by["free left", planner], by["slow left", planner]
        held = by["held pair F<=200N cone mu=0.5", planner]
        # the speed limit binds (the free plan's peak joint speed is ~10.3 rad/s): slower
        assert slow["duration_s"] > 1.1 * free["duration_s"]
        assert slow["limits"]["joint_velocity"] == 6.0 and free["limits"] is None
        assert (held["grip"], held["friction"], held["force_limit_n"]) == ("cone", 0.5, 200.0)
        assert held["status"] == "feasible" and by["held pair", planner]["grip"] == "world"
        assert held["max_ratio"] < 1.02
    cone = np.array([by["held pair F<=200N cone mu=0.5", p]["duration_s"] for p in ("ra", "ni", "toppra")])
    assert np.ptp(cone) / cone.min() < 5e-3
    # the same problem as a single plan
    from torus_bench.model.system import build_system

    traj = planning.plan(build_system("pair", 5.0), load_path(CASE1),
                         Bounds.for_system(build_system("pair", 5.0), 200.0, grip="cone", friction=0.5),
                         gridpoints=N)
    assert by["held pair F<=200N cone mu=0.5", "ra"]["duration_s"] == pytest.approx(traj.duration, rel=1e-9)


def test_cli_options_override_every_case(options_suite: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["--suite", str(options_suite), "--gridpoints", str(N), "--repeats", "1",
                              "--planners", "ra", "--json", "--quiet", "--grip", "bar",
                              "--joint-velocity-limit", "6", "--start-speed", "0.2"], capsys)
    assert code == 0, err
    rows = {r["problem"]: r for r in json.loads(out)["rows"]}
    assert set(rows) == {"free left", "slow left", "held pair", "held pair F<=200N bar"}
    for r in rows.values():
        assert r["limits"]["joint_velocity"] == 6.0 and r["limits"]["start_speed"] == 0.2
    held = rows["held pair F<=200N bar"]
    assert held["grip"] == "bar" and held["friction"] is None  # the case's friction went with its cone
    assert rows["free left"]["duration_s"] == pytest.approx(rows["slow left"]["duration_s"], rel=1e-12)


@pytest.mark.parametrize(("args", "message"), [
    (["--friction", "0.5", "--grip", "world"], "applies to the 'cone'"),
    (["--grip", "cone", "--friction", "-1"], "friction must be"),
    (["--joint-velocity-limit", "1,2"], "2 values for 3 entries"),
    (["--start-speed", "-1"], "start speed must be"),
])
def test_compare_bad_overrides_one_line_exit_1(args: list[str], message: str, options_suite: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--quiet", "--suite", str(options_suite), "--gridpoints", "20", *args])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1 and message in err, err


def test_grip_options_need_a_force_limited_case(suite_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["compare", "--quiet", "--suite", str(suite_file), "--grip", "bar"])
    out, err = capsys.readouterr()
    assert code == 1 and "has none (force_limit_n)" in err

"""Path optimisation: never slower than the initial path, the end poses kept, unusable
candidates penalised (not raised), and the written path file re-plans to the reported
duration."""

from __future__ import annotations

import json

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.errors import InfeasibleError, UnknownChoiceError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path, path_to_toml
from torus_bench.paths.files import load_path as load_file
from torus_bench.paths.path import BSplinePath
from torus_bench.planning.pipeline import solve
from torus_bench.report.paths import write_path_file
from torus_bench.resources import repo_root
from torus_bench.studies.optimize import BOUND, optimize_path, replan

CASE1 = repo_root() / "validation" / "paths" / "case1.toml"
N = 40


@pytest.fixture(scope="module")
def case1() -> BSplinePath:
    return load_path(CASE1)


@pytest.fixture(scope="module")
def result(case1: BSplinePath):  # noqa: ANN201
    return optimize_path(build_system("left", 10.0), case1, planner="ra", gridpoints=N, budget=25)


def test_never_slower_and_end_poses_fixed(result, case1: BSplinePath) -> None:  # noqa: ANN001
    assert result.duration <= result.initial_duration
    assert result.evaluations <= 25
    assert np.array_equal(result.path.control_points[[0, -1]], case1.control_points[[0, -1]])
    assert result.best_history[0] == result.initial_duration
    assert np.all(np.diff(result.best_history) <= 0)  # best so far never gets worse
    system = build_system("left", 10.0)
    assert result.initial_duration == pytest.approx(solve(system, case1, gridpoints=N).duration,
                                                    rel=1e-12)


def test_path_file_replans_to_reported_duration(result, tmp_path) -> None:  # noqa: ANN001
    file = tmp_path / "opt.toml"
    write_path_file(result.path, file)
    back = load_file(file)
    assert np.array_equal(back.control_points, result.path.control_points)
    system = build_system("left", 10.0)
    assert solve(system, back, gridpoints=N).duration == pytest.approx(result.duration, rel=1e-9)
    assert replan(result).duration == pytest.approx(result.duration, rel=1e-9)


def test_improves_the_pair_with_toppra_and_compares_methods(case1: BSplinePath) -> None:
    for method in ("nelder-mead", "powell", "l-bfgs-b"):
        res = optimize_path(build_system("pair", 100.0), case1, planner="toppra", gridpoints=N, budget=20,
                            method=method)
        assert res.duration <= res.initial_duration
        assert res.method == method
    assert res.reduction >= 0.0


def test_unreachable_candidates_are_penalised_not_raised(case1: BSplinePath,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """With 1 m per unit, most moves leave the workspace or hit a singularity: penalised."""
    import torus_bench.studies.optimize as opt

    monkeypatch.setattr(opt, "SCALE", np.array([1.0, 1.0, 1.0]))
    res = optimize_path(build_system("right", 5.0), case1, planner="ra", gridpoints=N, budget=15,
                        method="nelder-mead")
    assert res.rejected > 0
    assert res.duration <= res.initial_duration
    assert BOUND > 0


def test_infeasible_initial_path_raises(case1: BSplinePath) -> None:
    with pytest.raises(InfeasibleError):
        optimize_path(build_system("left", 30.0), case1, planner="ra", gridpoints=N, budget=5)


def test_unknown_method(case1: BSplinePath) -> None:
    with pytest.raises(UnknownChoiceError, match="nelder-mead"):
        optimize_path(build_system("left", 1.0), case1, method="dfp")


def test_toml_round_trip_is_exact(case1: BSplinePath) -> None:
    from torus_bench.paths.files import parse_path

    odd = BSplinePath(case1.control_points + 1e-13 * np.pi, 3, name='a "quoted" name',
                      description="line\nbreak", elbow={"left": -1})
    back = parse_path(path_to_toml(odd, comment="two\nlines"))
    assert np.array_equal(back.control_points, odd.control_points)
    assert back.name == odd.name and back.description == odd.description
    assert dict(back.elbow) == {"left": -1}


def test_cli_out_and_json(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # noqa: ANN001
    out = tmp_path / "run"
    rc = main(["optimize", str(CASE1), "--system", "pair", "--payload", "100", "--gridpoints",
               str(N), "--budget", "12", "--json", "--out", str(out), "--quiet"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["duration"] <= d["initial_duration"]
    assert d["reduction_percent"] >= 0
    for r in d["replans"]:
        assert r["duration"] == pytest.approx(d["duration"], rel=1e-6)
    for name in ("optimised.toml", "paths.png", "summary.json"):
        assert (out / name).is_file()
    rc = main(["plan", str(out / "optimised.toml"), "--system", "pair", "--payload", "100",
               "--gridpoints", str(N), "--planner", d["planner"], "--json"])
    planned = json.loads(capsys.readouterr().out)
    assert planned["duration"] == pytest.approx(d["duration"], rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["--payload", "-1"], ["--payload", "1", "--method", "dfp"], ["--payload", "1", "--budget", "0"],
    ["--payload", "1", "--system", "left", "--force-limit", "10"], ["--payload", "x"],
])
def test_cli_bad_input(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["optimize", str(CASE1), *argv, "--quiet"]))
    assert exc.value.code == 1
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_infeasible_initial(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["optimize", str(CASE1), "--system", "left", "--payload", "30", "--gridpoints",
               str(N), "--json", "--quiet", "--planner", "ra"])
    assert rc == 2
    assert json.loads(capsys.readouterr().out)["feasible"] is False

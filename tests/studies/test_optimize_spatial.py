"""Path optimisation on the URDF systems (issue 22, item 7): the pair's object path (interior
positions) and one Panda's joint path (interior rows), each objective a checked plan.

Known answers: the start is plan_spatial's duration of the given path; the best is no slower,
its plan passes the fine-grid check, the moved points stay in the box and the ends and the
rotations stay; the written file plans to the same duration. Small grids and budgets (N = 60,
8 plans: ~15 s for the pair, < 1 s for the Panda once the kernels are compiled)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.errors import InfeasibleError, LimitError, PathError, UnknownChoiceError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.spatial import plan_spatial
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.resources import repo_root
from torus_bench.studies import optimize_spatial
from torus_bench.studies.optimize_spatial import (
    BOX_M,
    BOX_RAD,
    optimize_spatial_path,
    replan_spatial,
)

N, BUDGET = 60, 8
SPATIAL = repo_root() / "validation" / "paths" / "spatial"
LIFT, REACH = SPATIAL / "lift.toml", SPATIAL / "panda_reach.toml"


@pytest.fixture(scope="module")
def pair() -> tuple:
    system = build_spatial_system("panda-pair", 1.0)
    path = load_spatial_path(LIFT, system)
    return system, path, optimize_spatial_path(system, path, gridpoints=N, budget=BUDGET)


@pytest.fixture(scope="module")
def panda() -> tuple:
    system = build_spatial_system("panda", 1.0)
    path = load_spatial_path(REACH, system)
    return system, path, optimize_spatial_path(system, path, gridpoints=N, budget=BUDGET)


@pytest.mark.parametrize("case", ["pair", "panda"])
def test_best_is_no_slower_feasible_and_checked(case: str, request: pytest.FixtureRequest) -> None:
    system, path, res = request.getfixturevalue(case)
    start = plan_spatial(system, path, gridpoints=N)
    # the first plan is the given path's: the same numbers up to round-off (the pair's lifted
    # LPs and IK on a rebuilt path object differed in the 16th digit)
    assert res.initial_duration == pytest.approx(start.duration, rel=1e-12)
    assert res.duration <= res.initial_duration and res.evaluations == BUDGET
    assert res.plan is not None and res.plan.duration == res.duration
    assert res.max_ratio <= 1.0 + CHECK_TOL and res.plan.fine == 10
    again = replan_spatial(res, system)  # from the file text, re-read and re-checked
    assert again.duration == pytest.approx(res.duration, rel=1e-12)
    assert again.max_ratio <= 1.0 + CHECK_TOL
    assert len(res.best_history) == BUDGET and res.best_history[-1] == res.duration
    assert list(res.best_history) == sorted(res.best_history, reverse=True)


def test_pair_moves_interior_positions_within_the_box(pair: tuple) -> None:
    _, path, res = pair
    assert isinstance(res.path, ObjectPath) and res.box == BOX_M
    moved = res.path.positions - path.positions
    assert (moved[[0, -1]] == 0).all() and (res.path.rotations == path.rotations).all()
    assert np.abs(moved).max() <= BOX_M + 1e-15
    assert res.duration < res.initial_duration  # lift at N = 60: 0.5802 s -> 0.5773 s measured
    assert np.abs(moved).max() > 0


def test_panda_moves_interior_joint_rows_within_the_box(panda: tuple) -> None:
    _, path, res = panda
    assert isinstance(res.path, JointPath) and res.box == BOX_RAD
    moved = res.path.control_points - path.control_points
    assert (moved[[0, -1]] == 0).all() and np.abs(moved).max() <= BOX_RAD + 1e-15


def test_unreachable_candidates_are_counted_and_never_chosen(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every candidate after the start refused by the reachability check: the start is kept."""
    system = build_spatial_system("panda", 1.0)
    path = load_spatial_path(REACH, system)
    real, calls = optimize_spatial.check_spatial_path, []

    def refuse_moved(cand: JointPath, sysm: object) -> None:
        calls.append(cand)
        if len(calls) > 1:
            raise PathError("out of reach (test)", s=0.5, arm="arm")
        real(cand, sysm)

    monkeypatch.setattr(optimize_spatial, "check_spatial_path", refuse_moved)
    res = optimize_spatial_path(system, path, gridpoints=N, budget=5)
    assert res.unreachable == 4 and res.infeasible == 0 and res.evaluations == 5
    assert res.duration == res.initial_duration
    assert (res.path.control_points == path.control_points).all()


def test_bad_inputs_are_typed_errors() -> None:
    panda = build_spatial_system("panda", 1.0)
    reach = load_spatial_path(REACH, panda)
    with pytest.raises(InfeasibleError, match="initial path cannot carry the payload"):
        optimize_spatial_path(panda.with_payload(200.0), reach, gridpoints=N, budget=3)
    with pytest.raises(LimitError, match="budget must be an integer >= 1"):
        optimize_spatial_path(panda, reach, gridpoints=N, budget=0)
    with pytest.raises(UnknownChoiceError, match="nelder-mead"):
        optimize_spatial_path(panda, reach, gridpoints=N, method="simplex")
    with pytest.raises(LimitError, match="optimises object paths"):
        optimize_spatial_path(build_spatial_system("panda-pair"), reach, gridpoints=N)
    far = JointPath(reach.control_points + np.array([3.0, 0, 0, 0, 0, 0, 0]), 3, name="far")
    with pytest.raises(PathError, match="panda_joint1"):  # the start is out of range: bad input
        optimize_spatial_path(panda, far, gridpoints=N, budget=3)


def test_cli_optimizes_a_joint_path_and_writes_its_file(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(["optimize", str(REACH), "--system", "panda", "--payload", "1", "--gridpoints",
                 str(N), "--budget", "6", "--out", str(out), "--json", "--quiet"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["feasible"] and d["duration"] <= d["initial_duration"]
    assert d["replanned_duration"] == pytest.approx(d["duration"], rel=1e-12)
    assert d["kind"] == "joint" and d["box"] == BOX_RAD and d["evaluations"] == 6
    system = build_spatial_system("panda", 1.0)
    back = load_spatial_path(out / "optimised.toml", system)  # a file plan accepts, checked
    assert back.name == "panda_reach-optimised"
    assert plan_spatial(system, back, gridpoints=N).duration == pytest.approx(d["duration"], rel=1e-12)
    assert json.loads((out / "summary.json").read_text())["duration"] == d["duration"]
    assert main(["optimize", str(REACH), "--system", "panda", "--payload", "200", "--gridpoints",
                 str(N), "--budget", "3", "--quiet"]) == 2

"""planning/prechecks: the limits before planning, and the end-pose check (exact: it never
rejects a problem the planners would solve, and it rejects the hopeless ones at once)."""

from __future__ import annotations

import time

import pytest

from torus_bench.errors import InfeasibleError, LimitError, PayloadError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.pipeline import plan
from torus_bench.planning.planners.base import get_planner
from torus_bench.planning.prechecks import (
    ENDS_MARGIN,
    MAX_GRIDPOINTS,
    MAX_PAYLOAD_KG,
    check_ends,
    check_problem,
    end_ratios,
)
from torus_bench.planning.problem import Bounds, path_dynamics
from torus_bench.planning.segments import segment_rows
from torus_bench.resources import repo_root


def _problem(system_name: str, payload: float, n: int = 200):
    path = load_path(repo_root() / "validation" / "paths" / "case1.toml")
    system = build_system(system_name, payload)
    bounds = Bounds.for_system(system, None)
    pd = path_dynamics(system, path, path.grid(n), bounds)
    return pd, segment_rows(pd)


@pytest.mark.parametrize("system_name", ["left", "pair"])
def test_end_check_agrees_with_the_planner(system_name: str) -> None:
    solver = LPSolver()
    pd, rows = _problem(system_name, 1.0)
    ratios, _ = end_ratios(pd, rows, solver)
    assert ratios.max() <= 1.0  # a payload the planners carry passes
    check_ends(pd, rows, "ra", solver)
    pd, rows = _problem(system_name, 1e3)
    ratios, _ = end_ratios(pd, rows, solver)
    print(f"{system_name} at 1000 kg: end ratios {ratios}")
    assert ratios.max() > 1.0 + ENDS_MARGIN
    with pytest.raises(InfeasibleError) as exc:
        check_ends(pd, rows, "ra", solver)
    assert exc.value.s_star in (pd.s[0], pd.s[-1]) and exc.value.bounds
    with pytest.raises(InfeasibleError):  # the planner alone says the same
        get_planner("ra", solver).plan(pd, rows)


def test_hopeless_payload_is_infeasible_at_once() -> None:
    path = load_path(repo_root() / "validation" / "paths" / "case1.toml")
    t0 = time.perf_counter()
    with pytest.raises(InfeasibleError, match="start pose cannot be held"):
        plan(build_system("pair", MAX_PAYLOAD_KG), path)
    # a plan at N = 300 takes seconds; the precheck refuses in ~0.1 s (30 s: load, not a benchmark)
    assert time.perf_counter() - t0 < 30.0


def test_limits_before_planning() -> None:
    with pytest.raises(LimitError, match="at most 50000 grid points"):
        check_problem(build_system("left", 1.0), MAX_GRIDPOINTS + 1)
    check_problem(build_system("left", 1.0), MAX_GRIDPOINTS)
    with pytest.raises(PayloadError) as exc:
        check_problem(build_system("left", 2 * MAX_PAYLOAD_KG), 100)
    assert exc.value.maximum == MAX_PAYLOAD_KG
    with pytest.raises(LimitError, match="at least one torque limit must be <="):
        check_problem(build_system("left", 1.0, torque_limits=[1e6, 1e6, 1e6]), 100)
    check_problem(build_system("left", 1.0, torque_limits=[1e6, 1.0, 1.0]), 100)
    with pytest.raises(LimitError, match="bounds must be >="):
        check_problem(build_system("pair", 1.0), 100, Bounds.for_system("pair", 1e-9))

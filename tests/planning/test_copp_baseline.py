"""The copp baseline (copp-py's TOPP2-RA): the same durations as `ra` and `toppra` on the paper and
bench paths, the interpolation rows (both segment ends) held, failures as InfeasibleError, and a
clear error when copp-py is not installed."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import System, build_system
from torus_bench.paths.path import WorkpiecePath
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import Solution, check_feasible, solve
from torus_bench.planning.projection import polygons

pytest.importorskip("copp_py")

N = 500
PLANNERS = ("ra", "toppra", "copp")
SYSTEMS = ("left", "right", "pair", "pair-F")
CASES = [(suite, case.name) for suite in ("paper", "bench") for case in load_suite(suite).cases]
FORCE_LIMIT = 200.0  # [N] pair-F: the pair with this grip-force bound
PAIR_F_PAYLOAD = 5.0  # [kg] pair-F where the case names no force-limited payload


def problem(suite: str, case_name: str, system: str) -> tuple[System, WorkpiecePath, float | None]:
    case = load_suite(suite).case(case_name)
    if system == "pair-F":
        payload = case.force_limited_payload_kg or PAIR_F_PAYLOAD
        return build_system("pair", payload), case.load_path(), FORCE_LIMIT
    return build_system(system, case.payloads_kg[system]), case.load_path(), None


@pytest.fixture(scope="module")
def solutions() -> dict[tuple[str, str], dict[str, Solution]]:
    out = {}
    for suite, case_name in CASES:
        for system in SYSTEMS:
            sysm, path, force_limit = problem(suite, case_name, system)
            out[case_name, system] = {p: solve(sysm, path, Bounds.for_system(sysm, force_limit),
                                               planner=p, gridpoints=N) for p in PLANNERS}
    return out


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize(("suite", "case_name"), CASES)
def test_copp_duration_agrees_with_ra_and_toppra(suite: str, case_name: str, system: str,
                                                 solutions: dict) -> None:
    sols = solutions[case_name, system]
    t = {p: sols[p].duration for p in PLANNERS}
    # ra shrinks each controllable set by 1e-7 (N times): it is slower by ~1e-6
    assert abs(t["copp"] - t["ra"]) <= 1e-5 * t["ra"]
    # toppra solves the identical polygon problem: the same duration to its tolerances
    assert abs(t["copp"] - t["toppra"]) <= 1e-6 * t["toppra"]
    prof = sols["copp"].profile
    assert prof.planner == "copp" and prof.x[0] == 0.0 and prof.x[-1] == 0.0
    assert np.all(prof.x >= 0.0)
    np.testing.assert_array_equal(prof.s, sols["copp"].dynamics.s)
    np.testing.assert_allclose(prof.x, sols["toppra"].profile.x, rtol=0,
                               atol=1e-5 * sols["toppra"].profile.x.max())


def _segment_violation(sol: Solution) -> float:
    """Largest excess (fraction of a bound) of the polygon rows at both ends of every segment,
    with the segment's own u: the Interpolation rows."""
    poly = polygons(sol.dynamics)
    x, u = sol.profile.x, sol.profile.u
    ends = []
    for F, g, xe in ((poly.F[:-1], poly.g[:-1], x[:-1]), (poly.F[1:], poly.g[1:], x[1:])):
        ends.append(np.max(np.einsum("nmc,nc->nm", F, np.stack([u, xe], axis=1)) - g))
    return float(max(ends))


@pytest.mark.parametrize("system", SYSTEMS)
def test_copp_holds_the_rows_at_both_segment_ends(system: str, solutions: dict) -> None:
    """copp is not collocation: its profile meets the rows at s_i+1 with u_i as well (collocation
    on the same grid breaks them by ~1% at N = 500 and is ~0.1% faster)."""
    sol = solutions["case1", system]["copp"]
    assert _segment_violation(sol) <= 1e-9


@pytest.mark.parametrize(("name", "payload", "force_limit"), [("left", 60.0, None), ("pair", 5.0, 20.0)])
def test_infeasible_raises_like_ra(name: str, payload: float, force_limit: float | None) -> None:
    path = load_suite("paper").case("case1").load_path()
    system = build_system(name, payload)
    errors = {}
    for planner in ("copp", "ra"):
        with pytest.raises(InfeasibleError) as info:
            solve(system, path, Bounds.for_system(system, force_limit), planner=planner, gridpoints=200)
        errors[planner] = info.value
    err = errors["copp"]
    assert err.planner == "copp" and "copp" in str(err)
    assert err.s_star == pytest.approx(errors["ra"].s_star, abs=0.02)
    assert err.bounds
    with pytest.raises(InfeasibleError) as quick:
        check_feasible(system, path, Bounds.for_system(system, force_limit), planner="copp",
                       gridpoints=200, locate=False)
    assert quick.value.planner == "copp" and not quick.value.bounds


def test_check_feasible_passes_where_plan_succeeds() -> None:
    path = load_suite("paper").case("case1").load_path()
    check_feasible(build_system("pair", 9.0), path,
                   Bounds.for_system(build_system("pair", 9.0), FORCE_LIMIT), planner="copp",
                   gridpoints=200)


def test_failure_index() -> None:
    from torus_bench.planning.planners.copp_baseline import failure_index

    assert failure_index("The reachable set is empty at index 198 during the backward pass", 200) == 198
    assert failure_index("empty at k = 12 (idx_s = 17) during the backward pass", 200) == 17
    assert failure_index("empty at idx_s = 199", 200) == 198  # a segment index
    assert failure_index("something else", 200) == 0


def test_missing_package_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    from torus_bench.errors import TorusBenchError
    from torus_bench.planning.planners.base import get_planner

    monkeypatch.setitem(sys.modules, "copp_py", None)  # import copp_py -> ModuleNotFoundError
    monkeypatch.delitem(sys.modules, "torus_bench.planning.planners.copp_baseline", raising=False)
    with pytest.raises(TorusBenchError, match="copp-py") as info:
        get_planner("copp")
    assert isinstance(info.value, ImportError)
    assert "pip install" in str(info.value)

"""The compiled kernels (torus_bench.planning.kernels) against the ProxSuite-driven passes they replace,
and their 2-variable LP against scipy's HiGHS.

`ra` and `ni` with lp="kernel" (the default) and lp="proxsuite" must give the same profile
(durations within 1e-6 relative) and the same verdict on every path of the suites, for each
system, at N = 100 and 500. Measured: within 4.5e-8 (the ProxSuite answers are optimal to
its gap tolerance only; the kernel's match HiGHS).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import InfeasibleError, UnknownChoiceError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.suite import load_suite
from torus_bench.planning import kernels
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.pipeline import check_feasible, solve
from torus_bench.planning.planners.base import X_CAP, get_planner
from torus_bench.planning.problem import Bounds, PathDynamics, path_dynamics
from torus_bench.planning.segments import SegmentRows, segment_rows
from torus_bench.planning.trajectory import segment_times
from torus_bench.resources import repo_root
from torus_bench.studies.payload import static_capacity

REL = 1e-6  # relative difference of the durations
SETUPS = [("left", 2.0, None), ("right", 2.0, None), ("pair", 20.0, None), ("pair", 5.0, 200.0)]
CASES = [(suite, case.name) for suite in ("paper", "bench") for case in load_suite(suite).cases]
CASE1 = repo_root() / "validation" / "paths" / "case1.toml"


@pytest.fixture(scope="module")
def problems() -> dict[tuple[object, ...], tuple[PathDynamics, SegmentRows]]:
    """Path dynamics and segment rows, built once per (path, system, N) for both engines."""
    return {}


def _problem(cache: dict, suite: str, case: str, system: str, payload: float,
             force_limit: float | None, n: int) -> tuple[PathDynamics, SegmentRows]:
    key = (suite, case, system, payload, force_limit, n)
    if key not in cache:
        path = load_suite(suite).case(case).load_path()
        sysm = build_system(system, payload)
        pd = path_dynamics(sysm, path, path.grid(n), Bounds.for_system(sysm, force_limit), None)
        cache[key] = (pd, segment_rows(pd))
    return cache[key]


def _duration(planner: str, lp: str, pd: PathDynamics, rows: SegmentRows) -> float | str:
    chosen = get_planner(planner, lp=lp)
    chosen.locate = False
    try:
        prof = chosen.plan(pd, rows)
    except InfeasibleError as exc:
        return f"infeasible at s = {exc.s_star}"
    assert prof.x[0] == 0.0 and prof.x[-1] == 0.0
    return float(np.sum(segment_times(prof.s, prof.x)))


@pytest.mark.parametrize("n", [100, 500])
@pytest.mark.parametrize(("suite", "case"), CASES)
@pytest.mark.parametrize(("system", "payload", "force_limit"), SETUPS)
@pytest.mark.parametrize("planner", ["ra", "ni"])
def test_kernel_matches_proxsuite(planner: str, system: str, payload: float,
                                  force_limit: float | None, suite: str, case: str, n: int,
                                  problems: dict) -> None:
    pd, rows = _problem(problems, suite, case, system, payload, force_limit, n)
    kern = _duration(planner, "kernel", pd, rows)
    prox = _duration(planner, "proxsuite", pd, rows)
    assert type(kern) is type(prox), (kern, prox)  # same verdict
    if isinstance(kern, float):
        assert abs(kern - prox) <= REL * prox, (kern, prox)


def test_kernel_profile_carries_the_mvc(problems: dict) -> None:
    pd, rows = _problem(problems, "paper", "case1", "pair", 20.0, 200.0, 100)
    for planner in ("ra", "ni"):
        prof = get_planner(planner).plan(pd, rows)
        assert prof.mvc is not None
        assert (prof.x <= prof.mvc * (1 + 1e-6) + 1e-9).all()


def test_unknown_lp_engine() -> None:
    with pytest.raises(UnknownChoiceError):
        get_planner("ra", lp="simplex")


# Payloads a stated margin inside and outside the threshold: at the threshold itself the
# verdict is round-off (ProxSuite said infeasible there on one CPU and feasible on another,
# the kernel feasible with a 1051 s creep into the end pose). At 1e-3 both engines agree on
# every side with durations within 1e-6 of each other (4.9729 s); at 1e-7 inside they still
# agree on the verdict, but the creep's duration differs by 5e-3.
THRESHOLD_MARGIN = 1e-3


@pytest.fixture(scope="module")
def cantilever() -> tuple[object, float]:
    """The left arm on case 1 and the payload [kg] that holds its end pose (level bar, at
    rest) at exactly the wrist limit: the threshold."""
    path = load_path(CASE1)
    cap = static_capacity(build_system("left"), path, gridpoints=60)
    return path, float(cap.capacity_kg[-1])


@pytest.mark.parametrize("planner", ["ra", "ni"])
def test_same_verdict_just_inside_the_threshold(planner: str, cantilever: tuple) -> None:
    path, m = cantilever
    sysm = build_system("left", payload=m * (1.0 - THRESHOLD_MARGIN))
    durations = [solve(sysm, path, planner=planner, gridpoints=60, options=PlanOptions(lp=lp)).duration
                 for lp in ("kernel", "proxsuite")]
    assert durations[0] == pytest.approx(durations[1], rel=REL), durations
    for lp in ("kernel", "proxsuite"):
        check_feasible(sysm, path, planner=planner, gridpoints=60, locate=False,
                       options=PlanOptions(lp=lp))


@pytest.mark.parametrize("planner", ["ra", "ni"])
def test_infeasible_just_outside_the_threshold_in_both(planner: str, cantilever: tuple) -> None:
    path, m = cantilever
    sysm = build_system("left", payload=m * (1.0 + THRESHOLD_MARGIN))
    errors = []
    for lp in ("kernel", "proxsuite"):
        with pytest.raises(InfeasibleError) as info:
            solve(sysm, path, planner=planner, gridpoints=60, options=PlanOptions(lp=lp))
        errors.append(info.value)
        with pytest.raises(InfeasibleError):
            check_feasible(sysm, path, planner=planner, gridpoints=60, locate=False,
                           options=PlanOptions(lp=lp))
    assert errors[0].s_star == pytest.approx(errors[1].s_star)
    assert errors[0].bounds == errors[1].bounds and any("psi" in b for b in errors[0].bounds)


# --- the 2-variable LP against HiGHS ----------------------------------------------------------

def _highs(A: np.ndarray, b: np.ndarray, c: np.ndarray, x_cap: float
           ) -> tuple[float, np.ndarray] | None:
    res = linprog(-c, A_ub=A, b_ub=b, bounds=[(-kernels.BOX, kernels.BOX), (0.0, x_cap)],
                  method="highs")
    if res.status == 2:
        return None
    assert res.status == 0, res.message
    return float(-res.fun), np.asarray(res.x)


def _random_lp(rng: np.random.Generator, kind: str, x_scale: float) -> tuple[np.ndarray, np.ndarray]:
    m = int(rng.integers(3, 25))
    # rows in units of a bound (O(1) in u, ~1/x_scale in x, like torque rows)
    A = np.column_stack([rng.normal(size=m), rng.normal(size=m) / x_scale])
    centre = np.array([rng.normal(), x_scale * rng.uniform(0.1, 1.0)])
    if kind == "unbounded":  # every row keeps u -> +inf (or x -> x_cap) free: the box decides
        A[:, 0] = -np.abs(A[:, 0])
        A[:, 1] = -np.abs(A[:, 1])
    b = A @ centre + rng.uniform(0.0, 1.0, size=m)
    if kind == "empty":  # a strip and its opposite, apart
        a = A[0]
        A = np.vstack([A, -a])
        b = np.append(b, -(a @ centre) - rng.uniform(1.5, 3.0))
        b[0] = a @ centre - 0.5
    return A, b


@pytest.mark.parametrize("x_scale", [1.0, 1e3, 1e6])
@pytest.mark.parametrize("kind", ["feasible", "empty", "unbounded"])
def test_polygon_lp_matches_highs(kind: str, x_scale: float) -> None:
    rng = np.random.default_rng(11)
    x_cap = max(X_CAP, 2 * x_scale)
    V = np.empty((128, 2))
    W = np.empty((128, 2))
    for _ in range(40):
        A, b = _random_lp(rng, kind, x_scale)
        n = kernels.polygon_lp(A, b, x_cap, V, W)
        for c in (np.array([0.0, 1.0]), np.array([0.0, -1.0]), np.array([0.7, 1.0 / x_scale]),
                  rng.normal(size=2)):
            answer = _highs(A, b, c, x_cap)
            if answer is None:
                assert n == 0
                continue
            assert n > 0
            ref, z = answer
            val = kernels.max_dot(V, n, c[0], c[1])[0]
            # the clipping error: ~eps L on an edge of length L (up to 2 BOX): ~5e-8 in row units
            scale = 1.0 + np.abs(c) @ np.abs(z)
            assert abs(val - ref) <= 5e-8 * scale, (kind, ref, val)
        if n:  # every vertex is feasible to round-off: edges cut from the box (|u| = 1e8) carry
            # an error of ~eps BOX = 1e-8 (rows in units of their bounds)
            viol = A @ V[:n].T - b[:, None]
            assert (viol <= 5e-8 + 1e-15 * (np.abs(A) @ np.abs(V[:n]).T)).all(), kind

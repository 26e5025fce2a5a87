"""The toppra baseline: the exact (u, x) projection against the lifted LP, toppra against `ra` on
the identical problem, and toppra's failures as InfeasibleError."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import System, build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan, solve
from torus_bench.planning.problem import PathDynamics, path_dynamics
from torus_bench.planning.projection import Polygons, circuit_strips, polygons
from torus_bench.resources import repo_root

BAND = 1e-7  # points this close to the boundary (in fractions of a bound) are not judged
CASES = [("left", None), ("right", None), ("pair", None), ("pair", 200.0)]


@pytest.fixture(scope="module")
def case1() -> WorkpiecePath:
    return load_path(repo_root() / "validation" / "paths" / "case1.toml")


def lifted_ratio(pd: PathDynamics, j: int, ux: np.ndarray) -> float:
    """min over y of the largest |row| / bound at (u, x) = ux, sample j (HiGHS): <= 1 is feasible."""
    Pn = pd.P[j] / pd.hi[:, None]
    c = Pn[:, :2] @ ux + pd.p0[j] / pd.hi
    if pd.k == 0:
        return float(np.max(np.abs(c)))
    r = c.size
    Py = Pn[:, 2:]
    ones = np.ones((r, 1))
    A = np.vstack([np.hstack([Py, -ones]), np.hstack([-Py, -ones])])
    res = linprog(np.r_[np.zeros(pd.k), 1.0], A_ub=A, b_ub=np.r_[-c, c],
                  bounds=[(None, None)] * pd.k + [(0, None)], method="highs")
    assert res.status == 0
    return float(res.x[-1])


def extent(pd: PathDynamics, j: int) -> np.ndarray:
    """[[u_min, x_min], [u_max, x_max]] of the lifted set at sample j (4 LPs)."""
    Pn = pd.P[j] / pd.hi[:, None]
    p0n = pd.p0[j] / pd.hi
    A = np.vstack([Pn, -Pn])
    b = np.r_[1.0 - p0n, 1.0 + p0n]
    out = np.empty((2, 2))
    for v in range(2):
        for side, sign in ((0, 1.0), (1, -1.0)):
            cost = np.zeros(Pn.shape[1])
            cost[v] = sign
            res = linprog(cost, A_ub=A, b_ub=b, bounds=[(None, None)] * cost.size, method="highs")
            assert res.status == 0
            out[side, v] = res.x[v]
    return out


def dynamics(name: str, payload: float, path: WorkpiecePath, n: int,
             force_limit: float | None) -> tuple[System, PathDynamics]:
    system = build_system(name, payload)
    return system, path_dynamics(system, path, path.grid(n),
                                 Bounds.for_system(system, force_limit=force_limit))


@pytest.mark.parametrize(("name", "force_limit"), CASES)
def test_projection_agrees_with_lifted_lp(name: str, force_limit: float | None,
                                          case1: WorkpiecePath, rng: np.random.Generator) -> None:
    _, pd = dynamics(name, 5.0, case1, 5, force_limit)
    poly = polygons(pd)
    H, h = circuit_strips(pd)
    every = Polygons(pd.s, H, h, np.full(pd.n, h.shape[1]))  # before pruning
    per_sample = 250
    judged = inside = 0
    for j in range(pd.n):
        lo, hi = extent(pd, j)
        pad = 0.3 * (hi - lo)
        pts = rng.uniform(lo - pad, hi + pad, size=(per_sample, 2))
        grid_pts = np.zeros((pd.n, per_sample, 2))
        grid_pts[j] = pts
        margin = poly.margin(grid_pts)[j]
        margin_all = every.margin(grid_pts)[j]
        for ux, m, m_all in zip(pts, margin, margin_all, strict=True):
            t = lifted_ratio(pd, j, ux)
            if abs(t - 1.0) < BAND or abs(m) < BAND:
                continue
            judged += 1
            inside += t < 1.0
            assert (m > 0) == (t < 1.0), f"s = {pd.s[j]:.3f}, (u, x) = {ux}: margin {m}, ratio {t}"
            assert (m_all > 0) == (m > 0), "pruning changed the set"
    assert judged >= 1000
    assert 0.1 * judged < inside < 0.9 * judged  # both sides are exercised


@pytest.fixture(scope="module")
def durations(case1: WorkpiecePath) -> dict[tuple[str, float | None], dict[str, object]]:
    out: dict[tuple[str, float | None], dict[str, object]] = {}
    for name, force_limit in CASES:
        system = build_system(name, 5.0)
        n = 500 if name != "pair" else 300
        out[name, force_limit] = {
            planner: solve(system, case1, Bounds.for_system(system, force_limit), planner=planner,
                           gridpoints=n)
            for planner in ("toppra", "ra")}
    return out


@pytest.mark.parametrize(("name", "force_limit"), CASES)
def test_toppra_duration_agrees_with_ra(name: str, force_limit: float | None,
                                        durations: dict) -> None:
    sols = durations[name, force_limit]
    t_toppra, t_ra = sols["toppra"].duration, sols["ra"].duration
    assert abs(t_toppra - t_ra) <= 5e-3 * t_ra
    # The same problem: the same controllable sets (ra shrinks each set by 1e-7, N times).
    k_toppra = sols["toppra"].profile.info["controllable_hi"]
    k_ra = sols["ra"].profile.info["controllable_hi"]
    np.testing.assert_allclose(k_toppra, k_ra, rtol=1e-4, atol=1e-6 * k_ra.max())
    prof = sols["toppra"].profile
    assert prof.planner == "toppra" and prof.x[0] == 0.0 and prof.x[-1] == 0.0
    np.testing.assert_array_equal(prof.s, sols["toppra"].dynamics.s)


@pytest.mark.parametrize(("name", "n", "force_limit"), [("left", 200, None), ("pair", 100, 200.0)])
def test_toppra_trajectory_keeps_its_limits(name: str, n: int, force_limit: float | None,
                                            case1: WorkpiecePath) -> None:
    traj = plan(build_system(name, 5.0), case1, Bounds.for_system(build_system(name, 5.0), force_limit),
                planner="toppra", gridpoints=n)
    traj.check()
    assert traj.max_ratio > 0.999  # time-optimal: some bound is reached


@pytest.mark.parametrize(("name", "payload", "force_limit"), [("left", 60.0, None), ("pair", 5.0, 20.0)])
def test_infeasible_raises_like_ra(name: str, payload: float, force_limit: float | None,
                                   case1: WorkpiecePath) -> None:
    system = build_system(name, payload)
    errors = {}
    for planner in ("toppra", "ra"):
        with pytest.raises(InfeasibleError) as info:
            solve(system, case1, Bounds.for_system(system, force_limit), planner=planner, gridpoints=200)
        errors[planner] = info.value
    err = errors["toppra"]
    assert err.planner == "toppra" and "toppra" in str(err)
    assert err.s_star == pytest.approx(errors["ra"].s_star, abs=0.02)
    assert err.bounds and set(err.bounds) <= set(_row_names(system, case1, force_limit))


def _row_names(system: System, path: WorkpiecePath, force_limit: float | None) -> tuple[str, ...]:
    return path_dynamics(system, path, path.grid(3),
                         Bounds.for_system(system, force_limit=force_limit)).row_names


def test_constraint_is_evaluated_on_the_planner_grid_only(case1: WorkpiecePath) -> None:
    import toppra

    from torus_bench.planning.planners.toppra_baseline import PolygonConstraint

    _, pd = dynamics("left", 5.0, case1, 20, None)
    con = PolygonConstraint(polygons(pd))
    path = toppra.SplineInterpolator(pd.s, pd.q)
    a, b, c, F, g, ubound, xbound = con.compute_constraint_params(path, pd.s)
    m = 2 * pd.n_rows
    assert a.shape == (pd.n, 2 * m) and F.shape == (2 * m, 2 * m) and ubound is None
    np.testing.assert_array_equal(xbound[:, 0], 0.0)
    with pytest.raises(ValueError, match="off the planner's grid"):
        con.compute_constraint_params(path, np.linspace(pd.s[0], pd.s[-1], pd.n + 1))


def test_unit_rows() -> None:
    from torus_bench.planning.planners.toppra_baseline import SEIDEL_BOX, _unit_rows

    F = np.array([[[3.0, 4.0], [0.0, 0.0], [0.0, 0.0]]])
    g = np.array([[10.0, 1.0, -1.0]])
    Fn, gn = _unit_rows(F, g)
    np.testing.assert_allclose(Fn[0], [[0.6, 0.8], [0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(gn[0], [2.0, 1.0, -2.0 * SEIDEL_BOX])

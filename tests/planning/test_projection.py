"""The compiled projection (planning/projection_kernels.py) against the numpy reference
(projection.py, engine="numpy"): the same polygons, row for row, on every suite path."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from torus_bench.errors import UnknownChoiceError
from torus_bench.model.limits import LimitSpec
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.paths.suite import load_suite
from torus_bench.planning import kernels
from torus_bench.planning import projection_kernels as pk
from torus_bench.planning.problem import Bounds, PathDynamics, path_dynamics
from torus_bench.planning.projection import (
    RANK_TOL,
    Polygons,
    _gather,
    circuit_strips,
    project,
    rank_deficient,
)
from torus_bench.studies.payload import static_capacity

CASES = [(suite, c.name) for suite in ("paper", "bench") for c in load_suite(suite).cases]


def _vertices(poly: Polygons, i: int) -> np.ndarray:
    """The polygon's vertices (clipped to 0 <= x <= 1e6, |u| <= 1e8), by the kernels' clipper."""
    V, W = np.empty((256, 2)), np.empty((256, 2))
    F = np.ascontiguousarray(poly.F[i, : poly.count[i]])
    g = np.ascontiguousarray(poly.g[i, : poly.count[i]])
    return V[: kernels.polygon_lp(F, g, 1e6, V, W)].copy()


def _contains(poly: Polygons, i: int, pts: np.ndarray) -> bool:
    """Every point satisfies every row of poly at sample i (1e-9 of the row's size)."""
    F, g = poly.F[i, : poly.count[i]], poly.g[i, : poly.count[i]]
    slack = g[None, :] - pts @ F.T
    size = np.abs(g)[None, :] + np.abs(pts) @ np.abs(F).T
    return bool(np.all(slack >= -1e-9 * (1.0 + size)))


@pytest.fixture(scope="module")
def pair() -> object:
    return build_system("pair")


@pytest.mark.parametrize(("suite", "case"), CASES)
@pytest.mark.parametrize("force_limit", [None, 200.0])
def test_kernel_and_numpy_projection_give_the_same_polygons(pair, suite: str, case: str,
                                                            force_limit: float | None) -> None:
    path = load_suite(suite).case(case).load_path()
    pair = pair.with_payload(5.0 if force_limit else 40.0)
    pd = path_dynamics(pair, path, path.grid(80), Bounds.for_system(pair, force_limit))
    H_k, h_k = circuit_strips(pd, "kernel")
    H_n, h_n = circuit_strips(pd, "numpy")
    np.testing.assert_allclose(H_k, H_n, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h_k, h_n, rtol=0, atol=1e-12)
    a, b = project(pd, "kernel"), project(pd, "numpy")
    np.testing.assert_array_equal(a.empty, b.empty)
    # the same sets: each polygon's vertices lie in the other (rows through a vertex of the
    # polygon, kept by one engine and not by the other, do not change the set)
    for i in np.flatnonzero(~a.empty):
        va, vb = _vertices(a, i), _vertices(b, i)
        assert _contains(a, i, vb) and _contains(b, i, va), f"sample {i}"
    assert np.abs(a.count - b.count).max() <= 1
    # and the sets are the same where it matters: random points inside/outside agree
    rng = np.random.default_rng(0)
    pts = rng.uniform([-50.0, 0.0], [50.0, 60.0], size=(pd.n, 200, 2))
    ma, mb = a.margin(pts), b.margin(pts)
    clear = np.abs(mb) > 1e-9
    np.testing.assert_array_equal(ma[clear] > 0, mb[clear] > 0)


def test_empty_polygons_are_found_by_both(pair) -> None:
    """A payload no pose can hold: every polygon is empty (0 <= -1) in both engines."""
    path = load_suite("paper").case("case1").load_path()
    pair = pair.with_payload(5000.0)
    pd = path_dynamics(pair, path, path.grid(20), Bounds.for_system(pair, None))
    a, b = project(pd, "kernel"), project(pd, "numpy")
    assert a.empty.all() and b.empty.all()


def test_unknown_engine_names_the_choices(pair) -> None:
    path = load_suite("paper").case("case1").load_path()
    pd = path_dynamics(pair, path, path.grid(5), Bounds.for_system(pair, None))
    with pytest.raises(UnknownChoiceError, match="choose one of: kernel, numpy"):
        project(pd, "fortran")


@pytest.mark.parametrize(("suite", "case"), CASES)
@pytest.mark.parametrize("force_limit", [None, 200.0])
def test_static_ratios_by_circuits_equal_the_minimax_lp(pair, suite: str, case: str,
                                                        force_limit: float | None) -> None:
    """min over y of max |row|/bound at rest: the circuits (LP duality) against ProxSuite's
    minimax LP with its certificate (gap 1e-4 relative): equal to 1e-7."""
    from torus_bench.planning.lp import LPSolver
    from torus_bench.planning.planners.base import circuit_ratios, minimax_ratios
    from torus_bench.planning.segments import segment_rows

    path = load_suite(suite).case(case).load_path()
    pair = pair.with_payload(30.0 if force_limit else 120.0)
    pd = path_dynamics(pair, path, path.grid(40), Bounds.for_system(pair, force_limit))
    rows = segment_rows(pd)
    by_circuits = circuit_ratios(rows.Cp, rows.up)
    by_lp = minimax_ratios(rows.Cp, rows.up, np.zeros((pd.n, 2)), LPSolver(gap_tol=1e-9))[0]
    assert by_circuits is not None
    np.testing.assert_allclose(by_circuits, by_lp, rtol=1e-7)


@pytest.mark.parametrize(("suite", "case"), CASES[:3])
@pytest.mark.parametrize("force_limit", [None, 200.0])
def test_minimax_distribution_by_circuits_attains_the_lp_optimum(pair, suite: str, case: str,
                                                                 force_limit: float | None) -> None:
    """The pair's torque distribution (the y with the smallest largest |row|/bound at a given
    (u, x)) from the circuits, with its second stage on the tight rows' affine set: the y it
    returns attains the minimax LP's optimum to 1e-8, at random (u, x); and no LP was needed."""
    from torus_bench.planning.lp import LPSolver
    from torus_bench.planning.planners.base import minimax_by_circuits, minimax_ratios
    from torus_bench.planning.segments import segment_rows

    path = load_suite(suite).case(case).load_path()
    pair = pair.with_payload(20.0 if force_limit else 60.0)
    pd = path_dynamics(pair, path, path.grid(60), Bounds.for_system(pair, force_limit))
    rows = segment_rows(pd)
    rng = np.random.default_rng(3)
    fixed = np.column_stack([rng.uniform(-5.0, 5.0, pd.n), rng.uniform(0.0, 5.0, pd.n)])
    solver = LPSolver()
    t, y = minimax_by_circuits(rows.Cp, rows.up, fixed, solver)
    best, _ = minimax_ratios(rows.Cp, rows.up, fixed, LPSolver(gap_tol=1e-9))
    z = np.concatenate([fixed, y], axis=1)
    attained = np.max(np.abs(np.einsum("nrk,nk->nr", rows.Cp, z) + 1.0 - rows.up), axis=1)
    np.testing.assert_allclose(attained, best, rtol=1e-8)
    np.testing.assert_allclose(t, best, rtol=1e-8)
    assert solver.stats.solved + solver.stats.highs == 0


# --- the fused kernel (projection_kernels.project_polygons) against the two-pass kernels -----

GRIPS: dict[str, dict[str, object]] = {
    "torques": {},
    "world": {"force_limit": 200.0},
    "world+moment": {"force_limit": 200.0, "moment_limit": 15.0},
    "bar": {"grip": "bar", "force_limit": 200.0},
    "bar+moment": {"grip": "bar", "force_limit": 200.0, "moment_limit": 15.0},
    "cone": {"grip": "cone", "friction": 0.5, "force_limit": 200.0},
    "cone+moment": {"grip": "cone", "friction": 0.5, "force_limit": 200.0, "moment_limit": 15.0},
    "world+joints": {"force_limit": 200.0, "limits": LimitSpec(joint_velocity=3.0, joint_acceleration=30.0)},
}
PATHS = [f"paper:{c.name}" for c in load_suite("paper").cases] + [f"random:{seed}" for seed in range(10)]


def _two_pass(pd: PathDynamics) -> Polygons:
    """The projection as the kernels made it before the fused pass: every strip materialised
    (projection_kernels.circuit_strips), pruned by edge_rows, gathered in Python."""
    H, h = circuit_strips(pd, "kernel")
    labels, count = pk.edge_rows(H, h)
    return _gather(pd.s, H, h, [None if c < 0 else labels[i, :c] for i, c in enumerate(count)])


@pytest.mark.parametrize("grip", list(GRIPS))
@pytest.mark.parametrize("name", PATHS)
def test_fused_kernel_gives_the_two_pass_polygons(pair, name: str, grip: str) -> None:
    """The same edge rows at every sample, F and g bit for bit, the same empties: paper cases
    (N = 100 and 500) and random curved paths (N = 100), every grip model with and without a
    moment limit, payloads low, just below the smallest static capacity (the narrowest
    polygons) and just above it (some poses empty)."""
    kind, key = name.split(":")
    path = load_suite("paper").case(key).load_path() if kind == "paper" else random_path(int(key))
    bounds = Bounds.for_system(pair, **GRIPS[grip])  # type: ignore[arg-type]
    pair = pair.with_payload(1.0)
    extra = {k: v for k, v in GRIPS[grip].items() if k != "limits"}
    cap = static_capacity(pair, path, Bounds.for_system(pair, **extra),  # type: ignore[arg-type]
                          gridpoints=100).capacity_kg
    near = float(np.min(cap[np.isfinite(cap)])) if np.isfinite(cap).any() else 100.0
    grids = (100, 500) if kind == "paper" else (100,)
    for payload, n in itertools.product((2.0, 0.97 * near, 1.03 * near), grids):
        pair = pair.with_payload(max(payload, 0.1))
        pd = path_dynamics(pair, path, path.grid(n), bounds)
        old, new = _two_pass(pd), project(pd)
        np.testing.assert_array_equal(new.count, old.count, err_msg=f"{payload:.4g} kg, N = {n}")
        np.testing.assert_array_equal(new.empty, old.empty)
        np.testing.assert_array_equal(new.F, old.F)
        np.testing.assert_array_equal(new.g, old.g)


def test_rank_screen_agrees_with_the_svd() -> None:
    """The compiled rank screen only certifies full rank where the SVD finds it too: random
    blocks with a column made dependent at 1e-6 .. 1e-12 (around RANK_TOL = 1e-9)."""
    rng = np.random.default_rng(5)
    Py = rng.normal(size=(400, 10, 3))
    Py[:, :, 2] = Py[:, :, 0] + 10.0 ** rng.uniform(-12, -6, size=(400, 1)) * rng.normal(size=(400, 10))
    Py /= np.linalg.norm(Py, axis=1, keepdims=True)
    sv = np.linalg.svd(Py, compute_uv=False)
    by_svd = sv[:, -1] <= RANK_TOL * sv[:, 0]
    assert 50 < by_svd.sum() < 350  # both verdicts occur
    np.testing.assert_array_equal(rank_deficient(Py), by_svd)
    assert not np.any(~pk.rank_unsure(Py) & by_svd)

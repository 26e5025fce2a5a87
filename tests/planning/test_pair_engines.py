"""The pair's `ra` on its two engines (issue 23): the lifted LPs in (u, x, y) by ProxSuite and
the compiled kernel on the projected (u, x) polygons, and the projection's compiled support
LPs (planning/support_kernels.py) that make the polygons.

Known answers: the two engines and copp, toppra, ni agree on the duration within 1e-6
relative at N = 200 (a 1% heavier box moves it by more); the kernel's support equals HiGHS's
on the lifted LP (1e-9 relative), its empty verdicts are HiGHS's infeasible ones, and a
problem it cannot certify (y-blocks without rank) is left to the certified LPs.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import UnknownChoiceError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning import support_kernels as sk
from torus_bench.planning.planners.base import LP_ENGINES, X_CAP
from torus_bench.planning.projection import BOX
from torus_bench.planning.spatial import PAIR_RA_LP, pair_engine, solve_spatial, spatial_bounds
from torus_bench.planning.spatial_pair import arms_only, pair_path_dynamics
from torus_bench.resources import repo_root

N = 200
PAYLOAD = 30.0  # [kg]: torque-bound on all three paths (maxima 33-36 kg)
AGREE = 1e-6


def _pair(payload: float = PAYLOAD):
    return build_spatial_system("panda-pair", payload=payload)


def _path(name: str, system):
    return load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / f"{name}.toml",
                             system)


@pytest.mark.parametrize("name", ["lift", "transfer"])  # torque-bound (rotate: a speed limit)
def test_ra_on_polygons_equals_ra_on_the_lifted_lps(name):
    pair = _pair()
    path = _path(name, pair)
    lifted = solve_spatial(pair, path, planner="ra", gridpoints=N, lp="proxsuite")
    got = {p: solve_spatial(pair, path, planner=p, gridpoints=N, lp="kernel").duration
           for p in ("ra", "copp", "toppra", "ni")}
    for planner, duration in got.items():
        assert abs(duration / lifted.duration - 1.0) < AGREE, (planner, duration, lifted.duration)
    # the comparison can fail: a 1% heavier box, on the polygons, is slower by more than that
    heavier = _pair(1.01 * PAYLOAD)
    slower = solve_spatial(heavier, _path(name, heavier), planner="ra", gridpoints=N, lp="kernel")
    assert slower.duration / lifted.duration - 1.0 > 100 * AGREE


def test_the_default_engine_and_bad_names():
    assert PAIR_RA_LP in LP_ENGINES
    assert pair_engine("ra", None) == PAIR_RA_LP
    assert pair_engine("copp", None) == "kernel"
    assert pair_engine("ra", "proxsuite") == "proxsuite"
    pair = _pair()
    path = _path("lift", pair)
    default = solve_spatial(pair, path, planner="ra", gridpoints=40)
    chosen = solve_spatial(pair, path, planner="ra", gridpoints=40, lp=PAIR_RA_LP)
    assert default.duration == chosen.duration
    with pytest.raises(UnknownChoiceError, match="proxsuite"):
        solve_spatial(pair, path, planner="ra", gridpoints=40, lp="simplex")


def _lifted(payload: float, name: str = "transfer", n: int = 12):
    pair = _pair(payload)
    pd = pair_path_dynamics(pair, _path(name, pair), _path(name, pair).grid(n),
                            spatial_bounds(pair), arms_only(pair))
    return (np.ascontiguousarray(pd.P / pd.hi[None, :, None]),
            np.ascontiguousarray(pd.p0 / pd.hi[None, :]))


def _highs(Pn, p0n, d):
    nz = Pn.shape[1]
    cost = np.zeros(nz)
    cost[:2] = -d
    return linprog(cost, A_ub=np.vstack([Pn, -Pn]), b_ub=np.concatenate([1 - p0n, 1 + p0n]),
                   bounds=[(-BOX, BOX), (0.0, X_CAP)] + [(None, None)] * (nz - 2))


def _requests(n: int, per: int, seed: int = 5):
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.0, 2.0 * np.pi, n * per)
    return np.repeat(np.arange(n), per), np.stack([np.cos(a), np.sin(a)], axis=1)


def test_support_kernel_equals_highs():
    Pn, p0n = _lifted(PAYLOAD)
    idx, D = _requests(Pn.shape[0], 6)
    points, status, pivots = sk.support_batch(Pn, p0n, idx, D, BOX, X_CAP)
    assert np.all(status == sk.OK) and pivots.max() < sk.MAX_PIVOTS
    worst = 0.0
    for t in range(idx.size):
        ref = _highs(Pn[idx[t]], p0n[idx[t]], D[t])
        assert ref.status == 0
        worst = max(worst, abs(-ref.fun - D[t] @ points[t, :2]) / (1.0 + abs(ref.fun)))
        # the vertex itself is feasible
        rows = Pn[idx[t]] @ points[t] + p0n[idx[t]]
        assert np.abs(rows).max() <= 1.0 + 1e-9
    assert worst < 1e-9
    # the comparison can fail: the support of another direction is not this one's
    other = _highs(Pn[idx[0]], p0n[idx[0]], -D[0])
    assert abs(-other.fun - D[0] @ points[0, :2]) > 1e-3


def test_support_kernel_proves_empty_and_leaves_what_it_cannot_certify():
    Pn, p0n = _lifted(80.0, "lift", 40)  # far above the maximum: part of the lift cannot be held
    idx, D = _requests(Pn.shape[0], 2)
    _, status, _ = sk.support_batch(Pn, p0n, idx, D, BOX, X_CAP)
    assert np.any(status == sk.EMPTY) and np.any(status == sk.OK)
    for t in range(idx.size):
        assert (_highs(Pn[idx[t]], p0n[idx[t]], D[t]).status == 2) == (status[t] == sk.EMPTY)
    # y-blocks without rank (one internal-wrench column zeroed): no start basis, FAILED
    flat = Pn.copy()
    flat[:, :, 2] = 0.0
    _, status, _ = sk.support_batch(flat, p0n, idx, D, BOX, X_CAP)
    assert np.all(status == sk.FAILED)

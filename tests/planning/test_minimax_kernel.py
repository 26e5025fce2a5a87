"""The fine check's minimax LPs by the compiled dual simplex (planning/minimax_kernel.py).

Known answers: min_y max |c + Cy y| equals HiGHS's (scipy linprog, an independent solver) on
random samples, y attaining it; on the Panda pair's own check samples it equals the ProxSuite
/ HiGHS batch it replaces (minimax_ratios, no gap); where the kernel cannot certify (Cy of
rank < k) it says so and minimax_ratios answers; the pair's fine check gives the same
per-segment ratios with the kernel as with every LP in the batches (to 1e-7: the batches stop
within CHECK_GAP of the optimum, the kernel at it) and still fails a 3% faster profile.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning import minimax_kernel as mk
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.planners.base import minimax_ratios
from torus_bench.planning.spatial import plan_spatial, spatial_bounds
from torus_bench.planning.spatial_pair import arms_only, pair_fine_check
from torus_bench.planning.support_kernels import FAILED, OK
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.resources import repo_root

R, K = 14, 6  # the Panda pair's rows with y and internal-wrench coordinates


def _highs(Cy: np.ndarray, c: np.ndarray) -> float:
    """min_y max |c + Cy y| by HiGHS, as the value its y attains."""
    r, k = Cy.shape
    ones = np.ones((r, 1))
    res = linprog(np.r_[np.zeros(k), 1.0], A_ub=np.block([[Cy, -ones], [-Cy, -ones]]),
                  b_ub=np.r_[-c, c], bounds=[(None, None)] * k + [(0.0, None)], method="highs")
    assert res.status == 0
    return float(np.max(np.abs(c + Cy @ res.x[:k])))


def _attained(Cy: np.ndarray, c: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.max(np.abs(c + np.einsum("nrk,nk->nr", Cy, y)), axis=1)


def test_random_samples_equal_highs():
    rng = np.random.default_rng(7)
    n = 200
    Cy = rng.normal(size=(n, R, K)) * rng.uniform(0.01, 10.0, size=(n, R, 1))
    c = rng.normal(size=(n, R)) * 3.0
    y, status, pivots = mk.minimax_batch(Cy, c)
    ok = status == OK
    assert ok.mean() >= 0.95 and pivots.max() <= 200
    t = _attained(Cy, c, y)
    ref = np.array([_highs(Cy[j], c[j]) for j in range(n)])
    # HiGHS's y meets its rows to ~1e-7; the kernel's vertex is optimal (certified)
    assert np.all(t[ok] <= ref[ok] + 1e-12 * (1.0 + ref[ok]))
    assert np.allclose(t[ok], ref[ok], rtol=1e-7, atol=1e-9)
    # the comparison can fail: a y 1e-4 off the kernel's is measurably worse
    worse = _attained(Cy, c, y + 1e-4 * rng.normal(size=y.shape))
    assert np.all(worse[ok] > ref[ok] * (1.0 + 1e-7) + 1e-9)


def test_rank_deficient_is_not_certified():
    """Cy of rank 5 < k: min over y is attained on a line of y; the kernel does not answer
    (FAILED), minimax_certified sends it to minimax_ratios, whose answer it returns."""
    rng = np.random.default_rng(3)
    Cy = rng.normal(size=(4, R, K))
    Cy[:, :, -1] = Cy[:, :, 0]  # a y-direction without effect
    c = rng.normal(size=(4, R))
    _, status, _ = mk.minimax_batch(Cy, c)
    assert np.all(status == FAILED)
    Cp = np.concatenate([np.zeros((4, R, 2)), Cy], axis=2)
    t, y, open_ = mk.minimax_certified(Cp, 1.0 - c, np.zeros((4, 2)), LPSolver())
    assert open_ == 4
    ref = np.array([_highs(Cy[j], c[j]) for j in range(4)])
    assert np.allclose(t, _attained(Cy, c, y)) and np.allclose(t, ref, rtol=1e-6, atol=1e-8)


@pytest.fixture(scope="module")
def transfer():
    pair = build_spatial_system("panda-pair", payload=30.0)
    path = load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / "transfer.toml",
                             pair)
    bounds = spatial_bounds(pair, 300.0, 30.0)  # hand-wrench rows too
    return pair, path, bounds, plan_spatial(pair, path, bounds, gridpoints=40)  # refined: holds


def _batch_only(monkeypatch):
    real = mk.minimax_batch

    def none(Cy, c):
        y, status, pivots = real(Cy, c)
        status[:] = FAILED
        return y, status, pivots

    monkeypatch.setattr(mk, "minimax_batch", none)


def test_pair_samples_equal_the_batches(transfer):
    from torus_bench.planning.spatial_pair import dynamics_of, pair_maps

    pair, path, bounds, plan = transfer
    s = np.concatenate([plan.s[:-1], plan.s[1:]])
    fixed = np.stack([np.r_[plan.u, plan.u], np.r_[plan.x[:-1], plan.x[1:]]], axis=1)
    pd = dynamics_of(pair, pair_maps(pair, path, s, arms_only(pair)), bounds)
    with_y = np.any(pd.P[:, :, 2:] != 0.0, axis=(0, 2))
    Cp = pd.P[:, with_y] / pd.hi[None, with_y, None]
    up = 1.0 - pd.p0[:, with_y] / pd.hi[None, with_y]
    t, y, open_ = mk.minimax_certified(Cp, up, fixed, LPSolver())
    t_ref, _ = minimax_ratios(Cp, up, fixed, LPSolver())
    assert open_ <= 0.05 * s.size
    assert np.allclose(t, t_ref, rtol=1e-7, atol=1e-9)


def test_fine_check_as_with_the_batches(transfer, monkeypatch):
    pair, path, bounds, plan = transfer
    free = arms_only(pair)
    args = (pair, path, bounds)
    new, names = pair_fine_check(*args, plan, 4, free, LPSolver())
    x = 1.03**2 * plan.x
    fast = replace(plan, x=x, u=np.diff(x) / (2.0 * np.diff(plan.s)))
    new_fast, _ = pair_fine_check(*args, fast, 4, free, LPSolver())
    _batch_only(monkeypatch)
    old, _ = pair_fine_check(*args, plan, 4, free, LPSolver())
    old_fast, _ = pair_fine_check(*args, fast, 4, free, LPSolver())
    assert new.shape == old.shape == (plan.u.size, len(names))
    assert np.allclose(new, old, rtol=0.0, atol=1e-7)
    assert np.allclose(new_fast, old_fast, rtol=0.0, atol=1e-7)
    assert new.max() <= 1.0 + CHECK_TOL < 1.0 + 1e-2 < new_fast.max()  # it can fail

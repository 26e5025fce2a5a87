"""The compiled small dense linear algebra of the circuits (planning/projection_kernels.py):
`small_det` / `lu_det` against numpy.linalg.det and `lstsq_min_norm` against
numpy.linalg.lstsq (LAPACK gelsd, rcond=None: the same rank cut eps max(m, k) s_max), on random
matrices of the kernels' sizes (k <= 7). Rank-deficient cases are built with a known null
space: the solution must be the minimum-norm one (orthogonal to that null space), which a
least-squares solution plus a null-space vector is shown to fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.planning import projection_kernels as pk


def _rel(a: np.ndarray | float, b: np.ndarray | float) -> float:
    return float(np.linalg.norm(np.subtract(a, b)) / max(float(np.linalg.norm(b)), 1e-300))


def _well_conditioned(rng: np.random.Generator, m: int, k: int, cond: float = 100.0) -> np.ndarray:
    """A random m x k matrix of condition number below `cond` (redrawn until it is)."""
    while True:
        A = rng.standard_normal((m, k)) * rng.choice([1e-3, 1.0, 1e3])
        if np.linalg.cond(A) < cond:
            return A


def _min_norm_violation(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """How far x is from the minimum-norm least-squares solution of A x = b, relative to |x|:
    the larger of its normal-equation residual (scaled by |A|^2) and its component in A's null
    space (by numpy's SVD, rank cut 1e-10 s_max: the test's own, far from round-off)."""
    _, sv, vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    null = vt[rank:]
    scale = max(float(np.linalg.norm(x)), 1e-300)
    normal = float(np.linalg.norm(A.T @ (A @ x - b))) / (sv[0] ** 2 * scale)
    in_null = float(np.linalg.norm(null @ x)) / scale if null.size else 0.0
    return max(normal, in_null)


@pytest.mark.parametrize("k", range(1, 8))
def test_det_equals_numpy(k: int) -> None:
    rng = np.random.default_rng(k)
    worst = 0.0
    for _ in range(200):
        a = _well_conditioned(rng, k, k)
        worst = max(worst, abs(pk.small_det(a) - np.linalg.det(a)) / abs(np.linalg.det(a)))
    assert worst < 1e-12


def test_det_pivots_signs_and_singular() -> None:
    perm = np.eye(5)[[1, 0, 2, 4, 3]]  # two swaps: det +1; a zero leading entry needs a pivot
    assert pk.small_det(perm) == 1.0
    assert pk.small_det(perm[[1, 0, 2, 3, 4]]) == -1.0
    a = np.random.default_rng(0).standard_normal((4, 4))
    a[:, 2] = 0.0
    assert pk.small_det(a) == 0.0
    w = np.random.default_rng(1).standard_normal((5, 5))  # lu_det works in place, on w[:k, :k]
    want = np.linalg.det(w[:4, :4])
    assert abs(pk.lu_det(w, 4) - want) < 1e-12 * abs(want)


def test_det_check_can_fail() -> None:
    """Negative control: the 1e-12 test tells apart a matrix with one row scaled by 1 + 1e-9
    (its det scaled by the same)."""
    a = _well_conditioned(np.random.default_rng(2), 5, 5)
    b = a.copy()
    b[2] *= 1.0 + 1e-9
    assert abs(pk.small_det(b) - np.linalg.det(a)) / abs(np.linalg.det(a)) > 1e-11


@pytest.mark.parametrize("k", range(1, 8))
def test_lstsq_full_rank_equals_numpy(k: int) -> None:
    """Over- (m > k, inconsistent) and underdetermined (m < k: the minimum norm decides) full
    rank systems; rows of A beyond m are ignored."""
    rng = np.random.default_rng(10 + k)
    worst = 0.0
    for m in range(1, 2 * k + 3):
        for _ in range(20):
            A = _well_conditioned(rng, m, k)
            b = rng.standard_normal(m)
            padded = np.vstack([A, rng.standard_normal((3, k))])
            x = pk.lstsq_min_norm(padded, np.r_[b, rng.standard_normal(3)], m)
            worst = max(worst, _rel(x, np.linalg.lstsq(A, b, rcond=None)[0]))
    assert worst < 1e-12


def _rank_deficient(rng: np.random.Generator, m: int, k: int, rank: int) -> np.ndarray:
    """m x k of exact rank `rank` in two ways: a product B C, or (as tight rows give it)
    repeated and sign-flipped rows of a full-rank block."""
    if rng.random() < 0.5:
        return _well_conditioned(rng, m, rank, 1e3) @ _well_conditioned(rng, rank, k, 1e3)
    base = _well_conditioned(rng, rank, k)
    rows = np.r_[np.arange(rank), rng.integers(0, rank, m - rank)]
    return base[rows] * rng.choice([-1.0, 1.0], m)[:, None]


@pytest.mark.parametrize("k", range(2, 8))
def test_lstsq_rank_deficient_is_min_norm(k: int) -> None:
    rng = np.random.default_rng(20 + k)
    worst_np, worst_prop = 0.0, 0.0
    for rank in range(1, k):
        for m in range(rank, 2 * k + 2):
            for _ in range(10):
                A = _rank_deficient(rng, m, k, rank)
                b = rng.standard_normal(m)
                x = pk.lstsq_min_norm(A, b, m)
                worst_np = max(worst_np, _rel(x, np.linalg.lstsq(A, b, rcond=None)[0]))
                worst_prop = max(worst_prop, _min_norm_violation(A, b, x))
    assert worst_np < 1e-10
    assert worst_prop < 1e-10


def test_lstsq_non_min_norm_is_detected() -> None:
    """Negative control: a least-squares solution plus a null-space vector of 1e-6 |x| meets
    the normal equations but fails both checks of the test above."""
    rng = np.random.default_rng(3)
    A = _rank_deficient(rng, 6, 5, 3)
    b = rng.standard_normal(6)
    x = pk.lstsq_min_norm(A, b, 6)
    z = np.linalg.svd(A)[2][-1]
    other = x + 1e-6 * np.linalg.norm(x) * z
    assert np.linalg.norm(A.T @ (A @ other - b)) < 1e-10 * np.linalg.norm(A) ** 2 * np.linalg.norm(x)
    assert _min_norm_violation(A, b, other) > 1e-7
    assert _rel(other, np.linalg.lstsq(A, b, rcond=None)[0]) > 1e-7


def test_lstsq_empty_and_zero() -> None:
    A = np.zeros((4, 3))
    assert np.array_equal(pk.lstsq_min_norm(A, np.ones(4), 4), np.zeros(3))  # A = 0: x = 0
    assert np.array_equal(pk.lstsq_min_norm(np.ones((4, 3)), np.ones(4), 0), np.zeros(3))  # m = 0
    assert pk.lstsq_min_norm(np.zeros((4, 0)), np.ones(4), 4).shape == (0,)  # k = 0

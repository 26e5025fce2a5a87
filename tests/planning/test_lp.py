"""The checked ProxSuite LP solver (planning/lp.py): each way an answer is accepted or settled,
the `LPSolver.stats` counts after it, and the answer against scipy's HiGHS (linprog) on the
same LP: the same feasibility verdict and, when feasible, the objective within 1e-7."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import SolverError
from torus_bench.planning.lp import INF, LPBatch, LPResult, LPSolver, solve_batch, violation

LP = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
TOL = 1e-7


def _random_lp(seed: int, infeasible: bool = False, n: int = 3, m: int = 6) -> LP:
    """min c^T z, l <= C z <= u, -10 <= z <= 10: rows around a random interior point (so
    feasible and bounded); `infeasible` makes row 1 a copy of row 0 with a disjoint range."""
    rng = np.random.default_rng(seed)
    C = rng.normal(size=(m, n))
    c = rng.normal(size=n)
    r = C @ rng.uniform(-1.0, 1.0, n)
    l, u = r - rng.uniform(0.1, 1.0, m), r + rng.uniform(0.1, 1.0, m)
    if infeasible:
        C[1] = C[0]
        l[1], u[1] = u[0] + 0.5, u[0] + 1.0
    return c, C, l, u, np.full(n, -10.0), np.full(n, 10.0)


def _small_infeasible() -> LP:
    """z0 + z1 >= 1 and z0 + z1 <= 0 on the unit box."""
    return (np.array([1.0, 1.0]), np.array([[1.0, 1.0], [1.0, 1.0]]), np.array([1.0, -INF]),
            np.array([INF, 0.0]), np.zeros(2), np.ones(2))


def _highs(lp: LP) -> tuple[bool, float]:
    """Feasibility verdict and optimal value from linprog (HiGHS), +inf when infeasible."""
    c, C, l, u, lb, ub = lp
    upper, lower = u < INF, l > -INF
    bounds = [(None if a <= -INF else a, None if b >= INF else b) for a, b in zip(lb, ub, strict=True)]
    res = linprog(c, A_ub=np.vstack([C[upper], -C[lower]]), b_ub=np.concatenate([u[upper], -l[lower]]),
                  bounds=bounds, method="highs")
    assert res.status in (0, 2), res.message
    return res.status == 0, float(res.fun) if res.status == 0 else math.inf


def _agrees(result: LPResult, lp: LP, optimal: bool = True) -> None:
    """Same verdict as HiGHS; a feasible answer satisfies the LP to TOL and (optimal) has
    HiGHS's objective to TOL, else at least that objective."""
    feasible, value = _highs(lp)
    assert result.feasible == feasible, (result, value)
    if not feasible:
        assert result.z is None and result.value == math.inf
        return
    c, C, l, u, lb, ub = lp
    assert violation(C, l, u, lb, ub, result.z) <= TOL
    assert result.value == float(c @ result.z)
    if optimal:
        assert abs(result.value - value) <= TOL, (result.value, value)
    else:
        assert result.value >= value - TOL


def _stats(**counts: int) -> dict[str, int]:
    return {"proxsuite": 0, "phase1": 0, "highs": 0, "infeasible": 0} | counts


@pytest.mark.parametrize("seed", range(4))
def test_certified_proxsuite_answer(seed: int) -> None:
    """A feasible LP: ProxSuite's answer is feasible and certified optimal by its multipliers
    (duality gap), so it is taken as is; a second LP of the shape (warm start) too."""
    solver = LPSolver()
    lp = _random_lp(seed)
    result = solver.solve(*lp)
    assert result.method == "proxsuite"
    assert solver.stats.as_dict() == _stats(proxsuite=1)
    _agrees(result, lp)
    other = _random_lp(seed + 100)
    _agrees(solver.solve(*other), other)
    assert solver.stats.as_dict() == _stats(proxsuite=2)


def test_infeasible_lp_is_not_decided_by_proxsuites_status() -> None:
    """ProxSuite calls this LP primal infeasible; the verdict is settled by a check (the
    phase-1 LP, see the next test), and only once."""
    solver = LPSolver()
    lp = _random_lp(2, infeasible=True)
    result = solver.solve(*lp)
    _agrees(result, lp)
    stats = solver.stats
    assert stats.extra == {"said infeasible": 1}
    assert stats.solved == 0 and stats.infeasible == 1
    assert result.method in ("phase1", "highs") and stats.phase1 + stats.highs >= 1


def test_solve_checks_proxsuites_infeasible_verdict_by_phase1() -> None:
    """The module's contract: a verdict "infeasible" is checked by the phase-1 LP (whose
    answer is certified for this LP, see test_phase1_decides_an_infeasible_lp)."""
    solver = LPSolver()
    lp = _random_lp(2, infeasible=True)
    result = solver.solve(*lp)
    assert solver.stats.extra == {"said infeasible": 1}
    assert result.method == "phase1"
    assert solver.stats.as_dict() == _stats(phase1=1, infeasible=1) | {"said infeasible": 1}


@pytest.mark.parametrize("lp", [_random_lp(2, infeasible=True), _small_infeasible()],
                         ids=["random", "small"])
def test_phase1_decides_an_infeasible_lp(lp: LP) -> None:
    """A doubtful "infeasible": the phase-1 LP's certified slack sum is > 100 feas_tol."""
    solver = LPSolver()
    result = solver._settle(*lp, said_infeasible=True)
    assert result.method == "phase1"
    assert solver.stats.as_dict() == _stats(phase1=1, infeasible=1)
    _agrees(result, lp)


def test_phase1_clears_a_feasible_lp_and_highs_optimises_it() -> None:
    """A feasible LP wrongly called infeasible: phase 1 finds slack 0, so the LP is feasible
    and HiGHS gives the optimum ProxSuite did not certify."""
    solver = LPSolver()
    lp = _random_lp(0)
    assert solver.phase1_slack(*lp[1:]) <= 100 * solver.feas_tol
    solver.stats = type(solver.stats)()
    result = solver._settle(*lp, said_infeasible=True)
    assert result.method == "highs"
    assert solver.stats.as_dict() == _stats(phase1=1, highs=1)
    _agrees(result, lp)


def test_unsolved_feasible_lp_goes_to_highs() -> None:
    """ProxSuite stopped after one iteration: not solved, so HiGHS decides and optimises."""
    solver = LPSolver(max_iter=1)
    lp = _random_lp(0)
    result = solver.solve(*lp)
    assert result.method == "highs"
    assert solver.stats.as_dict() == _stats(highs=1) | {"not solved": 1}
    _agrees(result, lp)


def test_uncertified_answer_goes_to_highs(monkeypatch: pytest.MonkeyPatch) -> None:
    """ProxSuite says solved but the certificate fails (forced): HiGHS decides."""
    solver = LPSolver()
    monkeypatch.setattr(solver, "certified", lambda *args, **kwargs: None)
    lp = _random_lp(1)
    result = solver.solve(*lp)
    assert result.method == "highs"
    assert solver.stats.as_dict() == _stats(highs=1) | {"uncertified": 1}
    _agrees(result, lp)


@pytest.mark.parametrize("feasible", [False, True])
def test_highs_decides_when_phase1_is_doubtful(monkeypatch: pytest.MonkeyPatch, feasible: bool) -> None:
    """The phase-1 answer itself is doubtful (forced: not solved / not certified): HiGHS
    gives the verdict, and the optimum when feasible."""
    solver = LPSolver()
    monkeypatch.setattr(solver, "phase1_slack", lambda *args: None)
    lp = _random_lp(3) if feasible else _small_infeasible()
    result = solver._settle(*lp, said_infeasible=True)
    assert result.method == "highs"
    assert solver.stats.as_dict() == _stats(phase1=1, highs=1, infeasible=int(not feasible))
    _agrees(result, lp)


def test_highs_raises_when_it_cannot_settle() -> None:
    """An unbounded LP (no box) is neither optimal nor infeasible for HiGHS: SolverError."""
    solver = LPSolver()
    lp = (np.array([-1.0]), np.array([[1.0]]), np.array([0.0]), np.array([INF]),
          np.array([-INF]), np.array([INF]))
    with pytest.raises(SolverError, match="HiGHS could not settle"):
        solver._highs(*lp)
    assert solver.stats.as_dict() == _stats(highs=1)


@pytest.mark.parametrize("coef", [0.0, 1e-13], ids=["zero", "below CONSTANT_ROW"])
def test_constant_rows(coef: float) -> None:
    """Rows without (significant) coefficients decide feasibility by themselves: 0 in [-1, 1]
    and 0 <= 0 are dropped and the rest goes to ProxSuite; 0 >= 0.5 is infeasible at once."""
    c, C, l, u, lb, ub = _random_lp(1)
    n = C.shape[1]
    flat = np.full((2, n), coef)
    lp = (c, np.vstack([C, flat]), np.concatenate([l, [-1.0, -INF]]), np.concatenate([u, [1.0, 0.0]]),
          lb, ub)
    solver = LPSolver()
    result = solver.solve(*lp)
    assert result.method == "proxsuite"
    assert solver.stats.as_dict() == _stats(proxsuite=1)
    _agrees(result, lp)

    bad = (c, np.vstack([C, flat[:1]]), np.concatenate([l, [0.5]]), np.concatenate([u, [INF]]), lb, ub)
    result = solver.solve(*bad)
    assert result.method == "constant row"
    assert solver.stats.as_dict() == _stats(proxsuite=1, infeasible=1)
    _agrees(result, bad)


@pytest.mark.parametrize("gap_tol", [None, math.inf], ids=["optimal", "feasible point"])
def test_solve_batch(gap_tol: float | None) -> None:
    """LPs of one shape solved in parallel, each answer checked like a single one: the
    feasible ones certified, the infeasible one (ProxSuite: not solved) settled by HiGHS.
    With gap_tol = inf only a feasible point is asked for (not compared with the optimum)."""
    lps = [_random_lp(seed) for seed in range(4)] + [_random_lp(0, infeasible=True)]
    solver = LPSolver()
    results = solve_batch(LPBatch(*(np.array([lp[j] for lp in lps]) for j in range(6))), solver,
                          gap_tol=gap_tol)
    assert [r.method for r in results] == ["proxsuite"] * 4 + ["highs"]
    assert solver.stats.as_dict() == _stats(proxsuite=4, highs=1, infeasible=1) | {"not solved": 1}
    for result, lp in zip(results, lps, strict=True):
        _agrees(result, lp, optimal=gap_tol is None)

"""The payload search's narrowing (studies/payload.py `_narrow`): the secant on ra's controllable
margin returns what plain bisection returns, on synthetic verdicts with a known threshold and
on seeded random curved paths; the maximum it returns is a feasible (checked) payload and the
one tol above it is not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError, UnknownChoiceError
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.studies import payload as P
from torus_bench.studies.payload import controllable_margin, max_payload

N = 100  # grid points: the agreement holds at any N; small keeps the tests to a few seconds
TOL = 0.01
SEEDS = range(10)
CONFIGS = [("left", None), ("pair", None), ("pair", 200.0)]


def synthetic(threshold: float, shape: str, rng: np.random.Generator | None = None):
    """A verdict with a known threshold: feasible iff m <= threshold, with a margin that
    falls to 0 there (linear, quadratic, or linear with noise and a jump: the secant's worst
    inputs), and 1 below an onset."""
    onset = threshold - 3.0

    def verdict(m: float) -> tuple[bool, float | None]:
        if m > threshold:
            return False, None
        d = (threshold - m) / (threshold - onset)
        if d >= 1.0:
            return True, 1.0
        if shape == "linear":
            return True, d
        if shape == "quadratic":
            return True, d * d
        assert rng is not None
        return True, float(np.clip(0.3 + 0.5 * d + 0.2 * rng.uniform(-1, 1), 0.0, 0.999))
    return verdict


@pytest.mark.parametrize("shape", ["linear", "quadratic", "noisy"])
def test_narrow_agrees_with_bisection_on_known_thresholds(shape: str) -> None:
    rng = np.random.default_rng(7)
    secant_calls, bisect_calls = 0, 0
    for _ in range(40):
        threshold = float(rng.uniform(10.0, 200.0))
        verdict = synthetic(threshold, shape, rng)
        grid_threshold = math.floor(threshold / TOL + 1e-9) * TOL  # the largest feasible grid point
        lo = P._grid_round(grid_threshold - rng.uniform(0.5, 4.0), TOL)
        hi = P._grid_round(grid_threshold + rng.uniform(0.1, 4.0), TOL)
        calls: list[float] = []

        def counted(m: float, calls: list[float] = calls, verdict=verdict):
            calls.append(m)
            return verdict(m)
        known = [(lo, verdict(lo)[1])]
        a, b = P._narrow(lo, hi, TOL, counted, known)
        secant_calls += len(calls)
        n_secant = len(calls)
        calls.clear()
        c, d = P._narrow(lo, hi, TOL, lambda m: (counted(m)[0], None))
        bisect_calls += len(calls)
        assert (a, b) == (c, d)
        assert a == pytest.approx(grid_threshold, abs=1e-9)
        assert b - a <= TOL * (1 + 1e-9)
        assert verdict(a)[0] and not verdict(b)[0]
        assert all(lo <= m <= hi for m in calls) and n_secant <= 2 * len(calls) + 2
    if shape == "linear":  # the case the estimate is for: a few verdicts instead of ~9
        assert secant_calls <= 0.5 * bisect_calls


def test_controllable_margin_known_answers() -> None:
    ref = np.array([5.0, 4.0, 2.0, 1.0, 0.0])
    # interior points only: (hi - lo) / ref = 1, 0.25, 0.5 -> 0.25
    assert controllable_margin(np.array([0.0, 0.0, 1.0, 0.0, 0.0]),
                               np.array([5.0, 4.0, 1.5, 0.5, 0.0]), ref) == pytest.approx(0.25)
    # a closed set (lo = hi) or a halt (hi = 0): 0
    assert controllable_margin(np.zeros(5), np.array([1.0, 1.0, 0.0, 1.0, 0.0]), ref) == 0.0
    assert controllable_margin(np.zeros(5), ref, ref) == 1.0


def test_unknown_narrowing_is_bad_input() -> None:
    with pytest.raises(UnknownChoiceError, match="secant, bisect"):
        max_payload("left", random_path(0), settings=P.SearchSettings(gridpoints=N, narrowing="newton"))


@pytest.fixture(scope="module")
def searches() -> dict[tuple[str, float | None, int], tuple[P.PayloadResult, P.PayloadResult]]:
    out = {}
    for seed in SEEDS:
        path = random_path(seed)
        for name, force in CONFIGS:
            out[name, force, seed] = (max_payload(name, path, Bounds.for_system(name, force),
                                                  gridpoints=N),
                                      max_payload(name, path, Bounds.for_system(name, force),
                                                  settings=P.SearchSettings(gridpoints=N,
                                                                            narrowing="bisect")))
    return out


@pytest.mark.parametrize("name, force", CONFIGS)
def test_secant_agrees_with_bisection_on_random_paths(name: str, force: float | None,
                                                      searches: dict) -> None:
    calls = {"secant": 0, "bisect": 0}
    for seed in SEEDS:
        new, ref = searches[name, force, seed]
        assert new.max_payload == pytest.approx(ref.max_payload, abs=TOL + 1e-9), seed
        assert new.infeasible_above - new.max_payload <= TOL * (1 + 1e-9)
        assert new.max_ratio_at_max <= 1.0 + 1e-3
        assert new.limiting_bounds and new.limiting_s is not None
        calls["secant"] += new.planner_calls
        calls["bisect"] += ref.planner_calls
        assert new.evaluations == len(new.history) >= new.planner_calls
    assert calls["secant"] <= calls["bisect"]


@pytest.mark.parametrize("name, force", CONFIGS)
def test_maximum_is_feasible_and_tol_above_is_not(name: str, force: float | None,
                                                  searches: dict) -> None:
    """Independently of the search's verdicts: a checked plan (planning.pipeline.plan, dynamics by
    Pinocchio at that payload) exists at the maximum and not tol above it."""
    system = build_system(name)
    for seed in SEEDS[:4]:
        res = searches[name, force, seed][0]
        path = random_path(seed)
        system = system.with_payload(res.max_payload)
        traj = plan(system, path, Bounds.for_system(system, force), gridpoints=N)
        assert traj.duration == pytest.approx(res.duration_at_max, rel=1e-6)
        system = system.with_payload(res.max_payload + TOL)
        with pytest.raises(InfeasibleError):
            plan(system, path, Bounds.for_system(system, force), gridpoints=N)

"""Trustworthy on any path: seeded random curved paths (paths/random.py), not the paper's
straight lines. For every path, each system, a moderate and a near-maximal payload:

- every plan that `plan` returns holds on the fine grid (max |row|/bound <= 1 + 1e-3; the
  check refines the grid where needed), and what `plan` refuses is refused with a reason;
- `ra`, `ni` and `toppra` agree within 0.5% on the identical problem;
- refined durations converge: N and 2N within 0.3% (on every fifth path, the default grid).
"""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.planning.pipeline import plan, solve
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.studies.payload import max_payload, static_capacity

SEEDS = range(30)
N = 300  # grid of the agreement check (compare's rule: 0.5% at N >= 300 for these paths)


@pytest.fixture(scope="module")
def systems() -> dict[str, object]:
    return {name: build_system(name) for name in ("left", "right", "pair")}


def _payloads(system, path) -> list[float]:
    """A moderate payload (half the weakest pose's static capacity) and a near-maximal one
    (97% of the maximum found at N = 120)."""
    cap = static_capacity(system, path, gridpoints=60).min_kg
    top = max_payload(system, path, gridpoints=120, tol_kg=0.05).max_payload
    return [0.5 * min(cap, top), 0.97 * top]


@pytest.mark.parametrize("seed", SEEDS)
def test_random_curved_path(systems, seed: int) -> None:
    path = random_path(seed)
    worst = 0.0
    for name, system in systems.items():
        for payload in _payloads(system, path):
            system = system.with_payload(payload)
            try:
                traj = plan(system, path, gridpoints=N)
            except InfeasibleError as exc:  # refused: must say where and why
                assert exc.s_star is not None and str(exc), (name, payload)
                continue
            assert traj.max_ratio <= 1.0 + CHECK_TOL, (name, payload, traj.max_ratio)
            worst = max(worst, traj.info["refinement"]["rounds"][0]["max_ratio"])
            grid = traj.grid_s  # the (maybe refined) grid: every planner on the same one
            durations = {p: solve(system, path, planner=p, grid=grid).duration
                         for p in ("ra", "ni", "toppra")}
            best = min(durations.values())
            for p, d in durations.items():
                assert (d - best) / best <= 5e-3, (name, payload, p, durations)
            assert traj.duration == pytest.approx(durations["ra"], rel=1e-9)
    print(f"seed {seed}: largest ratio before refinement {worst:.5f}")


@pytest.mark.parametrize("seed", list(SEEDS)[::5])
def test_refined_durations_converge(systems, seed: int) -> None:
    """The default grid (doubled until the duration settles) against twice that grid."""
    path = random_path(seed)
    system = systems["pair"]
    system = system.with_payload(0.9 * max_payload(system, path, gridpoints=120, tol_kg=0.05).max_payload)
    traj = plan(system, path)
    finer = plan(system, path, gridpoints=2 * traj.gridpoints, fine=4)
    assert abs(traj.duration - finer.duration) / finer.duration <= 3e-3
    assert traj.max_ratio <= 1.0 + CHECK_TOL and finer.max_ratio <= 1.0 + CHECK_TOL


def test_refinement_repairs_a_violation_between_grid_points(systems) -> None:
    """A curved path where the plain grid breaks a bound by > 0.5% between grid points: the
    refined plan holds, on a grid only a little larger, at nearly the same duration."""
    path = random_path(2)
    pair = systems["pair"]
    pair = pair.with_payload(0.5 * static_capacity(pair, path, gridpoints=60).min_kg)
    plain = plan(pair, path, gridpoints=500, refine=False)
    print(f"before refinement: max |row|/bound {plain.max_ratio:.5f} at N = 500")
    assert plain.max_ratio > 1.005
    refined = plan(pair, path, gridpoints=500)
    ref = refined.info["refinement"]
    print(f"after: {refined.max_ratio:.6f} at N = {ref['gridpoints']} in {len(ref['rounds'])} "
          f"rounds, duration change {ref['duration_change']:+.2e}")
    assert refined.max_ratio <= 1.0 + CHECK_TOL
    assert 500 < refined.gridpoints <= 600
    assert abs(ref["duration_change"]) < 1e-3


def test_max_payload_on_a_curved_path_is_a_checked_plan(systems) -> None:
    """The maximum payload's plan holds on the fine grid; 0.05 kg more does not plan."""
    path = random_path(4)
    pair = systems["pair"]
    res = max_payload(pair, path, gridpoints=200, tol_kg=0.01)
    assert res.max_ratio_at_max <= 1.0 + CHECK_TOL
    pair = pair.with_payload(res.max_payload)
    assert plan(pair, path, gridpoints=200).max_ratio <= 1.0 + CHECK_TOL
    pair = pair.with_payload(res.max_payload + 0.05)
    with pytest.raises(InfeasibleError):
        plan(pair, path, gridpoints=200)


def test_random_paths_are_reproducible_and_distinct() -> None:
    a, b = random_path(7), random_path(7)
    np.testing.assert_array_equal(a.control_points, b.control_points)
    assert not np.array_equal(random_path(8).control_points[:3], a.control_points[:3])

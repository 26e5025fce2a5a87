"""plan_spatial's refinement (issue 23): every segment over 1 + REFINE_TARGET split at once into
parts sized by its excess, and the path's spline knots inside those segments added, so that
every path of random-panda needs at most 2 rounds.

The paths are random-panda's (N = 1000) that needed 2 or more rounds of midpoints (measured on
the first 100 seeds: 7, 17, 26, 33, 70, 83, 99; seed 83 took 3). Each checked plan is ~30 ms."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.random_suite import load_random_suite
from torus_bench.planning import spatial
from torus_bench.planning.pipeline import REFINE_TARGET
from torus_bench.planning.trajectory import CHECK_TOL

N = 1000
WORST = (7, 17, 26, 33, 70, 83, 99)


@pytest.fixture(scope="module")
def suite():
    suite = load_random_suite("random-panda")
    return suite, build_spatial_system(suite.system)


def _midpoints(grid: np.ndarray, excess: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """The rule before issue 23's: split every segment over 1 + REFINE_TARGET at its midpoint."""
    bad = np.flatnonzero(excess > REFINE_TARGET)
    return np.union1d(grid, 0.5 * (grid[bad] + grid[bad + 1]))


@pytest.mark.parametrize("seed", WORST)
def test_the_worst_paths_need_at_most_two_rounds(suite, seed) -> None:
    suite, system = suite
    plan = spatial.plan_spatial(system, suite.path(seed, system), gridpoints=N)
    assert plan.rounds <= 2
    assert plan.max_ratio <= 1.0 + CHECK_TOL  # still a checked answer


def test_midpoints_take_three_rounds_on_seed_83(suite, monkeypatch) -> None:
    """The negative control: the old rule, no knots, on seed 83 (its excess 4.6e-3 at a knot
    went 1.15e-3 -> 1.15e-3 -> 2.5e-4 under midpoints)."""
    suite, system = suite
    monkeypatch.setattr(spatial, "refine_grid", _midpoints)
    plan = spatial.plan_spatial(system, suite.path(83, system), gridpoints=N)
    assert plan.rounds == 3


def test_split_counts_are_sized_by_the_excess() -> None:
    excess = np.array([-0.1, 0.0, 0.9 * REFINE_TARGET, 1.1 * REFINE_TARGET, 3.9 * REFINE_TARGET,
                       4.1 * REFINE_TARGET, 24.0 * REFINE_TARGET])
    assert spatial.split_counts(excess).tolist() == [1, 1, 1, 2, 2, 3, 5]


def test_refine_grid_splits_all_at_once_and_adds_the_knots_inside() -> None:
    grid = np.linspace(0.0, 5.0, 11)  # knots 1..4 on the grid: none added
    excess = np.zeros(10)
    excess[3], excess[7] = 9.2 * REFINE_TARGET, 1.2 * REFINE_TARGET
    out = spatial.refine_grid(grid, excess, np.arange(1.0, 5.0))
    np.testing.assert_allclose(np.setdiff1d(out, grid), [1.625, 1.75, 1.875, 3.75])
    assert spatial.refine_grid(grid, np.zeros(10), np.arange(1.0, 5.0)) is grid
    grid = np.linspace(0.0, 5.0, 12)  # knots between grid points: only the split ones' added
    excess = np.zeros(11)
    excess[2] = 1.2 * REFINE_TARGET  # [0.909, 1.364] holds the knot 1
    added = np.setdiff1d(spatial.refine_grid(grid, excess, np.arange(1.0, 5.0)), grid)
    np.testing.assert_allclose(added, [1.0, 0.5 * (grid[2] + grid[3])])

"""Seeded random spatial paths: same seed, same path; joint paths through waypoints in 80% of
the Panda's ranges, at rest at the ends, inside the full ranges; object paths the pair follows
with margins."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.ik import arm_path
from torus_bench.paths.joint import check_joint_ranges, extremes
from torus_bench.paths.spatial_random import (
    MIN_LIMIT_MARGIN_RAD,
    MIN_SIGMA,
    RANGE_FRACTION,
    random_joint_path,
    random_object_path,
)
from torus_bench.paths.system_joints import check_loop_closure


@pytest.mark.parametrize("seed", range(6))
def test_random_joint_paths_follow_copps_protocol(seed: int) -> None:
    panda = build_spatial_system("panda")
    path = random_joint_path(seed, panda)
    again = random_joint_path(seed, panda)
    assert np.array_equal(path.control_points, again.control_points)
    assert not np.array_equal(path.control_points, random_joint_path(seed + 100, panda).control_points)
    lower, upper = panda.position_limits
    mid, half = 0.5 * (lower + upper), 0.5 * RANGE_FRACTION * (upper - lower)
    waypoints = path.evaluate(np.arange(path.s_end + 1))[0]  # the spline passes through them
    assert np.all(np.abs(waypoints - mid) <= half + 1e-12)
    q_s_ends = path.evaluate([0.0, path.s_end])[1]
    assert np.abs(q_s_ends).max() < 1e-12  # at rest at both ends
    check_joint_ranges(path, lower, upper, panda.joint_names)
    q_min, _, q_max, _ = extremes(path)
    assert np.all(q_min >= lower) and np.all(q_max <= upper)


@pytest.mark.parametrize("seed", range(2))
def test_random_object_paths_are_reachable_by_the_pair(seed: int) -> None:
    pair = build_spatial_system("panda-pair")
    path = random_object_path(seed, pair)
    assert np.array_equal(path.positions, random_object_path(seed, pair).positions)
    for arm in pair.arms:
        ap = arm_path(path, pair, arm)
        assert ap.min_sigma >= MIN_SIGMA and ap.min_limit_margin_rad >= MIN_LIMIT_MARGIN_RAD
        assert ap.max_position_error_m < 1e-9
    assert check_loop_closure(path, pair).max_position_m < 1e-9

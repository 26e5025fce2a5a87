"""Paths slow enough that s'^2 is ~1e-7 (a joint speed limit at the accepted floor, 1e-3
rad/s): the compiled planners plan them in scaled units (kernels.x_scale) and must agree with
toppra and pass the fine check as on fast paths. Before, `ra` lost its controllable set on 66
of 72 such problems (UR5, Panda, a UR10) and `ni` planned 960x a speed limit between grid
points: the clipping's absolute round-off (~eps x_cap) is as large as such an s'^2. Negative
control: with the scaling off, the same problems fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_random import random_joint_path
from torus_bench.planning import kernels
from torus_bench.planning.spatial import plan_spatial, solve_spatial, spatial_bounds

N = 200
REL = 5e-3  # ra, ni against toppra (its own seidel LPs, no scaling): 0.5%, as the compare suite
FLOOR = 1e-3  # [rad/s] the smallest joint speed limit the CLI accepts (model.limits.RATE_RANGES)


# example-robot-data's UR10, not one of robots/systems: the arm these failures were found on
UR10 = """\
name = "ur10"
[[arms]]
name = "arm"
urdf = "ur_description/urdf/ur10_robot.urdf"
hand_frame = "tool0"
joint_acceleration_rad_s2 = [5.0, 5.0, 5.0, 10.0, 10.0, 10.0]
[object]
size = [0.1, 0.1, 0.1]
mass = 1.0
"""
ARMS = ("panda", "ur5", "ur10")


@pytest.fixture(scope="module")
def arms(tmp_path_factory: pytest.TempPathFactory) -> dict:
    ur10 = tmp_path_factory.mktemp("ur10") / "ur10.toml"
    ur10.write_text(UR10)
    return {"panda": build_spatial_system("panda"), "ur5": build_spatial_system("ur5"),
            "ur10": build_spatial_system(ur10)}


def _slow(system, speed: float):
    b = spatial_bounds(system)
    return dataclasses.replace(b, limits=dataclasses.replace(
        b.limits, velocity=np.full(system.nv, speed)))


def _cases() -> list[tuple[str, int, float]]:
    rng = np.random.default_rng(23)
    return [(name, seed, speed) for name in ARMS for seed in range(4)
            for speed in (FLOOR, float(rng.uniform(FLOOR, 3 * FLOOR)))]


@pytest.mark.parametrize(("name", "seed", "speed"), _cases())
def test_slow_paths_agree_with_toppra_and_pass_the_check(arms: dict, name: str, seed: int,
                                                         speed: float) -> None:
    system = arms[name]
    path, bounds = random_joint_path(seed, system), _slow(system, speed)
    ref = solve_spatial(system, path, bounds, planner="toppra", gridpoints=N).duration
    for planner in ("ra", "ni"):
        got = solve_spatial(system, path, bounds, planner=planner, gridpoints=N).duration
        assert got == pytest.approx(ref, rel=REL), planner
    checked = plan_spatial(system, path, bounds, planner="ra", gridpoints=N)  # raises if broken
    assert checked.max_ratio <= 1.0 + 1e-3
    assert checked.duration > 100.0  # s'^2 ~ 1e-7: the motion takes minutes to hours


def test_the_scale_is_a_power_of_two_only_for_slow_paths(arms: dict) -> None:
    system = arms["panda"]
    path = random_joint_path(0, system)
    fast = kernels.kernel_polygons(_pd(system, path, spatial_bounds(system)), 1e6)
    assert fast.scale == 1.0  # the usual limits: the kernels' numbers as before, bit for bit
    slow = kernels.kernel_polygons(_pd(system, path, _slow(system, FLOOR)), 1e6)
    assert slow.scale < kernels.SCALE_BELOW and np.log2(slow.scale) == np.round(np.log2(slow.scale))
    live = slow.mvc[slow.mvc > 0]
    assert 1e-3 < np.median(live) / slow.scale < 1e3  # ~1 in the kernels' units
    assert np.median(live) < 1e-5  # the MVC itself in s'^2, scaled back


def _pd(system, path, bounds):
    from torus_bench.planning.spatial import spatial_dynamics

    return spatial_dynamics(system, path, path.grid(N), bounds)


def test_without_the_scaling_slow_paths_fail(arms: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """Negative control: x_scale pinned to 1 (the kernels' old units), the compiled planners
    lose slow paths, break their bounds, or miss toppra's duration by more than REL."""
    monkeypatch.setattr(kernels, "x_scale", lambda F, g: 1.0)
    broken = total = 0
    for name, seed, speed in _cases():
        system = arms[name]
        path, bounds = random_joint_path(seed, system), _slow(system, speed)
        ref = solve_spatial(system, path, bounds, planner="toppra", gridpoints=N).duration
        for planner in ("ra", "ni"):
            total += 1
            try:
                got = plan_spatial(system, path, bounds, planner=planner, gridpoints=N).duration
            except InfeasibleError:  # LimitCheckError (a bound broken between points) included
                broken += 1
                continue
            broken += abs(got / ref - 1.0) > REL
    assert broken >= 6  # 16 of 48 here (numba 0.68, 2026-12-22): a margin below

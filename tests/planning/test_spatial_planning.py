"""One 7-joint Panda (example-robot-data's URDF) on joint paths (issue 22, first slice): our
planners on the Panda's rows against toppra's own pipeline on the same spline, and the plan's
true bounds on a 10x finer grid.

toppra's own pipeline: its JointVelocityConstraint, JointAccelerationConstraint and
JointTorqueConstraint with Pinocchio's rnea of the same URDF as its callback (Interpolation
discretisation, seidel), on the same B-spline (wrapped as a toppra geometric path), at the
same grid. Tolerances: durations within 0.5% of toppra's (the issue's), our planners within
1e-4 of each other (the same rows), the true bounds within 1 + 1e-3 on the fine grid."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.joint import JointPath
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.paths.spatial_random import random_joint_path
from torus_bench.planning.spatial import plan_spatial, spatial_bounds
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.resources import repo_root

toppra = pytest.importorskip("toppra")

N = 1000
FILES = ("panda_reach", "panda_wave")


def _path(name: str) -> JointPath:
    loaded = load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / f"{name}.toml",
                               build_spatial_system("panda"))
    return loaded[0] if isinstance(loaded, tuple) else loaded


def toppra_duration(system, path: JointPath, gridpoints: int) -> float:
    """toppra's own pipeline on the same spline: its constraints, rnea as its torque callback."""
    import pinocchio as pin
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from toppra.interpolator import AbstractGeometricPath

    class Spline(AbstractGeometricPath):
        def __call__(self, ss, order=0):  # noqa: ANN001, ANN204 - toppra's interface
            scalar = np.ndim(ss) == 0
            out = path.evaluate(np.atleast_1d(np.asarray(ss, dtype=float)))[order]
            return out[0] if scalar else out

        @property
        def dof(self) -> int:
            return path.n_joints

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([path.s_start, path.s_end])

    model, data = system.pin_model, system.pin_model.createData()
    vel, acc, tau = system.velocity_limits, system.acceleration_limits, system.torque_limits
    interp = constraint.DiscretizationType.Interpolation
    constraints = [
        constraint.JointVelocityConstraint(np.column_stack([-vel, vel])),
        constraint.JointAccelerationConstraint(np.column_stack([-acc, acc]), interp),
        constraint.JointTorqueConstraint(lambda q, v, a: pin.rnea(model, data, q, v, a),
                                         np.column_stack([-tau, tau]), np.zeros(system.nv), interp),
    ]
    inst = algo.TOPPRA(constraints, Spline(), gridpoints=np.linspace(path.s_start, path.s_end,
                                                                    gridpoints),
                       solver_wrapper="seidel")
    sdd, sd, _ = inst.compute_parameterization(0.0, 0.0)
    assert sd is not None, inst.problem_data.return_code
    s = np.linspace(path.s_start, path.s_end, gridpoints)
    return float(np.sum(2.0 * np.diff(s) / (sd[:-1] + sd[1:])))


def _cases() -> list[tuple[str, JointPath]]:
    return [(name, _path(name)) for name in FILES] + [
        (f"random{seed}", random_joint_path(seed)) for seed in (0, 1, 2)]


@pytest.fixture(scope="module")
def panda():
    return build_spatial_system("panda")


@pytest.mark.parametrize("case", _cases(), ids=lambda c: c[0])
def test_the_panda_plans_as_toppra_does_and_keeps_its_bounds(panda, case) -> None:
    name, path = case
    ours = plan_spatial(panda, path, gridpoints=N)
    theirs = toppra_duration(panda, path, N)
    print(f"{name}: ra {ours.duration:.6f} s, toppra {theirs:.6f} s, max ratio {ours.max_ratio:.6f} "
          f"({ours.worst})")
    assert abs(ours.duration - theirs) / theirs <= 5e-3
    assert ours.max_ratio <= 1.0 + CHECK_TOL
    for planner in ("ni", "toppra", "copp"):
        if planner == "copp":
            pytest.importorskip("copp_py")
        other = plan_spatial(panda, path, gridpoints=N, planner=planner)
        assert abs(other.duration - ours.duration) / ours.duration <= 1e-4, planner


def test_the_limits_are_the_urdfs_and_franka_acceleration_limits(panda) -> None:
    bounds = spatial_bounds(panda)
    np.testing.assert_array_equal(bounds.torque_limits, [87.0] * 4 + [12.0] * 3)
    np.testing.assert_array_equal(bounds.limits.acceleration, [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])


def test_a_box_too_heavy_for_the_wrist_is_infeasible(panda) -> None:
    """Negative case: 30 kg in the hand needs more than the 12 N m wrist motors at rest."""
    with pytest.raises(InfeasibleError):
        plan_spatial(panda.with_payload(30.0), _path("panda_reach"), gridpoints=200)
    assert plan_spatial(panda.with_payload(0.5), _path("panda_reach"), gridpoints=200).duration > 0


@pytest.mark.parametrize("which", ["start_speed", "end_speed"])
def test_a_boundary_speed_above_the_mvc_names_that_end(panda, which: str) -> None:
    """As planar plans do: s* is the end whose maximum velocity curve is below the speed, with
    the rows that cap it (it was the hardest pose to hold at rest further on). Negative case:
    a speed below that cap plans."""
    from torus_bench.planning.spatial import grid_verdict, spatial_dynamics
    from torus_bench.studies.spatial import spatial_plan_bounds

    path = _path("panda_wave")
    end = path.grid(3)[0 if which == "start_speed" else -1]
    fast = spatial_plan_bounds(panda, **{which: 50.0})
    with pytest.raises(InfeasibleError, match="above the maximum velocity curve") as info:
        plan_spatial(panda, path, fast, gridpoints=200)
    assert info.value.s_star == end and info.value.bounds
    with pytest.raises(InfeasibleError, match="above the maximum velocity curve") as info:
        grid_verdict(panda, spatial_dynamics(panda, path, path.grid(200), fast))
    assert info.value.s_star == end
    slow = plan_spatial(panda, path, spatial_plan_bounds(panda, **{which: 0.3}), gridpoints=200)
    assert slow.max_ratio <= 1.0 + CHECK_TOL

"""toppra as its users run it (issue 23): toppra's own pipeline on one URDF arm along a joint path,
the reference the benchmark suite and bench_panda.py time our plans against.

Not a planner on our rows (planners/toppra_baseline.py is that): toppra builds its own rows from
its JointVelocityConstraint, JointAccelerationConstraint and JointTorqueConstraint with
Pinocchio's `rnea` of the same model as its callback (one Python call per grid point), both
second-order constraints with the Interpolation discretisation (the scheme of our segment rows),
the same B-spline wrapped as a toppra geometric path, the same uniform grid, seidel. Its
duration agrees with our planners' within 0.5% at N = 1000 (tests/planning/test_spatial_planning.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from torus_bench.errors import InfeasibleError, LimitError
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath

NAME = "toppra-native"


@dataclass(frozen=True)
class NativeSolve:
    """toppra's answer on the grid s: x = s'^2 (n,), u = s'' per segment (n-1,), the duration
    [s], and `timings` [s]: "setup" (constraints and instance), "solve" (its
    compute_parameterization, which calls rnea at every grid point)."""

    planner: str
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    duration: float
    timings: dict[str, float] = field(default_factory=dict)


def _geometric_path(path: JointPath) -> Any:
    from toppra.interpolator import AbstractGeometricPath

    class Spline(AbstractGeometricPath):
        def __call__(self, ss: Any, order: int = 0) -> np.ndarray:
            scalar = np.ndim(ss) == 0
            out = path.evaluate(np.atleast_1d(np.asarray(ss, dtype=float)))[order]
            return np.asarray(out[0] if scalar else out)

        @property
        def dof(self) -> int:
            return path.n_joints

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([path.s_start, path.s_end])

    return Spline()


def toppra_native(system: SpatialSystem, path: JointPath, gridpoints: int) -> NativeSolve:
    """Plan `path` rest to rest with toppra's own constraints (module docstring).

    Args:
        system: a one-arm SpatialSystem; its URDF efforts, velocity limits and the system
            file's acceleration limits are the bounds (spatial_bounds' rows).
        path: a JointPath of the arm's joints.
        gridpoints: toppra's uniform grid.

    Returns:
        The NativeSolve.

    Raises:
        LimitError: a system of two arms (toppra cannot hold the free internal wrench), a
            path of other joints. InfeasibleError: toppra found no parameterisation (s* is
            the path's start: toppra does not say where).
    """
    import pinocchio as pin
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    if len(system.arms) != 1:
        raise LimitError(f"{NAME} plans one arm; {system.name} has {len(system.arms)}")
    if path.n_joints != system.nv:
        raise LimitError(f"{system.name} plans joint paths of {system.nv} joints")
    t0 = time.perf_counter()
    model = system.pin_model
    data = model.createData()
    vel, acc, tau = system.velocity_limits, system.acceleration_limits, system.torque_limits
    interp = constraint.DiscretizationType.Interpolation
    s = np.linspace(path.s_start, path.s_end, int(gridpoints))
    constraints = [
        constraint.JointVelocityConstraint(np.column_stack([-vel, vel])),
        constraint.JointAccelerationConstraint(np.column_stack([-acc, acc]), interp),
        constraint.JointTorqueConstraint(lambda q, v, a: pin.rnea(model, data, q, v, a),
                                         np.column_stack([-tau, tau]), np.zeros(system.nv), interp),
    ]
    inst = algo.TOPPRA(constraints, _geometric_path(path), gridpoints=s, solver_wrapper="seidel")
    t1 = time.perf_counter()
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    t2 = time.perf_counter()
    if sd is None:
        raise InfeasibleError(f"toppra: {inst.problem_data.return_code}", s_star=path.s_start,
                              planner=NAME)
    x = np.maximum(np.asarray(sd, dtype=float), 0.0) ** 2
    duration = float(np.sum(2.0 * np.diff(s) / (np.sqrt(x[:-1]) + np.sqrt(x[1:]))))
    u = np.diff(x) / (2.0 * np.diff(s))  # toppra's own s'' per segment (x linear in s)
    return NativeSolve(NAME, s, x, u, duration,
                       {"setup": t1 - t0, "solve": t2 - t1})

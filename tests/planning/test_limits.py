"""Joint speed and acceleration limits, boundary speeds and the linear motor envelope: known
answers (toppra's own constraints), every planner, the fine-grid check, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError, LimitError, UnknownChoiceError
from torus_bench.model.limits import limit_joints, load_default_limits
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import WorkpiecePath, arm_joints
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.limits import LimitSpec
from torus_bench.planning.pipeline import plan, solve
from torus_bench.planning.problem import path_dynamics
from torus_bench.planning.trajectory import segment_times
from torus_bench.resources import repo_root


@pytest.fixture(scope="module")
def case1() -> WorkpiecePath:
    return load_path(repo_root() / "validation" / "paths" / "case1.toml")


def toppra_native(system, path: WorkpiecePath, n: int, v: float | None = None, a: float | None = None,
                  sd: tuple[float, float] = (0.0, 0.0)) -> float:
    """toppra's own JointTorque/JointVelocity/JointAcceleration constraints on a spline through
    the arm's joint samples (Interpolation, seidel): the duration."""
    import pinocchio as pin
    import toppra
    import toppra.algorithm
    import toppra.constraint as tc

    s = path.grid(n)
    q = arm_joints(path, system.arms[0], s, None).q
    model, data = system.pin_model, system.pin_data
    T = system.torque_limits
    scheme = tc.DiscretizationType.Interpolation
    cons = [tc.JointTorqueConstraint(lambda q_, v_, a_: pin.rnea(model, data, q_, v_, a_),
                                     np.c_[-T, T], np.zeros(3), discretization_scheme=scheme)]
    if v is not None:
        cons.append(tc.JointVelocityConstraint(np.c_[-np.full(3, v), np.full(3, v)]))
    if a is not None:
        cons.append(tc.JointAccelerationConstraint(np.c_[-np.full(3, a), np.full(3, a)],
                                                   discretization_scheme=scheme))
    inst = toppra.algorithm.TOPPRA(cons, toppra.SplineInterpolator(s, q), gridpoints=s,
                                   solver_wrapper="seidel")
    _, sdv, _ = inst.compute_parameterization(*sd)
    assert sdv is not None
    return float(np.sum(segment_times(s, sdv**2)))


@pytest.mark.parametrize(("native", "spec"), [
    (dict(v=5.0), LimitSpec(joint_velocity=5.0)),
    (dict(a=60.0), LimitSpec(joint_acceleration=60.0)),
    (dict(sd=(0.8, 0.5)), LimitSpec(start_speed=0.8, end_speed=0.5)),
])
def test_known_answer_toppra_native_constraints(native: dict, spec: LimitSpec, case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    expected = toppra_native(system, case1, 500, **native)
    free = solve(system, case1, gridpoints=500).duration
    got = solve(system, case1, Bounds.for_system(system, limits=spec), gridpoints=500).duration
    assert got == pytest.approx(expected, rel=5e-3)
    assert abs(got - free) > 0.01 * free  # the bound changes the answer: the comparison means something


def test_loose_velocity_limit_changes_nothing(case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    free = solve(system, case1, gridpoints=100).duration
    loose = solve(system, case1, Bounds.for_system(system, limits=LimitSpec(joint_velocity=1e4)),
                  gridpoints=100).duration
    assert loose == pytest.approx(free, rel=1e-9, abs=0)


@pytest.mark.parametrize("kind", ["speed", "acceleration"])
def test_binding_limit_peak_equals_limit(kind: str, case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    free = plan(system, case1, gridpoints=200)
    limit = 0.5 * (free.max_joint_speed if kind == "speed" else free.max_joint_acceleration)
    spec = LimitSpec(joint_velocity=limit) if kind == "speed" else LimitSpec(joint_acceleration=limit)
    traj = plan(system, case1, Bounds.for_system(system, limits=spec), gridpoints=200)
    peak = traj.max_joint_speed if kind == "speed" else traj.max_joint_acceleration
    assert traj.duration > 1.02 * free.duration
    assert peak == pytest.approx(limit, rel=1e-3)
    traj.check()
    assert any(n.endswith(kind) for n in traj.row_names)


def test_pair_limits_all_six_joints_including_passive_wrist(case1: WorkpiecePath) -> None:
    system = build_system("pair", 20.0)
    assert limit_joints("pair") == ("left_theta", "left_phi", "left_psi", "right_theta", "right_phi",
                                    "right_psi")
    free = plan(system, case1, gridpoints=100)
    j = limit_joints("pair").index("right_psi")
    # the passive wrist follows from the path: psi_r = alpha + pi - theta_r - phi_r, alpha the
    # left hand's angle theta_l + phi_l + psi_l
    qd = free.joint_qd
    assert np.allclose(qd[:, j], qd[:, :3].sum(axis=1) - qd[:, 3] - qd[:, 4], atol=1e-9)
    assert free.peak_joint_speed[j] > 1.0
    limit = 0.6 * free.peak_joint_speed[j]
    v = [math.inf] * 6
    v[j] = limit
    traj = plan(system, case1, Bounds.for_system(system, limits=LimitSpec(joint_velocity=tuple(v))),
                gridpoints=100)
    assert traj.peak_joint_speed[j] == pytest.approx(limit, rel=1e-3)
    assert traj.duration > free.duration
    traj.check()


@pytest.mark.parametrize("system_name", ["left", "pair"])
@pytest.mark.parametrize("spec", [
    LimitSpec(joint_velocity=4.0), LimitSpec(joint_acceleration=50.0),
    LimitSpec(start_speed=0.5, end_speed=0.4), LimitSpec(motor_model="linear"),
], ids=["speed", "acceleration", "boundary", "linear"])
def test_planners_agree_with_each_new_bound(system_name: str, spec: LimitSpec, case1: WorkpiecePath) -> None:
    system = build_system(system_name, 4.5 if system_name == "left" else 20.0)
    n = 100 if system_name == "left" else 40
    d = {p: solve(system, case1, Bounds.for_system(system, limits=spec), planner=p, gridpoints=n).duration
         for p in ("ra", "ni", "toppra", "copp")}
    for p in ("ni", "toppra", "copp"):
        assert d[p] == pytest.approx(d["ra"], rel=5e-3), d


def test_boundary_speeds_are_kept(case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    traj = plan(system, case1,
                Bounds.for_system(system, limits=LimitSpec(start_speed=0.7, end_speed=0.3)),
                gridpoints=100)
    assert traj.sd[0] == pytest.approx(0.7, rel=1e-9) and traj.sd[-1] == pytest.approx(0.3, rel=1e-9)
    assert np.linalg.norm(traj.qd[0]) > 0.1 and np.linalg.norm(traj.qd[-1]) > 0.05  # moving
    traj.check()


def test_start_speed_above_mvc_is_infeasible_with_reason(case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    for planner in ("ra", "toppra"):
        with pytest.raises(InfeasibleError, match="above the maximum velocity curve") as info:
            solve(system, case1, Bounds.for_system(system, limits=LimitSpec(start_speed=100.0)),
                  planner=planner, gridpoints=50)
        assert info.value.s_star == pytest.approx(0.0) and info.value.bounds


def test_start_speed_below_mvc_but_not_controllable(case1: WorkpiecePath) -> None:
    """Fast enough to be held at s = 0 but too fast to stop by the end: no planner plans it."""
    from torus_bench.planning.lp import LPSolver
    from torus_bench.planning.planners.base import maximum_velocity_curve
    from torus_bench.planning.planners.ra import ReachabilityPlanner
    from torus_bench.planning.segments import segment_rows

    case3 = load_path(repo_root() / "validation" / "paths" / "case3.toml")
    system = build_system("left", 4.5)
    pd = path_dynamics(system, case3, case3.grid(50), Bounds.for_system(system))
    rows = segment_rows(pd)
    mvc0 = maximum_velocity_curve(rows, LPSolver())[0]
    hi0 = ReachabilityPlanner().controllable_sets(pd, rows)[1][0]
    assert hi0 < 0.9 * mvc0
    start = math.sqrt(0.5 * (hi0 + mvc0))
    for planner in ("ra", "ni", "toppra", "copp"):
        with pytest.raises(InfeasibleError):
            solve(system, case3, Bounds.for_system(system, limits=LimitSpec(start_speed=start)),
                  planner=planner, gridpoints=50)
    with pytest.raises(InfeasibleError, match="controllable"):
        solve(system, case3, Bounds.for_system(system, limits=LimitSpec(start_speed=start)),
              gridpoints=50)


def test_linear_motor_with_huge_no_load_speed_equals_peak(case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    peak = solve(system, case1, gridpoints=100).duration
    linear = solve(system, case1,
                   Bounds.for_system(system, limits=LimitSpec(motor_model="linear", no_load_speed=1e9)),
                   gridpoints=100).duration
    assert linear == pytest.approx(peak, rel=2e-6)


def test_linear_motor_grows_duration_and_keeps_true_envelope(case1: WorkpiecePath) -> None:
    system = build_system("left", 4.5)
    spec = LimitSpec(motor_model="linear", no_load_speed=(15.0, 20.0, 30.0))
    peak = plan(system, case1, gridpoints=100)
    traj = plan(system, case1, Bounds.for_system(system, limits=spec), gridpoints=100)
    assert traj.duration > 1.05 * peak.duration
    traj.check()  # against the TRUE envelope |tau|/T + |v|/w <= 1
    lim = traj.limits
    true = np.abs(traj.tau) / lim_T(system) + np.abs(traj.motor_speed) / lim.no_load_speed
    assert true.max() == pytest.approx(1.0, abs=2e-3)  # it binds somewhere
    assert traj.info["motor_refinement"]["converged"]
    # the peak plan breaks the same envelope: the negative control at planning level
    peak_true = np.abs(peak.tau) / lim_T(system) + np.abs(peak.qd @ system.B) / lim.no_load_speed
    assert peak_true.max() > 1.05


def lim_T(system) -> np.ndarray:
    return system.torque_limits


def test_bad_limit_inputs() -> None:
    with pytest.raises(LimitError):
        LimitSpec(joint_velocity=0.0)
    with pytest.raises(LimitError):
        LimitSpec(joint_acceleration=-1.0)
    with pytest.raises(LimitError):
        LimitSpec(joint_velocity=float("nan"))
    with pytest.raises(LimitError):
        LimitSpec(start_speed=-0.1)
    with pytest.raises(UnknownChoiceError):
        LimitSpec(motor_model="quadratic")
    with pytest.raises(LimitError, match="2 values for 3"):
        LimitSpec(joint_velocity=(1.0, 2.0)).resolve("left")
    with pytest.raises(LimitError, match="6 entries"):
        LimitSpec(no_load_speed=(1.0, 2.0, 3.0), motor_model="linear").resolve("pair")


def test_default_limits_are_off_with_documented_no_load_guesses() -> None:
    for name in ("left", "right", "pair"):
        d = load_default_limits(name)
        assert d.motor_model == "peak" and np.all(np.isinf(d.velocity)) and np.all(np.isinf(d.acceleration))
        assert np.all(np.isfinite(d.no_load_speed)) and d.no_load_speed.size == (6 if name == "pair" else 3)


def test_ni_joins_a_velocity_limited_arc_like_ra() -> None:
    """Case 1, left arm, |q'| <= 5 rad/s, N = 100: the forward curve meets the goal's curve
    tangentially on a velocity-limited arc, where the compiled ni's join test once decided on
    round-off (infeasible at s = 0.5455 while ra and toppra planned). Now it plans, as ra."""
    from torus_bench.paths.files import load_path
    from torus_bench.planning.limits import LimitSpec
    from torus_bench.planning.pipeline import solve
    from torus_bench.resources import repo_root

    path = load_path(repo_root() / "validation" / "paths" / "case1.toml")
    system = build_system("left", 2.0)
    spec = LimitSpec(joint_velocity=5.0)
    d = {p: solve(system, path, Bounds.for_system(system, limits=spec), planner=p, gridpoints=100).duration
         for p in ("ra", "ni", "toppra")}
    assert d["ni"] == pytest.approx(d["ra"], rel=1e-6) and d["toppra"] == pytest.approx(d["ra"], rel=1e-6)

"""Planning against known answers: a closed-form rest-to-rest time, limits re-checked between
grid points, torques re-derived by Pinocchio's inverse dynamics, infeasibility with s*, grid
convergence, a check that catches a bad trajectory, and typed errors for bad input.

Runtime: planning the pair costs ~1.5 s per 100 grid points here, so the pair runs at N = 200
once per bound setting (module fixture) and everything else uses single arms.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pinocchio as pin
import pytest

from torus_bench.errors import InfeasibleError, LimitError, LimitViolation, UnknownChoiceError
from torus_bench.model.dynamics import actuation_and_loop, loop_residual
from torus_bench.model.kinematics import BAR_LENGTH, LINK_K, LINK_L, forward_kinematics, inverse_kinematics
from torus_bench.model.system import System, build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import ArcPath, BSplinePath, arm_joints
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.planning.planners.base import get_planner
from torus_bench.planning.trajectory import ACTIVE_TOL, CHECK_TOL, Trajectory
from torus_bench.resources import repo_root

CASE1 = repo_root() / "validation" / "paths" / "case1.toml"
M_K, M_L = 29.5, 6.81  # [kg] links K and L (paper's table)
ARM_PAYLOAD = 2.0  # [kg] feasible for each arm alone on case 1
PAIR_PAYLOAD = 10.0  # [kg] moderate for the pair; its grip forces reach ~1000 N unbounded
FORCE_LIMIT = 200.0  # [N] the paper's bounded case
N_CHECK = 200  # planning grid of the fine-grid tests


def planners_available() -> list[str]:
    names = []
    for name in ("ra", "ni"):
        try:
            get_planner(name)
        except UnknownChoiceError:
            continue
        names.append(name)
    return names


@functools.cache
def case1() -> BSplinePath:
    return load_path(CASE1)


@pytest.fixture(scope="module")
def case1_plans() -> dict[tuple[str, float | None], tuple[System, Trajectory]]:
    """case 1 planned by `ra` at N = 200 for each system (pair with and without 200 N)."""
    out = {}
    for name, payload, limit in (("left", ARM_PAYLOAD, None), ("right", ARM_PAYLOAD, None),
                                 ("pair", PAIR_PAYLOAD, None), ("pair", PAIR_PAYLOAD, FORCE_LIMIT)):
        system = build_system(name, payload)
        out[(name, limit)] = (system, plan(system, case1(), Bounds.for_system(system, limit),
                                           gridpoints=N_CHECK))
    return out


# --- closed form -------------------------------------------------------------------------------

Q0 = np.array([0.5, -1.3, 0.4])  # [rad] left arm at the start of the arc
DTHETA = 1.2  # [rad] the arc's rotation
ARC_PAYLOAD = 5.0  # [kg]


def shoulder_inertia(phi: float, psi: float, payload: float) -> float:
    """Inertia [kg m^2] about the left shoulder axis of links K, L and the bar held rigidly.

    Each body is a uniform slender rod (the model's inertias: m l^2 / 12 about the centre).
    With the elbow and wrist angles fixed the three bodies turn as one rigid body about the
    shoulder, and its inertia is the sum of each rod's I_c + m d^2 (parallel axis), d the
    distance from the shoulder to the rod's centre, in the frame of link K (theta = 0):
      K: centre at K/2                                  -> m_K K^2/12 + m_K K^2/4 = m_K K^2/3
      L: centre c_L = K e(0) + L/2 e(phi)               -> m_L L^2/12 + m_L |c_L|^2
      H: centre c_H = K e(0) + L e(phi) + H/2 e(phi+psi) -> m H^2/12 + m |c_H|^2
    with e(a) = (cos a, sin a). None of it depends on theta, so I is constant along the arc.
    """

    def e(a: float) -> np.ndarray:
        return np.array([np.cos(a), np.sin(a)])

    c_l = LINK_K * e(0.0) + 0.5 * LINK_L * e(phi)
    c_h = LINK_K * e(0.0) + LINK_L * e(phi) + 0.5 * BAR_LENGTH * e(phi + psi)
    return (M_K * LINK_K**2 / 3.0
            + M_L * LINK_L**2 / 12.0 + M_L * float(c_l @ c_l)
            + payload * BAR_LENGTH**2 / 12.0 + payload * float(c_h @ c_h))


def shoulder_arc() -> ArcPath:
    """The bar turning rigidly about the LEFT base (-0.25, 0) by DTHETA, starting at Q0."""
    wrist, hand = forward_kinematics("left", Q0)
    centre = wrist[0] + 0.5 * BAR_LENGTH * np.array([np.cos(hand[0]), np.sin(hand[0])])
    return ArcPath((float(centre[0]), float(centre[1]), float(hand[0])), (-0.25, 0.0), rate=1.0,
                   s_end=DTHETA, name="shoulder arc", elbow={"left": -1})


@pytest.mark.parametrize("planner", ["ra", "ni"])
def test_closed_form_shoulder_only_rest_to_rest(planner: str) -> None:
    """Gravity 0, elbow and wrist limits x1000: only the shoulder binds; with constant inertia
    I the fastest rest-to-rest turn by dtheta is bang-bang, T = 2 sqrt(dtheta I / tau_max)."""
    if planner not in planners_available():
        pytest.skip(f"planner {planner!r} not available")
    system = build_system("left", ARC_PAYLOAD, gravity=0.0)
    limits = system.torque_limits * np.array([1.0, 1000.0, 1000.0])
    system = system.with_torque_limits(limits)
    path = shoulder_arc()
    inertia = shoulder_inertia(Q0[1], Q0[2], ARC_PAYLOAD)
    # the derivation against Pinocchio's mass matrix at a pose of the arc (rounding of the
    # MJCF's 10-digit inertias only)
    q_mid = arm_joints(path, "left", np.array([0.5 * DTHETA])).q[0]
    M = pin.crba(system.pin_model, system.pin_data, q_mid)
    assert M[0, 0] == pytest.approx(inertia, rel=1e-9)
    expected = 2.0 * np.sqrt(DTHETA * inertia / limits[0])  # [s]

    traj = plan(system, path, planner=planner, gridpoints=500)

    assert traj.duration == pytest.approx(expected, rel=2e-3)  # issue 4: 0.2 % at N = 500
    # measured with ra: 1.6e-6 relative; a tighter bound keeps regressions visible
    assert traj.duration == pytest.approx(expected, rel=1e-4)
    # only theta moves: phi and psi constant, theta linear in s from Q0[0]
    q = traj.arm_q["left"]
    np.testing.assert_allclose(q[:, 1:], np.broadcast_to(Q0[1:], q[:, 1:].shape), atol=1e-9)
    np.testing.assert_allclose(q[:, 0], Q0[0] + traj.s, atol=1e-9)
    # bang-bang on the shoulder: +tau_max then -tau_max, the elbow and wrist far from theirs
    ratios = np.abs(traj.tau) / limits
    assert np.max(ratios[:, 1:]) < 1e-2
    assert traj.max_torque_ratio <= 1.0 + CHECK_TOL
    assert np.median(ratios[:, 0]) > 1.0 - 1e-6


# --- limits between grid points ----------------------------------------------------------------

@pytest.mark.parametrize("key", [("left", None), ("right", None), ("pair", None),
                                 ("pair", FORCE_LIMIT)], ids=lambda k: f"{k[0]}-{k[1]}")
def test_fine_grid_within_limits(key: tuple[str, float | None], case1_plans) -> None:
    system, traj = case1_plans[key]
    assert traj.gridpoints == N_CHECK and traj.fine >= 10
    assert traj.t.size == (N_CHECK - 1) * (traj.fine + 1)  # 10 x finer, both segment ends
    traj.check()
    tau_ratio = np.max(np.abs(traj.tau) / system.torque_limits)  # [-] computed here, not stored
    assert tau_ratio <= 1.0 + CHECK_TOL
    np.testing.assert_allclose(traj.bound_ratios(), traj.ratios, rtol=0, atol=1e-12)
    if system.name == "pair":
        forces = traj.grip.reshape(-1, 2, 3)[:, :, :2]  # [N] (fx, fz) of each hand
        if key[1] is None:
            assert np.max(np.abs(forces)) > 2.0 * FORCE_LIMIT  # the bound below is meaningful
        else:
            assert np.max(np.abs(forces)) <= FORCE_LIMIT * (1.0 + CHECK_TOL)
    # the theory's count of active bounds is reported for most of the motion
    assert 0.0 < traj.saturated_fraction <= 1.0


def test_force_limit_slows_the_pair(case1_plans) -> None:
    free = case1_plans[("pair", None)][1].duration
    bounded = case1_plans[("pair", FORCE_LIMIT)][1].duration
    assert bounded > free * 1.01  # [s] the 200 N bound costs time (measured +6.8 % at 10 kg)


def test_single_arm_torques_equal_rnea(case1_plans) -> None:
    """tau = rnea(q, qd, qdd) at every fine sample (B = I for an arm) to 1e-6 N m, and q, qd,
    qdd themselves re-derived: q by IK of the path's pose, qd, qdd by central differences of it."""
    system, traj = case1_plans[("left", None)]
    np.testing.assert_array_equal(system.B, np.eye(3))
    model, data = system.pin_model, system.pin_data
    tau = np.array([pin.rnea(model, data, q, v, a) for q, v, a in zip(traj.q, traj.qd, traj.qdd,
                                                                        strict=True)])
    np.testing.assert_allclose(tau, traj.tau, rtol=0, atol=1e-6)  # [N m]

    path = case1()
    idx = np.arange(5, traj.s.size - 5, 37)
    s = traj.s[idx]
    h = 1e-4

    def ik(sv: np.ndarray) -> np.ndarray:
        x, _, _ = path.evaluate(sv)
        ends = x[:, :2] - 0.5 * BAR_LENGTH * np.stack([np.cos(x[:, 2]), np.sin(x[:, 2])], axis=1)
        q = inverse_kinematics("left", ends, x[:, 2], path.elbow["left"])
        return np.unwrap(q, axis=0) if q.shape[0] > 1 else q

    q0, qp, qm = ik(s), ik(s + h), ik(s - h)
    q_s = (qp - qm) / (2 * h)
    q_ss = (qp - 2 * q0 + qm) / h**2
    wrap = np.round((traj.q[idx] - q0) / (2 * np.pi)) * 2 * np.pi
    np.testing.assert_allclose(traj.q[idx], q0 + wrap, atol=1e-9)  # [rad]
    sd, sdd = traj.sd[idx], traj.sdd[idx]
    qd = q_s * sd[:, None]
    qdd = q_s * sdd[:, None] + q_ss * (sd**2)[:, None]
    np.testing.assert_allclose(traj.qd[idx], qd, rtol=1e-6, atol=1e-6)  # [rad/s]
    np.testing.assert_allclose(traj.qdd[idx], qdd, rtol=1e-5, atol=1e-3)  # [rad/s^2]
    tau_fd = np.array([pin.rnea(model, data, traj.q[j], qd[i], qdd[i]) for i, j in enumerate(idx)])
    np.testing.assert_allclose(tau_fd, traj.tau[idx], rtol=0, atol=1e-2)  # [N m]
    # time and path speed agree: within a segment (constant s''), ds/dt = mean of s'
    seg = traj.fine + 1
    ds, dt = np.diff(traj.s.reshape(-1, seg), axis=1), np.diff(traj.t.reshape(-1, seg), axis=1)
    sd_seg = traj.sd.reshape(-1, seg)
    np.testing.assert_allclose(ds, dt * 0.5 * (sd_seg[:, 1:] + sd_seg[:, :-1]), atol=1e-12)


def test_single_arm_limits_at_random_points_between_samples(case1_plans) -> None:
    """Between the check's own samples: random s in every segment, state from the grid profile
    (x = x_i + 2 u_i (s - s_i)), torques by rnea: max |tau|/limit <= 1 + 1e-3."""
    rng = np.random.default_rng(7)
    for arm in ("left", "right"):
        system, traj = case1_plans[(arm, None)]
        s_g, x_g, u_g = traj.grid_s, traj.grid_x, traj.grid_u
        i = np.repeat(np.arange(u_g.size), 3)
        s = s_g[i] + rng.uniform(0.0, 1.0, i.size) * np.diff(s_g)[i]
        x = np.maximum(x_g[i] + 2.0 * u_g[i] * (s - s_g[i]), 0.0)
        joints = arm_joints(case1(), arm, s)
        sd = np.sqrt(x)
        model, data = system.pin_model, system.pin_data
        tau = np.array([pin.rnea(model, data, joints.q[k], joints.q_s[k] * sd[k],
                                 joints.q_s[k] * u_g[i[k]] + joints.q_ss[k] * x[k])
                        for k in range(s.size)])
        assert np.max(np.abs(tau) / system.torque_limits) <= 1.0 + CHECK_TOL


@pytest.mark.parametrize("limit", [None, FORCE_LIMIT], ids=["free", "200N"])
def test_pair_equations_of_motion_hold(limit: float | None, case1_plans) -> None:
    """B tau + J^T lam = rnea(q, qd, qdd) with lam from least squares (the residual must vanish:
    3 conditions on the 5 coordinates), the loop closed at q, lam the right hand's grip force,
    and the bar's Newton equation for the sum of both hands' forces."""
    system, traj = case1_plans[("pair", limit)]
    model, data = system.pin_model, system.pin_data
    p = system.n_actuators
    worst = 0.0
    idx = np.arange(0, traj.s.size, 5)
    for j in idx:
        q, v, a = traj.q[j], traj.qd[j], traj.qdd[j]
        assert np.max(np.abs(loop_residual(system, q))) < 1e-9  # [m, rad]
        A = actuation_and_loop(system, q)
        rhs = pin.rnea(model, data, q, v, a)
        lam, *_ = np.linalg.lstsq(A[:, p:], rhs - A[:, :p] @ traj.tau[j], rcond=None)
        residual = rhs - A[:, :p] @ traj.tau[j] - A[:, p:] @ lam
        worst = max(worst, float(np.max(np.abs(residual))))
        np.testing.assert_allclose(lam, traj.grip[j, 3:5], rtol=1e-6, atol=1e-6)  # [N]
    assert worst < 1e-6  # [N m]
    # Newton for the bar: F_left + F_right = m (a_c + g z)
    x, x_s, x_ss = case1().evaluate(traj.s)
    a_c = x_s[:, :2] * traj.sdd[:, None] + x_ss[:, :2] * (traj.sd**2)[:, None]
    total = traj.grip[:, 0:2] + traj.grip[:, 3:5]
    expected = PAIR_PAYLOAD * (a_c + np.array([0.0, system.gravity]))
    np.testing.assert_allclose(total, expected, rtol=0, atol=1e-6)  # [N]


# --- infeasible and payload 0 ------------------------------------------------------------------

def test_far_too_heavy_payload_is_infeasible_with_s_star() -> None:
    path = case1()
    with pytest.raises(InfeasibleError) as info:
        plan(build_system("left", 500.0), path, gridpoints=100)
    exc = info.value
    assert path.s_start <= exc.s_star <= path.s_end
    assert exc.bounds and all(b.endswith("torque") for b in exc.bounds)
    assert exc.planner == "ra"
    assert f"{exc.s_star:.4f}" in str(exc)


@pytest.mark.parametrize("name", ["left", "right"])
def test_zero_payload_plans(name: str) -> None:
    traj = plan(build_system(name, 0.0), case1(), gridpoints=100)
    traj.check()
    assert 0.1 < traj.duration < 1.0  # [s] case 1 takes ~0.3 s for an arm
    assert traj.payload == 0.0


# --- grid refinement ---------------------------------------------------------------------------

def test_duration_converges_with_the_grid() -> None:
    system = build_system("left", ARM_PAYLOAD)
    durations = {n: plan(system, case1(), gridpoints=n).duration for n in (250, 500, 1000)}
    values = np.array(list(durations.values()))
    spread = (values.max() - values.min()) / values.min()
    assert spread < 5e-3, durations  # measured 0.18 %
    # and it converges: the finer step changes less than the coarser one
    assert abs(durations[1000] - durations[500]) < abs(durations[500] - durations[250])


# --- the check itself --------------------------------------------------------------------------

def test_check_catches_scaled_torques(case1_plans) -> None:
    _, traj = case1_plans[("left", None)]
    traj.check()
    bad = dataclasses.replace(traj, tau=traj.tau * 1.01)
    with pytest.raises(LimitViolation) as info:
        bad.check()
    assert info.value.ratio > 1.0 + CHECK_TOL
    assert info.value.what.endswith("torque")


def test_check_catches_grip_forces_beyond_the_limit(case1_plans) -> None:
    _, traj = case1_plans[("pair", FORCE_LIMIT)]
    traj.check()
    grip = traj.grip.copy()
    grip[:, 0:2] *= 1.05
    with pytest.raises(LimitViolation, match="grip"):
        dataclasses.replace(traj, grip=grip).check()


# --- bad input ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def left_arm() -> System:
    return build_system("left", ARM_PAYLOAD)


@pytest.mark.parametrize("gridpoints", [2, 0, -5, 2.5])
def test_too_few_gridpoints(gridpoints: float, left_arm: System) -> None:
    with pytest.raises(LimitError, match="gridpoints"):
        plan(left_arm, case1(), gridpoints=gridpoints)  # type: ignore[arg-type]


@pytest.mark.parametrize("limit", [-200.0, 0.0, float("nan"), float("inf")])
def test_bad_force_limit(limit: float) -> None:
    with pytest.raises(LimitError, match="force_limit"):
        plan(build_system("pair", 1.0), case1(), Bounds.for_system(build_system("pair", 1.0), limit),
             gridpoints=10)


def test_force_limit_on_a_single_arm(left_arm: System) -> None:
    with pytest.raises(LimitError, match="pair"):
        plan(left_arm, case1(), Bounds.for_system(left_arm, 200.0), gridpoints=10)


def test_unknown_planner(left_arm: System) -> None:
    with pytest.raises(UnknownChoiceError, match="choose one of") as info:
        plan(left_arm, case1(), gridpoints=10, planner="bobrow")
    assert "ra" in info.value.choices


def test_active_bounds_name_the_saturated_motor() -> None:
    """Bobrow: at almost every instant at least 1 + p - d = 1 bound of a single arm is active.
    On the 10x finer grid a saturated torque sags between grid points by O(ds^2) (it is at its
    limit at both ends of each segment), below the 0.5% activity tolerance on part of each
    segment: measured 0.89 of the time at N = 500, 0.98 at N = 1000. The per-row flags and the
    count agree, and at the segment ends (where the LPs hold the bounds, each segment's u at
    both of its ends) some bound is active on almost every segment."""
    traj = plan(build_system("left", 2.0), load_path("validation/paths/case1.toml"), gridpoints=500)
    assert traj.active.shape == traj.ratios.shape
    # the count from what the trajectory carries equals the count from the problem's own rows
    assert np.array_equal(traj.active_count, (traj.ratios >= 1.0 - ACTIVE_TOL).sum(axis=1))
    assert traj.saturated_fraction > 0.85
    per_segment = traj.active.reshape(-1, traj.fine + 1, len(traj.row_names))
    ends = per_segment[:, [0, -1]].any(axis=(1, 2))  # either end of each segment
    assert np.mean(ends) > 0.99

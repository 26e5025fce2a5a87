"""Dynamics against known answers: MuJoCo on the same MJCF, hand statics, finite differences,
Pinocchio's own constraint dynamics and the bar's Newton-Euler equations."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import HALF_BAR, PAIR_POSES, loop_velocity_basis, pair_configuration

from torus_bench.model import dynamics as dyn
from torus_bench.model.kinematics import forward_kinematics
from torus_bench.model.system import System

G = 9.81  # [m/s^2]
M_K, M_L = 29.5, 6.81  # [kg] paper's table
K, L, H = 0.6136, 0.5128, 0.7620  # [m] paper's table
N_STATES = 50


def mujoco_terms(system: System, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's dense M(q) [kg m^2] and bias qfrc_bias(q, v) [N m] (Coriolis + gravity).

    Only the stages that make them (no factorisation: at payload 0 the single arm's M is
    singular by design and mj_forward would warn)."""
    m, d = system.mj_model, system.mj_data
    d.qpos[:] = q
    d.qvel[:] = v
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_makeM(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_rne(m, d, 0, d.qfrc_bias)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M, d.qfrc_bias.copy()


def random_closed_state(
    system: System, rng: np.random.Generator, pose_index: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, a) of the pair consistent with the loop: J v = 0 and J a + Jdot v = 0."""
    q = pair_configuration(PAIR_POSES[pose_index % len(PAIR_POSES)])
    J = dyn.loop_jacobian(system, q)
    N = loop_velocity_basis(J)
    v = N @ rng.normal(scale=1.0, size=N.shape[1])
    drift = dyn.loop_drift(system, q, v)
    a = N @ rng.normal(scale=3.0, size=N.shape[1]) - np.linalg.pinv(J) @ drift
    return q, v, a


# --- Pinocchio vs MuJoCo -----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["left", "right", "pair"])
def test_mass_matrix_and_bias_match_mujoco(
    systems: dict[str, System], rng: np.random.Generator, name: str
) -> None:
    """M(q) (pin.crba via chain_terms) vs mujoco.mj_fullM, and h(q, v) (Pinocchio nle) vs
    d.qfrc_bias, on 50 random states per payload; payloads 0, 5 and 100 kg made with
    System.with_payload (model copies, no re-parse). Tolerance: ||diff|| <= 1e-9 ||MuJoCo value|| (relative,
    Frobenius / Euclidean norm; + 1e-12 N m absolute for h near zero)."""
    system = systems[name]
    bar = system.mj_model.body("bar").id
    worst = 0.0
    for payload in (0.0, 5.0, 100.0):
        system = systems[name].with_payload(payload)
        assert system.mj_model.body_mass[bar] == payload  # MuJoCo's model follows
        assert system.pin_model.inertias[system.pin_model.getJointId(
            system.joint_names[2])].mass == payload
        for _ in range(N_STATES):
            q = rng.uniform(-np.pi, np.pi, system.nv)
            v = rng.uniform(-3.0, 3.0, system.nv)
            terms = dyn.chain_terms(system, q, v)
            M_mj, h_mj = mujoco_terms(system, q, v)
            err_M = np.linalg.norm(terms.M - M_mj) / np.linalg.norm(M_mj)
            err_h = np.linalg.norm(terms.h - h_mj) / (np.linalg.norm(h_mj) + 1e-12)
            assert err_M < 1e-9, (payload, q)
            assert err_h < 1e-9, (payload, q, v)
            worst = max(worst, err_M, err_h)
    assert systems[name].payload == 5.0  # the fixture's system is a value: untouched
    print(f"{name}: worst relative M/h difference {worst:.2e}")


def test_payload_changes_dynamics(systems: dict[str, System]) -> None:
    """A payload change reaches both engines: the wrist's gravity torque of the stretched
    left arm grows by exactly dm g H/2 [N m] (1e-9 N m)."""
    q = np.zeros(3)
    system = systems["left"].with_payload(5.0)
    h5, h5_mj = dyn.chain_terms(system, q, q).h, mujoco_terms(system, q, q)[1]
    system = system.with_payload(12.0)
    h12, h12_mj = dyn.chain_terms(system, q, q).h, mujoco_terms(system, q, q)[1]
    expected = 7.0 * G * H / 2
    assert h12[2] - h5[2] == pytest.approx(expected, abs=1e-9)
    assert h12_mj[2] - h5_mj[2] == pytest.approx(expected, abs=1e-9)


# --- statics by hand ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "theta"), [("left", 0.0), ("left", np.pi), ("right", np.pi), ("right", 0.0)]
)
def test_stretched_arm_statics_by_hand(systems: dict[str, System], name: str, theta: float) -> None:
    """Arm stretched horizontally (q = (theta, 0, 0), theta = 0 or pi) holding the bar at rest.

    Holding torque of joint j = g * sum over the links outboard of j of m_b (x_b - x_j):
    the moment about j of the weights (0, -m_b g) at the links' centres x_b (mid-length of each
    uniform link). With s = cos(theta) = +-1 and base x_0:
      shoulder: g s (m_K K/2 + m_L (K + L/2) + m_H (K + L + H/2))
      elbow:    g s (m_L L/2 + m_H (L + H/2))
      wrist:    g s m_H H/2
    Tolerance 1e-9 N m (absolute)."""
    system = systems[name]
    m_H = system.payload
    s = np.cos(theta)
    expected = G * s * np.array([
        M_K * K / 2 + M_L * (K + L / 2) + m_H * (K + L + H / 2),
        M_L * L / 2 + m_H * (L + H / 2),
        m_H * H / 2,
    ])
    q = np.array([theta, 0.0, 0.0])
    tau = dyn.inverse_dynamics(system, q, np.zeros(3), np.zeros(3)).torques()
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9)
    # and MuJoCo agrees: qfrc_bias at rest is the gravity torque the motors must cancel
    np.testing.assert_allclose(mujoco_terms(system, q, np.zeros(3))[1], expected, rtol=0, atol=1e-9)


def test_pair_statics_symmetric_pose(systems: dict[str, System]) -> None:
    """Symmetric level pose of the pair: gravity's generalised force on the 5 joints equals the
    sum of m g x-moments by hand (formula as in the arm test, each joint's outboard links; the
    bar counts for the left tree), 1e-9 N m."""
    system = systems["pair"]
    q = pair_configuration((0.0, 0.6, 0.0))
    h = dyn.chain_terms(system, q, np.zeros(5)).h
    wrist_l, _ = forward_kinematics("left", q[:3])
    elbow_l = np.array([-0.25 + K * np.cos(q[0]), K * np.sin(q[0])])
    elbow_r = np.array([0.25 + K * np.cos(q[3]), K * np.sin(q[3])])
    wrist_r, _ = forward_kinematics("right", np.r_[q[3:5], 0.0])
    m_H = system.payload
    x_K_l, x_L_l = (-0.25 + elbow_l[0]) / 2, (elbow_l[0] + wrist_l[0, 0]) / 2
    x_K_r, x_L_r = (0.25 + elbow_r[0]) / 2, (elbow_r[0] + wrist_r[0, 0]) / 2
    x_bar = 0.0
    expected = G * np.array([
        M_K * (x_K_l + 0.25) + M_L * (x_L_l + 0.25) + m_H * (x_bar + 0.25),
        M_L * (x_L_l - elbow_l[0]) + m_H * (x_bar - elbow_l[0]),
        m_H * (x_bar - wrist_l[0, 0]),
        M_K * (x_K_r - 0.25) + M_L * (x_L_r - 0.25),
        M_L * (x_L_r - elbow_r[0]),
    ])
    np.testing.assert_allclose(h, expected, rtol=0, atol=1e-9)


# --- loop Jacobian and drift -------------------------------------------------------------------
def test_loop_jacobian_matches_finite_differences(
    systems: dict[str, System], rng: np.random.Generator
) -> None:
    """J = d(loop_residual)/dq vs central differences (step 1e-6 rad) at 50 random q;
    tolerance 1e-7 m/rad per entry. chain_terms' J equals loop_jacobian to 1e-14."""
    system = systems["pair"]
    step = 1e-6
    worst = 0.0
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, 5)
        J = dyn.loop_jacobian(system, q)
        fd = np.column_stack([
            (dyn.loop_residual(system, q + step * e) - dyn.loop_residual(system, q - step * e)) / (2 * step)
            for e in np.eye(5)
        ])
        worst = max(worst, float(np.abs(J - fd).max()))
        np.testing.assert_allclose(dyn.chain_terms(system, q, np.zeros(5)).J, J, rtol=0, atol=1e-14)
    assert worst < 1e-7
    print(f"loop Jacobian vs FD: {worst:.2e} m/rad")


def test_loop_drift_matches_finite_differences(systems: dict[str, System], rng: np.random.Generator) -> None:
    """Jdot(q, v) v = d/de [J(q + e v) v] at e = 0 (central differences, step 1e-6 s) at 50
    random (q, v); tolerance 1e-7 m/s^2 (absolute, |v| <= 3 rad/s). chain_terms' drift equals
    loop_drift to 1e-12 m/s^2."""
    system = systems["pair"]
    step = 1e-6
    worst = 0.0
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, 5)
        v = rng.uniform(-3.0, 3.0, 5)
        fd = (dyn.loop_jacobian(system, q + step * v) @ v
              - dyn.loop_jacobian(system, q - step * v) @ v) / (2 * step)
        drift = dyn.loop_drift(system, q, v)
        worst = max(worst, float(np.abs(drift - fd).max()))
        np.testing.assert_allclose(dyn.chain_terms(system, q, v).drift, drift, rtol=0, atol=1e-12)
    assert worst < 1e-7
    print(f"loop drift vs FD: {worst:.2e} m/s^2")


# --- constrained dynamics ----------------------------------------------------------------------
def _pinocchio_constraint_dynamics(
    system: System,
) -> tuple[pin.StdVec_RigidConstraintModel, pin.StdVec_RigidConstraintData]:
    """Pinocchio's own model of the loop: the `connect` of pair.xml parsed by
    buildModelAndConstraintsFromMJCF (a PointAnchorConstraintModel), converted to a rigid 3-D
    point constraint on the system's own model (same joint ids; payload changes apply)."""
    _, point_anchors, _ = pin.buildModelAndConstraintsFromMJCF(str(system.model_path))
    assert len(point_anchors) == 1
    rigid = pin.convertToRigidConstraintModel(
        system.pin_model, point_anchors[0], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    models = pin.StdVec_RigidConstraintModel()
    models.append(rigid)
    datas = pin.StdVec_RigidConstraintData()
    datas.append(rigid.createData())
    pin.initConstraintDynamics(system.pin_model, system.pin_data, models, datas)
    return models, datas


@pytest.mark.parametrize("payload", [5.0, 100.0])
def test_constrained_forward_dynamics_reproduces_a(
    systems: dict[str, System], rng: np.random.Generator, payload: float
) -> None:
    """For loop-consistent (q, v, a): tau from our inverse dynamics (minimum-norm and random
    null-space choices) fed to Pinocchio's constraintDynamics (proximal, mu 1e-10; the 3-D
    point constraint's y row is void in the plane) gives back a to 1e-8 rad/s^2, and the
    constraint force equals our loop force lam to 1e-6 N; our forward_dynamics round trip
    also to 1e-8 rad/s^2."""
    system = systems["pair"].with_payload(payload)
    models, datas = _pinocchio_constraint_dynamics(system)
    worst_pin = worst_ours = 0.0
    for i in range(2 * len(PAIR_POSES)):
        q, v, a = random_closed_state(system, rng, i)
        inv = dyn.inverse_dynamics(system, q, v, a)
        assert inv.residual < 1e-9
        y = None if i < len(PAIR_POSES) else rng.normal(scale=20.0, size=inv.N.shape[1])
        tau, lam = inv.torques(y), inv.loop_force(y)
        prox = pin.ProximalSettings(1e-14, 1e-10, 100)
        a_pin = pin.constraintDynamics(system.pin_model, system.pin_data, q, v, system.B @ tau,
                                       models, datas, prox)
        worst_pin = max(worst_pin, float(np.abs(a_pin - a).max()))
        force = np.asarray(datas[0].contact_force.linear)
        np.testing.assert_allclose(force[[0, 2]], lam, rtol=0, atol=1e-6)
        a_ours, lam_ours = dyn.forward_dynamics(system, q, v, tau)
        worst_ours = max(worst_ours, float(np.abs(a_ours - a).max()))
        np.testing.assert_allclose(lam_ours, lam, rtol=0, atol=1e-6)
    assert worst_pin < 1e-8
    assert worst_ours < 1e-8
    print(f"payload {payload}: a error Pinocchio {worst_pin:.2e}, ours {worst_ours:.2e} rad/s^2")


@pytest.mark.parametrize("name", ["left", "right"])
def test_single_arm_round_trip(systems: dict[str, System], rng: np.random.Generator, name: str) -> None:
    """Single arm: forward_dynamics(inverse_dynamics(a)) = a to 1e-8 rad/s^2 (payload 5 kg)."""
    system = systems[name]
    for _ in range(10):
        q, v, a = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3), rng.normal(size=3)
        tau = dyn.inverse_dynamics(system, q, v, a).torques()
        np.testing.assert_allclose(dyn.forward_dynamics(system, q, v, tau)[0], a, rtol=0, atol=1e-8)


# --- grip wrenches -----------------------------------------------------------------------------
def _bar_centre(q: np.ndarray) -> np.ndarray:
    """Bar centre (x, z) [m] of the pair from the left arm alone (kinematics module)."""
    wrist, alpha = forward_kinematics("left", q[:3])
    return wrist[0] + HALF_BAR * np.array([np.cos(alpha[0]), np.sin(alpha[0])])


def _cross(r: np.ndarray, f: np.ndarray) -> float:
    """Planar moment (counter-clockwise, about -y) of force f at offset r [N m]."""
    return float(r[0] * f[1] - r[1] * f[0])


def test_pair_grip_wrenches_balance_the_bar(systems: dict[str, System], rng: np.random.Generator) -> None:
    """Pair, loop-consistent (q, v, a), w = (tau, lam) with a random internal-force part:
    - F_L + F_R = m (a_c - g): a_c by central differences (step 1e-4 s) of the bar centre along
      q(t) = q + v t + a t^2/2, from the kinematics module (not Pinocchio): 1e-5 N;
    - moments about the centre: M_L + M_R + r_L x F_L + r_R x F_R = I alpha'' (I = m H^2/12): 1e-8 N m;
    - the right hand's wrench is (lam, tau_right_psi); the left hand's moment is the left wrist
      motor's torque, and its wrench is the joint wrench Pinocchio's RNEA transmits into the bar
      when the right hand's wrench is applied at the bar's right end as an external force (the
      tree alone would route the tendon's moment through the left wrist): 1e-8 N, N m."""
    system = systems["pair"]
    m = system.payload
    inertia = m * H**2 / 12
    jid = system.pin_model.getJointId("left_psi")
    for i in range(2 * len(PAIR_POSES)):
        q, v, a = random_closed_state(system, rng, i)
        inv = dyn.inverse_dynamics(system, q, v, a)
        w = inv.solution(rng.normal(scale=30.0, size=inv.N.shape[1]))
        tau, lam = w[:6], w[6:]
        grips = dyn.grip_wrenches(system, q, v, a, w)
        left, right = grips["left"], grips["right"]
        dt = 1e-4
        c = [_bar_centre(q + v * t + a * t**2 / 2) for t in (-dt, 0.0, dt)]
        a_c = (c[0] - 2 * c[1] + c[2]) / dt**2
        np.testing.assert_allclose(left[:2] + right[:2], m * (a_c - np.array([0.0, -G])), rtol=0, atol=1e-5)
        alpha = q[0] + q[1] + q[2]
        e = HALF_BAR * np.array([np.cos(alpha), np.sin(alpha)])
        total = left[2] + right[2] + _cross(-e, left[:2]) + _cross(e, right[:2])
        assert total == pytest.approx(inertia * (a[0] + a[1] + a[2]), abs=1e-8)
        np.testing.assert_allclose(right, [lam[0], lam[1], tau[system.actuator_index("right_psi")]],
                                   rtol=0, atol=1e-12)
        assert left[2] == pytest.approx(tau[system.actuator_index("left_psi")], abs=1e-8)
        # the force the left wrist joint transmits, by RNEA with lam as an external force
        pin.forwardKinematics(system.pin_model, system.pin_data, q)
        R = system.pin_data.oMi[jid].rotation
        f_local = R.T @ np.array([lam[0], 0.0, lam[1]])
        # the right hand's moment tau_right_psi, counter-clockwise = about -y
        n_local = np.cross([H, 0.0, 0.0], f_local) + R.T @ np.array([0.0, -right[2], 0.0])
        fext = pin.StdVec_Force()
        for j in range(system.pin_model.njoints):
            fext.append(pin.Force(f_local, n_local) if j == jid else pin.Force.Zero())
        pin.rnea(system.pin_model, system.pin_data, q, v, a, fext)
        f_joint = system.pin_data.f[jid]
        np.testing.assert_allclose((R @ f_joint.linear)[[0, 2]], left[:2], rtol=0, atol=1e-8)
        assert -(R @ f_joint.angular)[1] == pytest.approx(left[2], abs=1e-8)


@pytest.mark.parametrize(("name", "sign"), [("left", 1.0), ("right", -1.0)])
def test_single_arm_hand_wrench_at_rest(
    systems: dict[str, System], rng: np.random.Generator, name: str, sign: float
) -> None:
    """One arm holding the bar at rest, any pose: the hand's wrench on the bar is
    (0, m g, sign m g 0.381 cos(alpha)) [N, N, N m], moment about the grip point. By hand: the
    centre lies 0.381 m from the grip along +e(alpha) for the left hand (left end held) and along
    -e(alpha) for the right hand, so the weight's moment about the grip is -+ m g 0.381 cos(alpha)
    and the hand cancels it; sign = +1 left, -1 right. The moment equals the wrist motor's
    static torque. Tolerance 1e-9."""
    system = systems[name]
    m = system.payload
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 3)
        zero = np.zeros(3)
        tau = dyn.inverse_dynamics(system, q, zero, zero).torques()
        wrench = dyn.grip_wrenches(system, q, zero, zero, tau)[name]
        alpha = q.sum() - (np.pi if name == "right" else 0.0)
        expected = np.array([0.0, m * G, sign * m * G * HALF_BAR * np.cos(alpha)])
        np.testing.assert_allclose(wrench, expected, rtol=0, atol=1e-9)
        assert wrench[2] == pytest.approx(tau[2], abs=1e-9)

"""Planar arm kinematics: FK/IK round trips, Jacobian and joint derivatives against FD."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import PathError, UnknownChoiceError
from torus_bench.model import kinematics as kin


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * a))


def _random_q(rng: np.random.Generator, n: int, elbow: int) -> np.ndarray:
    q = rng.uniform(-np.pi, np.pi, size=(n, 3))
    q[:, 1] = elbow * rng.uniform(0.1, np.pi - 0.1, size=n)  # away from stretched / folded
    return q


def test_constants_are_the_papers() -> None:
    assert (kin.LINK_K, kin.LINK_L, kin.BAR_LENGTH) == (0.6136, 0.5128, 0.7620)
    assert dict(kin.BASE_X) == {"left": -0.25, "right": 0.25}
    assert kin.REACH_MAX == pytest.approx(1.1264)


def test_forward_kinematics_known_pose() -> None:
    # theta = 90 deg, phi = -90 deg: K straight up, L pointing along +x.
    wrist, hand = kin.forward_kinematics("right", np.array([[np.pi / 2, -np.pi / 2, 0.3]]))
    np.testing.assert_allclose(wrist[0], [0.25 + 0.5128, 0.6136], atol=1e-15)
    assert hand[0] == pytest.approx(0.3)


@pytest.mark.parametrize("arm", kin.ARMS)
@pytest.mark.parametrize("elbow", (1, -1))
def test_ik_inverts_fk(arm: str, elbow: int, rng: np.random.Generator) -> None:
    q = _random_q(rng, 500, elbow)
    wrist, hand = kin.forward_kinematics(arm, q)
    q_ik = kin.inverse_kinematics(arm, wrist, hand, elbow)
    np.testing.assert_allclose(_wrap(q_ik - q), 0.0, atol=1e-9)
    wrist2, hand2 = kin.forward_kinematics(arm, q_ik)
    np.testing.assert_allclose(wrist2, wrist, atol=1e-12, rtol=0)
    np.testing.assert_allclose(_wrap(hand2 - hand), 0.0, atol=1e-12)
    assert np.all(np.sign(q_ik[:, 1]) == elbow)


def test_jacobian_matches_finite_differences(rng: np.random.Generator) -> None:
    q = _random_q(rng, 20, 1)
    jac = kin.jacobian(q)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        wp, hp = kin.forward_kinematics("left", q + dq)
        wm, hm = kin.forward_kinematics("left", q - dq)
        fd = np.column_stack([wp - wm, hp - hm]) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, atol=1e-9)


def test_joint_derivatives_invert_the_jacobian(rng: np.random.Generator) -> None:
    # A smooth joint curve q(s) = q0 + a s + b s^2: its hand pose derivatives through FK and
    # the Jacobian must give back q_s = a + 2 b s and q_ss = 2 b.
    q0, a, b = _random_q(rng, 1, -1)[0], rng.normal(size=3), rng.normal(size=3)
    s = np.linspace(0.0, 0.2, 11)
    q = q0 + a * s[:, None] + b * s[:, None] ** 2
    q_s_true = a + 2 * b * s[:, None]
    jac = kin.jacobian(q)
    pose_s = np.einsum("nij,nj->ni", jac, q_s_true)
    h = 1e-5

    def pose_s_at(sv: np.ndarray) -> np.ndarray:
        qq = q0 + a * sv[:, None] + b * sv[:, None] ** 2
        return np.einsum("nij,nj->ni", kin.jacobian(qq), a + 2 * b * sv[:, None])

    pose_ss = (pose_s_at(s + h) - pose_s_at(s - h)) / (2 * h)
    q_s, q_ss = kin.joint_derivatives(q, pose_s, pose_ss)
    np.testing.assert_allclose(q_s, q_s_true, atol=1e-12)
    np.testing.assert_allclose(q_ss, np.broadcast_to(2 * b, q.shape), atol=1e-6)


def test_ik_out_of_reach_names_arm_and_sample() -> None:
    wrist = np.array([[0.0, 0.5], [0.25, 1.2]])
    with pytest.raises(PathError, match=r"sample 1: out of reach.*beyond K \+ L") as info:
        kin.inverse_kinematics("right", wrist, np.zeros(2), 1)
    assert info.value.arm == "right"
    with pytest.raises(PathError, match="inside K - L"):
        kin.inverse_kinematics("left", np.array([[-0.25, 0.05]]), np.zeros(1), 1)


def test_ik_rejects_bad_inputs() -> None:
    with pytest.raises(PathError, match="not finite"):
        kin.inverse_kinematics("left", np.array([[np.nan, 0.5]]), np.zeros(1), 1)
    with pytest.raises(PathError, match="must be"):
        kin.inverse_kinematics("left", np.zeros((2, 3)), np.zeros(2), 1)
    with pytest.raises(PathError, match=r"\+1 or -1"):
        kin.inverse_kinematics("left", np.array([[0.0, 0.5]]), np.zeros(1), 0)
    with pytest.raises(UnknownChoiceError, match="choose one of: left, right"):
        kin.forward_kinematics("middle", np.zeros((1, 3)))


def test_hand_pose_puts_hands_at_bar_ends() -> None:
    x = np.array([[0.1, 0.6, 0.4]])
    zero = np.zeros_like(x)
    left, _, _ = kin.hand_pose("left", x, zero, zero)
    right, _, _ = kin.hand_pose("right", x, zero, zero)
    np.testing.assert_allclose(np.hypot(*(right[0, :2] - left[0, :2])), kin.BAR_LENGTH)
    np.testing.assert_allclose(0.5 * (left[0, :2] + right[0, :2]), x[0, :2])
    assert right[0, 2] - left[0, 2] == pytest.approx(np.pi)


@pytest.mark.parametrize("system", ["left", "right", "pair"])
def test_geometry_read_from_the_mjcf_matches_mujoco_forward_kinematics(system: str,
                                                                       rng: np.random.Generator) -> None:
    """The kinematics' geometry comes from pair.xml; MuJoCo's compiled model of every system
    (its own MJCF) must put the wrist sites where our FK does, to 1e-12 m."""
    import mujoco

    from torus_bench.model.system import model_file

    m = mujoco.MjModel.from_xml_path(str(model_file(system)))
    d = mujoco.MjData(m)
    arms = ("left", "right") if system == "pair" else (system,)
    for _ in range(5):
        d.qpos[:] = rng.uniform(-np.pi, np.pi, m.nq)
        mujoco.mj_kinematics(m, d)
        for arm in arms:
            j = [m.joint(f"{arm}_{n}").qposadr[0] for n in ("theta", "phi")]
            q = np.array([[d.qpos[j[0]], d.qpos[j[1]], 0.0]])
            wrist, _ = kin.forward_kinematics(arm, q)
            site = d.site(f"{arm}_wrist").xpos
            np.testing.assert_allclose(wrist[0], site[[0, 2]], atol=1e-12)

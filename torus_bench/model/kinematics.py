"""Planar 3R arm kinematics in the x-z plane: FK, closed-form IK and its derivatives along s.

Conventions (shared with the MJCF models and the dynamics):
- x right, z up, gravity -z; angles counter-clockwise seen with x right and z up.
- q = (theta, phi, psi): theta from +x, phi relative to link K, psi relative to link L.
- wrist = base + K (cos th, sin th) + L (cos(th + ph), sin(th + ph)); hand angle = th + ph + ps.
- elbow branch = sign of phi (+1 or -1); phi = 0 (stretched) and phi = pi (folded) are singular.

Everything is vectorised over the first axis (n samples); no Python loop per sample.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from torus_bench.errors import PathError, UnknownChoiceError
from torus_bench.model.geometry import ARM_NAMES, arm_geometry

# The geometry is read from the MJCF (robots/mjcf/pair/pair.xml; the paper's Sec. 7 values:
# K = 0.6136 m, L = 0.5128 m, bar 0.7620 m, shoulders 0.5 m apart).
_GEOMETRY = arm_geometry()
LINK_K = _GEOMETRY.link_k  # [m] shoulder to elbow
LINK_L = _GEOMETRY.link_l  # [m] elbow to wrist
BAR_LENGTH = _GEOMETRY.bar_length  # [m] workpiece H, wrist point to wrist point
BASE_X: Mapping[str, float] = _GEOMETRY.base_x  # [m], z = 0
ARMS: tuple[str, ...] = ARM_NAMES

REACH_MAX = LINK_K + LINK_L  # [m] fully stretched
REACH_MIN = abs(LINK_K - LINK_L)  # [m] fully folded

# |cos phi| may exceed 1 by this much from rounding alone and still count as on the boundary.
_COS_ROUNDING = 1e-12


def base_xz(arm: str) -> np.ndarray:
    """The arm's shoulder position (x, z) [m]."""
    check_arm(arm)
    return np.array([BASE_X[arm], 0.0])


def check_arm(arm: str) -> str:
    if arm not in BASE_X:
        raise UnknownChoiceError("arm", arm, ARMS)
    return arm


def check_elbow(elbow: int) -> int:
    if isinstance(elbow, bool) or elbow not in (1, -1):
        raise PathError(f"elbow branch must be +1 or -1, got {elbow!r}")
    return int(elbow)


def _as_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"q must have shape (n, 3), got {q.shape}")
    return q


def forward_kinematics(arm: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrist point (n, 2) [m] and hand angle (n,) [rad] for joint angles q (n, 3)."""
    q = _as_q(q)
    th, th_ph = q[:, 0], q[:, 0] + q[:, 1]
    wrist = np.empty((q.shape[0], 2))
    wrist[:, 0] = BASE_X[check_arm(arm)] + LINK_K * np.cos(th) + LINK_L * np.cos(th_ph)
    wrist[:, 1] = LINK_K * np.sin(th) + LINK_L * np.sin(th_ph)
    return wrist, th_ph + q[:, 2]


def elbow_points(arm: str, q: np.ndarray) -> np.ndarray:
    """Elbow positions (n, 2) [m] (for drawing)."""
    q = _as_q(q)
    out = np.empty((q.shape[0], 2))
    out[:, 0] = BASE_X[check_arm(arm)] + LINK_K * np.cos(q[:, 0])
    out[:, 1] = LINK_K * np.sin(q[:, 0])
    return out


def cos_phi(arm: str, wrist_xz: np.ndarray) -> np.ndarray:
    """cos(phi) that puts the wrist at wrist_xz; |value| > 1 means out of reach."""
    rel = np.asarray(wrist_xz, dtype=float) - base_xz(arm)
    r2 = np.einsum("ij,ij->i", rel, rel)
    return (r2 - LINK_K**2 - LINK_L**2) / (2.0 * LINK_K * LINK_L)


def ik_unchecked(
    arm: str, wrist_xz: np.ndarray, hand_angle: np.ndarray, elbow: int
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form IK without checks: returns q (n, 3) and cos(phi) (n,).

    cos(phi) is clipped to [-1, 1] only within rounding; further out the row of q is NaN.
    theta and psi are in (-pi, pi] per sample: unwrapping along s is the caller's job.
    """
    elbow = check_elbow(elbow)
    wrist_xz = np.asarray(wrist_xz, dtype=float)
    rel = wrist_xz - base_xz(arm)
    c2 = cos_phi(arm, wrist_xz)
    c2_clipped = np.where(np.abs(c2) <= 1.0 + _COS_ROUNDING, np.clip(c2, -1.0, 1.0), np.nan)
    phi = elbow * np.arccos(c2_clipped)
    # K + L cos(phi) >= K - L > 0, so the offset angle stays in (-pi/2, pi/2): no wrap here.
    offset = np.arctan2(LINK_L * np.sin(phi), LINK_K + LINK_L * np.cos(phi))
    theta = np.arctan2(rel[:, 1], rel[:, 0]) - offset
    theta = wrap_angle(theta)
    psi = wrap_angle(np.asarray(hand_angle, dtype=float) - theta - phi)
    return np.column_stack([theta, phi, psi]), c2


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angle in (-pi, pi] (the one angle wrap of the package; elementwise, any shape)."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def inverse_kinematics(
    arm: str, wrist_xz: np.ndarray, hand_angle: np.ndarray, elbow: int
) -> np.ndarray:
    """Joint angles q (n, 3) putting the wrist at wrist_xz (n, 2) with the given hand angle (n,).

    Raises PathError (naming the arm and the first bad sample) when a wrist point is out of
    reach or an input is not finite. Angles are per sample in (-pi, pi] (phi's sign = elbow).
    """
    wrist_xz = np.atleast_2d(np.asarray(wrist_xz, dtype=float))
    hand_angle = np.atleast_1d(np.asarray(hand_angle, dtype=float))
    if wrist_xz.ndim != 2 or wrist_xz.shape[1] != 2 or hand_angle.shape != wrist_xz.shape[:1]:
        raise PathError(
            f"wrist_xz must be (n, 2) and hand_angle (n,), got {wrist_xz.shape} and "
            f"{hand_angle.shape}", arm=arm,
        )
    bad = ~(np.isfinite(wrist_xz).all(axis=1) & np.isfinite(hand_angle))
    if bad.any():
        i = int(np.argmax(bad))
        raise PathError(f"sample {i}: wrist or hand angle is not finite", arm=arm)
    q, c2 = ik_unchecked(arm, wrist_xz, hand_angle, elbow)
    out = np.isnan(q[:, 1])
    if out.any():
        i = int(np.argmax(out))
        raise PathError(f"sample {i}: {reach_reason(arm, wrist_xz[i])}", arm=arm)
    return q


def reach_reason(arm: str, wrist_xz: np.ndarray) -> str:
    """Why one wrist point (2,) is out of reach, in metres."""
    r = float(np.hypot(*(np.asarray(wrist_xz, dtype=float) - base_xz(arm))))
    if r > REACH_MAX:
        return (
            f"out of reach: wrist {r:.4f} m from the shoulder, beyond K + L = {REACH_MAX:.4f} m "
            f"by {_metres(r - REACH_MAX)}"
        )
    return (
        f"out of reach: wrist {r:.4f} m from the shoulder, inside K - L = {REACH_MIN:.4f} m "
        f"by {_metres(REACH_MIN - r)}"
    )


def _metres(d: float) -> str:
    """A distance that reads as non-zero however small: 0.0123 m, 3.2e-05 m."""
    return f"{d:.4f} m" if d >= 1e-3 else f"{d:.2g} m"


def reach_margin(arm: str, wrist_xz: np.ndarray) -> np.ndarray:
    """Distance [m] of each wrist point from the workspace boundary (annulus); < 0 outside."""
    rel = np.asarray(wrist_xz, dtype=float) - base_xz(arm)
    r = np.hypot(rel[:, 0], rel[:, 1])
    return np.minimum(REACH_MAX - r, r - REACH_MIN)


def jacobian(q: np.ndarray) -> np.ndarray:
    """d(wrist x, wrist z, hand angle)/dq, shape (n, 3, 3). Independent of the base position."""
    q = _as_q(q)
    th, th_ph = q[:, 0], q[:, 0] + q[:, 1]
    ks, kc = LINK_K * np.sin(th), LINK_K * np.cos(th)
    ls, lc = LINK_L * np.sin(th_ph), LINK_L * np.cos(th_ph)
    jac = np.zeros((q.shape[0], 3, 3))
    jac[:, 0, 0], jac[:, 0, 1] = -ks - ls, -ls
    jac[:, 1, 0], jac[:, 1, 1] = kc + lc, lc
    jac[:, 2, :] = 1.0
    return jac


def joint_derivatives(
    q: np.ndarray, pose_s: np.ndarray, pose_ss: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """q_s and q_ss (n, 3) from the hand pose's derivatives (wrist x, wrist z, hand angle).

    q_s = J^-1 P_s and q_ss = J^-1 (P_ss - Jdot q_s), in closed form: the wrist block of J
    is 2x2 with det = K L sin(phi), and psi takes up the rest of the hand angle.
    Singular (inf/NaN) where sin(phi) = 0; callers check the margin first.
    """
    q = _as_q(q)
    th, th_ph = q[:, 0], q[:, 0] + q[:, 1]
    c1, s1 = np.cos(th), np.sin(th)
    c12, s12 = np.cos(th_ph), np.sin(th_ph)
    det = LINK_K * LINK_L * np.sin(q[:, 1])

    def solve_wrist(bx: np.ndarray, bz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # inverse of [[-K s1 - L s12, -L s12], [K c1 + L c12, L c12]]
        d_th = (LINK_L * c12 * bx + LINK_L * s12 * bz) / det
        d_ph = (-(LINK_K * c1 + LINK_L * c12) * bx - (LINK_K * s1 + LINK_L * s12) * bz) / det
        return d_th, d_ph

    th_s, ph_s = solve_wrist(pose_s[:, 0], pose_s[:, 1])
    q_s = np.column_stack([th_s, ph_s, pose_s[:, 2] - th_s - ph_s])
    # Jdot q_s for the wrist: -K e(th) th_s^2 - L e(th + ph) (th_s + ph_s)^2
    w1, w12 = th_s**2, (th_s + ph_s) ** 2
    bx = pose_ss[:, 0] + LINK_K * c1 * w1 + LINK_L * c12 * w12
    bz = pose_ss[:, 1] + LINK_K * s1 * w1 + LINK_L * s12 * w12
    th_ss, ph_ss = solve_wrist(bx, bz)
    q_ss = np.column_stack([th_ss, ph_ss, pose_ss[:, 2] - th_ss - ph_ss])
    return q_s, q_ss


def hand_pose(
    arm: str, x: np.ndarray, x_s: np.ndarray, x_ss: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hand pose P = (wrist x, wrist z, hand angle) of `arm` and its s-derivatives, each (n, 3),
    from the workpiece pose X = (x, z, alpha) and its derivatives.

    Left hand: wrist at the bar's left end, hand angle alpha. Right hand: right end, alpha + pi.
    """
    sign = -1.0 if check_arm(arm) == "left" else 1.0
    half = 0.5 * BAR_LENGTH * sign
    a, a_s, a_ss = x[:, 2], x_s[:, 2], x_ss[:, 2]
    ca, sa = np.cos(a), np.sin(a)
    p = np.column_stack([x[:, 0] + half * ca, x[:, 1] + half * sa, a])
    p_s = np.column_stack([x_s[:, 0] - half * sa * a_s, x_s[:, 1] + half * ca * a_s, a_s])
    p_ss = np.column_stack([
        x_ss[:, 0] - half * (sa * a_ss + ca * a_s**2),
        x_ss[:, 1] + half * (ca * a_ss - sa * a_s**2),
        a_ss,
    ])
    if arm == "right":
        p[:, 2] += np.pi
    return p, p_s, p_ss

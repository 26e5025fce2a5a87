"""Joint speed and acceleration limits, motor torque-speed envelopes and boundary speeds: the
data (`LimitSpec` as a user gives it, `MotionLimits` resolved for a system) and their bounded
rows in the shared form |P z + p0| <= hi, z = (u, x, y), u = s'', x = s'^2 (docs/planners.md).

Along the path a joint moves as q_j' = q_j,s s', q_j'' = q_j,s u + q_j,ss x, so

- joint speed     |q_j'| <= v_j   <=>  q_j,s^2 x <= v_j^2. Written |q_j,s^2 x| <= v_j^2: the
  lower side -v_j^2 <= q_j,s^2 x holds for every x >= 0, which every planner imposes, so the
  symmetric row is exact (and reads 0 at rest, not "active").
- joint acceleration |q_j,s u + q_j,ss x| <= a_j: symmetric already.
- motor envelope `linear`: |tau_k| <= T_k (1 - |v_k| / w_k), v_k = m_k s' the motor's speed
  (m = B^T q_s: a hinge's joint speed, the pair's right wrist tendon's speed). With
  c_k = T_k |m_k| / w_k this is |tau_k| + c_k sqrt(x) <= T_k, not linear in x and not convex
  in (u, x). sqrt is concave, so its tangent at x0 is an upper bound everywhere:
  sqrt(x) <= sqrt(x0)/2 + x / (2 sqrt(x0)), equality at x0. Replacing sqrt(x) by the tangent
  gives |tau_k| <= T'_k - c_k b x with T'_k = T_k - c_k sqrt(x0)/2, b = 1/(2 sqrt(x0)): a
  CONSERVATIVE linear bound (every point meeting it meets the true envelope), exact at x0.
  As two symmetric rows |tau_k + c_k b x| <= T'_k and |tau_k - c_k b x| <= T'_k: their other
  sides follow from the first two for x >= 0 (tau - cbx <= tau + cbx <= T'), so the pair is
  exactly |tau_k| <= T'_k - c_k b x. One tangent point per sample: `solve` refines them to
  the planned x (see `refine_tangents`); each plan is feasible for the true envelope.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from torus_bench.errors import LimitError

# The limits as data (a user's LimitSpec, a system's MotionLimits, the TOML [limits] table's
# parser) live in the model layer, so that suite files (paths) can check them too.
from torus_bench.model.limits import LimitSpec, MotionLimits, load_default_limits
from torus_bench.planning.bounds.base import Rows

if TYPE_CHECKING:
    from torus_bench.model.system import System

# Tangent points guessed (the peak plan's s'^2) are kept in [TANGENT_FLOOR, TANGENT_CAP] x
# (w_k / |m_k|)^2 per motor: at the floor the cut gives up T sqrt(1e-12)/2 = 5e-7 T at rest; at
# the cap (a quarter of the no-load s'^2) the cut still leaves T' >= 3/4 T (a cut at x0 beyond
# the no-load speed has T' <= 0).
TANGENT_FLOOR = 1e-12
TANGENT_CAP = 0.25
# A tangent point known to be a speed the motion really has (a boundary speed, a linear plan's
# s'^2) may go up to the no-load s'^2 itself: there the cut is exact up to the no-load speed
# (T' >= T/2), and beyond it the cut at the no-load s'^2 admits no torque at all, as the
# envelope does (T'(1 - x/x_nl) < 0). The cap of 1/4 is for guesses (the peak plan's s'^2,
# which may pass the no-load speed, where T' <= 0).
EXACT_CAP = 1.0


def resolve_limits(system: System, limits: LimitSpec | MotionLimits | None) -> MotionLimits:
    if limits is None:
        return LimitSpec().resolve(system.name)
    if isinstance(limits, LimitSpec):
        return limits.resolve(system.name)
    if limits.joints != load_default_limits(system.name).joints:
        raise LimitError(f"limits for joints {limits.joints} do not fit system {system.name!r}")
    return limits


def joint_samples(arm_q: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], arms: tuple[str, ...]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, q_s, q_ss) of every limited joint (n, 3 per arm), in `limit_joints` order."""
    q, q_s, q_ss = (np.hstack([arm_q[a][i] for a in arms]) for i in range(3))
    return q, q_s, q_ss


def no_load_x(limits: MotionLimits, motor_s: np.ndarray) -> np.ndarray:
    """(w_k / |m_k|)^2 (n, p): the s'^2 at which motor k reaches its no-load speed (inf where
    the motor does not move)."""
    with np.errstate(divide="ignore"):
        return (limits.no_load_speed[None, :] / np.abs(motor_s)) ** 2


def tangent_points(limits: MotionLimits, motor_s: np.ndarray, x0: np.ndarray,
                   cap: float | np.ndarray = TANGENT_CAP) -> np.ndarray:
    """Per sample and motor the tangent point actually used: x0 clipped to
    [TANGENT_FLOOR, cap] x the motor's no-load s'^2 (`cap` a number or one per sample, at most
    EXACT_CAP)."""
    xnl = no_load_x(limits, motor_s)
    x0 = np.asarray(x0, dtype=float)
    cap = np.minimum(np.broadcast_to(np.asarray(cap, dtype=float), x0.shape), EXACT_CAP)
    return np.clip(x0[:, None], TANGENT_FLOOR * xnl, cap[:, None] * xnl)


def motor_rows(limits: MotionLimits, torque_limits: np.ndarray, actuators: tuple[str, ...],
               T: np.ndarray, t0: np.ndarray, motor_s: np.ndarray, x0: np.ndarray | None,
               cap: float | np.ndarray = TANGENT_CAP) -> Rows:
    """The motor rows: |tau_k| <= T_k (peak) or the tangent cuts of the linear envelope at
    tangent points x0 (n,) (`linear`; x0 None: the floor, i.e. nearly the peak rows at rest),
    clipped as `tangent_points` does with `cap`."""
    if not limits.linear:
        return Rows(T, t0, np.asarray(torque_limits, dtype=float),
                    tuple(f"{a} torque" for a in actuators))
    n, p, nz = T.shape
    xt = tangent_points(limits, motor_s, np.zeros(n) if x0 is None else np.asarray(x0, float), cap)
    c = torque_limits[None, :] * np.abs(motor_s) / limits.no_load_speed[None, :]  # (n, p)
    root = np.sqrt(xt)
    with np.errstate(divide="ignore", invalid="ignore"):
        cb = np.where(c > 0, c / (2.0 * np.where(root > 0, root, 1.0)), 0.0)  # c b, 0 if still
    with np.errstate(invalid="ignore"):
        cap = torque_limits[None, :] - np.where(c > 0, c * root / 2.0, 0.0)  # T' (n, p)
    # rows scaled by T'/T so that hi stays the constant T: (tau +- c b x) T / T' <= T
    scale = torque_limits[None, :] / cap
    P = np.empty((n, 2 * p, nz))
    p0 = np.empty((n, 2 * p))
    for sign, off in ((1.0, 0), (-1.0, p)):
        P[:, off:off + p] = T * scale[:, :, None]
        P[:, off:off + p, 1] += sign * cb * scale
        p0[:, off:off + p] = t0 * scale
    names = tuple(f"{a} torque envelope{s}" for s in ("+", "-") for a in actuators)
    return Rows(P, p0, np.concatenate([torque_limits, torque_limits]).astype(float), names)

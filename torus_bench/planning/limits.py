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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from torus_bench.errors import LimitError, UnknownChoiceError
from torus_bench.model.limits import MOTOR_MODELS, load_default_limits

if TYPE_CHECKING:
    from torus_bench.model.system import System

# Tangent points are kept in [TANGENT_FLOOR, TANGENT_CAP] x (w_k / |m_k|)^2 per motor: at the
# floor the cut gives up T sqrt(1e-12)/2 = 5e-7 T at rest; at the cap (a quarter of the no-load
# s'^2) the cut still leaves T' >= 3/4 T (a cut at x0 beyond the no-load speed has T' <= 0).
TANGENT_FLOOR = 1e-12
TANGENT_CAP = 0.25


def _values(name: str, values: float | Sequence[float] | None, names: tuple[str, ...], unit: str
            ) -> np.ndarray | None:
    """One value for every entry or one per entry (in `names` order); > 0 (inf = no limit)."""
    if values is None:
        return None
    arr = np.atleast_1d(np.asarray(values, dtype=float)).reshape(-1)
    if arr.size == 1:
        arr = np.full(len(names), arr[0])
    if arr.size != len(names):
        raise LimitError(f"{name}: {arr.size} values for {len(names)} entries "
                         f"({', '.join(names)}); give one value or one per entry")
    if np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise LimitError(f"{name} must be > 0 {unit} (inf: none), got {arr.tolist()}")
    return arr


# Magnitudes the planners resolve (issue 12, item 5; measured on case1, the pair): joint speed
# limits of 1e-3 rad/s plan correctly (2080 s, 10x the 1e-2 plan) but 1e-4 was called
# infeasible (s'^2 near 1e-9, the LPs' absolute tolerance) and 1e-300 hung; acceleration limits
# of 1e-4 rad/s^2 held, 1e-6 broke the fine check by 5%; no-load speeds 0.1 rad/s planned, 0.01
# did not. Above 1e12 the values mean "none" (a test plans 1e9 as equal to peak motors) and
# near 1e154 their squares overflow: use inf for "none".
# Boundary speeds: s'^2 is capped at planners.base.X_CAP = 1e6, so s' <= 1e3 1/s.
RATE_RANGES = {"joint velocity limit": (1e-3, 1e12), "joint acceleration limit": (1e-3, 1e12),
               "no-load speed": (0.1, 1e12)}
MAX_BOUNDARY_SPEED = 1e3


def _in_range(name: str, arr: np.ndarray) -> None:
    lo, hi = RATE_RANGES[name]
    bad = arr[np.isfinite(arr) & ((arr < lo) | (arr > hi))]
    if bad.size:
        raise LimitError(f"{name} must be from {lo:g} to {hi:g} (inf: none), got {bad.tolist()}")


def _speed(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0:
        raise LimitError(f"{name} must be a finite path speed >= 0 [1/s], got {value!r}")
    if value > MAX_BOUNDARY_SPEED:
        raise LimitError(f"{name} must be <= {MAX_BOUNDARY_SPEED:g} 1/s (s'^2 is capped at 1e6), "
                         f"got {value!r}")
    return value


@dataclass(frozen=True)
class LimitSpec:
    """Limits as a user gives them, before they meet a system: None = the system's default
    (robots/mjcf/<folder>/limits.toml). Speeds/accelerations one value for every joint or one
    per joint in the system's joint order; no-load speeds likewise per motor; boundary path
    speeds s' [1/s] at the start and the end."""

    joint_velocity: float | tuple[float, ...] | None = None
    joint_acceleration: float | tuple[float, ...] | None = None
    motor_model: str | None = None
    no_load_speed: float | tuple[float, ...] | None = None
    start_speed: float = 0.0
    end_speed: float = 0.0

    def __post_init__(self) -> None:
        if self.motor_model is not None and self.motor_model not in MOTOR_MODELS:
            raise UnknownChoiceError("motor model", self.motor_model, MOTOR_MODELS)
        _speed("start speed", self.start_speed)
        _speed("end speed", self.end_speed)
        for name, v in (("joint velocity limit", self.joint_velocity),
                        ("joint acceleration limit", self.joint_acceleration),
                        ("no-load speed", self.no_load_speed)):
            if v is not None:
                arr = np.atleast_1d(np.asarray(v, dtype=float))
                if np.any(np.isnan(arr)) or np.any(arr <= 0):
                    raise LimitError(f"{name} must be > 0 (inf: none), got {arr.tolist()}")
                _in_range(name, arr)

    def resolve(self, system: str) -> MotionLimits:
        d = load_default_limits(system)
        vel = _values("joint velocity limit", self.joint_velocity, d.joints, "rad/s")
        acc = _values("joint acceleration limit", self.joint_acceleration, d.joints, "rad/s^2")
        w = _values("no-load speed", self.no_load_speed, d.motors, "rad/s")
        model = self.motor_model or d.motor_model
        w = d.no_load_speed if w is None else w
        if model == "linear" and not np.all(np.isfinite(w)):
            missing = [m for m, v in zip(d.motors, w, strict=True) if not math.isfinite(v)]
            raise LimitError(f"motor model 'linear' needs a finite no-load speed for every motor; "
                             f"none for {', '.join(missing)} (give --no-load-speed)")
        return MotionLimits(
            joints=d.joints, motors=d.motors,
            velocity=d.velocity if vel is None else vel,
            acceleration=d.acceleration if acc is None else acc,
            motor_model=model, no_load_speed=w,
            start_speed=_speed("start speed", self.start_speed),
            end_speed=_speed("end speed", self.end_speed),
        )

    def to_dict(self) -> dict[str, object]:
        def plain(v: object) -> object:
            return list(v) if isinstance(v, tuple) else v

        return {"joint_velocity": plain(self.joint_velocity),
                "joint_acceleration": plain(self.joint_acceleration),
                "motor_model": self.motor_model, "no_load_speed": plain(self.no_load_speed),
                "start_speed": self.start_speed, "end_speed": self.end_speed}


@dataclass(frozen=True)
class MotionLimits:
    """Limits resolved for a system: per joint (`joints` order) speed [rad/s] and acceleration
    [rad/s^2] limits, inf = none; motor model and per-motor no-load speeds [rad/s]; boundary
    path speeds [1/s]."""

    joints: tuple[str, ...]
    motors: tuple[str, ...]
    velocity: np.ndarray
    acceleration: np.ndarray
    motor_model: str = "peak"
    no_load_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    start_speed: float = 0.0
    end_speed: float = 0.0

    @staticmethod
    def none(system: str) -> MotionLimits:
        """No joint limits, peak motors, rest to rest (what torus-bench did before limits)."""
        d = load_default_limits(system)
        inf_j = np.full(len(d.joints), math.inf)
        return MotionLimits(d.joints, d.motors, inf_j, inf_j.copy(), "peak",
                            np.full(len(d.motors), math.inf))

    @property
    def linear(self) -> bool:
        return self.motor_model == "linear"

    def as_dict(self) -> dict[str, object]:
        def finite(a: np.ndarray) -> dict[str, float | None]:
            return {n: (float(v) if math.isfinite(v) else None) for n, v in zip(self.joints, a, strict=True)}

        return {"joint_velocity_limit": finite(self.velocity),
                "joint_acceleration_limit": finite(self.acceleration),
                "motor_model": self.motor_model,
                "no_load_speed": {n: (float(v) if math.isfinite(v) else None)
                                  for n, v in zip(self.motors, self.no_load_speed, strict=True)},
                "start_speed": self.start_speed, "end_speed": self.end_speed}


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
    return tuple(np.hstack([arm_q[a][i] for a in arms]) for i in range(3))  # type: ignore[return-value]


@dataclass(frozen=True)
class Rows:
    """A block of bounded rows: P (n, r, 2+k), p0 (n, r), hi (r,), names."""

    P: np.ndarray
    p0: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]


def joint_rows(limits: MotionLimits, q_s: np.ndarray, q_ss: np.ndarray, k: int) -> Rows:
    """Joint speed rows |q_s^2 x| <= v^2 and acceleration rows |q_s u + q_ss x| <= a for every
    joint with a finite limit (speed rows first)."""
    n = q_s.shape[0]
    blocks, his, names = [], [], []
    for j in np.flatnonzero(np.isfinite(limits.velocity)):
        P = np.zeros((n, 1, 2 + k))
        P[:, 0, 1] = q_s[:, j] ** 2
        blocks.append(P)
        his.append(limits.velocity[j] ** 2)
        names.append(f"{limits.joints[j]} speed")
    for j in np.flatnonzero(np.isfinite(limits.acceleration)):
        P = np.zeros((n, 1, 2 + k))
        P[:, 0, 0] = q_s[:, j]
        P[:, 0, 1] = q_ss[:, j]
        blocks.append(P)
        his.append(limits.acceleration[j])
        names.append(f"{limits.joints[j]} acceleration")
    if not blocks:
        return Rows(np.zeros((n, 0, 2 + k)), np.zeros((n, 0)), np.zeros(0), ())
    P = np.concatenate(blocks, axis=1)
    return Rows(P, np.zeros((n, P.shape[1])), np.array(his, dtype=float), tuple(names))


def no_load_x(limits: MotionLimits, motor_s: np.ndarray) -> np.ndarray:
    """(w_k / |m_k|)^2 (n, p): the s'^2 at which motor k reaches its no-load speed (inf where
    the motor does not move)."""
    with np.errstate(divide="ignore"):
        return (limits.no_load_speed[None, :] / np.abs(motor_s)) ** 2


def tangent_points(limits: MotionLimits, motor_s: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Per sample and motor the tangent point actually used: x0 clipped to
    [TANGENT_FLOOR, TANGENT_CAP] x the motor's no-load s'^2."""
    xnl = no_load_x(limits, motor_s)
    return np.clip(np.asarray(x0, dtype=float)[:, None], TANGENT_FLOOR * xnl, TANGENT_CAP * xnl)


def motor_rows(limits: MotionLimits, torque_limits: np.ndarray, actuators: tuple[str, ...],
               T: np.ndarray, t0: np.ndarray, motor_s: np.ndarray, x0: np.ndarray | None) -> Rows:
    """The motor rows: |tau_k| <= T_k (peak) or the tangent cuts of the linear envelope at
    tangent points x0 (n,) (`linear`; x0 None: the floor, i.e. nearly the peak rows at rest)."""
    if not limits.linear:
        return Rows(T, t0, np.asarray(torque_limits, dtype=float),
                    tuple(f"{a} torque" for a in actuators))
    n, p, nz = T.shape
    xt = tangent_points(limits, motor_s, np.zeros(n) if x0 is None else x0)  # (n, p)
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


def envelope_ratio(tau: np.ndarray, motor_speed: np.ndarray, torque_limits: np.ndarray,
                   limits: MotionLimits) -> np.ndarray:
    """The TRUE motor bound as a ratio (M, p): |tau|/T (peak) or |tau|/T + |v|/w (linear,
    <= 1 iff |tau| <= T (1 - |v|/w))."""
    ratio = np.abs(tau) / torque_limits[None, :]
    if limits.linear:
        ratio = ratio + np.abs(motor_speed) / limits.no_load_speed[None, :]
    return ratio

"""Joint and motor limits of a system as data: robots/mjcf/<folder>/limits.toml.

The paper gives joint torque limits only. Its arms' joint speed and acceleration limits and the
motors' torque-speed curves are not stated, so the files switch them off by default
(no `[joint_velocity_rad_s]` / `[joint_acceleration_rad_s2]` entries, motor model `peak`) and
carry documented guesses for the no-load speeds used when a user picks the `linear` motor
model without giving them (see robots/mjcf/README.md, "Joint and motor limits").

Joints, in the system's joint order (`limit_joints`): every joint of every arm,
theta, phi, psi per arm in `SYSTEM_ARMS` order. For the pair that is six joints, including the
passive right wrist angle psi_r = alpha + pi - theta_r - phi_r that the loop fixes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np

from torus_bench.errors import LimitError, LimitsFileError, TorusBenchError, UnknownChoiceError
from torus_bench.model.system import JOINTS_PER_ARM, MODEL_FOLDERS, SYSTEM_ARMS, check_system_name
from torus_bench.resources import mjcf_dir
from torus_bench.tomlfile import Table, read_table

MOTOR_MODELS: tuple[str, ...] = ("peak", "linear")
LIMITS_FILE = "limits.toml"


def limit_joints(system: str) -> tuple[str, ...]:
    """The joints that joint speed/acceleration limits apply to, in order (3 per arm)."""
    return tuple(f"{arm}_{j}" for arm in SYSTEM_ARMS[check_system_name(system)] for j in JOINTS_PER_ARM)


def motor_names(system: str) -> tuple[str, ...]:
    """The motors of a system (same names and order as the MJCF actuators)."""
    return limit_joints(system)  # one motor per joint in every model (pair: right_psi by tendon)


@dataclass(frozen=True)
class DefaultLimits:
    """A system's limits from its limits.toml: per joint speed [rad/s] and acceleration
    [rad/s^2] limits (inf = none), the motor model and per-motor no-load speeds [rad/s]."""

    system: str
    joints: tuple[str, ...]
    motors: tuple[str, ...]
    velocity: np.ndarray
    acceleration: np.ndarray
    motor_model: str
    no_load_speed: np.ndarray
    file: str


def limits_file(system: str):
    return mjcf_dir() / MODEL_FOLDERS[check_system_name(system)] / LIMITS_FILE


@lru_cache(maxsize=8)
def load_default_limits(system: str) -> DefaultLimits:
    """Read robots/mjcf/<folder>/limits.toml; a missing file means no limits and `peak` motors
    with unknown no-load speeds (inf: `linear` then needs them on the command line). Read once
    per system (cached): callers must not modify the arrays."""
    joints, motors = limit_joints(system), motor_names(system)
    file = limits_file(system)
    inf_j, inf_m = np.full(len(joints), math.inf), np.full(len(motors), math.inf)
    if not file.is_file():
        for arr in (inf_j, inf_m):
            arr.setflags(write=False)
        return DefaultLimits(system, joints, motors, inf_j, inf_j, "peak", inf_m, str(file))
    top = read_table(file, LimitsFileError)
    top.only(("joint_velocity_rad_s", "joint_acceleration_rad_s2", "motor"))

    def per_name(table_key: str, names: tuple[str, ...], table=top) -> np.ndarray:
        sub = table.table(table_key, names)
        out = np.array([sub.number(n, positive=True) if n in sub else math.inf for n in names])
        out.setflags(write=False)  # cached and shared: a write would reach every caller
        return out

    motor = top.table("motor", ("model", "no_load_speed_rad_s"))
    return DefaultLimits(
        system=system, joints=joints, motors=motors,
        velocity=per_name("joint_velocity_rad_s", joints),
        acceleration=per_name("joint_acceleration_rad_s2", joints),
        motor_model=motor.choice("model", MOTOR_MODELS, "peak", what="motor model"),
        no_load_speed=per_name("no_load_speed_rad_s", motors, motor),
        file=str(file),
    )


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


def check_rate_range(name: str, arr: np.ndarray) -> None:
    """LimitError when a finite value of `arr` is outside RATE_RANGES[name] (inf: none)."""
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
                check_rate_range(name, arr)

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

    def as_dict(self) -> dict[str, object]:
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


# The keys of a TOML [limits] table (validation profiles, suite cases, sweep specs).
LIMIT_KEYS = ("joint_velocity_rad_s", "joint_acceleration_rad_s2", "motor_model",
              "no_load_speed_rad_s", "start_speed", "end_speed")


def limit_spec_from_table(t: Table, systems: Sequence[str] = ()) -> LimitSpec | None:
    """A TOML [limits] table (a tomlfile.Table, keys LIMIT_KEYS) -> LimitSpec (None when
    empty). Speeds and accelerations: one number or a list per joint; no-load speeds likewise
    per motor. With `systems`, the lists are also checked against each system's joints.
    Errors are the table's file's own, with file:line [key]."""
    t.only(LIMIT_KEYS)
    if not t.data:
        return None

    def values(key: str) -> float | tuple[float, ...] | None:
        if key not in t:
            return None
        v = t.get(key)
        if isinstance(v, list):
            if not v or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
                raise t.fail(f"{key} must be a number or a list of numbers", key)
            return tuple(float(x) for x in v)
        return t.number(key, positive=True)

    # Read in this order (the first bad key is the one reported), checked together below.
    joint_velocity = values("joint_velocity_rad_s")
    joint_acceleration = values("joint_acceleration_rad_s2")
    motor_model = (t.choice("motor_model", MOTOR_MODELS, None, what="motor model")
                   if "motor_model" in t else None)
    no_load_speed = values("no_load_speed_rad_s")
    start_speed = t.number("start_speed", 0.0, minimum=0.0)
    end_speed = t.number("end_speed", 0.0, minimum=0.0)
    try:
        spec = LimitSpec(joint_velocity=joint_velocity, joint_acceleration=joint_acceleration,
                         motor_model=motor_model, no_load_speed=no_load_speed,
                         start_speed=start_speed, end_speed=end_speed)
    except TorusBenchError as exc:
        raise t.fail(str(exc)) from None
    for system in systems:
        try:
            spec.resolve(system)
        except TorusBenchError as exc:
            raise t.fail(f"{exc} (system {system})") from None
    return spec


def override_limits(base: LimitSpec | None, overrides: dict[str, Any]) -> LimitSpec | None:
    """`base` (None: the system defaults) with the fields in `overrides` replaced (checked
    again); no overrides: `base` itself."""
    if not overrides:
        return base
    return replace(base or LimitSpec(), **overrides)

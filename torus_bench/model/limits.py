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
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from torus_bench.errors import LimitsFileError
from torus_bench.model.system import JOINTS_PER_ARM, MODEL_FOLDERS, SYSTEM_ARMS, check_system_name
from torus_bench.resources import mjcf_dir
from torus_bench.tomlfile import read_table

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
        return DefaultLimits(system, joints, motors, inf_j, inf_j.copy(), "peak", inf_m, str(file))
    top = read_table(file, LimitsFileError)
    top.only(("joint_velocity_rad_s", "joint_acceleration_rad_s2", "motor"))

    def per_name(table_key: str, names: tuple[str, ...], table=top) -> np.ndarray:
        sub = table.table(table_key, names)
        return np.array([sub.number(n, positive=True) if n in sub else math.inf for n in names])

    motor = top.table("motor", ("model", "no_load_speed_rad_s"))
    return DefaultLimits(
        system=system, joints=joints, motors=motors,
        velocity=per_name("joint_velocity_rad_s", joints),
        acceleration=per_name("joint_acceleration_rad_s2", joints),
        motor_model=motor.choice("model", MOTOR_MODELS, "peak", what="motor model"),
        no_load_speed=per_name("no_load_speed_rad_s", motors, motor),
        file=str(file),
    )

"""The validation profile: how `torus-bench validate` plans and replays each case, and the
tolerances of its verdicts (validation/profiles/<name>.toml; schema: `load_profile`).

Sections: [plan] planner, gridpoints, fine and the force-limited pair's grip model (grip,
friction, grip_reserve: model.grip_keys, the reader suite files and sweep specs share);
[replay] timestep_s, PD gains, gain_scaling, contact; [tolerance] (TOLERANCE_KEYS);
[payloads_kg] overrides by "case.system"; [negative_control] and [motor_control] (cases that
must FAIL); [limits] (model.limits.limit_spec_from_table).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench import resources
from torus_bench.errors import LimitError, ProfileError
from torus_bench.model.grip_keys import read_grip_keys
from torus_bench.model.limits import limit_spec_from_table
from torus_bench.planning.grip import GripModel
from torus_bench.sim.replay import Gains
from torus_bench.tomlfile import named_file, read_table

TOLERANCE_KEYS: dict[str, float] = {
    "plan_ratio": 1.001, "inverse_dynamics_nm": 1e-6, "joint_error_rad": 1e-3,
    "position_error_m": 1e-3, "angle_error_rad": 1e-3, "torque_excess_ratio": 0.01,
    "grip_force_n": 2.0, "grip_force_rel": 0.01, "force_limit_ratio": 1.01,
    "loop_residual_m": 1e-4, "energy_error": 0.05, "joint_limit_ratio": 1.01, "slip_m": 1e-3,
    "mujoco_warnings": 0.0,
}
# tolerances that may be 0 (a count); the others must be > 0
ZERO_TOLERANCES: tuple[str, ...] = ("mujoco_warnings",)


GAIN_SCALINGS: tuple[str, ...] = ("limit", "uniform")
# [plan]'s grip keys (model.grip_keys): the force-limited pair cases' grip model
PLAN_GRIP_KEYS: tuple[str, ...] = ("grip", "friction", "grip_reserve")


@dataclass(frozen=True)
class ProfileSettings:
    """What every validation profile (planar: ValidationProfile; URDF systems:
    validate_spatial.SpatialProfile) sets: its name, file and suite, the plan's planner and
    grids, the replay's step [s] and joint PD gains [N m/rad, N m s/rad]."""

    name: str
    file: Path | None
    suite: str
    planner: str = "ra"
    gridpoints: int = 200
    fine: int = 10
    timestep_s: float = 0.00025
    kp: float = 2000.0
    kd: float = 120.0
    gain_scaling: str = "limit"

    def gains(self, torque_limits: Any) -> Gains:
        """PD gains per motor: kp, kd as given ("uniform") or scaled by each motor's limit over
        the strongest one ("limit": the paper arms' wrist gets 67.8/452 of the shoulder's
        gains, a Panda's 12 N m wrist 12/87)."""
        limits = np.asarray(torque_limits, dtype=float)
        scale = limits / limits.max() if self.gain_scaling == "limit" else np.ones_like(limits)
        return Gains.of(limits.size, self.kp * scale, self.kd * scale)


def read_tolerances(table: Any, defaults: Mapping[str, float]) -> dict[str, float]:
    """A profile's [tolerance] over its defaults: each > 0, a count of ZERO_TOLERANCES >= 0."""
    tolerance = dict(defaults)
    for k in table:
        tolerance[k] = (table.number(k, minimum=0.0) if k in ZERO_TOLERANCES
                        else table.number(k, positive=True))
    return tolerance


def above_one(table: Any, key: str, why: str) -> float:
    """A negative control's factor `key` (> 1: `why`), ProfileError at its line otherwise."""
    value = float(table.number(key, positive=True))
    if value <= 1.0:
        raise table.fail(f"{key} must be > 1 ({why})", key)
    return value


RAISED_LIMITS = "the control is planned with raised limits"


@dataclass(frozen=True)
class NegativeControl:
    case: str
    system: str
    payload_kg: float
    limit_scale: float


@dataclass(frozen=True)
class MotorControl:
    """A case planned with peak motors and replayed on linear ones: must FAIL."""

    case: str
    system: str
    payload_kg: float
    no_load_speed: float


@dataclass(frozen=True)
class ValidationProfile(ProfileSettings):
    """How to plan and replay, and the tolerances (see validation/profiles/paper.toml)."""

    tolerance: Mapping[str, float] = field(default_factory=lambda: dict(TOLERANCE_KEYS))
    payloads_kg: Mapping[str, float] = field(default_factory=dict)
    negative_control: NegativeControl | None = None
    limits: Any = None  # a LimitSpec (None: the systems' defaults)
    motor_control: MotorControl | None = None
    grip: str = "world"  # grip model of the force-limited pair cases (planning/grip.py)
    friction: float | None = None
    grip_reserve: float | None = None  # cone: share of friction/tipping left unused
    contact: bool = False  # cone cases: also replay with the bar held by contact (sim/contact.py)
    grip_override: bool = False  # grip/friction from the CLI: they replace the suite cases' too

    def as_dict(self) -> dict[str, object]:
        nc = self.negative_control
        return {
            "name": self.name, "file": str(self.file) if self.file else None, "suite": self.suite,
            "plan": {"planner": self.planner, "gridpoints": self.gridpoints, "fine": self.fine,
                     "grip": self.grip, "friction": self.friction,
                     "grip_reserve": self.grip_reserve},
            "replay": {"timestep_s": self.timestep_s, "kp_nm_per_rad": self.kp,
                       "kd_nms_per_rad": self.kd, "gain_scaling": self.gain_scaling,
                       "contact": self.contact},
            "tolerance": dict(self.tolerance), "payloads_kg": dict(self.payloads_kg),
            "negative_control": None if nc is None else nc.__dict__.copy(),
            "limits": None if self.limits is None else self.limits.as_dict(),
            "motor_control": None if self.motor_control is None else self.motor_control.__dict__.copy(),
        }


def profiles_dir() -> Path:
    return resources.repo_root() / "validation" / "profiles"


def available_profiles() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in profiles_dir().glob("*.toml")))


def profile_file(name_or_file: str | os.PathLike[str]) -> Path:
    return named_file(name_or_file, profiles_dir(), "validation profile", available_profiles)


def load_profile(name_or_file: str | os.PathLike[str]) -> ValidationProfile:
    """Read a validation profile (tolerances, planner settings, replay settings).

    Args:
        name_or_file: a name in validation/profiles ('paper') or a .toml file.

    Returns:
        The ValidationProfile.

    Raises:
        UnknownChoiceError (no such name), ProfileError (file:line [key]: a malformed file).
    """
    file = profile_file(name_or_file)
    top = read_table(file, ProfileError)
    top.only(("name", "suite", "plan", "replay", "tolerance", "payloads_kg", "negative_control",
              "limits", "motor_control"))
    limits = limit_spec_from_table(top.table("limits"))
    mc_t = top.table("motor_control", ("case", "system", "payload_kg", "no_load_speed_rad_s"))
    motor_control = None
    if mc_t.data:
        mc_t.require("case", "system", "payload_kg", "no_load_speed_rad_s")
        motor_control = MotorControl(str(mc_t.get("case")), str(mc_t.get("system")),
                                     mc_t.number("payload_kg", positive=True),
                                     mc_t.number("no_load_speed_rad_s", positive=True))
    plan_t = top.table("plan", ("planner", "gridpoints", "fine", *PLAN_GRIP_KEYS))
    replay_t = top.table("replay", ("timestep_s", "kp_nm_per_rad", "kd_nms_per_rad", "gain_scaling",
                                    "contact"))
    tol_t = top.table("tolerance", tuple(TOLERANCE_KEYS))
    payload_t = top.table("payloads_kg")
    nc_t = top.table("negative_control", ("case", "system", "payload_kg", "limit_scale"))
    scaling = replay_t.choice("gain_scaling", GAIN_SCALINGS, "limit")
    tolerance = read_tolerances(tol_t, TOLERANCE_KEYS)
    payloads = {}
    for k in payload_t:
        if k.count(".") != 1:
            raise payload_t.fail(f"keys are 'case.system' (e.g. \"case1.pair\"), got {k!r}", k)
        payloads[k] = payload_t.number(k, positive=True)
    control = None
    if nc_t.data:
        nc_t.require("case", "system", "payload_kg", "limit_scale")
        control = NegativeControl(str(nc_t.get("case")), str(nc_t.get("system")),
                                  nc_t.number("payload_kg", positive=True),
                                  above_one(nc_t, "limit_scale", RAISED_LIMITS))
    # a reserve serves the cone cases (a suite case's own cone too), whatever the profile's grip
    grip = read_grip_keys(plan_t, PLAN_GRIP_KEYS, reserve_for="cone")
    return ValidationProfile(
        name=str(top.get("name", file.stem)), file=file, suite=str(top.get("suite", file.stem)),
        planner=str(plan_t.get("planner", "ra")),
        gridpoints=plan_t.integer("gridpoints", 200, minimum=1),
        fine=plan_t.integer("fine", 10, minimum=1),
        timestep_s=replay_t.number("timestep_s", 0.00025, positive=True),
        kp=replay_t.number("kp_nm_per_rad", 2000.0),
        kd=replay_t.number("kd_nms_per_rad", 120.0),
        gain_scaling=scaling,
        tolerance=tolerance, payloads_kg=payloads, negative_control=control,
        limits=limits, motor_control=motor_control,
        grip=grip.grip, friction=grip.friction, grip_reserve=grip.grip_reserve,
        contact=_flag(replay_t, "contact"),
    )


def with_grip(profile: ValidationProfile, grip: str | None, friction: float | None,
              contact: bool, grip_reserve: float | None = None, *,
              suite_has_cone: bool = False) -> ValidationProfile:
    """The profile with its grip model, friction, grip reserve and contact replay
    overridden (CLI options); checked like the planner's options (LimitError,
    UnknownChoiceError). `suite_has_cone`: a suite case brings its own cone grip, so the
    contact replay has something to replay even when the profile's grip is not the cone."""
    given = (grip is not None or friction is not None or grip_reserve is not None
             or profile.grip_override)
    grip = profile.grip if grip is None else grip
    friction = profile.friction if friction is None else friction
    reserve = profile.grip_reserve if grip_reserve is None else grip_reserve
    if grip != "world" or friction is not None or reserve is not None:
        GripModel.make(grip, 1.0, None, friction, 1.0, reserve)  # the same checks as planning's
    if contact and grip != "cone" and not (suite_has_cone and not given):
        raise LimitError("the contact replay needs the cone grip (--grip cone --friction MU)")
    return replace(profile, grip=grip, friction=friction, grip_reserve=reserve,
                   contact=contact or profile.contact, grip_override=given)


def _flag(table: Any, key: str) -> bool:
    value = table.get(key, False)
    if not isinstance(value, bool):
        raise table.fail(f"{key} must be true or false, got {value!r}", key)
    return value


"""Verdicts: plan each case of a suite, check it in MuJoCo, and say PASS or FAIL with stated tolerances.

A case is one (path, system, payload, force limit). Its checks, each against a tolerance of
the validation profile (validation/profiles/<name>.toml):

- the plan exists and keeps its own bounds on the fine grid (`plan_ratio`);
- MuJoCo's inverse dynamics on the planned motion equals the planned (tau, lam) up to the
  internal-force term (`inverse_dynamics_nm`);
- replayed with feedforward + PD, clipped at the motor limits: joint, bar position and bar
  angle tracking errors; the torque the PD asked for beyond the limits; simulated against
  planned grip forces and grip forces against the force limit or grip model (extrapolated to
  step 0 from a second replay at half the step: the replay's grip error is first order in its
  step, `extrapolated_grips`); loop closure; MuJoCo warnings (counted and with their text,
  sim/mujoco_warnings.py; the profile's `mujoco_warnings`); blow-ups (NaN, runaway speeds,
  energy balance);
- cone cases with `contact`: the contact replay holds the bar (`contact_checks`), and its
  half-friction control loses it (it slides, or it runs away to the blow-up guard).

Reported without a verdict: the open-loop drift, the time spent clipped, the share of time
with at least 1 + p - d active bounds in the plan and in the replay.

Every suite run also runs a negative control (the profile's `[negative_control]`): a payload
known to be infeasible, planned with raised torque limits and replayed with the true ones. It
must FAIL; if it passes, the validator cannot tell and the run fails.

Limits (the profile's `[limits]`: joint speed/acceleration limits, motor model, no-load speeds,
boundary speeds; schema below) are planned with, the replay runs on the motors the plan was
made for (`linear`: velocity-biased MuJoCo actuators, so the simulator decides whether the
torque was there), and the joint speeds and accelerations MuJoCo produced are checked against
the limits (`joint_limit_ratio`). The `[motor_control]` negative control plans a case with
`peak` motors and replays it on `linear` ones of the given no-load speeds, where the derating
binds: it must FAIL too. A suite case's `[case.limits]` replace the profile's `[limits]` for
that case, and its grip keys (`grip`, `friction`, ...) the profile's `plan.grip` for its
force-limited pair, unless the command line gives `--grip`/`--friction` (`with_grip`).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench import resources
from torus_bench.errors import InfeasibleError, LimitError, ProfileError, TorusBenchError, UnknownChoiceError
from torus_bench.model.grip import DEFAULT_GRIP, check_grip_reserve
from torus_bench.model.limits import limit_spec_from_table
from torus_bench.model.system import build_system
from torus_bench.paths.suite import Suite, SuiteCase
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.grip import GRIP_MODELS, GripModel
from torus_bench.planning.limits import LimitSpec
from torus_bench.planning.solve import plan
from torus_bench.progress import Progress
from torus_bench.provenance import versions
from torus_bench.sim.contact import contact_replay
from torus_bench.sim.inverse import inverse_check
from torus_bench.sim.mujoco_warnings import captured as captured_warnings
from torus_bench.sim.mujoco_warnings import warning_count
from torus_bench.sim.replay import Gains, check_simulable, replay
from torus_bench.tomlfile import named_file, read_table

PASS, FAIL, ERROR = "PASS", "FAIL", "ERROR"


# --- profile --------------------------------------------------------------------------------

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
class ValidationProfile:
    """How to plan and replay, and the tolerances (see validation/profiles/paper.toml)."""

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

    def gains(self, torque_limits: Any) -> Any:
        """PD gains per motor: kp, kd as given ("uniform") or scaled by each motor's limit over
        the strongest one ("limit": the wrist gets 67.8/452 of the shoulder's gains)."""
        limits = np.asarray(torque_limits, dtype=float)
        scale = limits / limits.max() if self.gain_scaling == "limit" else np.ones_like(limits)
        return Gains.of(limits.size, self.kp * scale, self.kd * scale)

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
    plan_t = top.table("plan", ("planner", "gridpoints", "fine", "grip", "friction",
                                "grip_reserve"))
    replay_t = top.table("replay", ("timestep_s", "kp_nm_per_rad", "kd_nms_per_rad", "gain_scaling",
                                    "contact"))
    tol_t = top.table("tolerance", tuple(TOLERANCE_KEYS))
    payload_t = top.table("payloads_kg")
    nc_t = top.table("negative_control", ("case", "system", "payload_kg", "limit_scale"))
    scaling = replay_t.choice("gain_scaling", GAIN_SCALINGS, "limit")
    tolerance = dict(TOLERANCE_KEYS)
    for k in tol_t:
        tolerance[k] = (tol_t.number(k, minimum=0.0) if k in ZERO_TOLERANCES
                        else tol_t.number(k, positive=True))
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
                                  nc_t.number("limit_scale", positive=True))
        if control.limit_scale <= 1.0:
            raise nc_t.fail("limit_scale must be > 1 (the control is planned with raised limits)",
                            "limit_scale")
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
        grip=plan_t.choice("grip", GRIP_MODELS, "world"),
        friction=plan_t.number("friction", positive=True) if "friction" in plan_t else None,
        grip_reserve=_reserve(plan_t),
        contact=_flag(replay_t, "contact"),
    )


def _reserve(plan_t: Any) -> float | None:
    """[plan] grip_reserve, checked as the planner checks it (a fraction in [0, 1); it applies
    to the cone cases, so any profile grip may carry it for them)."""
    if "grip_reserve" not in plan_t:
        return None
    try:
        return check_grip_reserve(plan_t.number("grip_reserve"), "cone")
    except TorusBenchError as exc:
        raise plan_t.fail(str(exc), "grip_reserve") from None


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


# --- cases ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunSpec:
    """One case to validate: a suite case on one system at one payload (and force limit)."""

    case: str
    system: str
    payload_kg: float
    force_limit_n: float | None = None
    limit_scale: float = 1.0
    control: bool = False
    replay_no_load_speed: float | None = None  # motor control: plan peak, replay linear motors
    limits: Any = None  # the suite case's [case.limits] (None: the profile's)
    grip: Mapping[str, Any] | None = field(default=None, hash=False)  # the case's (None: profile's)

    @property
    def label(self) -> str:
        name = f"{self.case}.{self.system}"
        if self.force_limit_n is not None:
            name += f"_f{self.force_limit_n:g}"
        if self.replay_no_load_speed is not None:
            return name + "_motor_control"
        return name + ("_control" if self.control else "")


def run_specs(suite: Suite, profile: ValidationProfile) -> list[RunSpec]:
    """The suite's cases in order: each system at its payload (profile overrides by
    'case.system'), then the pair with the force limit where the case sets one. A case's
    [case.limits] replace the profile's [limits]; its grip keys the profile's grip (unless the
    CLI gave one: `with_grip`)."""
    specs = []
    for case in suite.cases:
        for system, payload in case.payloads_kg.items():
            payload = profile.payloads_kg.get(f"{case.name}.{system}", payload)
            specs.append(RunSpec(case.name, system, payload, limits=case.limits))
        if case.force_limit_n is not None and case.force_limited_payload_kg is not None:
            payload = profile.payloads_kg.get(f"{case.name}.pair_force_limited",
                                              case.force_limited_payload_kg)
            grip = case.grip_kwargs()
            own = grip != {"grip": DEFAULT_GRIP, "friction": None, "pad_half_height": None,
                           "grip_reserve": None, "moment_limit": None}
            specs.append(RunSpec(case.name, "pair", payload, case.force_limit_n, limits=case.limits,
                                 grip=grip if own and not profile.grip_override else None))
    return specs


def motor_control_spec(profile: ValidationProfile) -> RunSpec | None:
    mc = profile.motor_control
    if mc is None:
        return None
    return RunSpec(mc.case, mc.system, mc.payload_kg, None, 1.0, control=True,
                   replay_no_load_speed=mc.no_load_speed)


def control_spec(profile: ValidationProfile) -> RunSpec | None:
    nc = profile.negative_control
    if nc is None:
        return None
    return RunSpec(nc.case, nc.system, nc.payload_kg, None, nc.limit_scale, control=True)


@dataclass(frozen=True)
class Check:
    name: str
    value: float | None
    limit: float
    passed: bool
    unit: str = ""
    detail: str = ""

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "value": self.value, "limit": self.limit, "passed": self.passed,
                "unit": self.unit, "detail": self.detail}


@dataclass
class CaseResult:
    """The outcome of one case: verdict, checks, scalar metrics; the trajectory and the replays
    are kept (not serialised) for figures and recordings."""

    spec: RunSpec
    planner: str
    verdict: str
    checks: list[Check] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    timings: dict[str, float] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    traj: Any = None
    replay_tracking: Any = None  # the replay with feedforward + PD tracking
    replay_open: Any = None
    replay_contact: Any = None  # the contact replay (sim/contact.py), cone cases with `contact`

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    def failed_checks(self) -> list[str]:
        return [c.name for c in self.checks if not c.passed]

    def summary(self) -> dict[str, Any]:
        """The table's row: case, system, payload, planner, duration, errors, verdict."""
        tracked = self.metrics.get("replay_pd", {})
        return {
            "label": self.spec.label, "case": self.spec.case, "system": self.spec.system,
            "payload_kg": self.spec.payload_kg, "force_limit_n": self.spec.force_limit_n,
            "planner": self.planner, "duration_s": self.metrics.get("plan", {}).get("duration_s"),
            "joint_error_max_rad": tracked.get("joint_error_max_rad"),
            "position_error_max_m": tracked.get("position_error_max_m"),
            "torque_excess_max_nm": tracked.get("torque_excess_max_nm"),
            # the error the grip check judges (extrapolated to step 0), else the replay's own
            "grip_force_error_max_n": self.metrics.get("grip_force_error_step0_n",
                                                       tracked.get("grip_force_error_max_n")),
            "verdict": self.verdict,
        }

    def as_dict(self) -> dict[str, Any]:
        out = self.summary()
        out.update(control=self.spec.control, limit_scale=self.spec.limit_scale,
                   checks=[c.as_dict() for c in self.checks], failed=self.failed_checks(),
                   metrics=self.metrics, error=self.error, timings=self.timings, files=self.files)
        return out


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _check(name: str, value: float | None, limit: float, unit: str = "", *, at_least: bool = False,
           detail: str = "") -> Check:
    ok = value is not None and math.isfinite(value) and (value >= limit if at_least else value <= limit)
    return Check(name, _finite(value), limit, bool(ok), unit, detail)


def validate_case(spec: RunSpec, suite_case: SuiteCase, profile: ValidationProfile) -> CaseResult:
    """Plan, cross-check and replay one case; never raises for a failing case (the error is
    the verdict's detail), only for programming errors outside torus-bench's own types."""
    tol = profile.tolerance
    result = CaseResult(spec=spec, planner=profile.planner, verdict=ERROR)
    t_start = time.perf_counter()
    try:
        system = build_system(spec.system, spec.payload_kg)
        check_simulable(system)
        path = suite_case.load_path()
        limits = spec.limits if spec.limits is not None else profile.limits
        if spec.replay_no_load_speed is not None:  # the motor control plans with peak motors
            limits = replace(limits or LimitSpec(), motor_model="peak")
        grip: dict[str, Any] = {}
        if spec.force_limit_n is not None and spec.system == "pair":
            grip = dict(spec.grip or {"grip": profile.grip, "friction": profile.friction,
                                      "grip_reserve": profile.grip_reserve})

        def planned(system: Any) -> Any:  # the case's bounds for `system` (its torque limits)
            bounds = Bounds.for_system(system, spec.force_limit_n, limits=limits, **grip)
            return plan(system, path, bounds, planner=profile.planner,
                        gridpoints=profile.gridpoints, fine=profile.fine)

        if spec.limit_scale != 1.0:
            try:
                planned(system)
                known_infeasible = False
            except InfeasibleError:
                known_infeasible = True
            result.metrics["infeasible_at_true_limits"] = known_infeasible
            system = system.with_torque_limits(system.model_torque_limits * spec.limit_scale)
        t0 = time.perf_counter()
        try:
            traj = planned(system)
        except InfeasibleError as exc:
            result.timings["plan_s"] = time.perf_counter() - t0
            result.checks.append(Check("plan feasible", None, 0.0, False, detail=str(exc)))
            result.verdict = FAIL
            result.error = str(exc)
            return result
        result.timings["plan_s"] = time.perf_counter() - t0
        result.traj = traj
        result.metrics["plan"] = {
            "duration_s": traj.duration, "gridpoints": traj.gridpoints, "samples": int(traj.t.size),
            "max_ratio": traj.max_ratio, "max_torque_ratio": traj.max_torque_ratio,
            "max_force_n": traj.max_force, "saturated_fraction": traj.saturated_fraction,
            "min_active_theory": traj.min_active_theory, "solve_time_s": traj.solve_time,
            "torque_limits_nm": traj.bounds.torque_limits.tolist(),
            "max_joint_speed": traj.max_joint_speed,
            "max_joint_acceleration": traj.max_joint_acceleration, "limits": traj.limits.as_dict(),
            "grip": traj.bounds.grip_model.as_dict(),
        }
        result.checks.append(_check("plan within its bounds", traj.max_ratio, tol["plan_ratio"]))

        t0 = time.perf_counter()
        with captured_warnings() as inverse_warnings:
            inv = inverse_check(system, traj)
        result.timings["inverse_s"] = time.perf_counter() - t0
        result.metrics["inverse_dynamics"] = {**inv.metrics(),
                                              "warning_messages": list(inverse_warnings)}
        result.checks.append(_check("mj_inverse vs plan (null space removed)", inv.projected_max,
                                    tol["inverse_dynamics_nm"], "N m"))

        gains = profile.gains(system.model_torque_limits)
        motor = {} if spec.replay_no_load_speed is None else {
            "motor_model": "linear", "no_load_speed": spec.replay_no_load_speed}
        t0 = time.perf_counter()
        rep = replay(system, traj, mode="pd", gains=gains, timestep=profile.timestep_s, **motor)
        result.timings["replay_pd_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        rep_open = replay(system, traj, mode="open_loop", timestep=profile.timestep_s, **motor)
        result.timings["replay_open_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()  # the grip check's second step size (grip_force_check)
        rep_half = replay(system, traj, mode="pd", gains=gains, timestep=0.5 * profile.timestep_s,
                          **motor)
        result.timings["replay_pd_half_step_s"] = time.perf_counter() - t0
        result.replay_tracking, result.replay_open = rep, rep_open
        result.metrics["replay_pd"] = rep.metrics()
        result.metrics["replay_open_loop"] = rep_open.metrics()
        result.metrics["replay_pd_half_step"] = rep_half.metrics()
        result.metrics["open_loop_drift_rad"] = _finite(rep_open.joint_error_max)
        checks = _replay_checks(rep, tol, rep_half)
        result.metrics["grip_force_error_step0_n"] = next(
            c.value for c in checks if c.name == "grip force sim vs plan")
        checks.append(_warnings_check("MuJoCo warnings (inverse dynamics)", {}, inverse_warnings,
                                      tol))
        if traj.bounds.grip != "world" and traj.bounds.force_limit is not None:
            checks = [c for c in checks if c.name != "grip force vs force limit"] + [
                _grip_model_check(traj, rep, tol, extrapolated_grips(rep, rep_half))]
        result.checks += checks
        result.checks += _joint_limit_checks(system, traj, rep, tol)
        if profile.contact and traj.bounds.grip == "cone":
            t0 = time.perf_counter()
            checks, result.replay_contact = contact_checks(traj, profile, result.metrics)
            result.checks += checks
            result.timings["replay_contact_s"] = time.perf_counter() - t0
        result.verdict = PASS if all(c.passed for c in result.checks) else FAIL
    except TorusBenchError as exc:  # SimulationError included
        result.verdict = ERROR
        result.error = f"{type(exc).__name__}: {exc}"
    finally:
        result.timings["total_s"] = time.perf_counter() - t_start
    return result


def _grip_model_check(traj: Any, rep: Any, tol: Mapping[str, float], grips: Any) -> Check:
    """The welded replay's simulated grip wrenches (extrapolated to step 0:
    `extrapolated_grips`) against the plan's grip model (bar, cone): the largest row ratio at
    the simulated bar angles. A cone's grip reserve is a margin of the plan, kept for what the
    plan does not model: the replay is judged against the physical cone (the full mu f_n and
    r f_n), the plan itself against its reserve ("plan within its bounds")."""
    model = traj.bounds.grip_model.without_reserve()
    n = len(grips)
    ok = np.all(np.isfinite(grips), axis=1) & np.isfinite(rep.pose[:n, 2])
    ratios = model.rows(rep.pose[:n, 2][ok], traj.hands).ratios(grips[ok])
    worst = float(np.max(ratios)) if ratios.size and ok.all() else math.inf
    return _check(f"grip wrenches vs the {model.name} model", worst, tol["force_limit_ratio"],
                  "of bound")


def contact_checks(traj: Any, profile: ValidationProfile,
                   metrics: dict[str, Any]) -> tuple[list[Check], Any]:
    """The contact replay (sim/contact.py) of a cone plan: no slip (< slip_m), bar pose within
    the tolerances, run completed, no MuJoCo warning (the profile's `mujoco_warnings`); and its
    negative control, the same plan with MuJoCo's friction at half the plan's, which must lose
    the bar (else the check cannot tell): it slips slip_m or more, or it is lost so fast that
    the run stops at its blow-up guard (`ContactReplay.slipped`: only the friction differs
    from the replay that held, so what ran away is the bar). Returns the checks and the replay
    (kept for the recording and the figure)."""
    tol = profile.tolerance
    # the contact model's own timestep (robots/mjcf/pair_contact: its stiff contacts need 0.1 ms)
    kw = dict(kp=profile.kp, kd=profile.kd, gain_scaling=profile.gain_scaling)
    run = contact_replay(traj, **kw)  # type: ignore[arg-type]
    half = contact_replay(traj, friction=0.5 * float(traj.bounds.friction), **kw)  # type: ignore[arg-type]
    metrics["replay_contact"] = run.metrics()
    metrics["replay_contact_half_friction"] = half.metrics()
    fe = run.force_errors()
    detail = (f"f_n sim {metrics['replay_contact']['f_n_sim_range_n']} N vs plan "
              f"{metrics['replay_contact']['f_n_plan_range_n']} N; max |f_n error| "
              f"{fe['f_n']:.4g} N, |f.n error| {fe['f_t']:.4g} N; the plan's grip reserve "
              f"{run.grip_reserve:g}")
    if run.grip_reserve == 0.0:
        detail += " (without one a time-optimal plan holds the pads at impending slip: --grip-reserve)"
    if half.completed:
        half_detail = (f"slid {half.slip_reached:.4g} m; the same plan with MuJoCo's friction at "
                       "half the plan's must slip")
    else:
        half_detail = (f"the bar was lost: the run stopped at its blow-up guard ({half.blowup}) "
                       f"after sliding {half.slip_reached:.4g} m; a control that loses the bar "
                       "has slipped")
    half_check = Check("half-friction control slips", _finite(half.slip_reached), tol["slip_m"],
                       half.slipped(tol["slip_m"]), "m", half_detail)
    return [
        _check("contact replay completed", 1.0 if run.completed else 0.0, 1.0, at_least=True,
               detail=run.blowup or ""),
        _warnings_check("MuJoCo warnings (contact)", run.warnings, run.warning_messages, tol),
        _check("pad-bar slip (contact)", run.slip_max, tol["slip_m"], "m", detail=detail),
        _check("bar position error (contact)", run.position_error_max, tol["position_error_m"], "m"),
        _check("bar angle error (contact)", run.angle_error_max, tol["angle_error_rad"], "rad"),
        half_check,
    ], run


def _warnings_check(name: str, counts: Mapping[str, int], messages: Any,
                    tol: Mapping[str, float]) -> Check:
    """MuJoCo's warnings of a run (its data's counters and the text MuJoCo reported, see
    sim/mujoco_warnings.py) against the profile's `mujoco_warnings` (a count, default 0)."""
    texts = list(dict.fromkeys(messages))  # each distinct text once, in order
    parts = [f"{k} x{v}" for k, v in counts.items()] + texts[:3]
    if len(texts) > 3:
        parts.append(f"... {len(texts) - 3} more")
    return _check(name, float(warning_count(dict(counts), list(messages))),
                  tol["mujoco_warnings"], detail="; ".join(parts))


def extrapolated_grips(rep: Any, rep_half: Any) -> Any:
    """The simulated grip wrenches (n, 3 h) extrapolated to step 0 per profile step: the
    plan's step means plus e0 = 2 e(dt/2) - e(dt) (Richardson), e = sim - plan of each replay
    against its own step means, e(dt/2) its two half steps averaged. (Each replay against its
    own reference: the step means of a force that jumps inside a step differ between the two
    grids by more than the error looked for.)

    The welded replay's grip forces carry an error first order in its step (semi-implicit
    Euler; measured on random paths at 1 kg, where the motions are fastest, against the plan:
    15.4 / 6.9 / 4.1 / 2.1 N at 0.5 / 0.25 / 0.125 / 0.0625 ms on seed 19, the same at 200 and
    400 grid points, smooth over milliseconds, not spikes at switches), so at the profile's
    step the error is the replay's, not the plan's. Extrapolated, it is <= 0.6 N where the
    0.25 ms replay was off by up to 6.9 N (seeds 7, 9, 19, 28 at 1 kg, unbounded and 200 N);
    a plan whose grip forces are wrong stays wrong at every step and still fails."""
    n = min(len(rep.grip), len(rep_half.grip) // 2)
    fine = rep_half.grip_error()
    e0 = (fine[0:2 * n:2] + fine[1:2 * n:2]) - rep.grip_error()[:n]  # 2 x the pairs' mean - e(dt)
    return np.asarray(rep.grip_ref[:n]) + e0


def _force_columns(grips: Any) -> list[int]:
    return [c for c in range(grips.shape[1]) if c % 3 != 2]  # (fx, fz) of each hand


def grip_force_check(rep: Any, rep_half: Any, tol: Mapping[str, float]) -> Check:
    """Simulated (extrapolated to step 0: `extrapolated_grips`) against planned grip forces,
    within max(grip_force_n, grip_force_rel x the largest planned force)."""
    limit = max(tol["grip_force_n"], tol["grip_force_rel"] * rep.grip_force_scale)
    g0 = extrapolated_grips(rep, rep_half)
    cols = _force_columns(g0)
    e0 = (g0 - rep.grip_ref[:len(g0)])[:, cols]
    value = float(np.max(np.abs(e0))) if e0.size and np.all(np.isfinite(e0)) else math.inf
    detail = (f"extrapolated to step 0 from {rep.timestep * 1e3:g} ms "
              f"({rep.grip_force_error_max:.4g} N) and {rep_half.timestep * 1e3:g} ms "
              f"({rep_half.grip_force_error_max:.4g} N)")
    return _check("grip force sim vs plan", value, limit, "N", detail=detail)


def _force_limit_check(rep: Any, rep_half: Any, tol: Mapping[str, float]) -> Check:
    """The largest simulated grip force component (extrapolated to step 0, as the grip error
    check) against the force limit."""
    g0 = extrapolated_grips(rep, rep_half)
    forces = np.abs(g0[:, _force_columns(g0)])
    worst = float(np.max(forces)) if forces.size and np.all(np.isfinite(forces)) else math.inf
    return _check("grip force vs force limit", worst / rep.force_limit, tol["force_limit_ratio"],
                  "of limit", detail=f"{worst:.4g} N extrapolated to step 0 "
                  f"({rep.grip_force_max:.4g} N at {rep.timestep * 1e3:g} ms), limit "
                  f"{rep.force_limit:g} N")


def _replay_checks(rep: Any, tol: Mapping[str, float], rep_half: Any) -> list[Check]:
    counts = dict(rep.warnings)
    for k, v in rep_half.warnings.items():
        counts[k] = counts.get(k, 0) + v
    checks = [
        _check("simulation completed", 1.0 if rep.completed else 0.0, 1.0, at_least=True,
               detail=rep.blowup or ""),
        _check("simulation at half the step completed", 1.0 if rep_half.completed else 0.0, 1.0,
               at_least=True, detail=rep_half.blowup or ""),
        _warnings_check("MuJoCo warnings", counts,
                        (*rep.warning_messages, *rep_half.warning_messages), tol),
        _check("energy balance", rep.energy_error, tol["energy_error"]),
        _check("joint tracking error", rep.joint_error_max, tol["joint_error_rad"], "rad"),
        _check("bar position error", rep.position_error_max, tol["position_error_m"], "m"),
        _check("bar angle error", rep.angle_error_max, tol["angle_error_rad"], "rad"),
        _check("torque demanded beyond limits", rep.torque_excess_ratio, tol["torque_excess_ratio"],
               "of limit", detail=f"{rep.torque_excess_max:.4g} N m, clipped {rep.clipped_time:.4g} s"),
        grip_force_check(rep, rep_half, tol),
    ]
    if rep.system == "pair":
        checks.append(_check("loop closure", rep.loop_residual_max, tol["loop_residual_m"], "m"))
    if rep.force_limit is not None:
        checks.append(_force_limit_check(rep, rep_half, tol))
    return checks


def _joint_limit_checks(system: Any, traj: Any, rep: Any, tol: Mapping[str, float]) -> list[Check]:
    """MuJoCo's joint speeds and accelerations (every limited joint; the pair's passive right
    wrist psi_r' = theta_l' + phi_l' + psi_l' - theta_r' - phi_r') against the limits."""
    lim = traj.limits
    if not (np.isfinite(lim.velocity).any() or np.isfinite(lim.acceleration).any()):
        return []

    def six(v: np.ndarray) -> np.ndarray:
        if system.name != "pair":
            return v
        return np.column_stack([v, v[:, :3].sum(axis=1) - v[:, 3] - v[:, 4]])

    checks = []
    for what, data, limit in (("speed", six(rep.qvel[:-1]), lim.velocity),
                              ("acceleration", six(rep.qacc), lim.acceleration)):
        on = np.isfinite(limit)
        if on.any():
            ratio = np.abs(data[:, on]) / limit[on]
            worst = float(np.max(ratio)) if np.all(np.isfinite(ratio)) else math.inf
            names = np.array(lim.joints)[on]
            j = names[int(np.argmax(np.max(ratio, axis=0)))] if math.isfinite(worst) else ""
            checks.append(_check(f"MuJoCo joint {what} vs limit", worst, tol["joint_limit_ratio"],
                                 "of limit", detail=f"worst joint {j}"))
    return checks


# --- a suite run ------------------------------------------------------------------------------



def _suite_case(suite: Suite, name: str) -> SuiteCase:
    """A case of the suite; for the negative control of a suite without that case, the path
    file validation/paths/<name>.toml."""
    try:
        return suite.case(name)
    except UnknownChoiceError:
        file = resources.repo_root() / "validation" / "paths" / f"{name}.toml"
        if not file.is_file():
            raise
        return SuiteCase(name=name, path_file=file, payloads_kg={})


@dataclass
class SuiteRun:
    suite: str
    profile: ValidationProfile
    results: list[CaseResult]
    control: CaseResult | None
    wall_time: float = 0.0
    out_dir: Path | None = None
    motor_control: CaseResult | None = None

    @property
    def control_ok(self) -> bool:
        """The negative controls failed, as they must (True when there is none)."""
        return ((self.control is None or self.control.verdict == FAIL)
                and (self.motor_control is None or self.motor_control.verdict == FAIL))

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results) and self.control_ok

    def as_dict(self) -> dict[str, Any]:
        return {
            "suite": self.suite, "profile": self.profile.as_dict(), "passed": self.passed,
            "n_cases": len(self.results), "n_passed": sum(r.passed for r in self.results),
            "cases": [r.as_dict() for r in self.results],
            "negative_control": None if self.control is None else {
                **self.control.as_dict(), "expected": FAIL, "ok": self.control.verdict == FAIL},
            "motor_control": None if self.motor_control is None else {
                **self.motor_control.as_dict(), "expected": FAIL,
                "ok": self.motor_control.verdict == FAIL},
            "wall_time_s": self.wall_time, "versions": versions(),
        }


def run_suite(suite: Suite, profile: ValidationProfile, *, progress: Progress | None = None,
              with_control: bool = True, on_case: Callable[[CaseResult], None] | None = None,
              ) -> SuiteRun:
    """Validate every case of `suite` in MuJoCo (and the negative controls).

    Args:
        suite: the cases; profile: tolerances and settings (load_profile).
        progress: called per case; with_control: also run the negative controls.
        on_case: called with each result as soon as it is known (e.g. to write its files).

    Returns:
        The SuiteRun: every case's verdict, checks and metrics.

    Raises:
        Bad input (PathError, LimitError, ProfileError) before any case runs; a failing case
        is a verdict, not an exception.
    """
    t0 = time.perf_counter()
    specs = run_specs(suite, profile)
    ctrl = control_spec(profile) if with_control else None
    mctrl = motor_control_spec(profile) if with_control else None
    todo = specs + [c for c in (ctrl, mctrl) if c is not None]
    results: list[CaseResult] = []
    control = motor_control = None
    for i, spec in enumerate(todo):
        if progress:
            progress(i, len(todo), spec.label)
        res = validate_case(spec, _suite_case(suite, spec.case), profile)
        if on_case is not None:
            on_case(res)
        if spec.replay_no_load_speed is not None:
            motor_control = res
        elif spec.control:
            control = res
        else:
            results.append(res)
    if progress:
        progress(len(todo), len(todo), "done")
    return SuiteRun(suite.name, profile, results, control, time.perf_counter() - t0,
                    motor_control=motor_control)

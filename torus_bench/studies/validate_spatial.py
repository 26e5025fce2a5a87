"""Verdicts for URDF systems: plan each case of a spatial suite, replay it in MuJoCo, PASS or FAIL.

A case is one (path, system, payload) of a spatial suite (paths/spatial_suite.py). Its checks,
each against a tolerance of the spatial profile (validation/profiles/spatial.toml):

- the plan keeps its own bounds on its fine grid (`plan_ratio`);
- one arm: MuJoCo's inverse dynamics (mj_inverse) of the planned motion equals the planned
  feedforward torques (`inverse_dynamics_nm`; the pair's carry the internal wrench, which a
  tree's inverse dynamics cannot see);
- replayed with feedforward + PD clipped at the URDF efforts (the profile's gains in
  acceleration units, kp_per_s2 / kd_per_s: computed-torque, M(q_ref) times the PD
  acceleration, so that one profile is stable on every arm, sim/feedback.py; or a profile's own
  N m/rad joint gains, kp_nm_per_rad / kd_nms_per_rad / gain_scaling), welds closing the chain
  (sim/spatial_replay.py): completed, MuJoCo warnings, joint tracking, the held box's position
  and angle, the torque demanded beyond the limits, the welds' residual [m, rad] (several arms),
  MuJoCo's joint speeds and accelerations against the limits, no joint-range constraint hit.

Reported without a verdict: the case's maximum payload at its limits (bisection on
`system.with_payload`, InfeasibleError above it) and the payload's share of it.

Every suite run also runs the profile's negative controls: each named case at `payload_factor` (1.1) x
its maximum payload, planned with the torque limits raised by `limit_scale` and replayed on the
true motors. The validator first confirms that the true limits cannot plan it; the control
must FAIL, else the validator cannot tell and the run fails.

Cases of several arms are planned by `plan_spatial` too (the pair's internal wrench,
planning/spatial_pair.py) and replayed with the welds closing the chain.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import InfeasibleError, ProfileError, TorusBenchError, UnknownChoiceError
from torus_bench.model.spatial import SpatialSystem, build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path, path_kind
from torus_bench.paths.spatial_suite import SpatialCase, SpatialSuite, load_spatial_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.spatial import SpatialPlan, plan_spatial, spatial_bounds
from torus_bench.planning.spatial_reference import PlannedMotion, planned_motion
from torus_bench.progress import Progress
from torus_bench.provenance import versions
from torus_bench.sim.feedback import DEFAULT_KD_PER_S, DEFAULT_KP_PER_S2, InertiaGains
from torus_bench.sim.mujoco_warnings import captured, warning_count
from torus_bench.sim.replay import Gains
from torus_bench.sim.spatial_replay import SpatialReplay, replay_spatial
from torus_bench.studies.spatial import max_spatial_payload
from torus_bench.studies.validation.cases import ERROR, FAIL, PASS, Judged
from torus_bench.studies.validation.checks import Check, check_value
from torus_bench.studies.validation.profile import (
    GAIN_SCALINGS,
    RAISED_LIMITS,
    ProfileSettings,
    above_one,
    profile_file,
    read_tolerances,
)
from torus_bench.tomlfile import read_table

TOLERANCE_KEYS: dict[str, float] = {
    "plan_ratio": 1.001, "inverse_dynamics_nm": 1e-6, "joint_error_rad": 1e-3,
    "position_error_m": 1e-3, "angle_error_rad": 1e-3, "torque_excess_ratio": 0.01,
    "loop_residual_m": 1e-4, "loop_residual_rad": 1e-4, "joint_limit_ratio": 1.01,
    "mujoco_warnings": 0.0,
}
INVERSE_SAMPLES = 200  # plan samples of the mj_inverse check
# [replay]'s PD gains: in acceleration units (x M(q_ref), the same loop on every arm), or in
# N m/rad per joint (a profile's own; the planar profile's kind); one family per profile
ACCELERATION_GAIN_KEYS: tuple[str, ...] = ("kp_per_s2", "kd_per_s")
TORQUE_GAIN_KEYS: tuple[str, ...] = ("kp_nm_per_rad", "kd_nms_per_rad", "gain_scaling")
# defaults of the acceleration gains (validation/profiles/spatial.toml says why)
KP_PER_S2 = DEFAULT_KP_PER_S2
KD_PER_S = DEFAULT_KD_PER_S


@dataclass(frozen=True)
class SpatialControl:
    """The negative controls: each case of `cases` at payload_factor x its maximum payload,
    planned with the torque limits x limit_scale, replayed on the true motors: each must FAIL."""

    cases: tuple[str, ...]
    payload_factor: float
    limit_scale: float


@dataclass(frozen=True)
class SpatialProfile(ProfileSettings):
    """How to plan and replay the spatial cases, and the tolerances (see
    validation/profiles/spatial.toml)."""

    payload_tol_kg: float = 0.01
    tolerance: Mapping[str, float] = field(default_factory=lambda: dict(TOLERANCE_KEYS))
    negative_control: SpatialControl | None = None
    # PD gains in acceleration units [1/s^2, 1/s] (x M(q_ref)); None: kp, kd [N m/rad, N m
    # s/rad] with gain_scaling, as the planar profiles
    kp_per_s2: float | None = KP_PER_S2
    kd_per_s: float | None = KD_PER_S

    def replay_gains(self, system: SpatialSystem) -> Gains | InertiaGains:
        """The replay's feedback on `system`: InertiaGains, or the N m/rad gains per motor."""
        if self.kp_per_s2 is not None and self.kd_per_s is not None:
            return InertiaGains(self.kp_per_s2, self.kd_per_s)
        return self.gains(system.torque_limits)

    def replay_dict(self) -> dict[str, object]:
        """[replay] as read: the gains in the units the profile gave them."""
        if self.kp_per_s2 is not None and self.kd_per_s is not None:
            return {"timestep_s": self.timestep_s, "kp_per_s2": self.kp_per_s2,
                    "kd_per_s": self.kd_per_s}
        return {"timestep_s": self.timestep_s, "kp_nm_per_rad": self.kp,
                "kd_nms_per_rad": self.kd, "gain_scaling": self.gain_scaling}

    def as_dict(self) -> dict[str, object]:
        nc = self.negative_control
        return {
            "name": self.name, "file": str(self.file) if self.file else None, "suite": self.suite,
            "plan": {"planner": self.planner, "gridpoints": self.gridpoints, "fine": self.fine},
            "replay": self.replay_dict(),
            "payload": {"tol_kg": self.payload_tol_kg}, "tolerance": dict(self.tolerance),
            "negative_control": None if nc is None else nc.__dict__.copy(),
        }


def load_spatial_profile(name_or_file: str | os.PathLike[str]) -> SpatialProfile:
    """Read a spatial validation profile.

    Args:
        name_or_file: a name in validation/profiles ('spatial') or a .toml file.

    Returns:
        The SpatialProfile.

    Raises:
        UnknownChoiceError (no such name), ProfileError (file:line [key]).
    """
    file = profile_file(name_or_file)
    top = read_table(file, ProfileError)
    top.only(("name", "suite", "kind", "plan", "replay", "payload", "tolerance",
              "negative_control"))
    if top.get("kind") != "spatial":
        raise top.fail("a spatial profile has kind = 'spatial'", "kind")
    plan_t = top.table("plan", ("planner", "gridpoints", "fine"))
    replay_t = top.table("replay", ("timestep_s", *ACCELERATION_GAIN_KEYS, *TORQUE_GAIN_KEYS))
    gains = _read_gains(replay_t)
    payload_t = top.table("payload", ("tol_kg",))
    tol_t = top.table("tolerance", tuple(TOLERANCE_KEYS))
    nc_t = top.table("negative_control", ("cases", "payload_factor", "limit_scale"))
    tolerance = read_tolerances(tol_t, TOLERANCE_KEYS)
    control = None
    if nc_t.data:
        nc_t.require("cases", "payload_factor", "limit_scale")
        names = nc_t.get("cases")
        if not (isinstance(names, list) and names
                and all(isinstance(n, str) and n.strip() for n in names)):
            raise nc_t.fail(f"cases must be a non-empty list of case names, got {names!r}", "cases")
        control = SpatialControl(tuple(names),
                                 above_one(nc_t, "payload_factor",
                                           "the control carries more than the maximum"),
                                 above_one(nc_t, "limit_scale", RAISED_LIMITS))
    return SpatialProfile(
        name=top.string("name", file.stem), file=file, suite=top.string("suite", file.stem),
        planner=plan_t.string("planner", "ra"),
        gridpoints=plan_t.integer("gridpoints", 200, minimum=2),
        fine=plan_t.integer("fine", 10, minimum=1),
        timestep_s=replay_t.number("timestep_s", 0.00025, positive=True),
        **gains, payload_tol_kg=payload_t.number("tol_kg", 0.01, positive=True),
        tolerance=tolerance, negative_control=control,
    )


def _read_gains(table: Any) -> dict[str, Any]:
    """[replay]'s gains as SpatialProfile fields: kp_per_s2 / kd_per_s (defaults KP_PER_S2,
    KD_PER_S), or the N m/rad keys (kp_per_s2 = kd_per_s = None); ProfileError at the line of
    a key of the second family when both are given."""
    accel = [k for k in ACCELERATION_GAIN_KEYS if k in table]
    torque = [k for k in TORQUE_GAIN_KEYS if k in table]
    if accel and torque:
        raise table.fail(f"give the PD gains in acceleration units ({', '.join(accel)}: scaled "
                         f"by each arm's inertia) or in N m/rad ({', '.join(torque)}), not both",
                         torque[0])
    if torque:
        return {"kp": table.number("kp_nm_per_rad", 2000.0, minimum=0.0),
                "kd": table.number("kd_nms_per_rad", 120.0, minimum=0.0),
                "gain_scaling": table.choice("gain_scaling", GAIN_SCALINGS, "limit"),
                "kp_per_s2": None, "kd_per_s": None}
    return {"kp_per_s2": table.number("kp_per_s2", KP_PER_S2, minimum=0.0),
            "kd_per_s": table.number("kd_per_s", KD_PER_S, minimum=0.0)}


# --- planning -------------------------------------------------------------------------------

def scaled_bounds(system: SpatialSystem, limit_scale: float = 1.0) -> Bounds:
    """The system's own bounds (spatial_bounds), torque limits x limit_scale."""
    bounds = spatial_bounds(system)
    if limit_scale == 1.0:
        return bounds
    return replace(bounds, torque_limits=bounds.torque_limits * limit_scale)


def plan_motion(system: SpatialSystem, path: Any, profile: SpatialProfile,
                limit_scale: float = 1.0) -> tuple[SpatialPlan, PlannedMotion]:
    """Plan `path` on `system` with the profile's planner and grid, and the plan as the
    replay's reference.

    Raises:
        InfeasibleError (LimitCheckError included), LimitError: plan_spatial refuses the system
        or path.
    """
    bounds = scaled_bounds(system, limit_scale)
    plan = plan_spatial(system, path, bounds, planner=profile.planner,
                        gridpoints=profile.gridpoints, fine=profile.fine)
    return plan, planned_motion(system, path, plan)


def max_payload(system: SpatialSystem, path: Any, profile: SpatialProfile) -> float:
    """The largest payload [kg] `system` can carry along `path` at its true limits, to the
    profile's tol_kg (studies.spatial.max_spatial_payload with the profile's planner and grid).

    Raises:
        InfeasibleError: not even the empty hand (0 kg) can follow the path.
    """
    res = max_spatial_payload(system, path, scaled_bounds(system), planner=profile.planner,
                              gridpoints=profile.gridpoints, tol_kg=profile.payload_tol_kg)
    return res.max_payload


# --- checks ----------------------------------------------------------------------------------

def inverse_check(system: SpatialSystem, motion: PlannedMotion,
                  samples: int = INVERSE_SAMPLES) -> tuple[float, tuple[str, ...]]:
    """Largest |mj_inverse - planned feedforward| [N m] over `samples` times of the motion on
    a copy of the MuJoCo model without its welds (the tree's inverse dynamics), and MuJoCo's
    warning texts."""
    import mujoco

    ref = motion.at(np.linspace(0.0, motion.duration, samples))
    m, d = system.mujoco_copy()
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
    worst = 0.0
    with captured() as messages:
        for k in range(samples):
            d.qpos[:], d.qvel[:], d.qacc[:] = ref.q[k], ref.qd[k], ref.qdd[k]
            mujoco.mj_inverse(m, d)
            worst = max(worst, float(np.max(np.abs(d.qfrc_inverse - ref.tau[k]))))
    return worst, tuple(messages)


def replay_checks(rep: SpatialReplay, tol: Mapping[str, float], arms: int) -> list[Check]:
    """The replay's checks against the profile's tolerances."""
    texts = list(dict.fromkeys(rep.warning_messages))
    warn_detail = "; ".join([f"{k} x{v}" for k, v in rep.warnings.items()] + texts[:3])
    checks = [
        check_value("simulation completed", 1.0 if rep.completed else 0.0, 1.0, at_least=True,
               detail=rep.blowup or ""),
        check_value("MuJoCo warnings", float(rep.warning_count), tol["mujoco_warnings"],
               detail=warn_detail),
        check_value("joint tracking error", rep.joint_error_max, tol["joint_error_rad"], "rad"),
        check_value("object position error", rep.object_position_error_max, tol["position_error_m"],
               "m"),
        check_value("object angle error", rep.object_angle_error_max, tol["angle_error_rad"], "rad"),
        check_value("torque demanded beyond limits", rep.torque_excess_ratio,
               tol["torque_excess_ratio"], "of limit",
               detail=f"{rep.torque_excess_max:.4g} N m, clipped {rep.clipped_time:.4g} s"),
        check_value("MuJoCo joint speed vs limit", rep.joint_speed_ratio, tol["joint_limit_ratio"],
               "of limit"),
        check_value("MuJoCo joint acceleration vs limit", rep.joint_acceleration_ratio,
               tol["joint_limit_ratio"], "of limit"),
        check_value("joint ranges not reached", float(rep.limit_steps), 0.0, "steps"),
    ]
    if arms > 1:
        checks += [
            check_value("loop closure (weld position)", rep.loop_position_max, tol["loop_residual_m"],
                   "m"),
            check_value("loop closure (weld rotation)", rep.loop_angle_max, tol["loop_residual_rad"],
                   "rad"),
        ]
    return checks


# --- cases -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class SpatialRunSpec:
    """One run: a suite case at a payload [kg], planned with the torque limits x limit_scale."""

    case: str
    system: str
    payload_kg: float
    limit_scale: float = 1.0
    control: bool = False

    @property
    def label(self) -> str:
        """`case.system`, also the name of the case's files: a system file by its stem (its
        path would put folders into the recording's file name)."""
        system = Path(self.system).stem if self.system.endswith(".toml") else self.system
        return f"{self.case}.{system}" + ("_control" if self.control else "")


@dataclass
class SpatialCaseResult(Judged):
    """The outcome of one run: verdict, checks, metrics; the plan, the motion and the replay
    are kept (not serialised) for the recording."""

    spec: SpatialRunSpec
    plan: SpatialPlan | None = None
    motion: PlannedMotion | None = None
    replay: SpatialReplay | None = None
    path: Any = None

    def summary(self) -> dict[str, Any]:
        rep = self.metrics.get("replay_pd", {})
        return {
            "label": self.spec.label, "case": self.spec.case, "system": self.spec.system,
            "payload_kg": self.spec.payload_kg,
            "max_payload_kg": self.metrics.get("max_payload_kg"), "planner": self.planner,
            "duration_s": self.metrics.get("plan", {}).get("duration_s"),
            "joint_error_max_rad": rep.get("joint_error_max_rad"),
            "object_position_error_max_m": rep.get("object_position_error_max_m"),
            "torque_excess_ratio": rep.get("torque_excess_ratio"),
            "loop_position_max_m": rep.get("loop_position_max_m"), "verdict": self.verdict,
        }


def load_case_path(case: SpatialCase) -> Any:
    """The case's path: a joint path checked against the system (columns, ranges); an object
    path parsed only (its IK belongs to the pair's planning, which checks it)."""
    return load_spatial_path(case.path_file, build_spatial_system(case.system),
                             check=path_kind(case.path_file) == "joint")


def validate_spatial_case(spec: SpatialRunSpec, case: SpatialCase, profile: SpatialProfile, *,
                          measure_max: bool = True) -> SpatialCaseResult:
    """Plan, cross-check and replay one run; a failing run is a verdict (never raises for
    torus-bench's own errors: they are the verdict ERROR's detail)."""
    tol = profile.tolerance
    result = SpatialCaseResult(spec=spec, planner=profile.planner, verdict=ERROR)
    t_start = time.perf_counter()
    try:
        system = build_spatial_system(spec.system, spec.payload_kg)
        path = result.path = load_case_path(case)
        if measure_max and not spec.control:
            t0 = time.perf_counter()
            top = max_payload(system, path, profile)
            result.timings["max_payload_s"] = time.perf_counter() - t0
            result.metrics["max_payload_kg"] = top
            result.metrics["payload_share_of_max"] = spec.payload_kg / top if top > 0 else None
        if spec.limit_scale != 1.0:
            try:
                plan_motion(system, path, profile)
                known = False
            except InfeasibleError:
                known = True
            result.metrics["infeasible_at_true_limits"] = known
        t0 = time.perf_counter()
        try:
            plan, motion = plan_motion(system, path, profile, spec.limit_scale)
        except InfeasibleError as exc:
            result.timings["plan_s"] = time.perf_counter() - t0
            result.checks.append(Check("plan feasible", None, 0.0, False, detail=str(exc)))
            result.verdict, result.error = FAIL, str(exc)
            return result
        result.timings["plan_s"] = time.perf_counter() - t0
        result.plan, result.motion = plan, motion
        result.metrics["plan"] = {**plan.as_dict(), "duration_s": plan.duration,
                                  "torque_limits_nm": (system.torque_limits
                                                       * spec.limit_scale).tolist()}
        result.checks.append(check_value("plan within its bounds", plan.max_ratio, tol["plan_ratio"],
                                    detail=f"worst {plan.worst}"))
        if len(system.arms) == 1:
            t0 = time.perf_counter()
            inv, inv_warnings = inverse_check(system, motion)
            result.timings["inverse_s"] = time.perf_counter() - t0
            result.metrics["inverse_dynamics"] = {"max_nm": inv,
                                                  "warning_messages": list(inv_warnings)}
            result.checks.append(check_value("mj_inverse vs feedforward", inv,
                                        tol["inverse_dynamics_nm"], "N m"))
            result.checks.append(check_value("MuJoCo warnings (inverse dynamics)",
                                        float(warning_count({}, list(inv_warnings))),
                                        tol["mujoco_warnings"], detail="; ".join(inv_warnings)))
        t0 = time.perf_counter()
        rep = replay_spatial(system, motion, gains=profile.replay_gains(system),
                             timestep=profile.timestep_s)
        result.timings["replay_pd_s"] = time.perf_counter() - t0
        result.replay = rep
        result.metrics["replay_pd"] = rep.metrics()
        result.checks += replay_checks(rep, tol, len(system.arms))
        result.verdict = PASS if all(c.passed for c in result.checks) else FAIL
    except TorusBenchError as exc:
        result.verdict, result.error = ERROR, f"{type(exc).__name__}: {exc}"
    finally:
        result.timings["total_s"] = time.perf_counter() - t_start
    return result


# --- a suite run -----------------------------------------------------------------------------

@dataclass
class SpatialSuiteRun:
    suite: str
    profile: SpatialProfile
    results: list[SpatialCaseResult]
    controls: list[SpatialCaseResult]
    wall_time: float = 0.0
    out_dir: Path | None = None

    @property
    def control_ok(self) -> bool:
        """Every negative control failed, as it must (True when there is none)."""
        return all(c.verdict == FAIL for c in self.controls)

    @property
    def passed(self) -> bool:
        """Every case passed and the control failed."""
        return all(r.verdict == PASS for r in self.results) and self.control_ok

    def as_dict(self) -> dict[str, Any]:
        return {
            "suite": self.suite, "kind": "spatial", "profile": self.profile.as_dict(),
            "passed": self.passed, "n_cases": len(self.results),
            "n_passed": sum(r.passed for r in self.results),
            "cases": [r.as_dict() for r in self.results],
            "negative_controls": [{**c.as_dict(), "expected": FAIL, "ok": c.verdict == FAIL}
                                  for c in self.controls],
            "wall_time_s": self.wall_time, "versions": versions(),
        }


def control_case(suite: SpatialSuite, profile: SpatialProfile, name: str) -> SpatialCase:
    """The case a negative control names: the suite's, else the one of the profile's own suite
    (so a user's suite keeps the default profile's controls, as the planar validator does).

    Raises:
        UnknownChoiceError: neither suite has the case (naming the suite's cases).
    """
    try:
        return suite.case(name)
    except UnknownChoiceError:
        own = _profile_suite(profile)
        if own is None or name not in {c.name for c in own.cases}:
            raise
        return own.case(name)


def _profile_suite(profile: SpatialProfile) -> SpatialSuite | None:
    try:
        return load_spatial_suite(profile.suite)
    except TorusBenchError:  # a profile whose `suite` names no spatial suite file
        return None


def control_spec(suite: SpatialSuite, profile: SpatialProfile, name: str
                 ) -> tuple[SpatialRunSpec, float]:
    """The negative control of case `name`: its run and the maximum payload [kg] it is a
    multiple of.

    Raises:
        ProfileError: the profile has no [negative_control]; UnknownChoiceError: no such case.
    """
    nc = profile.negative_control
    if nc is None:
        raise ProfileError("the profile has no [negative_control]", file=str(profile.file))
    case = control_case(suite, profile, name)
    system = build_spatial_system(case.system)
    top = max_payload(system, load_case_path(case), profile)
    return SpatialRunSpec(case.name, case.system, nc.payload_factor * top, nc.limit_scale,
                          control=True), top


def run_spatial_suite(suite: SpatialSuite, profile: SpatialProfile, *,
                      progress: Progress | None = None, with_control: bool = True,
                      on_case: Callable[[SpatialCaseResult], None] | None = None,
                      ) -> SpatialSuiteRun:
    """Validate every case of a spatial suite in MuJoCo, and the negative control.

    Args:
        suite: the cases (load_spatial_suite); profile: load_spatial_profile.
        progress: called per case; with_control: also run the negative control.
        on_case: called with each result as soon as it is known (e.g. to write its files).

    Returns:
        The SpatialSuiteRun.

    Raises:
        UnknownChoiceError: the control names no case of the suite or of the profile's own
        suite; a failing case is a
        verdict, not an exception.
    """
    t0 = time.perf_counter()
    specs = [SpatialRunSpec(c.name, c.system, c.payload_kg) for c in suite.cases]
    names = profile.negative_control.cases if with_control and profile.negative_control else ()
    for name in names:
        control_case(suite, profile, name)  # a bad name before any work
    results: list[SpatialCaseResult] = []
    controls: list[SpatialCaseResult] = []
    total = len(specs) + len(names)
    for i, spec in enumerate(specs):
        if progress:
            progress(i, total, spec.label)
        res = validate_spatial_case(spec, suite.case(spec.case), profile)
        if on_case is not None:
            on_case(res)
        results.append(res)
    for j, name in enumerate(names):
        if progress:
            progress(len(specs) + j, total, f"negative control {name}")
        spec, top = control_spec(suite, profile, name)
        control = validate_spatial_case(spec, control_case(suite, profile, name), profile,
                                        measure_max=False)
        control.metrics["max_payload_kg"] = top
        if on_case is not None:
            on_case(control)
        controls.append(control)
    if progress:
        progress(total, total, "done")
    return SpatialSuiteRun(suite.name, profile, results, controls, time.perf_counter() - t0)

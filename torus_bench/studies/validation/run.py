"""A validation run: plan each case, cross-check it with MuJoCo's inverse dynamics, replay it
(welded, and in contact for cone cases with `contact`), judge it (checks.py) and run the
negative controls, which must FAIL (`SuiteRun.control_ok`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from torus_bench import resources
from torus_bench.errors import InfeasibleError, TorusBenchError, UnknownChoiceError
from torus_bench.model.system import build_system
from torus_bench.paths.suite import Suite, SuiteCase
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.limits import LimitSpec
from torus_bench.planning.pipeline import plan
from torus_bench.progress import Progress
from torus_bench.provenance import versions
from torus_bench.sim.inverse import inverse_check
from torus_bench.sim.mujoco_warnings import captured as captured_warnings
from torus_bench.sim.replay import check_simulable, replay
from torus_bench.studies.validation.cases import (
    ERROR,
    FAIL,
    PASS,
    Judged,
    RunSpec,
    control_spec,
    motor_control_spec,
    run_specs,
)
from torus_bench.studies.validation.checks import (
    Check,
    check_value,
    contact_checks,
    extrapolated_grips,
    finite_or_none,
    grip_model_check,
    joint_limit_checks,
    replay_checks,
    warnings_check,
)
from torus_bench.studies.validation.profile import ValidationProfile


@dataclass
class CaseResult(Judged):
    """The outcome of one case: verdict, checks, scalar metrics; the trajectory and the replays
    are kept (not serialised) for figures and recordings."""

    spec: RunSpec
    traj: Any = None
    replay_tracking: Any = None  # the replay with feedforward + PD tracking
    replay_open: Any = None
    replay_contact: Any = None  # the contact replay (sim/contact.py), cone cases with `contact`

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
        result.checks.append(check_value("plan within its bounds", traj.max_ratio, tol["plan_ratio"]))

        t0 = time.perf_counter()
        with captured_warnings() as inverse_warnings:
            inv = inverse_check(system, traj)
        result.timings["inverse_s"] = time.perf_counter() - t0
        result.metrics["inverse_dynamics"] = {**inv.metrics(),
                                              "warning_messages": list(inverse_warnings)}
        result.checks.append(check_value("mj_inverse vs plan (null space removed)", inv.projected_max,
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
        result.metrics["open_loop_drift_rad"] = finite_or_none(rep_open.joint_error_max)
        checks = replay_checks(rep, tol, rep_half)
        result.metrics["grip_force_error_step0_n"] = next(
            c.value for c in checks if c.name == "grip force sim vs plan")
        checks.append(warnings_check("MuJoCo warnings (inverse dynamics)", {}, inverse_warnings,
                                     tol))
        if traj.bounds.grip != "world" and traj.bounds.force_limit is not None:
            checks = [c for c in checks if c.name != "grip force vs force limit"] + [
                grip_model_check(traj, rep, tol, extrapolated_grips(rep, rep_half))]
        result.checks += checks
        result.checks += joint_limit_checks(system, traj, rep, tol)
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

"""The checks of a validated case, each a `Check` (value, limit, passed) that can fail: the
welded replay's (completion, warnings, energy, tracking, torque excess, grip forces
extrapolated to step 0, loop closure, force limit or grip model), MuJoCo's joint speeds and
accelerations against the limits, and the contact replay's with its half-friction control.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.sim.contact import contact_replay
from torus_bench.sim.mujoco_warnings import warning_count
from torus_bench.studies.validation.profile import ValidationProfile


@dataclass(frozen=True)
class Check:
    """One judged quantity of a case: its value against its limit (value None: not finite).

    Args:
        name: what is judged; value: the measured value; limit: the tolerance; passed: the
        verdict; unit, detail: for the table and report.md.

    Raises:
        Nothing.
    """

    name: str
    value: float | None
    limit: float
    passed: bool
    unit: str = ""
    detail: str = ""

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "value": self.value, "limit": self.limit, "passed": self.passed,
                "unit": self.unit, "detail": self.detail}


def finite_or_none(x: float | None) -> float | None:
    """x as a float, None when it is None, NaN or infinite (strict JSON has no inf)."""
    return None if x is None or not math.isfinite(x) else float(x)


def check_value(name: str, value: float | None, limit: float, unit: str = "", *, at_least: bool = False,
                detail: str = "") -> Check:
    """Judge one value against its limit.

    Args:
        name: the check's name; value: the measured value (None or not finite: fails);
        limit: the tolerance; unit, detail: shown with it; at_least: pass when value >= limit
        (else value <= limit).

    Returns:
        The Check.

    Raises:
        Nothing.
    """
    ok = value is not None and math.isfinite(value) and (value >= limit if at_least else value <= limit)
    return Check(name, finite_or_none(value), limit, bool(ok), unit, detail)


def grip_model_check(traj: Any, rep: Any, tol: Mapping[str, float], grips: Any) -> Check:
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
    return check_value(f"grip wrenches vs the {model.name} model", worst, tol["force_limit_ratio"],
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
    half_check = Check("half-friction control slips", finite_or_none(half.slip_reached), tol["slip_m"],
                       half.slipped(tol["slip_m"]), "m", half_detail)
    return [
        check_value("contact replay completed", 1.0 if run.completed else 0.0, 1.0, at_least=True,
                    detail=run.blowup or ""),
        warnings_check("MuJoCo warnings (contact)", run.warnings, run.warning_messages, tol),
        check_value("pad-bar slip (contact)", run.slip_max, tol["slip_m"], "m", detail=detail),
        check_value("bar position error (contact)", run.position_error_max, tol["position_error_m"], "m"),
        check_value("bar angle error (contact)", run.angle_error_max, tol["angle_error_rad"], "rad"),
        half_check,
    ], run


def warnings_check(name: str, counts: Mapping[str, int], messages: Any,
                   tol: Mapping[str, float]) -> Check:
    """MuJoCo's warnings of a run (its data's counters and the text MuJoCo reported, see
    sim/mujoco_warnings.py) against the profile's `mujoco_warnings` (a count, default 0)."""
    texts = list(dict.fromkeys(messages))  # each distinct text once, in order
    parts = [f"{k} x{v}" for k, v in counts.items()] + texts[:3]
    if len(texts) > 3:
        parts.append(f"... {len(texts) - 3} more")
    return check_value(name, float(warning_count(dict(counts), list(messages))),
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
    return check_value("grip force sim vs plan", value, limit, "N", detail=detail)


def _force_limit_check(rep: Any, rep_half: Any, tol: Mapping[str, float]) -> Check:
    """The largest simulated grip force component (extrapolated to step 0, as the grip error
    check) against the force limit."""
    g0 = extrapolated_grips(rep, rep_half)
    forces = np.abs(g0[:, _force_columns(g0)])
    worst = float(np.max(forces)) if forces.size and np.all(np.isfinite(forces)) else math.inf
    return check_value("grip force vs force limit", worst / rep.force_limit, tol["force_limit_ratio"],
                       "of limit", detail=f"{worst:.4g} N extrapolated to step 0 "
                       f"({rep.grip_force_max:.4g} N at {rep.timestep * 1e3:g} ms), limit "
                       f"{rep.force_limit:g} N")


def replay_checks(rep: Any, tol: Mapping[str, float], rep_half: Any) -> list[Check]:
    """The welded replay's checks.

    Args:
        rep: the PD replay at the profile's step; tol: the profile's tolerances; rep_half: the
            same replay at half the step (the grip forces' extrapolation to step 0).

    Returns:
        Completion (both steps), MuJoCo warnings, energy balance, joint/bar tracking, torque
        beyond the limits, grip force sim vs plan; loop closure (pair) and the force limit
        (when the replay has one).

    Raises:
        Nothing: a replay that blew up fails its checks.
    """
    counts = dict(rep.warnings)
    for k, v in rep_half.warnings.items():
        counts[k] = counts.get(k, 0) + v
    checks = [
        check_value("simulation completed", 1.0 if rep.completed else 0.0, 1.0, at_least=True,
                    detail=rep.blowup or ""),
        check_value("simulation at half the step completed", 1.0 if rep_half.completed else 0.0, 1.0,
                    at_least=True, detail=rep_half.blowup or ""),
        warnings_check("MuJoCo warnings", counts,
                       (*rep.warning_messages, *rep_half.warning_messages), tol),
        check_value("energy balance", rep.energy_error, tol["energy_error"]),
        check_value("joint tracking error", rep.joint_error_max, tol["joint_error_rad"], "rad"),
        check_value("bar position error", rep.position_error_max, tol["position_error_m"], "m"),
        check_value("bar angle error", rep.angle_error_max, tol["angle_error_rad"], "rad"),
        check_value("torque demanded beyond limits", rep.torque_excess_ratio, tol["torque_excess_ratio"],
                    "of limit", detail=f"{rep.torque_excess_max:.4g} N m, clipped {rep.clipped_time:.4g} s"),
        grip_force_check(rep, rep_half, tol),
    ]
    if rep.system == "pair":
        checks.append(check_value("loop closure", rep.loop_residual_max, tol["loop_residual_m"], "m"))
    if rep.force_limit is not None:
        checks.append(_force_limit_check(rep, rep_half, tol))
    return checks


def joint_limit_checks(system: Any, traj: Any, rep: Any, tol: Mapping[str, float]) -> list[Check]:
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
            checks.append(check_value(f"MuJoCo joint {what} vs limit", worst, tol["joint_limit_ratio"],
                                      "of limit", detail=f"worst joint {j}"))
    return checks


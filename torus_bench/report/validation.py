"""The run folder of `torus-bench validate`: results.json, report.md, figures and one .rrd per case.

    RUN/results.json              every case: verdict, checks with tolerances, metrics
    RUN/report.md                 the table, the negative control, tolerances, figures
    RUN/<label>.rrd               Rerun recording of the case (`torus-bench view RUN/<label>.rrd`)
    RUN/figures/<label>_phase.png     phase plane with the maximum velocity curve
    RUN/figures/<label>_torques.png   planned vs applied torques against the limits

Every file is written atomically (torus_bench.report.files).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from torus_bench.model.system import build_system
from torus_bench.report import verdicts
from torus_bench.report.figures import save_contact_replay, save_phase_plane, save_replay_torques
from torus_bench.report.recording import record_case
from torus_bench.studies.validate import CaseResult, SuiteRun

TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("case", "case"), ("system", "system"), ("payload [kg]", "payload_kg"),
    ("force lim [N]", "force_limit_n"), ("planner", "planner"), ("T [s]", "duration_s"),
    ("track [mrad]", "joint_error_max_rad"), ("bar [mm]", "position_error_max_m"),
    ("excess [N m]", "torque_excess_max_nm"), ("grip err [N]", "grip_force_error_max_n"),
    ("verdict", "verdict"),
)


def _fmt(key: str, value: Any) -> str:
    if value is None:
        return "-"
    if key == "joint_error_max_rad":
        return f"{1e3 * value:.3f}"
    if key == "position_error_max_m":
        return f"{1e3 * value:.3f}"
    if key in ("duration_s",):
        return f"{value:.4f}"
    if key in ("torque_excess_max_nm", "grip_force_error_max_n"):
        return f"{value:.2f}"
    if key in ("payload_kg", "force_limit_n"):
        return f"{value:g}"
    return str(value)


COLUMN_NOTE = (
    "track: max |q - q_ref| over joints and time (feedforward + PD, clipped at the motor "
    "limits); bar: max distance of the bar centre from the planned one; excess: torque the "
    "PD asked for beyond a limit; grip err: max |f_MuJoCo - f_plan| of any grip force, "
    "extrapolated to step 0 from the replays at the step and at half of it (the replay's grip "
    "error is first order in its step; the replay's own in the case's metrics).")

# with a contact replay (validate --contact) the table also shows what it varied: each case's
# grip model and the pads' slip, the run's and its half-friction control's
CONTACT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("grip", "grip"), ("slip [mm]", "slip_max_m"), ("half-mu slip [mm]", "half_slip_max_m"),
)


def _columns(results: list[CaseResult]) -> tuple[tuple[str, str], ...]:
    if not any("replay_contact" in r.metrics for r in results):
        return TABLE_COLUMNS
    return TABLE_COLUMNS[:-1] + CONTACT_COLUMNS + TABLE_COLUMNS[-1:]


def _row(r: CaseResult) -> dict[str, Any]:
    row = dict(r.summary())
    b = r.traj.bounds if r.traj is not None else None
    if b is None or b.force_limit is None:
        row["grip"] = None
    elif b.grip == "cone":
        row["grip"] = f"cone mu {b.friction:g} R {b.grip_reserve:g}"
    else:
        row["grip"] = b.grip
    row["slip_max_m"] = r.metrics.get("replay_contact", {}).get("slip_max_m")
    row["half_slip_max_m"] = r.metrics.get("replay_contact_half_friction", {}).get("slip_max_m")
    return row


def _cell(key: str, value: Any) -> str:
    if key in ("slip_max_m", "half_slip_max_m") and value is not None:
        return f"{1e3 * value:.3g}"
    return _fmt(key, value)


def table_rows(results: list[CaseResult]) -> list[list[str]]:
    cols = _columns(results)
    return [[_cell(key, _row(r).get(key)) for _, key in cols] for r in results]


def text_table(results: list[CaseResult]) -> str:
    """The table printed by the command (fixed-width columns)."""
    return verdicts.text_table([h for h, _ in _columns(results)], table_rows(results))


def contact_note(results: list[CaseResult], slip_limit_m: float) -> str:
    """What the contact columns mean and why a per-step force far above the plan's passes
    ('' without a contact replay)."""
    cases = [r for r in results if "replay_contact" in r.metrics]
    if not cases:
        return ""
    m = cases[0].metrics["replay_contact"]
    window = 1e3 * float(m.get("force_window_s") or 1e-3)
    per_step = max((r.metrics["replay_contact"].get("f_n_error_max_n") or 0.0) for r in cases)
    mean = max((r.metrics["replay_contact"].get("f_n_error_windowed_max_n") or 0.0) for r in cases)
    return (f"contact replay: the bar held by the pads' friction (no welds); slip: the largest "
            f"slip of a pad along its face (must stay below {1e3 * slip_limit_m:g} mm); half-mu "
            f"slip: the same plan with MuJoCo's friction at half the plan's mu, a control that "
            f"must slip (at least {1e3 * slip_limit_m:g} mm), else the slip check could not "
            f"tell. The stiff contacts chatter from step to step (per-step f_n off the plan by "
            f"up to {per_step:.4g} N, also above the {cases[0].traj.bounds.force_limit:g} N "
            f"squeeze limit), so the forces are compared as {window:g} ms means (off by at most "
            f"{mean:.4g} N) and the verdict rests on the slip and the bar's pose, not on a "
            f"per-step force.")


def markdown_table(results: list[CaseResult]) -> str:
    return verdicts.markdown_table([h for h, _ in _columns(results)], table_rows(results))


def write_case_files(result: CaseResult, out_dir: Path, *, record: bool = True,
                     figures: bool = True) -> None:
    """The case's .rrd and figures (when it was planned); paths go into result.files."""
    if result.traj is None:
        return
    label = result.spec.label
    system = build_system(result.spec.system, result.spec.payload_kg)
    if figures:
        fig_dir = out_dir / "figures"
        fig_dir.mkdir(parents=True, exist_ok=True)
        phase = fig_dir / f"{label}_phase.png"
        save_phase_plane(result.traj, phase, case=f"{label} ({result.verdict})")
        result.files["phase_plane_png"] = str(phase.relative_to(out_dir))
        if result.replay_tracking is not None:
            torques = fig_dir / f"{label}_torques.png"
            save_replay_torques(result.traj, result.replay_tracking, system.joint_names, torques,
                                title=f"{label}: {result.verdict}")
            result.files["torques_png"] = str(torques.relative_to(out_dir))
        if result.replay_contact is not None:
            contact = fig_dir / f"{label}_contact.png"
            save_contact_replay(result.replay_contact, contact, title=f"{label}: contact replay "
                                f"(MuJoCo mu {result.replay_contact.friction_sim:g}, grip reserve "
                                f"{result.replay_contact.grip_reserve:g}): {result.verdict}",
                                force_limit=result.traj.bounds.force_limit)
            result.files["contact_png"] = str(contact.relative_to(out_dir))
    if record:
        t0 = time.perf_counter()
        info = record_case(out_dir / f"{label}.rrd", system, result.traj, result.replay_tracking,
                           title=f"{label} ({result.verdict})", contact=result.replay_contact)
        result.timings["record_s"] = time.perf_counter() - t0
        result.files["rrd"] = f"{label}.rrd"
        result.metrics["recording"] = {"frames": info.frames, "entities": len(info.entities)}


results_json = verdicts.results_json


def report_markdown(run: SuiteRun) -> str:
    p = run.profile
    tol = p.tolerance
    verdict = "PASS" if run.passed else "FAIL"
    control_text = "failed as they must" if run.control_ok else "did not all fail (cannot tell!)"
    lines = [
        f"# torus-bench validate: suite `{run.suite}`, profile `{p.name}`: **{verdict}**",
        "",
        f"{sum(r.passed for r in run.results)} of {len(run.results)} cases pass; "
        f"negative controls {control_text}. "
        f"Wall time {run.wall_time:.1f} s. Planner `{p.planner}`, {p.gridpoints} grid points; replay "
        f"timestep {p.timestep_s * 1e3:g} ms, PD kp {p.kp:g} N m/rad, kd {p.kd:g} N m s/rad at the "
        f"shoulders (gain scaling: {p.gain_scaling}).",
        "",
        markdown_table(run.results),
        "",
        COLUMN_NOTE,
        "",
        *([note, ""] if (note := contact_note(run.results, tol["slip_m"])) else []),
        "## Negative control",
        "",
    ]
    c = run.control
    if c is None:
        lines.append("none in this profile")
    else:
        s = c.spec
        known = c.metrics.get("infeasible_at_true_limits")
        known_text = "infeasible, as expected" if known else "FEASIBLE: not a valid control"
        failed = ", ".join(c.failed_checks()) or "none"
        lines += [
            f"`{s.label}`: {s.system} on {s.case} with {s.payload_kg:g} kg, planned with the torque "
            f"limits x {s.limit_scale:g} and replayed with the true limits "
            f"(planning with the true limits: {known_text}).",
            f"Verdict **{c.verdict}** (expected FAIL); failed checks: {failed}.",
            "",
            markdown_table([c]),
        ]
    lines += ["", "## Motor negative control", ""]
    mc = run.motor_control
    if mc is None:
        lines.append("none in this profile")
    else:
        s = mc.spec
        failed = ", ".join(mc.failed_checks()) or mc.error or "none"
        lines += [
            f"`{s.label}`: {s.system} on {s.case} with {s.payload_kg:g} kg, planned with `peak` "
            f"motors and replayed on `linear` ones (no-load speed {s.replay_no_load_speed:g} rad/s, "
            f"velocity-biased MuJoCo actuators) where the derating binds.",
            f"Verdict **{mc.verdict}** (expected FAIL); failed checks: {failed}.",
            "",
            markdown_table([mc]),
        ]
    lines += verdicts.tolerance_section(tol)
    lines += ["", "## Cases", ""]
    for r in run.results + [x for x in (c, mc) if x is not None]:
        lines += verdicts.case_section(r)
        m = r.metrics
        if "replay_pd" in m:
            tracked, op, plan = m["replay_pd"], m["replay_open_loop"], m["plan"]
            inv = m["inverse_dynamics"]
            lines += [
                f"- open-loop drift (planned torques only): "
                f"{_num(op.get('joint_error_max_rad'), 1e3)} mrad max, "
                f"{_num(op.get('final_joint_error_rad'), 1e3)} mrad at the end",
                f"- PD: largest term {_num(tracked.get('pd_ratio_max'), 100)}% of a limit; clipped "
                f"{_num(tracked.get('clipped_time_s'), 1e3)} ms of {plan['duration_s'] * 1e3:.1f} ms",
                f"- active bounds >= 1 + p - d = {plan['min_active_theory']}: "
                f"{_num(plan.get('saturated_fraction'), 100)}% of the plan's time, "
                f"{_num(tracked.get('saturated_fraction'), 100)}% of the replay's steps",
                f"- mj_inverse vs plan: {_num(inv['projected_max_nm'], 1, '.2e')} N m (null space "
                f"removed), {_num(inv['full_max_nm'], 1, '.2e')} N m with the planned lam",
                "- MuJoCo warnings: " + _warnings_text(m),
                "",
            ]
        if "phase_plane_png" in r.files:
            lines.append(f"![phase plane]({r.files['phase_plane_png']})")
        if "torques_png" in r.files:
            lines.append(f"![torques]({r.files['torques_png']})")
        if "rrd" in r.files:
            lines += ["", verdicts.recording_text(run.out_dir, r.files["rrd"])]
        lines.append("")
    return "\n".join(lines)


WARNING_RUNS: tuple[tuple[str, str], ...] = (
    ("replay_pd", "welded"), ("replay_pd_half_step", "welded, half step"),
    ("replay_open_loop", "open loop"), ("inverse_dynamics", "inverse dynamics"),
    ("replay_contact", "contact"), ("replay_contact_half_friction", "half-friction control"),
)


def _warnings_text(metrics: dict[str, Any]) -> str:
    """Each replay's MuJoCo warning count and their distinct texts (from results.json's
    metrics): what MuJoCo said, here instead of MUJOCO_LOG.TXT."""
    parts = []
    for key, name in WARNING_RUNS:
        run = metrics.get(key)
        if not run:
            continue
        texts = run.get("warning_messages", [])
        count = run.get("warning_count", len(texts))
        parts.append(f"{name} {count}" + (f" ({'; '.join(texts[:3])})" if texts else ""))
    return ", ".join(parts)


def _num(value: Any, scale: float, spec: str = ".3g") -> str:
    if value is None:
        return "-"
    return format(value * scale, spec)


def write_run(run: SuiteRun, out_dir: Path) -> None:
    """results.json and report.md of the run, atomically."""
    verdicts.write_run_folder(run, out_dir, report_markdown)

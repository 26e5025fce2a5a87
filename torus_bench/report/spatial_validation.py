"""The run folder of `torus-bench validate --suite spatial`: results.json, report.md and one
3-D Rerun recording per planned case (report/spatial_recording.py), as for the planar suites:

    RUN/results.json     every case: verdict, checks with tolerances, metrics; the control
    RUN/report.md        the table, the negative control, the tolerances, each case's checks
    RUN/<label>.rrd      the case's recording (`torus-bench view RUN/<label>.rrd`)

Every file is written atomically (torus_bench.report.files).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from torus_bench.model.spatial import build_spatial_system
from torus_bench.report import verdicts
from torus_bench.report.spatial_recording import record_spatial_case
from torus_bench.studies.validate_spatial import SpatialCaseResult, SpatialProfile, SpatialSuiteRun

TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("case", "case"), ("system", "system"), ("payload [kg]", "payload_kg"),
    ("max [kg]", "max_payload_kg"), ("planner", "planner"), ("T [s]", "duration_s"),
    ("track [mrad]", "joint_error_max_rad"), ("object [mm]", "object_position_error_max_m"),
    ("excess [%]", "torque_excess_ratio"), ("loop [mm]", "loop_position_max_m"),
    ("verdict", "verdict"),
)
COLUMN_NOTE = (
    "max: the case's maximum payload at its true limits (bisection); track: max |q - q_ref| "
    "over joints and time (feedforward + joint PD, clipped at the URDF efforts); object: max "
    "distance of the held box from its planned position; excess: torque demanded beyond a "
    "motor's limit, % of that limit; loop: the welds' largest position residual (several "
    "arms).")


def _cell(key: str, value: Any) -> str:
    if value is None:
        return "-"
    if key in ("joint_error_max_rad", "object_position_error_max_m", "loop_position_max_m"):
        return f"{1e3 * value:.4f}"
    if key == "torque_excess_ratio":
        return f"{100 * value:.3g}"
    if key == "duration_s":
        return f"{value:.4f}"
    if key in ("payload_kg", "max_payload_kg"):
        return f"{value:.4g}"
    return str(value)


def table_rows(results: list[SpatialCaseResult]) -> list[list[str]]:
    return [[_cell(key, r.summary().get(key)) for _, key in TABLE_COLUMNS] for r in results]


def text_table(results: list[SpatialCaseResult]) -> str:
    """The table printed by the command (fixed-width columns)."""
    return verdicts.text_table([h for h, _ in TABLE_COLUMNS], table_rows(results))


def markdown_table(results: list[SpatialCaseResult]) -> str:
    return verdicts.markdown_table([h for h, _ in TABLE_COLUMNS], table_rows(results))


def write_spatial_case_files(result: SpatialCaseResult, out_dir: Path, *,
                             record: bool = True) -> None:
    """The case's .rrd (when it was planned); its name goes into result.files."""
    if not record or result.plan is None or result.motion is None:
        return
    label = result.spec.label
    system = build_spatial_system(result.spec.system, result.spec.payload_kg)
    t0 = time.perf_counter()
    info = record_spatial_case(out_dir / f"{label}.rrd", system, result.motion, result.plan,
                               result.replay, title=f"{label} ({result.verdict})")
    result.timings["record_s"] = time.perf_counter() - t0
    result.files["rrd"] = f"{label}.rrd"
    result.metrics["recording"] = {"frames": info.frames, "entities": len(info.entities)}


results_json = verdicts.results_json


def gains_text(p: SpatialProfile) -> str:
    """The replay's PD gains in the units the profile gives them."""
    if p.kp_per_s2 is not None and p.kd_per_s is not None:
        return (f"PD kp {p.kp_per_s2:g} 1/s^2, kd {p.kd_per_s:g} 1/s times each joint's "
                f"apparent inertia 1/(M^-1)_ii")
    return (f"joint PD kp {p.kp:g} N m/rad, kd {p.kd:g} N m s/rad at the strongest motors "
            f"(gain scaling: {p.gain_scaling})")


def report_markdown(run: SpatialSuiteRun) -> str:
    p = run.profile
    verdict = "PASS" if run.passed else "FAIL"
    lines = [
        f"# torus-bench validate: suite `{run.suite}`, profile `{p.name}`: **{verdict}**", "",
        f"{sum(r.passed for r in run.results)} of {len(run.results)} cases pass; negative controls "
        f"{'failed as they must' if run.control_ok else 'PASSED (cannot tell!)'}. Wall time "
        f"{run.wall_time:.1f} s. Planner `{p.planner}`, {p.gridpoints} grid points; replay "
        f"timestep {p.timestep_s * 1e3:g} ms, {gains_text(p)}.", "",
        markdown_table(run.results), "", COLUMN_NOTE, "", "## Negative controls", "",
    ]
    if not run.controls:
        lines.append("none in this profile")
    for c in run.controls:
        s = c.spec
        known = c.metrics.get("infeasible_at_true_limits")
        top = c.metrics.get("max_payload_kg")
        lines += [
            f"`{s.label}`: {s.system} on {s.case} with {s.payload_kg:.4g} kg ("
            f"{s.payload_kg / top:.3g} x the maximum {top:.4g} kg), planned with the torque limits "
            f"x {s.limit_scale:g} and replayed on the true motors (the true limits: "
            f"{'infeasible, as expected' if known else 'FEASIBLE: not a valid control'}).",
            f"Verdict **{c.verdict}** (expected FAIL); failed checks: "
            f"{', '.join(c.failed_checks()) or c.error or 'none'}.", "", markdown_table([c]), "",
        ]
    lines += verdicts.tolerance_section(p.tolerance)
    lines += ["", "## Cases", ""]
    for r in run.results + run.controls:
        lines += verdicts.case_section(r)
        rep = r.metrics.get("replay_pd")
        if rep:
            lines += [f"- PD: largest term {100 * (rep.get('pd_ratio_max') or 0.0):.3g}% of a "
                      f"limit; clipped {1e3 * (rep.get('clipped_time_s') or 0.0):.3g} ms; MuJoCo "
                      f"warnings {rep.get('warning_count')}", ""]
        if "rrd" in r.files:
            lines += [verdicts.recording_text(run.out_dir, r.files["rrd"]), ""]
    return "\n".join(lines)


def write_spatial_run(run: SpatialSuiteRun, out_dir: Path) -> None:
    """results.json and report.md of the run, atomically."""
    verdicts.write_run_folder(run, out_dir, report_markdown)

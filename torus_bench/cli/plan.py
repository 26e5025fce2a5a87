"""`torus-bench plan PATH.toml --system S --payload KG`: the time-optimal motion along a path.

The contract other tools rely on (issue 4, item 8): with `--json` one JSON object with at
least feasible, duration, planner, system, payload, gridpoints, solve_time, max_torque_ratio,
max_force, stuck_at, saturated_fraction. Exit status 0 feasible, 2 infeasible (the JSON is
still printed: an infeasible problem is an answer), 1 bad input (one line on stderr).
`--out DIR` writes trajectory.npz, trajectory.csv, phase_plane.png, torques.png and
summary.json (each atomically).
"""

from __future__ import annotations

import argparse
import math
import time
from typing import TYPE_CHECKING

from torus_bench.cli.exits import EXIT_INFEASIBLE, EXIT_OK
from torus_bench.cli.options import (
    add_problem_options,
    bounds_from_args,
    gravity,
    grip_kwargs,
    limit_spec,
    payload_kg,
)
from torus_bench.cli.output import print_json
from torus_bench.cli.progress import compile_planners
from torus_bench.cli.spatial import check_planar_file, chosen_system, is_spatial, run_plan
from torus_bench.errors import InfeasibleError, LimitCheckError, LimitError
from torus_bench.model.system import DEFAULT_GRAVITY, build_system
from torus_bench.paths.files import load_path
from torus_bench.planning import LPSolver
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.pipeline import DEFAULT_GRIDPOINTS, plan
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.planning.warmup import groups_for
from torus_bench.report.trajectory import write_plan_outputs

if TYPE_CHECKING:
    from torus_bench.planning.trajectory import Trajectory

EXIT_FEASIBLE = EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan", help="time-optimal rest-to-rest motion of a system along a path",
        description="Plan the minimum-time rest-to-rest motion of a system carrying a payload "
                    "along a path file, within its motor limits (and grip force bounds for "
                    "the pair). Exit status: 0 feasible, 2 infeasible, 1 bad input.",
    )
    add_problem_options(p, gridpoints=None, planner="ra",
                        planner_help="ra: reachability analysis (default); ni: numerical "
                                     "integration; toppra, copp: the baselines",
                        gridpoints_help=f"grid points along the path (default: {DEFAULT_GRIDPOINTS} "
                                        "doubled until the duration converges to 0.25%%; the "
                                        "check then refines the grid where a bound is exceeded)")
    p.add_argument("--payload", required=True, type=payload_kg, metavar="KG",
                   help="mass of the workpiece bar [kg]")
    p.add_argument("--gravity", type=gravity, default=DEFAULT_GRAVITY, metavar="G",
                   help=f"gravity [m/s^2] (default {DEFAULT_GRAVITY})")
    p.add_argument("--torque-limits", metavar="a,b,c", default=None,
                   help="override the motor limits [N m], one per motor in model order "
                        "(3 for an arm, 6 for the pair)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write the trajectory (npz, csv), phase-plane and torque plots (png)")
    p.set_defaults(handler=_run)


def parse_torque_limits(text: str | None) -> list[float] | None:
    """'452,226,67.8' -> [452.0, 226.0, 67.8]; the count is checked by the system."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise LimitError(f"--torque-limits must be comma-separated numbers [N m], got {text!r}") from None
    return values


def feasible_summary(traj: Trajectory) -> dict[str, object]:
    """The JSON fields that describe a found trajectory."""
    per_motor = {a: float(r) for a, r in zip(
        traj.actuators, (abs(traj.tau) / traj.bounds.torque_limits).max(axis=0), strict=True)}
    return {
        "feasible": True,
        "duration": traj.duration,
        "solve_time": traj.solve_time,
        "max_torque_ratio": traj.max_torque_ratio,
        "max_force": traj.max_force,
        "max_force_ratio": traj.max_force_ratio,
        "max_ratio": traj.max_ratio,
        "within_limits": traj.max_ratio <= 1.0 + CHECK_TOL,
        "check_tolerance": CHECK_TOL,
        "torque_ratio_per_motor": per_motor,
        "max_joint_speed": traj.max_joint_speed,
        "max_joint_acceleration": traj.max_joint_acceleration,
        "joint_speed_per_joint": dict(zip(traj.limits.joints, traj.peak_joint_speed.tolist(), strict=True)),
        "joint_acceleration_per_joint": dict(zip(traj.limits.joints,
                                                 traj.peak_joint_acceleration.tolist(), strict=True)),
        "motor_refinement": traj.info.get("motor_refinement"),
        "grip_row_peaks": traj.grip_row_peaks(),
        "grip_utilisation": traj.grip_utilisation(),
        "stuck_at": None,
        "blocking_bounds": [],
        "saturated_fraction": traj.saturated_fraction,
        "min_active_theory": traj.min_active_theory,
        "fine": traj.fine,
        "samples": int(traj.t.size),
        "timings": dict(traj.timings),
        "refinement": traj.info.get("refinement"),
    }


def infeasible_summary(exc: InfeasibleError, solve_time: float) -> dict[str, object]:
    return {
        "feasible": False,
        "duration": None,
        "solve_time": solve_time,
        "max_torque_ratio": None,
        "max_force": None,
        "max_force_ratio": None,
        "max_ratio": None,
        "within_limits": None,
        "max_joint_speed": None,
        "max_joint_acceleration": None,
        "stuck_at": exc.s_star,
        "blocking_bounds": list(exc.bounds),
        "grip_row_peaks": None,
        "saturated_fraction": None,
        "message": str(exc),
        **_limit_check(exc),
    }


def _limit_check(exc: InfeasibleError) -> dict[str, object]:
    """A plan the fine-grid check could not bring within its bounds: where, which bound."""
    if not isinstance(exc, LimitCheckError):
        return {}
    return {"within_limits": False, "max_ratio": exc.ratio, "violated_bound": exc.bound,
            "violation_at_s": exc.s_star, "gridpoints_refined": exc.gridpoints}


def _run(args: argparse.Namespace) -> int:
    args.system = chosen_system(args)
    if is_spatial(args):  # a URDF system (robots/systems): cli/spatial.py
        return run_plan(args)
    check_planar_file(args.file, args.system)
    limits = parse_torque_limits(args.torque_limits)
    spec = limit_spec(args)
    path = load_path(args.file)
    system = build_system(args.system, args.payload, gravity=args.gravity, torque_limits=limits)
    motion = spec.resolve(system.name)  # bad limits are bad input, before any work
    bounds = bounds_from_args(system, args, motion)
    compile_planners(groups=groups_for([args.planner], pair=system.name == "pair"))
    solver = LPSolver()
    settings: dict[str, object] = {
        "path_file": args.file, "path_name": path.name, "system": system.name,
        "payload": system.payload, "gravity": system.gravity,
        "torque_limits": system.torque_limits.tolist(),
        "force_limit": args.force_limit, "planner": args.planner, "gridpoints": args.gridpoints,
        **motion.as_dict(), **grip_kwargs(args),
    }
    t0 = time.perf_counter()
    traj: Trajectory | None = None
    try:
        traj = plan(system, path, bounds, planner=args.planner, gridpoints=args.gridpoints,
                    options=PlanOptions(solver=solver))
    except InfeasibleError as exc:
        result = infeasible_summary(exc, time.perf_counter() - t0)
    else:
        result = feasible_summary(traj)
    summary: dict[str, object] = {
        "feasible": result["feasible"], "duration": result["duration"],
        "planner": args.planner, "system": system.name, "payload": system.payload,
        "gridpoints": traj.gridpoints if traj is not None else args.gridpoints, **result,
        "path": args.file, "path_name": path.name, "gravity": system.gravity,
        "torque_limits": system.torque_limits.tolist(), "force_limit": args.force_limit,
        "start_speed": motion.start_speed, "end_speed": motion.end_speed,
        "motor_model": motion.motor_model, "limits": motion.as_dict(),
        **grip_kwargs(args), "lp": solver.stats.as_dict(), "out": None,
    }
    if args.out:
        summary["out"] = write_plan_outputs(args.out, traj, summary, settings)
    if args.json:
        print_json(summary)
    else:
        print_summary(summary, traj)
    if traj is None or not summary["within_limits"]:  # feasible = planned AND checked
        return EXIT_INFEASIBLE
    return EXIT_FEASIBLE


def print_summary(summary: dict[str, object], traj: Trajectory | None) -> None:
    who = f"{summary['system']} ({'two arms' if summary['system'] == 'pair' else 'one arm'})"
    bound = grip_text(summary)
    n = summary["gridpoints"]
    grid = f"N = {n}" if n is not None else f"N = {DEFAULT_GRIDPOINTS} and finer (the default grid)"
    print(f"{summary['path_name']} ({summary['path']}): {who}, payload {summary['payload']:g} kg, "
          f"planner {summary['planner']}, {grid}{bound}")
    if traj is None:
        print(f"  {summary['message']}")
        return
    t = traj.timings
    print(f"  duration     {traj.duration:.5f} s")
    print(f"  solve time   {traj.solve_time:.3f} s (dynamics {t.get('dynamics', math.nan):.3f} s, "
          f"planner {t.get('planner', math.nan):.3f} s; fine-grid check "
          f"{t.get('check', math.nan):.3f} s)")
    lim = traj.limits
    if lim.start_speed or lim.end_speed:
        print(f"  boundary     s' = {lim.start_speed:g} 1/s at the start, {lim.end_speed:g} 1/s at the end")
    if lim.linear:
        ref = traj.info.get("motor_refinement") or {}
        print(f"  motors       linear torque-speed envelope, no-load speeds "
              f"{', '.join(f'{w:g}' for w in lim.no_load_speed)} rad/s ({ref.get('plans')} plans)")
    print(f"  {'joint':<14} {'max speed':>11} {'limit':>8} {'max accel':>10} {'limit':>8}")
    for j, name in enumerate(lim.joints):
        print(f"  {name:<14} {traj.peak_joint_speed[j]:>11.4g} {lim.velocity[j]:>8.4g} "
              f"{traj.peak_joint_acceleration[j]:>10.4g} {lim.acceleration[j]:>8.4g}")
    print(f"  {'motor':<14} {'limit [N m]':>11} {'max |tau|':>10} {'ratio':>8}")
    for k, name in enumerate(traj.actuators):
        peak = float(abs(traj.tau[:, k]).max())
        limit = float(traj.bounds.torque_limits[k])
        print(f"  {name:<14} {limit:>11.4g} {peak:>10.4g} {peak / limit:>8.5f}")
    for name, peak in traj.grip_row_peaks().items():
        print(f"  {name:<22} peak |row|/bound {peak:.5f}")
    tol = summary["check_tolerance"]
    if traj.max_force is not None:
        for line in grip_force_lines(traj, float(tol)):  # type: ignore[arg-type]
            print("  " + line)
    verdict = "within" if summary["within_limits"] else "OUTSIDE"
    print(f"  fine-grid check: max |row|/bound = {traj.max_ratio:.6f} ({verdict} 1 + "
          f"{tol:g}, the check's tolerance), {traj.t.size} samples")
    print(f"  saturated    {100.0 * traj.saturated_fraction:.1f}% of the time with >= "
          f"{traj.min_active_theory} active bound(s)")
    lp = summary["lp"]
    assert isinstance(lp, dict)
    print("  LPs          " + lp_text(lp))
    if summary["out"]:
        out = summary["out"]
        assert isinstance(out, dict)
        print(f"  wrote        {', '.join(out.values())}")


def grip_force_lines(traj: Trajectory, tol: float) -> list[str]:
    """The largest grip force and what it is measured against. A world grip bounds each force
    component by F, so the two compare; a bar or cone grip bounds other rows (the components
    along and across the bar, or each pad's squeeze f_n with friction and tipping in
    proportion), so the largest world component may exceed F while every row holds."""
    b = traj.bounds
    force = f"max grip force {traj.max_force:.2f} N (largest |fx|, |fz| of a hand, world axes)"
    ratio = traj.max_force_ratio
    if b.force_limit is None or ratio is None:
        return [force + ", unbounded"]
    if b.grip == "world":
        return [force + f": {ratio:.5f} of the limit {b.force_limit:g} N"]
    what = ("each pad's squeeze f_n <= F (friction, tipping in proportion)" if b.grip == "cone"
            else "the force along and across the bar, each <= F")
    over = f", within the check's 1 + {tol:g}" if ratio > 1 else ""
    return [force + f": not what the {b.grip} grip bounds",
            f"grip bound   {what}, F = {b.force_limit:g} N: rows peak at {ratio:.5f} of their "
            f"bounds{over}"]


def lp_text(lp: dict[str, object]) -> str:
    """The LP counts in words: who answered each LP, and that a doubtful ProxSuite answer was
    re-solved by HiGHS (so 'uncertified' and 'not solved' are not failures of the plan)."""
    d = dict(lp)
    parts = [f"{d.pop('proxsuite', 0)} by ProxSuite (certified)"]
    if "kernel" in d:
        parts.append(f"{d.pop('kernel')} segment LPs by the compiled kernels")
    highs = d.pop("highs", 0)
    doubtful = {k: d.pop(k) for k in ("uncertified", "not solved", "said infeasible") if k in d}
    if highs or doubtful:
        why = ", ".join(f"{k} {v}" for k, v in doubtful.items())
        parts.append(f"{highs} re-solved by HiGHS" + (f" (ProxSuite's answer {why})" if why else ""))
    phase1, infeasible = d.pop("phase1", 0), d.pop("infeasible", 0)
    if phase1 or infeasible:
        parts.append(f"{phase1} phase-1 checks of an infeasible verdict ({infeasible} confirmed)")
    parts += [f"{k} {v}" for k, v in d.items()]
    return "; ".join(parts)


def grip_text(d: dict[str, object]) -> str:
    """', cone grip (mu 0.5), F <= 200 N' for a summary's grip keys ('' when unbounded)."""
    force, grip = d.get("force_limit"), d.get("grip", "world")
    parts = []
    if grip != "world":
        reserve = d.get("grip_reserve")
        mu = (f" (mu {d['friction']:g}" + (f", reserve {reserve:g})" if reserve else ")")
              if d.get("friction") else "")
        parts.append(f"{grip} grip" + mu)
    if force is not None:
        parts.append(f"grip forces <= {force:g} N" if grip == "world" else f"F <= {force:g} N")
    if d.get("moment_limit") is not None:
        parts.append(f"|m| <= {d['moment_limit']:g} N m")
    return "".join(", " + p for p in parts)

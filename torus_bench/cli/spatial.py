"""`plan` and `payload` with a URDF system (`--system panda`, `--system panda-pair`, or a system
file's path): the same output conventions as the planar commands (a text summary, `--json`,
`--out DIR` written atomically; exit 0 feasible, 2 infeasible with s* and the blocking bounds,
1 bad input in one line), on planning.spatial.plan_spatial.

The options of the planar pair's grip models and motor models (--grip, --friction,
--pad-half-height, --grip-reserve, --motor-model, --no-load-speed) have no meaning here and
are refused in one line, as are planar path files. `optimize` with a URDF system moves the
interior control points of its object path (a pair) or joint path (one arm): `run_optimize`.
`map` is planar and says so (`refuse_spatial`).
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from torus_bench.cli.exits import EXIT_INFEASIBLE, EXIT_OK
from torus_bench.cli.options import _numbers as option_numbers  # the one parser of comma lists
from torus_bench.cli.output import kg_text, print_json, print_payload_infeasible
from torus_bench.cli.progress import compile_planners
from torus_bench.errors import InfeasibleError, LimitCheckError, LimitError, PathError, UnknownChoiceError
from torus_bench.model.spatial import SpatialSystem, build_spatial_system
from torus_bench.model.system import DEFAULT_GRAVITY, SYSTEMS
from torus_bench.paths.spatial_files import file_system, load_spatial_path, path_kind
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.grip import DEFAULT_GRIP
from torus_bench.planning.spatial import DEFAULT_GRIDPOINTS as SPATIAL_GRIDPOINTS
from torus_bench.planning.spatial import plan_spatial
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.planning.warmup import groups_for
from torus_bench.progress import Progress
from torus_bench.report.optimize import write_spatial_outputs
from torus_bench.report.spatial import write_spatial_plan_outputs
from torus_bench.studies.optimize_spatial import optimize_spatial_path, replan_spatial
from torus_bench.studies.spatial import (
    bound_peaks,
    max_spatial_payload,
    plan_samples,
    spatial_names,
    spatial_plan_bounds,
    system_kind,
)

# Options of the planar systems only: (attribute, option, its default)
PLANAR_ONLY = (("grip", "--grip", DEFAULT_GRIP), ("friction", "--friction", None),
               ("pad_half_height", "--pad-half-height", None),
               ("grip_reserve", "--grip-reserve", None), ("motor_model", "--motor-model", None),
               ("no_load_speed", "--no-load-speed", None))


def chosen_system(args: argparse.Namespace) -> str:
    """--system, else the `system` key of a spatial path file (paths/spatial_files.py
    file_system), else the subcommand's planar default (optimize: pair); PathError naming the
    choices when there is none."""
    if args.system is not None:
        return str(args.system)
    named = file_system(args.file) if path_kind(args.file) != "planar" else None
    if named is not None:
        return named
    if args.planar_system is not None:
        return str(args.planar_system)
    raise PathError(f"give --system: {args.file} names no system; one of "
                    f"{', '.join(SYSTEMS + tuple(spatial_names()))} or a system file's path")


def is_spatial(args: argparse.Namespace) -> bool:
    """True for a URDF system; False for left, right, pair; UnknownChoiceError naming all."""
    return system_kind(args.system) == "spatial"


def refuse_spatial(command: str, system: str) -> None:
    """One line for a planar-only study given a URDF system (LimitError), nothing for a planar
    one; an unknown name is UnknownChoiceError naming the planar systems."""
    if system in SYSTEMS:
        return
    if system.endswith(".toml") or system in spatial_names():
        raise LimitError(f"{command} runs on the planar systems ({', '.join(SYSTEMS)}); "
                         f"{system} is a URDF system: plan, payload, compare, optimize and "
                         f"sweep take {', '.join(spatial_names())}")
    raise UnknownChoiceError("system", system, SYSTEMS)


def _refuse_planar_options(args: argparse.Namespace) -> None:
    for attr, option, default in PLANAR_ONLY:
        if getattr(args, attr, default) != default:
            raise LimitError(f"{option} applies to the planar systems ({', '.join(SYSTEMS)}), "
                             f"not to the URDF system {args.system}")


def _torque_limits(text: str | None) -> list[float] | None:
    values = option_numbers("--torque-limits", text)
    if values is None:
        return None
    return list(values) if isinstance(values, tuple) else [values]


def _groups(system: SpatialSystem, planner: str) -> tuple[str, ...]:
    """The kernel groups a run of `planner` on `system` compiles on a cold cache."""
    return groups_for([planner], pair=len(system.arms) == 2, spatial=True)


def _problem(args: argparse.Namespace, payload: float | None) -> tuple[SpatialSystem, Any, Bounds]:
    """(system, path, bounds) from the options; every bad input before any work."""
    _refuse_planar_options(args)
    system = build_spatial_system(args.system, payload,
                                  gravity=getattr(args, "gravity", DEFAULT_GRAVITY))
    if path_kind(args.file) == "planar":
        raise PathError(f"{args.file} is a planar path file (the paper's bar in x, z, alpha): "
                        f"{system.name} follows joint paths (kind = \"joint\") or object paths "
                        "(kind = \"se3\"), docs/spatial.md")
    bounds = spatial_plan_bounds(
        system, torque_limits=_torque_limits(getattr(args, "torque_limits", None)),
        force_limit=args.force_limit, moment_limit=args.moment_limit,
        joint_velocity=option_numbers("--joint-velocity-limit", args.joint_velocity_limit),
        joint_acceleration=option_numbers("--joint-acceleration-limit", args.joint_acceleration_limit),
        start_speed=args.start_speed or 0.0, end_speed=args.end_speed or 0.0)
    path = load_spatial_path(args.file, system)  # checked: limits, IK (file, arm, s)
    return system, path, bounds


# --- plan ------------------------------------------------------------------------------------

def _by_joint(peaks: dict[str, float], joints: tuple[str, ...]) -> tuple[dict[str, dict[str, float]],
                                                                         dict[str, float]]:
    """The bound peaks split into per joint {joint: {speed, acceleration, torque}} and the rest."""
    table: dict[str, dict[str, float]] = {j: {} for j in joints}
    rest = {}
    for name, ratio in peaks.items():
        joint, _, kind = name.rpartition(" ")
        if joint in table:
            table[joint][kind] = ratio
        else:
            rest[name] = ratio
    return table, rest


def _feasible_result(system: SpatialSystem, path: Any, bounds: Bounds, plan: Any,
                     solve_time: float) -> dict[str, object]:
    peaks = bound_peaks(system, path, bounds, plan)
    torque = ({j: r for j, r in ((n.rpartition(" ")[0], r) for n, r in peaks.items()
                                 if n.endswith(" torque"))} if peaks is not None else None)
    return {
        "feasible": True, "duration": plan.duration, "solve_time": solve_time,
        "max_ratio": plan.max_ratio, "worst_bound": plan.worst,
        "within_limits": plan.max_ratio <= 1.0 + CHECK_TOL, "check_tolerance": CHECK_TOL,
        "fine": plan.fine, "checked_gridpoints": int(plan.s.size),
        "max_torque_ratio": max(torque.values()) if torque else None,
        "torque_ratio_per_motor": torque, "bound_ratios": peaks,
        "max_force": None, "saturated_fraction": None, "stuck_at": None, "blocking_bounds": [],
        "plan": plan.as_dict(),
    }


def _infeasible_result(exc: InfeasibleError, solve_time: float) -> dict[str, object]:
    out: dict[str, object] = {
        "feasible": False, "duration": None, "solve_time": solve_time, "max_ratio": None,
        "within_limits": None, "max_torque_ratio": None, "max_force": None,
        "saturated_fraction": None, "stuck_at": exc.s_star, "blocking_bounds": list(exc.bounds),
        "message": str(exc),
    }
    if isinstance(exc, LimitCheckError):  # planned, but the fine-grid check failed
        out.update(within_limits=False, max_ratio=exc.ratio, violated_bound=exc.bound,
                   violation_at_s=exc.s_star, gridpoints_refined=exc.gridpoints)
    return out


def run_plan(args: argparse.Namespace) -> int:
    """`torus-bench plan PATH --system <URDF system>`: the exit status (0, 2)."""
    system, path, bounds = _problem(args, args.payload)
    gridpoints = args.gridpoints or SPATIAL_GRIDPOINTS
    compile_planners(groups=_groups(system, args.planner))
    settings: dict[str, object] = {
        "path_file": args.file, "path_name": path.name, "path_kind": path_kind(args.file),
        "system": system.name, "system_file": system.file, "payload": system.payload,
        "gravity": system.gravity, "planner": args.planner, "gridpoints": gridpoints,
        "bounds": bounds.as_dict(),
    }
    t0 = time.perf_counter()
    plan = None
    try:
        plan = plan_spatial(system, path, bounds, planner=args.planner, gridpoints=gridpoints)
    except InfeasibleError as exc:
        result = _infeasible_result(exc, time.perf_counter() - t0)
    else:
        result = _feasible_result(system, path, bounds, plan, time.perf_counter() - t0)
    summary: dict[str, object] = {
        "feasible": result["feasible"], "duration": result["duration"], "planner": args.planner,
        "system": system.name, "payload": system.payload, "gridpoints": gridpoints, **result,
        "path": args.file, "path_name": path.name, "path_kind": settings["path_kind"],
        "system_file": system.file, "gravity": system.gravity,
        "torque_limits": bounds.torque_limits.tolist(), "force_limit": bounds.force_limit,
        "moment_limit": bounds.moment_limit, "limits": bounds.motion_limits(system.name).as_dict(),
        "out": None,
    }
    if args.out:
        samples = None if plan is None else plan_samples(plan, path, system)
        summary["out"] = write_spatial_plan_outputs(args.out, samples, system.joint_names,
                                                    bounds.torque_limits, summary, settings)
    if args.json:
        print_json(summary)
    else:
        _print_plan(summary, system, bounds)
    return EXIT_OK if plan is not None and summary["within_limits"] else EXIT_INFEASIBLE


def _print_plan(d: dict[str, Any], system: SpatialSystem, bounds: Bounds) -> None:
    arms = len(system.arms)
    grip = "".join(f", {what} <= {v:g} {unit}" for what, v, unit in (
        ("grip forces", d["force_limit"], "N"), ("grip moments", d["moment_limit"], "N m"))
        if v is not None)
    print(f"{d['path_name']} ({d['path']}, kind {d['path_kind']}): {system.name} "
          f"({arms} URDF arm{'s' if arms > 1 else ''}, {system.nv} joints), payload "
          f"{d['payload']:g} kg, planner {d['planner']}, N = {d['gridpoints']}{grip}")
    if not d["feasible"]:
        print(f"  {d['message']}")
        return
    print(f"  duration     {d['duration']:.5f} s")
    print(f"  solve time   {d['solve_time']:.3f} s (plan and fine-grid check)")
    lim = bounds.motion_limits(system.name)
    if lim.start_speed or lim.end_speed:
        print(f"  boundary     s' = {lim.start_speed:g} 1/s at the start, {lim.end_speed:g} 1/s "
              "at the end")
    peaks = d["bound_ratios"]
    if peaks:
        table, rest = _by_joint(peaks, system.joint_names)
        w = max(22, *(len(n) for n in system.joint_names))
        print(f"  {'joint':<{w}} " + " ".join(f"{k:>7} {'limit':>8}" for k in ("speed", "accel",
                                                                              "torque"))
              + "   (peak |value| / limit on the fine grid; limits in rad/s, rad/s^2, N m)")
        for j, name in enumerate(system.joint_names):
            row = table[name]
            cells = [(row.get("speed"), lim.velocity[j]), (row.get("acceleration"), lim.acceleration[j]),
                     (row.get("torque"), bounds.torque_limits[j])]
            text = " ".join(f"{'-' if r is None else f'{r:.4f}':>7} {_limit(v):>8}"
                            for r, v in cells)
            print(f"  {name:<{w}} {text}")
        for name, ratio in rest.items():
            print(f"  {name:<{w}} peak |row|/bound {ratio:.5f}")
    verdict = "within" if d["within_limits"] else "OUTSIDE"
    print(f"  fine-grid check: max |row|/bound = {d['max_ratio']:.6f} at {d['worst_bound']} "
          f"({verdict} 1 + {d['check_tolerance']:g}), {d['fine']} samples per segment of "
          f"{d['checked_gridpoints']} grid points")
    if d["out"]:
        print(f"  wrote        {', '.join(d['out'].values())}")


def _limit(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.4g}"


# --- payload ---------------------------------------------------------------------------------

def run_payload(args: argparse.Namespace, progress: Progress | None) -> int:
    """`torus-bench payload PATH --system <URDF system>` with `progress` (the planar payload's
    display; None: quiet): the exit status (0, 2)."""
    system, path, bounds = _problem(args, None)
    compile_planners(args.quiet, _groups(system, args.planner))
    if progress:
        progress(0, None, f"payload search: {system.name} on {path.name}, planner {args.planner}, "
                 f"N = {args.gridpoints} (grid verdicts, then a checked plan at the answer; each "
                 "step's own time in brackets)")
    try:
        res = max_spatial_payload(system, path, bounds, planner=args.planner,
                                  gridpoints=args.gridpoints, tol_kg=args.tol, progress=progress)
    except InfeasibleError as exc:
        return print_payload_infeasible(exc, system=system.name, path_name=path.name,
                                        path_file=args.file, as_json=args.json)
    summary = {"feasible": True, "path": args.file, **res.as_dict()}
    if args.json:
        print_json(summary)
        return EXIT_OK
    print(f"{res.path_name} ({args.file}): {res.system}, planner {res.planner}, "
          f"N = {res.gridpoints}")
    above = ("not reached: the search's cap" if res.infeasible_above is None
             else f"infeasible at {kg_text(res.infeasible_above, res.tol_kg)} kg")
    print(f"  max payload      {kg_text(res.max_payload, res.tol_kg)} kg "
          f"({summary['max_payload_lb']:.1f} lb); {above}")
    if res.limiting_s is not None:
        print(f"  stuck above it   at s* = {res.limiting_s:.4f} "
              f"({', '.join(res.limiting_bounds) or '-'})")
    print(f"  duration at max  {res.duration_at_max:.4f} s (fine-grid max |row|/bound "
          f"{res.max_ratio_at_max:.5f}, {res.checked_gridpoints} grid points)")
    print(f"  search           {res.grid_verdicts} grid verdicts, {res.checked_plans} checked "
          f"plan(s) in {res.search_time:.2f} s")
    return EXIT_OK


def check_planar_file(file: str, system: str) -> None:
    """A spatial path file given to a planar system: one line saying which systems take it."""
    kind = path_kind(file)
    if kind != "planar":
        raise PathError(f"{file} is a spatial path file (kind = \"{kind}\"): the planar system "
                        f"{system} follows planar path files; give --system one of "
                        f"{', '.join(spatial_names())} (docs/spatial.md)")


# --- optimize -------------------------------------------------------------------------------

def run_optimize(args: argparse.Namespace, progress: Progress | None) -> int:
    """`torus-bench optimize PATH --system <URDF system> --payload KG`: the interior control
    points moved (studies.optimize_spatial), the best path re-read from its file text and
    re-planned; `--out DIR`: optimised.toml and summary.json. Exit 0, 2 (the initial path
    cannot carry the payload)."""
    system, path, bounds = _problem(args, args.payload)
    planner = args.planner or "ra"
    compile_planners(args.quiet, _groups(system, planner))
    try:
        res = optimize_spatial_path(system, path, bounds, planner=planner,
                                    gridpoints=args.gridpoints, method=args.method,
                                    budget=args.budget, progress=progress)
    except InfeasibleError as exc:
        out = {"feasible": False, "system": system.name, "payload": system.payload,
               "path": args.file, "stuck_at": exc.s_star, "blocking_bounds": list(exc.bounds),
               "message": str(exc)}
        if args.json:
            print_json(out)
        else:
            print(f"{path.name}: {system.name} at {system.payload:g} kg: {exc}")
        return EXIT_INFEASIBLE
    again = replan_spatial(res, system, bounds)
    summary: dict[str, object] = {
        "feasible": True, "path": args.file, **res.as_dict(),
        "replanned_duration": again.duration, "replanned_max_ratio": again.max_ratio,
        "within_limits": res.max_ratio <= 1.0 + CHECK_TOL, "bounds": bounds.as_dict(), "out": None}
    if args.out:
        named = None if args.system.endswith(".toml") else args.system
        summary["out"] = write_spatial_outputs(args.out, res, summary, system=named)
    if args.json:
        print_json(summary)
        return EXIT_OK
    unit = res.as_dict()["box_unit"]
    print(f"{args.file}: {res.system} at {res.payload:g} kg; {res.method}, planner {res.planner}, "
          f"N = {res.gridpoints} (checked plans, fine = {res.fine})")
    print(f"  initial duration    {res.initial_duration:.4f} s")
    print(f"  optimised duration  {res.duration:.4f} s ({res.reduction_percent:.1f}% faster), "
          f"fine-grid max ratio {res.max_ratio:.5f} ({res.worst_bound})")
    print(f"  search              {res.evaluations} plans ({res.unreachable} unreachable, "
          f"{res.infeasible} infeasible), interior points within +-{res.box:g} {unit}, "
          f"{res.elapsed:.1f} s: {res.message}")
    print(f"  re-planned          {again.duration:.6f} s from the written path")
    if summary["out"]:
        print(f"  wrote               {', '.join(summary['out'].values())}")  # type: ignore[attr-defined]
    return EXIT_OK

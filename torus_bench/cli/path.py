"""`torus-bench path FILE`: check one path file, print its extent and each arm's margins
(planar files for left, right and the pair; spatial files for their system)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from torus_bench.cli.output import print_json
from torus_bench.errors import PathCheckError, PathError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import check_path
from torus_bench.paths.spatial_files import file_system, load_spatial_path, path_kind
from torus_bench.paths.spatial_report import spatial_path_report
from torus_bench.report.files import output_folder
from torus_bench.report.paths import save_path_figure


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "path", help="check a path file: length, s range, reach margins, elbow branches",
        description="Check a TOML path file for both arms (each alone and the pair) and "
                    "report its length, s range, reachability margins and elbow branches.",
    )
    p.add_argument("file", help="path file (TOML, see docs/paths.md)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="OUT.png",
                   help="draw the arms at start, middle and end over the path (PNG)")
    p.add_argument("--system", metavar="NAME|FILE",
                   help="spatial path files (kind joint / se3): the system to check against "
                        "(default: the file's `system`)")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    if path_kind(args.file) != "planar":
        return _run_spatial(args)
    if args.system is not None:
        raise PathError("--system applies to spatial path files (kind joint / se3) only: a "
                        "planar file is checked for left, right and pair")
    path = load_path(args.file, check=False)
    try:
        report = check_path(path)
    except PathError as exc:  # name the file as load_path(check=True) would
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=args.file) from None
    chosen = {a.arm: ("file" if a.arm in path.elbow else "auto") for a in report.arms}
    if args.plot:
        if not Path(args.plot).parent.exists():  # `--plot runs/case1.png` in a fresh folder
            output_folder(Path(args.plot).parent)
        save_path_figure(path, args.plot, {a.arm: a.elbow for a in report.arms})
    if args.json:
        out = report.as_dict()
        out.update(file=args.file, degree=path.degree, n_control_points=len(path.control_points),
                   elbow_source=chosen, systems_ok=["left", "right", "pair"], plot=args.plot)
        print_json(out)
        return 0
    deg = (math.degrees(report.alpha_min), math.degrees(report.alpha_max))
    print(f"{report.name}: {report.description}" if report.description else report.name)
    print(f"  file        {args.file}")
    print(f"  s range     [{report.s_start:g}, {report.s_end:g}]  (degree {path.degree}, "
          f"{len(path.control_points)} control points)")
    print(f"  length      {report.length_m:.4f} m (bar centre)")
    print(f"  alpha       {report.alpha_min:.4f} to {report.alpha_max:.4f} rad "
          f"({deg[0]:.1f} to {deg[1]:.1f} deg)")
    print(f"  {'arm':<6} {'elbow':<12} {'min|sin phi|':>12} {'at s':>8} {'reach [m]':>10} "
          f"{'at s':>8}")
    for a in report.arms:
        elbow = f"{a.elbow:+d} ({chosen[a.arm]})"
        print(f"  {a.arm:<6} {elbow:<12} {a.min_sin_phi:>12.4f} {a.s_min_sin_phi:>8.4f} "
              f"{a.reach_margin_m:>10.4f} {a.s_reach_margin:>8.4f}")
    print("  reachable by: left alone, right alone, pair")
    if args.plot:
        print(f"  plot        {args.plot}")
    return 0


def _run_spatial(args: argparse.Namespace) -> int:
    if args.plot:
        raise PathError("--plot draws planar paths only")
    name = args.system or file_system(args.file)
    if name is None:
        raise PathError("the file names no system: give --system (e.g. panda, panda-pair)")
    system = build_spatial_system(name)
    path = load_spatial_path(args.file, system, check=False)
    try:
        report = spatial_path_report(path, system)
    except PathError as exc:  # name the file as load_spatial_path(check=True) would
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=args.file) from None
    if args.json:
        print_json({"file": args.file, **report.as_dict()})
        return 0
    print(f"{report.name}: {report.description}" if report.description else report.name)
    print(f"  file        {args.file}  (kind {report.kind}, system {report.system})")
    print(f"  s range     [{report.s_start:g}, {report.s_end:g}]  (degree {report.degree}, "
          f"{report.n_control_points} control points)")
    if report.length_m is not None:
        print(f"  length      {report.length_m:.4f} m (object frame origin)")
    print(f"  {'arm':<6} {'limit margin [rad]':>18} {'joint':<20} {'at s':>7}"
          + ("" if report.kind == "joint" else
             f" {'sigma_min':>9} {'at s':>7} {'pose err [m]':>12} {'[rad]':>9}"))
    for a in report.arms:
        line = f"  {a.arm:<6} {a.min_limit_margin_rad:>18.4f} {a.limit_joint:<20} " \
               f"{a.s_limit_margin:>7.3f}"
        if a.min_sigma is not None:
            line += (f" {a.min_sigma:>9.4f} {a.s_min_sigma:>7.3f} "
                     f"{a.max_position_error_m:>12.2e} {a.max_rotation_error_rad:>9.2e}")
        print(line)
    if report.loop_closure_m is not None and len(report.arms) > 1:
        print(f"  loop closure {report.loop_closure_m:.2e} m / {report.loop_closure_rad:.2e} rad")
    return 0

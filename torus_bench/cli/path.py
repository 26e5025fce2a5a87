"""`torus-bench path FILE`: check one path file, print its extent and each arm's margins."""

from __future__ import annotations

import argparse
import math

from torus_bench.cli.output import print_json
from torus_bench.errors import PathError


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
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from torus_bench.errors import PathCheckError
    from torus_bench.paths.files import load_path
    from torus_bench.paths.path import check_path

    path = load_path(args.file, check=False)
    try:
        report = check_path(path)
    except PathError as exc:  # name the file as load_path(check=True) would
        raise PathCheckError(exc.reason, s=exc.s, arm=exc.arm, file=args.file) from None
    chosen = {a.arm: ("file" if a.arm in path.elbow else "auto") for a in report.arms}
    if args.plot:
        from pathlib import Path

        from torus_bench.report.files import output_folder
        from torus_bench.report.paths import save_path_figure

        if not Path(args.plot).parent.exists():  # `--plot runs/case1.png` in a fresh folder
            output_folder(Path(args.plot).parent)
        save_path_figure(path, args.plot, {a.arm: a.elbow for a in report.arms})
    if args.json:
        out = report.to_dict()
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

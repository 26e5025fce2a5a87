"""`torus-bench map --system S`: the static holding capacity of every bar pose on an (x, z) grid.

With `--json`: {"x": [...], "z": [...], "capacity": [[...]] (null where unreachable),
"system", "alpha", ...}, capacity[i][j] at z[i], x[j]; for the pair also "single" (the stronger
arm) and "ratio". `--out DIR` writes capacity_map.png, .csv and .json. Ranges take the `=`
form so they may start with a minus sign: --x=-0.8:0.8:17. Exit 0, 1 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from torus_bench.cli.options import add_grip_options, bounds_from_args
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.cli.spatial import refuse_spatial, spatial_names
from torus_bench.model.system import SYSTEMS, build_system
from torus_bench.paths.lines import GridRange
from torus_bench.report.capacity_map import write_capacity_map
from torus_bench.report.files import json_safe
from torus_bench.studies.capacity_map import capacity_map

DEFAULT_X = "-0.8:0.8:17"
DEFAULT_Z = "0.0:1.2:13"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map", help="static holding capacity over an (x, z) grid of bar poses (heat map)",
        description="The largest payload each bar pose of a grid can hold at rest (one LP per "
                    "pose; unreachable poses are marked, not zero); for the pair also the ratio "
                    "to the stronger single arm. Ranges: --x=MIN:MAX:COUNT [m].",
    )
    p.add_argument("--system", required=True, type=_system, metavar="{" + ",".join(SYSTEMS) + "}",
                   help="a planar system (the map is of the paper's x, z plane)")
    p.add_argument("--force-limit", type=float, default=None, metavar="N",
                   help="pair only: the grip model's force bound [N] (default unbounded)")
    add_grip_options(p)
    p.add_argument("--alpha", type=float, default=0.0, metavar="RAD", help="bar angle [rad] (default 0)")
    p.add_argument("--x", default=DEFAULT_X, metavar="MIN:MAX:COUNT",
                   help=f"bar centre x grid [m] (default {DEFAULT_X})")
    p.add_argument("--z", default=DEFAULT_Z, metavar="MIN:MAX:COUNT",
                   help=f"bar centre z grid [m] (default {DEFAULT_Z})")
    p.add_argument("--json", action="store_true", help="print the map as one JSON object")
    p.add_argument("--out", default=None, metavar="DIR", help="write capacity_map.png, .csv, .json")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_run)


def _system(text: str) -> str:
    """--system: a planar system; a URDF system's name passes, for refuse_spatial's line."""
    if text in SYSTEMS or text.endswith(".toml") or text in spatial_names():
        return text
    raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from {', '.join(SYSTEMS)})")


def _run(args: argparse.Namespace) -> int:
    refuse_spatial("map", args.system)  # the map is of bar poses in the paper's x, z plane

    x = GridRange.parse(args.x, "--x")
    z = GridRange.parse(args.z, "--z")
    compile_planners(args.quiet, ("statics",))  # capacities at rest: no planner
    system = build_system(args.system)
    m = capacity_map(system, bounds_from_args(system, args), x=x, z=z, alpha=args.alpha,
                     progress=progress_bar("map", args.quiet))
    files = None
    if args.out:
        files = write_capacity_map(m, args.out)
    if args.json:
        out = m.as_dict()
        out["files"] = files
        json.dump(json_safe(out), sys.stdout, allow_nan=False)
        print()
        return 0
    bound = f", grip <= {args.force_limit:g} N" if args.force_limit else ""
    if args.grip != "world":
        bound += f" ({args.grip}" + (f", mu = {args.friction:g})" if args.friction else ")")
    print(f"static capacity map: {m.system}{bound}, alpha = {m.alpha:g} rad, "
          f"{m.x.size} x {m.z.size} poses, {int(m.reachable.sum())} reachable")
    if m.reachable.any():
        for what, (c, xb, zb) in (("strongest", m.best()), ("weakest", m.worst())):
            print(f"  {what:<10} {c:9.2f} kg at x = {xb:+.3f} m, z = {zb:+.3f} m")
        if m.ratio is not None and np.isfinite(m.ratio).any():
            r = m.ratio[np.isfinite(m.ratio)]
            print(f"  pair / stronger arm: {r.min():.2f} to {r.max():.2f} (median {np.median(r):.2f})")
    if m.x.size > 15:
        print("  (the grid is too wide to print: --json or --out DIR for the table)")
    else:
        print("  z \\ x   " + " ".join(f"{v:+7.2f}" for v in m.x))
    for i in range(m.z.size - 1 if m.x.size <= 15 else -1, -1, -1):
        vals = " ".join("      -" if math.isnan(c) else f"{c:7.1f}" for c in m.capacity[i])
        print(f"  {m.z[i]:+6.2f}  {vals}")
    if files:
        for k, v in files.items():
            print(f"  {k:<8} {v}")
    return 0

"""`torus-bench optimize PATH.toml --system pair --payload KG`: a faster path between the same
end poses (the paper's Sec. 4 and Fig. 8).

Moves the interior control points to minimise the time-optimal duration; reports the initial
and optimised duration, the reduction in %, and re-plans the optimised path from its file text
(`replanned_duration` must equal `duration`, also by `ra` when optimised with another planner).
`--out DIR` writes optimised.toml (a path file `plan` accepts), paths.png (initial and
optimised path with the arms) and summary.json. Progress on stderr unless --quiet. Exit status
0, 2 if the initial path cannot carry the payload, 1 bad input.

With a URDF system (`--system panda-pair`: its object path's interior positions, `--system
panda`: its joint path's interior rows) the objective is the checked plan's duration and
`--out DIR` writes optimised.toml and summary.json (cli/spatial.py, run_optimize).
"""

from __future__ import annotations

import argparse

from torus_bench.cli.exits import EXIT_INFEASIBLE
from torus_bench.cli.exits import EXIT_OK as EXIT_FEASIBLE
from torus_bench.cli.options import (
    BUDGET_COST,
    MAX_BUDGET,
    add_problem_options,
    bounds_from_args,
    integer,
    limit_spec,
    payload_kg,
)
from torus_bench.cli.output import print_json
from torus_bench.cli.plan import grip_text
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.cli.spatial import check_planar_file, chosen_system, is_spatial, run_optimize
from torus_bench.errors import InfeasibleError, LimitError, UnknownChoiceError
from torus_bench.model.system import build_system, check_payload
from torus_bench.paths.files import load_path
from torus_bench.planning import planner_names
from torus_bench.planning.warmup import groups_for
from torus_bench.report.optimize import write_outputs
from torus_bench.studies.optimize import (
    DEFAULT_BUDGET,
    DEFAULT_GRIDPOINTS,
    DEFAULT_METHOD,
    METHODS,
    optimize_path,
    replan,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "optimize", help="minimise the duration over the path's interior control points",
        description="Move the interior B-spline control points of a path (end poses fixed) to "
                    "minimise the time-optimal duration of a system carrying a payload. "
                    "Exit status: 0 done (never slower than the initial path), 2 the initial "
                    "path cannot carry the payload, 1 bad input.",
    )
    add_problem_options(p, gridpoints=DEFAULT_GRIDPOINTS, planner=None, system_default="pair",
                        planner_help="planner inside the loop (default ra)")
    p.add_argument("--payload", required=True, type=payload_kg, metavar="KG",
                   help="mass of the workpiece bar [kg]")
    p.add_argument("--method", default=DEFAULT_METHOD, metavar="{" + ",".join(METHODS) + "}",
                   help=f"scipy method (default {DEFAULT_METHOD}: best in our comparison)")
    p.add_argument("--budget", type=integer(lo=1, hi=MAX_BUDGET, cost=BUDGET_COST),
                   default=DEFAULT_BUDGET, metavar="CALLS",
                   help=f"planner calls allowed (default {DEFAULT_BUDGET}, at most {MAX_BUDGET})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write optimised.toml, paths.png and summary.json")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    if args.method not in METHODS:
        raise UnknownChoiceError("method", args.method, METHODS)
    if args.planner is not None and args.planner not in planner_names():
        raise UnknownChoiceError("planner", args.planner, planner_names())
    if args.budget < 1:
        raise LimitError(f"--budget must be >= 1 planner call, got {args.budget}")
    args.system = chosen_system(args)
    if is_spatial(args):  # a URDF system: its object or joint path (cli/spatial.py)
        return run_optimize(args, progress_bar("optimize", args.quiet))
    check_planar_file(args.file, args.system)
    payload = check_payload(args.payload)
    path = load_path(args.file)
    system = build_system(args.system, payload)
    bounds = bounds_from_args(system, args, limit_spec(args))  # bad input before any work
    limits = bounds.limits
    compile_planners(args.quiet, groups_for([args.planner or "ra", "ra"],  # re-planned by ra
                                                pair=system.name == "pair"))
    progress = progress_bar("optimize", args.quiet)
    try:
        res = optimize_path(system, path, bounds, planner=args.planner,
                            gridpoints=args.gridpoints, method=args.method, budget=args.budget,
                            progress=progress)
    except InfeasibleError as exc:
        out = {"feasible": False, "system": system.name, "payload": payload, "path": args.file,
               "message": str(exc)}
        if args.json:
            print_json(out)
        else:
            print(f"{path.name}: {system.name} at {payload:g} kg: {exc}")
        return EXIT_INFEASIBLE
    checks = [replan(res, system=system)]
    if res.planner != "ra":
        checks.append(replan(res, planner="ra", system=system))
    summary: dict[str, object] = {
        "feasible": True, "path": args.file, **res.as_dict(),
        "replanned_duration": checks[0].duration,
        "replans": [c.as_dict() for c in checks], "out": None,
        "limits": None if limits is None else limits.as_dict(),
    }
    if args.out:
        summary["out"] = write_outputs(args.out, res, summary)
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
    return EXIT_FEASIBLE


def print_summary(d: dict[str, object]) -> None:
    bound = grip_text(d)
    print(f"{d['path']}: {d['system']} at {d['payload']:g} kg{bound}; {d['method']}, planner "
          f"{d['planner']}, N = {d['gridpoints']}")
    print(f"  initial duration    {d['initial_duration']:.4f} s")
    print(f"  optimised duration  {d['duration']:.4f} s ({d['reduction_percent']:.1f}% faster)")
    print(f"  search              {d['evaluations']} planner calls ({d['rejected']} rejected), "
          f"{d['elapsed']:.1f} s: {d['message']}")
    for r in d["replans"]:  # type: ignore[attr-defined]
        print(f"  re-planned ({r['planner']:>6}) {r['duration']:.6f} s, fine-grid max ratio "
              f"{r['max_ratio']:.5f}")
    print("  control points (x [m], z [m], alpha [rad]):")
    for row in d["control_points"]:  # type: ignore[attr-defined]
        print("    " + "  ".join(f"{v:+.4f}" for v in row))
    if d["out"]:
        print(f"  wrote               {', '.join(d['out'].values())}")  # type: ignore[attr-defined]

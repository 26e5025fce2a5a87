"""`torus-bench compare`: every path x system x planner of a suite on the identical problem.

    torus-bench compare [--suite paper|FILE] [--planners ra,ni,toppra,copp] [--gridpoints N]
                        [--repeats R] [--tolerance REL] [--json] [--out DIR] [--quiet]
                        [--grip {world,bar,cone}] [--friction MU] [--moment-limit NM] ...
                        [--joint-velocity-limit V] [--start-speed SD] [--motor-model M] ...

Every planner plans the identical problem: each case with its suite's `[case.limits]` and, for
the force-limited pair, its grip keys; the grip and limit options replace those for every case.

Prints a table (or with `--json` one JSON object: torus_bench.studies.compare.Comparison.as_dict);
`--out DIR` writes compare.json, compare.csv, compare.md and compare.png (atomically). A
progress bar runs on stderr (`--quiet` turns it off).

Exit status: 0 the planners agree (same feasibility, durations within the tolerance: 0.5% at
N >= 500) and every plan is within its bounds on the fine grid (max |row|/bound <= 1 + 1e-3);
3 they disagree or a limit is violated or a planner failed (the table and JSON are still
printed); 1 bad input (one line on stderr). Infeasible problems are rows, not failures, as long
as every planner finds them infeasible.
"""

from __future__ import annotations

import argparse
import json
import sys

from torus_bench.cli.exits import EXIT_DISAGREE, EXIT_OK
from torus_bench.cli.options import (
    MAX_REPEATS,
    REPEATS_COST,
    add_grip_options,
    add_limit_options,
    grid_points,
    grip_overrides,
    integer,
    limit_overrides,
)
from torus_bench.cli.output import print_json
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.paths.suite import load_suite
from torus_bench.report.compare import to_json, to_text, write_outputs
from torus_bench.studies.compare import DEFAULT_PLANNERS, parse_planners, run_compare

EXIT_AGREE = EXIT_OK


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare", help="planners side by side on a suite (durations, solve times, limits)",
        description="Plan every path x system of a suite with each planner on the same grid and "
                    "compare durations, solve times and the fine-grid limit check. Exit status: "
                    "0 agree, 3 disagree or a limit is violated, 1 bad input.",
    )
    p.add_argument("--suite", default="paper", metavar="paper|FILE",
                   help="suite name (validation/suites) or suite TOML file (default: paper)")
    default = ",".join(DEFAULT_PLANNERS)
    p.add_argument("--planners", default=default, metavar="ra,ni,toppra,copp",
                   help=f"comma-separated planners (default: {default}; copp when copp-py is "
                        "installed)")
    p.add_argument("--gridpoints", type=grid_points, default=500, metavar="N",
                   help="grid points along each path (default 500)")
    p.add_argument("--repeats", type=integer(lo=1, hi=MAX_REPEATS, cost=REPEATS_COST), default=3, metavar="R",
                   help=f"timed solves per planner and problem; solve time = median (default 3, "
                        f"at most {MAX_REPEATS})")
    p.add_argument("--tolerance", type=float, default=None, metavar="REL",
                   help="allowed relative duration difference to the best planner "
                        "(default 0.005 at N >= 500, 0.005 * 500/N below)")
    add_grip_options(p, overrides=True)
    add_limit_options(p, overrides=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write compare.json, compare.csv, compare.md and compare.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:

    planners = parse_planners(args.planners)  # bad names fail before the suite is read
    suite = load_suite(args.suite)
    compile_planners(args.quiet)
    comp = run_compare(suite, planners, gridpoints=args.gridpoints, repeats=args.repeats,
                       tolerance=args.tolerance, progress=progress_bar("compare", args.quiet),
                       limits=limit_overrides(args), grip=grip_overrides(args))
    files = write_outputs(comp, args.out) if args.out else None
    if args.json:
        record = json.loads(to_json(comp))
        record["out"] = files
        print_json(record)
    else:
        sys.stdout.write(to_text(comp))
        if files:
            print(f"wrote {', '.join(files.values())}")
    if not comp.agree:
        print(f"torus-bench compare: {len(comp.disagreements)} disagreement(s) or limit "
              f"violation(s); exit {EXIT_DISAGREE}", file=sys.stderr)
    return EXIT_AGREE if comp.agree else EXIT_DISAGREE

"""`torus-bench compare`: every path x system x planner of a suite on the identical problem.

    torus-bench compare [--suite paper|FILE] [--planners ra,ni,toppra,copp] [--gridpoints N]
                        [--repeats R] [--tolerance REL] [--json] [--out DIR] [--quiet]
                        [--grip {world,bar,cone}] [--friction MU] [--moment-limit NM] ...
                        [--joint-velocity-limit V] [--start-speed SD] [--motor-model M] ...
    torus-bench compare --suite random-panda|random-pair|random-panda-pair [--paths N]
                        [--gridpoints N] [--workers W] [--planners ...] [--json] [--out DIR]

Every planner plans the identical problem: each case with its suite's `[case.limits]` and, for
the force-limited pair, its grip keys; the grip and limit options replace those for every case.

Prints a table (or with `--json` one JSON object: torus_bench.studies.compare.Comparison.as_dict);
`--out DIR` writes compare.json, compare.csv, compare.md and compare.png (atomically). A
progress bar runs on stderr (`--quiet` turns it off).

A generated suite (a suite file with a `generator` key: random-panda, random-pair,
random-panda-pair; torus_bench.paths.random_suite) runs its N seeded random paths instead
(torus_bench.studies.compare_suite: every planner, and for one arm toppra's own pipeline
`toppra-native`, in this process or with `--workers W` on an embedded Dask cluster); it prints
the per-planner table (with `--json` one JSON object holding it as "table") and writes
compare_suite.json, compare_suite.md, rows.parquet and compare_suite.png to `--out DIR`
(default runs/compare-<suite>-<date>-<time>). The planar suites' outputs are unchanged.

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
import time
from pathlib import Path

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
    workers_cost,
)
from torus_bench.cli.output import print_json
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.errors import LimitError
from torus_bench.paths.random_suite import MAX_PATHS, is_generated_suite, load_random_suite
from torus_bench.paths.suite import load_suite
from torus_bench.planning.warmup import groups_for
from torus_bench.report.compare import to_json, to_text, write_outputs
from torus_bench.report.compare_suite import to_json as suite_json
from torus_bench.report.compare_suite import to_text as suite_text
from torus_bench.report.compare_suite import write_suite_outputs
from torus_bench.report.files import output_folder
from torus_bench.studies.compare import DEFAULT_PLANNERS, parse_planners, run_compare
from torus_bench.studies.compare_suite import run_compare_suite, suite_planners
from torus_bench.studies.sweep import MAX_WORKERS, open_client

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
    p.add_argument("--planners", default=None, metavar="ra,ni,toppra,copp",
                   help=f"comma-separated planners (default: {default}; copp when copp-py is "
                        "installed; a generated suite: its own list, toppra-native included "
                        "for one arm)")
    p.add_argument("--gridpoints", type=grid_points, default=None, metavar="N",
                   help="grid points along each path (default 500; a generated suite: its own, "
                        "1000 for random-panda)")
    p.add_argument("--repeats", type=integer(lo=1, hi=MAX_REPEATS, cost=REPEATS_COST), default=None,
                   metavar="R",
                   help=f"timed solves per planner and problem; solve time = median (default 3, "
                        f"a generated suite 1; at most {MAX_REPEATS})")
    p.add_argument("--paths", type=integer(lo=1, hi=MAX_PATHS), default=None, metavar="N",
                   help="generated suites: the first N of its paths (default: all)")
    p.add_argument("--workers", type=integer(lo=1, hi=MAX_WORKERS, cost=workers_cost()),
                   default=None, metavar="W",
                   help="generated suites: run the paths on an embedded Dask cluster of W "
                        "worker processes (default: in this process)")
    p.add_argument("--tolerance", type=float, default=None, metavar="REL",
                   help="allowed relative duration difference to the best planner "
                        "(default 0.005 at N >= 500, 0.005 * 500/N below)")
    add_grip_options(p, overrides=True)
    add_limit_options(p, overrides=True)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write compare.json, compare.csv, compare.md and compare.png (a generated "
                        "suite: compare_suite.json, .md, rows.parquet, compare_suite.png; "
                        "default runs/compare-<suite>-<date>-<time>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    if is_generated_suite(args.suite):
        return _run_generated(args)
    for option in ("paths", "workers"):
        if getattr(args, option) is not None:
            raise LimitError(f"--{option} is for generated suites (random-panda, random-pair, "
                             f"...); suite {args.suite!r} lists its paths")
    # bad names fail before the suite is read
    planners = parse_planners(args.planners if args.planners is not None else
                              ",".join(DEFAULT_PLANNERS))
    suite = load_suite(args.suite)
    compile_planners(args.quiet, groups_for(planners, pair=True))  # a planar suite: arms and pair
    gridpoints = 500 if args.gridpoints is None else args.gridpoints
    repeats = 3 if args.repeats is None else args.repeats
    comp = run_compare(suite, planners, gridpoints=gridpoints, repeats=repeats,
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


def _run_generated(args: argparse.Namespace) -> int:
    """A generated suite (torus_bench.studies.compare_suite): table, JSON, files."""
    if limit_overrides(args) or grip_overrides(args):
        raise LimitError("the grip and limit options are for the planar suites; a generated "
                         "suite plans with its system's own limits")
    suite = load_random_suite(args.suite)
    planners = suite_planners(suite, args.planners)  # bad names before any work
    out = Path(args.out) if args.out else Path("runs") / (
        f"compare-{suite.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    output_folder(out)
    compile_planners(args.quiet)
    kwargs = dict(paths=args.paths, gridpoints=args.gridpoints,
                  repeats=1 if args.repeats is None else args.repeats, tolerance=args.tolerance,
                  progress=progress_bar("compare", args.quiet))
    if args.workers is None:
        comp = run_compare_suite(suite, planners, **kwargs)  # type: ignore[arg-type]
    else:
        with open_client(args.workers) as client:
            comp = run_compare_suite(suite, planners, client=client, **kwargs)  # type: ignore[arg-type]
    files = write_suite_outputs(comp, out)
    if args.json:
        print_json(json.loads(suite_json(comp, out=files)))
    else:
        sys.stdout.write(suite_text(comp))
        print(f"wrote {', '.join(files.values())}")
    if not comp.agree:
        print(f"torus-bench compare: {len(comp.disagreements)} disagreement(s) or limit "
              f"violation(s); exit {EXIT_DISAGREE}", file=sys.stderr)
    return EXIT_AGREE if comp.agree else EXIT_DISAGREE

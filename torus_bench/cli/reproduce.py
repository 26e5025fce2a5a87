"""`torus-bench reproduce`: the paper's table (cases 1-3) and case 1's path optimisation,
beside the paper's figures; every maximal motion replayed in MuJoCo.

Takes minutes (progress on stderr unless --quiet); `--quick` uses coarse grids, a short
optimisation and no MuJoCo (for tests). `--out DIR` writes report.md, results.json, the
figures and the optimised path file. Exit status 0, 1 bad input.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from torus_bench.cli.exits import EXIT_OK as EXIT_FEASIBLE
from torus_bench.cli.options import BUDGET_COST, MAX_BUDGET, grid_points, integer
from torus_bench.cli.output import print_json
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.errors import LimitError, UnknownChoiceError
from torus_bench.paths.suite import load_suite
from torus_bench.planning import planner_names
from torus_bench.report.reproduce import report_markdown, write_report
from torus_bench.studies.reproduce import Settings, reproduce


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce", help="the paper's maximum-payload table and path optimisation",
        description="Maximum payloads of the left arm, the right arm and the pair (with the "
                    "+-200 N grip bound and without) on the paper's cases 1-3, durations at "
                    "those payloads, pair/single ratios, case 1's path optimisation, beside "
                    "the paper's numbers. Takes several minutes; see --quick.",
    )
    p.add_argument("--quick", action="store_true",
                   help="coarse grid (N = 40), 0.05 kg, 12 optimiser calls, no MuJoCo")
    p.add_argument("--planner", default=None, metavar="{ra,ni,toppra,copp}",
                   help="planner of the payload searches (default ra)")
    p.add_argument("--gridpoints", type=grid_points, default=None, metavar="N",
                   help="grid points along the paths (default 300; 40 with --quick)")
    p.add_argument("--budget", type=integer(lo=0, hi=MAX_BUDGET, cost=BUDGET_COST), default=None,
                   metavar="CALLS",
                   help="planner calls per optimisation method (default 300; 12 with --quick)")
    p.add_argument("--cases", default=None, metavar="case1,case2,case3",
                   help="which cases (default all three)")
    p.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo replays")
    p.add_argument("--no-compare", action="store_true",
                   help="optimise with Nelder-Mead only (no method comparison)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write report.md, results.json, figures and the optimised path")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    settings = Settings.quick() if args.quick else Settings()
    changes: dict[str, object] = {}
    if args.planner is not None:
        if args.planner not in planner_names():
            raise UnknownChoiceError("planner", args.planner, planner_names())
        changes["planner"] = args.planner
    if args.gridpoints is not None:
        if args.gridpoints < 3:
            raise LimitError(f"--gridpoints must be >= 3, got {args.gridpoints}")
        changes["gridpoints"] = args.gridpoints
    if args.budget is not None:
        if args.budget < 0:
            raise LimitError(f"--budget must be >= 0, got {args.budget}")
        changes["optimise_budget"] = args.budget
    if args.cases is not None:
        valid = [c.name for c in load_suite("paper").cases]
        cases = tuple(c.strip() for c in args.cases.split(",") if c.strip())
        if not cases:
            raise UnknownChoiceError("case", args.cases, valid)
        for c in cases:
            if c not in valid:
                raise UnknownChoiceError("case", c, valid)
        changes["cases"] = cases
    if args.no_mujoco:
        changes["validate"] = False
    if args.no_compare:
        changes["compare_methods"] = False
    settings = replace(settings, **changes)  # type: ignore[arg-type]
    compile_planners(args.quiet)
    progress = progress_bar("reproduce", args.quiet)
    rep = reproduce(settings, progress=progress, phase_planes=bool(args.out))
    files = write_report(rep, args.out) if args.out else None
    if args.json:
        print_json({**rep.as_dict(), "files": files})
    else:
        print(report_markdown(rep, None))
        if files:
            print(f"wrote {', '.join(files.values())}")
    return EXIT_FEASIBLE

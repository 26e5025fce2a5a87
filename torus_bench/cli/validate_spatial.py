"""`torus-bench validate --suite spatial`: the spatial suites (URDF systems), reached from
cli/validate.py when the suite file says `kind = "spatial"`.

Plans every case, replays it in MuJoCo (feedforward + joint PD at the URDF efforts, welds
closing a pair's chain), runs the negative control, prints a table (or JSON) and writes the run
folder (results.json, report.md, one 3-D .rrd per planned case). Exit status 0 when every case
passes and the control fails, else 1.
"""

from __future__ import annotations

import argparse
import sys
import textwrap

from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.cli.validate_output import header, print_verdict, run_folder
from torus_bench.errors import LimitError
from torus_bench.paths.spatial_suite import load_spatial_suite
from torus_bench.planning.warmup import groups_for
from torus_bench.report.spatial_validation import (
    COLUMN_NOTE,
    results_json,
    text_table,
    write_spatial_case_files,
    write_spatial_run,
)
from torus_bench.studies.validate_spatial import (
    FAIL,
    SpatialCaseResult,
    load_spatial_profile,
    run_spatial_suite,
)

EXIT_PASS, EXIT_FAIL = 0, 1
PLANAR_OPTIONS = ("grip", "friction", "grip_reserve")


def run(args: argparse.Namespace) -> int:
    """The spatial validation of `args.suite` with the parsed `validate` options."""
    given = [f"--{k.replace('_', '-')}" for k in PLANAR_OPTIONS if getattr(args, k, None) is not None]
    if getattr(args, "contact", False):
        given.append("--contact")
    if given:
        raise LimitError(f"{', '.join(given)}: grip options are for the planar pair; a spatial "
                         "suite has none")
    suite = load_spatial_suite(args.suite)
    profile = load_spatial_profile(args.profile or "spatial")
    out = run_folder(args, suite.name)
    compile_planners(groups=groups_for([profile.planner], pair=False, spatial=True)  # the arms'
                     + groups_for([profile.planner], pair=True, spatial=True))

    def on_case(result: SpatialCaseResult) -> None:
        write_spatial_case_files(result, out, record=not args.no_record)

    result = run_spatial_suite(suite, profile, progress=progress_bar("validate", False),
                               with_control=not args.no_control, on_case=on_case)
    write_spatial_run(result, out)
    if args.json:
        sys.stdout.write(results_json(result))
        return EXIT_PASS if result.passed else EXIT_FAIL
    print(header(suite.name, len(result.results), profile))
    print(text_table(result.results))
    print(textwrap.fill(COLUMN_NOTE, width=110))
    for c in result.controls:
        state = "FAIL as expected" if c.verdict == FAIL else "PASSED: the validator cannot tell"
        top = c.metrics.get("max_payload_kg") or float("nan")
        print(f"negative control {c.spec.label} ({c.spec.payload_kg:.4g} kg = "
              f"{c.spec.payload_kg / top:.3g} x the maximum {top:.4g} kg, limits x "
              f"{c.spec.limit_scale:g} when planning): {state} "
              f"({', '.join(c.failed_checks()) or c.error or 'no failed checks'})")
    print_verdict(result, out)
    return EXIT_PASS if result.passed else EXIT_FAIL

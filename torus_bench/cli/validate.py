"""`torus-bench validate [--suite paper|FILE] [--out DIR] [--json]`: the main job.

Plans every case of a suite, checks it in MuJoCo (feedforward + PD at the motor limits,
open-loop drift, grip forces, mj_inverse), runs the negative control, prints a table (or JSON
with one entry per case) and writes a run folder: results.json, report.md, figures, one .rrd
per case. Exit status 0 when every case passes and the negative control fails, 1 otherwise
(and on bad input).
"""

from __future__ import annotations

import argparse
import sys
import textwrap

from torus_bench.cli import validate_spatial
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.cli.validate_output import header, print_verdict, run_folder
from torus_bench.paths.spatial_suite import is_spatial_suite
from torus_bench.paths.suite import load_suite
from torus_bench.planning.warmup import groups_for
from torus_bench.report.validation import (
    COLUMN_NOTE,
    contact_note,
    results_json,
    text_table,
    write_case_files,
    write_run,
)
from torus_bench.studies.validate import available_profiles, load_profile, run_suite, with_grip

EXIT_PASS, EXIT_FAIL = 0, 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate", help="plan every case of a suite and check it in MuJoCo (the main job)",
        description="Plan each case of a suite (left, right, pair, pair with the force limit), "
                    "replay it in MuJoCo with feedforward + PD clipped at the motor limits, "
                    "compare with the plan (tracking, torque excess, grip forces, mj_inverse), "
                    "run a negative control that must fail, and write a run folder with "
                    "results.json, report.md, figures and one Rerun recording per case. "
                    "Exit status 0 when everything passes, 1 otherwise.",
    )
    p.add_argument("--suite", default="paper", metavar="paper|spatial|FILE",
                   help="suite name (validation/suites) or TOML file (default: paper; spatial: "
                        "the URDF arms)")
    p.add_argument("--profile", default=None, metavar="NAME|FILE",
                   help="validation profile (validation/profiles); default: the suite's name, "
                        "else 'paper'")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="run folder (default: runs/validate-<suite>-<date>-<time>)")
    p.add_argument("--json", action="store_true",
                   help="print results as JSON (one entry per case) instead of the table")
    p.add_argument("--no-record", action="store_true", help="do not write .rrd recordings")
    p.add_argument("--no-figures", action="store_true", help="do not write PNG figures")
    p.add_argument("--no-control", action="store_true", help="skip the negative control")
    p.add_argument("--grip", default=None, metavar="{world,bar,cone}",
                   help="grip model of the force-limited pair cases (default: the profile's)")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="cone grip: friction coefficient (default: the profile's)")
    p.add_argument("--grip-reserve", type=float, default=None, metavar="R",
                   help="cone grip: fraction of the pads' friction and tipping capacity the "
                        "plans leave unused, 0 <= R < 1 (default: the profile's, else 0); the "
                        "contact replay needs one (0.1 holds the bar)")
    p.add_argument("--contact", action="store_true",
                   help="cone cases: also replay with the bar held by contact and friction "
                        "(robots/mjcf/pair_contact), with a half-friction control that must slip")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    if is_spatial_suite(args.suite):  # URDF systems: their own suite, profile and replay
        return validate_spatial.run(args)
    suite = load_suite(args.suite)
    name = args.profile
    if name is None:
        name = suite.name if suite.name in available_profiles() else "paper"
    profile = load_profile(name)
    cone = any(c.grip == "cone" and c.force_limit_n is not None for c in suite.cases)
    profile = with_grip(profile, args.grip, args.friction, args.contact, args.grip_reserve,
                        suite_has_cone=cone)
    out = run_folder(args, suite.name)
    compile_planners(groups=groups_for([profile.planner], pair=True))  # the arms' are a subset

    def on_case(result: object) -> None:
        write_case_files(result, out, record=not args.no_record,  # type: ignore[arg-type]
                         figures=not args.no_figures)

    run = run_suite(suite, profile, progress=progress_bar("validate", False),
                    with_control=not args.no_control, on_case=on_case)
    write_run(run, out)
    if args.json:
        sys.stdout.write(results_json(run))
    else:
        print(header(suite.name, len(run.results), profile) + _grip_header(profile))
        print(text_table(run.results))
        for note in (COLUMN_NOTE, contact_note(run.results, profile.tolerance["slip_m"])):
            if note:
                print(textwrap.fill(note, width=110))
        c = run.control
        if c is not None:
            state = "FAIL as expected" if run.control_ok else "PASSED: the validator cannot tell"
            print(f"negative control {c.spec.label} ({c.spec.payload_kg:g} kg, limits x "
                  f"{c.spec.limit_scale:g} when planning): {state} "
                  f"({', '.join(c.failed_checks()) or c.error or 'no failed checks'})")
        m = run.motor_control
        if m is not None:
            ok = m.verdict == "FAIL"
            state = "FAIL as expected" if ok else "PASSED: the validator cannot tell"
            print(f"motor negative control {m.spec.label} ({m.spec.payload_kg:g} kg, planned with "
                  f"peak motors, replayed on linear ones with no-load speed "
                  f"{m.spec.replay_no_load_speed:g} rad/s): {state} "
                  f"({', '.join(m.failed_checks()) or m.error or 'no failed checks'})")
        print_verdict(run, out)
    return EXIT_PASS if run.passed else EXIT_FAIL


def _grip_header(profile: object) -> str:
    """'; grip cone, mu 0.5, reserve 0.1; contact replay on' for what the run varied ('' for
    the profile's world grip without a contact replay)."""
    grip = getattr(profile, "grip", "world")
    parts = []
    if grip != "world" or getattr(profile, "grip_override", False):
        text = f"grip of the force-limited cases {grip}"
        if grip == "cone":
            mu, reserve = getattr(profile, "friction", None), getattr(profile, "grip_reserve", None)
            text += (f", mu {mu:g}" if mu is not None else "") + f", reserve {reserve or 0.0:g}"
        parts.append(text)
    if getattr(profile, "contact", False):
        parts.append("contact replay on (cone cases: the bar held by the pads' friction, and a "
                     "half-friction control)")
    return "".join("; " + p for p in parts)

"""What `torus-bench validate` prints and where it writes, the same for a planar suite
(cli/validate.py) and a spatial one (cli/validate_spatial.py): the run folder, the header line
and the verdict lines at the end."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from torus_bench.report.files import output_folder


def run_folder(args: argparse.Namespace, suite: str) -> Path:
    """--out, else runs/validate-<suite>-<date>-<time>: created and writable (OutputError)."""
    out = Path(args.out) if args.out else Path("runs") / (
        f"validate-{suite}-{time.strftime('%Y%m%d-%H%M%S')}")
    output_folder(out)
    return out


def header(suite: str, cases: int, profile: Any) -> str:
    """'suite NAME (N cases), profile P: planner ra, N = 200, replay dt 0.25 ms'."""
    return (f"suite {suite} ({cases} cases), profile {profile.name}: planner {profile.planner}, "
            f"N = {profile.gridpoints}, replay dt {profile.timestep_s * 1e3:g} ms")


def print_verdict(run: Any, out: Path) -> None:
    """The failed cases, PASS or FAIL with the count and the wall time, the run folder."""
    for r in run.results:
        if not r.passed:
            print(f"  {r.spec.label}: {r.verdict}: {', '.join(r.failed_checks()) or r.error}")
    print(f"{'PASS' if run.passed else 'FAIL'}: {sum(r.passed for r in run.results)}/"
          f"{len(run.results)} cases in {run.wall_time:.1f} s; run folder {out}")
    print(f"  report {out / 'report.md'}; recordings: torus-bench view {out}")

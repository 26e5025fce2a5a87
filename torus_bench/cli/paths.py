"""`torus-bench paths [--suite paper|FILE]`: list the paths of a suite and what runs on them."""

from __future__ import annotations

import argparse
import os

from torus_bench.cli.output import print_json
from torus_bench.paths.path import check_path
from torus_bench.paths.suite import load_suite


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "paths", help="list the paths of a suite",
        description="List the paths of a benchmark suite with their s range, length, "
                    "payloads and elbow branches.",
    )
    p.add_argument("--suite", default="paper",
                   help="suite name (validation/suites/NAME.toml) or a suite file "
                        "(default: paper)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    suite = load_suite(args.suite)
    rows = []
    for case in suite.cases:
        path = case.load_path()
        report = check_path(path)
        rows.append({
            "name": case.name,
            "path_file": _short(case.path_file),
            "description": path.description,
            "s_range": [path.s_start, path.s_end],
            "length_m": report.length_m,
            "alpha_range_rad": [report.alpha_min, report.alpha_max],
            "elbow": {a.arm: a.elbow for a in report.arms},
            "min_sin_phi": {a.arm: a.min_sin_phi for a in report.arms},
            "payloads_kg": dict(case.payloads_kg),
            "force_limit_n": case.force_limit_n,
            "force_limited_payload_kg": case.force_limited_payload_kg,
            "paper_max_payload_lb": dict(case.paper_max_payload_lb),
        })
    if args.json:
        print_json({"suite": suite.name, "description": suite.description,
                   "file": _short(suite.file), "cases": rows})
        return 0
    print(f"suite {suite.name}: {suite.description}  ({_short(suite.file)})")
    print(f"  {'name':<12} {'s range':<9} {'length':>8} {'alpha [rad]':>14} {'elbow L/R':>9} "
          f"{'min|sin phi|':>12}  payloads [kg]")
    for r in rows:
        s0, s1 = r["s_range"]
        a0, a1 = r["alpha_range_rad"]
        payloads = ", ".join(f"{k} {v:.4g}" for k, v in r["payloads_kg"].items())
        if r["force_limit_n"] is not None:
            payloads += (f"; pair {r['force_limited_payload_kg']:.4g} at "
                         f"|grip force| <= {r['force_limit_n']:g} N")
        elbow = f"{r['elbow']['left']:+d}/{r['elbow']['right']:+d}"
        sin_min = min(r["min_sin_phi"].values())
        print(f"  {r['name']:<12} [{s0:g}, {s1:g}]{'':<3} {r['length_m']:>6.3f} m "
              f"{a0:>6.2f}..{a1:<6.2f} {elbow:>9} {sin_min:>12.3f}  {payloads}")
    return 0


def _short(p: os.PathLike[str] | str) -> str:
    """Path relative to the working directory when it is inside it."""
    rel = os.path.relpath(p)
    return os.fspath(p) if rel.startswith("..") else rel

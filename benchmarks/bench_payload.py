"""Time the searches of issue 7: a maximum-payload search and case 1's path optimisation.

    .venv/bin/python benchmarks/bench_payload.py [--repeats 3] [--gridpoints 400] [--optimize] [--json]

Median wall time of `payload.max_payload` on the paper's case 1 per system (the pair with and
without the 200 N grip bound) and planner, each planner timed in the same run on the same
problem, and the ratio of a search to one toppra plan of the same problem (issue 11: <= 3),
with the search's planner verdicts (PayloadResult.planner_calls: the checked plan at the
maximum and the location of s* come on top);
with --optimize also one run of `optimize.optimize_path` (the pair at its maximum payload,
Nelder-Mead, the default budget and planner, N = 300; issue 11: <= 8 s).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from torus_bench.model.system import build_system
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import solve
from torus_bench.studies.optimize import optimize_path
from torus_bench.studies.payload import DEFAULT_GRIDPOINTS, SearchSettings, max_payload

CASES = [("left", None), ("pair", None), ("pair", 200.0)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--gridpoints", type=int, default=DEFAULT_GRIDPOINTS)
    ap.add_argument("--planners", default="ra,toppra")
    ap.add_argument("--no-reuse-dynamics", action="store_true",
                    help="path dynamics per payload (Pinocchio each time) instead of a PayloadFamily")
    ap.add_argument("--optimize", action="store_true", help="also time case 1's path optimisation")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    path = load_suite("paper").case("case1").load_path()
    planners = args.planners.split(",")
    rows = []
    for system, force in CASES:
        times: dict[str, list[float]] = {p: [] for p in planners}
        found: dict[str, float] = {}
        verdicts: dict[str, int] = {}
        for rep in range(args.repeats):
            order = planners[rep % len(planners):] + planners[:rep % len(planners)]
            for planner in order:  # interleaved: the load hits every planner alike
                t0 = time.perf_counter()
                settings = SearchSettings(planner=planner, gridpoints=args.gridpoints,
                                          reuse_dynamics=not args.no_reuse_dynamics)
                res = max_payload(system, path, Bounds.for_system(system, force), settings=settings)
                times[planner].append(time.perf_counter() - t0)
                found[planner] = res.max_payload
                verdicts[planner] = res.planner_calls
        # the yardstick: one toppra plan of the same problem at the maximum found
        sysm = build_system(system, found[planners[0]])
        plan_s = []
        for _ in range(max(3, args.repeats)):
            t0 = time.perf_counter()
            solve(sysm, path, Bounds.for_system(sysm, force), planner="toppra",
                  gridpoints=args.gridpoints)
            plan_s.append(time.perf_counter() - t0)
        one = float(np.median(plan_s))
        for planner in planners:
            med = float(np.median(times[planner]))
            rows.append({"system": system, "force_limit": force, "planner": planner,
                         "gridpoints": args.gridpoints, "max_payload": found[planner],
                         "verdicts": verdicts[planner],
                         "median_s": med, "runs": len(times[planner]), "toppra_plan_s": one,
                         "search_over_toppra_plan": med / one})
    opt = None
    if args.optimize:
        pair_max = max_payload("pair", path, gridpoints=300).max_payload  # at the loop's N
        t0 = time.perf_counter()
        result = optimize_path(build_system("pair", pair_max), path, gridpoints=300)
        opt = {"payload": pair_max, "seconds": time.perf_counter() - t0,
               "initial_duration": result.initial_duration, "duration": result.duration,
               "reduction_percent": result.reduction_percent}
    machine = {"cpus": os.cpu_count(), "python": platform.python_version(),
               "load": list(os.getloadavg())}
    if args.json:
        print(json.dumps({"rows": rows, "optimize": opt, "machine": machine}, indent=2))
        return 0
    reuse = "per payload" if args.no_reuse_dynamics else "one PayloadFamily per search"
    print(f"case1, N = {args.gridpoints}, median of {args.repeats}, dynamics {reuse}; {machine}")
    print("| system | force limit [N] | planner | max payload [kg] | verdicts | search [s] "
          "| one toppra plan [s] | search / plan |")
    print("|---|---:|---|---:|---:|---:|---:|---:|")
    for r in rows:
        fl = "-" if r["force_limit"] is None else f"{r['force_limit']:g}"
        print(f"| {r['system']} | {fl} | {r['planner']} | {r['max_payload']:.2f} | {r['verdicts']} "
              f"| {r['median_s']:.3f} "
              f"| {r['toppra_plan_s']:.4f} | {r['search_over_toppra_plan']:.1f} |")
    if opt is not None:
        print(f"optimisation (pair, {opt['payload']:.2f} kg): {opt['seconds']:.1f} s, "
              f"{opt['initial_duration']:.4f} -> {opt['duration']:.4f} s "
              f"({opt['reduction_percent']:+.1f}%)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Time the searches of issue 7: a maximum-payload search and case 1's path optimisation.

    .venv/bin/python benchmarks/bench_payload.py [--repeats 3] [--gridpoints 400] [--optimize] [--json]
    .venv/bin/python benchmarks/bench_payload.py --spatial [--repeats 3] [--paths 10] [--json]

Median wall time of `payload.max_payload` on the paper's case 1 per system (the pair with and
without the 200 N grip bound) and planner, each planner timed in the same run on the same
problem, and the ratio of a search to one toppra plan of the same problem (issue 11: <= 3),
with the search's planner verdicts (PayloadResult.planner_calls: the checked plan at the
maximum and the location of s* come on top);
with --optimize also one run of `optimize.optimize_path` (the pair at its maximum payload,
Nelder-Mead, the default budget and planner, N = 300; issue 11: <= 8 s).

--spatial (issue 23 item 3): the URDF search `studies.spatial.max_spatial_payload` (ra) in units
of its own planner: per path, the search and one checked plan (plan_spatial, ra) at the answer
on the same system, grid and payload, `repeats` times interleaved, the median of each; the ratio
search / plan per path and its median over the paths per system, goal <= 5, with the search's
grid verdicts and checked plans. One Panda: random-panda seeds 0 .. paths - 1 at N = 400 (the
search's default); the pair: lift, transfer, rotate (validation/paths/spatial) and
random-panda-pair seeds 0, 1 at N = 200 (the spatial suite's maxima are at 200).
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
from torus_bench.planning.pipeline import plan, solve
from torus_bench.studies.optimize import optimize_path
from torus_bench.studies.payload import DEFAULT_GRIDPOINTS, SearchSettings, max_payload

CASES = [("left", None), ("pair", None), ("pair", 200.0)]
SPATIAL_GOAL = 5.0  # search / one checked plan at the answer, median over the paths
PAIR_FILES = ("lift", "transfer", "rotate")
PAIR_SEEDS = (0, 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--gridpoints", type=int, default=DEFAULT_GRIDPOINTS)
    ap.add_argument("--planners", default="ra,toppra")
    ap.add_argument("--no-reuse-dynamics", action="store_true",
                    help="path dynamics per payload (Pinocchio each time) instead of a PayloadFamily")
    ap.add_argument("--optimize", action="store_true", help="also time case 1's path optimisation")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--spatial", action="store_true",
                    help="the URDF search instead (one Panda, the pair): search / one checked plan")
    ap.add_argument("--paths", type=int, default=10, help="--spatial: random-panda paths")
    args = ap.parse_args()
    if args.spatial:
        return spatial_main(args)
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
        # the yardsticks, at the maximum found, interleaved: one toppra solve of the same problem
        # (the filing's unit: grid only) and one plan of the search's own planner as a user
        # calls it (the goal's, <= 5: `plan`, checked on the fine grid, as the search's answer)
        sysm = build_system(system, found[planners[0]])
        plan_s: dict[str, list[float]] = {p: [] for p in ["toppra-solve", *planners]}
        for _ in range(max(3, args.repeats)):
            for planner in plan_s:
                bounds = Bounds.for_system(sysm, force)
                t0 = time.perf_counter()
                if planner == "toppra-solve":
                    solve(sysm, path, bounds, planner="toppra", gridpoints=args.gridpoints)
                else:
                    plan(sysm, path, bounds, planner=planner, gridpoints=args.gridpoints)
                plan_s[planner].append(time.perf_counter() - t0)
        one = float(np.median(plan_s["toppra-solve"]))
        for planner in planners:
            med = float(np.median(times[planner]))
            own = float(np.median(plan_s[planner]))
            rows.append({"system": system, "force_limit": force, "planner": planner,
                         "gridpoints": args.gridpoints, "max_payload": found[planner],
                         "verdicts": verdicts[planner],
                         "median_s": med, "runs": len(times[planner]), "toppra_plan_s": one,
                         "search_over_toppra_plan": med / one, "own_plan_s": own,
                         "search_over_own_plan": med / own})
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
          "| one toppra solve [s] | search / toppra solve | one own checked plan [s] "
          "| search / own plan (goal <= 5) |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        fl = "-" if r["force_limit"] is None else f"{r['force_limit']:g}"
        print(f"| {r['system']} | {fl} | {r['planner']} | {r['max_payload']:.2f} | {r['verdicts']} "
              f"| {r['median_s']:.3f} "
              f"| {r['toppra_plan_s']:.4f} | {r['search_over_toppra_plan']:.1f} "
              f"| {r['own_plan_s']:.4f} | {r['search_over_own_plan']:.1f} |")
    if opt is not None:
        print(f"optimisation (pair, {opt['payload']:.2f} kg): {opt['seconds']:.1f} s, "
              f"{opt['initial_duration']:.4f} -> {opt['duration']:.4f} s "
              f"({opt['reduction_percent']:+.1f}%)")
    return 0


def _spatial_cases(n_paths: int) -> list[tuple[str, object, object, int]]:
    """(system name, system, path, N) of --spatial."""
    from torus_bench.model.spatial import build_spatial_system
    from torus_bench.paths.random_suite import load_random_suite
    from torus_bench.paths.spatial_files import load_spatial_path
    from torus_bench.resources import repo_root

    panda, pair = build_spatial_system("panda"), build_spatial_system("panda-pair")
    arm_suite = load_random_suite("random-panda")
    cases = [(f"random-panda {s}", panda, arm_suite.path(s, panda), 400) for s in range(n_paths)]
    folder = repo_root() / "validation" / "paths" / "spatial"
    cases += [(name, pair, load_spatial_path(folder / f"{name}.toml", pair), 200)
              for name in PAIR_FILES]
    pair_suite = load_random_suite("random-panda-pair")
    cases += [(f"random-panda-pair {s}", pair, pair_suite.path(s, pair), 200) for s in PAIR_SEEDS]
    return cases


def spatial_main(args: argparse.Namespace) -> int:
    from torus_bench.planning.projection_lp import clear_cache
    from torus_bench.planning.spatial import plan_spatial
    from torus_bench.studies.compare import machine_info
    from torus_bench.studies.spatial import max_spatial_payload

    cases = _spatial_cases(args.paths)
    rows = []
    for name, sysm, path, n in cases:
        res = max_spatial_payload(sysm, path, gridpoints=n)  # type: ignore[arg-type]
        search_s: list[float] = []
        plan_s: list[float] = []
        for rep in range(args.repeats):  # interleaved, the order alternating
            for job in (("search", "plan") if rep % 2 == 0 else ("plan", "search")):
                clear_cache()  # the pair's polygons: each contender projects its own, as a user's run
                t0 = time.perf_counter()
                if job == "search":
                    res = max_spatial_payload(sysm, path, gridpoints=n)  # type: ignore[arg-type]
                    search_s.append(time.perf_counter() - t0)
                else:  # at the answer (the same every run: the search is deterministic)
                    plan_spatial(sysm.with_payload(res.max_payload), path, gridpoints=n)  # type: ignore[attr-defined]
                    plan_s.append(time.perf_counter() - t0)
        search_med, plan_med = float(np.median(search_s)), float(np.median(plan_s))
        rows.append({"system": sysm.name, "path": name, "gridpoints": n,  # type: ignore[attr-defined]
                     "max_payload": res.max_payload, "grid_verdicts": res.grid_verdicts,
                     "checked_plans": res.checked_plans, "search_s": search_med,
                     "plan_s": plan_med, "search_over_plan": search_med / plan_med})
    summary = []
    for system in dict.fromkeys(r["system"] for r in rows):
        mine = [r for r in rows if r["system"] == system]
        med = float(np.median([r["search_over_plan"] for r in mine]))
        summary.append({"system": system, "paths": len(mine), "median_search_over_plan": med,
                        "max_search_over_plan": max(r["search_over_plan"] for r in mine),
                        "goal": SPATIAL_GOAL, "met": med <= SPATIAL_GOAL})
    machine = machine_info()
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary, "machine": machine}, indent=2))
        return 0
    print(f"max_spatial_payload (ra, tol 0.01 kg) / one plan_spatial at its answer, median of "
          f"{args.repeats} interleaved; {machine}")
    print("| system | path | N | max payload [kg] | grid verdicts | checked plans | search [s] "
          "| one checked plan [s] | search / plan |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['system']} | {r['path']} | {r['gridpoints']} | {r['max_payload']:.2f} "
              f"| {r['grid_verdicts']} | {r['checked_plans']} | {r['search_s']:.3f} "
              f"| {r['plan_s']:.4f} | {r['search_over_plan']:.2f} |")
    for s in summary:
        print(f"{s['system']}: median search / plan {s['median_search_over_plan']:.2f} over "
              f"{s['paths']} paths (max {s['max_search_over_plan']:.2f}); goal <= {s['goal']:g}: "
              f"{'met' if s['met'] else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The speed goal of issue 23 on the Panda pair holding a box, as ratios measured side by side
in one run on object paths: the spatial suite's three (validation/suites/spatial.toml: lift,
transfer, rotate) and the first random-panda-pair paths (validation/suites/random-panda-pair.toml).

    .venv/bin/python benchmarks/bench_pair.py [--random-paths 5] [--gridpoints 200,1000]
        [--shares 0.5,0.95] [--repeats 3] [--before] [--json] [--profile]
    .venv/bin/python benchmarks/bench_pair.py --check [--random-paths 3] [--gridpoints 200,1000]
        [--shares 0.95] [--repeats 3]

Per path, at each payload (a share of the path's maximum: the suite's max_payload_kg, or for a
random path max_spatial_payload's at N = 200) and each N, every contender `repeats` times,
interleaved (order rotated per repeat); per case the median of each, then the median over the
cases of the per-case ratios:

(a) `lifted`: the pair's `ra` on its lifted per-segment LPs in (u, x, y_a, y_b) by ProxSuite
    (solve_spatial(lp="proxsuite"): sampling, dynamics, rows, planner);
(b) `projection`: the exact (u, x) polygons of the support-function LPs alone
    (planning/projection_lp.py, its cache emptied before every call);
(c)-(e) `proj+ra`, `proj+toppra`, `proj+copp`: solve_spatial of `ra` (lp="kernel"), toppra,
    copp on those polygons (sampling, dynamics, projection with an empty cache, rows, planner);
and the planner parts alone on the identical polygons and rows (`ra_part`, `toppra_part`,
`copp_part`). `--before` adds `projection_lps`: the projection with its compiled support LPs
(planning/support_kernels.py) turned off, every LP in ProxSuite batches as before them.

The goal: the faster of (a) and (c), whole, / (projection + copp's planner part) <= 1.5. The
faster of the two is what the pair's `ra` runs on by default (planning/spatial.py PAIR_RA_LP;
the `default` line says whether it is the one measured faster). Also reported: each
end to end against proj+copp end to end. Every case's four durations must agree within 1e-6
relative (printed: the worst). `--profile` adds cProfile of one projection per path.
Ratios only: the machine is shared.

`--check` measures the checked answer instead (issue 23: plan + refinement + fine check <= 3x
the bare plan, at most 2 refinement rounds): per case, interleaved, `bare` (solve_spatial: the
default `ra`, no check), `checked` (plan_spatial: the same plan, refined until the fine check of
spatial_pair.pair_fine_check holds) and `checked_lps` (the same with the check's minimax LPs
all in ProxSuite / HiGHS batches, as before planning/minimax_kernel.py), each with the
projection's cache emptied; the goal checked / bare <= CHECK_GOAL, and the rounds.
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import io
import json
import pstats
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.random_suite import load_random_suite
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.paths.spatial_suite import load_spatial_suite
from torus_bench.planning import minimax_kernel, projection_lp, support_kernels
from torus_bench.planning.planners.base import get_planner
from torus_bench.planning.projection import polygons
from torus_bench.planning.segments import segment_rows
from torus_bench.planning.spatial import PAIR_RA_LP, plan_spatial, solve_spatial, spatial_bounds
from torus_bench.planning.spatial_pair import arms_only, pair_path_dynamics
from torus_bench.studies.compare import machine_info
from torus_bench.studies.spatial import max_spatial_payload

GOAL = 1.5  # faster of lifted / proj+ra, whole, over projection + copp's planner part
AGREE = 1e-6  # relative: the four durations of a case
CHECK_GOAL = 3.0  # checked (plan + refinement + fine check) / bare plan
ROUNDS_GOAL = 2  # refinement rounds of the checked plan


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def cases(random_paths: int) -> list[tuple[str, Any, float]]:
    """(name, path, maximum payload [kg]) of the pair's object paths."""
    out = []
    for case in load_spatial_suite("spatial").cases:
        if case.system != "panda-pair" or case.max_payload_kg is None:
            continue
        system = build_spatial_system(case.system)
        out.append((case.name, load_spatial_path(case.path_file, system), case.max_payload_kg))
    suite = load_random_suite("random-panda-pair")
    system = build_spatial_system(suite.system)
    for seed in suite.seeds()[:random_paths]:
        path = suite.path(seed, system)
        res = max_spatial_payload(system, path, planner="ra", gridpoints=200, tol_kg=0.2)
        out.append((path.name, path, res.max_payload))
    return out


def _fresh(fn: Callable[[], Any]) -> Callable[[], Any]:
    """fn with the projection's cache emptied first: every projection is computed."""
    def run() -> Any:
        projection_lp.clear_cache()
        return fn()
    return run


def _without_kernel(fn: Callable[[], Any]) -> Callable[[], Any]:
    """fn with the support kernel answering nothing: every LP goes to ProxSuite's batches."""
    def run() -> Any:
        real = support_kernels.support_batch

        def none(*args: Any) -> Any:
            points, status, pivots = real(*args)
            status[:] = support_kernels.FAILED
            return points, status, pivots

        support_kernels.support_batch = none
        try:
            return fn()
        finally:
            support_kernels.support_batch = real
    return run


def _jobs(system: Any, path: Any, n: int, before: bool) -> list[tuple[str, Callable[[], Any]]]:
    bounds = spatial_bounds(system)
    pd0 = pair_path_dynamics(system, path, path.grid(n), bounds, arms_only(system))
    projection_lp.clear_cache()
    pd = replace(pd0, polygons=polygons(pd0))
    rows = segment_rows(pd)
    parts = {name: get_planner(name) for name in ("ra", "toppra", "copp")}

    def solve(planner: str, lp: str | None = None) -> Callable[[], Any]:
        return lambda: solve_spatial(system, path, bounds, planner=planner, gridpoints=n, lp=lp)

    jobs: list[tuple[str, Callable[[], Any]]] = [
        ("lifted", solve("ra", "proxsuite")),
        ("projection", _fresh(lambda: polygons(pd0))),
        ("proj+ra", _fresh(solve("ra", "kernel"))),
        ("proj+toppra", _fresh(solve("toppra"))),
        ("proj+copp", _fresh(solve("copp"))),
    ]
    jobs += [(f"{name}_part", lambda p=p: p.plan(pd, rows)) for name, p in parts.items()]
    if before:
        jobs.append(("projection_lps", _without_kernel(_fresh(lambda: polygons(pd0)))))
    return jobs


def _check_lps(fn: Callable[[], Any]) -> Callable[[], Any]:
    """fn with the check's minimax kernel certifying nothing: every LP to ProxSuite / HiGHS."""
    def run() -> Any:
        real = minimax_kernel.minimax_batch

        def none(*args: Any) -> Any:
            y, status, pivots = real(*args)
            status[:] = support_kernels.FAILED
            return y, status, pivots

        minimax_kernel.minimax_batch = none
        try:
            return fn()
        finally:
            minimax_kernel.minimax_batch = real
    return run


def _check_jobs(system: Any, path: Any, n: int) -> list[tuple[str, Callable[[], Any]]]:
    bounds = spatial_bounds(system)

    def bare() -> Any:
        return solve_spatial(system, path, bounds, gridpoints=n)

    def checked() -> Any:
        return plan_spatial(system, path, bounds, gridpoints=n)

    return [("bare", _fresh(bare)), ("checked", _fresh(checked)),
            ("checked_lps", _check_lps(_fresh(checked)))]


def measure_check(random_paths: int, gridpoints: list[int], shares: list[float], repeats: int,
                  verbose: bool = True) -> dict[str, Any]:
    """`--check`: bare plan, checked plan, checked plan with the LPs of before, per case."""
    todo = cases(random_paths)
    warm = build_spatial_system("panda-pair", payload=0.5 * todo[0][2])
    plan_spatial(warm, todo[0][1], gridpoints=30)  # compile, import
    per_case: list[dict[str, Any]] = []
    for n in gridpoints:
        for name, path, top in todo:
            for share in shares:
                system = build_spatial_system("panda-pair", payload=share * top)
                jobs = _check_jobs(system, path, n)
                t: dict[str, list[float]] = collections.defaultdict(list)
                outs: dict[str, Any] = {}
                for rep in range(repeats):
                    r = rep % len(jobs)
                    for key, job in jobs[r:] + jobs[:r]:
                        dt, outs[key] = _timed(job)
                        t[key].append(dt)
                med = {key: 1e3 * statistics.median(v) for key, v in t.items()}
                case = {"path": name, "share": share, "payload_kg": share * top, "gridpoints": n,
                        "ms": med, "rounds": outs["checked"].rounds,
                        "rounds_lps": outs["checked_lps"].rounds,
                        "worst": outs["checked"].max_ratio, "worst_lps": outs["checked_lps"].max_ratio,
                        "check_ms": 1e3 * outs["checked"].timings["check"]}
                per_case.append(case)
                if verbose:
                    print(f"  {name} {share:.0%} ({share * top:.2f} kg) N={n}: "
                          + ", ".join(f"{k} {v:.1f}" for k, v in med.items())
                          + f" ms; rounds {case['rounds']} (before {case['rounds_lps']}); worst "
                          f"{case['worst']:.9f} (before {case['worst_lps']:.9f})",
                          file=sys.stderr, flush=True)
    summ: dict[str, dict[str, float]] = {}
    for n in gridpoints:
        sel = [c for c in per_case if c["gridpoints"] == n]
        summ[str(n)] = {
            "checked / bare": statistics.median(c["ms"]["checked"] / c["ms"]["bare"] for c in sel),
            "checked_lps / bare": statistics.median(c["ms"]["checked_lps"] / c["ms"]["bare"]
                                                    for c in sel),
            "checked / checked_lps": statistics.median(c["ms"]["checked"] / c["ms"]["checked_lps"]
                                                       for c in sel),
            "worst checked / bare": max(c["ms"]["checked"] / c["ms"]["bare"] for c in sel),
            "max rounds": max(c["rounds"] for c in sel),
            "rounds differ from before": sum(c["rounds"] != c["rounds_lps"] for c in sel),
            "worst |max ratio - before|": max(abs(c["worst"] - c["worst_lps"]) for c in sel),
            "median bare [ms]": statistics.median(c["ms"]["bare"] for c in sel),
            "median checked [ms]": statistics.median(c["ms"]["checked"] for c in sel),
            "median checked_lps [ms]": statistics.median(c["ms"]["checked_lps"] for c in sel),
        }
    return {"cases": per_case, "repeats": repeats, "gridpoints": gridpoints, "shares": shares,
            "summary": summ, "goal": CHECK_GOAL, "machine": machine_info()}


def report_check(res: dict[str, Any]) -> str:
    lines = [f"Panda pair, checked answer: {len({c['path'] for c in res['cases']})} object paths"
             f" x payload shares {res['shares']} x N {res['gridpoints']}, median of "
             f"{res['repeats']} per case, then over the cases; load {res['machine']['loadavg']}"]
    for n, r in res["summary"].items():
        lines += [f"N = {n}:", "| ratio | value |", "|---|---:|"]
        lines += [f"| {key} | {value:.3g} |" for key, value in r.items()]
        met = r["checked / bare"] <= res["goal"] and r["max rounds"] <= ROUNDS_GOAL
        lines.append(f"goal checked / bare <= {res['goal']} with <= {ROUNDS_GOAL} rounds: "
                     f"{'met' if met else 'NOT met'}")
    return "\n".join(lines)


def measure(random_paths: int, gridpoints: list[int], shares: list[float], repeats: int,
            before: bool = False, verbose: bool = True) -> dict[str, Any]:
    todo = cases(random_paths)
    warm = build_spatial_system("panda-pair", payload=0.5 * todo[0][2])
    for planner, lp in (("ra", "proxsuite"), ("ra", "kernel"), ("toppra", None), ("copp", None)):
        solve_spatial(warm, todo[0][1], planner=planner, gridpoints=30, lp=lp)  # compile, import
    per_case: list[dict[str, Any]] = []
    for n in gridpoints:
        for name, path, top in todo:
            for share in shares:
                system = build_spatial_system("panda-pair", payload=share * top)
                jobs = _jobs(system, path, n, before)
                t: dict[str, list[float]] = collections.defaultdict(list)
                durations: dict[str, float] = {}
                for rep in range(repeats):
                    r = rep % len(jobs)
                    for key, job in jobs[r:] + jobs[:r]:
                        dt, out = _timed(job)
                        t[key].append(dt)
                        if rep == 0 and key in ("lifted", "proj+ra", "proj+toppra", "proj+copp"):
                            durations[key] = out.duration
                med = {key: statistics.median(v) for key, v in t.items()}
                ref = durations["lifted"]
                spread = max(abs(d - ref) / ref for d in durations.values())
                case = {"path": name, "share": share, "payload_kg": share * top, "gridpoints": n,
                        "ms": {k: 1e3 * v for k, v in med.items()}, "durations": durations,
                        "agreement": spread}
                per_case.append(case)
                if verbose:
                    print(f"  {name} {share:.0%} ({share * top:.2f} kg) N={n}: "
                          + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in med.items())
                          + f" ms; durations within {spread:.1e}", file=sys.stderr, flush=True)
    return {"cases": per_case, "repeats": repeats, "gridpoints": gridpoints, "shares": shares,
            "summary": summary(per_case), "goal": GOAL, "default": PAIR_RA_LP,
            "machine": machine_info()}


def summary(per_case: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per N: the median over cases of each ratio (and of each time [ms])."""
    out: dict[str, dict[str, float]] = {}
    for n in sorted({c["gridpoints"] for c in per_case}):
        sel = [c["ms"] for c in per_case if c["gridpoints"] == n]

        def ratio(num: Callable[[dict[str, float]], float], den: Callable[[dict[str, float]], float],
                  sel: list[dict[str, float]] = sel) -> float:
            return statistics.median(num(m) / den(m) for m in sel)

        def copp_goal(m: dict[str, float]) -> float:
            return m["projection"] + m["copp_part"]

        res = {
            "lifted / (projection + copp part)": ratio(lambda m: m["lifted"], copp_goal),
            "proj+ra / (projection + copp part)": ratio(lambda m: m["proj+ra"], copp_goal),
            "faster / (projection + copp part)": ratio(
                lambda m: min(m["lifted"], m["proj+ra"]), copp_goal),
            "proj+ra / lifted": ratio(lambda m: m["proj+ra"], lambda m: m["lifted"]),
            "lifted / proj+copp": ratio(lambda m: m["lifted"], lambda m: m["proj+copp"]),
            "proj+ra / proj+copp": ratio(lambda m: m["proj+ra"], lambda m: m["proj+copp"]),
            "proj+toppra / proj+copp": ratio(lambda m: m["proj+toppra"], lambda m: m["proj+copp"]),
            "projection / proj+copp": ratio(lambda m: m["projection"], lambda m: m["proj+copp"]),
            "ra part / copp part": ratio(lambda m: m["ra_part"], lambda m: m["copp_part"]),
        }
        if "projection_lps" in sel[0]:
            res["projection / projection_lps (before the kernel)"] = ratio(
                lambda m: m["projection"], lambda m: m["projection_lps"])
        res["proj+ra faster in cases"] = sum(m["proj+ra"] < m["lifted"] for m in sel) / len(sel)
        res["worst duration agreement"] = max(c["agreement"] for c in per_case
                                              if c["gridpoints"] == n)
        res.update({f"median {k} [ms]": statistics.median(m[k] for m in sel) for k in sel[0]})
        out[str(n)] = res
    return out


def report(res: dict[str, Any]) -> str:
    lines = [f"Panda pair: {len({c['path'] for c in res['cases']})} object paths x payload shares "
             f"{res['shares']} x N {res['gridpoints']}, median of {res['repeats']} per case, "
             f"then over the cases; load {res['machine']['loadavg']}"]
    for n, r in res["summary"].items():
        lines += [f"N = {n}:", "| ratio | median |", "|---|---:|"]
        for key, value in r.items():
            if key.startswith("median"):
                continue
            lines.append(f"| {key} | {value:.3g} |")
        faster = "proxsuite" if r["proj+ra / lifted"] > 1.0 else "kernel"
        met = "met" if r["faster / (projection + copp part)"] <= res["goal"] else "NOT met"
        agree = "yes" if r["worst duration agreement"] <= AGREE else "NO"
        lines.append(f"goal faster / (projection + copp part) <= {res['goal']}: {met}; measured "
                     f"faster: {faster}; default PAIR_RA_LP = {res['default']}"
                     f" ({'the faster' if faster == res['default'] else 'NOT the faster'}); "
                     f"durations within {AGREE:g}: {agree}")
        lines.append("medians [ms]: " + ", ".join(f"{k[7:-5]} {v:.1f}" for k, v in r.items()
                                                   if k.startswith("median")))
    return "\n".join(lines)


def profile(random_paths: int, n: int) -> str:
    """cProfile of one projection per path at 95% of its maximum, by function."""
    prof = cProfile.Profile()
    for _, path, top in cases(random_paths):
        system = build_spatial_system("panda-pair", payload=0.95 * top)
        pd = pair_path_dynamics(system, path, path.grid(n), spatial_bounds(system), arms_only(system))
        projection_lp.clear_cache()
        prof.enable()
        polygons(pd)
        prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
    return f"--- projection, N = {n} ---\n{buf.getvalue()}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random-paths", type=int, default=5)
    ap.add_argument("--gridpoints", default="200,1000")
    ap.add_argument("--shares", default="0.5,0.95")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--before", action="store_true")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--check", action="store_true", help="the checked answer against the bare plan")
    args = ap.parse_args()
    if args.check:
        res = measure_check(args.random_paths, [int(v) for v in args.gridpoints.split(",")],
                            [float(v) for v in args.shares.split(",")], args.repeats,
                            verbose=not args.json)
        print(json.dumps(res, indent=2) if args.json else report_check(res))
        return 0
    res = measure(args.random_paths, [int(v) for v in args.gridpoints.split(",")],
                  [float(v) for v in args.shares.split(",")], args.repeats, args.before,
                  verbose=not args.json)
    print(json.dumps(res, indent=2) if args.json else report(res))
    if args.profile:
        print(profile(args.random_paths, int(args.gridpoints.split(",")[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

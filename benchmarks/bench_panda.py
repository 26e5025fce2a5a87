"""The speed goals of issue 23 on one Panda, as ratios measured side by side in one run on the
random-panda suite's paths (validation/suites/random-panda.toml: COPP's protocol, N = 1000).

    .venv/bin/python benchmarks/bench_panda.py [--paths 100] [--gridpoints 1000] [--repeats 3]
        [--json] [--profile]

Per path, every contender `repeats` times, interleaved (order rotated per repeat) so that load
on the machine hits them alike; per path the median of each, then the median over the paths of
the per-path ratios:

1. `ra` planner part / copp's TOPP2-RA on the identical rows (the same PathDynamics and
   SegmentRows objects handed to both planners; copp's part includes building its constraint
   buffer from our polygons, as our part includes our polygons): goal <= 1.0. Also reported:
   ra's part against copp's Rust solve alone (its own timing), the stricter reading.
2. A plan as users call it (`solve_spatial`: path sampling, dynamics, rows, planner; no fine
   check) / toppra's own pipeline on the same spline (planning/toppra_native.py:
   JointTorqueConstraint with Pinocchio's rnea as callback, JointVelocityConstraint,
   JointAccelerationConstraint, seidel; its constraints built and solved): goal <= 0.25.
3. The checked answer (`plan_spatial`: plan + refinement + fine check) / the bare plan
   (`solve_spatial`): goal <= 3, with at most 2 refinement rounds on every path (the rounds
   seen are counted, and the rounds line says whether that goal is met and which paths break it).
   Also timed: the checked answer with the fine check's rnea at every sample (as before its
   screen, planning/spatial.py NEAR), the same answers.

Each ratio is printed with its goal and whether it is met. `--profile` adds where the time
goes (cProfile of the plan, the checked answer and toppra-native over up to 20 paths).
Ratios only: the machine is shared.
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

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.random_suite import load_random_suite
from torus_bench.planning import spatial
from torus_bench.planning.planners.base import get_planner
from torus_bench.planning.segments import segment_rows
from torus_bench.planning.spatial import (
    plan_spatial,
    solve_spatial,
    spatial_bounds,
    spatial_path_dynamics,
)
from torus_bench.planning.toppra_native import toppra_native
from torus_bench.studies.compare import machine_info

GOALS = {"ra_vs_copp": 1.0, "plan_vs_toppra_native": 0.25, "checked_vs_plan": 3.0}
MAX_ROUNDS = 2


def _timed(fn: Callable[[], object]) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _jobs(system: object, path: object, bounds: object, pd: object, rows: object,
          gridpoints: int, ra: object, copp: object) -> list[tuple[str, Callable[[], object]]]:
    """The contenders on one path: the planner parts on the identical rows, the user's plan,
    toppra's own pipeline, the checked answer."""
    return [
        ("ra_part", lambda: ra.plan(pd, rows)),  # type: ignore[attr-defined]
        ("copp_part", lambda: copp.plan(pd, rows)),  # type: ignore[attr-defined]
        ("plan", lambda: solve_spatial(system, path, bounds, gridpoints=gridpoints)),  # type: ignore[arg-type]
        ("native", lambda: toppra_native(system, path, gridpoints)),  # type: ignore[arg-type]
        ("checked", lambda: plan_spatial(system, path, bounds, gridpoints=gridpoints)),  # type: ignore[arg-type]
        ("checked_dense", lambda: _dense_checked(system, path, bounds, gridpoints)),
    ]


def _dense_checked(system: object, path: object, bounds: object, gridpoints: int) -> object:
    """plan_spatial with the fine check's rnea at every sample (before the screen of issue 23)."""
    original = spatial.fine_check
    spatial.fine_check = lambda *a, **k: original(*a, **{**k, "screen": False})  # type: ignore[assignment]
    try:
        return plan_spatial(system, path, bounds, gridpoints=gridpoints)  # type: ignore[arg-type]
    finally:
        spatial.fine_check = original


def measure(paths: int, gridpoints: int, repeats: int, verbose: bool = True
            ) -> dict[str, object]:
    suite = load_random_suite("random-panda")
    system = build_spatial_system(suite.system)
    bounds = spatial_bounds(system)
    ra, copp = get_planner("ra"), get_planner("copp")
    per_path: list[dict[str, float]] = []
    rounds: collections.Counter[int] = collections.Counter()
    over: list[str] = []
    first = suite.path(suite.seed, system)
    for name in ("ra", "copp"):  # warm-up: compiled kernels, imports
        solve_spatial(system, first, planner=name, gridpoints=50)
    toppra_native(system, first, 50)
    plan_spatial(system, first, gridpoints=50)
    for k, seed in enumerate(suite.seeds()[:paths]):
        path = suite.path(seed, system)
        pd = spatial_path_dynamics(system, path, path.grid(gridpoints), bounds)
        rows = segment_rows(pd)
        t: dict[str, list[float]] = collections.defaultdict(list)
        jobs = _jobs(system, path, bounds, pd, rows, gridpoints, ra, copp)
        for rep in range(repeats):
            r = rep % len(jobs)
            for key, job in jobs[r:] + jobs[:r]:
                dt, out = _timed(job)
                t[key].append(dt)
                if key == "copp_part":
                    t["copp_rust"].append(out.info["timings"]["copp"])  # type: ignore[attr-defined]
                if key == "checked" and rep == 0:
                    rounds[out.rounds] += 1  # type: ignore[attr-defined]
                    if out.rounds > MAX_ROUNDS:  # type: ignore[attr-defined]
                        over.append(f"{path.name}: {out.rounds} rounds, "  # type: ignore[attr-defined]
                                    f"{gridpoints} -> {out.s.size} points")  # type: ignore[attr-defined]
        med = {key: statistics.median(v) for key, v in t.items()}
        per_path.append(med)
        if verbose:
            print(f"  {path.name}: ra {1e3 * med['ra_part']:.2f} ms, copp {1e3 * med['copp_part']:.2f} "
                  f"(rust {1e3 * med['copp_rust']:.2f}), plan {1e3 * med['plan']:.1f}, toppra-native "
                  f"{1e3 * med['native']:.1f}, checked {1e3 * med['checked']:.1f} ms "
                  f"[{k + 1}/{paths}]", file=sys.stderr, flush=True)

    def ratio(a: str, b: str) -> float:
        return statistics.median(p[a] / p[b] for p in per_path)

    def med(key: str) -> float:
        return statistics.median(p[key] for p in per_path)

    results = {
        "ra_vs_copp": ratio("ra_part", "copp_part"),
        "ra_vs_copp_rust": ratio("ra_part", "copp_rust"),
        "plan_vs_toppra_native": ratio("plan", "native"),
        "checked_vs_plan": ratio("checked", "plan"),
        "checked_dense_vs_plan": ratio("checked_dense", "plan"),
        "checked_vs_checked_dense": ratio("checked", "checked_dense"),
    }
    return {"paths": paths, "gridpoints": gridpoints, "repeats": repeats,
            "ratios": results, "goals": GOALS, "rounds_seen": dict(sorted(rounds.items())),
            "max_rounds_goal": MAX_ROUNDS, "over_rounds": over,
            "medians_ms": {k: 1e3 * med(k) for k in per_path[0]}, "machine": machine_info()}


def report(res: dict[str, object]) -> str:
    r, goals = res["ratios"], res["goals"]  # type: ignore[index]
    lines = [f"random-panda: {res['paths']} paths, N = {res['gridpoints']}, median of "
             f"{res['repeats']} per path, then the median over the paths; load "
             f"{res['machine']['loadavg']}",  # type: ignore[index]
             "| ratio | median | goal | met? |", "|---|---:|---:|---|"]
    names = {"ra_vs_copp": "`ra` planner part / copp's (TOPP2-RA, identical rows)",
             "ra_vs_copp_rust": "`ra` planner part / copp's Rust solve alone",
             "plan_vs_toppra_native": "plan as users call it / toppra-native",
             "checked_vs_plan": "checked answer / bare plan",
             "checked_dense_vs_plan": "same, fine check with rnea at every sample (before)",
             "checked_vs_checked_dense": "checked answer, screened / dense fine check"}
    for key, label in names.items():
        value = r[key]  # type: ignore[index]
        goal = goals.get(key)  # type: ignore[union-attr]
        if goal is None:
            lines.append(f"| {label} | {value:.3f} | - | - |")
            continue
        met = "yes" if value <= goal else f"no: {value / goal:.2f}x the goal"
        lines.append(f"| {label} | {value:.3f} | <= {goal:g} | {met} |")
    rounds = res["rounds_seen"]
    worst = max(int(k) for k in rounds) if rounds else 0  # type: ignore[union-attr]  # JSON: str keys
    lines.append(f"refinement rounds seen (rounds: paths): {rounds}; goal <= {MAX_ROUNDS}: "
                 + ("met" if worst <= MAX_ROUNDS else f"not met (up to {worst}: "
                                                      + "; ".join(res["over_rounds"]) + ")"))  # type: ignore[arg-type]
    lines.append("medians [ms]: " + ", ".join(f"{k} {v:.2f}" for k, v in
                                               res["medians_ms"].items()))  # type: ignore[union-attr]
    return "\n".join(lines)


def profile(paths: int, gridpoints: int) -> str:
    """cProfile (warm) over the paths of the bare plan (solve_spatial), of the checked answer
    (plan_spatial) and of toppra-native, by function: where each one's time goes."""
    suite = load_random_suite("random-panda")
    system = build_spatial_system(suite.system)
    todo = [suite.path(seed, system) for seed in suite.seeds()[:paths]]
    plan_spatial(system, todo[0], gridpoints=50)
    toppra_native(system, todo[0], 50)
    out = []
    for label, fn in (("plan (solve_spatial)", lambda p: solve_spatial(system, p, gridpoints=gridpoints)),
                      ("checked (plan_spatial)", lambda p: plan_spatial(system, p, gridpoints=gridpoints)),
                      ("toppra-native", lambda p: toppra_native(system, p, gridpoints))):
        prof = cProfile.Profile()
        prof.enable()
        for path in todo:
            fn(path)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        out.append(f"--- {label}, {paths} paths ---\n{buf.getvalue()}")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=100)
    ap.add_argument("--gridpoints", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    res = measure(args.paths, args.gridpoints, args.repeats, verbose=not args.json)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(report(res))
    if args.profile:
        print(profile(min(args.paths, 20), args.gridpoints))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

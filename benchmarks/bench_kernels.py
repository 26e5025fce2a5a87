"""`ra` on the compiled kernels vs `ra` on ProxSuite vs toppra, side by side in one run.

    PYTHONPATH=. python benchmarks/bench_kernels.py [--gridpoints 500] [--repeats 7] [--case case1]
        [--planners ra,ni] [--no-cold]

solve = path dynamics + segment rows + planner (`planning.pipeline`), median over `repeats`, the
engines interleaved within each repeat (order rotated) so that a busy machine slows them alike.
Systems: left, pair, pair with the case's grip-force limit (its force-limited payload). Ratios
are to toppra's median on the same row ("vs toppra": solve / toppra's solve; "planner vs":
planner part / toppra's planner part, which for the pair includes the projection both use).
First the compile cost: the first call of a fresh process with NUMBA_CACHE_DIR pointing to an
empty folder (every kernel these solves of the pair reach compiles, on demand, in this one
process), then with that cache filled (--no-cold: skip). The CLI's first run: benchmarks/bench_first_run.py.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from torus_bench.model.system import build_system
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.pipeline import solve

ROOT = Path(__file__).resolve().parents[1]
FIRST_CALL = """
import time
t0 = time.perf_counter()
from torus_bench.model.system import build_system
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.pipeline import solve
from torus_bench.paths.suite import load_suite
path = load_suite("paper").case("case1").load_path()
sysm = build_system("pair", 20.0)
t1 = time.perf_counter()
for planner in ("ra", "ni"):
    solve(sysm, path, planner=planner, gridpoints=100)
t2 = time.perf_counter()
solve(sysm, path, planner="ra", gridpoints=100, options=PlanOptions(lp="proxsuite"))
solve(sysm, path, planner="ni", gridpoints=100, options=PlanOptions(lp="proxsuite"))
t3 = time.perf_counter()
for planner in ("ra", "ni"):
    solve(sysm, path, planner=planner, gridpoints=100)
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t4 - t3)
"""


def first_call(cache: str) -> tuple[float, float]:
    """(first ra + ni kernel solves, the same again) in a fresh process on the numba cache
    folder `cache` [s]."""
    out = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True,
                         check=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin",
                                                    "NUMBA_CACHE_DIR": cache})
    _, first, again = (float(v) for v in out.stdout.split())
    return first, again


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gridpoints", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--case", default="case1")
    ap.add_argument("--planners", default="ra,ni")
    ap.add_argument("--no-cold", action="store_true")
    args = ap.parse_args(argv)
    if not args.no_cold:
        with tempfile.TemporaryDirectory() as cache:
            first, again = first_call(cache)
            print(f"first call, numba cache cold (compile): ra + ni kernels {first:.2f} s "
                  f"(the same calls afterwards: {again * 1e3:.1f} ms)")
            first, again = first_call(cache)
            print(f"first call, numba cache warm (load):    ra + ni kernels {first:.2f} s "
                  f"(the same calls afterwards: {again * 1e3:.1f} ms)")
    case = load_suite("paper").case(args.case)
    path = case.load_path()
    systems = [("left", case.payloads_kg["left"], None), ("pair", case.payloads_kg["pair"], None)]
    if case.force_limit_n is not None and case.force_limited_payload_kg is not None:
        systems.append(("pair-F", case.force_limited_payload_kg, case.force_limit_n))
    engines = [(p, lp) for p in args.planners.split(",") for lp in ("kernel", "proxsuite")]
    engines.append(("toppra", "kernel"))
    if importlib.util.find_spec("copp_py"):
        engines.append(("copp", "kernel"))
    n = args.gridpoints
    print(f"\ncase {case.name}, N = {n}, median of {args.repeats} (solve = dynamics + planner)")
    print(f"{'system':8s} {'planner':18s} {'solve [ms]':>11s} {'planner [ms]':>13s} "
          f"{'vs toppra':>10s} {'planner vs':>11s} {'duration [s]':>14s}")
    for name, payload, force in systems:
        sysm = build_system(name.split("-")[0], payload)
        for planner, lp in engines:  # warm-up (imports, compile/load, QP objects)
            solve(sysm, path, Bounds.for_system(sysm, force), planner=planner, gridpoints=n,
                  options=PlanOptions(lp=lp))
        times: dict[tuple[str, str], list[tuple[float, float]]] = {e: [] for e in engines}
        durations: dict[tuple[str, str], float] = {}
        for r in range(args.repeats):
            for planner, lp in engines[r % len(engines):] + engines[:r % len(engines)]:
                t0 = time.perf_counter()
                sol = solve(sysm, path, Bounds.for_system(sysm, force), planner=planner, gridpoints=n,
                            options=PlanOptions(lp=lp))
                times[(planner, lp)].append((time.perf_counter() - t0, sol.timings["planner"]))
                durations[(planner, lp)] = sol.duration
        med = {e: (statistics.median(t for t, _ in v), statistics.median(p for _, p in v))
               for e, v in times.items()}
        base, base_planner = med[("toppra", "kernel")]
        for e in engines:
            label = "toppra" if e[0] == "toppra" else f"{e[0]} ({e[1]})"
            solve_s, planner_s = med[e]
            print(f"{name:8s} {label:18s} {solve_s * 1e3:11.2f} {planner_s * 1e3:13.2f} "
                  f"{solve_s / base:10.2f} {planner_s / base_planner:11.2f} {durations[e]:14.9f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""What the fine-grid refinement of `plan` costs: the same problems planned with and without it,
side by side in one run (issue 12).

    .venv/bin/python benchmarks/bench_refinement.py [--gridpoints 500] [--seeds 10] [--repeats 3]

Problems: every case of the paper suite on each system at the suite's payloads (straight lines:
nothing to refine expected), and seeded random curved paths (paths/random.py) for the left arm
and the pair at 50% and 97% of their maximum payload. For each: median time of `plan` with
refine=False and with refinement, the ratio, the largest |row|/bound before and after, and the
grid before and after. Medians and ratios, not single times: the machine is shared.
"""

from __future__ import annotations

import argparse
import statistics
import time

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.paths.suite import load_suite
from torus_bench.planning.pipeline import plan
from torus_bench.studies.payload import max_payload


def _time(fn, repeats: int) -> tuple[float, object]:
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gridpoints", type=int, default=500)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    problems = []
    suite = load_suite("paper")
    for case in suite.cases:
        for name, payload in case.payloads_kg.items():
            problems.append((f"{case.name}", name, payload, case.load_path()))
    for seed in range(args.seeds):
        path = random_path(seed)
        for name in ("left", "pair"):
            top = max_payload(name, path, gridpoints=150, tol_kg=0.05).max_payload
            for frac in (0.5, 0.97):
                problems.append((path.name, name, frac * top, path))
    print(f"N = {args.gridpoints}, median of {args.repeats}")
    print("| path | system | payload [kg] | plain [ms] | refined [ms] | ratio | max ratio before "
          "| after | grid after |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    extra_suite, extra_random, ratios_random = [], [], []
    for label, name, payload, path in problems:
        system = build_system(name, payload)
        try:
            plan(system, path, gridpoints=args.gridpoints)  # warm-up
            t_plain, plain = _time(lambda s=system, p=path: plan(s, p, gridpoints=args.gridpoints,
                                                                 refine=False), args.repeats)
            t_ref, ref = _time(lambda s=system, p=path: plan(s, p, gridpoints=args.gridpoints),
                               args.repeats)
        except InfeasibleError as exc:
            print(f"| {label} | {name} | {payload:.2f} | - | - | - | refused: {exc} | | |")
            continue
        (extra_suite if label.startswith("case") else extra_random).append(t_ref - t_plain)
        if not label.startswith("case"):
            ratios_random.append(t_ref / t_plain)
        print(f"| {label} | {name} | {payload:.2f} | {t_plain * 1e3:.0f} | {t_ref * 1e3:.0f} "
              f"| {t_ref / t_plain:.2f} | {plain.max_ratio:.5f} | {ref.max_ratio:.5f} "
              f"| {ref.gridpoints} |")
    print(f"\nextra time of refinement, median: paper suite {statistics.median(extra_suite) * 1e3:.1f} ms; "
          f"random paths {statistics.median(extra_random) * 1e3:.0f} ms "
          f"(refined / plain median {statistics.median(ratios_random):.2f}, "
          f"max {max(ratios_random):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

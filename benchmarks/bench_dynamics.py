"""Time one evaluation of the closed-chain terms from Python.

    .venv/bin/python benchmarks/bench_dynamics.py [--repeats 20000] [--json]

Median wall time per call (time.perf_counter_ns around each call, after a warm-up) of
`dynamics.chain_terms` (M, h, loop Jacobian J and drift Jdot v in one call) for the pair and
the single arms, and of the pieces it is made of, on a fixed set of random states.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable

import numpy as np

from torus_bench.model import dynamics as dyn
from torus_bench.model.system import System, build_system

N_STATES = 64


def median_us(fn: Callable[[np.ndarray, np.ndarray], object], states: list[tuple[np.ndarray, np.ndarray]],
              repeats: int) -> tuple[float, float]:
    """Median and 90th percentile [us] of single calls, cycling over the states."""
    for q, v in states[:8]:  # warm-up: caches, branch predictors
        fn(q, v)
    times = np.empty(repeats)
    clock = time.perf_counter_ns
    for i in range(repeats):
        q, v = states[i % len(states)]
        t0 = clock()
        fn(q, v)
        times[i] = clock() - t0
    return float(np.median(times)) / 1e3, float(np.percentile(times, 90)) / 1e3


def cases(system: System) -> dict[str, Callable[[np.ndarray, np.ndarray], object]]:
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    out: dict[str, Callable[[np.ndarray, np.ndarray], object]] = {
        "chain_terms (M, h, J, drift)": lambda q, v: dyn.chain_terms(system, q, v),
        "  pin.computeAllTerms alone": lambda q, v: pin.computeAllTerms(model, data, q, v),
        "  pin.rnea alone": lambda q, v: pin.rnea(model, data, q, v, v),
    }
    if system.name == "pair":
        out["loop_jacobian alone"] = lambda q, v: dyn.loop_jacobian(system, q)
        out["loop_drift alone"] = lambda q, v: dyn.loop_drift(system, q, v)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20000, help="timed calls per row")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    rows = []
    for name in ("pair", "left", "right"):
        system = build_system(name, payload=5.0)
        states = [(rng.uniform(-np.pi, np.pi, system.nv), rng.uniform(-2, 2, system.nv))
                  for _ in range(N_STATES)]
        for label, fn in cases(system).items():
            med, p90 = median_us(fn, states, args.repeats)
            rows.append({"system": name, "call": label.strip(), "median_us": med, "p90_us": p90})
    if args.json:
        json.dump({"python": sys.version.split()[0], "machine": platform.machine(),
                   "repeats": args.repeats, "rows": rows}, sys.stdout, indent=2)
        print()
        return 0
    print(f"one call from Python, median of {args.repeats} (Python {sys.version.split()[0]})")
    print(f"  {'system':<6} {'call':<32} {'median [us]':>11} {'p90 [us]':>9}")
    for r in rows:
        print(f"  {r['system']:<6} {r['call']:<32} {r['median_us']:>11.1f} {r['p90_us']:>9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

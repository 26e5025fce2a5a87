"""The pair's projection: the numpy reference vs the two-pass kernels (main until the fused
kernel) vs the fused kernel, side by side in one run.

    PYTHONPATH=. python benchmarks/bench_projection.py [--gridpoints 500] [--repeats 21] [--case case1]

`projection.project(pd)` on the path dynamics of the paper case (built once per system), median
over `repeats` calls, the three engines interleaved within each repeat (order rotated) so that a
busy machine slows them alike:

- numpy:    `project(pd, engine="numpy")`, the reference (vectorised over samples);
- two-pass: what `project(pd)` ran before: Py's rank by a numpy SVD of every sample, every strip
  materialised by `projection_kernels.circuit_strips`, pruned by `edge_rows`, gathered in Python
  (its parts timed alone too);
- fused:    `project(pd)` now, one compiled pass per sample (`project_polygons`).

Systems: the pair with the case's payload (torque rows only), the pair with the case's grip-force
limit and force-limited payload (world grip), and with the friction-cone grip (friction 0.5) at
that limit. Ratios are to the fused kernel's median. Every engine's polygons are checked equal to
the fused kernel's first (two-pass: bit for bit; numpy: the same count of rows up to 1).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from torus_bench.model.system import build_system
from torus_bench.paths.suite import load_suite
from torus_bench.planning import projection as proj
from torus_bench.planning import projection_kernels as pk
from torus_bench.planning.problem import Bounds, PathDynamics, path_dynamics


def two_pass_parts(pd: PathDynamics) -> dict[str, Callable[[], object]]:
    """The steps of the two-pass route as separate calls (their inputs prepared once)."""
    y_free = proj._y_free(pd)
    Pn = np.ascontiguousarray((pd.P / pd.hi[None, :, None])[:, ~y_free])
    p0n = np.ascontiguousarray((pd.p0 / pd.hi[None, :])[:, ~y_free])
    Py = Pn[:, :, 2:]
    Py = np.ascontiguousarray(Py / np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300))
    subsets = proj.circuit_subsets(Py.shape[1], pd.k)
    H, h = pk.circuit_strips(Pn, p0n, Py, subsets)
    labels, count = pk.edge_rows(H, h)

    def gather() -> object:
        return proj._gather(pd.s, H, h, [None if c < 0 else labels[i, :c] for i, c in enumerate(count)])

    return {"SVD rank check": lambda: proj.rank_deficient(Py, screen=False),
            "circuit_strips": lambda: pk.circuit_strips(Pn, p0n, Py, subsets),
            "edge_rows": lambda: pk.edge_rows(H, h),
            "gather (Python)": gather}


def two_pass(pd: PathDynamics) -> proj.Polygons:
    """project(pd) as it was: SVD of every sample, then the three steps."""
    if pd.k > 0:
        proj._check_rank(pd.s, proj.rank_deficient(_unit_py(pd), screen=False), pd.k)
    H, h = proj.circuit_strips(pd, "kernel")  # (its own check is the compiled screen now)
    labels, count = pk.edge_rows(H, h)
    return proj._gather(pd.s, H, h, [None if c < 0 else labels[i, :c] for i, c in enumerate(count)])


def _unit_py(pd: PathDynamics) -> np.ndarray:
    y_free = proj._y_free(pd)
    Py = (pd.P / pd.hi[None, :, None])[:, ~y_free, 2:]
    return Py / np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)


def median_ms(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median wall time [ms] of each callable, interleaved, order rotated per repeat."""
    names = list(fns)
    for f in fns.values():  # warm-up (compile/load)
        f()
    times: dict[str, list[float]] = {k: [] for k in names}
    for r in range(repeats):
        for k in names[r % len(names):] + names[:r % len(names)]:
            t0 = time.perf_counter()
            fns[k]()
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) * 1e3 for k, v in times.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gridpoints", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--case", default="case1")
    args = ap.parse_args(argv)
    case = load_suite("paper").case(args.case)
    path = case.load_path()
    force = case.force_limit_n if case.force_limit_n is not None else 200.0
    limited = case.force_limited_payload_kg if case.force_limited_payload_kg is not None else 5.0
    systems = [("pair", case.payloads_kg["pair"], {}),
               ("pair-F", limited, {"force_limit": force}),
               ("pair-cone", limited, {"force_limit": force, "grip": "cone", "friction": 0.5})]
    n = args.gridpoints
    print(f"case {case.name}, N = {n}, median of {args.repeats} calls of projection.project [ms]")
    print(f"{'system':10s} {'rows':>4s} {'subsets':>7s} {'numpy':>9s} {'two-pass':>9s} {'fused':>8s} "
          f"{'numpy/fused':>12s} {'two-pass/fused':>15s}")
    parts_out: list[str] = []
    pair = build_system("pair")
    for name, payload, grip in systems:
        pair = pair.with_payload(payload)
        pd = path_dynamics(pair, path, path.grid(n), Bounds.for_system(pair, **grip))  # type: ignore[arg-type]
        fused = proj.project(pd)
        old = two_pass(pd)
        ref = proj.project(pd, "numpy")
        assert np.array_equal(old.F, fused.F) and np.array_equal(old.g, fused.g)
        assert np.array_equal(old.count, fused.count) and np.array_equal(ref.empty, fused.empty)
        assert np.abs(ref.count - fused.count).max() <= 1
        med = median_ms({"numpy": lambda pd=pd: proj.project(pd, "numpy"),
                         "two-pass": lambda pd=pd: two_pass(pd),
                         "fused": lambda pd=pd: proj.project(pd)}, args.repeats)
        r = int((~proj._y_free(pd)).sum())
        q = len(proj.circuit_subsets(r, pd.k))
        print(f"{name:10s} {r:4d} {q:7d} {med['numpy']:9.2f} {med['two-pass']:9.2f} {med['fused']:8.3f} "
              f"{med['numpy'] / med['fused']:12.1f} {med['two-pass'] / med['fused']:15.1f}")
        parts = median_ms(two_pass_parts(pd), args.repeats)
        parts_out.append(f"{name:10s} " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items()))
    print("\nthe two-pass route's parts alone [ms]:")
    print("\n".join(parts_out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

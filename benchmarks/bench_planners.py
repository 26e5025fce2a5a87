"""Solve time of the planners against the grid size, all timed in one run on the same problems.

    .venv/bin/python benchmarks/bench_planners.py [--quick] [--gridpoints 100,250,500,1000,2000]
        [--repeats 3] [--planners ra,ni,toppra,copp] [--systems left,pair,pair-F]
        [--case case1] [--json] [--plot FILE.png] [--save FILE.json]

For each system and N, every planner solves the identical problem (paper suite case, its
payloads; `pair-F` is the pair with the case's grip-force limit at its force-limited payload)
`repeats` times, the planners interleaved within each repeat (their order rotated from repeat
to repeat) so that a busy machine slows them alike. Reported: the median solve time
(`planning.pipeline`: path dynamics + segment rows, then the planner; the fine-grid check of
`plan` is not included), its two parts, the ratio to toppra's median on the same row, and the
duration (a check that the planners solved the same problem). `--quick`: N in {100, 250},
2 repeats. A second table puts the planner-only medians side by side, one column per planner
(`copp`, copp-py's TOPP2-RA, is in the default set when copp-py is installed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import System, build_system
from torus_bench.paths.path import WorkpiecePath
from torus_bench.paths.suite import SuiteCase, load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import solve
from torus_bench.studies.compare import machine_info, parse_planners

GRIDPOINTS: tuple[int, ...] = (100, 250, 500, 1000, 2000)
QUICK_GRIDPOINTS: tuple[int, ...] = (100, 250)
SYSTEMS: tuple[str, ...] = ("left", "pair", "pair-F")
BASELINE = "toppra"


@dataclass(frozen=True)
class Row:
    system: str
    payload_kg: float
    force_limit_n: float | None
    gridpoints: int
    planner: str
    repeats: int
    solve_s: float  # median of dynamics + planner
    dynamics_s: float  # median: path dynamics and segment rows
    planner_s: float  # median: the planner alone
    projection_s: float | None  # toppra, copp: median of the polygon projection (part of planner_s)
    ratio_to_baseline: float | None  # solve_s / toppra's solve_s on the same row
    duration_s: float | None  # None when infeasible
    times_s: tuple[float, ...]


def problem(case: SuiteCase, system: str) -> tuple[System, float | None]:
    if system == "pair-F":
        if case.force_limit_n is None or case.force_limited_payload_kg is None:
            raise SystemExit(f"case {case.name} has no force limit; drop pair-F from --systems")
        return build_system("pair", case.force_limited_payload_kg), case.force_limit_n
    return build_system(system, case.payloads_kg[system]), None


Sample = tuple[float, float, float | None, float | None]  # dynamics, planner, duration, projection


def time_once(system: System, path: WorkpiecePath, planner: str, n: int,
              force_limit: float | None) -> Sample:
    """(dynamics, planner, duration, projection) [s]; duration None when infeasible,
    projection None unless the planner reports it (toppra)."""
    t0 = time.perf_counter()
    try:
        sol = solve(system, path, Bounds.for_system(system, force_limit), planner=planner, gridpoints=n)
    except InfeasibleError:
        return 0.0, time.perf_counter() - t0, None, None
    parts = sol.profile.info.get("timings", {})
    projection = parts.get("projection") if isinstance(parts, dict) else None
    return sol.timings["dynamics"], sol.timings["planner"], sol.duration, projection


def measure(case: SuiteCase, systems: Sequence[str], planners: Sequence[str],
            gridpoints: Sequence[int], repeats: int, verbose: bool) -> list[Row]:
    path = case.load_path()
    rows: list[Row] = []
    for name in systems:
        system, force_limit = problem(case, name)
        for p in planners:  # warm-up: imports, caches
            time_once(system, path, p, 20, force_limit)
        for n in gridpoints:
            samples: dict[str, list[Sample]] = {p: [] for p in planners}
            for rep in range(repeats):
                order = list(planners[rep % len(planners):]) + list(planners[:rep % len(planners)])
                for p in order:
                    samples[p].append(time_once(system, path, p, n, force_limit))
            med = {p: statistics.median(v[0] + v[1] for v in samples[p]) for p in planners}
            for p in planners:
                dyn = statistics.median(v[0] for v in samples[p])
                pl = statistics.median(v[1] for v in samples[p])
                proj = [v[3] for v in samples[p] if v[3] is not None]
                base = med.get(BASELINE)
                rows.append(Row(
                    system=name, payload_kg=system.payload, force_limit_n=force_limit,
                    gridpoints=n, planner=p, repeats=repeats, solve_s=med[p], dynamics_s=dyn,
                    planner_s=pl, projection_s=statistics.median(proj) if proj else None,
                    ratio_to_baseline=med[p] / base if base else None,
                    duration_s=samples[p][0][2], times_s=tuple(v[0] + v[1] for v in samples[p])))
            if verbose:
                print(f"  {name} N={n}: " + ", ".join(f"{p} {1e3 * med[p]:.1f} ms" for p in planners),
                      file=sys.stderr, flush=True)
    return rows


def table(rows: Sequence[Row]) -> str:
    head = (f"| system | N | planner | solve [ms] | dynamics [ms] | planner [ms] | "
            f"of which projection [ms] | ratio to {BASELINE} | duration [s] |")
    lines = [head, "|---|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        ratio = f"{r.ratio_to_baseline:.2f}" if r.ratio_to_baseline is not None else "-"
        dur = f"{r.duration_s:.5f}" if r.duration_s is not None else "infeasible"
        proj = f"{1e3 * r.projection_s:.1f}" if r.projection_s is not None else "-"
        lines.append(f"| {r.system} | {r.gridpoints} | {r.planner} | {1e3 * r.solve_s:.1f} | "
                     f"{1e3 * r.dynamics_s:.1f} | {1e3 * r.planner_s:.1f} | {proj} | {ratio} | {dur} |")
    return "\n".join(lines)


def side_by_side(rows: Sequence[Row]) -> str:
    """Planner-only medians [ms], one column per planner, one line per (system, N)."""
    planners = list(dict.fromkeys(r.planner for r in rows))
    cells = {(r.system, r.gridpoints, r.planner): r for r in rows}
    head = "| system | N | " + " | ".join(f"{p} planner [ms]" for p in planners) + " | projection [ms] |"
    lines = [head, "|---|---:|" + "---:|" * (len(planners) + 1)]
    for system, n in dict.fromkeys((r.system, r.gridpoints) for r in rows):
        mine = [cells[system, n, p] for p in planners]
        proj = next((r.projection_s for r in mine if r.projection_s is not None), None)
        lines.append(f"| {system} | {n} | " + " | ".join(f"{1e3 * r.planner_s:.2f}" for r in mine)
                     + (f" | {1e3 * proj:.2f} |" if proj is not None else " | - |"))
    return "\n".join(lines)


def _default_planners() -> str:
    import importlib.util

    return "ra,ni,toppra" + (",copp" if importlib.util.find_spec("copp_py") else "")


def save_plot(rows: Sequence[Row], out: str) -> None:
    """Log-log solve time against N, one panel per system, one line per planner (dotted: the
    dynamics setup alone, the same for every planner)."""
    from torus_bench.report.figures import new_figure, save_figure

    systems = list(dict.fromkeys(r.system for r in rows))
    planners = list(dict.fromkeys(r.planner for r in rows))
    fig = new_figure((4.2 * len(systems), 3.8))
    axes = fig.subplots(1, len(systems), squeeze=False, sharey=True)[0]
    for ax, name in zip(axes, systems, strict=True):
        for j, p in enumerate(planners):
            mine = [r for r in rows if r.system == name and r.planner == p]
            ax.loglog([r.gridpoints for r in mine], [r.solve_s for r in mine], "o-",
                      color=f"C{j}", label=p)
        dyn = [r for r in rows if r.system == name and r.planner == planners[0]]
        ax.loglog([r.gridpoints for r in dyn], [r.dynamics_s for r in dyn], ":", color="0.4",
                  label="dynamics setup")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("grid points N")
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel("solve time [s] (median)")
    axes[0].legend(fontsize=8)
    save_figure(fig, out, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gridpoints", default=None, help="comma-separated N (default 100,...,2000)")
    parser.add_argument("--repeats", type=int, default=None, help="timed solves per row (default 3)")
    parser.add_argument("--planners", default=_default_planners())
    parser.add_argument("--systems", default=",".join(SYSTEMS), help="left, right, pair, pair-F")
    parser.add_argument("--case", default="case1", help="case of the paper suite (default case1)")
    parser.add_argument("--quick", action="store_true", help="N in {100, 250}, 2 repeats")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--plot", default=None, metavar="FILE.png", help="log-log plot of time vs N")
    parser.add_argument("--save", default=None, metavar="FILE.json", help="also write the JSON here")
    args = parser.parse_args(argv)
    if args.gridpoints:
        gridpoints = tuple(int(v) for v in args.gridpoints.split(","))
    else:
        gridpoints = QUICK_GRIDPOINTS if args.quick else GRIDPOINTS
    repeats = args.repeats or (2 if args.quick else 3)
    planners = parse_planners(args.planners)
    systems = tuple(s.strip() for s in args.systems.split(",") if s.strip())
    for s in systems:
        if s not in ("left", "right", "pair", "pair-F"):
            parser.error(f"unknown system {s!r}; choose among left, right, pair, pair-F")
    case = load_suite("paper").case(args.case)
    machine = machine_info()
    t0 = time.perf_counter()
    rows = measure(case, systems, planners, gridpoints, repeats, verbose=not args.json)
    wall = time.perf_counter() - t0
    machine["loadavg_after"] = machine_info().get("loadavg")
    if args.plot:
        save_plot(rows, args.plot)
    record = {"case": case.name, "repeats": repeats, "machine": machine, "wall_time_s": wall,
              "rows": [asdict(r) for r in rows]}
    if args.save:
        from torus_bench.report.files import write_text_atomic

        write_text_atomic(args.save, json.dumps(record, indent=2) + "\n")
    if args.json:
        json.dump(record, sys.stdout, indent=2)
        print()
        return 0
    m = machine
    print(f"case {case.name}, median of {repeats} (planners interleaved), solve = dynamics + planner; "
          f"{m.get('cpu')}, {m.get('nproc')} CPUs, Python {m.get('python')}, load "
          f"{m.get('loadavg')} -> {m.get('loadavg_after')}; {wall:.0f} s")
    print(table(rows))
    print()
    print("planner alone (median; toppra and copp include the projection):")
    print(side_by_side(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())

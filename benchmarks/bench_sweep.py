"""Sweep throughput: the same tasks in a plain loop, on Dask with 1 worker and with 2 workers.

    python benchmarks/bench_sweep.py [--cells 3] [--gridpoints 100] [--repeats 2] [--json]

Tasks: max_payload of left, pair and pair with the 200 N grip bound along 0.2 m moves
(horizontal and vertical) centred on `cells` x 2 cells of the workspace (the `[lines]` family
of a sweep), plus as many tiny tasks (a path out of reach: the task is the path check alone,
so its time is mostly Dask's per-task overhead). Every task is run by `studies.sweep.run_task`,
the rows of all three runs are checked to be equal, and each mode's workers are warmed up
first (imports, systems built), so the times are the steady state; cluster start-up is
reported apart. Prints tasks per second and the ratios side by side.

BLAS runs on one thread here, as in every Dask worker (the nanny sets OMP_NUM_THREADS=1): the
loop and the workers then compute the same numbers to the last bit, and the loop is the fair
one-process reference (at a payload's feasibility threshold a multi-threaded BLAS moves a
duration by up to ~1e-8 s).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from torus_bench.paths.files import path_to_toml  # noqa: E402
from torus_bench.paths.lines import GridRange, line_family  # noqa: E402
from torus_bench.studies.sweep import SweepTask, open_client, run_sweep, run_task  # noqa: E402


def make_tasks(cells: int, gridpoints: int, folder: str) -> tuple[list[SweepTask], list[SweepTask]]:
    lines = line_family(GridRange(-0.3, 0.3, cells), GridRange(0.4, 0.8, 2), [0.0, math.pi / 2], 0.2)
    real, tiny = [], []
    for k, line in enumerate(lines):
        path = line.path()
        file = os.path.join(folder, f"{path.name}.toml")
        text = path_to_toml(path)
        for system, force in (("left", None), ("pair", None), ("pair", 200.0)):
            real.append(SweepTask("max_payload", path.name, file, text, system, force, None, "ra",
                                  gridpoints, 0.01, line))
        far = line_family(GridRange(0.0, 0.0, 1), GridRange(3.0 + k, 3.0 + k, 1), [0.0], 0.2)[0]
        far_path = far.path()
        for system in ("left", "pair", "right"):
            tiny.append(SweepTask("max_payload", far_path.name, file, path_to_toml(far_path), system,
                                  None, None, "ra", gridpoints, 0.01, far))
    return real, tiny


def _warm() -> int:
    from torus_bench.studies.sweep import _system

    for name in ("left", "right", "pair"):
        _system(name)
    return os.getpid()


def time_loop(tasks: list[SweepTask]) -> tuple[float, list[dict]]:
    _warm()
    rows: list[dict] = []
    t0 = time.perf_counter()
    for t in tasks:
        rows.append(run_task(t))
    return time.perf_counter() - t0, rows


def time_dask(tasks: list[SweepTask], workers: int) -> tuple[float, float, list[dict]]:
    t0 = time.perf_counter()
    with open_client(workers) as client:
        client.run(_warm)
        startup = time.perf_counter() - t0
        rows: list[dict] = []
        t1 = time.perf_counter()
        run_sweep(tasks, client, on_row=rows.append)
        return time.perf_counter() - t1, startup, rows


def _same(a: list[dict], b: list[dict]) -> bool:
    """Same rows: status and max payload exactly, duration to 1e-5 relative. The duration at the
    maximum payload is ill-conditioned (the motion nearly stalls there): last-bit differences
    of the arithmetic (memory alignment, the order tasks ran in a process) move it by up to
    ~1e-6 relative; at a payload below the threshold durations agree to ~1e-16."""
    ref = {r["task_id"]: r for r in a}

    def close(x: float | None, y: float | None) -> bool:
        return (x is None and y is None) or (x is not None and y is not None
                                             and abs(x - y) <= 1e-5 * max(1.0, abs(x)))

    return len(a) == len(b) and all(
        ref[r["task_id"]]["status"] == r["status"]
        and ref[r["task_id"]]["max_payload"] == r["max_payload"]
        and close(ref[r["task_id"]]["duration"], r["duration"]) for r in b)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=3, help="cells in x (times 2 in z)")
    ap.add_argument("--gridpoints", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        real, tiny = make_tasks(args.cells, args.gridpoints, folder)
    results = []
    for label, tasks in (("max_payload", real), ("tiny (path check)", tiny)):
        times: dict[str, list[float]] = {"loop": [], "dask-1": [], "dask-2": []}
        startup: dict[str, list[float]] = {"dask-1": [], "dask-2": []}
        for _ in range(args.repeats):
            t, ref = time_loop(tasks)
            times["loop"].append(t)
            for n in (1, 2):
                t, s, rows = time_dask(tasks, n)
                assert _same(ref, rows), f"rows differ between the loop and dask-{n}"
                times[f"dask-{n}"].append(t)
                startup[f"dask-{n}"].append(s)
        med = {k: float(np.median(v)) for k, v in times.items()}
        results.append({"tasks": label, "count": len(tasks), "gridpoints": args.gridpoints,
                        "seconds": med, "tasks_per_s": {k: len(tasks) / v for k, v in med.items()},
                        "startup_s": {k: float(np.median(v)) for k, v in startup.items()},
                        "dask1_over_loop": med["dask-1"] / med["loop"],
                        "speedup_2_workers": med["loop"] / med["dask-2"],
                        "overhead_per_task_ms": 1e3 * (med["dask-1"] - med["loop"]) / len(tasks)})
    machine = {"cpus": os.cpu_count(), "python": platform.python_version(),
               "load_1min": os.getloadavg()[0]}
    if args.json:
        print(json.dumps({"machine": machine, "results": results}, indent=2))
        return 0
    print(f"machine: {machine['cpus']} CPUs, Python {machine['python']}, 1-min load "
          f"{machine['load_1min']:.1f}; median of {args.repeats}")
    print(f"{'tasks':<20} {'n':>4} {'loop':>12} {'dask 1 w':>12} {'dask 2 w':>12} "
          f"{'1w/loop':>8} {'loop/2w':>8} {'ovh/task':>9} {'start 1w, 2w':>14}")
    for r in results:
        tps = r["tasks_per_s"]
        print(f"{r['tasks']:<20} {r['count']:>4} {tps['loop']:>8.2f} t/s {tps['dask-1']:>8.2f} t/s "
              f"{tps['dask-2']:>8.2f} t/s {r['dask1_over_loop']:>8.2f} {r['speedup_2_workers']:>8.2f} "
              f"{r['overhead_per_task_ms']:>6.1f} ms {r['startup_s']['dask-1']:>6.1f}, "
              f"{r['startup_s']['dask-2']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""`torus-bench sweep SPEC.toml [--out DIR]`: a study over every combination a spec names, on Dask.

Files in DIR (default runs/<the spec's name>): results.parquet (one row per task),
rows/<task_id>.json (each written the moment its task ends), paths/ (the generated `[lines]`
family, or a spatial spec's `[random]` paths), sweep.json (spec, versions, counts), map.png
(a max_payload `[lines]` sweep).
Re-running the same command skips the tasks that have a row. With `--json` one summary
object: tasks, done, skipped, failed, elapsed, out, ...
Exit status 0 (error rows are results, counted in `failed`), 1 bad input or no cluster.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from torus_bench.cli.exits import EXIT_OK
from torus_bench.cli.options import integer, workers_cost
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.errors import OutputError
from torus_bench.provenance import versions
from torus_bench.report.files import json_safe
from torus_bench.report.sweep import (
    SweepWriter,
    write_generated_paths,
    write_line_map,
    write_spatial_paths,
)
from torus_bench.studies.sweep import MAX_WORKERS, SweepRun, load_spec, open_client, run_sweep


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="run a study over paths x systems x bounds on Dask (resumable)",
        description="Run max_payload, plan or compare over every combination of paths (files, "
                    "globs, or a generated [lines] family), systems, force limits and payloads "
                    "named by a TOML spec, on an embedded Dask cluster (one worker per core) or "
                    "an existing one (--scheduler). Each finished task is written at once; a "
                    "re-run of the same command skips the tasks already done.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="sweep spec (TOML; see the README, 'Sweeps')")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (created; default: runs/<the spec's name>, so that the "
                        "same command resumes)")
    p.add_argument("--workers", type=integer(lo=1, hi=MAX_WORKERS, cost=workers_cost()),
                   default=None, metavar="N",
                   help="worker processes of the embedded cluster (default: one per core; at most "
                        f"{MAX_WORKERS})")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (its workers "
                        "need torus-bench installed)")
    p.add_argument("--retry-errors", action="store_true",
                   help="run again the tasks whose row is an error (default: skip every done task)")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the Dask dashboard (embedded cluster) and print its link on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    spec = load_spec(args.spec)
    out = args.out
    if out is None:
        if Path(spec.name).name != spec.name or spec.name in (".", ".."):
            raise OutputError(f"the spec's name {spec.name!r} is not a folder name: give --out DIR")
        out = str(Path("runs") / spec.name)
    files = write_generated_paths(spec.generated_paths(), out) if spec.lines else []
    randoms = (write_spatial_paths(spec.generated_spatial_paths(), out) if spec.random_count
               else [])
    tasks = spec.tasks(files, randoms)
    meta = {"spec": spec.as_dict(), "versions": versions()}
    writer = SweepWriter(out, [t.task_id for t in tasks], metadata=meta)
    done = writer.done(retry_errors=args.retry_errors)
    progress = progress_bar("sweep", args.quiet)
    for name in ("distributed", "bokeh", "tornado"):  # their INFO lines are not our progress
        logging.getLogger(name).setLevel(logging.ERROR)
    if all(t.task_id in done for t in tasks):  # nothing to run: no cluster to start
        run = SweepRun(tasks=len(tasks), skipped=len(tasks))
    else:
        if args.scheduler is None:  # the embedded workers share this machine's cache
            compile_planners(args.quiet)
        with open_client(args.workers, args.scheduler, dashboard=args.dashboard) as client:
            if args.dashboard:
                print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
            try:
                run = run_sweep(tasks, client, on_row=writer.add, done=done, progress=progress)
            finally:
                writer.flush()  # interrupted: what finished is in results.parquet too
    rows = [writer.rows[t.task_id] for t in tasks if t.task_id in writer.rows]
    summary = {**run.as_dict(), "out": str(writer.out), "results": str(writer.results_file),
               "rows": len(rows), "errors_total": sum(r["status"] == "error" for r in rows)}
    map_file = write_line_map(rows, writer.out, title=f"{spec.name}: maximum payload along "
                              f"short moves, planner {spec.planner}, N = {spec.gridpoints}")
    summary["map"] = str(map_file) if map_file else None
    writer.close(summary)
    if args.json:
        json.dump(json_safe(summary), sys.stdout, indent=2, allow_nan=False)
        print()
    else:
        print(f"{spec.name}: {run.tasks} tasks, {run.done} run now ({run.failed} errors), "
              f"{run.skipped} done before; {run.elapsed:.1f} s on {run.workers} workers")
        print(f"  results  {writer.results_file} ({len(rows)} rows)")
        if map_file:
            print(f"  map      {map_file}")
    return EXIT_OK

"""`torus-bench compile [--groups G,...] [--serial] [--json]`: the planners' numba kernels,
compiled ahead of time into numba's on-disk cache, so that no later run waits for them.

The README's setup commands end with it: a fresh install compiles every group once (two
processes below a load of one per core; planning/warmup.py), and every run after it loads its
kernels in ~0.5 s. Without it, each run compiles the groups it reaches on its first call and
says so (cli/progress.compile_planners). Run again, it compiles nothing and says the kernels
are cached; after an edit of a kernel's source (or a numba upgrade) it compiles what changed.
Exit 1 when the cache could not be written (numba then compiles in every process again).
"""

from __future__ import annotations

import argparse
import sys
import time

from torus_bench.cli.exits import EXIT_BAD_INPUT, EXIT_OK
from torus_bench.cli.output import print_json
from torus_bench.cli.progress import ProgressBar
from torus_bench.planning import warmup
from torus_bench.planning.warmup import ALL_GROUPS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compile", help="compile the planners' numba kernels ahead of time (once after an "
                        "install; later runs load them)",
        description="Compile the planners' numba kernels into numba's on-disk cache now, so "
                    "that the first plan, validation or test run does not wait for them. "
                    f"Kernel groups: {', '.join(ALL_GROUPS)}. Already cached groups are loaded, "
                    "not compiled again.",
    )
    p.add_argument("--groups", type=_group_list, default=ALL_GROUPS, metavar="G,...",
                   help=f"comma-separated kernel groups (default: all, {','.join(ALL_GROUPS)})")
    p.add_argument("--serial", action="store_true",
                   help="compile in this process only (default: a second process takes half "
                        "the work when the load is below one per core)")
    p.add_argument("--json", action="store_true", help="print JSON instead of lines")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(handler=_run)


def _group_list(text: str) -> tuple[str, ...]:
    groups = tuple(dict.fromkeys(g.strip() for g in text.split(",") if g.strip()))
    unknown = [g for g in groups if g not in ALL_GROUPS]
    if unknown or not groups:
        what = f"unknown kernel group {unknown[0]!r}" if unknown else "no kernel group given"
        raise argparse.ArgumentTypeError(f"{what} (choose from {', '.join(ALL_GROUPS)})")
    return groups


def _run(args: argparse.Namespace) -> int:
    groups: tuple[str, ...] = args.groups
    cold = [g for g in groups if not warmup.kernels_cached((g,))]
    warm = [g for g in groups if g not in cold]
    bar = None if args.quiet or args.json else ProgressBar("torus-bench compile")
    t0 = time.perf_counter()
    if cold:
        warmup.compile_kernels(bar, groups, parallel=False if args.serial else None, ahead=True)
    else:
        warmup.compile_here(groups)  # loads them: proves the cache is readable
    seconds = time.perf_counter() - t0
    uncached = [g for g in groups if not warmup.kernels_cached((g,))]
    folders = warmup.cache_folders(groups)
    if args.json:
        print_json({"groups": list(groups), "compiled": cold, "cached_before": warm,
                    "not_cached": uncached, "seconds": seconds, "cache_folders": folders,
                    "numba": warmup.numba_version()})
    elif not uncached:
        parts = ([f"compiled {', '.join(cold)} in {seconds:.1f} s"] if cold else []) + (
            [f"{', '.join(warm)} already cached" + ("" if cold else f", loaded in {seconds:.1f} s")]
            if warm else [])
        print(f"numba kernels: {'; '.join(parts)} (cache: {', '.join(folders)})")
    if uncached:
        print(f"torus-bench compile: error: numba could not cache the kernel groups "
              f"{', '.join(uncached)} (cache: {', '.join(folders)}; is it writable? "
              f"NUMBA_CACHE_DIR chooses another folder)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK

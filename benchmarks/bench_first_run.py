"""The first run after a fresh install (issue 23): what a user waits for while the planners'
numba kernels compile, per subcommand, with the cache removed.

    PYTHONPATH=. python benchmarks/bench_first_run.py
        [--runs plan-panda,plan-panda-pair,plan-pair,validate,compile]
        [--serial]

Each run is the CLI in a fresh process with NUMBA_CACHE_DIR pointing to an empty folder (so
nothing is deleted, and model/ and planning/ kernels alike are cold), then the same command
again on the filled cache. Printed per run: the kernel groups it compiled, the compile time the
CLI reports (`compiled the planners in X s`: wall, what the user waits for), the process's CPU
(its own and its children's: the second compiling process), the whole command's wall, cold and
warm, and the load average. Goal: compile <= 10 s. Ratios to nothing: the machine is shared,
so read the CPU seconds (load inflates the wall) and the load printed beside them.

`--serial`: one process (warmup.compile_kernels(parallel=False)), for the CPU of the groups
without the second process's imports.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATHS = ROOT / "validation" / "paths"
RUNS = {
    "plan-panda": ["plan", str(PATHS / "spatial" / "panda_wave.toml"), "--system", "panda",
                   "--payload", "2", "--json"],
    "plan-left": ["plan", str(PATHS / "case1.toml"), "--system", "left", "--payload", "2", "--json"],
    "plan-pair": ["plan", str(PATHS / "case1.toml"), "--system", "pair", "--payload", "9.0718474",
                  "--force-limit", "200", "--json"],
    "plan-panda-pair": ["plan", str(PATHS / "spatial" / "lift.toml"), "--system", "panda-pair",
                        "--payload", "20", "--json"],
    "validate": ["validate", "--suite", "paper", "--json", "--no-record", "--no-figures"],
    # ahead of time, as the README's setup commands do: every group (then no run compiles)
    "compile": ["compile"],
}
SERIAL = ("from torus_bench.planning import warmup; import functools; "
          "warmup.compile_kernels = functools.partial(warmup.compile_kernels, parallel=False); ")


def run(argv: list[str], cache: str, serial: bool, out: str) -> tuple[float, float, float | None, str]:
    """(wall, CPU incl. children, the compile seconds the CLI reported or None, its groups)."""
    argv = [*argv, "--out", out] if argv[0] == "validate" else argv
    code = ("import sys; " + (SERIAL if serial else "")
            + "from torus_bench.cli.main import main; sys.exit(main(sys.argv[1:]))")
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT),
           "TORUS_BENCH_ROOT": str(ROOT)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                         env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode not in (0, 2):
        raise RuntimeError(f"{argv}: exit {res.returncode}\n{res.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    took = re.search(r"compiled the planners in ([0-9.]+) s", res.stderr)
    groups = re.search(r"once after an install: ([a-z, ]+) \(", res.stderr)
    return wall, cpu, float(took.group(1)) if took else None, groups.group(1) if groups else "-"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="plan-panda,plan-panda-pair,plan-pair,validate")
    ap.add_argument("--serial", action="store_true")
    args = ap.parse_args(argv)
    print(f"{'run':11s} {'groups':28s} {'compile [s]':>11s} {'CPU [s]':>8s} {'wall [s]':>9s} "
          f"{'warm wall':>10s} {'warm CPU':>9s} {'load':>5s}  goal compile <= 10 s")
    for name in args.runs.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            cache, out = str(Path(tmp) / "numba"), str(Path(tmp) / "out")
            load = os.getloadavg()[0]
            wall, cpu, took, groups = run(RUNS[name], cache, args.serial, out)
            warm_wall, warm_cpu, _, _ = run(RUNS[name], cache, args.serial, out + "2")
        met = "met" if took is not None and took <= 10.0 else "not met"
        print(f"{name:11s} {groups:28s} {took or 0.0:11.1f} {cpu:8.1f} {wall:9.1f} "
              f"{warm_wall:10.1f} {warm_cpu:9.1f} {load:5.1f}  {met}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A sweep on an existing Dask cluster whose worker runs several threads gives the rows of the
embedded one-process run, to the last bit (on main a 4-thread worker gave 15 to 17 of 54 rows
wrong: tasks shared one system per process and set its payload in place).

The scheduler and the worker are real `dask scheduler` / `dask worker --nthreads 4` processes on
127.0.0.1, started here and stopped (process groups killed) whatever happens."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from torus_bench.report.sweep import read_results  # noqa: E402

# BLAS on one thread in every process, as a Dask nanny sets it (tests/studies/test_sweep.py)
ONE_THREAD = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
START_TIMEOUT_S = 120.0  # generous: two cold interpreters importing dask on a loaded machine

# 0.2 m moves on a 3 x 2 grid, one direction: 6 lines x (left, pair, pair at 200 N) = 18 tasks
SPEC = """\
    name = "threads"
    study = "max_payload"
    systems = ["left", "pair"]
    force_limits = [200.0]
    gridpoints = 60
    tol_kg = 0.05

    [lines]
    x = [-0.3, 0.3, 3]
    z = [0.5, 0.9, 2]
    directions = [0.0]
    angle_unit = "deg"
    length = 0.2
    """
SAME = ("status", "feasible", "max_payload", "duration", "limiting_s", "limiting_bounds",
        "static_capacity", "error")


def _popen(args: list[str], log: Path) -> subprocess.Popen:
    with log.open("w") as sink:  # the child keeps its own copy of the descriptor
        return subprocess.Popen([sys.executable, "-m", *args], stdout=sink, stderr=subprocess.STDOUT,
                                env=ONE_THREAD, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=20)


@pytest.fixture
def threaded_cluster(tmp_path: Path):
    """tcp address of a scheduler with one 4-thread worker, both on loopback."""
    from distributed import Client

    file = tmp_path / "scheduler.json"
    procs = [_popen(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(file)], tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not file.is_file() or not file.read_text().strip():
            assert time.monotonic() < deadline, (tmp_path / "scheduler.log").read_text()
            assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        procs.append(_popen(["distributed.cli.dask_worker", address, "--nthreads", "4", "--nworkers",
                             "1", "--host", "127.0.0.1", "--no-dashboard"], tmp_path / "worker.log"))
        with Client(address, timeout=START_TIMEOUT_S) as client:
            client.wait_for_workers(1, timeout=START_TIMEOUT_S)
            threads = sum(w["nthreads"] for w in client.scheduler_info()["workers"].values())
        assert threads == 4
        yield address
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _sweep(spec: Path, out: Path, *extra: str) -> dict[str, dict]:
    p = subprocess.run([sys.executable, "-m", "torus_bench", "sweep", str(spec), "--out", str(out),
                        "--json", "--quiet", *extra], capture_output=True, text=True, timeout=900,
                       env=ONE_THREAD)
    assert p.returncode == 0, p.stderr
    return {row["task_id"]: row for row in read_results(out / "results.parquet")}


def _equal(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b if not hasattr(a, "tolist") else a.tolist() == b.tolist()  # type: ignore[union-attr]


def test_a_four_thread_worker_gives_the_rows_of_one_process(threaded_cluster: str,
                                                            tmp_path: Path) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(textwrap.dedent(SPEC))
    local = _sweep(spec, tmp_path / "local", "--workers", "1")
    threaded = _sweep(spec, tmp_path / "threaded", "--scheduler", threaded_cluster)
    assert len(local) == 18 and set(threaded) == set(local)
    assert all(row["status"] == "ok" for row in local.values())
    differ = [(tid, col, local[tid][col], threaded[tid][col]) for tid in local for col in SAME
              if not _equal(local[tid][col], threaded[tid][col])]
    assert not differ, differ
    workers = {row["worker"] for row in threaded.values()}
    assert len(workers) == 1  # one process: the 4 threads shared it

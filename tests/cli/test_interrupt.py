"""Ctrl-C of the long subcommands (issue 20, item 5): SIGINT to the whole process group, as a
terminal sends it, at several moments (during the imports, while the Dask cluster starts, in the
middle of the work) gives ONE line `torus-bench X: interrupted` (besides progress lines), exit
130 within a bounded time, no process left behind (the sweep's worker processes included) and
no half-written file.

Time-outs are generous (a loaded 2-core machine) and only count after the planners' numba
kernels are compiled: the module fixture plans and searches once in a subprocess first.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
EXIT_S = 60.0  # from the SIGINT to the exit; measured 0.1-8 s at load 8 (a cluster mid-start)
START_S = 300.0  # from the start to the moment of the signal (imports, a cluster's start)
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}

SPEC = textwrap.dedent("""\
    name = "interrupt"
    study = "max_payload"
    systems = ["left", "pair"]
    force_limits = [200.0]
    gridpoints = 60
    tol_kg = 0.05

    [lines]
    x = [-0.1, 0.1, 3]
    z = [0.6, 0.8, 2]
    directions = [0.0, 90.0]
    angle_unit = "deg"
    length = 0.15
    """)


@pytest.fixture(scope="module")
def compiled() -> None:
    """Compile (or load) the kernels once, so that no time bound below pays for it."""
    for argv in (("plan", "validation/paths/case1.toml", "--system", "pair", "--payload", "10",
                  "--gridpoints", "60", "--json"),
                 ("payload", "validation/paths/case1.toml", "--system", "left", "--gridpoints", "40",
                  "--quiet", "--json")):
        proc = subprocess.run([sys.executable, "-m", "torus_bench", *argv], capture_output=True,
                              text=True, timeout=900, cwd=ROOT, env=ENV)
        assert proc.returncode in (0, 2), proc.stderr[-2000:]


class Run:
    """The CLI in its own process group, stderr read line by line as it comes."""

    def __init__(self, argv: list[str], cwd: Path) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "torus_bench", *argv], cwd=cwd, env=ENV,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True)
        self.t0 = time.monotonic()
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        self.seen: set[int] = set()  # every descendant pid seen while it ran

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def descendants(self) -> list[int]:
        try:
            kids = [p.pid for p in psutil.Process(self.proc.pid).children(recursive=True)]
        except psutil.Error:
            return []
        self.seen.update(kids)
        return kids

    def wait_for(self, ready: Callable[[], bool], what: str) -> None:
        while not ready():
            self.descendants()
            assert self.proc.poll() is None, (f"ended before {what}", self.lines[-20:])
            assert time.monotonic() - self.t0 < START_S, f"no {what} within {START_S} s"
            time.sleep(0.02)

    def interrupt(self, group: bool = True) -> tuple[int, float]:
        """SIGINT to the process group (a terminal's Ctrl-C), or to the CLI's process alone
        (`kill -INT PID`): (exit status, seconds to exit)."""
        self.descendants()
        t = time.monotonic()
        if group:
            os.killpg(self.proc.pid, signal.SIGINT)
        else:
            os.kill(self.proc.pid, signal.SIGINT)
        try:
            status = self.proc.wait(timeout=EXIT_S)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            pytest.fail(f"still running {EXIT_S} s after SIGINT: {self.lines[-20:]}")
        self.reader.join(timeout=10)
        return status, time.monotonic() - t


def _alive(pids: set[int]) -> list[int]:
    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            continue
    return out


def _check(run: Run, command: str, status: int, out: Path | None) -> None:
    assert status == 130, (status, run.lines[-30:])
    # the one line, last; before it only progress (bars, and reproduce's search steps)
    assert run.lines and run.lines[-1] == f"torus-bench {command}: interrupted", run.lines[-30:]
    assert sum("interrupted" in ln for ln in run.lines) == 1, run.lines[-30:]
    noise = [ln for ln in run.lines if any(w in ln for w in ("Traceback", "Error", "WARNING",
                                                               "Exception", "distributed"))]
    assert noise == [], noise[:10]
    deadline = time.monotonic() + 15  # the workers watch their parent; give them a moment
    while _alive(run.seen) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _alive(run.seen) == [], "processes left behind"
    if out is not None and out.exists():
        half = [p for p in out.rglob("*") if p.name.startswith(".") and ".tmp" in p.name]
        assert half == [], half  # atomic writes: never a temp file left
        if (out / "results.parquet").exists():
            from torus_bench.report.sweep import read_results

            read_results(out / "results.parquet")  # whole, readable


def _importing(run: Run) -> bool:
    """Inside torus_bench's imports: numpy's core is loaded (cli/main.py imports none itself;
    its parser's modules do, in main()), not yet in the interpreter's own start (a SIGINT
    there is Python's "Fatal Python error: init_import_site", out of any program's reach)."""
    try:
        return "_multiarray_umath" in Path(f"/proc/{run.proc.pid}/maps").read_text()
    except OSError:
        return False


def _working(run: Run) -> bool:
    return bool(run.lines)  # the first progress line: the work has begun


def _cluster_starting(run: Run) -> bool:
    """A Dask worker process exists, and no task has been reported yet."""
    kids = run.descendants()
    workers = 0
    for pid in kids:
        try:
            workers += "spawn_main" in " ".join(psutil.Process(pid).cmdline())
        except psutil.Error:
            continue
    return workers > 0


def _row_written(out: Path) -> Callable[[Run], bool]:
    return lambda run: any(not f.name.startswith(".") for f in (out / "rows").glob("*.json")) \
        if (out / "rows").is_dir() else False


@pytest.mark.parametrize("moment", ["importing", "cluster-starting", "working", "working-pid"])
def test_sweep_interrupted(moment: str, compiled: None, tmp_path: Path) -> None:
    """working-pid: SIGINT to the CLI alone; its workers never see it and must be closed."""
    pytest.importorskip("distributed")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    run = Run(["sweep", str(spec), "--out", str(out), "--workers", "2"], tmp_path)
    ready = {"importing": _importing, "cluster-starting": _cluster_starting,
             "working": _row_written(out), "working-pid": _row_written(out)}[moment]
    run.wait_for(lambda: ready(run), moment)
    if moment != "importing":
        assert _cluster_starting(run), "no worker process to leave behind: the test proves nothing"
    status, seconds = run.interrupt(group=moment != "working-pid")
    _check(run, "sweep", status, out)


CASES = {
    "validate": ["validate", "--no-record", "--no-control", "--out", "OUT"],
    # the whole table (minutes): --quick could end before a signal sent at its first line lands
    "reproduce": ["reproduce", "--out", "OUT"],
    "map": ["map", "--system", "pair", "--x=-0.8:0.8:60", "--z=0:1.2:40", "--out", "OUT"],
}


@pytest.mark.parametrize("moment", ["importing", "working"])
@pytest.mark.parametrize("command", sorted(CASES))
def test_single_process_commands_interrupted(command: str, moment: str, compiled: None,
                                             tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = [str(out) if a == "OUT" else a for a in CASES[command]]
    run = Run(argv, tmp_path)
    ready = _importing if moment == "importing" else _working
    run.wait_for(lambda: ready(run), moment)
    status, _ = run.interrupt()
    _check(run, command, status, out)


def _raise_wrapped(args: object) -> int:
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:  # as a C extension's init does when Ctrl-C hits it
        raise ImportError("initialization failed") from exc


def test_an_interrupted_import_is_an_interrupt(monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C during `import mujoco` surfaces as "ImportError: initialization failed" from a
    KeyboardInterrupt: still the one line and 130; a plain ImportError stays an error."""
    from torus_bench.cli import models
    from torus_bench.cli.main import main

    monkeypatch.setattr(models, "_run", _raise_wrapped)
    assert main(["models"]) == 130
    assert capsys.readouterr().err == "torus-bench models: interrupted\n"

    def plain(args: object) -> int:
        raise ImportError("no such module")

    monkeypatch.setattr(models, "_run", plain)
    with pytest.raises(ImportError):
        main(["models"])

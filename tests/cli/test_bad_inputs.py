"""Bad inputs (issue 12, item 5): each gives one line and exit 1, or an answer (exit 2 with the
reason), within seconds, and no traceback. The same table is docs/bad_inputs.md: the test
compares every message with the doc's row, and `python tests/cli/test_bad_inputs.py` rewrites
the doc from the actual messages.

Cases that hung or crashed before (or could hang the test process: a FIFO) run as subprocesses
with a time bound; the rest call `torus_bench.cli.main.main` in-process (cheaper on CI).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "bad_inputs.md"
CASE1 = "validation/paths/case1.toml"
# A hang guard: subprocess startup + imports took 3-8 s on the loaded 2-core VM (the work is
# < 1 s); the numba kernels are compiled before any test (tests/conftest.py), never in here.
TIME_LIMIT_S = 60.0
BEGIN, END = "<!-- begin table: tests/cli/test_bad_inputs.py -->", "<!-- end table -->"


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]
    exit: int
    names: str  # the message must contain this (the option or the value)
    subprocess: bool = False


PLAN = ("plan", CASE1, "--system", "pair", "--payload", "1")
PAY = ("payload", CASE1, "--system", "left", "--quiet")
OPT = ("optimize", CASE1, "--system", "left", "--payload", "1", "--quiet")

CASES: tuple[Case, ...] = (
    # hung, crashed or answered wrongly before
    Case("payload-1e308", ("plan", CASE1, "--system", "pair", "--payload", "1e308"), 1, "1e+308", True),
    Case("payload-1e5", ("plan", CASE1, "--system", "pair", "--payload", "1e5", "--json"), 2,
         "start pose cannot be held", True),
    Case("gridpoints-3e6", (*PLAN, "--gridpoints", "3000000"), 1, "--gridpoints", True),
    Case("validate-out-proc", ("validate", "--out", "/proc/nope"), 1, "/proc/nope", True),
    Case("path-fifo", ("plan", "<tmp>/fifo.toml", "--system", "pair", "--payload", "1"), 1,
         "not a regular file", True),
    Case("start-speed-1e308", (*PLAN, "--start-speed", "1e308"), 1, "start speed", True),
    Case("payload-gridpoints-0", (*PAY, "--gridpoints", "0"), 1, "--gridpoints", True),
    Case("joint-speed-tiny", (*PLAN, "--joint-velocity-limit", "1e-300"), 1, "1e-300", True),
    # plan
    Case("plan-payload-neg", (*PLAN[:4], "--payload", "-1"), 1, "--payload"),
    Case("plan-payload-nan", (*PLAN[:4], "--payload", "nan"), 1, "--payload"),
    Case("plan-payload-text", (*PLAN[:4], "--payload", "abc"), 1, "--payload"),
    Case("plan-gridpoints-2", (*PLAN, "--gridpoints", "2"), 1, "--gridpoints"),
    Case("plan-gridpoints-float", (*PLAN, "--gridpoints", "1.5"), 1, "--gridpoints"),
    Case("plan-gravity-huge", (*PLAN, "--gravity", "1e308"), 1, "--gravity"),
    Case("plan-gravity-nan", (*PLAN, "--gravity", "nan"), 1, "--gravity"),
    Case("plan-force-tiny", (*PLAN, "--force-limit", "1e-300"), 1, "force limit 1e-300"),
    Case("plan-force-zero", (*PLAN, "--force-limit", "0"), 1, "force_limit"),
    Case("plan-torque-huge", (*PLAN, "--torque-limits", ",".join(["1e308"] * 6)), 1, "1e+308"),
    Case("plan-torque-count", (*PLAN, "--torque-limits", "1,2"), 1, "2 torque limits"),
    Case("plan-accel-tiny", (*PLAN, "--joint-acceleration-limit", "1e-300"), 1, "acceleration"),
    Case("plan-speed-huge", (*PLAN, "--joint-velocity-limit", "1e308"), 1, "1e+308"),
    Case("plan-noload-huge", (*PLAN, "--motor-model", "linear", "--no-load-speed", "1e308"), 1,
         "no-load speed"),
    Case("plan-noload-tiny", (*PLAN, "--motor-model", "linear", "--no-load-speed", "1e-300"), 1,
         "no-load speed"),
    Case("plan-end-speed-inf", (*PLAN, "--end-speed", "inf"), 1, "end speed"),
    Case("plan-planner", (*PLAN, "--planner", "zz"), 1, "'zz'"),
    Case("plan-missing", ("plan", "/nope.toml", "--system", "pair", "--payload", "1"), 1, "/nope.toml"),
    Case("plan-folder", ("plan", "<tmp>/dir", "--system", "pair", "--payload", "1"), 1, "folder"),
    Case("plan-binary", ("plan", "<tmp>/binary.toml", "--system", "pair", "--payload", "1"), 1, "UTF-8"),
    Case("plan-empty", ("plan", "<tmp>/empty.toml", "--system", "pair", "--payload", "1"), 1, "'name'"),
    # a system file that is not there (a typo) ended in a FileNotFoundError traceback
    Case("plan-system-file-missing", ("plan", "validation/paths/spatial/panda_reach.toml", "--system",
                                      "<tmp>/nope.toml", "--payload", "1"), 1, "nope.toml: no such file"),
    Case("path-system-file-folder", ("path", "validation/paths/spatial/panda_reach.toml", "--system",
                                     "<tmp>/dir.toml"), 1, "is a folder"),
    # payload
    Case("payload-tol-inf", (*PAY, "--tol", "inf"), 1, "--tol"),
    Case("payload-tol-huge", (*PAY, "--tol", "1e308"), 1, "--tol"),
    Case("payload-tol-tiny", (*PAY, "--tol", "1e-300"), 1, "--tol"),
    Case("payload-gridpoints-neg", (*PAY, "--gridpoints", "-1"), 1, "--gridpoints"),
    Case("payload-gridpoints-huge", (*PAY, "--gridpoints", "3000000"), 1, "--gridpoints"),
    Case("payload-start-speed", (*PAY, "--start-speed", "1e308"), 1, "start speed"),
    # optimize
    Case("optimize-gridpoints-neg", (*OPT, "--gridpoints", "-1"), 1, "--gridpoints"),
    Case("optimize-budget-huge", (*OPT, "--budget", "3000000"), 1, "--budget"),
    Case("optimize-budget-zero", (*OPT, "--budget", "0"), 1, "--budget"),
    Case("optimize-payload-huge", ("optimize", CASE1, "--payload", "1e308", "--quiet"), 1, "--payload"),
    Case("optimize-method", (*OPT, "--method", "zz"), 1, "'zz'"),
    # compare, reproduce
    Case("compare-gridpoints-huge", ("compare", "--quiet", "--gridpoints", "3000000"), 1, "--gridpoints"),
    Case("compare-repeats-huge", ("compare", "--quiet", "--repeats", "3000000"), 1, "--repeats"),
    Case("compare-repeats-zero", ("compare", "--quiet", "--repeats", "0"), 1, "--repeats"),
    Case("compare-tolerance-nan", ("compare", "--quiet", "--tolerance", "nan"), 1, "tolerance"),
    Case("compare-planners-empty", ("compare", "--quiet", "--planners", ""), 1, "--planners"),
    Case("compare-suite-folder", ("compare", "--quiet", "--suite", "<tmp>/dir"), 1, "folder"),
    Case("reproduce-gridpoints-huge", ("reproduce", "--quick", "--quiet", "--gridpoints", "3000000"), 1,
         "--gridpoints"),
    Case("reproduce-budget-huge", ("reproduce", "--quick", "--quiet", "--budget", "3000000"), 1, "--budget"),
    Case("reproduce-cases-empty", ("reproduce", "--quick", "--quiet", "--cases", ""), 1, "case"),
    # validate, view, path, paths
    Case("validate-out-file", ("validate", "--out", "<tmp>/x.txt"), 1, "x.txt"),
    Case("validate-profile-folder", ("validate", "--profile", "<tmp>/dir"), 1, "folder"),
    Case("validate-suite-missing", ("validate", "--suite", "/nope.toml"), 1, "/nope.toml"),
    Case("view-port-zero", ("view", "<tmp>/dir", "--port", "0"), 1, "--port"),
    Case("view-port-huge", ("view", "<tmp>/dir", "--port", "70000"), 1, "--port"),
    Case("view-missing", ("view", "/nope.rrd", "--print-only"), 1, "/nope.rrd"),
    Case("view-not-rrd", ("view", "<tmp>/x.txt", "--print-only"), 1, "x.txt"),
    Case("path-folder", ("path", "<tmp>/dir"), 1, "folder"),
    Case("path-plot-proc", ("path", CASE1, "--plot", "/proc/nope.png"), 1, "/proc/nope.png"),
    Case("paths-suite-binary", ("paths", "--suite", "<tmp>/binary.toml"), 1, "UTF-8"),
    # counts a user can type are capped (issue 20, item 5); --out is checked before any work
    Case("map-grid-huge", ("map", "--system", "pair", "--x=-1:1:100000", "--z=-0.4:1.2:33"), 1,
         "3300000 poses", True),
    Case("map-out-under-file", ("map", "--system", "left", "--out", "<tmp>/x.txt/map"), 1,
         "x.txt/map"),
    Case("reproduce-out-under-file", ("reproduce", "--quick", "--out", "<tmp>/x.txt/r"), 1,
         "x.txt/r", True),
    Case("sweep-workers-huge", ("sweep", "<tmp>/sweep.toml", "--out", "<tmp>/sweep", "--workers",
                                "100000"), 1, "--workers"),
    Case("sweep-lines-huge", ("sweep", "<tmp>/sweep_lines.toml", "--out", "<tmp>/sweep"), 1,
         "400000 lines"),
    Case("sweep-tasks-huge", ("sweep", "<tmp>/sweep_tasks.toml", "--out", "<tmp>/sweep"), 1,
         "200000 tasks"),
    Case("sweep-gridpoints-huge", ("sweep", "<tmp>/sweep_grid.toml", "--out", "<tmp>/sweep"), 1,
         "gridpoints"),
)

SWEEP = """name = "caps"
study = "max_payload"
systems = ["left", "right", "pair"]
force_limits = [200.0]
gridpoints = 60

[lines]
x = [-0.5, 0.5, 3]
z = [0.2, 1.0, 2]
directions = [0.0]
length = 0.2
"""


def make_fixtures(tmp: Path) -> None:
    (tmp / "dir").mkdir(exist_ok=True)
    (tmp / "dir.toml").mkdir(exist_ok=True)
    (tmp / "binary.toml").write_bytes(b"\xff\xfe\x00garbage")
    (tmp / "empty.toml").write_text("")
    (tmp / "x.txt").write_text("not a recording\n")
    (tmp / "sweep.toml").write_text(SWEEP)
    # 400 x 500 x 2 = 400 000 lines; 250 x 200 = 50 000 lines x 4 rows = 200 000 tasks
    (tmp / "sweep_lines.toml").write_text(SWEEP.replace("0.5, 3]", "0.5, 400]")
                                          .replace("1.0, 2]", "1.0, 500]")
                                          .replace("[0.0]", "[0.0, 1.0]"))
    (tmp / "sweep_tasks.toml").write_text(SWEEP.replace("0.5, 3]", "0.5, 250]")
                                          .replace("1.0, 2]", "1.0, 200]"))
    (tmp / "sweep_grid.toml").write_text(SWEEP.replace("gridpoints = 60", "gridpoints = 3000000"))
    if not (tmp / "fifo.toml").exists():
        os.mkfifo(tmp / "fifo.toml")


def run(case: Case, tmp: Path) -> tuple[int, str, str, float]:
    """(exit status, stderr, stdout, seconds); <tmp> in the argv is the fixtures' folder."""
    argv = [a.replace("<tmp>", str(tmp)) for a in case.argv]
    t0 = time.perf_counter()
    if case.subprocess:
        proc = subprocess.run([sys.executable, "-m", "torus_bench", *argv], capture_output=True,
                              text=True, timeout=TIME_LIMIT_S, cwd=ROOT)
        return proc.returncode, proc.stderr, proc.stdout, time.perf_counter() - t0
    from torus_bench.cli.main import main

    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse: OneLineParser.error
                status = int(exc.code or 0)
    finally:
        os.chdir(cwd)
    return status, err.getvalue(), out.getvalue(), time.perf_counter() - t0


def message(case: Case, status: int, err: str, out: str, tmp: Path) -> str:
    """The one line a user sees: stderr for bad input, the JSON's reason for an answer."""
    text = err.strip() if status == 1 else json.loads(out)["message"]
    return text.replace(str(tmp), "<tmp>")


def table(rows: list[tuple[Case, str]]) -> str:
    lines = ["| subcommand | input | exit | message |", "|---|---|---|---|"]
    for case, msg in rows:
        args = shlex.join(case.argv[1:]).replace("|", "\\|")
        lines.append(f"| {case.argv[0]} | `{args}` | {case.exit} | {msg.replace('|', chr(92) + '|')} |")
    return "\n".join(lines)


def doc_messages() -> dict[str, str]:
    """Case id -> message, from the doc's table (its rows are in CASES order)."""
    text = DOC.read_text(encoding="utf-8")
    body = text.split(BEGIN, 1)[1].split(END, 1)[0].strip().splitlines()[2:]
    if len(body) != len(CASES):
        return {}
    return {c.id: row.rsplit(" | ", 1)[1].removesuffix(" |").replace("\\|", "|")
            for c, row in zip(CASES, body, strict=True)}


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("bad")
    make_fixtures(tmp)
    return tmp


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_one_line_within_seconds(case: Case, fixtures: Path) -> None:
    status, err, out, seconds = run(case, fixtures)
    assert status == case.exit, (status, err[-2000:], out[-500:])
    assert "Traceback" not in err
    if case.exit == 1:
        assert len(err.strip().splitlines()) == 1, err
        assert err.startswith(f"torus-bench {case.argv[0]}: error: "), err
    else:
        assert err.strip() == "", err  # an answer: the reason is in the JSON
    msg = message(case, status, err, out, fixtures)
    assert case.names in msg, msg
    assert seconds < TIME_LIMIT_S, seconds
    documented = doc_messages()
    assert documented.get(case.id) == msg, (
        f"docs/bad_inputs.md is out of date for {case.id}: run python tests/cli/test_bad_inputs.py")


def test_doc_lists_exactly_these_cases() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert BEGIN in text and END in text
    assert doc_messages(), "docs/bad_inputs.md: the table has another number of rows than CASES"


def write_doc() -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        make_fixtures(tmp)
        rows = []
        for case in CASES:
            status, err, out, _ = run(case, tmp)
            rows.append((case, message(case, status, err, out, tmp)))
            print(f"{case.id}: exit {status}", file=sys.stderr)
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    DOC.write_text(f"{head}{BEGIN}\n{table(rows)}\n{END}{tail}", encoding="utf-8")


if __name__ == "__main__":
    write_doc()

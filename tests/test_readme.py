"""The README is a test: every command of its ```bash blocks runs here, as a user would type it,
in a temporary folder, in README order, and must exit as the README says (0; 2 where the README
calls the answer "infeasible"), without writing into the checkout.

A command that takes minutes runs as a coarse variant listed in VARIANTS (its README text ->
what runs); every other command runs as is. A README command with no entry, or an entry whose
command left the README, fails `test_every_readme_command_has_an_entry`. The setup commands
(venv + pip install) are not run: they must be `.ci/run`'s. The test command itself is not run
either (it is this suite). Measured on the 2-core VM: the commands take 73 s of CPU in all
(`reproduce --quick` 16 s, the contact validation 10 s, the two other validations 5 s each,
the sweeps 7 + 3 s, ~1-2 s of start-up for each of the rest), 227 s wall at a load of 9 and
589 s at 13; run with `-s` to see each command's time.

The temporary folder holds a symlink `validation -> <checkout>/validation`, so that the README's
relative paths (validation/paths/case1.toml) resolve; the commands' outputs land in the folder
(runs/...), and `git status` of the checkout must not change.
"""

from __future__ import annotations

import hashlib
import os
import re
import resource
import shlex
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CI_RUN = ROOT / ".ci" / "run"
TIMEOUT_S = 600.0  # per command: a hang guard, not a speed check (the kernels are compiled)

# Setup steps of a command line (`python3 -m venv .venv && . .venv/bin/activate && pip install
# ... && torus-bench compile`): not run, but checked against .ci/run.
SETUP_PREFIXES = ("python3 -m venv ", ". .venv/bin/activate", "pip install ", "torus-bench compile")

# Data the variants use, written into the temporary folder (paths relative to it).
LEFT_SUITE = """\
name = "readme-left"
description = "tests/test_readme.py: the left arm on case 1 (a quick `validate`)"

[[case]]
path = "validation/paths/case1.toml"
payloads_kg = { left = 4.5359237 }
"""
GRIP_SUITE = """\
name = "readme-grip"
description = "tests/test_readme.py: the pair on case 1 at the paper's 200 N (quick `--contact`)"

[[case]]
path = "validation/paths/case1.toml"
payloads_kg = { left = 4.5359237 }
force_limit_n = 200.0
force_limited_payload_kg = 9.0718474
"""
TINY_SWEEP = """\
# tests/test_readme.py: validation/sweeps/lines.toml's study on two moves of one arm
name = "lines"
study = "max_payload"
systems = ["left"]
planner = "ra"
gridpoints = 40
tol_kg = 0.5

[lines]
x = [-0.1, 0.1, 2]
z = [0.6, 0.6, 1]
directions = [0.0]
angle_unit = "deg"
length = 0.2
alpha = 0.0
"""
FILES = {"left_suite.toml": LEFT_SUITE, "grip_suite.toml": GRIP_SUITE, "tiny_sweep.toml": TINY_SWEEP}


@dataclass(frozen=True)
class Variant:
    """What runs for one README command: `run` (None: the command as is; `{port}` is a free
    port), the exit status it must give, and for a daemon (a `dask scheduler` or `dask worker`
    the README starts on other machines) that it runs in the background until the end."""

    run: str | None = None
    exit: int = 0
    daemon: bool = False


AS_IS = Variant()

# README command (comments dropped, words joined by single spaces) -> what runs.
VARIANTS: dict[str, Variant] = {
    # the validations: one case instead of the paper suite's 10 + 2 negative controls (13-30 s)
    "torus-bench validate --out runs/paper":
        Variant("torus-bench validate --suite left_suite.toml --no-control --out runs/paper"),
    "torus-bench validate --suite paper --out runs/paper --json":
        Variant("torus-bench validate --suite left_suite.toml --no-control --out runs/paper --json"),
    "torus-bench validate --grip cone --friction 0.5 --grip-reserve 0.1 --contact --out runs/contact":
        Variant("torus-bench validate --suite grip_suite.toml --no-control --grip cone --friction 0.5 "
                "--grip-reserve 0.1 --contact --out runs/contact"),
    # `rerun` on PATH is a stand-in that records its arguments (no viewer opens)
    "torus-bench view runs/paper": AS_IS,
    "torus-bench compare --suite paper --gridpoints 500 --out runs/compare":
        Variant("torus-bench compare --suite left_suite.toml --gridpoints 60 --out runs/compare"),
    "torus-bench models": AS_IS,
    "torus-bench compile": AS_IS,  # the kernels are cached (tests/conftest.py): it loads them
    "torus-bench paths": AS_IS,
    "torus-bench path validation/paths/case1.toml --plot runs/case1.png": AS_IS,
    "torus-bench plan validation/paths/case1.toml --system pair --payload 20 --force-limit 200 --json":
        AS_IS,
    "torus-bench plan validation/paths/case1.toml --system pair --payload 10 --grip cone --friction 0.5 "
    "--force-limit 200": AS_IS,
    "torus-bench plan validation/paths/case1.toml --system left --payload 5 --joint-velocity-limit 3 "
    "--motor-model linear --start-speed 0.5": AS_IS,
    "torus-bench payload validation/paths/case1.toml --system pair":
        Variant("torus-bench payload validation/paths/case1.toml --system pair --gridpoints 100 --tol 0.5"),
    "torus-bench optimize validation/paths/case1.toml --system pair --payload 141.12 --out runs/optimize":
        Variant("torus-bench optimize validation/paths/case1.toml --system pair --payload 141.12 "
                "--out runs/optimize --gridpoints 100 --budget 10"),
    "torus-bench reproduce --out runs/reproduce":
        Variant("torus-bench reproduce --quick --out runs/reproduce"),
    "torus-bench sweep validation/sweeps/lines.toml --out runs/lines":
        Variant("torus-bench sweep tiny_sweep.toml --out runs/lines --workers 1"),
    "torus-bench map --system pair --x=-1:1:41 --z=-0.4:1.2:33 --out runs/map":
        Variant("torus-bench map --system pair --x=-1:1:3 --z=-0.4:1.2:3 --out runs/map"),
    # the cluster: scheduler and one worker on loopback, the same tiny sweep on them
    "dask scheduler --port 8786":
        Variant("dask scheduler --host 127.0.0.1 --port {port} --dashboard-address 127.0.0.1:0",
                daemon=True),
    "dask worker tcp://HEAD:8786 --nworkers 16 --nthreads 1":
        Variant("dask worker tcp://127.0.0.1:{port} --nworkers 1 --nthreads 1 "
                "--dashboard-address 127.0.0.1:0", daemon=True),
    "torus-bench sweep SPEC.toml --out DIR --scheduler tcp://HEAD:8786":
        Variant("torus-bench sweep tiny_sweep.toml --out runs/cluster --scheduler tcp://127.0.0.1:{port}"),
}


def bash_blocks(text: str) -> list[str]:
    return re.findall(r"^```bash\n(.*?)^```", text, flags=re.S | re.M)


def raw_lines(text: str) -> list[str]:
    """The lines of the ```bash blocks of `text` as written, continuation lines (ending in
    `\\`) joined."""
    return [line.strip() for block in bash_blocks(text)
            for line in re.sub(r"\\\n", " ", block).splitlines() if line.strip()]


def commands(text: str) -> list[str]:
    """The command lines of the ```bash blocks of `text`: comment lines and trailing comments
    dropped, words unquoted and joined by single spaces."""
    return [" ".join(w) for w in (shlex.split(line, comments=True) for line in raw_lines(text)) if w]


def split_setup(command: str) -> tuple[list[str], str | None]:
    """(the setup steps, the rest) of a `... && ...` command line; rest None if only setup."""
    steps = [s.strip() for s in command.split(" && ")]
    if not steps[0].startswith(SETUP_PREFIXES[0]):  # only a `python3 -m venv ...` line sets up
        return [], command
    setup = [s for s in steps if s.startswith(SETUP_PREFIXES)]
    rest = [s for s in steps if not s.startswith(SETUP_PREFIXES)]
    assert steps[: len(setup)] == setup, f"setup steps must come first: {command}"
    return setup, " && ".join(rest) if rest else None


def ci_command() -> str:
    lines = [ln for ln in CI_RUN.read_text().splitlines() if ln.startswith("python3 -m venv ")]
    assert len(lines) == 1, ".ci/run must have one `python3 -m venv ... && ...` line"
    return lines[0].strip()


def missing_and_stale(readme_commands: list[str]) -> tuple[list[str], list[str]]:
    """README commands without a VARIANTS entry, and entries no longer in the README."""
    runnable = [r for r in (split_setup(c)[1] for c in readme_commands) if r]
    missing = [c for c in runnable if c not in VARIANTS and not is_test_command(c)]
    stale = [k for k in VARIANTS if k not in runnable]
    return missing, stale


def is_test_command(command: str) -> bool:
    return command.startswith("python -m pytest")


def checkout_state(root: Path) -> str:
    """A fingerprint of what git sees changed or untracked in `root` (and those files' bytes)."""
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=root,
                            capture_output=True, text=True, check=True).stdout
    h = hashlib.sha256(status.encode())
    for line in status.splitlines():
        file = root / line[3:].strip('"')
        if file.is_file():
            h.update(file.read_bytes())
    return status + h.hexdigest()


# --- the cheap checks ----------------------------------------------------------------------------

def test_every_readme_command_has_an_entry() -> None:
    cmds = commands(README.read_text(encoding="utf-8"))
    assert len(cmds) >= 15, cmds
    missing, stale = missing_and_stale(cmds)
    assert not missing, f"README commands with no entry in VARIANTS (run as is or a variant): {missing}"
    assert not stale, f"VARIANTS entries no longer in the README: {stale}"


def test_a_new_readme_command_without_an_entry_fails() -> None:
    text = "```bash\ntorus-bench plan validation/paths/case2.toml --system pair \\\n    --payload 3\n```\n"
    missing, _ = missing_and_stale(commands(text))
    assert missing == ["torus-bench plan validation/paths/case2.toml --system pair --payload 3"]


def test_setup_commands_are_ci_run_s() -> None:
    """The README's test command is .ci/run's, and the quick start installs the same way
    without the test extra."""
    ci = ci_command()
    text = README.read_text(encoding="utf-8")
    assert ci in raw_lines(text), f"the README's test command is not .ci/run's: {ci}"
    cmds = commands(text)
    ci_setup, ci_rest = split_setup(" ".join(shlex.split(ci)))
    assert ci_rest is not None and is_test_command(ci_rest)
    for c in cmds:
        setup, _ = split_setup(c)
        if setup:
            assert setup in (ci_setup, [s.replace("pip install -e .[test]", "pip install -e .")
                                        for s in ci_setup]), c


def test_checkout_state_sees_a_new_file(tmp_path: Path) -> None:
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    before = checkout_state(tmp_path)
    (tmp_path / "results.parquet").write_bytes(b"x")
    after = checkout_state(tmp_path)
    assert before != after
    (tmp_path / "results.parquet").write_bytes(b"y")  # the same name, other bytes
    assert checkout_state(tmp_path) != after


# --- running them ------------------------------------------------------------------------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise AssertionError(f"nothing listens on 127.0.0.1:{port} after {seconds:g} s")


def stop(proc: subprocess.Popen) -> None:
    """End a daemon and everything it started (its own process group), SIGKILL if it lingers."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


@dataclass(frozen=True)
class Ran:
    command: str  # what ran
    status: int
    stdout: str
    stderr: str
    seconds: float  # wall clock
    cpu_seconds: float  # user + system of the command and its children (daemons not included)


@pytest.fixture(scope="module")
def ran(tmp_path_factory: pytest.TempPathFactory
        ) -> Iterator[tuple[dict[str, Ran], Path, str | None, str | None]]:
    """Run every README command in README order in one temporary folder: (results by README
    command, the folder, the checkout's state before, after)."""
    work = tmp_path_factory.mktemp("readme")
    (work / "validation").symlink_to(ROOT / "validation", target_is_directory=True)
    for name, text in FILES.items():
        (work / name).write_text(text)
    bin_dir = work / "bin"
    bin_dir.mkdir()
    rerun = bin_dir / "rerun"  # `view` runs it: record the arguments, open nothing
    rerun.write_text('#!/bin/sh\nprintf "%s\\n" "$@" > "$RERUN_ARGS"\n')
    rerun.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}"
           f"{os.environ.get('PATH', '')}", "TORUS_BENCH_ROOT": str(ROOT), "MPLBACKEND": "Agg",
           "DISPLAY": ":readme-test", "RERUN_ARGS": str(work / "rerun_args.txt")}
    port = free_port()
    is_git = subprocess.run(["git", "rev-parse", "--is-inside-work-tree"], cwd=ROOT,
                            capture_output=True).returncode == 0
    before = checkout_state(ROOT) if is_git else None
    results: dict[str, Ran] = {}
    daemons: list[subprocess.Popen] = []
    try:
        for readme_command in commands(README.read_text(encoding="utf-8")):
            _, rest = split_setup(readme_command)
            if rest is None or is_test_command(rest) or rest not in VARIANTS:
                continue  # setup and the suite itself are not run; a missing entry fails above
            variant = VARIANTS[rest]
            line = (variant.run or rest).format(port=port)
            if variant.daemon:
                daemons.append(subprocess.Popen(line, shell=True, cwd=work, env=env,
                                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                                start_new_session=True))
                if line.startswith("dask scheduler"):
                    wait_for_port(port, 120.0)
                continue
            t0, c0 = time.perf_counter(), _children_cpu()
            proc = subprocess.run(line, shell=True, cwd=work, env=env, capture_output=True,
                                  text=True, timeout=TIMEOUT_S)
            results[rest] = Ran(line, proc.returncode, proc.stdout, proc.stderr,
                                time.perf_counter() - t0, _children_cpu() - c0)
    finally:
        for d in reversed(daemons):
            stop(d)
    for r in results.values():
        print(f"{r.seconds:6.1f} s ({r.cpu_seconds:5.1f} s CPU)  exit {r.status}  {r.command}")
    print(f"{sum(r.seconds for r in results.values()):6.1f} s "
          f"({sum(r.cpu_seconds for r in results.values()):5.1f} s CPU) in all")
    yield results, work, before, checkout_state(ROOT) if is_git else None


def readme_runnable() -> list[str]:
    out = []
    for c in commands(README.read_text(encoding="utf-8")):
        rest = split_setup(c)[1]
        if rest and not is_test_command(rest) and rest in VARIANTS and not VARIANTS[rest].daemon:
            out.append(rest)
    return out


@pytest.mark.parametrize("command", readme_runnable(), ids=lambda c: c.removeprefix("torus-bench "))
def test_readme_command_exits_as_documented(command: str, ran: tuple) -> None:
    results = ran[0]
    r = results[command]
    assert r.status == VARIANTS[command].exit, (r.command, r.status, r.stderr[-3000:], r.stdout[-1000:])
    assert "Traceback" not in r.stderr, r.stderr[-3000:]


def test_readme_commands_leave_the_checkout_alone(ran: tuple) -> None:
    _, _, before, after = ran
    if before is None:
        pytest.skip("not a git checkout (an unpacked sdist): nothing to compare")
    assert after == before, f"a README command wrote into the checkout:\n{after}"


def test_readme_outputs_are_where_the_commands_say(ran: tuple) -> None:
    results, work, _, _ = ran
    runs = work / "runs"
    made = {p.name for p in work.iterdir()} - {"validation", "bin", "rerun_args.txt", *FILES}
    made.discard("MUJOCO_LOG.TXT")  # MuJoCo's own log, in the current folder
    assert made == {"runs"}, f"README commands wrote outside runs/: {sorted(made)}"
    # each command wrote into its own --out and nothing beside it
    assert sorted(p.name for p in runs.iterdir()) == sorted(
        ["paper", "contact", "compare", "case1.png", "optimize", "reproduce", "lines", "cluster",
         "map"])
    assert (runs / "paper" / "results.json").is_file()
    assert (runs / "reproduce" / "results.json").is_file() and (runs / "reproduce" / "report.md").is_file()
    assert (runs / "lines" / "results.parquet").is_file()
    assert (runs / "cluster" / "results.parquet").is_file()
    assert (runs / "map" / "capacity_map.json").is_file()
    # `view` handed the run's recordings to rerun (the stand-in) and opened nothing else
    args = (work / "rerun_args.txt").read_text().split()
    assert args and all(a.startswith("runs/paper/") and a.endswith(".rrd") for a in args), args
    assert "rerun" in results["torus-bench view runs/paper"].stdout

"""Every way into the CLI is safe (issue 20, item 5): `--help` of the top level and of every
registered subcommand exits 0, bare `torus-bench` lists the subcommands, `--version` prints the
installed version, and an `--out` that cannot be written fails with one line before any work."""

from __future__ import annotations

import argparse
import importlib
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from torus_bench.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
CASE1 = "validation/paths/case1.toml"


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    """The registered subcommands, read from the parser itself (a new one is covered at once)."""
    parser = build_parser()
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert len(actions) == 1
    return dict(actions[0].choices)


SUBCOMMANDS = tuple(_subparsers())


def test_the_parser_lists_every_command_module() -> None:
    from torus_bench.cli.main import COMMAND_MODULES

    assert set(SUBCOMMANDS) == set(COMMAND_MODULES) and len(SUBCOMMANDS) >= 12


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_of_every_subcommand_exits_0(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    out, err = capsys.readouterr()
    assert exc.value.code == 0, err
    assert out.startswith(f"usage: torus-bench {command}") and err == ""
    assert "--help" in out


# The commands whose --system takes the URDF systems too (cli/options.add_problem_options).
URDF_SYSTEM_COMMANDS = ("plan", "payload", "optimize")


def _unlisted_systems(parser: argparse.ArgumentParser) -> list[str]:
    """The systems (planar and URDF) that the --system option's help does not name, and a
    usage that offers only a choice list ({left,right,pair}: honest only for a planar-only
    command)."""
    from torus_bench.model.system import SYSTEMS
    from torus_bench.studies.spatial import spatial_names

    option = next(a for a in parser._actions if "--system" in a.option_strings)
    words = re.findall(r"[\w-]+", option.help or "")
    missing = [n for n in (*SYSTEMS, *spatial_names()) if n not in words]
    if str(option.metavar).startswith("{"):
        missing.append(f"usage {option.metavar}")
    return missing


@pytest.mark.parametrize("command", URDF_SYSTEM_COMMANDS)
def test_system_option_names_planar_and_urdf_systems(command: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert _unlisted_systems(_subparsers()[command]) == []
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    assert "--system SYSTEM" in out.split("\n\n", 1)[0]  # the usage block
    assert "panda-pair" in " ".join(out.split())


def test_the_system_listing_check_can_fail() -> None:
    # map is planar only: its usage offers {left,right,pair} and its help names no URDF system
    missing = _unlisted_systems(_subparsers()["map"])
    assert "panda" in missing and "usage {left,right,pair}" in missing


UNKNOWN_SYSTEM = {"plan": ["--payload", "1"], "payload": ["--quiet"],
                  "optimize": ["--payload", "1", "--quiet"]}


@pytest.mark.parametrize("command", URDF_SYSTEM_COMMANDS)
def test_an_unknown_system_is_one_line_naming_every_system(
        command: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main([command, CASE1, "--system", "lft", *UNKNOWN_SYSTEM[command]])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"torus-bench {command}: error: unknown system 'lft'")
    assert "panda-pair" in lines[0] and "left" in lines[0]


def test_top_level_help_lists_every_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    assert all(f"    {c} " in out or f"    {c}\n" in out for c in SUBCOMMANDS), out


def test_bare_command_lists_the_subcommands_and_exits_0() -> None:
    """`torus-bench` alone: the help (every subcommand with its one-line summary) on stdout,
    exit 0 (documented in cli/main.py and the README)."""
    proc = subprocess.run([sys.executable, "-m", "torus_bench"], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    for command in SUBCOMMANDS:
        assert f"    {command} " in proc.stdout or f"    {command}\n" in proc.stdout, command
    assert "usage: torus-bench" in proc.stdout


def test_version_is_the_installed_distribution() -> None:
    proc = subprocess.run([sys.executable, "-m", "torus_bench", "--version"], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"torus-bench {metadata.version('torus-bench')}"


def test_version_says_when_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    from torus_bench.provenance import package_version

    assert package_version() == metadata.version("torus-bench")

    def missing(name: str) -> str:
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    assert package_version().startswith("unknown (not installed")


# --- --out before any work ---------------------------------------------------------------------

# The smallest valid argv of each subcommand that takes --out (OUT: where it goes).
OUT_ARGV: dict[str, tuple[str, ...]] = {
    "validate": ("validate", "--out", "OUT"),
    "plan": ("plan", CASE1, "--system", "pair", "--payload", "1", "--out", "OUT"),
    "compare": ("compare", "--quiet", "--out", "OUT"),
    "optimize": ("optimize", CASE1, "--payload", "1", "--quiet", "--out", "OUT"),
    "reproduce": ("reproduce", "--quick", "--quiet", "--out", "OUT"),
    "sweep": ("sweep", "validation/sweeps/lines.toml", "--quiet", "--out", "OUT"),
    "map": ("map", "--system", "left", "--quiet", "--out", "OUT"),
}


def test_every_subcommand_with_out_is_listed_here() -> None:
    with_out = {c for c, p in _subparsers().items()
                if any("--out" in a.option_strings for a in p._actions)}
    assert with_out == set(OUT_ARGV)


@pytest.mark.parametrize("command", sorted(OUT_ARGV))
def test_unwritable_out_fails_before_any_work(command: str, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """--out under a regular file (unwritable even for root): one line, exit 1, and the
    subcommand's handler (the work) is never called."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    bad = blocker / "out"
    module = importlib.import_module(f"torus_bench.cli.{command}")

    def work(args: argparse.Namespace) -> int:
        raise AssertionError(f"{command} started its work before checking --out")

    monkeypatch.setattr(module, "_run", work)  # register() binds the handler when main builds
    monkeypatch.chdir(ROOT)
    argv = [str(bad) if a == "OUT" else a for a in OUT_ARGV[command]]
    status = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1
    assert len(err) == 1 and err[0].startswith(f"torus-bench {command}: error: "), err
    assert str(bad) in err[0] and "Not a directory" in err[0]
    assert not bad.exists()


def test_writable_out_reaches_the_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The check passes a good folder on (created): the negative of the test above."""
    from torus_bench.cli import map as cli_map

    called = []
    monkeypatch.setattr(cli_map, "_run", lambda args: called.append(args.out) or 0)
    out = tmp_path / "new" / "folder"
    assert main(["map", "--system", "left", "--out", str(out)]) == 0
    assert called == [str(out)] and out.is_dir()


def test_unwritable_out_in_a_subprocess_is_quick_and_silent(tmp_path: Path) -> None:
    """What a user sees: `reproduce` (21 s of work for --quick before) ends at once, with no
    progress line (nothing was computed)."""
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    proc = subprocess.run([sys.executable, "-m", "torus_bench", "reproduce", "--quick", "--out",
                           str(blocker / "out")], capture_output=True, text=True, timeout=120,
                          cwd=ROOT, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("torus-bench reproduce: error: cannot create"), lines
    assert proc.stdout == ""

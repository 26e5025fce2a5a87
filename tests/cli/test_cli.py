"""Every subcommand treats bad options as bad input: one line on stderr, exit status 1."""

from __future__ import annotations

import pytest

from torus_bench.cli.main import COMMAND_MODULES, main


@pytest.mark.parametrize("command", COMMAND_MODULES)
def test_unknown_option_is_one_line_exit_1(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([command, "--no-such-option"])
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"torus-bench {command}: error: ")
    # either the unknown option is named, or a required argument is missing first
    assert "--no-such-option" in err[0] or "required" in err[0]


def test_unknown_command_lists_the_choices(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["valdate"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "invalid choice: 'valdate'" in err and "validate" in err


def test_a_closed_pipe_is_not_a_traceback(monkeypatch, capsys) -> None:
    """`torus-bench ... | head -1`: the reader goes away while the command prints; it stops
    quietly with 128 + SIGPIPE (141), no traceback, like Unix tools."""
    import sys

    from torus_bench.cli.main import main

    class ClosedPipe:
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self) -> None:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["paths"]) == 141
    assert capsys.readouterr().err == ""

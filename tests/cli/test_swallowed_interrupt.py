"""A Ctrl-C that Python drops is not lost (interrupts.py).

A KeyboardInterrupt raised inside a garbage-collector callback is printed as "Exception ignored"
and dropped; a sweep on CI ran on to the end and exited 0 after its SIGINT. Here the handler
runs inside such a callback on purpose, so the drop happens every time, not by chance.
"""

from __future__ import annotations

import gc
import signal
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest

from torus_bench import interrupts
from torus_bench.cli import main as cli_main
from torus_bench.progress import tell

# the dropped exception is the point: pytest's report of it is expected
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")


@pytest.fixture
def swallowed_sigint() -> Iterator[list[bool]]:
    """A gc callback that runs the SIGINT handler once, where its exception is dropped, at the
    first collection after the test appends to the yielded list (an automatic collection
    before that, outside the test's `recording()`, must not use it up)."""
    armed: list[bool] = []
    fired: list[bool] = []

    def callback(phase: str, info: dict[str, Any]) -> None:
        if phase == "start" and armed and not fired:
            fired.append(True)
            signal.getsignal(signal.SIGINT)(signal.SIGINT, None)

    gc.callbacks.append(callback)
    try:
        yield armed
    finally:
        gc.callbacks.remove(callback)


def test_a_dropped_interrupt_is_raised_again(swallowed_sigint: list[bool]) -> None:
    """Dropped inside the gc callback, the KeyboardInterrupt comes back after the collection
    has returned (the hook simulates the SIGINT again REARM_DELAY_S later; the loop below
    waits up to 10 s for it, which is a bound, not a measured time)."""
    with interrupts.recording():
        tell(None, 0, 1, "before")  # nothing recorded yet: no raise
        swallowed_sigint.append(True)
        with pytest.raises(KeyboardInterrupt):
            gc.collect()  # the handler's KeyboardInterrupt is dropped here, then raised again
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:  # where the simulated SIGINT lands
                pass
        assert interrupts.requested()
    assert not interrupts.requested()  # a later run in this process starts afresh
    tell(None, 2, 2, "after")


def test_a_recorded_interrupt_is_raised_at_the_next_step() -> None:
    """The second line: once recorded, every progress step raises it (a loop that reports
    progress ends at its next step even if the first raise went nowhere)."""
    with interrupts.recording():
        with pytest.raises(KeyboardInterrupt):
            interrupts.on_sigint(signal.SIGINT, None)
        with pytest.raises(KeyboardInterrupt):
            tell(None, 1, 2, "next")
    tell(None, 2, 2, "after")


def test_without_a_dropped_interrupt_nothing_is_raised() -> None:
    """The negative case: a gc pass without a SIGINT changes nothing."""
    with interrupts.recording():
        gc.collect()
        assert not interrupts.requested()
        tell(None, 1, 1, "done")


@pytest.mark.parametrize("drop", [True, False])
def test_the_cli_reports_a_dropped_interrupt(drop: bool, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A command whose only SIGINT was dropped exits 130 with the one line, not 0."""
    fired: list[bool] = []

    def callback(phase: str, info: dict[str, Any]) -> None:
        if phase == "start" and drop and not fired:
            fired.append(True)
            signal.getsignal(signal.SIGINT)(signal.SIGINT, None)

    real_run = cli_main._run

    def run(args: Any) -> int:
        gc.callbacks.append(callback)
        try:
            gc.collect()
        finally:
            gc.callbacks.remove(callback)
        return real_run(args)

    monkeypatch.setattr(cli_main, "_run", run)
    dropped: list[Any] = []
    monkeypatch.setattr(sys, "unraisablehook", dropped.append)
    status = cli_main.main(["models"])
    err = capsys.readouterr().err
    assert dropped == []  # the recorded KeyboardInterrupt is not printed as "Exception ignored"
    if drop:
        assert status == cli_main.EXIT_INTERRUPTED
        assert "torus-bench models: interrupted" in err
    else:
        assert status == 0
        assert "interrupted" not in err


def test_other_dropped_exceptions_still_print(monkeypatch: pytest.MonkeyPatch) -> None:
    """Only the recorded KeyboardInterrupt is kept quiet: a callback's ValueError still reaches
    the previous hook."""
    dropped: list[Any] = []
    monkeypatch.setattr(sys, "unraisablehook", dropped.append)

    def callback(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            raise ValueError("a bug in a gc callback")

    with interrupts.recording():
        gc.callbacks.append(callback)
        try:
            gc.collect()
        finally:
            gc.callbacks.remove(callback)
    assert [type(d.exc_value) for d in dropped] == [ValueError]

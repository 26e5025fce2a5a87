"""A Ctrl-C that cannot be lost: SIGINT is recorded before it is raised.

Python runs a signal handler between bytecodes of whatever the main thread executes. When that
is a garbage-collector callback (distributed registers one), the KeyboardInterrupt is printed as
"Exception ignored in ..." and dropped: a sweep then ran on to the end and exited 0 (seen on a
CI machine). The CLI installs `on_sigint` and an unraisable hook that, when Python drops such a
KeyboardInterrupt, simulates the SIGINT again (`_thread.interrupt_main`): the handler runs once
more in the main thread REARM_DELAY_S later, after the dropping context has returned. As a
second line, long loops call `raise_if_requested` through progress.tell, and the CLI checks
once more before it reports success.
"""

from __future__ import annotations

import _thread
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

_requested = threading.Event()
_recording = threading.Event()  # a recording() is active: a re-armed SIGINT may still fire
REARM_DELAY_S = 0.01  # [s] after a dropped KeyboardInterrupt, the simulated SIGINT


def on_sigint(signum: int, frame: FrameType | None) -> None:
    """Record the interrupt, then raise it as Python's default handler does."""
    _requested.set()
    raise KeyboardInterrupt


def requested() -> bool:
    """Whether a SIGINT arrived since `recording` began (raised or swallowed on the way)."""
    return _requested.is_set()


def raise_if_requested() -> None:
    """Raise KeyboardInterrupt when a SIGINT arrived (e.g. one a callback swallowed).

    Raises:
        KeyboardInterrupt: a SIGINT was recorded.
    """
    if _requested.is_set():
        raise KeyboardInterrupt


def handled() -> None:
    """The interrupt reached its handler (the CLI's one line): no re-armed SIGINT from now on."""
    _recording.clear()


def _interrupt_if_recording() -> None:
    if _recording.is_set():
        _thread.interrupt_main()


@contextmanager
def recording() -> Iterator[None]:
    """Inside: SIGINT is handled by `on_sigint` (main thread only; elsewhere a no-op), and a
    KeyboardInterrupt of ours that Python drops is not printed ("Exception ignored in ...") but
    raised again in the main thread REARM_DELAY_S later; other dropped exceptions print as
    before."""
    _requested.clear()
    main = threading.current_thread() is threading.main_thread()
    old: Callable[..., Any] | int | None = signal.getsignal(signal.SIGINT) if main else None
    old_hook = sys.unraisablehook
    timers: list[threading.Timer] = []

    def hook(unraisable: Any) -> None:
        if not (main and isinstance(unraisable.exc_value, KeyboardInterrupt)):
            old_hook(unraisable)
        elif _requested.is_set():  # ours, dropped: raise it again where it can propagate,
            # from another thread a moment later (called here, the handler would run inside
            # this hook and be dropped again); if it lands in a dropping context once more,
            # this hook arms it again
            rearm = threading.Timer(REARM_DELAY_S, _interrupt_if_recording)
            rearm.daemon = True
            rearm.start()
            timers.append(rearm)

    if main:
        signal.signal(signal.SIGINT, on_sigint)
        sys.unraisablehook = hook
        _recording.set()
    try:
        yield
    finally:
        _recording.clear()  # no re-armed SIGINT after this run (a test process goes on)
        for t in timers:
            t.cancel()
        if main:  # None: a handler installed from C, which Python cannot put back
            signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)
            sys.unraisablehook = old_hook
        _requested.clear()  # a later run in this process starts afresh

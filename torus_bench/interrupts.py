"""A Ctrl-C that cannot be lost: SIGINT is recorded before it is raised.

Python runs a signal handler between bytecodes of whatever the main thread executes. When that
is a garbage-collector callback (distributed registers one), the KeyboardInterrupt is printed as
"Exception ignored in ..." and dropped: a sweep then ran on to the end and exited 0 (seen on a
CI machine). The CLI installs `on_sigint`; long loops call `raise_if_requested` through
progress.tell, and the CLI checks once more before it reports success.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

_requested = threading.Event()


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


@contextmanager
def recording() -> Iterator[None]:
    """Inside: SIGINT is handled by `on_sigint` (main thread only; elsewhere a no-op), and a
    KeyboardInterrupt that Python drops is not printed ("Exception ignored in ...": it is
    recorded, and raised again where it is safe); other dropped exceptions print as before."""
    _requested.clear()
    main = threading.current_thread() is threading.main_thread()
    old: Callable[..., Any] | int | None = signal.getsignal(signal.SIGINT) if main else None
    old_hook = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if not (main and isinstance(unraisable.exc_value, KeyboardInterrupt)):
            old_hook(unraisable)

    if main:
        signal.signal(signal.SIGINT, on_sigint)
        sys.unraisablehook = hook
    try:
        yield
    finally:
        if main:  # None: a handler installed from C, which Python cannot put back
            signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)
            sys.unraisablehook = old_hook
        _requested.clear()  # a later run in this process starts afresh

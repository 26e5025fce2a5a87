"""The CLI's progress display on stderr, the one implementation of torus_bench.progress.Progress.

With a known total: a bar, redrawn in place on a terminal, a line per 5% elsewhere (logs, CI),
and there also a line at least every HEARTBEAT_S while steps finish, so that a long run (a
50 000-pose map: 5% is 2 min) is never silent for long. Without a total: the message as one
line.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterable
from typing import TextIO

from torus_bench.planning import warmup


class ProgressBar:
    WIDTH = 28
    HEARTBEAT_S = 5.0  # a log: a line at least this often (while steps finish)

    def __init__(self, prefix: str, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr  # looked up now, not at import
        self.prefix = prefix
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last_step = -1
        self._last_write = -math.inf

    def __call__(self, done: int, total: int | None, message: str) -> None:
        if total is None:
            self.stream.write(message + "\n")
            self.stream.flush()
            return
        frac = done / total if total else 1.0
        now = time.perf_counter()
        last = done >= total
        if not self.tty:  # logs: a line per 5% (and the last), not one per step of a long run
            step = int(20 * min(frac, 1.0))
            if step == self._last_step and not last and now - self._last_write < self.HEARTBEAT_S:
                return
            self._last_step = step
        self._last_write = now
        fill = int(round(self.WIDTH * min(frac, 1.0)))
        bar = "#" * fill + "." * (self.WIDTH - fill)
        text = f"{self.prefix} [{bar}] {done}/{total} {now - self.t0:5.0f} s  {message}"
        self.stream.write("\r\x1b[K" + text + ("\n" if last else "") if self.tty else text + "\n")
        self.stream.flush()


def progress_bar(prefix: str, quiet: bool) -> ProgressBar | None:
    """The bar for a subcommand, or None with --quiet."""
    return None if quiet else ProgressBar(prefix)


def compile_planners(quiet: bool = False, groups: Iterable[str] = warmup.ALL_GROUPS) -> None:
    """Before a subcommand's first plan: on a cold numba cache (the first run after an
    install) compile the kernel groups its run reaches (planning.warmup.groups_for; default
    all) now and say so on stderr, instead of sitting silently at the first step; on a warm
    cache nothing (reading the cache index: 46 ms at a load of 13)."""
    groups = tuple(groups)
    if not groups or warmup.kernels_cached(groups):  # looked up when called: the tests replace it
        return
    bar = None if quiet else ProgressBar("torus-bench")
    warmup.compile_kernels(None if bar is None else
                           lambda done, total, message: bar(done, total, f"torus-bench: {message}"),
                           groups)

"""MuJoCo's warnings of one run, with their text, instead of MUJOCO_LOG.TXT in the working directory.

MuJoCo reports a warning (`mj_warning`: an inertia matrix too close to singular, a bad qacc,
too many contacts, ...) in two ways: it counts every occurrence in `d.warning[i].number` of
the MjData concerned, and the first occurrence per MjData and type goes to `mju_warning`,
whose default handler appends the text to MUJOCO_LOG.TXT in the current directory and prints
it. While `captured()` is active, `mujoco.set_mju_user_warning` routes that text to the
collectors of the calling thread (the callback runs synchronously in the thread that called
MuJoCo) and nothing is written to the log. The callback is process-global: it is installed
when the first capture (of any thread) begins and the previous one restored when the last
ends, under a lock; text from a thread without a capture goes to the previous callback (or,
if there was none, to this module's logger), never to the file.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")

_log = logging.getLogger(__name__)
_lock = threading.Lock()
_local = threading.local()
_active = 0  # captures running, all threads
_previous: Callable[[str], None] | None = None


def _collectors() -> list[list[str]]:
    stack = getattr(_local, "collectors", None)
    if stack is None:
        stack = _local.collectors = []
    return stack


def _callback(message: str) -> None:
    stack = getattr(_local, "collectors", None)
    if stack:
        for collector in stack:  # nested captures each see the run's warnings
            collector.append(str(message))
        return
    previous = _previous
    if previous is not None:
        previous(message)
    else:
        _log.warning("MuJoCo: %s", message)


@contextmanager
def captured() -> Iterator[list[str]]:
    """Collect the text of every MuJoCo warning this thread raises inside the block (a list
    filled as they come); thread-safe, nestable."""
    import mujoco

    global _active, _previous
    collector: list[str] = []
    with _lock:
        if _active == 0:
            _previous = mujoco.get_mju_user_warning()
            mujoco.set_mju_user_warning(_callback)
        _active += 1
    stack = _collectors()
    stack.append(collector)
    try:
        yield collector
    finally:
        del stack[next(i for i, c in enumerate(stack) if c is collector)]  # by identity
        with _lock:
            _active -= 1
            if _active == 0:
                mujoco.set_mju_user_warning(_previous)
                _previous = None


def counters(d: Any) -> dict[str, int]:
    """MuJoCo's warning counters of an MjData, by mjtWarning name (only those > 0)."""
    import mujoco

    return {mujoco.mjtWarning(i).name: int(d.warning[i].number)
            for i in range(int(mujoco.mjtWarning.mjNWARNING)) if d.warning[i].number}


def warning_count(counts: dict[str, int], messages: tuple[str, ...] | list[str]) -> int:
    """How many warnings a run raised: the counters of its own data count every occurrence,
    the messages the first one per MjData and type (also of helper data the counters do not
    see, e.g. an inverse-dynamics copy of the model); the larger of the two, so that a run is
    clean only when both are empty."""
    return max(int(sum(counts.values())), len(messages))


MAX_MESSAGES = 50  # distinct texts kept per run (a singular model can warn on every fresh MjData)


def distinct(messages: list[str]) -> tuple[str, ...]:
    """Each distinct text once, in order, at most MAX_MESSAGES (then one line that says how
    many more there were)."""
    texts = list(dict.fromkeys(messages))
    if len(texts) > MAX_MESSAGES:
        texts = [*texts[:MAX_MESSAGES], f"... and {len(texts) - MAX_MESSAGES} more distinct MuJoCo "
                 "warnings"]
    return tuple(texts)


def capturing(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorate a replay: its result (a frozen dataclass with `warning_messages`) gets the
    text of every MuJoCo warning raised while it ran, and nothing goes to MUJOCO_LOG.TXT."""

    @functools.wraps(fn)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        with captured() as messages:
            result = fn(*args, **kwargs)
        return dataclasses.replace(result, warning_messages=distinct(messages))  # type: ignore[type-var]

    return run

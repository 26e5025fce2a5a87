"""The one progress protocol of long runs: studies report what they do, the CLI draws it.

A study takes `progress: Progress | None` and calls it as `progress(done, total, message)`:
`done` steps of `total` are finished (`total` None when the count is not known in advance,
e.g. a bisection) and `message` says what runs next or what was just found.
"""

from __future__ import annotations

from typing import Protocol

from torus_bench.interrupts import raise_if_requested


class Progress(Protocol):
    def __call__(self, done: int, total: int | None, message: str) -> None: ...


def tell(progress: Progress | None, done: int, total: int | None, message: str) -> None:
    """Call `progress` when there is one (studies run silently without); a Ctrl-C that was
    swallowed on the way (see interrupts.py) is raised here, at the next step of the run."""
    raise_if_requested()
    if progress is not None:
        progress(done, total, message)


def duration_text(seconds: float) -> str:
    """A rough duration for messages about how long something would take: '40 min', '17 days'."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.0f} h" if seconds < 2 * 86400 else f"{seconds / 86400:.0f} days"

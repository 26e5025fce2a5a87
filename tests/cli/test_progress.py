"""Progress of long runs (issue 20, item 5): the map reports every pose, and a log (not a
terminal) gets a line at least every HEARTBEAT_S while steps finish, not only per 5%."""

from __future__ import annotations

import io

import pytest

from torus_bench.cli import progress as cli_progress
from torus_bench.cli.progress import ProgressBar


def test_map_reports_every_pose() -> None:
    from torus_bench.paths.lines import GridRange
    from torus_bench.studies.capacity_map import capacity_map

    calls: list[tuple[int, int | None]] = []
    capacity_map("pair", x=GridRange(-0.2, 0.2, 3), z=GridRange(0.5, 0.7, 2),
                 progress=lambda done, total, message: calls.append((done, total)))
    # 6 poses for the pair, then 6 for each arm (the ratio): one call per pose
    assert calls == [(k, 18) for k in range(1, 19)]


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@pytest.mark.parametrize("gap_s, lines", [(ProgressBar.HEARTBEAT_S * 1.2, 3),
                                          (ProgressBar.HEARTBEAT_S * 0.2, 1)])
def test_log_gets_a_heartbeat(gap_s: float, lines: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Three steps inside one 5% band of 10 000: a line each when they are more than
    HEARTBEAT_S apart, one line when they are close together."""
    clock = Clock()
    monkeypatch.setattr(cli_progress.time, "perf_counter", clock)
    out = io.StringIO()  # not a terminal
    bar = ProgressBar("map", out)
    for k in range(1, 4):
        bar(k, 10_000, f"pose {k}")
        clock.t += gap_s
    assert len(out.getvalue().splitlines()) == lines, out.getvalue()


def test_log_still_a_line_per_5_percent(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli_progress.time, "perf_counter", Clock())
    out = io.StringIO()
    bar = ProgressBar("map", out)
    for k in range(1, 101):
        bar(k, 100, "")
    assert len(out.getvalue().splitlines()) == 21  # steps 0, 1, ..., 20 (the last)

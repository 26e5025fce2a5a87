"""What a figure must carry to be read without the docs, checked on its matplotlib artists:
a title (the figure's or each panel's), axis labels with a unit in brackets (a categorical or
shared axis excepted), every line and marker named in a legend, every heat map with a colour
bar or a title that gives its one value. `figure_problems(fig)` lists what is missing (empty:
readable); `saved_figures()` collects the Figures a command saves, so the tests run the check
on the figures every command writes."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

UNIT = re.compile(r"\[[^\]]+\]")


def _legend_labels(fig: Any) -> set[str]:
    labels: set[str] = set()
    for leg in [*fig.legends, *(ax.get_legend() for ax in fig.axes)]:
        if leg is not None:
            labels |= {t.get_text() for t in leg.get_texts()}
    return labels


def _categorical(axis: Any) -> bool:
    """Tick labels that are words (the cases, the problems), not numbers."""
    texts = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
    return bool(texts) and not all(re.fullmatch(r"[−\-+0-9.,eE$^{}\\mathdefault ]+", t) for t in texts)


def _shows_ticks(axis: Any) -> bool:
    return any(t.get_visible() and t.get_text() for t in axis.get_ticklabels())


def figure_problems(fig: Any) -> list[str]:
    """What keeps `fig` from being read at a glance (see the module docstring)."""
    fig.canvas.draw()  # ticks and their labels exist only once drawn
    problems: list[str] = []
    colourbars = {im.colorbar.ax for ax in fig.axes for im in ax.images if im.colorbar is not None}
    panels = [ax for ax in fig.axes if ax not in colourbars]
    title = fig._suptitle.get_text() if fig._suptitle is not None else ""
    if not title and not all(ax.get_title() for ax in panels):
        problems.append("no title")
    legends = _legend_labels(fig)
    for i, ax in enumerate(panels):
        name = ax.get_title() or ax.get_ylabel() or f"panel {i}"
        if not (ax.lines or ax.images or ax.patches or ax.collections):
            continue
        if _shows_ticks(ax.yaxis) and not UNIT.search(ax.get_ylabel()):
            problems.append(f"{name}: y axis {ax.get_ylabel()!r} without a unit")
        if (_shows_ticks(ax.xaxis) and not _categorical(ax.xaxis)
                and not UNIT.search(ax.get_xlabel())):
            problems.append(f"{name}: x axis {ax.get_xlabel()!r} without a unit")
        for line in ax.lines:
            label = line.get_label()
            if label.startswith("_") or label not in legends:
                problems.append(f"{name}: a line or marker not in a legend ({label!r})")
        for container in ax.containers:
            label = container.get_label()
            if label.startswith("_") or label not in legends:
                problems.append(f"{name}: bars not in a legend ({label!r})")
        for im in ax.images:
            if im.colorbar is None and "constant" not in ax.get_title():
                problems.append(f"{name}: a heat map without a colour bar or its one value")
            elif im.colorbar is not None and not UNIT.search(im.colorbar.ax.get_ylabel()):
                problems.append(f"{name}: colour bar without a unit")
    return problems


@contextlib.contextmanager
def saved_figures() -> Iterator[dict[str, Any]]:
    """The matplotlib Figures saved meanwhile (every PNG of report/ goes through
    Figure.savefig), by the name of the file they were written to."""
    from matplotlib.figure import Figure

    saved: dict[str, Any] = {}
    original = Figure.savefig

    def record(fig: Any, fname: Any, *args: Any, **kwargs: Any) -> Any:
        name = Path(str(fname)).name
        if name.startswith(".") and ".tmp" in name:  # report.files.atomic_path's temp file:
            name = name[1:].split(".tmp")[0].rsplit(".", 1)[0]  # .<name>.<random>.tmp<suffix>
        saved[name] = fig
        return original(fig, fname, *args, **kwargs)

    with mock.patch.object(Figure, "savefig", record):
        yield saved

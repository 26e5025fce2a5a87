"""Rendering a planner comparison (torus_bench.studies.compare): strict JSON, CSV, Markdown,
a fixed-width text table for a terminal, and a bar chart PNG; `write_outputs` writes them all."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import OutputError
from torus_bench.report.figures import legend_once, new_figure, save_figure
from torus_bench.report.files import json_text, with_versions, write_text_atomic
from torus_bench.studies.compare import Comparison, Row, row_dict

CSV_COLUMNS: tuple[str, ...] = ("problem", *(f.name for f in fields(Row) if f.name != "lp_stats"))


def to_json(comp: Comparison) -> str:
    """Strict JSON (non-finite numbers as null)."""
    return json_text(comp.as_dict())


def to_csv(comp: Comparison) -> str:
    """One line per row; tuples joined with ';', missing values empty."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in comp.rows:
        d = row_dict(r)
        line = []
        for col in CSV_COLUMNS:
            v = d[col]
            if isinstance(v, dict):
                v = json.dumps(v, sort_keys=True)
            elif isinstance(v, list):
                v = ";".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v)
            elif v is None or (isinstance(v, float) and not math.isfinite(v)):
                v = ""
            elif isinstance(v, float):
                v = f"{v:.9g}"
            line.append(v)
        writer.writerow(line)
    return buf.getvalue()


def _fmt(value: float | None, spec: str, scale: float = 1.0) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return format(value * scale, spec)


def _table(comp: Comparison, errors: list[str] | None = None) -> tuple[list[str], list[list[str]]]:
    """The table's head and rows; with `errors` (a list to fill), an error row's status is a
    note number into it (each distinct message once) instead of the message itself."""
    head = ["problem", "payload [kg]", "planner", "duration [s]", "vs best", "solve [ms]",
            "planner [ms]", "max tau ratio", "max ratio", "saturated", "status"]
    body = []
    for r in comp.rows:
        if r.status == "feasible":
            status = "ok"
        elif r.status == "infeasible":
            status = f"infeasible at s* = {r.stuck_at:.4f}"
        elif errors is not None:
            if r.message not in errors:
                errors.append(str(r.message))
            status = f"error [{errors.index(str(r.message)) + 1}]"
        else:
            status = f"error: {r.message}"
        body.append([
            r.problem.label, f"{r.payload_kg:.4g}", r.planner, _fmt(r.duration_s, ".5f"),
            _fmt(r.rel_diff, "+.2e"), _fmt(r.solve_time_s, ".1f", 1e3),
            _fmt(r.planner_time_s, ".1f", 1e3), _fmt(r.max_torque_ratio, ".5f"),
            _fmt(r.max_ratio, ".5f"), _fmt(r.saturated_fraction, ".1%"), status,
        ])
    return head, body


def _verdict(comp: Comparison, errors: Sequence[str] = ()) -> list[str]:
    """The verdict lines; an error whose message is a note of the table (`errors`) by its
    number."""
    n_problems = len(comp.problems())
    if comp.agree:
        return [f"agree: {len(comp.planners)} planners on {n_problems} problems, durations within "
                f"{100 * comp.tolerance:.3g}% of the best, every plan within 1 + "
                f"{comp.limit_tolerance:g} of its bounds"]
    def detail(d: Any) -> str:
        for k, message in enumerate(errors, 1):
            if d.kind == "error" and d.detail.endswith(": " + message):
                return d.detail[:-len(message)] + f"[{k}] above"
        return str(d.detail)

    return [f"DISAGREE ({len(comp.disagreements)}): "] + [
        f"  {d.problem}: {d.kind}: {detail(d)}" for d in comp.disagreements]


def _header(comp: Comparison) -> str:
    return (f"suite {comp.suite} ({comp.suite_file}), planners {', '.join(comp.planners)}, "
            f"N = {comp.gridpoints}, solve time = median of {comp.repeats} (dynamics + planner)")


def to_markdown(comp: Comparison) -> str:
    head, body = _table(comp)
    lines = [f"# torus-bench compare: suite {comp.suite}", "", _header(comp), "",
             "| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    m = comp.machine
    lines += ["", *_verdict(comp), "",
              f"Machine: {m.get('cpu', '?')}, {m.get('nproc', '?')} CPUs, Python "
              f"{m.get('python', '?')}, load average {m.get('loadavg', '?')}."]
    return "\n".join(lines) + "\n"


def to_text(comp: Comparison) -> str:
    """A fixed-width table for a terminal (an error row points to its message, printed once
    below the table), then the verdict."""
    errors: list[str] = []
    head, body = _table(comp, errors)
    widths = [max(len(head[i]), *(len(b[i]) for b in body)) if body else len(head[i])
              for i in range(len(head))]
    left = {0, 2, len(head) - 1}

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i in left else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    out = [_header(comp), line(head), line(["-" * w for w in widths])]
    out += [line(b) for b in body]
    out += [f"  [{k}] {message}" for k, message in enumerate(errors, 1)]
    out += _verdict(comp, errors)
    return "\n".join(out) + "\n"


def save_bar_chart(comp: Comparison, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Two panels per problem, bars per planner: the duration (top) and the median solve
    time (bottom, log scale); infeasible or failed runs are marked with an 'x'. PNG, atomic."""


    problems = comp.problems()
    labels = [p.label for p in problems]
    k = len(comp.planners)
    width = 0.8 / max(k, 1)
    fig = new_figure((max(6.0, 0.9 * len(problems) * max(k, 2) / 2 + 2.0), 6.4))
    ax_t, ax_s = fig.subplots(2, 1, sharex=True)
    pos = np.arange(len(problems), dtype=float)
    index = {(r.problem, r.planner): r for r in comp.rows}
    for j, name in enumerate(comp.planners):
        xs = pos + (j - (k - 1) / 2) * width
        rows = [index.get((p, name)) for p in problems]
        dur = np.array([r.duration_s if r is not None and r.duration_s is not None else np.nan
                        for r in rows])
        sol = np.array([r.solve_time_s if r is not None else np.nan for r in rows])
        ax_t.bar(xs, np.nan_to_num(dur), width, label=name, color=f"C{j}")
        ax_s.bar(xs, np.where(np.isfinite(sol), sol, np.nan), width, label=name, color=f"C{j}")
        bad = ~np.isfinite(dur)
        if bad.any():
            ax_t.plot(xs[bad], np.zeros(int(bad.sum())), "x", color="k", ms=7, ls="none",
                      label="infeasible or failed")
    finite = [r.duration_s for r in comp.rows if r.duration_s is not None]
    ax_t.set_ylim(0.0, 1.25 * max(finite) if finite else 1.0)  # room for the legend
    ax_t.set_ylabel("duration [s]")
    fig.suptitle(f"suite {comp.suite}, N = {comp.gridpoints}: "
                   + ("planners agree" if comp.agree else f"{len(comp.disagreements)} disagreement(s)")
                   + "; duration and solve time per planner and problem", fontsize=9)
    legend_once(ax_t, fontsize=8, ncols=k + 1, loc="upper center")
    ax_t.grid(True, axis="y", lw=0.3)
    ax_s.set_yscale("log")
    ax_s.set_ylabel(f"solve time [s], median of {comp.repeats}")
    ax_s.grid(True, axis="y", which="both", lw=0.3)
    ax_s.set_xticks(pos, labels, rotation=30, ha="right", fontsize=8)
    save_figure(fig, out, dpi=dpi)


OUT_FILES: dict[str, str] = {
    "json": "compare.json", "csv": "compare.csv", "markdown": "compare.md", "png": "compare.png",
}


def write_outputs(comp: Comparison, out: str | os.PathLike[str]) -> dict[str, str]:
    """compare.json, .csv, .md and .png into folder `out` (created), each atomically."""
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {folder}: {exc.strerror or exc}") from None
    files = {k: str(folder / v) for k, v in OUT_FILES.items()}
    write_text_atomic(files["json"], json_text(with_versions(comp.as_dict())))
    write_text_atomic(files["csv"], to_csv(comp))
    write_text_atomic(files["markdown"], to_markdown(comp))
    save_bar_chart(comp, files["png"])
    return files

"""What the run folders of `torus-bench validate` share, planar suites (report/validation.py)
and spatial ones (report/spatial_validation.py): the table of cases as fixed-width text and as
Markdown, each case's section of checks, the tolerances, results.json and the folder's two
files. Each caller keeps its own columns, notes and controls."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from torus_bench.report.files import json_safe, write_text_atomic


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Left-aligned columns as wide as their widest cell, a dashed rule under the header."""
    widths = [max(len(header[i]), *(len(r[i]) for r in rows)) if rows else len(header[i])
              for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table; FAIL and ERROR cells in bold."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(f"**{c}**" if c in ("FAIL", "ERROR") else c
                                       for c in row) + " |")
    return "\n".join(lines)


def case_section(result: Any) -> list[str]:
    """A case's heading (label and verdict), its error and its checks' table (report.md)."""
    lines = [f"### {result.spec.label}: {result.verdict}", ""]
    if result.error:
        lines += [f"Error: {result.error}", ""]
    if result.checks:
        lines += ["| check | value | limit | unit | ok | detail |", "|---|---|---|---|---|---|"]
        for ch in result.checks:
            value = "-" if ch.value is None else f"{ch.value:.4g}"
            lines.append(f"| {ch.name} | {value} | {ch.limit:.4g} | {ch.unit} | "
                         f"{'yes' if ch.passed else '**no**'} | {ch.detail} |")
        lines.append("")
    return lines


def tolerance_section(tolerance: Mapping[str, float]) -> list[str]:
    """The profile's tolerances as a section of report.md."""
    return (["", "## Tolerances", "", "| check | tolerance |", "|---|---|"]
            + [f"| {k} | {v:g} |" for k, v in tolerance.items()])


def recording_text(out_dir: Path | None, rrd: str) -> str:
    """The line that names a case's recording and the command that opens it."""
    where = out_dir / rrd if out_dir is not None else Path(rrd)
    return f"Recording: `{rrd}` (`torus-bench view {where}`)"


def results_json(run: Any) -> str:
    """results.json of a run (its as_dict), strict JSON."""
    return json.dumps(json_safe(run.as_dict()), indent=2, allow_nan=False) + "\n"


def write_run_folder(run: Any, out_dir: Path, report_markdown: Callable[[Any], str]) -> None:
    """results.json and report.md of the run, atomically; the run remembers its folder."""
    out_dir.mkdir(parents=True, exist_ok=True)
    run.out_dir = out_dir
    write_text_atomic(out_dir / "results.json", results_json(run))
    write_text_atomic(out_dir / "report.md", report_markdown(run))

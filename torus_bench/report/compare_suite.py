"""Rendering a generated suite's comparison (torus_bench.studies.compare_suite): strict JSON, the
per-planner table (text for a terminal, Markdown), the rows as parquet, and a figure (solve time
per path and planner; durations relative to the best); `write_suite_outputs` writes them all,
each atomically. matplotlib and pyarrow are imported inside the functions."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.provenance import versions
from torus_bench.report.figures import legend_once, new_figure, save_figure
from torus_bench.report.files import atomic_path, json_text, output_folder, write_text_atomic
from torus_bench.studies.compare_suite import SuiteComparison, SuiteRow, suite_row_dict

OUT_FILES: dict[str, str] = {"json": "compare_suite.json", "markdown": "compare_suite.md",
                             "parquet": "rows.parquet", "png": "compare_suite.png"}
HEAD = ("planner", "feasible", "median solve [ms]", "p90 solve [ms]", "median planner [ms]",
        "median checked [ms]", "duration / best - 1: median", "max", "disagree", "failures",
        "max rounds")


def to_json(comp: SuiteComparison, **extra: object) -> str:
    """Strict JSON (non-finite numbers as null), with the text table as "table"."""
    return json_text({**comp.as_dict(), "table": to_text(comp), **extra})


def _ms(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{1e3 * v:.2f}"


def _rel(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.2e}"


def table_cells(comp: SuiteComparison) -> list[list[str]]:
    return [[s.planner, f"{s.feasible}/{s.paths}", _ms(s.median_solve_s), _ms(s.p90_solve_s),
             _ms(s.median_planner_s), _ms(s.median_checked_s), _rel(s.median_rel_diff),
             _rel(s.max_rel_diff), str(s.disagreements), str(s.failures),
             "-" if s.max_rounds is None else str(s.max_rounds)] for s in comp.summary]


def _header(comp: SuiteComparison) -> str:
    m = comp.machine
    where = f"{comp.workers} Dask workers" if comp.workers else "in one process"
    return (f"suite {comp.suite.name}: {len({r.path for r in comp.rows})} {comp.suite.generator} "
            f"paths of {comp.suite.system}, N = {comp.gridpoints}, solve = median of "
            f"{comp.repeats} (sampling + dynamics + rows + planner, no fine check), checked = "
            f"plan + refinement + fine check; {where}, load {m.get('loadavg', '?')}")


def _verdict(comp: SuiteComparison) -> list[str]:
    if comp.agree:
        return [f"AGREE: same verdicts on every path, durations within {100 * comp.tolerance:.3g}% "
                f"of the best where all are feasible, every checked plan within 1 + 1e-3 of its "
                f"bounds"]
    return [f"DISAGREE ({len(comp.disagreements)}):"] + [
        f"  {d.path}: {d.kind}: {d.detail}" for d in comp.disagreements]


def to_text(comp: SuiteComparison) -> str:
    """The fixed-width per-planner table, then the verdict."""
    body = table_cells(comp)
    widths = [max(len(HEAD[i]), *(len(b[i]) for b in body)) for i in range(len(HEAD))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    out = [_header(comp), line(HEAD), line(["-" * w for w in widths]), *map(line, body)]
    return "\n".join(out + _verdict(comp)) + "\n"


def to_markdown(comp: SuiteComparison) -> str:
    m = comp.machine
    lines = [f"# torus-bench compare: suite {comp.suite.name}", "", _header(comp), "",
             "| " + " | ".join(HEAD) + " |", "|---|" + "---:|" * (len(HEAD) - 1)]
    lines += ["| " + " | ".join(cells) + " |" for cells in table_cells(comp)]
    lines += ["", *_verdict(comp), "",
              f"Machine: {m.get('cpu', '?')}, {m.get('nproc', '?')} CPUs, Python "
              f"{m.get('python', '?')}, load average {m.get('loadavg', '?')}."]
    return "\n".join(lines) + "\n"


def parquet_schema() -> Any:
    import pyarrow as pa

    f64, s, i64 = pa.float64(), pa.string(), pa.int64()
    types = {"seed": i64, "gridpoints": i64, "rounds": i64, "final_gridpoints": i64,
             "solve_times_s": pa.list_(f64)}
    for col in ("duration_s", "rel_diff", "solve_time_s", "dynamics_time_s", "planner_time_s",
                "library_time_s", "checked_time_s", "max_ratio", "stuck_at"):
        types[col] = f64
    return pa.schema([(c, types.get(c, s)) for c in SuiteRow.__dataclass_fields__])


def write_parquet(rows: Sequence[SuiteRow], file: str | os.PathLike[str]) -> None:
    """The rows as a parquet table (one row per path and planner), atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([suite_row_dict(r) for r in rows], schema=parquet_schema())
    with atomic_path(file) as tmp:
        pq.write_table(table, tmp)


def save_suite_figure(comp: SuiteComparison, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Two panels, one line per planner over the paths: the bare solve time (log scale; the
    checked answer dashed), and the duration relative to the best (symlog). PNG, atomic."""
    paths = list(dict.fromkeys(r.path for r in comp.rows))
    index = {(r.path, r.planner): r for r in comp.rows}
    fig = new_figure((8.0, 6.4))
    ax_t, ax_d = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(paths))
    for j, name in enumerate(comp.planners):
        rows = [index.get((p, name)) for p in paths]
        solve = np.array([r.solve_time_s if r is not None and r.status == "feasible" else np.nan
                          for r in rows])
        checked = np.array([r.checked_time_s if r is not None and r.checked_time_s is not None
                            else np.nan for r in rows])
        rel = np.array([r.rel_diff if r is not None and r.rel_diff is not None else np.nan
                        for r in rows])
        ax_t.plot(x, solve, "o-", ms=3, lw=0.8, color=f"C{j}", label=name)
        if np.isfinite(checked).any():
            ax_t.plot(x, checked, "--", lw=0.6, color=f"C{j}")
        ax_d.plot(x, rel, "o", ms=3, color=f"C{j}", label=name)
        bad = [i for i, r in enumerate(rows) if r is None or r.status != "feasible"]
        if bad:
            ax_d.plot(x[bad], np.zeros(len(bad)), "x", color=f"C{j}", ms=7, ls="none")
    ax_t.set_yscale("log")
    ax_t.set_ylabel("solve time [s] (dashed: checked)")
    ax_t.grid(True, which="both", lw=0.3)
    ax_d.set_yscale("symlog", linthresh=1e-6)
    ax_d.axhline(comp.tolerance, color="k", lw=0.6, ls=":")
    ax_d.set_ylabel("duration / best - 1 (dotted: allowed)")
    ax_d.set_xlabel(f"path (seed {comp.suite.seed} ...)")
    ax_d.grid(True, which="both", lw=0.3)
    legend_once(ax_t, fontsize=8, ncols=min(len(comp.planners), 5), loc="upper center")
    fig.suptitle(f"suite {comp.suite.name}, N = {comp.gridpoints}: "
                 + ("planners agree" if comp.agree else
                    f"{len(comp.disagreements)} disagreement(s)"), fontsize=9)
    save_figure(fig, out, dpi=dpi)


def write_suite_outputs(comp: SuiteComparison, out: str | os.PathLike[str]) -> dict[str, str]:
    """compare_suite.json, .md, rows.parquet and compare_suite.png into `out` (created)."""
    folder = output_folder(out)
    files = {k: str(Path(folder) / v) for k, v in OUT_FILES.items()}
    write_text_atomic(files["json"], to_json(comp, versions=versions()))
    write_text_atomic(files["markdown"], to_markdown(comp))
    write_parquet(comp.rows, files["parquet"])
    save_suite_figure(comp, files["png"])
    return files

"""The report of `torus-bench reproduce`: the paper's table beside ours (Markdown), the results
as JSON, the figures and case 1's optimised path file."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from torus_bench.report.figures import save_payload_bars, save_phase_plane
from torus_bench.report.files import output_folder, write_json, write_text_atomic
from torus_bench.report.paths import save_path_comparison, write_path_file
from torus_bench.studies.payload import kg_to_lb
from torus_bench.studies.reproduce import PAPER_OPTIMISATION_PERCENT, ROWS, Reproduction

REPORT_FILES: dict[str, str] = {
    "report_md": "report.md", "results_json": "results.json", "paths_png": "case1_optimised.png",
    "payloads_png": "max_payloads.png", "path_toml": "case1_optimised.toml",
}
KEY_LABELS: Mapping[str, str] = MappingProxyType({
    "left": "left arm", "right": "right arm", "pair_force_limited": "pair, grip ±200 N",
    "pair": "pair, unbounded"})


def _fmt(v: float | None, spec: str, empty: str = "-") -> str:
    return empty if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def report_markdown(rep: Reproduction, files: Mapping[str, str] | None = None) -> str:
    s = rep.settings
    lines = [
        "# The paper's results, reproduced",
        "",
        f"Larochelle & McCarthy (1991), Sec. 7, on our reconstructed paths (`validation/paths`). "
        f"Planner `{s.planner}`, N = {s.gridpoints} grid points, payload bisection to "
        f"{s.tol_kg:g} kg on the planner's feasibility verdict; run time "
        f"{rep.timings.get('total_s', math.nan):.0f} s. Why the absolute numbers differ from the "
        "paper's: `docs/results.md` in the repository.",
        "",
        "## Maximum payloads",
        "",
        "| case | system | max payload [kg] | [lb] | paper [lb] | duration at max [s] | paper [s] "
        "| stuck above at s* | static min [kg] (s) | calls | MuJoCo |",
        "|---|---|---:|---:|---:|---:|---:|---|---|---:|---|",
    ]
    for r in rep.rows:
        res = r.result
        mj = "not run" if r.validation is None else r.validation.verdict + (
            f" ({', '.join(r.validation.failed)})" if r.validation.failed else "")
        bounds = ", ".join(b.replace(" torque", "") for b in res.limiting_bounds)
        lines.append(
            f"| {r.case} | {KEY_LABELS[r.key]} | {res.max_payload:.2f} | {res.max_payload_lb:.1f} "
            f"| {_fmt(r.paper_lb, 'g')} | {res.duration_at_max:.3f} | {_fmt(r.paper_duration_s, '.2f')} "
            f"| {res.limiting_s:.3f} ({bounds}) | {res.static_capacity_kg:.2f} "
            f"({res.static_capacity_s:.2f}) | {res.evaluations} | {mj} |")
    lines += ["", "## Cooperation: pair / single arm", "",
              "The pair's maximum payload over the stronger single arm's, on the same path.", "",
              "| case | pair | ours | paper |", "|---|---|---:|---:|"]
    for case in s.cases:
        for key in ("pair_force_limited", "pair"):
            ours, paper = rep.ratio(case, key)
            if ours is not None:
                lines.append(f"| {case} | {KEY_LABELS[key]} | {ours:.2f} | {_fmt(paper, '.2f')} |")
    if rep.grips:
        lines += ["", "## Case 1: the paper's ±200 N read three ways", "",
                  "The pair's maximum payload when the bound is on world-axis force components "
                  "(`world`), on components along and across the bar (`bar`), or on the squeeze "
                  "of pads pressing on the bar's end faces, with friction carrying the rest "
                  "(`cone`). What each implies: `docs/results.md`.", "",
                  "| grip | mu | max payload [kg] | [lb] | stuck above at s* | static min [kg] |",
                  "|---|---:|---:|---:|---|---:|"]
        for g in rep.grips:
            res = g.result
            lines.append(f"| {g.label} | {_fmt(g.friction, '.3f')} | {res.max_payload:.2f} | "
                         f"{res.max_payload_lb:.1f} | {res.limiting_s:.3f} "
                         f"({', '.join(res.limiting_bounds)}) | {res.static_capacity_kg:.2f} |")
    opt = rep.optimisation
    if opt is not None:
        b = opt.best
        lines += ["", "## Case 1: path optimisation at the pair's maximum payload", "",
                  f"Pair at {b.payload:.2f} kg ({kg_to_lb(b.payload):.1f} lb), interior control "
                  f"points free, end poses fixed; planner `{b.planner}` in the loop, N = "
                  f"{b.gridpoints}, {s.optimise_budget} planner calls per method.", "",
                  "| method | duration [s] | reduction | calls (rejected) | time [s] |",
                  "|---|---:|---:|---:|---:|"]
        for m, r in opt.methods.items():
            lines.append(f"| {m} | {r.duration:.4f} | {r.reduction_percent:.1f}% | "
                         f"{r.evaluations} ({r.rejected}) | {r.elapsed:.1f} |")
        lines += ["", f"Initial {b.initial_duration:.4f} s, optimised {b.duration:.4f} s: "
                  f"**-{b.reduction_percent:.1f}%** (paper: -{PAPER_OPTIMISATION_PERCENT:g}%). "
                  "The optimised path file re-plans to "
                  + ", ".join(f"{r.duration:.6f} s ({r.planner}, fine-grid max ratio "
                              f"{r.max_ratio:.4f})" for r in opt.replans) + "."]
    if files:
        lines += ["", "## Figures", ""]
        if "paths_png" in files:
            lines.append(f"![case 1: initial and optimised path]({_name(files['paths_png'])})")
        if "payloads_png" in files:
            lines.append(f"![maximum payloads]({_name(files['payloads_png'])})")
        for k, v in files.items():
            if k.startswith("phase_"):
                lines.append(f"![{k}]({_name(v)})")
        if "path_toml" in files:
            lines += ["", f"Optimised path file: `{_name(files['path_toml'])}` "
                      "(`torus-bench plan` accepts it)."]
    lines += ["", "Versions: " + ", ".join(f"{k} {v}" for k, v in rep.versions.items()), ""]
    return "\n".join(lines)


def _name(file: str) -> str:
    return Path(file).name


def write_report(rep: Reproduction, out: str | os.PathLike[str]) -> dict[str, str]:
    """Write report.md, results.json, the figures and the optimised path file into `out`."""
    folder = output_folder(out)
    files: dict[str, str] = {}
    cases = rep.settings.cases
    keys = tuple(k for k, _, _ in ROWS)
    ours = {(r.case, r.key): r.result.max_payload_lb for r in rep.rows}
    paper = {(r.case, r.key): float(r.paper_lb) for r in rep.rows if r.paper_lb}
    files["payloads_png"] = str(folder / REPORT_FILES["payloads_png"])
    words = {"left": "left arm", "right": "right arm", "pair": "pair, grips unbounded",
             "pair_force_limited": f"pair, grips ±{rep.settings.force_limit_n:g} N"}
    save_payload_bars(cases, keys, ours, paper, files["payloads_png"], names=words)
    if rep.optimisation is not None:
        b = rep.optimisation.best
        files["paths_png"] = str(folder / REPORT_FILES["paths_png"])
        save_path_comparison(b.initial_path, b.path, files["paths_png"],
                             title=f"case 1, pair at {b.payload:.1f} kg: {b.initial_duration:.3f} s"
                                   f" -> {b.duration:.3f} s (-{b.reduction_percent:.1f}%), like the "
                                   "paper's Fig. 8")
        files["path_toml"] = str(folder / REPORT_FILES["path_toml"])
        write_path_file(b.path, files["path_toml"],
                        comment=f"Case 1 optimised for the pair at {b.payload:.2f} kg by "
                                f"torus-bench reproduce: {b.initial_duration:.6f} s -> "
                                f"{b.duration:.6f} s ({b.planner}, N = {b.gridpoints}).")
    files["results_json"] = str(folder / REPORT_FILES["results_json"])
    files["report_md"] = str(folder / REPORT_FILES["report_md"])
    for key, traj in rep.phase_planes.items():
        files[f"phase_{key}"] = str(folder / f"case1_{key}_phase_plane.png")
        save_phase_plane(traj, files[f"phase_{key}"], case="case 1")
    write_json(files["results_json"], {**rep.as_dict(), "files": files})
    write_text_atomic(files["report_md"], report_markdown(rep, files))
    return files

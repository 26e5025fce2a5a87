"""The files of `torus-bench optimize --out DIR`: the optimised path file, the picture of the
initial and optimised paths, and the summary (torus_bench.studies.optimize computes them)."""

from __future__ import annotations

import os
from collections.abc import Mapping

from torus_bench.paths.spatial_files import spatial_path_to_toml
from torus_bench.report.files import output_folder, with_versions, write_json, write_text_atomic
from torus_bench.report.paths import save_path_comparison, write_path_file
from torus_bench.studies.optimize import OptimizeResult
from torus_bench.studies.optimize_spatial import SpatialOptimizeResult

OUT_FILES: dict[str, str] = {"path_toml": "optimised.toml", "figure_png": "paths.png",
                             "summary_json": "summary.json"}


def write_outputs(out: str | os.PathLike[str], res: OptimizeResult, summary: Mapping[str, object]
                  ) -> dict[str, str]:
    """optimised.toml (the path file), paths.png (initial vs optimised) and summary.json into
    folder `out` (created), each atomically; returns {what: file}."""
    out = output_folder(out)
    files = {k: str(out / v) for k, v in OUT_FILES.items()}
    comment = (f"Optimised by torus-bench optimize ({res.method}, planner {res.planner}, "
               f"N = {res.gridpoints}) for {res.system} at {res.payload:g} kg:\n"
               f"{res.initial_duration:.6f} s -> {res.duration:.6f} s "
               f"({res.reduction_percent:.2f}% faster).")
    write_path_file(res.path, files["path_toml"], comment=comment)
    save_path_comparison(res.initial_path, res.path, files["figure_png"],
                         title=f"{res.path.name}, {res.system} at {res.payload:g} kg: "
                               f"{res.initial_duration:.3f} s -> {res.duration:.3f} s "
                               f"(-{res.reduction_percent:.1f}%)")
    write_json(files["summary_json"], with_versions({**summary, "out": files}))
    return files


SPATIAL_OUT_FILES: dict[str, str] = {"path_toml": "optimised.toml", "summary_json": "summary.json"}


def write_spatial_outputs(out: str | os.PathLike[str], res: SpatialOptimizeResult,
                          summary: Mapping[str, object], *, system: str | None = None
                          ) -> dict[str, str]:
    """optimised.toml (a spatial path file `plan --system ...` accepts; `system`: its system
    key) and summary.json into folder `out` (created), each atomically; returns {what: file}."""
    out = output_folder(out)
    files = {k: str(out / v) for k, v in SPATIAL_OUT_FILES.items()}
    comment = (f"Optimised by torus-bench optimize ({res.method}, planner {res.planner}, "
               f"N = {res.gridpoints}) for {res.system} at {res.payload:g} kg:\n"
               f"{res.initial_duration:.6f} s -> {res.duration:.6f} s "
               f"({res.reduction_percent:.2f}% faster), interior control points within "
               f"+-{res.box:g} {res.as_dict()['box_unit']}.")
    write_text_atomic(files["path_toml"], spatial_path_to_toml(res.path, system=system,
                                                               comment=comment))
    write_json(files["summary_json"], with_versions({**summary, "out": files}))
    return files

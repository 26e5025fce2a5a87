"""The files of `torus-bench map`: the heat map (PNG: capacity, and for the pair the stronger
single arm and the ratio), a table (CSV, one line per cell) and the JSON of the map."""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

import numpy as np

from torus_bench.report.figures import new_figure, save_figure
from torus_bench.report.files import output_folder, with_versions, write_json, write_text_atomic
from torus_bench.report.sweep import draw_shoulders, heat_panel, marker_legend
from torus_bench.studies.capacity_map import CapacityMap

UNREACHABLE_GREY = "0.85"


def _extent(m: CapacityMap) -> tuple[float, float, float, float]:
    dx = float(m.x[1] - m.x[0]) if m.x.size > 1 else 0.1
    dz = float(m.z[1] - m.z[0]) if m.z.size > 1 else 0.1
    return (m.x[0] - dx / 2, m.x[-1] + dx / 2, m.z[0] - dz / 2, m.z[-1] + dz / 2)


def save_capacity_map(m: CapacityMap, out: str | os.PathLike[str], *, dpi: int = 120) -> None:
    """Heat map(s) of the static capacity; unreachable cells are grey (masked), not 0."""
    from matplotlib.patches import Patch

    model = (m.grip or {}).get("grip", "world")
    mu = (m.grip or {}).get("friction")
    grip = "" if model == "world" else f" {model}" + (f" mu={mu:g}" if mu is not None else "")
    panels = [(m.capacity, f"{m.system}" + (f", grip <= {m.force_limit:g} N{grip}" if m.force_limit else ""),
               "viridis", "capacity [kg]")]
    if m.ratio is not None:
        panels += [(m.single, "stronger single arm", "viridis", "capacity [kg]"),
                   (m.ratio, "pair / stronger single arm", "magma", "ratio [-]")]
    fig = new_figure((4.4 * len(panels) + 0.4, 5.0))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (grid, title, cmap, label) in zip(axes, panels, strict=True):
        ax.set_facecolor(UNREACHABLE_GREY)
        const = heat_panel(fig, ax, grid, _extent(m), cmap=cmap, label=label,
                           unit=" kg" if label.endswith("[kg]") else "")
        draw_shoulders(ax)
        ax.set_title(title + (f"\n{const}" if const else ""), fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
    unreachable = Patch(facecolor=UNREACHABLE_GREY, edgecolor="0.5", label="unreachable pose")
    marker_legend(fig, list(axes), [unreachable] if np.isnan(m.capacity).any() else [])
    fig.suptitle(f"Static holding capacity over the bar centre (x, z), bar angle {m.alpha:g} rad "
                 f"({math.degrees(m.alpha):.1f} deg)", fontsize=9)
    save_figure(fig, out, dpi=dpi)


def capacity_csv(m: CapacityMap) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["x", "z", "reachable", "capacity_kg", "bounds", "unreachable_reason"]
    if m.ratio is not None:
        head += ["single_kg", "ratio"]
    w.writerow(head)
    for i, z in enumerate(m.z):
        for j, x in enumerate(m.x):
            c = m.capacity[i, j]
            row = [f"{x:.6g}", f"{z:.6g}", int(math.isfinite(c)), "" if math.isnan(c) else f"{c:.6g}",
                   "; ".join(m.bounds[i][j]), m.reason[i][j]]
            if m.ratio is not None:
                row += [_num(m.single[i, j]), _num(m.ratio[i, j])]  # type: ignore[index]
            w.writerow(row)
    return buf.getvalue()


def _num(v: float) -> str:
    return f"{v:.6g}" if math.isfinite(v) else ""


def write_capacity_map(m: CapacityMap, out: str | os.PathLike[str]) -> dict[str, str]:
    """DIR/capacity_map.png, .csv and .json (atomically); returns the files written."""
    folder = output_folder(out)
    files = {"figure": folder / "capacity_map.png", "table": folder / "capacity_map.csv",
             "json": folder / "capacity_map.json"}
    save_capacity_map(m, files["figure"])
    write_text_atomic(files["table"], capacity_csv(m))
    write_json(files["json"], with_versions(m.as_dict()))
    return {k: str(Path(v)) for k, v in files.items()}

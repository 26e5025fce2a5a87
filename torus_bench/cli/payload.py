"""`torus-bench payload PATH.toml --system S`: the maximum payload along a path.

JSON keys (with `--json`): max_payload [kg], max_payload_lb, limiting_s, limiting_bounds,
duration_at_max [s], evaluations, and the static holding capacity (static_capacity_kg, its s
and bounds), the search's history and timings. Progress (one line per planner call) goes to
stderr unless --quiet. Exit status 0 found, 2 the system cannot move even with payload 0,
1 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse

from torus_bench.cli.exits import EXIT_BAD_INPUT, EXIT_INFEASIBLE
from torus_bench.cli.exits import EXIT_OK as EXIT_FEASIBLE
from torus_bench.cli.options import add_problem_options, bounds_from_args, limit_spec, number
from torus_bench.cli.output import kg_text, print_json, print_payload_infeasible
from torus_bench.cli.plan import grip_text
from torus_bench.cli.progress import compile_planners, progress_bar
from torus_bench.cli.spatial import check_planar_file, chosen_system, is_spatial, run_payload
from torus_bench.errors import InfeasibleError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.warmup import groups_for
from torus_bench.progress import Progress
from torus_bench.studies.payload import DEFAULT_GRIDPOINTS, DEFAULT_TOL_KG, max_payload

EXIT_OK = EXIT_FEASIBLE
# --tol: the search rounds payloads to the tol grid at 10 decimals and the verdicts near the
# maximum are not sharper than the LPs' 1e-7, so below 1e-6 kg it cannot finish; above 100 kg
# (more than any system here holds) the bracket says nothing.
MIN_TOL_KG, MAX_TOL_KG = 1e-6, 100.0
__all__ = ["EXIT_BAD_INPUT", "EXIT_INFEASIBLE", "EXIT_OK", "register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "payload", help="maximum payload of a system along a path (bisection on feasibility)",
        description="The largest bar mass for which the rest-to-rest time-optimal motion along "
                    "the path is feasible, to --tol kg, and the smallest static holding "
                    "capacity along the path. Exit status: 0 found, 2 not even payload 0 is "
                    "feasible, 1 bad input.",
    )
    add_problem_options(p, gridpoints=DEFAULT_GRIDPOINTS, planner="ra",
                        planner_help="planner whose feasibility verdict decides (default ra)")
    p.add_argument("--tol", type=number(lo=MIN_TOL_KG, hi=MAX_TOL_KG), default=DEFAULT_TOL_KG, metavar="KG",
                   help=f"width of the final bracket [kg] (default {DEFAULT_TOL_KG}; from {MIN_TOL_KG:g} "
                        f"to {MAX_TOL_KG:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    args.system = chosen_system(args)
    if is_spatial(args):  # a URDF system (robots/systems): cli/spatial.py
        return run_payload(args, _readable_steps(progress_bar("payload", args.quiet)))
    check_planar_file(args.file, args.system)
    path = load_path(args.file)
    system = build_system(args.system)
    bounds = bounds_from_args(system, args, limit_spec(args))  # bad input before any work
    pair = system.name == "pair"  # its search also reads the static capacity
    compile_planners(args.quiet, groups_for([args.planner], pair=pair, statics=pair))
    progress = _readable_steps(progress_bar("payload", args.quiet))
    if progress:
        progress(0, None, f"payload search: {system.name} on {path.name}, planner {args.planner}, "
                 f"N = {args.gridpoints} (set-up first: statics and the payload family; each "
                 f"step's own time in brackets)")
    try:
        res = max_payload(system, path, bounds, planner=args.planner,
                          gridpoints=args.gridpoints, tol_kg=args.tol, progress=progress)
    except InfeasibleError as exc:
        return print_payload_infeasible(exc, system=system.name, path_name=path.name,
                                        path_file=args.file, as_json=args.json)
    summary = {"feasible": True, "path": args.file, **res.as_dict()}
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
    return EXIT_OK


def _readable_steps(bar: Progress | None) -> Progress | None:
    """A step that took under 5 ms reads "(< 0.005 s)", not "(0.00 s)" (a verdict on the
    payload family takes about a millisecond; the search's time went into its set-up)."""
    if bar is None:
        return None

    def report(done: int, total: int | None, message: str) -> None:
        bar(done, total, message[:-len("(0.00 s)")] + "(< 0.005 s)" if message.endswith("(0.00 s)")
            else message)

    return report


def print_summary(d: dict[str, object]) -> None:
    bound = grip_text(d)
    print(f"{d['path_name']} ({d['path']}): {d['system']}, planner {d['planner']}, "
          f"N = {d['gridpoints']}{bound}")
    top, above, tol = (float(d[k]) for k in ("max_payload", "infeasible_above", "tol_kg"))  # type: ignore[arg-type]
    print(f"  max payload      {kg_text(top, tol)} kg ({d['max_payload_lb']:.1f} lb); "
          f"infeasible at {kg_text(above, tol)} kg")
    bounds = ", ".join(d["limiting_bounds"]) or "-"  # type: ignore[arg-type]
    print(f"  stuck above it   at s* = {d['limiting_s']:.4f} ({bounds})")
    print(f"  duration at max  {d['duration_at_max']:.4f} s")
    sb = ", ".join(d["static_capacity_bounds"]) or "-"  # type: ignore[arg-type]
    print(f"  static capacity  {d['static_capacity_kg']:.2f} kg ({d['static_capacity_lb']:.1f} lb)"
          f" at s = {d['static_capacity_s']:.4f} ({sb}); max / static = "
          f"{d['dynamic_over_static']:.4f}")
    steps = sum(float(e["seconds"]) for e in d.get("history") or [])  # type: ignore[union-attr]
    total = float(d["search_time"])  # type: ignore[arg-type]
    print(f"  search           {d['evaluations']} payloads tried ({d['planner_calls']} by the "
          f"planner) in {total:.2f} s: the verdicts {steps:.2f} s (the seconds after each step "
          f"above), the set-up {max(total - steps, 0.0):.2f} s (statics, the dynamics' payload "
          f"family; a fresh install's first run also compiles the planners)")

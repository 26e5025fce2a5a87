"""Options that several subcommands share, defined once (plan, payload, optimize)."""

from __future__ import annotations

import argparse


def add_problem_options(p: argparse.ArgumentParser, *, gridpoints: int, planner: str | None,
                        planner_help: str, system_default: str | None = None) -> None:
    """PATH.toml, --system, --force-limit, --planner, --gridpoints."""
    from torus_bench.model.system import SYSTEMS
    from torus_bench.planning.planners import planner_names

    p.add_argument("file", metavar="PATH.toml", help="path file (TOML, see docs/paths.md)")
    p.add_argument("--system", required=system_default is None, default=system_default,
                   metavar="{" + ",".join(SYSTEMS) + "}",
                   help="which robot system carries the bar"
                        + (f" (default {system_default})" if system_default else ""))
    p.add_argument("--force-limit", type=float, metavar="N", default=None,
                   help="pair only: bound on each grip force component of each hand [N] "
                        "(default: unbounded; the paper's bounded case is 200)")
    p.add_argument("--planner", default=planner, metavar="{" + ",".join(planner_names()) + "}",
                   help=planner_help)
    p.add_argument("--gridpoints", type=int, default=gridpoints, metavar="N",
                   help=f"grid points along the path (default {gridpoints})")

"""Options that several subcommands share, defined once (plan, payload, optimize)."""

from __future__ import annotations

import argparse


def add_problem_options(p: argparse.ArgumentParser, *, gridpoints: int, planner: str | None,
                        planner_help: str, system_default: str | None = None) -> None:
    """PATH.toml, --system, --force-limit, --grip, --friction, --moment-limit, --planner,
    --gridpoints."""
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
    add_grip_options(p)
    p.add_argument("--planner", default=planner, metavar="{" + ",".join(planner_names()) + "}",
                   help=planner_help)
    p.add_argument("--gridpoints", type=int, default=gridpoints, metavar="N",
                   help=f"grid points along the path (default {gridpoints})")


def add_grip_options(p: argparse.ArgumentParser) -> None:
    """--grip, --friction, --pad-half-height, --moment-limit (the pair's grip model,
    planning/grip.py)."""
    from torus_bench.planning.grip import DEFAULT_GRIP, GRIP_MODELS

    p.add_argument("--grip", default=DEFAULT_GRIP, metavar="{" + ",".join(GRIP_MODELS) + "}",
                   help="pair only: how the hands hold the bar (default world): world = "
                        "|f_x|, |f_z| <= F; bar = |f.e|, |f.n| <= F along/across the bar; cone "
                        "= pads on the end faces, 0 <= f_n <= F, |f.n| <= MU f_n (needs "
                        "--friction and --force-limit)")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="cone grip: Coulomb friction coefficient between pad and bar (> 0)")
    p.add_argument("--pad-half-height", type=float, default=None, metavar="M",
                   help="cone grip: half-height of the pad's contact patch [m]; a pad carries "
                        "|m| <= this x f_n (default: the bar's half-thickness, 0.018 m; inf: "
                        "no such bound)")
    p.add_argument("--moment-limit", type=float, default=None, metavar="NM",
                   help="pair only: bound on each hand's grip moment [N m] (any grip model)")


def grip_kwargs(args: argparse.Namespace) -> dict[str, object]:
    """The grip keyword arguments of plan / max_payload / optimize_path from parsed options."""
    return {"grip": args.grip, "friction": args.friction, "moment_limit": args.moment_limit,
            "pad_half_height": args.pad_half_height}


def check_grip(system: object, args: argparse.Namespace) -> None:
    """Bad grip options are bad input, before any work (raises LimitError, UnknownChoiceError)."""
    from torus_bench.planning.problem import Bounds

    Bounds.for_system(system, args.force_limit, **grip_kwargs(args))  # type: ignore[arg-type]

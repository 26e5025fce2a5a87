"""Options that several subcommands share, defined once (plan, payload, optimize)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from torus_bench.errors import LimitError, PayloadError
from torus_bench.model.limits import MOTOR_MODELS
from torus_bench.model.system import SYSTEMS
from torus_bench.model.system_file import system_file_names
from torus_bench.planning import planner_names
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.grip import DEFAULT_GRIP, GRIP_MODELS
from torus_bench.planning.limits import LimitSpec
from torus_bench.planning.pipeline import MIN_GRIDPOINTS
from torus_bench.planning.prechecks import MAX_ABS_GRAVITY, MAX_GRIDPOINTS, MAX_PAYLOAD_KG, grid_size_error
from torus_bench.progress import duration_text
from torus_bench.report.files import output_folder
from torus_bench.studies.sweep import WORKER_MEMORY_MB


def add_problem_options(p: argparse.ArgumentParser, *, gridpoints: int | None, planner: str | None,
                        planner_help: str, system_default: str | None = None,
                        gridpoints_help: str | None = None) -> None:
    """PATH.toml, --system, --force-limit, --grip, --friction, --moment-limit, --planner,
    --gridpoints."""
    p.add_argument("file", metavar="PATH.toml", help="path file (TOML, see docs/paths.md)")
    # SYSTEM, not argparse's choices: a system file's path is valid too, and an unknown name is
    # the handler's one line naming every system (studies.spatial.system_kind)
    # None: the spatial path file's own `system` key, else system_default (cli/spatial.py
    # chosen_system); neither is one line naming the choices
    p.add_argument("--system", default=None, metavar="SYSTEM",
                   help="which robot system carries the load (default: the `system` a spatial "
                        "path file names" + (f", else {system_default}" if system_default else "")
                        + f"): a planar system ({', '.join(SYSTEMS)}), a URDF system of "
                          f"robots/systems ({', '.join(system_file_names())}) or a system "
                          "file's path (docs/spatial.md)")
    p.set_defaults(planar_system=system_default)
    p.add_argument("--force-limit", type=float, metavar="N", default=None,
                   help="pair only: bound on each grip force component of each hand [N] "
                        "(default: unbounded; the paper's bounded case is 200)")
    add_grip_options(p)
    p.add_argument("--planner", default=planner, metavar="{" + ",".join(planner_names()) + "}",
                   help=planner_help)
    p.add_argument("--gridpoints", type=grid_points, default=gridpoints, metavar="N",
                   help=gridpoints_help or f"grid points along the path (default {gridpoints}; at "
                                           f"most {max_gridpoints()}, see planning/prechecks.py)")
    add_limit_options(p)


def add_limit_options(p: argparse.ArgumentParser, *, overrides: bool = False) -> None:
    """--joint-velocity-limit, --joint-acceleration-limit, --start-speed, --end-speed,
    --motor-model, --no-load-speed (defaults: the system's robots/mjcf/<folder>/limits.toml).
    overrides: options that replace a suite's per-case limits (read with `limit_overrides`;
    every default None: the case's own)."""
    rest = 0.0 if not overrides else None
    case = " (default: each case's [case.limits], else the system's)" if overrides else ""

    p.add_argument("--joint-velocity-limit", metavar="V", default=None,
                   help="|joint speed| <= V [rad/s]: one value for every joint or a comma list "
                        "in the system's joint order (theta, phi, psi per arm; the pair's six "
                        "include the passive right wrist); inf = none" + case)
    p.add_argument("--joint-acceleration-limit", metavar="A", default=None,
                   help="|joint acceleration| <= A [rad/s^2], one value or a comma list as above")
    p.add_argument("--start-speed", type=float, default=rest, metavar="SD",
                   help="path speed s' at the start [1/s] " + (case or "(default 0: from rest)"))
    p.add_argument("--end-speed", type=float, default=rest, metavar="SD",
                   help="path speed s' at the end [1/s] " + (case or "(default 0: to rest)"))
    p.add_argument("--motor-model", choices=MOTOR_MODELS, default=None,
                   help="peak: constant torque limits; linear: |tau| <= T (1 - |speed|/W), a DC "
                        "motor with back-EMF (default: the system's limits.toml, peak)")
    p.add_argument("--no-load-speed", metavar="W", default=None,
                   help="linear motors: no-load speed W [rad/s], one value or a comma list per "
                        "motor (default: the documented guesses in the system's limits.toml)")


def _numbers(option: str, text: str | None) -> float | tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise LimitError(f"{option} must be a number or comma-separated numbers, got {text!r}") from None
    return values[0] if len(values) == 1 else values


def limit_spec(args: argparse.Namespace):
    """The LimitSpec the options ask for (checked; lengths are checked against the system)."""
    return LimitSpec(joint_velocity=_numbers("--joint-velocity-limit", args.joint_velocity_limit),
                     joint_acceleration=_numbers("--joint-acceleration-limit",
                                                 args.joint_acceleration_limit),
                     motor_model=args.motor_model,
                     no_load_speed=_numbers("--no-load-speed", args.no_load_speed),
                     start_speed=args.start_speed, end_speed=args.end_speed)


def limit_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The LimitSpec fields the options (add_limit_options(overrides=True)) give, by name."""
    given = {"joint_velocity": _numbers("--joint-velocity-limit", args.joint_velocity_limit),
             "joint_acceleration": _numbers("--joint-acceleration-limit",
                                            args.joint_acceleration_limit),
             "motor_model": args.motor_model,
             "no_load_speed": _numbers("--no-load-speed", args.no_load_speed),
             "start_speed": args.start_speed, "end_speed": args.end_speed}
    return {k: v for k, v in given.items() if v is not None}


def add_grip_options(p: argparse.ArgumentParser, *, overrides: bool = False) -> None:
    """--grip, --friction, --pad-half-height, --grip-reserve, --moment-limit (the pair's grip,
    planning/grip.py). overrides: options that replace a suite's per-case grip (read with
    `grip_overrides`; default None: the case's own)."""
    p.add_argument("--grip", default=None if overrides else DEFAULT_GRIP,
                   metavar="{" + ",".join(GRIP_MODELS) + "}",
                   help=("the force-limited pair runs' grip model (default: each case's, else "
                         "world): world = " if overrides else
                         "pair only: how the hands hold the bar (default world): world = ")
                   + "|f_x|, |f_z| <= F; bar = |f.e|, |f.n| <= F along/across the bar; cone "
                        "= pads on the end faces, 0 <= f_n <= F, |f.n| <= MU f_n (needs "
                        "--friction and --force-limit)")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="cone grip: Coulomb friction coefficient between pad and bar (> 0)")
    p.add_argument("--pad-half-height", type=float, default=None, metavar="M",
                   help="cone grip: half-height of the pad's contact patch [m]; a pad carries "
                        "|m| <= this x f_n (default: the bar's half-thickness, 0.018 m; inf: "
                        "no such bound)")
    p.add_argument("--grip-reserve", type=float, default=None, metavar="R",
                   help="cone grip: fraction of the pads' friction and tipping capacity the "
                        "plan leaves unused, 0 <= R < 1 (default 0): |f.n| <= (1 - R) MU f_n, "
                        "|m| <= (1 - R) r f_n; at R = 0 a time-optimal plan holds the pads at "
                        "impending slip wherever the grip binds")
    p.add_argument("--moment-limit", type=float, default=None, metavar="NM",
                   help="pair only: bound on each hand's grip moment [N m] (any grip model)")


def grip_kwargs(args: argparse.Namespace) -> dict[str, object]:
    """The grip keyword arguments of plan / max_payload / optimize_path from parsed options."""
    return {"grip": args.grip, "friction": args.friction, "moment_limit": args.moment_limit,
            "pad_half_height": args.pad_half_height, "grip_reserve": args.grip_reserve}


def grip_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The grip keyword arguments the options (add_grip_options(overrides=True)) give."""
    return {k: v for k, v in grip_kwargs(args).items() if v is not None}


def bounds_from_args(system: Any, args: argparse.Namespace, limits: Any = None) -> Any:
    """The one place the command line's bounds become a Bounds value (planning.bounds): the
    force limit, the grip options, `limits` (a LimitSpec/MotionLimits; None: the system's
    defaults). Bad options are bad input, before any work (LimitError, UnknownChoiceError)."""
    return Bounds.for_system(system, args.force_limit, limits=limits, **grip_kwargs(args))


# --- value checks for argparse `type=`: a bad value is one line naming the option, exit 1 ---

MAX_BUDGET = 10_000  # planner calls (optimize, reproduce)
CALL_S = 0.5  # one planner call in the optimiser: 0.1-0.5 s (case 1, pair, N = 100-300)
MAX_REPEATS = 100  # timed solves per planner and problem (compare)
REPEAT_S = 1.7  # one repeat of the paper suite at N = 500: 40 timed solves, all planners (measured)


@dataclass(frozen=True)
class Cost:
    """What one unit of a count costs (time [s] or memory [MB]), for the message of a cap."""

    basis: str  # e.g. "up to 0.5 s per planner call"
    seconds: float = 0.0
    megabytes: float = 0.0

    def of(self, n: int) -> str:
        if self.megabytes:
            return f"would need about {n * self.megabytes / 1e3:.1f} GB"
        return f"would take about {duration_text(n * self.seconds)}"


BUDGET_COST = Cost(f"up to {CALL_S:g} s per planner call", seconds=CALL_S)
REPEATS_COST = Cost(f"{REPEAT_S:g} s per repeat of the paper suite at N = 500", seconds=REPEAT_S)


def workers_cost() -> Cost:
    return Cost(f"about {WORKER_MEMORY_MB} MB per worker process", megabytes=WORKER_MEMORY_MB)


def check_output(args: argparse.Namespace) -> None:
    """Every subcommand's `--out DIR`, before any work (torus_bench.cli.main calls it): created
    if missing and writable, else one line (OutputError). A folder that cannot be written
    fails now, not after minutes of computing what would go into it."""
    out = getattr(args, "out", None)
    if out is not None:
        output_folder(out)


def payload_kg(text: str) -> float:
    """--payload: a finite mass from 0 to prechecks.MAX_PAYLOAD_KG."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a mass in kg, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(str(PayloadError(value)))
    if value > MAX_PAYLOAD_KG:
        raise argparse.ArgumentTypeError(str(PayloadError(value, maximum=MAX_PAYLOAD_KG)))
    return value


def gravity(text: str) -> float:
    """--gravity: finite, |g| <= prechecks.MAX_ABS_GRAVITY (negative: the system upside down)."""
    return number(lo=-MAX_ABS_GRAVITY, hi=MAX_ABS_GRAVITY)(text)


def max_gridpoints() -> int:
    return MAX_GRIDPOINTS


def grid_points(text: str) -> int:
    """--gridpoints: an integer from solve.MIN_GRIDPOINTS to prechecks.MAX_GRIDPOINTS."""
    n = integer(lo=MIN_GRIDPOINTS)(text)
    why = grid_size_error(n)
    if why is not None:
        raise argparse.ArgumentTypeError(why)
    return n


def integer(lo: int | None = None, hi: int | None = None, *,
            cost: Cost | None = None) -> Callable[[str], int]:
    """An int in [lo, hi] (argparse type); `cost`: what each unit needs (time, memory), said
    in the message with the total when n is above hi."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            need = ""
            if cost is not None and hi is not None and value > hi:
                need = f" ({cost.basis}: {value} {cost.of(value)}, {hi} {cost.of(hi)})"
            raise argparse.ArgumentTypeError(f"must be an integer {_range(lo, hi)}{need}, "
                                             f"got {text!r}")
        return value

    return parse


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False
           ) -> Callable[[str], float]:
    """A finite float in [lo, hi] ((lo, hi] with lo_open) (argparse type)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        bad = (not math.isfinite(value) or (lo is not None and (value <= lo if lo_open else value < lo))
               or (hi is not None and value > hi))
        if bad:
            raise argparse.ArgumentTypeError(
                f"must be a finite number {_range(lo, hi, lo_open=lo_open)}, got {text!r}")
        return value

    return parse


def _range(lo: float | None, hi: float | None, *, lo_open: bool = False) -> str:
    if lo is not None and hi is not None:
        return f"{'>' if lo_open else '>='} {lo:g} and <= {hi:g}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"<= {hi:g}" if hi is not None else ""

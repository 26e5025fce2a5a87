"""The `torus-bench` command: thin; parse, call the API, print.

Each subcommand lives in `torus_bench/cli/<name>.py` and exposes `register(subparsers)`; its
handler returns the exit status (torus_bench.cli.exits). A new subcommand is a new module here
and its name in COMMAND_MODULES; each module imports its heavy parts inside its handler.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from typing import NoReturn

from torus_bench.cli.exits import EXIT_BAD_INPUT
from torus_bench.errors import TorusBenchError

# Order = order in `--help`.
COMMAND_MODULES: tuple[str, ...] = ("validate", "view", "models", "paths", "path", "plan", "compare",
                                     "payload", "optimize", "reproduce", "sweep", "map")


class OneLineParser(argparse.ArgumentParser):
    """Bad options are bad input: one line on stderr and exit 1, for every subcommand (not
    argparse's usage block and status 2, which `plan` and `payload` use for "infeasible")."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="torus-bench",
        description="Time-optimal motion of cooperating planar robots (TORUS rebuilt).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMAND_MODULES:
        # a missing command module is a broken install: fail loudly, never skip the command
        module = importlib.import_module(f"torus_bench.cli.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    if extras:  # name the subcommand whose options these are not
        parser.exit(EXIT_BAD_INPUT, f"torus-bench {args.command}: error: unrecognized arguments: "
                                    f"{' '.join(extras)}\n")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            status = int(args.handler(args))
        _summarise_warnings(args.command, caught)
        return status
    except TorusBenchError as exc:  # the error is the one line (warnings on the way are dropped)
        print(f"torus-bench {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"torus-bench {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`| head`): stop quietly, as Unix tools do
        try:  # so that the interpreter's final flush of stdout cannot fail either
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, AttributeError, ValueError):
            pass
        return 141  # 128 + SIGPIPE


def _summarise_warnings(command: str, caught: list[warnings.WarningMessage]) -> None:
    """Numerical warnings (numpy overflow, invalid value) as one line, not numpy's two per call
    site: inputs are checked so that none should occur; if one does, say where."""
    if not caught:
        return
    first = caught[0]
    where = f"{os.path.relpath(first.filename) if first.filename else '?'}:{first.lineno}"
    more = f" and {len(caught) - 1} more" if len(caught) > 1 else ""
    print(f"torus-bench {command}: warning: {first.category.__name__}: {first.message} ({where}){more}",
          file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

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

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[no-untyped-def, override]
        self._seen = list(sys.argv[1:] if args is None else args)  # for error()'s suggestion
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}{self._near_options()}\n")

    def _near_options(self) -> str:
        """' (--paylod: did you mean --payload?)' for the misspelt options of this command line:
        argparse reports a misspelt required option only as missing."""
        import difflib

        known = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
        typos = dict.fromkeys(a.split("=", 1)[0] for a in getattr(self, "_seen", [])
                              if a.startswith("--") and a.split("=", 1)[0] not in known)
        hints = [f"{t}: did you mean {m[0]}?" for t in typos
                 if (m := difflib.get_close_matches(t, known, n=1, cutoff=0.75))]
        return f" ({'; '.join(hints)})" if hints else ""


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

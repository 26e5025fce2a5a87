"""The `torus-bench` command: thin; parse, call the API, print.

Each subcommand lives in `torus_bench/commands/<name>.py` and exposes
`register(subparsers)`; its handler returns the exit status. Modules are imported only
when listed here, and each imports its heavy parts inside its handler.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from torus_bench.errors import TorusBenchError

# Order = order in `--help`.
COMMAND_MODULES: tuple[str, ...] = ("validate", "view", "models", "paths", "path", "plan", "compare",
                                     "payload", "optimize", "reproduce")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="torus-bench",
        description="Time-optimal motion of cooperating planar robots (TORUS rebuilt).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"torus_bench.commands.{name}")
        except ModuleNotFoundError as exc:  # a command being written in parallel: skip it
            if exc.name == f"torus_bench.commands.{name}":
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except TorusBenchError as exc:
        print(f"torus-bench {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"torus-bench {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

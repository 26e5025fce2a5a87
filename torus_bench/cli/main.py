"""The `torus-bench` command: thin; parse, call the API, print.

Each subcommand lives in `torus_bench/cli/<name>.py` and exposes `register(subparsers)`; its
handler returns the exit status (torus_bench.cli.exits). A new subcommand is a new module here
and its name in COMMAND_MODULES; each module imports its heavy parts inside its handler.

`torus-bench` alone prints the help (the list of subcommands) on stdout and exits 0;
`torus-bench --version` prints the installed package's version (provenance.py). Ctrl-C (SIGINT) anywhere, from
the imports on, is one line `torus-bench COMMAND: interrupted` and exit status 130 (128 +
SIGINT); what was written before is whole (report/files.py writes atomically).
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import importlib
import os
import sys
import warnings
from typing import NoReturn

from torus_bench.cli.exits import EXIT_BAD_INPUT, EXIT_OK
from torus_bench.errors import TorusBenchError
from torus_bench.interrupts import handled, raise_if_requested, recording

# Order = order in `--help`.
COMMAND_MODULES: tuple[str, ...] = ("validate", "view", "models", "paths", "path", "plan", "compare",
                                     "payload", "optimize", "reproduce", "sweep", "map", "compile")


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
        known = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
        typos = dict.fromkeys(a.split("=", 1)[0] for a in getattr(self, "_seen", [])
                              if a.startswith("--") and a.split("=", 1)[0] not in known)
        hints = [f"{t}: did you mean {m[0]}?" for t in typos
                 if (m := difflib.get_close_matches(t, known, n=1, cutoff=0.75))]
        return f" ({'; '.join(hints)})" if hints else ""


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="torus-bench",
        description="Time-optimal motion of cooperating robots (TORUS rebuilt): the paper's "
                    "planar arms and URDF arms (Franka Panda, UR5, a Panda pair).",
    )
    # here: inside main's try, as the subcommands' imports: a Ctrl-C while they load is the
    # one-line interrupt (this module's own top imports stay light: stdlib, exits, errors)
    from torus_bench.provenance import package_version

    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMAND_MODULES:
        # a missing command module is a broken install: fail loudly, never skip the command
        module = importlib.import_module(f"torus_bench.cli.{name}")
        module.register(sub)
    return parser


EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a command stopped by Ctrl-C


def main(argv: list[str] | None = None) -> int:
    argv_given = argv is not None  # else: the process's own command line
    argv = sys.argv[1:] if argv is None else list(argv)
    # the subcommand's name for the one line of an interrupt that comes before argparse is done
    command = next((a for a in argv if not a.startswith("-")), None)
    with recording():
        return _main(argv, argv_given, command)


def _main(argv: list[str], argv_given: bool, command: str | None) -> int:
    try:
        parser = build_parser()
        if not argv:  # bare `torus-bench`: what there is to run
            parser.print_help()
            return EXIT_OK
        args, extras = parser.parse_known_args(argv)
        command = args.command
        if extras:  # name the subcommand whose options these are not
            parser.exit(EXIT_BAD_INPUT, f"torus-bench {args.command}: error: unrecognized "
                                        f"arguments: {' '.join(extras)}\n")
        status = _run(args)
        raise_if_requested()  # a Ctrl-C swallowed on the way (interrupts.py) is not a success
        return status
    except BaseException as exc:
        if isinstance(exc, SystemExit) or not _interrupted(exc):
            raise
        handled()  # a SIGINT re-armed after a dropped one must not cut this line short
        who = f"torus-bench {command}" if command else "torus-bench"
        end_bar = "\n" if getattr(sys.stderr, "isatty", lambda: False)() else ""  # a bar's line
        print(f"{end_bar}{who}: interrupted", file=sys.stderr)
        if argv_given:
            return EXIT_INTERRUPTED
        # the process's own command line: end it here. CPython marks a KeyboardInterrupt that
        # passed through C code running Python (an extension's init, e.g. `import mujoco`) as
        # unhandled even when caught, and at exit kills itself with SIGINT (status -2, not
        # 130). What this run started is closed by now (the sweep's cluster included).
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(EXIT_INTERRUPTED)


def _interrupted(exc: BaseException | None) -> bool:
    """A KeyboardInterrupt, or an error it caused: a C extension's init interrupted by Ctrl-C
    raises "ImportError: initialization failed" from it."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _run(args: argparse.Namespace) -> int:
    # here: as package_version in build_parser (a Ctrl-C while it loads the planning layer)
    from torus_bench.cli.options import check_output

    try:
        check_output(args)  # --out before any work, for every subcommand that takes it
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            # an unclosed file is reported where the garbage collector happens to run, often in
            # a library far from the leak: not a numerical warning of this command (seen: a
            # scipy.sparse line, in a test process that had leaked a log file elsewhere)
            warnings.simplefilter("ignore", ResourceWarning)
            status = int(args.handler(args))
        _summarise_warnings(args.command, caught)
        return status
    except TorusBenchError as exc:  # the error is the one line (warnings on the way are dropped)
        print(f"torus-bench {args.command}: error: {exc}", file=sys.stderr)
        return 1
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

"""`torus-bench view RUN`: open a recording (or a run folder's recordings) in the Rerun viewer."""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from torus_bench.cli.options import integer
from torus_bench.errors import OutputError
from torus_bench.report.recording import check_recording


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="open a Rerun recording (.rrd) or a validate run folder in the viewer",
        description="Open a recording written by `torus-bench validate` in the Rerun viewer. "
                    "RUN is an .rrd file or a run folder (all its .rrd files). Prints the "
                    "`rerun ...` command, also with --web-viewer for a browser.",
    )
    p.add_argument("run", metavar="RUN", help=".rrd file or run folder")
    p.add_argument("--web", action="store_true",
                   help="serve the web viewer on 127.0.0.1 instead of the native viewer")
    p.add_argument("--port", type=integer(lo=1, hi=65534), default=9090,
                   help="web viewer port (default 9090; the gRPC proxy takes PORT + 1)")
    p.add_argument("--print-only", action="store_true",
                   help="only print the commands, do not start the viewer")
    p.set_defaults(handler=_run)


def recordings(run: Path) -> list[Path]:
    if run.is_file():
        if run.suffix != ".rrd":
            raise OutputError(f"{run}: not a Rerun recording (.rrd)")
        return [run]
    if run.is_dir():
        files = sorted(run.glob("*.rrd"))
        if not files:
            raise OutputError(f"{run}: no .rrd recordings in this folder")
        return files
    raise OutputError(f"{run}: no such file or folder")


def commands(files: list[Path], port: int = 9090) -> tuple[list[str], list[str]]:
    """The native and the web viewer command lines (the web one bound to 127.0.0.1)."""
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    names = [str(f) for f in files]
    native = [exe, *names]
    web = [exe, *names, "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port", str(port),
           "--port", str(port + 1)]
    return native, web


def web_url(port: int = 9090) -> str:
    """The page of the web viewer served by `commands(...)[1]`, connected to its gRPC proxy."""
    return f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Fproxy"


def _run(args: argparse.Namespace) -> int:
    files = recordings(Path(args.run))
    for f in files:  # a garbage file is bad input: one line, exit 1, not an empty viewer
        check_recording(f)
    native, web = commands(files, args.port)
    print("native viewer:  " + shlex.join(native))
    print("in a browser:   " + shlex.join(web))
    print(f"                (it opens {web_url(args.port)}; headless: use --serve-web instead of "
          "--web-viewer and open that address yourself)")
    if args.print_only:
        return 0
    chosen = web if args.web else native
    if not args.web and not any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY",
                                                              "WAYLAND_SOCKET")):
        # the native viewer needs a screen: say so in one line instead of its window error
        raise OutputError("no display for the native viewer (DISPLAY and WAYLAND_DISPLAY are "
                          "unset): use --web and open the page above, or --print-only")
    if not Path(chosen[0]).exists():
        raise OutputError(f"the rerun viewer is not installed ({chosen[0]}): pip install rerun-sdk")
    return subprocess.call(chosen)

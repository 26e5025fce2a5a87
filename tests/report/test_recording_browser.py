"""A recording opened as a person opens it: `torus-bench view --web`'s web viewer (served by the
rerun binary on 127.0.0.1) in headless Chromium at 1400 x 900, driven over the DevTools
protocol (tornado's websocket client, a dependency of distributed; no node, no playwright).

It must open on the motion's own timeline (not a log clock: the viewer's state, read from
its `viewer_state()`), with the recording's layout, and its plots must not be empty
(pixels of the screenshot). Skipped where no Chromium is installed (Debian: `apt-get install
chromium`); the web viewer renders with the software rasteriser there (STACK_NOTES, Rerun).
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (Debian: apt-get install chromium): "
                             "the recording is opened in a real browser")

WIDTH, HEIGHT = 1400, 900
LOAD_TIMEOUT_S = 300.0  # generous: the software rasteriser on 2 shared cores took 20-110 s
COLOURED_MIN = 0.01  # share of the plot area in colour: 0.0 for empty plots, 0.04-0.08 drawn
# GetStateResponse of the Viewer Control API, read off the wire (the SDK ships no schema):
# field 3 the active recording, its field 2 the time cursor, whose field 1.1 the timeline
TIMELINE_FIELD = (3, 2, 1, 1)
VIEW_NAME_FIELD = (5, 3)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _varint(b: bytes, i: int) -> tuple[int, int]:
    out = shift = 0
    while True:
        c = b[i]
        i += 1
        out |= (c & 0x7F) << shift
        shift += 7
        if c < 0x80:
            return out, i


def _fields(b: bytes) -> list[tuple[int, int, Any]]:
    """One protobuf message's (field, wire type, value); ValueError if `b` is not one."""
    i, out = 0, []
    while i < len(b):
        key, i = _varint(b, i)
        field, wire = key >> 3, key & 7
        if field == 0:
            raise ValueError("field 0")
        if wire == 0:
            value, i = _varint(b, i)
        elif wire == 1:
            value, i = b[i:i + 8], i + 8
        elif wire == 5:
            value, i = b[i:i + 4], i + 4
        elif wire == 2:
            n, i = _varint(b, i)
            value, i = b[i:i + n], i + n
        else:
            raise ValueError(f"wire type {wire}")
        if i > len(b):
            raise ValueError("truncated")
        out.append((field, wire, value))
    return out


def protobuf_strings(b: bytes, path: tuple[int, ...] = ()) -> list[tuple[tuple[int, ...], str]]:
    """Every printable string of a protobuf message with its field path (nested messages
    decoded where they parse as one)."""
    out: list[tuple[tuple[int, ...], str]] = []
    for field, wire, value in _fields(b):
        if wire != 2:
            continue
        p = (*path, field)
        if value and all(32 <= c < 127 or c >= 128 for c in value):
            try:
                out.append((p, value.decode()))
                continue
            except UnicodeDecodeError:
                pass
        try:
            out += protobuf_strings(value, p)
        except (ValueError, IndexError):
            pass
    return out


@contextmanager
def _process(cmd: list[str]) -> Iterator[subprocess.Popen[bytes]]:
    """A process in its own group, ended (group and all) on the way out."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        yield proc
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@contextmanager
def served(rrd: Path) -> Iterator[str]:
    """The web viewer of `torus-bench view --web` on free ports of 127.0.0.1; yields its page."""
    import rerun_cli

    from torus_bench.cli.view import web_url

    exe = str(Path(rerun_cli.__file__).with_name("rerun"))  # the binary, not the Python shim
    web, grpc = _free_port(), _free_port()
    with _process([exe, str(rrd), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port",
                   str(web), "--port", str(grpc)]):
        url = web_url(web).replace(f"%3A{web + 1}%2F", f"%3A{grpc}%2F")
        deadline = time.monotonic() + 60.0
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=5).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)
        yield url


class Page:
    """One Chromium tab over the DevTools protocol."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.n = 0

    async def call(self, method: str, **params: Any) -> dict[str, Any]:
        self.n += 1
        await self.ws.write_message(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(await self.ws.read_message())
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]

    async def screenshot(self) -> np.ndarray:
        import matplotlib.image as mpimg

        r = await self.call("Page.captureScreenshot", format="png")
        return mpimg.imread(io.BytesIO(base64.b64decode(r["data"])), format="png")[..., :3]

    async def viewer_state(self) -> bytes | None:
        r = await self.call("Runtime.evaluate", returnByValue=True,
                            expression="window._handle ? Array.from(window._handle.viewer_state()) : null")
        value = r.get("result", {}).get("value")
        return bytes(value) if value is not None else None


@contextmanager
def chromium() -> Iterator[int]:
    """Headless Chromium with the software rasteriser; yields its DevTools port (127.0.0.1)."""
    profile = tempfile.mkdtemp(prefix="torus-bench-chromium-")
    cmd = [CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", f"--window-size={WIDTH},{HEIGHT}",
           "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
           f"--user-data-dir={profile}", "--no-first-run", "--no-default-browser-check",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-default-apps", "--disable-extensions",
           # the page asks for web fonts: resolve no host but this machine's (offline anyway)
           "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1", "about:blank"]
    try:
        with _process(cmd):  # type: ignore[list-item]
            port_file = Path(profile) / "DevToolsActivePort"
            deadline = time.monotonic() + 60.0
            while not port_file.is_file() or not port_file.read_text().strip():
                if time.monotonic() > deadline:
                    raise TimeoutError("chromium did not open its DevTools port")
                time.sleep(0.2)
            yield int(port_file.read_text().split()[0])
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def coloured_share(img: np.ndarray) -> float:
    """Share of the plot columns (right two thirds, below the top bar, above the time panel)
    whose pixels are in colour: the grid, text and background are grey."""
    h, w, _ = img.shape
    region = img[int(0.05 * h):int(0.93 * h), w // 3:]
    return float(np.mean(region.max(axis=2) - region.min(axis=2) > 0.25))


async def _open(url: str, devtools: int, timeout: float) -> dict[str, Any]:
    from tornado.websocket import websocket_connect

    tabs = json.load(urllib.request.urlopen(f"http://127.0.0.1:{devtools}/json/list", timeout=10))
    ws_url = next(t["webSocketDebuggerUrl"] for t in tabs if t["type"] == "page")
    ws = await websocket_connect(ws_url, max_message_size=256 * 2**20)
    page = Page(ws)
    try:
        await page.call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT,
                        deviceScaleFactor=1, mobile=False)
        await page.call("Page.navigate", url=url)
        t0 = time.monotonic()
        first_timeline, names, share, img = None, [], 0.0, None
        while time.monotonic() - t0 < timeout:
            await asyncio.sleep(2.0)
            state = await page.viewer_state()
            if state is None:
                continue
            strings = protobuf_strings(state)
            timeline = next((s for p, s in strings if p == TIMELINE_FIELD), None)
            if timeline is not None and first_timeline is None:
                first_timeline = timeline  # what the viewer opened on
            names = [s for p, s in strings if p == VIEW_NAME_FIELD]
            img = await page.screenshot()
            share = coloured_share(img)
            if first_timeline is not None and names and share > COLOURED_MIN:
                break
        return {"timeline": first_timeline, "names": names, "coloured": share, "image": img,
                "seconds": time.monotonic() - t0}
    finally:
        ws.close()


@pytest.fixture(scope="module")
def opened(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from torus_bench.model.system import build_system
    from torus_bench.paths.files import load_path
    from torus_bench.planning.pipeline import plan
    from torus_bench.report.recording import record_case
    from torus_bench.resources import repo_root
    from torus_bench.sim.replay import replay

    system = build_system("left", 2.0)
    traj = plan(system, load_path(repo_root() / "validation" / "paths" / "case2.toml"), gridpoints=40)
    rrd = tmp_path_factory.mktemp("browser") / "case2.left.rrd"
    record_case(rrd, system, traj, replay(system, traj, timestep=0.001), title="case2.left")
    with served(rrd) as url, chromium() as devtools:
        result = asyncio.run(_open(url, devtools, LOAD_TIMEOUT_S))
    result["rrd"] = rrd
    return result


def test_recording_opens_on_the_motion_time(opened: dict[str, Any]) -> None:
    """The first timeline the viewer shows is the recording's own `time`, never a log clock."""
    from torus_bench.report.recording import TIMELINE

    assert opened["timeline"] == TIMELINE, opened["timeline"]


def test_recording_layout_and_plots_are_there(opened: dict[str, Any]) -> None:
    """The blueprint's views (by name) and plots that show data, within the time-out."""
    assert any(n.startswith("left joint angles [rad]") for n in opened["names"]), opened["names"]
    assert any(n.startswith("left_theta torque [N m]") for n in opened["names"])
    assert opened["coloured"] > COLOURED_MIN, (opened["coloured"], opened["seconds"])


def test_coloured_share_tells_empty_from_drawn() -> None:
    """The pixel measure can fail: a grey page (grid and text only) is not a drawn plot."""
    grey = np.full((HEIGHT, WIDTH, 3), 0.95)
    grey[::20] = 0.7  # grid lines
    assert coloured_share(grey) == 0.0
    drawn = grey.copy()
    drawn[200:260, WIDTH // 2:WIDTH // 2 + 400] = (31 / 255, 119 / 255, 180 / 255)
    assert coloured_share(drawn) > COLOURED_MIN

"""Rerun recordings: written without a viewer, read back with rr.chunk.RrdReader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.report.recording import read_recording, record_case, scalar_series
from torus_bench.resources import repo_root
from torus_bench.sim.replay import replay


@pytest.fixture(scope="module")
def pair_case():
    system = build_system("pair", 9.0718474)
    path = load_path(repo_root() / "validation" / "paths" / "case2.toml")
    traj = plan(system, path, Bounds.for_system(system, 300.0), gridpoints=60)
    rep = replay(system, traj, timestep=0.0005)
    return system, traj, rep


def test_recording_reads_back(pair_case, tmp_path: Path) -> None:
    """Entity paths, the number of 3-D frames logged, and the logged torques equal to the
    planned (and applied) ones, sample for sample."""
    system, traj, rep = pair_case
    out = tmp_path / "case.rrd"
    info = record_case(out, system, traj, rep, title="test")
    assert out.is_file() and not list(tmp_path.glob(".*tmp*"))
    data = read_recording(out)
    expected = {
        "world/planned/left_arm", "world/planned/right_arm", "world/planned/bar",
        "world/sim/left_arm", "world/sim/right_arm", "world/sim/bar", "world/path",
        "phase/mvc", "phase/trajectory", "phase/now", "saturation/plan", "saturation/sim",
        "grip/right/fx/planned", "grip/right/fx/sim", "grip/left/fz/bound_hi",
    }
    expected |= {f"joints/{j}/{w}" for j in system.joint_names for w in ("planned", "sim")}
    expected |= {f"tracking/{j}" for j in system.joint_names}
    expected |= {"world/bases", "phase/ticks", "phase/axes", "description"}
    expected |= {f"torque/{a}/{w}" for a in system.actuator_names
                 for w in ("planned", "applied", "limit_hi", "limit_lo")}
    assert expected <= set(data), expected - set(data)
    for entity in ("world/sim/bar", "world/planned/left_arm", "phase/now"):
        assert sum(b.num_rows for b in data[entity]) == info.frames
    assert info.frames == int(np.floor(traj.duration * 100 + 0.5)) + 1
    for k, motor in enumerate(system.actuator_names):
        t, v = scalar_series(data[f"torque/{motor}/planned"])
        assert t.size == traj.t.size
        assert np.allclose(t, traj.t, atol=1e-9)
        assert np.array_equal(v, traj.tau[:, k])
        t, v = scalar_series(data[f"torque/{motor}/applied"])
        assert np.array_equal(v, rep.ctrl[:, k])
    assert info.entities["torque/left_theta/planned"] == traj.t.size
    t, v = scalar_series(data["tracking/left_theta"])  # MuJoCo - plan [mrad], at every step
    assert t.size == rep.t.size and np.allclose(v, 1e3 * (rep.qpos[:, 0] - rep.ref.q[:, 0]))


def test_recording_has_only_the_motion_time(pair_case, tmp_path: Path) -> None:
    """No log clock (log_time, log_tick): the viewer can open on nothing but the motion's own
    time, which the blueprint's time panel names; every view name is short enough to be read
    whole at 1400 px; the arms have the colours of the PNGs (report/colours.py)."""
    from torus_bench.report.colours import ARM_RGB
    from torus_bench.report.recording import (
        TIMELINE,
        VIEW_NAME_MAX,
        _blueprint,
        _PhasePlane,
        view_names,
    )

    system, traj, rep = pair_case
    record_case(tmp_path / "case.rrd", system, traj, rep, title="test")
    columns = {name for batches in read_recording(tmp_path / "case.rrd").values() for b in batches
               for name in b.schema.names if ":" not in name and not name.startswith("rerun.")}
    assert columns == {TIMELINE}, columns
    box = (np.zeros(2), np.ones(2))
    bp = _blueprint(system, traj, rep, box, _PhasePlane.of(traj).box)
    assert bp.time_panel.timeline == TIMELINE
    names = view_names(bp)
    assert len(names) == 16 and "left joint angles [rad]: θ blue, φ orange, ψ green" in names
    long = [n for n in names if len(n) > VIEW_NAME_MAX]
    assert not long, long
    data = read_recording(tmp_path / "case.rrd")
    right = data["world/sim/right_arm"][0]
    colour = right.column("LineStrips3D:colors").to_pylist()[0][0]  # 0xRRGGBBAA
    assert colour == int.from_bytes(bytes((*ARM_RGB["right"], 255)), "big")


def test_mvc_is_one_curve_in_the_phase_plane(pair_case) -> None:
    """Where the MVC is off the top of the view it runs along the edge: one strip, not the
    pieces that looked like two curves (a cut there stays a cut without the clip)."""
    from torus_bench.report.recording import _PhasePlane

    _, traj, _ = pair_case
    phase = _PhasePlane.of(traj)
    assert np.any(phase.mvc > phase.top * 1.01)  # the MVC leaves this view
    assert len(phase.strips(phase.s_grid, phase.mvc, clip=True)) == 1
    assert len(phase.strips(phase.s_grid, phase.mvc)) > 1


def test_recording_without_replay(tmp_path: Path) -> None:
    system = build_system("left", 2.0)
    traj = plan(system, load_path(repo_root() / "validation" / "paths" / "case2.toml"), gridpoints=40)
    info = record_case(tmp_path / "plan.rrd", system, traj, None)
    data = read_recording(tmp_path / "plan.rrd")
    assert "world/planned/left_arm" in data and "world/sim/bar" not in data
    assert sum(b.num_rows for b in data["world/planned/bar"]) == info.frames


def _tiny_recording(path: Path) -> None:
    import rerun as rr

    rec = rr.RecordingStream("torus_bench", recording_id="tiny")
    rec.save(str(path))
    rec.set_time("time", duration=0.0)
    rec.log("x", rr.Scalars(1.0))
    rec.flush()
    rec.disconnect()


def test_view_prints_the_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from torus_bench.cli.main import main

    _tiny_recording(tmp_path / "a.rrd")
    assert main(["view", str(tmp_path), "--print-only"]) == 0
    out = capsys.readouterr().out
    assert "a.rrd" in out and "--web-viewer" in out and "127.0.0.1" in out
    assert main(["view", str(tmp_path / "missing.rrd"), "--print-only"]) == 1


def test_view_without_a_display_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """No screen: one clear line and exit 1, not the native viewer's window error."""
    from torus_bench.cli.main import main

    _tiny_recording(tmp_path / "a.rrd")
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(var, raising=False)
    assert main(["view", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "--web" in err[0]


@pytest.mark.parametrize("content", [b"", b"garbage" * 20, b"RRF2" + bytes(60)])
def test_view_refuses_what_is_not_a_recording(tmp_path: Path, content: bytes,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """An empty, a foreign or a broken .rrd: one line, exit 1 (not an empty viewer); a folder
    with one such file among good ones too."""
    from torus_bench.cli.main import main

    (tmp_path / "bad.rrd").write_bytes(content)
    assert main(["view", str(tmp_path / "bad.rrd"), "--print-only"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.rrd: not a readable Rerun recording" in err[0], err
    _tiny_recording(tmp_path / "good.rrd")
    assert main(["view", str(tmp_path), "--print-only"]) == 1
    assert main(["view", str(tmp_path / "good.rrd"), "--print-only"]) == 0


def test_contact_replay_is_recorded_and_drawn(tmp_path: Path) -> None:
    """A cone case's contact replay: its pads' forces (plan and MuJoCo) and slips are in the
    recording, sample for sample, and its figure is written."""
    from torus_bench.report.figures import save_contact_replay
    from torus_bench.sim.contact import contact_replay

    system = build_system("pair", 6.0)
    traj = plan(system, load_path(repo_root() / "validation" / "paths" / "case1.toml"),
                Bounds.for_system(system, 200.0, grip="cone", friction=0.5, grip_reserve=0.1),
                gridpoints=60, fine=2, refine=False)
    contact = contact_replay(traj)
    info = record_case(tmp_path / "c.rrd", system, traj, None, contact=contact)
    data = read_recording(tmp_path / "c.rrd")
    for hand in ("left", "right"):
        assert {f"contact/{hand}/f_n/planned", f"contact/{hand}/f_n/sim",
                f"contact/{hand}/f_t/sim", f"contact/{hand}/slip_mm"} <= set(data)
    t, v = scalar_series(data["contact/right/f_n/sim"])
    assert t.size == contact.f_n.shape[0] and np.array_equal(v, contact.f_n[:, 1])
    t, v = scalar_series(data["contact/left/slip_mm"])
    assert np.allclose(v, 1e3 * contact.slip[:, 0])
    assert info.entities["contact/left/f_n/planned"] == contact.f_n.shape[0]
    for pad in ("left_pad", "right_pad", "bar"):  # the pads and the held bar in the x-z view
        assert info.entities[f"world/contact/{pad}"] == info.frames
    from torus_bench.report.figure_check import figure_problems, saved_figures

    with saved_figures() as figs:
        save_contact_replay(contact, tmp_path / "c.png", force_limit=200.0)
    assert (tmp_path / "c.png").stat().st_size > 10_000
    fig = figs["c.png"]  # read at a glance, the squeeze limit on the f_n panels
    assert not figure_problems(fig), figure_problems(fig)
    assert any(line.get_label() == "squeeze limit F = 200 N" for line in fig.axes[0].lines)
    # the running means the figure draws: the valid part, each the mean of its window
    n = int(round(1e-3 / contact.timestep))
    mean = contact.windowed("f_n_ref")
    assert mean.shape[0] == contact.f_n.shape[0] - n + 1
    np.testing.assert_allclose(mean[[0, -1]], [contact.f_n_ref[:n].mean(axis=0),
                                               contact.f_n_ref[-n:].mean(axis=0)], rtol=1e-12)

"""MuJoCo's warnings are captured per run with their text (sim/mujoco_warnings.py), judged by the
validation, and never appended to MUJOCO_LOG.TXT in the working directory (issue 20)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.resources import repo_root

CASE1 = repo_root() / "validation" / "paths" / "case1.toml"
# A bar of 1e-12 kg: the left arm's wrist then moves almost nothing, MuJoCo's accelerations
# there blow up at once and it warns "Nan, Inf or huge value in QACC" (measured; 1e-9 kg does
# not warn). A cheap, real warning: 30 grid points, a 1 ms step.
TINY_KG = 1e-12


def _nan_model():
    """A one-slider model whose state is NaN: mj_step warns BADQPOS (and resets the state)."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint type="slide"/><geom size=".1"/></body></worldbody>'
        "</mujoco>")
    d = mujoco.MjData(m)
    d.qpos[0] = np.nan
    return m, d


def test_capture_collects_text_and_restores_the_previous_callback(tmp_path, monkeypatch) -> None:
    import mujoco

    from torus_bench.sim import mujoco_warnings

    monkeypatch.chdir(tmp_path)
    seen: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(seen.append)
    try:
        m, d = _nan_model()
        with mujoco_warnings.captured() as outer:
            with mujoco_warnings.captured() as inner:
                mujoco.mj_step(m, d)
        assert len(outer) == len(inner) == 1 and "QPOS" in outer[0]
        assert mujoco_warnings.counters(d) == {"mjWARN_BADQPOS": 1}
        assert seen == []  # captured, not passed on
        assert mujoco.get_mju_user_warning() == seen.append  # the previous callback is back
        m2, d2 = _nan_model()
        mujoco.mj_step(m2, d2)  # outside a capture: the previous callback gets it
        assert len(seen) == 1
    finally:
        mujoco.set_mju_user_warning(previous)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_capture_is_per_thread(tmp_path, monkeypatch) -> None:
    """The callback is process-global; each thread's capture gets its own warnings only."""
    import mujoco

    from torus_bench.sim import mujoco_warnings

    monkeypatch.chdir(tmp_path)
    got: dict[int, list[str]] = {}
    barrier = threading.Barrier(2)

    def work(i: int) -> None:
        m, d = _nan_model()
        with mujoco_warnings.captured() as messages:
            barrier.wait()  # both captures active at once
            if i == 0:
                mujoco.mj_step(m, d)
            barrier.wait()
        got[i] = list(messages)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert len(got[0]) == 1 and got[1] == []
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.fixture(scope="module")
def tiny_left_plan():
    return plan(build_system("left", TINY_KG), load_path(CASE1), gridpoints=30, fine=2)


def test_welded_replay_reports_a_warning_with_its_text(tiny_left_plan, tmp_path,
                                                       monkeypatch) -> None:
    from torus_bench.sim.replay import replay

    monkeypatch.chdir(tmp_path)
    r = replay(build_system("left", TINY_KG), tiny_left_plan, timestep=0.001)
    assert r.warning_count >= 1
    assert any("huge value in QACC" in text for text in r.warning_messages), r.warning_messages
    metrics = r.metrics()
    assert metrics["warning_count"] >= 1 and metrics["warning_messages"]
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_validation_fails_a_case_whose_replay_warned(tmp_path, monkeypatch) -> None:
    """validate: the case at 1e-12 kg FAILS "MuJoCo warnings" with MuJoCo's text in the
    check's detail, results.json and report.md; a profile that allows the warnings passes
    that check (the tolerance is the profile's)."""
    from dataclasses import replace

    from torus_bench.paths.suite import SuiteCase
    from torus_bench.report.validation import report_markdown, results_json
    from torus_bench.studies.validate import RunSpec, SuiteRun, load_profile, validate_case

    monkeypatch.chdir(tmp_path)
    profile = replace(load_profile("paper"), gridpoints=30, fine=2, timestep_s=0.001)
    case = SuiteCase(name="case1", path_file=CASE1, payloads_kg={})
    result = validate_case(RunSpec("case1", "left", TINY_KG), case, profile)
    check = {c.name: c for c in result.checks}["MuJoCo warnings"]
    text = "huge value in QACC"  # MuJoCo's own text, not only the counter's name
    assert not check.passed and check.value >= 1 and text in check.detail
    run = SuiteRun("tiny", profile, [result], None)
    assert text in results_json(run)
    assert text in report_markdown(run)
    lenient = replace(profile, tolerance={**profile.tolerance, "mujoco_warnings": 1e6})
    again = validate_case(RunSpec("case1", "left", TINY_KG), case, lenient)
    assert {c.name: c for c in again.checks}["MuJoCo warnings"].passed
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_contact_replay_reports_a_warning_and_the_hands_feedforward_none(tmp_path,
                                                                        monkeypatch) -> None:
    """Hands of 1e-14 kg make MuJoCo's accelerations blow up ("QACC": MuJoCo then resets the
    state and the run goes on, so only the warning tells); the model's own hands raise none
    (the hands' feedforward used to warn "Inertia matrix is too close to singular" from
    mj_setConst on every contact replay)."""
    from torus_bench.studies.validation.checks import warnings_check
    from torus_bench.studies.validation.profile import TOLERANCE_KEYS

    monkeypatch.chdir(tmp_path)
    from torus_bench.sim.contact import contact_replay

    traj = plan(build_system("pair", 6.0), load_path(CASE1),
                Bounds.for_system(build_system("pair", 6.0), 200.0, grip="cone", friction=0.5),
                gridpoints=30, fine=2)
    bad = contact_replay(traj, hand_mass=1e-14, hand_inertia=1e-14)
    assert bad.warning_count >= 1 and any("QACC" in t for t in bad.warning_messages)
    assert bad.metrics()["warning_messages"]
    assert not warnings_check("MuJoCo warnings (contact)", bad.warnings, bad.warning_messages,
                               TOLERANCE_KEYS).passed
    good = contact_replay(traj)
    assert good.warning_count == 0, good.warning_messages
    assert warnings_check("MuJoCo warnings (contact)", good.warnings, good.warning_messages,
                           TOLERANCE_KEYS).passed
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_no_mujoco_log_is_committed() -> None:
    root = repo_root()
    assert "MUJOCO_LOG.TXT" in (root / ".gitignore").read_text().split()
    import subprocess

    tracked = subprocess.run(["git", "-C", str(root), "ls-files", "MUJOCO_LOG.TXT"],
                             capture_output=True, text=True, check=False).stdout
    assert tracked.strip() == ""


def test_distinct_messages_are_capped() -> None:
    from torus_bench.sim import mujoco_warnings

    texts = [f"w{i}" for i in range(mujoco_warnings.MAX_MESSAGES + 5)] * 2
    out = mujoco_warnings.distinct(texts)
    assert len(out) == mujoco_warnings.MAX_MESSAGES + 1 and out[-1].startswith("... and 5 more")
    assert mujoco_warnings.warning_count({"mjWARN_INERTIA": 3}, ["a"]) == 3
    assert mujoco_warnings.warning_count({}, ["a", "b"]) == 2
    assert mujoco_warnings.warning_count({}, []) == 0

"""Verdicts, the negative control and `torus-bench validate` (issue 6)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.errors import TorusBenchError
from torus_bench.paths.suite import load_suite
from torus_bench.resources import repo_root
from torus_bench.studies.validate import (
    ERROR,
    FAIL,
    PASS,
    ProfileError,
    RunSpec,
    control_spec,
    load_profile,
    run_specs,
    validate_case,
)

PATHS = repo_root() / "validation" / "paths"
PAPER = load_profile("paper")
FAST = replace(PAPER, gridpoints=60)  # same replay and tolerances, a coarser (cheaper) plan


@pytest.fixture(scope="module")
def suite():
    return load_suite("paper")


def test_paper_profile_states_its_tolerances() -> None:
    tol = PAPER.tolerance
    assert tol["joint_error_rad"] == 1e-3 and tol["position_error_m"] == 1e-3
    assert tol["grip_force_n"] == 2.0 and tol["grip_force_rel"] == 0.01
    assert tol["inverse_dynamics_nm"] == 1e-6
    assert PAPER.negative_control is not None and PAPER.negative_control.limit_scale > 1
    assert PAPER.timestep_s <= 0.001


def test_the_paper_profile_keeps_its_n_m_per_rad_gains(tmp_path: Path) -> None:
    """The planar profile's PD is unchanged by the spatial one's acceleration gains: 2000 N m/rad,
    120 N m s/rad at the shoulders, scaled by each motor's limit; the acceleration keys are
    not planar keys (refused by name)."""
    assert (PAPER.kp, PAPER.kd, PAPER.gain_scaling) == (2000.0, 120.0, "limit")
    gains = PAPER.gains(np.array([452.0, 226.0, 67.8]))
    np.testing.assert_allclose(gains.kp, 2000.0 * np.array([1.0, 0.5, 0.15]))
    np.testing.assert_allclose(gains.kd, 120.0 * np.array([1.0, 0.5, 0.15]))
    bad = tmp_path / "accel.toml"
    bad.write_text("[replay]\nkp_per_s2 = 40000.0\n")
    with pytest.raises(ProfileError, match="unknown key 'kp_per_s2'"):
        load_profile(bad)


def test_bad_profiles(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[tolerance]\njoint_error = 1e-3\n')
    with pytest.raises(ProfileError, match="unknown key 'joint_error'"):
        load_profile(bad)
    bad.write_text('[negative_control]\ncase = "case1"\nsystem = "left"\npayload_kg = 20.0\n'
                   'limit_scale = 0.9\n')
    with pytest.raises(ProfileError, match="limit_scale"):
        load_profile(bad)
    bad.write_text('[replay]\ngain_scaling = "mass"\n')
    with pytest.raises(ProfileError, match="choose one of: limit, uniform"):
        load_profile(bad)
    with pytest.raises(ValueError, match="choose one of: paper"):
        load_profile("nope")


def test_run_specs_of_the_paper_suite(suite) -> None:
    labels = [s.label for s in run_specs(suite, PAPER)]
    assert labels == ["case1.left", "case1.right", "case1.pair", "case1.pair_f200",
                      "case2.left", "case2.right", "case2.pair",
                      "case3.left", "case3.right", "case3.pair"]
    spec = control_spec(PAPER)
    assert spec is not None and spec.control and spec.limit_scale == PAPER.negative_control.limit_scale


@pytest.mark.parametrize("system,payload,limit", [("left", 2.7215542, None), ("right", 2.7215542, None),
                                                  ("pair", 9.0718474, 300.0)])
def test_a_feasible_plan_of_each_system_passes(suite, system: str, payload: float,
                                               limit: float | None) -> None:
    result = validate_case(RunSpec("case2", system, payload, limit), suite.case("case2"), FAST)
    print(result.summary(), result.failed_checks())
    assert result.verdict == PASS, (result.failed_checks(), result.error)
    names = {c.name for c in result.checks}
    assert {"joint tracking error", "grip force sim vs plan", "torque demanded beyond limits",
            "mj_inverse vs plan (null space removed)"} <= names
    assert result.metrics["inverse_dynamics"]["projected_max_nm"] < 1e-6
    if limit is not None:
        assert "grip force vs force limit" in names and "loop closure" in names


def test_the_negative_control_fails(suite) -> None:
    """~110% of the left arm's maximum payload on case 1, planned with limits x 1.25, replayed
    with the true limits: infeasible with the true limits, and the replay FAILS."""
    spec = control_spec(FAST)
    assert spec is not None
    result = validate_case(spec, suite.case(spec.case), FAST)
    assert result.metrics["infeasible_at_true_limits"] is True
    assert result.verdict == FAIL
    failed = result.failed_checks()
    assert "torque demanded beyond limits" in failed and "joint tracking error" in failed


def test_infeasible_payload_fails_and_payload_zero_is_an_error(suite) -> None:
    result = validate_case(RunSpec("case1", "left", 25.0), suite.case("case1"), FAST)
    assert result.verdict == FAIL and result.failed_checks() == ["plan feasible"]
    zero = validate_case(RunSpec("case2", "left", 0.0), suite.case("case2"), FAST)
    assert zero.verdict == ERROR and "payload 0 kg cannot be simulated" in (zero.error or "")


SMALL_SUITE = """
name = "small"
[[case]]
path = "{paths}/case2.toml"
payloads_kg = {{ left = 2.7215542, pair = 9.0718474 }}
force_limit_n = 300.0
force_limited_payload_kg = 9.0718474
"""


def _files(tmp_path: Path, payload_left: float = 2.7215542) -> tuple[Path, Path]:
    suite = tmp_path / "small.toml"
    suite.write_text(SMALL_SUITE.format(paths=PATHS).replace("2.7215542", str(payload_left)))
    profile = tmp_path / "fast.toml"
    text = (repo_root() / "validation" / "profiles" / "paper.toml").read_text()
    profile.write_text(text.replace("gridpoints = 200", "gridpoints = 60"))
    return suite, profile


def test_validate_json_has_one_entry_per_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    suite, profile = _files(tmp_path)
    out = tmp_path / "run"
    status = main(["validate", "--suite", str(suite), "--profile", str(profile), "--out", str(out),
                   "--json"])
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert status == 0, data
    assert [c["label"] for c in data["cases"]] == ["case2.left", "case2.pair", "case2.pair_f300"]
    assert all(c["verdict"] == PASS for c in data["cases"]) and data["passed"] is True
    control = data["negative_control"]
    assert control["verdict"] == FAIL and control["ok"] is True  # case1 from validation/paths
    assert "done" in captured.err  # the progress bar on stderr
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["n_cases"] == 3
    report = (out / "report.md").read_text()
    assert "| case2 | pair | 9.07185 | 300 |" in report and "Negative control" in report
    for label in ("case2.left", "case2.pair", "case2.pair_f300", "case1.left_control"):
        assert (out / f"{label}.rrd").is_file()
        assert (out / "figures" / f"{label}_phase.png").is_file()
        assert (out / "figures" / f"{label}_torques.png").is_file()
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]


def test_validate_exits_nonzero_when_a_case_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    suite, profile = _files(tmp_path, payload_left=40.0)  # far beyond the left arm's capacity
    status = main(["validate", "--suite", str(suite), "--profile", str(profile), "--out",
                   str(tmp_path / "run"), "--no-record", "--no-figures", "--no-control"])
    out = capsys.readouterr().out
    assert status == 1
    assert "FAIL" in out and "case2.left: FAIL: plan feasible" in out


OPTIONS_SUITE = """
name = "options"
[[case]]
path = "{paths}/case2.toml"
payloads_kg = {{ left = 2.0 }}
force_limit_n = 300.0
force_limited_payload_kg = 5.0
grip = "bar"
moment_limit_nm = 200.0
[case.limits]
joint_velocity_rad_s = 6.0
"""


def test_case_limits_and_grip_are_honoured_and_motor_control_is_shown(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, profile = _files(tmp_path)
    suite = tmp_path / "options.toml"
    suite.write_text(OPTIONS_SUITE.format(paths=PATHS))
    specs = run_specs(load_suite(suite), load_profile(profile))
    assert [s.label for s in specs] == ["case2.left", "case2.pair_f300"]
    assert all(s.limits is not None and s.limits.joint_velocity == 6.0 for s in specs)
    assert specs[1].grip == {"grip": "bar", "friction": None, "pad_half_height": None,
                             "grip_reserve": None, "moment_limit": 200.0}
    # the CLI's --grip replaces the case's grip
    from torus_bench.studies.validate import with_grip

    over = run_specs(load_suite(suite), with_grip(load_profile(profile), "world", None, False))
    assert over[1].grip is None

    out = tmp_path / "run"
    status = main(["validate", "--suite", str(suite), "--profile", str(profile), "--out", str(out),
                   "--no-record", "--no-figures"])
    text = capsys.readouterr().out
    data = json.loads((out / "results.json").read_text())
    assert status == 0, text
    left, pair = data["cases"]
    assert left["metrics"]["plan"]["limits"]["joint_velocity_limit"]["left_theta"] == 6.0
    assert pair["metrics"]["plan"]["limits"]["joint_velocity_limit"]["right_psi"] == 6.0
    assert pair["metrics"]["plan"]["grip"]["grip"] == "bar"
    assert pair["metrics"]["plan"]["grip"]["moment_limit"] == 200.0
    assert "grip wrenches vs the bar model" in [c["name"] for c in pair["checks"]]
    # the motor negative control: in the text and in report.md, not only in the JSON
    assert data["motor_control"]["verdict"] == FAIL and data["motor_control"]["ok"] is True
    assert "motor negative control case1.left_motor_control" in text and "FAIL as expected" in text
    report = (out / "report.md").read_text()
    assert "## Motor negative control" in report
    assert "`case1.left_motor_control`" in report and "### case1.left_motor_control: FAIL" in report


def test_profile_grip_reserve_is_read_and_checked(tmp_path) -> None:
    from torus_bench.studies.validate import load_profile

    good = tmp_path / "good.toml"
    good.write_text('name = "g"\nsuite = "paper"\n[plan]\ngrip = "cone"\nfriction = 0.5\n'
                    'grip_reserve = 0.1\n', encoding="utf-8")
    profile = load_profile(good)
    assert profile.grip_reserve == 0.1 and profile.as_dict()["plan"]["grip_reserve"] == 0.1
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\nsuite = "paper"\n[plan]\ngrip = "cone"\nfriction = 0.5\n'
                   'grip_reserve = 1.2\n', encoding="utf-8")
    with pytest.raises(TorusBenchError, match=r"bad\.toml:6 \[plan\.grip_reserve\]"):
        load_profile(bad)


def test_contact_flag_takes_a_suite_cases_own_cone_grip(tmp_path) -> None:
    """`validate --contact` on a suite whose force-limited case brings its own cone grip (and
    reserve) is accepted and replays that case by contact; an explicit non-cone --grip with
    --contact is still bad input."""
    from torus_bench.errors import LimitError
    from torus_bench.studies.validate import load_profile, with_grip

    suite = tmp_path / "cone.toml"
    suite.write_text(
        'name = "cone"\n[[case]]\nname = "case1"\n'
        f'path = "{repo_root() / "validation" / "paths" / "case1.toml"}"\n'
        'payloads_kg = { left = 4.53592 }\nforce_limit_n = 200.0\n'
        'force_limited_payload_kg = 9.0718474\ngrip = "cone"\nfriction = 0.5\ngrip_reserve = 0.1\n',
        encoding="utf-8")
    profile = load_profile("paper")
    assert with_grip(profile, None, None, True, suite_has_cone=True).contact
    with pytest.raises(LimitError, match="cone"):
        with_grip(profile, "world", None, True, suite_has_cone=True)
    with pytest.raises(LimitError, match="cone"):
        with_grip(profile, None, None, True)
    out = tmp_path / "run"
    assert main(["validate", "--suite", str(suite), "--profile", "paper", "--contact", "--out",
                 str(out), "--no-record", "--no-figures", "--no-control", "--json"]) == 0
    cases = {c["label"]: c for c in json.loads((out / "results.json").read_text())["cases"]}
    checks = {ch["name"]: ch for ch in cases["case1.pair_f200"]["checks"]}
    assert checks["pad-bar slip (contact)"]["passed"]
    assert cases["case1.pair_f200"]["metrics"]["replay_contact"]["grip_reserve"] == 0.1


# --- issue 20: verdicts that are right on any path ---------------------------------------------

def _contact(slip_m: float, blowup: str | None, *, steps: int = 20):
    """A synthetic ContactReplay: both pads slide linearly to `slip_m`; after a blow-up the
    second half of the states was never reached (NaN), as in sim/contact.py."""
    import numpy as np

    from torus_bench.sim.contact import ContactReplay

    K = steps + 1
    slip = np.linspace(0.0, slip_m, K)[:, None].repeat(2, axis=1)
    pose = np.zeros((K, 3))
    if blowup is not None:
        slip[K // 2:] = np.nan
        pose[K // 2:] = np.nan
    z2, zs = np.zeros((K, 2)), np.zeros((steps, 2))
    return ContactReplay(
        friction_plan=0.5, friction_sim=0.5, grip_reserve=0.1, payload=10.0, timestep=1e-4,
        t=np.arange(K) * 1e-4, pose=pose, pose_ref=np.zeros((K, 3)), slip=slip, normal_shift=z2,
        tilt=z2, f_n=zs + 100.0, f_t=zs, moment=zs, f_n_ref=zs + 100.0, f_t_ref=zs, moment_ref=zs,
        joint_error=np.zeros((K, 6)), ctrl=np.zeros((steps, 6)), demand=np.zeros((steps, 6)),
        limits=np.ones(6), lost_contact_steps=np.zeros(2, dtype=int), blowup=blowup,
        warnings={}, wall_time=0.0)


def _contact_checks_with(monkeypatch, held, half):
    """contact_checks on a stand-in plan with the two replays given (held: MuJoCo's friction
    = the plan's; half: the control)."""
    from types import SimpleNamespace

    import torus_bench.studies.validation.checks as checks_module
    from torus_bench.studies.validate import contact_checks

    # where contact_checks looks it up (imported at the top of validation/checks.py)
    monkeypatch.setattr(checks_module, "contact_replay",
                        lambda traj, friction=None, **kw: held if friction is None else half)
    traj = SimpleNamespace(bounds=SimpleNamespace(friction=0.5))
    checks, _ = contact_checks(traj, PAPER, {})
    return {c.name: c for c in checks}


BLOWUP = "speed 12.8 rad/s or m/s > 12.8 at t = 1.4000 s"


def test_a_half_friction_control_that_blows_up_has_slipped(monkeypatch) -> None:
    """The control loses the bar so fast that the replay stops at its blow-up guard (as on
    held-out paths: `completed: false`, slip None): it slipped, and the case passes (on main
    it read "did not slip" and failed every case). The check can still fail (a control that
    completes with 0.5 mm < 1 mm has not slipped), and a replay with the plan's friction that
    blows up fails (completed, slip) even when its control blew up too."""
    checks = _contact_checks_with(monkeypatch, _contact(1e-5, None), _contact(2e-4, BLOWUP))
    half = checks["half-friction control slips"]
    assert half.passed and "blow-up guard" in half.detail
    assert half.value is not None and half.value < PAPER.tolerance["slip_m"]  # slid little yet
    assert all(c.passed for c in checks.values()), [c for c in checks.values() if not c.passed]

    held = _contact_checks_with(monkeypatch, _contact(1e-5, None), _contact(5e-4, None))
    assert not held["half-friction control slips"].passed
    slid = _contact_checks_with(monkeypatch, _contact(1e-5, None), _contact(2e-3, None))
    assert slid["half-friction control slips"].passed
    blown = _contact_checks_with(monkeypatch, _contact(1e-5, BLOWUP), _contact(2e-4, BLOWUP))
    assert not blown["contact replay completed"].passed
    assert not blown["pad-bar slip (contact)"].passed


def _random_case(tmp_path: Path, seed: int):
    from torus_bench.paths.files import path_to_toml
    from torus_bench.paths.random import random_path
    from torus_bench.paths.suite import SuiteCase

    file = tmp_path / f"random{seed}.toml"
    file.write_text(path_to_toml(random_path(seed)), encoding="utf-8")
    return SuiteCase(name=f"random{seed}", path_file=file, payloads_kg={})


# Light payloads are the fast motions where the welded replay's grip error at 0.25 ms is
# largest (on main, 60 grid points: 4.5 / 4.1 N against 2 N at 1 kg and 200 N); heavy ones
# just under the pair's maxima there (200 N: 39.95 kg on every seed; unbounded: 116 to 135 kg).
@pytest.mark.parametrize("seed", [7, 19])
def test_welded_grip_force_check_holds_on_random_paths(tmp_path: Path, seed: int) -> None:
    case = _random_case(tmp_path, seed)
    for payload, limit in ((1.0, 200.0), (1.0, None), (38.0, 200.0), (110.0, None)):
        result = validate_case(RunSpec(case.name, "pair", payload, limit), case, FAST)
        checks = {c.name: c for c in result.checks}
        grip = checks["grip force sim vs plan"]
        assert grip.passed, (seed, payload, limit, grip)
        # by a margin: the extrapolated error is well inside the tolerance
        assert grip.value < 0.5 * grip.limit, (seed, payload, limit, grip)
        assert result.verdict == PASS, (seed, payload, limit, result.failed_checks())


def test_welded_grip_force_check_can_fail(tmp_path: Path) -> None:
    """A plan whose grip forces are off by 3% of its largest one (4x the 1% tolerance): the
    error is there at every step size, the extrapolated check fails."""
    from torus_bench.model.system import build_system
    from torus_bench.planning.pipeline import plan
    from torus_bench.sim.replay import replay
    from torus_bench.studies.validate import grip_force_check

    case = _random_case(tmp_path, 7)
    system = build_system("pair", 1.0)
    traj = plan(system, case.load_path(), gridpoints=60, fine=10)
    gains = FAST.gains(system.model_torque_limits)
    reps = [replay(system, traj, gains=gains, timestep=dt)
            for dt in (FAST.timestep_s, 0.5 * FAST.timestep_s)]
    assert grip_force_check(*reps, FAST.tolerance).passed
    off = [replace(r, grip_ref=r.grip_ref + 0.03 * r.grip_force_scale) for r in reps]
    check = grip_force_check(*off, FAST.tolerance)
    assert not check.passed and check.value > 2.0 * check.limit

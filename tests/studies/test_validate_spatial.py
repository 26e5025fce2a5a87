"""Spatial verdicts (studies/validate_spatial.py), the spatial suite and profile, and
`torus-bench validate --suite spatial` end to end on the Panda cases."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from torus_bench.cli.main import main
from torus_bench.errors import InfeasibleError, ProfileError, SuiteFileError, UnknownChoiceError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_suite import is_spatial_suite, load_spatial_suite
from torus_bench.resources import repo_root
from torus_bench.sim.feedback import InertiaGains
from torus_bench.sim.replay import Gains
from torus_bench.studies.validate_spatial import (
    ERROR,
    FAIL,
    PASS,
    SpatialRunSpec,
    control_case,
    load_case_path,
    load_spatial_profile,
    max_payload,
    plan_motion,
    run_spatial_suite,
    validate_spatial_case,
)

SPATIAL = repo_root() / "validation" / "paths" / "spatial"
PROFILE = load_spatial_profile("spatial")
FAST = replace(PROFILE, gridpoints=120)  # the profile's replay and tolerances, a coarser plan


@pytest.fixture(scope="module")
def suite():
    return load_spatial_suite("spatial")


def test_the_suite_has_two_panda_paths_and_three_pair_paths(suite) -> None:
    systems = {c.name: c.system for c in suite.cases}
    assert systems == {"panda_reach": "panda", "panda_wave": "panda", "lift": "panda-pair",
                       "transfer": "panda-pair", "rotate": "panda-pair"}
    assert is_spatial_suite("spatial") and not is_spatial_suite("paper")
    assert not is_spatial_suite("no-such-suite")  # the planar reader says why


@pytest.mark.parametrize("name", ["panda_reach", "panda_wave"])
def test_the_panda_payloads_are_near_their_maxima(suite, name: str) -> None:
    """At the suite's planning grid: the payload within 2% below the bisected maximum, which
    plans, while 0.02 kg above it does not."""
    case = suite.case(name)
    system = build_spatial_system(case.system)
    path = load_case_path(case)
    top = max_payload(system, path, PROFILE)
    assert 0.98 * top <= case.payload_kg <= top
    assert top == pytest.approx(case.max_payload_kg, abs=2 * PROFILE.payload_tol_kg)
    plan_motion(system.with_payload(top), path, PROFILE)
    with pytest.raises(InfeasibleError):
        plan_motion(system.with_payload(top + 2 * PROFILE.payload_tol_kg), path, PROFILE)


def test_a_pair_case_passes_and_above_its_maximum_fails(suite) -> None:
    """The pair on the lift near its maximum (35 kg; 36.0 kg measured at 200 grid points):
    planned with the internal wrench, replayed with the welds closing the chain, PASS with the
    loop closed; 10% above the maximum the plan itself is refused (FAIL, "plan feasible")."""
    case = suite.case("lift")
    ok = validate_spatial_case(SpatialRunSpec("lift", "panda-pair", 35.0), case, FAST,
                               measure_max=False)
    assert ok.verdict == PASS, ok.failed_checks()
    checks = {c.name: c for c in ok.checks}
    assert checks["loop closure (weld position)"].value < 0.1 * checks[
        "loop closure (weld position)"].limit  # by a margin
    heavy = validate_spatial_case(SpatialRunSpec("lift", "panda-pair", 40.0), case, FAST,
                                  measure_max=False)
    assert heavy.verdict == FAIL and heavy.failed_checks() == ["plan feasible"]


def test_a_payload_above_the_maximum_fails(suite) -> None:
    res = validate_spatial_case(SpatialRunSpec("panda_reach", "panda", 6.0),
                                suite.case("panda_reach"), FAST, measure_max=False)
    assert res.verdict == FAIL and res.failed_checks() == ["plan feasible"]


def test_the_control_fails_and_the_case_passes(suite) -> None:
    case = suite.case("panda_reach")
    ok = validate_spatial_case(SpatialRunSpec("panda_reach", "panda", 5.2), case, FAST,
                               measure_max=False)
    assert ok.verdict == PASS, ok.failed_checks()
    ctrl = validate_spatial_case(SpatialRunSpec("panda_reach", "panda", 1.1 * 5.24, 1.25,
                                                control=True), case, FAST, measure_max=False)
    assert ctrl.verdict == FAIL and ctrl.metrics["infeasible_at_true_limits"] is True
    assert "torque demanded beyond limits" in ctrl.failed_checks()


@pytest.mark.parametrize("edit,message", [
    (("payload_factor = 1.1", "payload_factor = 0.9"), "payload_factor must be > 1"),
    (("limit_scale = 1.25", "limit_scale = 1.0"), "limit_scale must be > 1"),
    (('cases = ["panda_reach", "lift"]', "cases = []"), "cases must be a non-empty list"),
    (('kind = "spatial"', 'kind = "planar"'), "kind = 'spatial'"),
    (("joint_error_rad = 1e-3", "joint_eror_rad = 1e-3"), "joint_eror_rad"),
    (("kd_per_s = 400.0", "kd_per_s = 400.0\nkd_nms_per_rad = 120.0"),
     r"acceleration units \(kp_per_s2, kd_per_s.*N m/rad \(kd_nms_per_rad\), not both"),
    (("kd_per_s = 400.0", 'kd_per_s = 400.0\ngain_scaling = "limit"'), "not both"),
    (("kp_per_s2 = 40000.0", "kp_per_s2 = -1.0"), "kp_per_s2 must be a finite number >= 0"),
])
def test_bad_profiles_are_one_typed_error(tmp_path: Path, edit: tuple[str, str],
                                          message: str) -> None:
    text = (repo_root() / "validation" / "profiles" / "spatial.toml").read_text()
    assert edit[0] in text
    file = tmp_path / "bad.toml"
    file.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(ProfileError, match=message) as info:
        load_spatial_profile(file)
    assert str(file) in str(info.value)


def test_the_profile_gains_are_in_acceleration_units_and_the_old_keys_still_read(
        tmp_path: Path) -> None:
    """The shipped profile: InertiaGains 40000 1/s^2, 400 1/s (also the default when [replay]
    gives no gains); a profile of one's own with the N m/rad keys gets per-motor Gains as
    before (the Panda's 12 N m wrists 12/87 of the 87 N m joints' gains, "limit")."""
    panda = build_spatial_system("panda")
    assert PROFILE.replay_gains(panda) == InertiaGains(40000.0, 400.0)
    assert PROFILE.as_dict()["replay"] == {"timestep_s": 0.00025, "kp_per_s2": 40000.0,
                                           "kd_per_s": 400.0}
    text = (repo_root() / "validation" / "profiles" / "spatial.toml").read_text()
    file = tmp_path / "mine.toml"
    file.write_text(text.replace("kp_per_s2 = 40000.0\nkd_per_s = 400.0\n", ""))
    assert load_spatial_profile(file).replay_gains(panda) == InertiaGains(40000.0, 400.0)
    file.write_text(text.replace("kp_per_s2 = 40000.0\nkd_per_s = 400.0\n",
                                 "kp_nm_per_rad = 200.0\nkd_nms_per_rad = 5.0\n"))
    mine = load_spatial_profile(file)
    gains = mine.replay_gains(panda)
    assert isinstance(gains, Gains)
    assert gains.kp == pytest.approx([200.0] * 4 + [200.0 * 12 / 87] * 3)
    assert gains.kd == pytest.approx([5.0] * 4 + [5.0 * 12 / 87] * 3)
    assert mine.as_dict()["replay"] == {"timestep_s": 0.00025, "kp_nm_per_rad": 200.0,
                                        "kd_nms_per_rad": 5.0, "gain_scaling": "limit"}


def test_unstable_gains_are_an_error_verdict_in_one_line(tmp_path: Path) -> None:
    """A profile whose N m/rad gains put the Panda's discrete loop past the edge (x 1.3 the
    old ones: ratio 1.11) is refused before the replay: verdict ERROR naming the ratio."""
    text = (repo_root() / "validation" / "profiles" / "spatial.toml").read_text()
    file = tmp_path / "stiff.toml"
    file.write_text(text.replace("kp_per_s2 = 40000.0\nkd_per_s = 400.0\n",
                                 "kp_nm_per_rad = 2600.0\nkd_nms_per_rad = 156.0\n"))
    stiff = replace(load_spatial_profile(file), gridpoints=120)
    res = validate_spatial_case(SpatialRunSpec("panda_reach", "panda", 5.2),
                                load_spatial_suite("spatial").case("panda_reach"), stiff,
                                measure_max=False)
    assert res.verdict == ERROR and res.error.startswith("UnstableGainsError")
    assert "near or past instability" in res.error and "\n" not in res.error


def test_bad_suites_are_one_typed_error(tmp_path: Path) -> None:
    file = tmp_path / "bad.toml"
    file.write_text(f'kind = "spatial"\n[[case]]\npath = "{SPATIAL / "panda_reach.toml"}"\n')
    with pytest.raises(SuiteFileError, match="payload_kg"):
        load_spatial_suite(file)
    file.write_text(f'kind = "spatial"\n[[case]]\npath = "{repo_root()}/validation/paths/'
                    'case1.toml"\npayload_kg = 1.0\n')
    with pytest.raises(SuiteFileError, match="not planar ones"):
        load_spatial_suite(file)



def test_a_users_suite_keeps_the_profiles_negative_controls(tmp_path: Path) -> None:
    """A suite of one's own without panda_reach or lift: the default profile's controls come
    from the profile's own suite (they made `validate --suite mine.toml` exit 1 before any work);
    a case of the user's suite by that name wins."""
    file = tmp_path / "mine.toml"
    file.write_text(f'name = "mine"\nkind = "spatial"\n[[case]]\npath = "{SPATIAL / "panda_wave.toml"}"\n'
                    'payload_kg = 1.0\n')
    mine = load_spatial_suite(file)
    for name in PROFILE.negative_control.cases:
        case = control_case(mine, PROFILE, name)
        assert case.path_file == load_spatial_suite("spatial").case(name).path_file
    file.write_text(f'name = "mine"\nkind = "spatial"\n[[case]]\nname = "lift"\n'
                    f'path = "{SPATIAL / "panda_wave.toml"}"\npayload_kg = 1.0\n')
    assert control_case(load_spatial_suite(file), PROFILE, "lift").path_file.name == "panda_wave.toml"


def test_a_control_no_suite_has_is_refused_before_any_work() -> None:
    nope = replace(PROFILE, negative_control=replace(PROFILE.negative_control, cases=("nope",)))
    full = load_spatial_suite("spatial")
    wave = replace(full, cases=(full.case("panda_wave"),))
    with pytest.raises(UnknownChoiceError, match="unknown case 'nope'; choose one of: panda_wave$"):
        run_spatial_suite(wave, nope, progress=lambda *a: pytest.fail("work began"))


# --- the CLI ---------------------------------------------------------------------------------

def _panda_suite(tmp_path: Path, reach_kg: float = 5.2) -> Path:
    """The spatial suite's Panda cases, in a file of its own (the pair: the test above)."""
    file = tmp_path / "panda.toml"
    file.write_text(
        'name = "panda"\nkind = "spatial"\n'
        f'[[case]]\npath = "{SPATIAL / "panda_reach.toml"}"\npayload_kg = {reach_kg}\n'
        f'[[case]]\npath = "{SPATIAL / "panda_wave.toml"}"\npayload_kg = 6.9\n')
    return file


def _panda_profile(tmp_path: Path) -> Path:
    """The spatial profile with the one-arm negative control only (the pair's: the suite's)."""
    text = (repo_root() / "validation" / "profiles" / "spatial.toml").read_text()
    file = tmp_path / "panda-profile.toml"
    file.write_text(text.replace('cases = ["panda_reach", "lift"]', 'cases = ["panda_reach"]'))
    return file


def test_validate_suite_spatial_end_to_end(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """The Panda cases PASS, the negative control FAILS: exit 0, with results.json, report.md
    and a recording per case."""
    out = tmp_path / "run"
    code = main(["validate", "--suite", str(_panda_suite(tmp_path)), "--profile",
                 str(_panda_profile(tmp_path)), "--out", str(out)])
    text, _ = capsys.readouterr()
    assert code == 0, text
    data = json.loads((out / "results.json").read_text())
    assert [c["verdict"] for c in data["cases"]] == [PASS, PASS]
    [control] = data["negative_controls"]
    assert control["verdict"] == FAIL and control["ok"]
    assert data["passed"] is True and data["kind"] == "spatial"
    assert "negative control panda_reach.panda_control" in text and "FAIL as expected" in text
    report = (out / "report.md").read_text()
    assert "**PASS**" in report and "## Negative control" in report
    assert {p.name for p in out.glob("*.rrd")} == {
        "panda_reach.panda.rrd", "panda_wave.panda.rrd", "panda_reach.panda_control.rrd"}


def test_validate_suite_spatial_fails_a_case_above_its_maximum(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["validate", "--suite", str(_panda_suite(tmp_path, reach_kg=6.0)), "--out",
                 str(out), "--no-record", "--no-control", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 1 and data["passed"] is False
    assert data["cases"][0]["verdict"] == FAIL and data["cases"][0]["failed"] == ["plan feasible"]
    assert not list(out.glob("*.rrd"))


def test_planar_grip_options_are_refused_in_one_line(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["validate", "--suite", "spatial", "--grip", "cone", "--out",
                 str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "--grip" in err, err


def test_a_system_files_case_is_labelled_by_its_stem() -> None:
    """A case's label names its files (recording, figures): a system file's path in it put
    folders into the name (`reach./home/me/arms/mine.toml.rrd`: cannot write the recording)."""
    assert SpatialRunSpec("reach", "/home/me/arms/mine.toml", 1.0).label == "reach.mine"
    assert SpatialRunSpec("reach", "mine.toml", 1.0, control=True).label == "reach.mine_control"
    assert SpatialRunSpec("reach", "panda-pair", 1.0).label == "reach.panda-pair"

"""`plan` and `payload` with the URDF systems (issue 22, items 1 and 7): the planar commands'
conventions (text, --json, --out files, exit 0 / 2 / 1), the maximum payload's two sides
(plan feasible at 0.99 m*, exit 2 at 1.01 m*), the refusals in one line (planar-only options,
planar files with a URDF system and the other way round, map, a sweep mixing both), and a
second arm of example-robot-data (robots/systems/ur5.toml, ur5_pair.toml) with no code.

Cheap grids (N = 100): one plan takes ~0.05 s once the kernels are compiled (conftest)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.spatial import plan_spatial
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.resources import repo_root

SPATIAL = repo_root() / "validation" / "paths" / "spatial"
WAVE = str(SPATIAL / "panda_wave.toml")
LIFT = str(SPATIAL / "lift.toml")
CASE1 = str(repo_root() / "validation" / "paths" / "case1.toml")
N = "100"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def max_payload() -> dict:
    """`payload panda_wave --system panda --json` at N = 100 (module-scoped: one search)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["payload", WAVE, "--system", "panda", "--gridpoints", N, "--json", "--quiet"])
    assert code == 0
    return json.loads(buf.getvalue())


def test_plan_text_and_json_agree_with_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["plan", WAVE, "--system", "panda", "--payload", "1", "--gridpoints", N],
                          capsys)
    assert code == 0, err
    assert "panda (1 URDF arm, 7 joints), payload 1 kg" in out and "fine-grid check" in out
    assert "arm_panda_joint4" in out
    code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", "1", "--gridpoints", N,
                         "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["feasible"] is True and d["within_limits"] is True
    assert d["system"] == "panda" and d["payload"] == 1.0 and d["path_kind"] == "joint"
    system = build_spatial_system("panda", 1.0)
    ref = plan_spatial(system, load_spatial_path(WAVE, system), gridpoints=int(N))
    assert d["duration"] == pytest.approx(ref.duration, rel=1e-12)
    assert d["max_ratio"] == pytest.approx(ref.max_ratio, rel=1e-12) and d["max_ratio"] <= 1 + CHECK_TOL
    # the peaks by bound: every joint's speed, acceleration and torque, the worst one named
    assert len(d["torque_ratio_per_motor"]) == 7 and d["max_torque_ratio"] <= 1 + CHECK_TOL
    assert d["bound_ratios"][d["worst_bound"]] == pytest.approx(d["max_ratio"], rel=1e-12)


def test_plan_out_writes_the_trajectory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "run"
    code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", "0", "--gridpoints", N,
                         "--json", "--out", str(out_dir)], capsys)
    d = json.loads(out)
    assert code == 0 and set(d["out"]) == {"trajectory_npz", "trajectory_csv", "phase_plane_png",
                                           "torques_png", "summary_json"}
    assert (out_dir / "phase_plane.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out_dir / "summary.json").read_text())["duration"] == d["duration"]
    lines = [r for r in (out_dir / "trajectory.csv").read_text().splitlines() if not r.startswith("#")]
    rows = list(csv.reader(lines))
    header, table = rows[0], np.array(rows[1:], dtype=float)
    assert header[:4] == ["t", "s", "sd", "sdd"] and "arm_panda_joint7_d" in header
    assert table.shape[0] == d["checked_gridpoints"]
    assert table[-1, 0] == pytest.approx(d["duration"], rel=1e-12)  # t ends at the duration
    assert table[0, 1] == 0.0 and table[-1, 1] == pytest.approx(4.0)  # s from 0 to n - degree
    with np.load(out_dir / "trajectory.npz", allow_pickle=False) as npz:
        assert npz["q"].shape == (d["checked_gridpoints"], 7)
        # the torques are the motion's inverse dynamics, within the URDF's efforts (the
        # planning grid's points lie on the checked motion)
        ratio = np.abs(npz["tau"]) / build_spatial_system("panda").torque_limits
        assert ratio.max() <= 1 + CHECK_TOL and ratio.max() > 0.5
        assert json.loads(str(npz["meta"]))["result"]["system"] == "panda"
    assert not list(out_dir.glob(".*tmp*"))  # atomic: no temp files left


def test_plan_infeasible_is_exit_2_with_s_star(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", "20", "--gridpoints", N,
                         "--json", "--out", str(tmp_path)], capsys)
    d = json.loads(out)
    assert code == 2 and d["feasible"] is False and d["duration"] is None
    assert 0.0 <= d["stuck_at"] <= 4.0 and d["blocking_bounds"]
    assert all(b.endswith(" torque") for b in d["blocking_bounds"])
    assert list(d["out"]) == ["summary_json"]
    code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", "20", "--gridpoints", N],
                        capsys)
    assert code == 2 and "infeasible: stuck at s* = " in out and "torque" in out


def test_max_payload_sides(max_payload: dict, capsys: pytest.CaptureFixture[str]) -> None:
    """m* from `payload`; `plan` (same planner and grid) feasible at 0.99 m*, exit 2 at 1.01 m*."""
    m = max_payload["max_payload"]
    assert 1.0 < m < 100.0 and max_payload["infeasible_above"] - m <= 0.01 + 1e-9
    assert max_payload["limiting_bounds"] and max_payload["evaluations"] >= 3
    for factor, status in ((0.99, 0), (1.01, 2)):
        code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", f"{factor * m:.6f}",
                             "--gridpoints", N, "--json"], capsys)
        assert code == status, (factor, m, json.loads(out).get("message"))


def test_payload_text_progress_and_infeasible(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["payload", WAVE, "--system", "panda", "--gridpoints", N], capsys)
    assert code == 0 and "max payload" in out and "stuck above it" in out
    assert "payload search: panda on panda_wave" in err and "[ 1] panda     0.0000 kg: feasible" in err
    # the options that make sense for an arm change the answer: slower joints, less time to fail
    code, out, _ = _run(["payload", WAVE, "--system", "panda", "--gridpoints", N, "--quiet",
                         "--json", "--joint-velocity-limit", "1"], capsys)
    assert code == 0 and json.loads(out)["bounds"]["joint_velocity_limit"]["arm_panda_joint1"] == 1.0


def test_payload_not_even_zero_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    """Wrist motors of 0.1 N m cannot hold the Panda's own wrist, and a start too fast for the
    joints: exit 2 with s* and the bounds (plan at payload 0, the payload search)."""
    weak = ["--torque-limits", "87,87,87,87,0.1,0.1,0.1", "--gridpoints", N, "--json"]
    code, out, _ = _run(["plan", WAVE, "--system", "panda", "--payload", "0", *weak], capsys)
    assert code == 2 and json.loads(out)["blocking_bounds"]
    # payload has no --torque-limits (as the planar one): a start at s' = 50 1/s breaks the
    # joint speed limits at s = 0 whatever the payload
    code, out, _ = _run(["payload", WAVE, "--system", "panda", "--quiet", "--gridpoints", N,
                         "--json", "--start-speed", "50"], capsys)
    d = json.loads(out)
    assert code == 2 and d["max_payload"] is None and d["limiting_bounds"]


def test_the_pair_passes_its_answer_or_its_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    """panda-pair on an object path: until plan_spatial plans the pair, its LimitError as one
    line (exit 1); then a JSON answer (exit 0 or 2). Never a traceback."""
    code, out, err = _run(["plan", LIFT, "--system", "panda-pair", "--payload", "1",
                           "--gridpoints", N, "--force-limit", "200", "--json"], capsys)
    assert "Traceback" not in err
    if code == 1:
        assert len(err.strip().splitlines()) == 1 and "panda-pair" in err and out == ""
        assert "unknown system" not in err and "spatial path" not in err  # the planner's line
    else:
        assert code in (0, 2) and json.loads(out)["system"] == "panda-pair"


@pytest.mark.parametrize("argv, message", [
    (["plan", CASE1, "--system", "panda", "--payload", "1"], "is a planar path file"),
    (["payload", CASE1, "--system", "panda"], "is a planar path file"),
    (["plan", LIFT, "--system", "pair", "--payload", "1"], "is a spatial path file (kind = \"se3\")"),
    (["payload", WAVE, "--system", "left"], "is a spatial path file (kind = \"joint\")"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--grip", "cone"],
     "--grip applies to the planar systems"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--motor-model", "linear"],
     "--motor-model applies to the planar systems"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--force-limit", "100"],
     "--force-limit bounds the hands' grip of a pair"),
    (["payload", WAVE, "--system", "panda", "--moment-limit", "5"], "--moment-limit bounds"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--torque-limits", "87,87"],
     "panda has 7 motors, got 2"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--joint-velocity-limit", "0"],
     "--joint-velocity-limit must be > 0"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--joint-acceleration-limit", "1,2"],
     "panda has 7 joints"),
    # the planar systems' ranges (model/limits.py RATE_RANGES): below them a slow motion was
    # answered "infeasible" (exit 2), above them the squares overflow
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--joint-velocity-limit", "1e-6"],
     "joint velocity limit must be from 0.001 to 1e+12 (inf: none), got [1e-06"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--joint-velocity-limit", "1e308"],
     "joint velocity limit must be from 0.001 to 1e+12"),
    (["payload", WAVE, "--system", "panda", "--joint-acceleration-limit", "1e-300"],
     "joint acceleration limit must be from 0.001 to 1e+12"),
    # and the planar torque magnitudes: 1e-300 N m was an 'infeasible' answer, 1e308 N m on
    # every motor with no speed or acceleration limit a 'feasible' 0.00104 s (the s'^2 cap)
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--torque-limits",
      "87,87,87,87,12,12,1e-300"], "bounds must be >= 1e-06 (rows are divided by them)"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--torque-limits", ",".join(["1e308"] * 7),
      "--joint-velocity-limit", "inf", "--joint-acceleration-limit", "inf"],
     "at least one torque limit must be <= 100000 N m, or a joint speed or acceleration limit"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--end-speed", "nan"],
     "--end-speed must be a finite path speed"),
    (["plan", WAVE, "--system", "pnda", "--payload", "1"], "choose one of: left, right, pair, panda"),
    (["plan", WAVE, "--system", "panda-pair", "--payload", "1"], "have 7 joint angles"),
    (["plan", WAVE, "--system", "panda", "--payload", "1", "--planner", "fast"], "planner"),
    (["map", "--system", "panda", "--quiet"], "map runs on the planar systems"),
    (["optimize", CASE1, "--system", "panda-pair", "--payload", "1"], "is a planar path file"),
    (["optimize", WAVE, "--system", "panda-pair", "--payload", "1"], "have 7 joint angles"),
    (["optimize", WAVE, "--system", "panda", "--payload", "1", "--grip", "cone"],
     "--grip applies to the planar systems"),
])
def test_bad_input_is_one_line(argv: list[str], message: str,
                               capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(argv, capsys)
    lines = err.strip().splitlines()
    assert code == 1 and out == "" and len(lines) == 1, err
    assert message in lines[0] and "Traceback" not in err


def test_sweep_mixing_planar_and_urdf_systems_is_one_line(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    """A sweep takes URDF systems (tests/studies/test_sweep_spatial.py), but not mixed with the
    planar ones in one spec."""
    spec = tmp_path / "spec.toml"
    spec.write_text(f'name = "s"\nstudy = "max_payload"\nsystems = ["pair", "panda-pair"]\n'
                    f'paths = ["{LIFT}"]\n')
    code, out, err = _run(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "systems mixes the planar systems" in err and "[systems]" in err


def test_a_ur5_from_its_system_file_is_planned(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """robots/systems/ur5.toml (another arm of example-robot-data, no code): planned on its joint
    path by the same command; ur5-pair's object path loads and is followed by both arms."""
    code, out, err = _run(["plan", str(SPATIAL / "ur5_wave.toml"), "--system", "ur5", "--payload",
                           "2", "--gridpoints", N, "--json"], capsys)
    d = json.loads(out)
    assert code == 0, err
    assert d["system"] == "ur5" and len(d["torque_ratio_per_motor"]) == 6
    assert d["max_ratio"] <= 1 + CHECK_TOL and d["duration"] > 0.1
    ur5 = build_spatial_system("ur5", 2.0)
    ref = plan_spatial(ur5, load_spatial_path(SPATIAL / "ur5_wave.toml", ur5), gridpoints=int(N))
    assert d["duration"] == pytest.approx(ref.duration, rel=1e-12)
    pair = build_spatial_system("ur5-pair", 1.0)
    assert pair.arms == ("left", "right") and pair.nv == 12 and pair.mj_model.neq == 1
    code, out, _ = _run(["path", str(SPATIAL / "ur5_lift.toml"), "--json"], capsys)
    report = json.loads(out)
    assert code == 0 and report["system"] == "ur5-pair" and report["loop_closure_m"] < 1e-9
    # a system file given by its path works like a name
    code, out, _ = _run(["plan", str(SPATIAL / "ur5_wave.toml"), "--system",
                         str(repo_root() / "robots" / "systems" / "ur5.toml"), "--payload", "2",
                         "--gridpoints", N, "--json"], capsys)
    assert code == 0 and json.loads(out)["duration"] == d["duration"]


def test_docs_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/spatial.md's Python example keeps working (and its bound is used: 2 rad/s)."""
    text = (repo_root() / "docs" / "spatial.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(repo_root())
    scope: dict[str, object] = {}
    exec(compile(block, "docs/spatial.md", "exec"), scope)
    bounds, best = scope["bounds"], scope["best"]
    assert bounds.limits.velocity.tolist() == [2.0] * 7  # type: ignore[attr-defined]
    assert best.max_payload > 1.0 and best.limiting_bounds  # type: ignore[attr-defined]


@pytest.mark.parametrize("command", [["plan", "--payload", "1"], ["payload", "--quiet"],
                                     ["optimize", "--payload", "1", "--budget", "1", "--quiet"]])
def test_without_system_a_spatial_file_names_its_own(command: list[str],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """`system = "panda"` in panda_wave.toml: `path` used it, but plan, payload and optimize
    said "the following arguments are required: --system" (optimize took the planar pair)."""
    name, *options = command
    code, out, err = _run([name, WAVE, *options, "--gridpoints", "30", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["system"] == "panda"


def test_without_system_a_file_naming_none_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["plan", CASE1, "--payload", "1"], capsys)
    assert code == 1 and out == ""
    assert err.startswith(f"torus-bench plan: error: give --system: {CASE1} names no system; "
                          "one of left, right, pair, panda, panda-pair, ")
    assert err.endswith(" or a system file's path\n") and err.count("\n") == 1
    code, out, _ = _run(["optimize", CASE1, "--payload", "1", "--budget", "1", "--gridpoints",
                         "30", "--quiet", "--json"], capsys)  # optimize's planar default stays
    assert code == 0 and json.loads(out)["system"] == "pair"


def test_huge_torque_limits_plan_when_a_speed_limit_binds(capsys: pytest.CaptureFixture[str]) -> None:
    """The negative case of the refusal above: the URDF's speed limits still bound the motion."""
    code, out, err = _run(["plan", WAVE, "--system", "panda", "--payload", "1", "--gridpoints", "30",
                           "--torque-limits", ",".join(["1e308"] * 7), "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["duration"] > 1.0  # the Panda's own speeds: ~2 s, not the cap's 1 ms

"""The static capacity map: cells equal an independent LP over (m, tau, loop force) and the
single arm's closed form, unreachable cells are marked (not 0), the JSON's [i][j] is (z[i], x[j])."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_payload import independent_capacity, joints_at  # the independent LP, written once

from torus_bench.cli.main import main
from torus_bench.errors import LimitError, PathError
from torus_bench.model.system import build_system
from torus_bench.paths.lines import GridRange
from torus_bench.planning.bounds import Bounds
from torus_bench.studies.capacity_map import capacity_map, pose_path

X = GridRange(-0.6, 0.6, 5)
Z = GridRange(0.0, 1.2, 4)  # z = 1.2 is out of reach for most x, the shoulders' line partly


@pytest.fixture(scope="module")
def pair_map():
    return capacity_map("pair", x=X, z=Z, alpha=0.2)


def test_pair_cells_match_an_independent_lp(pair_map) -> None:
    system = build_system("pair")
    checked = 0
    for i, z in enumerate(pair_map.z):
        for j, x in enumerate(pair_map.x):
            if not math.isfinite(pair_map.capacity[i, j]):
                continue
            path = pose_path(float(x), float(z), 0.2)
            ref = independent_capacity(system, joints_at(system, path, 0.0))
            assert pair_map.capacity[i, j] == pytest.approx(ref, rel=1e-6), (x, z)
            checked += 1
    assert checked >= 8


def test_single_arm_is_the_wrist_cantilever_where_the_wrist_binds() -> None:
    alpha = 0.3
    m = capacity_map("left", x=X, z=Z, alpha=alpha)
    wrist_limit, half_bar, g = 67.8, 0.381, 9.81
    cantilever = wrist_limit / (g * half_bar * math.cos(alpha))
    system = build_system("left")
    wrist_cells = 0
    for i, z in enumerate(m.z):
        for j, x in enumerate(m.x):
            c = m.capacity[i, j]
            if not math.isfinite(c):
                continue
            ref = independent_capacity(system, joints_at(system, pose_path(float(x), float(z), alpha), 0.0))
            assert c == pytest.approx(ref, rel=1e-6)
            if m.bounds[i][j] == ("left_psi torque",):
                assert c == pytest.approx(cantilever, rel=1e-6)
                wrist_cells += 1
            else:
                assert c < cantilever  # another joint binds first
    assert wrist_cells >= 5


def test_unreachable_cells_are_marked_not_zero(pair_map) -> None:
    top = pair_map.capacity[-1]  # z = 1.2
    assert np.isnan(top[0]) and np.isnan(top[-1])
    assert "out of reach" in pair_map.reason[-1][0]
    assert pair_map.reason[1][2] == "" and pair_map.capacity[1, 2] > 0
    d = pair_map.as_dict()
    assert d["capacity"][-1][0] is None
    assert d["reachable_cells"] == int(np.isfinite(pair_map.capacity).sum()) < d["cells"]


def test_pair_ratio_to_the_stronger_arm(pair_map) -> None:
    left = capacity_map("left", x=X, z=Z, alpha=0.2)
    right = capacity_map("right", x=X, z=Z, alpha=0.2)
    stronger = np.fmax(left.capacity, right.capacity)
    ok = np.isfinite(pair_map.capacity)
    np.testing.assert_allclose(pair_map.single[ok], stronger[ok], rtol=1e-12)
    np.testing.assert_allclose(pair_map.ratio[ok], pair_map.capacity[ok] / stronger[ok], rtol=1e-12)
    assert np.all(pair_map.ratio[ok] > 1.0)


def test_force_limited_pair_is_bounded_by_the_grip() -> None:
    m = capacity_map("pair", Bounds.for_system("pair", 200.0), x=GridRange(-0.2, 0.2, 3),
                     z=GridRange(0.6, 0.6, 1), with_ratio=False)
    # both hands push up at most 200 N each: the bar weighs at most 400 N
    assert np.all(m.capacity <= 2 * 200.0 / 9.81 + 1e-6)
    assert np.all(m.capacity > 0.9 * 2 * 200.0 / 9.81)


def test_cli_map_takes_the_grip_model(capsys: pytest.CaptureFixture[str]) -> None:
    from torus_bench.studies.payload import static_capacity

    rc = main(["map", "--system", "pair", "--x=-0.2:0.2:3", "--z=0.6:0.6:1", "--force-limit", "200",
               "--grip", "cone", "--friction", "0.5", "--json", "--quiet"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["grip"], d["friction"], d["force_limit"]) == ("cone", 0.5, 200.0)
    system = build_system("pair")
    for j, x in enumerate(d["x"]):  # each cell: the static capacity of the pose under the cone
        ref = static_capacity(system, pose_path(x, 0.6, 0.0),
                              Bounds.for_system(system, 200.0, grip="cone", friction=0.5),
                              s=np.array([0.0])).capacity_kg[0]
        assert d["capacity"][0][j] == pytest.approx(ref, rel=1e-9)
        # a level bar held by friction: at most 2 mu F / g, and there when the torques allow
        assert d["capacity"][0][j] <= 2 * 0.5 * 200.0 / 9.81 * (1 + 1e-9)
    assert max(d["capacity"][0]) == pytest.approx(2 * 0.5 * 200.0 / 9.81, rel=1e-6)
    rc = main(["map", "--system", "pair", "--x=-0.2:0.2:3", "--z=0.6:0.6:1", "--force-limit", "200",
               "--quiet"])
    world = capsys.readouterr().out
    assert rc == 0 and "(cone" not in world


def test_cli_json_indexing(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["map", "--system", "right", "--x=-0.4:0.6:3", "--z=0.2:0.8:2", "--alpha", "0.5",
               "--json", "--quiet"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["system"] == "right" and d["alpha"] == 0.5
    assert d["x"] == pytest.approx([-0.4, 0.1, 0.6]) and d["z"] == [0.2, 0.8]
    assert len(d["capacity"]) == 2 and len(d["capacity"][0]) == 3
    system = build_system("right")
    reachable = 0
    for i, z in enumerate(d["z"]):
        for j, x in enumerate(d["x"]):
            if d["capacity"][i][j] is None:  # unreachable: the arm's IK says so too
                with pytest.raises(PathError, match="out of reach"):
                    joints_at(system, pose_path(x, z, 0.5), 0.0)
                continue
            ref = independent_capacity(system, joints_at(system, pose_path(x, z, 0.5), 0.0))
            assert d["capacity"][i][j] == pytest.approx(ref, rel=1e-6)
            reachable += 1
    assert reachable >= 3


def test_cli_writes_figure_table_json(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["map", "--system", "pair", "--x=-0.3:0.3:3", "--z=0.5:1.3:2", "--out", str(tmp_path),
               "--quiet"])
    assert rc == 0
    assert "reachable" in capsys.readouterr().out
    assert (tmp_path / "capacity_map.png").stat().st_size > 1000
    lines = (tmp_path / "capacity_map.csv").read_text().splitlines()
    assert lines[0].startswith("x,z,reachable,capacity_kg") and len(lines) == 1 + 6
    assert any(",0,," in line for line in lines[1:])  # z = 1.3: unreachable, empty capacity
    assert json.loads((tmp_path / "capacity_map.json").read_text())["ratio"] is not None


@pytest.mark.parametrize("argv, message", [
    (["--system", "pair", "--x=0.5:-0.5:3"], "--x: range needs min < max"),
    (["--system", "pair", "--z=0:1"], "--z must be MIN:MAX:COUNT"),
    (["--system", "pair", "--x=0:1:0"], "count must be an integer >= 1"),
    (["--system", "left", "--force-limit", "200"], "grip bounds apply to the pair"),
    (["--system", "pair", "--alpha", "nan"], "alpha must be a finite angle"),
    (["--system", "left", "--grip", "cone", "--friction", "0.5"], "grip bounds apply to the pair"),
    (["--system", "pair", "--force-limit", "200", "--grip", "cone"], "needs a friction coefficient"),
    (["--system", "pair", "--force-limit", "200", "--grip", "cone", "--friction", "0"],
     "friction must be a finite coefficient > 0"),
    (["--system", "both"], "invalid choice"),
])
def test_cli_bad_input_is_one_line(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["map", *argv, "--quiet"]))
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_grid_range_checks() -> None:
    assert GridRange.parse("-1:1:3").values.tolist() == [-1.0, 0.0, 1.0]
    assert GridRange(0.5, 0.5, 1).values.tolist() == [0.5]
    with pytest.raises(LimitError):
        GridRange(0.0, 1.0, 1)
    with pytest.raises(LimitError):
        GridRange(0.0, math.inf, 2)

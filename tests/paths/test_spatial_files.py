"""Spatial path files (kind joint / se3): every file in validation/paths/spatial is followed by
its system, bad files are one PathFileError with file:line [key], paths the system cannot
follow one PathCheckError naming file, arm or joint, s and the reason; planar files as before."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from torus_bench.errors import PathCheckError, PathFileError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.files import load_path
from torus_bench.paths.ik import arm_path
from torus_bench.paths.joint import JointPath, extremes
from torus_bench.paths.path import BSplinePath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.spatial_files import file_system, load_spatial_path, parse_spatial_path
from torus_bench.paths.system_joints import check_loop_closure
from torus_bench.resources import repo_root

SPATIAL = repo_root() / "validation" / "paths" / "spatial"
FILES = sorted(SPATIAL.glob("*.toml"))


def test_the_folder_holds_three_pair_paths_and_two_panda_paths() -> None:
    kinds = {f.stem: parse_spatial_path(f.read_text(), file=str(f)) for f in FILES}
    assert sum(isinstance(p, ObjectPath) for p in kinds.values()) >= 3
    assert sum(isinstance(p, JointPath) for p in kinds.values()) >= 2


@pytest.mark.parametrize("file", FILES, ids=lambda f: f.stem)
def test_every_spatial_file_is_followed_by_its_system(file: Path) -> None:
    path = load_spatial_path(file)  # checks against the file's system
    system = build_spatial_system(file_system(file))  # panda, panda-pair, ur5, ur5-pair
    if isinstance(path, JointPath):
        lower, upper = system.position_limits
        q_min, _, q_max, _ = extremes(path)
        assert np.all(q_min > lower + 0.05) and np.all(q_max < upper - 0.05)
        return
    for arm in system.arms:
        ap = arm_path(path, system, arm)
        assert ap.max_position_error_m < 1e-9 and ap.max_rotation_error_rad < 1e-9
        assert ap.min_sigma > 0.05 and ap.min_limit_margin_rad > 0.1  # margins, not luck
    closure = check_loop_closure(path, system)
    assert closure.max_position_m < 1e-9 and closure.max_rotation_rad < 1e-9


SE3 = '''kind = "se3"
name = "t"
positions = [[0.0, 0.36, 0.50], [0.0, 0.36, 0.52], [0.0, 0.36, 0.54], [0.0, 0.36, 0.56]]
rotations = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
'''
JOINT = '''kind = "joint"
name = "j"
control_points = [
  [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
  [0.1, -0.7, 0.0, -2.2, 0.0, 1.6, 0.7],
  [0.2, -0.6, 0.0, -2.0, 0.0, 1.7, 0.6],
  [0.3, -0.5, 0.0, -1.8, 0.0, 1.8, 0.5],
]
'''

BAD = [  # (text, line, key, words in the message)
    (SE3 + 'colour = "red"\n', 5, "colour", "unknown key 'colour'"),
    (SE3.replace('"se3"', '"spline"'), 1, "kind", "unknown kind 'spline'; choose one of: planar"),
    (SE3.replace("[0.0, 0.36, 0.52]", "[0.0, 0.52]"), 3, "positions", "positions[1] must be"),
    (SE3.replace("[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]", "[0.0, 0.0, 0.0]]") + "degree = 2\n", 4,
     "rotations", "positions has 4 rows and rotations 3"),
    (SE3.replace("[0.0, 0.0, 0.0]]", "[0.0, 0.0, 3.3]]"), 4, "rotations", "differ by 3.3"),
    (SE3 + "degree = 7\n", 5, "degree", "degree must be from 2 to 5"),
    (SE3 + "[start]\nleft = [0.0, true]\n", 6, "start.left", "finite joint angles"),
    (SE3.replace("rotations = ", "#"), None, None, "missing required key 'rotations'"),
    (JOINT.replace("[0.2, -0.6, 0.0, -2.0, 0.0, 1.7, 0.6]", "[0.2, -0.6, 0.0]"), 3,
     "control_points", "control_points[2] must be a row of 7 numbers like control_points[0]"),
    (JOINT + "positions = []\n", 9, "positions", "unknown key 'positions'"),
    (JOINT.replace("  [0.3, -0.5, 0.0, -1.8, 0.0, 1.8, 0.5],\n", ""), 3, "control_points",
     "too few rows: a degree-3 B-spline needs at least 4"),
]


@pytest.mark.parametrize(("text", "line", "key", "words"), BAD)
def test_bad_files_are_one_error_with_file_line_and_key(tmp_path: Path, text: str,
                                                        line: int | None, key: str | None,
                                                        words: str) -> None:
    file = tmp_path / "bad.toml"
    file.write_text(text)
    with pytest.raises(PathFileError) as info:
        load_spatial_path(file)
    exc = info.value
    assert (exc.file, exc.line, exc.key) == (str(file), line, key)
    assert words in str(exc) and "\n" not in str(exc)
    where = f"{file}:{line}" if line else str(file)
    assert str(exc).startswith(where + (f" [{key}]" if key else ""))


def test_files_are_checked_against_the_system(tmp_path: Path) -> None:
    panda, pair = build_spatial_system("panda"), build_spatial_system("panda-pair")
    file = tmp_path / "j.toml"
    file.write_text(JOINT)
    assert isinstance(load_spatial_path(file, panda), JointPath)
    with pytest.raises(PathFileError, match=r"j.toml:3 \[control_points\]: control_points rows "
                       r"have 7 joint angles, system 'panda-pair' has 14"):
        load_spatial_path(file, pair)
    # a joint beyond its range: the file, the joint, s and the reason on one line
    file.write_text(JOINT.replace("[0.3, -0.5, 0.0, -1.8,", "[0.3, -0.5, 0.0, 0.4,"))
    with pytest.raises(PathCheckError) as info:
        load_spatial_path(file, panda)
    msg = str(info.value)
    assert msg.startswith(f"{file}: arm arm, s = 1: joint arm_panda_joint4 leaves its range")
    assert "above its upper limit -0.0698 rad" in msg and info.value.s == pytest.approx(1.0)
    assert isinstance(load_spatial_path(file, panda, check=False), JointPath)
    file.write_text(SE3 + '[start]\nmiddle = [0.0]\n')
    with pytest.raises(PathFileError, match=r":6 \[start.middle\]: unknown arm 'middle' in "
                       r"\[start\]; system 'panda-pair' has: left, right"):
        load_spatial_path(file, pair)
    file.write_text(SE3 + '[start]\nleft = [0.0]\n')
    with pytest.raises(PathFileError, match=r"\[start.left\]: start.left has 1 joint angles, "
                       r"the arm has 7"):
        load_spatial_path(file, pair)
    file.write_text(SE3.replace("0.56]]", "1.90]]"))  # the box ends out of reach
    with pytest.raises(PathCheckError, match=rf"^{file}: left arm, s = [\d.]+: "):
        load_spatial_path(file, pair)
    file.write_text(SE3)
    assert isinstance(load_spatial_path(file, pair), ObjectPath)


def test_planar_files_stay_as_they_are(tmp_path: Path) -> None:
    case1 = repo_root() / "validation" / "paths" / "case1.toml"
    assert isinstance(load_spatial_path(case1), BSplinePath)
    planar = tmp_path / "p.toml"
    planar.write_text('kind = "planar"\n' + case1.read_text())
    assert np.array_equal(load_path(planar).control_points, load_path(case1).control_points)
    joint = tmp_path / "j.toml"
    joint.write_text(JOINT)
    with pytest.raises(PathFileError, match=r"j.toml:1 \[kind\]: a 'joint' path is a spatial "
                       "path, not a planar one"):
        load_path(joint)


def test_docs_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # The spatial API example in docs/paths.md must keep working.
    text = (repo_root() / "docs" / "paths.md").read_text()
    section = text.split("## Spatial paths", 1)[1]
    block = section.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(repo_root())
    scope: dict[str, object] = {}
    exec(compile(block, "docs/paths.md", "exec"), scope)
    assert scope["js"].q.shape == (301, 14)  # type: ignore[attr-defined]


def test_a_system_file_named_in_a_file_is_found_beside_that_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`system = "mine.toml"` in a path file (a spatial suite's case, a generated suite) is the
    file beside it, as a suite's `path` is and a sweep spec's systems are: it was looked up in
    the current folder, so `torus-bench path other/dir/file.toml` found no system file."""
    from torus_bench.paths.random_suite import load_random_suite
    from torus_bench.paths.spatial_suite import load_spatial_suite

    work = tmp_path / "work"
    work.mkdir()
    mine = (repo_root() / "robots" / "systems" / "panda.toml").read_text()
    (work / "mine.toml").write_text(mine.replace('name = "panda"', 'name = "mine"'))
    path = work / "reach.toml"
    path.write_text(JOINT.replace('name = "j"\n', 'name = "j"\nsystem = "mine.toml"\n'))
    (work / "suite.toml").write_text('kind = "spatial"\n[[case]]\npath = "reach.toml"\n'
                                     'system = "mine.toml"\npayload_kg = 1.0\n')
    monkeypatch.chdir(tmp_path)  # another folder than the files'
    assert file_system(path) == str(work / "mine.toml")
    assert isinstance(load_spatial_path(path), JointPath)
    [case] = load_spatial_suite(work / "suite.toml").cases
    assert case.system == str(work / "mine.toml") and build_spatial_system(case.system).name == "mine"
    (work / "random.toml").write_text('generator = "joint"\nsystem = "mine.toml"\npaths = 1\n')
    assert load_random_suite(work / "random.toml").system == str(work / "mine.toml")
    path.write_text(JOINT.replace('name = "j"\n', 'name = "j"\nsystem = "panda"\n'))  # a name
    assert file_system(path) == "panda"


def test_a_spatial_path_that_does_not_move_is_refused() -> None:
    from torus_bench.errors import PathError
    from torus_bench.paths.system_joints import check_spatial_path

    panda, pair = build_spatial_system("panda"), build_spatial_system("panda-pair")
    q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    with pytest.raises(PathError, match="the path does not move"):
        check_spatial_path(JointPath([q] * 4, 3), panda)
    check_spatial_path(JointPath([q] * 3 + [[0.1] + q[1:]], 3), panda)  # one joint moves: fine
    with pytest.raises(PathError, match="the path does not move"):
        check_spatial_path(ObjectPath([[0.0, 0.35, 0.45]] * 4, [[0.0, 0.0, 0.0]] * 4, 3), pair)

"""`torus-bench paths` / `torus-bench path`: outputs, the bad-file table through the CLI,
and the suite files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from bad_path_files import BAD_FILES, BadFile

from torus_bench.cli.main import main
from torus_bench.errors import SuiteFileError, UnknownChoiceError
from torus_bench.model import kinematics as kin
from torus_bench.paths.path import check_path
from torus_bench.paths.suite import available_suites, load_suite
from torus_bench.resources import repo_root

PATH_DIR = repo_root() / "validation" / "paths"
LB = 0.45359237  # [kg]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("bad", BAD_FILES, ids=lambda b: b.id)
def test_bad_file_through_cli(bad: BadFile, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    file = tmp_path / f"{bad.id}.toml"
    file.write_text(bad.text)
    code, out, err = _run(["path", str(file)], capsys)
    assert code == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("torus-bench path: error: ")
    assert "Traceback" not in err
    import re

    assert re.search(bad.match, lines[0]), lines[0]


def test_cli_in_a_subprocess_prints_one_line(tmp_path: Path) -> None:
    bad = next(b for b in BAD_FILES if b.id == "out-of-reach")
    file = tmp_path / "bad.toml"
    file.write_text(bad.text)
    proc = subprocess.run(
        [sys.executable, "-m", "torus_bench.cli.main", "path", str(file)],
        capture_output=True, text=True, check=False, env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "left arm, s = 2.3" in proc.stderr and "out of reach" in proc.stderr


def test_path_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["path", str(PATH_DIR / "case1.toml")], capsys)
    assert code == 0 and err == ""
    assert "s range     [0, 3]  (degree 3, 6 control points)" in out
    assert "length      1.0262 m (bar centre)" in out
    assert "left   -1 (file)" in out and "right  +1 (file)" in out


def test_path_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "arch.png"
    code, out, _ = _run(["path", str(PATH_DIR / "arch.toml"), "--json", "--plot", str(png)],
                        capsys)
    assert code == 0
    data = json.loads(out)
    assert data["s_range"] == [0.0, 4.0]
    assert data["elbow_source"] == {"left": "auto", "right": "auto"}
    assert data["arms"]["left"]["elbow"] == -1 and data["arms"]["right"]["elbow"] == 1
    assert data["arms"]["left"]["min_sin_phi"] > 0.8
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["arch.png"]  # no temp file left


def test_plot_into_missing_folder_creates_it(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """As --out does (the README's `--plot runs/case1.png` works in a fresh folder)."""
    png = tmp_path / "no" / "such" / "dir.png"
    code, _, err = _run(["path", str(PATH_DIR / "case2.toml"), "--plot", str(png)], capsys)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_where_no_folder_can_be_is_one_line(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("a file, not a folder")
    code, _, err = _run(["path", str(PATH_DIR / "case2.toml"), "--plot",
                         str(tmp_path / "file" / "sub" / "dir.png")], capsys)
    assert code == 1
    assert err.count("\n") == 1 and "cannot create output folder" in err, err


def test_paths_lists_the_paper_suite(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["paths"], capsys)
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()[2:]] == ["case1", "case2", "case3"]
    code, out, _ = _run(["paths", "--suite", "bench", "--json"], capsys)
    data = json.loads(out)
    assert [c["name"] for c in data["cases"]] == ["arch", "reach_high", "rotate"]


def test_unknown_suite_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(["paths", "--suite", "papr"], capsys)
    assert code == 1
    assert err.strip() == ("torus-bench paths: error: unknown suite 'papr'; choose one of: "
                           + ", ".join(available_suites()))


def test_paper_suite_contents() -> None:
    suite = load_suite("paper")
    assert suite.name == "paper"
    assert [c.name for c in suite.cases] == ["case1", "case2", "case3"]
    case1 = suite.case("case1")
    assert case1.payloads_kg["pair"] == pytest.approx(218 * LB)
    assert case1.force_limit_n == 200.0
    assert case1.force_limited_payload_kg == pytest.approx(20 * LB)
    assert suite.case("case2").payloads_kg["left"] == pytest.approx(6 * LB)
    assert suite.case("case3").payloads_kg["pair"] == pytest.approx(130 * LB)
    with pytest.raises(UnknownChoiceError, match="choose one of: case1, case2, case3"):
        suite.case("case4")


@pytest.mark.parametrize(("name", "margin"), [("paper", 0.5), ("bench", 0.1)])
def test_every_suite_path_is_reachable_with_margin(name: str, margin: float) -> None:
    # Each arm alone holds its own bar end along the whole path, so the pair can too. The
    # paper's cases keep |sin phi| >= 0.5; the bench suite >= 0.1 (reach_high sits just above).
    for case in load_suite(name).cases:
        report = check_path(case.load_path())
        for arm in report.arms:
            assert arm.min_sin_phi >= margin, (case.name, arm)
            assert arm.reach_margin_m > 0.0
        assert {a.arm for a in report.arms} == set(kin.ARMS)


def test_paper_cases_match_the_text() -> None:
    suite = load_suite("paper")
    c1, c2, c3 = (case.load_path() for case in suite.cases)
    x1, _, x1_ss = c1.evaluate(c1.grid(101))
    assert abs(x1_ss).max() < 1e-12 and x1[-1, 2] == 0.0  # linear; bar level at s = 3
    x2, _, _ = c2.evaluate(c2.grid(101))
    assert abs(x2[:, [0, 2]]).max() == 0.0 and x2[-1, 1] > x2[0, 1]  # centred, vertical
    x3, _, _ = c3.evaluate(c3.grid(101))
    assert abs(x3[:, 1] - x3[0, 1]).max() < 1e-15 and x3[-1, 0] > x3[0, 0]  # level, L to R


@pytest.mark.parametrize(("text", "match"), [
    ('name = "s"\n', "at least one"),
    ('name = "s"\nspeed = 1\n[[case]]\npath = "x.toml"\n', "unknown key 'speed'"),
    ('[[case]]\npath = "missing.toml"\npayloads_kg = {left = 1}\n', "path file not found"),
    ('[[case]]\npath = "P"\npayloads_kg = {lft = 1}\n', "unknown system 'lft'"),
    ('[[case]]\npath = "P"\npayloads_kg = {left = -1}\n', "left must be a finite number >= 0"),
    ('[[case]]\npath = "P"\npayloads_kg = {left = 1}\nforce_limit_n = 200\n', "go together"),
    ('[[case]]\npath = "P"\n', "payloads_kg must be a table"),
    ('[[case]\n', "malformed TOML"),
])
def test_bad_suite_files(text: str, match: str, tmp_path: Path) -> None:
    file = tmp_path / "suite.toml"
    file.write_text(text.replace('"P"', json.dumps(str(PATH_DIR / "case1.toml"))))
    with pytest.raises(SuiteFileError, match=match):
        load_suite(file)


def test_docs_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # The API example in docs/paths.md must keep working.
    text = (repo_root() / "docs" / "paths.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(repo_root())
    exec(compile(block, "docs/paths.md", "exec"), {})

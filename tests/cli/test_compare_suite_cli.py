"""`torus-bench compare --suite random-panda` end to end (issue 23): a small suite (3 paths,
N = 200) through the CLI prints the table (in the JSON too), writes the figure and the parquet
rows; the pair of Pandas (one path) agrees across planners; bad counts are one line, exit 1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from torus_bench.cli.main import main

pytest.importorskip("toppra")
pytest.importorskip("copp_py")


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_a_small_suite_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import pyarrow.parquet as pq

    out_dir = tmp_path / "run"
    code, out, err = _run(["compare", "--suite", "random-panda", "--paths", "3", "--gridpoints",
                           "200", "--json", "--quiet", "--out", str(out_dir)], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert data["agree"] and data["paths"] == 3 and data["gridpoints"] == 200
    assert [s["planner"] for s in data["summary"]] == ["ra", "ni", "toppra", "copp", "toppra-native"]
    assert "median solve [ms]" in data["table"] and "AGREE" in data["table"]
    files = data["out"]
    png = Path(files["png"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    table = pq.read_table(files["parquet"]).to_pylist()
    assert len(table) == 15 and {r["status"] for r in table} == {"feasible"}
    assert json.loads(Path(files["json"]).read_text())["summary"] == data["summary"]
    # the text table, same run folder rewritten, one planner
    code, out, _ = _run(["compare", "--suite", "random-panda", "--paths", "1", "--gridpoints",
                         "100", "--planners", "ra", "--quiet", "--out", str(out_dir)], capsys)
    assert code == 0 and out.splitlines()[1].split()[:2] == ["planner", "feasible"]


def test_the_pair_of_pandas_runs_and_agrees(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    """random-panda-pair (one path, coarse grid): ra on the lifted LPs and copp on the
    projected polygons agree."""
    argv = ["compare", "--suite", "random-panda-pair", "--paths", "1", "--quiet",
            "--out", str(tmp_path / "pair"), "--gridpoints", "100", "--planners", "ra,copp",
            "--json"]
    code, out, err = _run(argv, capsys)
    assert code == 0, err
    data = json.loads(out)
    assert data["agree"] and [s["feasible"] for s in data["summary"]] == [1, 1]


@pytest.mark.parametrize(("argv", "names"), [
    (["--suite", "random-panda", "--paths", "0"], "--paths"),
    (["--suite", "random-panda", "--paths", "101"], "paths"),
    (["--paths", "3"], "--paths is for generated suites"),
    (["--suite", "random-pair", "--planners", "ra,toppra-native"], "toppra-native"),
    (["--suite", "random-panda", "--joint-velocity-limit", "2"], "grip and limit options"),
])
def test_bad_counts_are_one_line(argv: list[str], names: str, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(["compare", "--quiet", "--out", str(tmp_path / "x"), *argv], capsys)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and names in err, err

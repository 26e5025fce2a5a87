"""`torus-bench reproduce --quick`: the table's rows and keys, the paper's numbers beside ours,
the files it writes, and the optimised path that re-plans to its duration."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from torus_bench.cli.main import main
from torus_bench.studies.reproduce import PAPER_DURATIONS_S, ROWS


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("reproduce")
    import contextlib
    import io

    from torus_bench.report.figure_check import saved_figures

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), saved_figures() as figures:
        rc = main(["reproduce", "--quick", "--json", "--out", str(out), "--quiet"])
    assert rc == 0
    FIGURES.update(figures)
    return json.loads(buf.getvalue()), out


FIGURES: dict[str, object] = {}  # the Figures the run above saved, by file name


def test_figures_read_at_a_glance(run: tuple[dict, Path]) -> None:
    """Every figure (report/figure_check.py); the payload bars name the systems in words, the
    legend off the bars (below the axes) and room above the tallest bar; phase planes with
    the case in the title."""
    from torus_bench.report.figure_check import figure_problems

    assert {"max_payloads.png", "case1_optimised.png", "case1_pair_phase_plane.png"} <= set(FIGURES)
    problems = {name: p for name, fig in FIGURES.items() if (p := figure_problems(fig))}
    assert not problems, problems
    bars = FIGURES["max_payloads.png"]
    assert not bars.axes[0].get_legend() and len(bars.legends) == 1  # a figure legend, below
    labels = [t.get_text() for t in bars.legends[0].get_texts()]
    assert "pair, grips ±200 N, ours" in labels and not any("_" in t for t in labels), labels
    ax = bars.axes[0]
    tallest = max(p.get_height() for p in ax.patches if p.get_height() == p.get_height())
    assert ax.get_ylim()[1] >= 1.5 * tallest  # a log axis: well clear of the top
    assert FIGURES["case1_pair_phase_plane.png"].axes[0].get_title().startswith("phase plane: case 1")


def test_table_rows_and_paper_numbers(run: tuple[dict, Path]) -> None:
    d, _ = run
    rows = {(r["case"], r["key"]): r for r in d["rows"]}
    assert set(rows) == {(c, k) for c in ("case1", "case2", "case3") for k, _, _ in ROWS}
    paper = {("case1", "left"): 10, ("case1", "right"): 10, ("case1", "pair"): 218,
             ("case1", "pair_force_limited"): 20, ("case2", "left"): 6, ("case2", "pair"): 20,
             ("case3", "left"): 10, ("case3", "pair"): 130}
    for key, lb in paper.items():
        assert rows[key]["paper_max_payload_lb"] == lb
    for key, t in PAPER_DURATIONS_S.items():
        assert rows[key]["paper_duration_s"] == t
    for r in d["rows"]:
        for k in ("max_payload", "max_payload_lb", "limiting_s", "limiting_bounds",
                  "duration_at_max", "evaluations", "static_capacity_kg"):
            assert k in r
        assert r["max_payload_lb"] == pytest.approx(r["max_payload"] / 0.45359237)
    # the qualitative findings the quick grid already shows
    assert rows[("case1", "pair")]["max_payload"] > 5 * rows[("case1", "left")]["max_payload"]
    assert rows[("case1", "pair_force_limited")]["max_payload"] < rows[("case1", "pair")]["max_payload"]
    assert d["ratios"]["case1.pair"]["paper"] == pytest.approx(21.8)


def test_optimisation_and_files(run: tuple[dict, Path], capsys: pytest.CaptureFixture[str]) -> None:
    d, out = run
    opt = d["optimisation"]
    assert opt["duration"] <= opt["initial_duration"]
    assert opt["paper_reduction_percent"] == 18.0
    for name in ("report.md", "results.json", "case1_optimised.png", "max_payloads.png",
                 "case1_optimised.toml", "case1_pair_phase_plane.png"):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "| case1 | pair, unbounded |" in report and "218" in report
    rc = main(["plan", str(out / "case1_optimised.toml"), "--system", "pair", "--payload",
               repr(opt["payload"]), "--gridpoints", str(opt["gridpoints"]), "--planner",
               opt["planner"], "--json"])
    assert rc == 0
    planned = json.loads(capsys.readouterr().out)
    # `plan` refines the grid where the fine check needs it, as the optimiser's re-plan does:
    # the same duration as that re-plan, and within the refinement's change of the optimiser's
    replan = next(r for r in opt["replans"] if r["planner"] == opt["planner"])
    assert planned["duration"] == pytest.approx(replan["duration"], rel=1e-9)
    assert planned["within_limits"] and replan["max_ratio"] <= 1.0 + 1e-3
    change = planned["refinement"]["duration_change"]
    assert planned["duration"] == pytest.approx(opt["duration"], rel=abs(change) + 1e-9)


@pytest.mark.parametrize("argv", [["--cases", "case9"], ["--planner", "xx"],
                                  ["--gridpoints", "2"], ["--budget", "-1"], ["--bogus"]])
def test_bad_input(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["reproduce", "--quick", "--quiet", *argv]))
    assert exc.value.code == 1
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_grip_readings_of_the_paper_bound(run: tuple[dict, Path]) -> None:
    """Case 1's pair under world, bar and cone readings of +-200 N (issue 15): world and bar
    give 2 x 200 N / g (the vertical support alone decides), the fitted cone the paper's 20 lb
    within the search's tolerances, mu = 0.5 more; the report has the table."""
    d, out = run
    g = {r["label"]: r for r in d["grip_readings"]}
    assert set(g) == {"world", "bar", "cone, paper's payload", "cone, typical mu",
                      "cone, typical mu, grip reserve"}
    cap = 2 * 200.0 / 9.81
    assert g["world"]["max_payload"] == pytest.approx(cap, abs=0.1)
    fitted = g["cone, paper's payload"]
    assert fitted["grip"] == "cone" and 0.05 < fitted["friction"] < 0.5
    assert fitted["max_payload_lb"] >= 20.0 - 0.2
    assert g["cone, typical mu"]["friction"] == 0.5
    assert fitted["max_payload"] < g["cone, typical mu"]["max_payload"] < g["world"]["max_payload"]
    held = g["cone, typical mu, grip reserve"]
    assert held["grip_reserve"] == 0.1 and held["friction"] == 0.5
    assert held["max_payload"] < g["cone, typical mu"]["max_payload"]
    assert "read three ways" in (out / "report.md").read_text()

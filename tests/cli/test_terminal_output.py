"""What the commands print explains itself: the grip force against what the grip model bounds,
the LP counts in words, the default grid of an infeasible plan, the payload search's time, a
distance out of reach however small, a misspelt required option, a baseline that cannot load,
and validate's contact columns."""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from torus_bench.cli.main import main
from torus_bench.resources import repo_root

CASE1 = str(repo_root() / "validation" / "paths" / "case1.toml")
CASE2 = repo_root() / "validation" / "paths" / "case2.toml"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_cone_plan_says_what_its_grip_force_is_measured_against(capsys: pytest.CaptureFixture[str]) -> None:
    """A cone grip's F bounds each pad's squeeze: the largest world force component may exceed
    F, and the line says it is not what F bounds; a world grip's compares with F."""
    code, out, _ = _run(["plan", CASE1, "--system", "pair", "--payload", "10", "--grip", "cone",
                         "--friction", "0.5", "--force-limit", "200", "--gridpoints", "100"], capsys)
    assert code == 0
    force = float(re.search(r"max grip force ([0-9.]+) N", out).group(1))
    assert force > 200.0 * 1.01  # the case the old line showed as "(1.00002 of the limit)"
    assert "not what the cone grip bounds" in out
    assert re.search(r"grip bound +each pad's squeeze f_n <= F .*F = 200 N: rows peak at [0-9.]+ of "
                     r"their bounds", out), out
    code, out, _ = _run(["plan", CASE1, "--system", "pair", "--payload", "10", "--force-limit",
                         "200", "--gridpoints", "100"], capsys)
    assert code == 0 and re.search(r"max grip force [0-9.]+ N .*: [0-9.]+ of the limit 200 N", out)
    assert "grip bound" not in out


def test_lp_counts_are_explained() -> None:
    """ProxSuite's doubtful answers are counted as re-solved by HiGHS, not as failures."""
    from torus_bench.cli.plan import lp_text

    text = lp_text({"proxsuite": 1996, "phase1": 0, "highs": 3, "infeasible": 0, "kernel": 4496,
                    "uncertified": 1, "not solved": 2})
    assert text == ("1996 by ProxSuite (certified); 4496 segment LPs by the compiled kernels; "
                    "3 re-solved by HiGHS (ProxSuite's answer uncertified 1, not solved 2)")
    assert "phase-1 checks of an infeasible verdict (1 confirmed)" in lp_text(
        {"proxsuite": 5, "phase1": 2, "highs": 0, "infeasible": 1})


def test_infeasible_plan_header_names_the_default_grid(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["plan", CASE1, "--system", "pair", "--payload", "1e5"], capsys)
    assert code == 2
    head = out.splitlines()[0]
    assert "None" not in head and "N = 500 and finer (the default grid)" in head, head


def test_payload_search_time_is_split(capsys: pytest.CaptureFixture[str]) -> None:
    """The steps' own times add up with the set-up to the search's time (the first plan may
    pay the compile: the set-up says so)."""
    code, out, err = _run(["payload", CASE1, "--system", "left", "--gridpoints", "60", "--tol",
                           "0.5"], capsys)
    assert code == 0
    m = re.search(r"in ([0-9.]+) s: the verdicts ([0-9.]+) s .*the set-up ([0-9.]+) s", out)
    assert m, out
    total, steps, setup = (float(v) for v in m.groups())
    assert abs(steps + setup - total) <= 0.011  # three numbers rounded to 0.01
    assert "each step's own time in brackets" in err
    assert "(0.00 s)" not in err and "(< 0.005 s)" in err, err  # a verdict on the family: ~1 ms


def test_out_of_reach_by_a_hair_is_not_zero() -> None:
    from torus_bench.model import kinematics as kin

    base = np.asarray(kin.base_xz("left"))
    text = kin.reach_reason("left", base + np.array([kin.REACH_MAX + 3e-5, 0.0]))
    assert "by 3e-05 m" in text, text
    text = kin.reach_reason("left", base + np.array([kin.REACH_MAX + 0.0123, 0.0]))
    assert "by 0.0123 m" in text, text


def test_misspelt_required_option_names_the_near_one(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["plan", CASE1, "--system", "pair", "--paylod", "20"])
    assert exc.value.code == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        "torus-bench plan: error: the following arguments are required: --payload "
        "(--paylod: did you mean --payload?)"]
    with pytest.raises(SystemExit) as exc:
        main(["plan", CASE1, "--system", "pair", "--zzzzzz", "20"])
    assert exc.value.code == 1 and "did you mean" not in capsys.readouterr().err  # no guess


def test_compare_without_copp_fails_before_any_work(monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """As `plan` does: one line naming the package, exit 1, no problem planned."""
    monkeypatch.setitem(sys.modules, "copp_py", None)  # import copp_py -> ModuleNotFoundError
    monkeypatch.delitem(sys.modules, "torus_bench.planning.planners.copp_baseline", raising=False)
    t0 = time.perf_counter()
    code, out, err = _run(["compare", "--planners", "ra,copp", "--quiet"], capsys)
    assert code == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "copp-py" in lines[0] and "pip install copp-py" in lines[0], lines
    assert time.perf_counter() - t0 < 30.0  # generous: the paper suite would take minutes


def test_copp_py_is_a_main_dependency() -> None:
    import tomllib

    project = tomllib.loads((repo_root() / "pyproject.toml").read_text())["project"]
    assert any(d.startswith("copp-py") for d in project["dependencies"])


def _case(label: str, *, contact: bool, verdict: str = "PASS") -> object:
    from torus_bench.studies.validate import CaseResult, RunSpec

    case, system = label.split(".")
    spec = RunSpec(case, "pair", 9.0, 200.0 if "f200" in system else None)
    bounds = SimpleNamespace(force_limit=spec.force_limit_n, grip="cone" if contact else "world",
                             friction=0.5, grip_reserve=0.1)
    metrics: dict[str, object] = {"plan": {"duration_s": 0.5}, "replay_pd": {}}
    if contact:
        metrics["replay_contact"] = {"slip_max_m": 2.2e-4, "force_window_s": 1e-3,
                                     "f_n_error_max_n": 306.2, "f_n_error_windowed_max_n": 27.8}
        metrics["replay_contact_half_friction"] = {"slip_max_m": 0.655}
    return CaseResult(spec, "ra", verdict, metrics=metrics, traj=SimpleNamespace(bounds=bounds))


def test_validate_table_shows_the_contact_replay() -> None:
    """With a contact replay: the grip model, the slip and the half-friction control's slip in
    the table, and a note on the control and the per-step chatter; without, the plain table."""
    from torus_bench.report.validation import contact_note, text_table

    plain = [_case("case1.pair", contact=False)]
    assert "slip" not in text_table(plain) and contact_note(plain, 1e-3) == ""
    runs = [_case("case1.pair", contact=False), _case("case1.pair_f200", contact=True)]
    table = text_table(runs).splitlines()
    assert "grip" in table[0] and "slip [mm]" in table[0] and "half-mu slip [mm]" in table[0]
    row = table[-1]
    assert "cone mu 0.5 R 0.1" in row and " 0.22 " in row and " 655 " in row, row
    note = contact_note(runs, 1e-3)
    assert "half the plan's mu, a control that must slip" in note
    assert "306.2 N" in note and "1 ms means (off by at most 27.8 N)" in note


def test_validate_header_names_grip_and_contact() -> None:
    from torus_bench.cli.validate import _grip_header
    from torus_bench.studies.validate import load_profile, with_grip

    paper = load_profile("paper")
    assert _grip_header(paper) == ""
    cone = with_grip(paper, "cone", 0.5, True, 0.1)
    assert _grip_header(cone) == ("; grip of the force-limited cases cone, mu 0.5, reserve 0.1; "
                                  "contact replay on (cone cases: the bar held by the pads' "
                                  "friction, and a half-friction control)")


@pytest.fixture(autouse=True)
def _here(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)  # nothing a command writes by default lands in the checkout


def test_compare_prints_an_error_once(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """Rows that fail alike point to one note under the table instead of repeating the message
    in a column as wide as the message."""
    import torus_bench.planning.pipeline as solve_module
    from torus_bench.errors import SolverError

    real_plan, real_solve = solve_module.plan, solve_module.solve

    def failing(real):  # noqa: ANN001, ANN202
        def call(*args, planner: str = "ra", **kwargs):  # noqa: ANN002, ANN003, ANN202
            if planner == "toppra":
                raise SolverError("the baseline broke down " + "in a long way " * 8)
            return real(*args, planner=planner, **kwargs)
        return call

    monkeypatch.setattr(solve_module, "plan", failing(real_plan))
    monkeypatch.setattr(solve_module, "solve", failing(real_solve))
    suite = tmp_path / "one.toml"
    suite.write_text(f'name = "one"\n[[case]]\npath = "{CASE2.as_posix()}"\n'
                     'payloads_kg = { left = 2.0, right = 2.0 }\n', encoding="utf-8")
    code, out, _ = _run(["compare", "--quiet", "--suite", str(suite), "--gridpoints", "40",
                         "--repeats", "1", "--planners", "ra,toppra"], capsys)
    assert code == 3
    assert out.count("the baseline broke down") == 1, out  # once, under the table
    assert "  case2 left: error: toppra: [1] above" in out
    rows = [line for line in out.splitlines() if " toppra " in line]
    assert len(rows) == 2 and all(line.rstrip().endswith("error [1]") for line in rows), rows
    assert "  [1] SolverError: the baseline broke down" in out


@pytest.mark.parametrize("argv", [
    ["payload", CASE1, "--system", "left"],
    ["payload", str(repo_root() / "validation" / "paths" / "spatial" / "panda_wave.toml"),
     "--system", "panda"]])
def test_payload_prints_the_decimals_its_tol_resolves(argv: list[str],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """At --tol 1e-4 the answer and the infeasible payload above it differ in the 4th decimal:
    printed with 2 they read 'max payload 18.14 kg; infeasible at 18.14 kg'."""
    code, out, _ = _run([*argv, "--gridpoints", "50", "--tol", "1e-4", "--quiet"], capsys)
    assert code == 0
    m = re.search(r"max payload +(\d+\.\d+) kg .*; infeasible at (\d+\.\d+) kg", out)
    assert m, out
    top, above = m.groups()
    assert len(top.split(".")[1]) == 4 and top != above
    assert float(above) - float(top) == pytest.approx(1e-4, abs=1e-9)
    code, out, _ = _run([*argv, "--gridpoints", "50", "--quiet"], capsys)  # default 0.01: two
    assert re.search(r"max payload +\d+\.\d\d kg", out), out

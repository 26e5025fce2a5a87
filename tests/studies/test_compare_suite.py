"""Generated suites (issue 23): every planner and toppra's own pipeline on seeded random Panda
paths agree, and a planner that does not is reported.

One module-scoped run: random-panda's first 3 paths at N = 200 (durations of our planners
agreed to ~1e-8 with each other and within 3.3e-4 of toppra-native there: the issue's 0.5% is
asserted, 15x that margin). The negative cases perturb that run's rows (cheap) on both sides
of the tolerance by a stated margin."""

from __future__ import annotations

from dataclasses import replace

import pytest

from torus_bench.errors import LimitError, SuiteFileError, UnknownChoiceError
from torus_bench.paths.random_suite import is_generated_suite, load_random_suite
from torus_bench.paths.suite import load_suite
from torus_bench.studies.compare_suite import (
    NATIVE,
    check_suite_rows,
    run_compare_suite,
    suite_planners,
    summarise,
)

pytest.importorskip("toppra")
pytest.importorskip("copp_py")

PATHS, N = 3, 200
ISSUE_TOL = 5e-3  # the issue's 0.5%


@pytest.fixture(scope="module")
def suite():
    return load_random_suite("random-panda")


@pytest.fixture(scope="module")
def comp(suite):
    return run_compare_suite(suite, paths=PATHS, gridpoints=N)


def test_the_spec_is_coppss_protocol(suite) -> None:
    assert (suite.generator, suite.system, suite.paths, suite.gridpoints) == ("joint", "panda", 100, 1000)
    assert suite.planners == ("ra", "ni", "toppra", "copp", NATIVE)
    assert suite.path(0).name == "random-joint-0"  # paths/spatial_random.random_joint_path
    assert is_generated_suite("random-panda") and not is_generated_suite("paper")


def test_every_planner_agrees_on_seeded_random_paths(comp) -> None:
    assert comp.agree, comp.disagreements
    assert comp.planners == ("ra", "ni", "toppra", "copp", NATIVE)
    assert len(comp.rows) == PATHS * len(comp.planners)
    for path in {r.path for r in comp.rows}:
        group = [r for r in comp.rows if r.path == path]
        assert {r.status for r in group} == {"feasible"}
        best = min(r.duration_s for r in group)
        assert all((r.duration_s - best) / best <= ISSUE_TOL for r in group), group
        assert all(r.max_ratio <= 1.0 + 1e-3 for r in group if r.planner != NATIVE)
        assert all(0 <= r.rounds <= 4 for r in group if r.planner != NATIVE)
    for s in comp.summary:
        assert (s.feasible, s.disagreements, s.failures) == (PATHS, 0, 0)
        assert s.max_rel_diff <= ISSUE_TOL
        assert s.p90_solve_s >= s.median_solve_s > 0


@pytest.mark.parametrize(("factor", "disagrees"), [(1.0 + 3 * ISSUE_TOL, True),
                                                   (1.0 + 0.2 * ISSUE_TOL, False)])
def test_a_planner_whose_duration_is_perturbed_disagrees(comp, factor: float, disagrees: bool) -> None:
    """Negative case: ni's duration on one path times `factor` against the 0.5% tolerance
    (N >= 500 tolerance given explicitly): 1.5% above is reported, 0.1% above is not."""
    victim = comp.rows[1].path

    def perturb(r):
        return replace(r, duration_s=r.duration_s * factor) if (r.path, r.planner) == (victim, "ni") else r

    rows = [perturb(r) for r in comp.rows]
    dis = check_suite_rows(rows, ISSUE_TOL)
    if not disagrees:
        assert dis == []
        return
    assert [(d.path, d.planner, d.kind) for d in dis] == [(victim, "ni", "duration")]
    table = {s.planner: s for s in summarise(rows, comp.planners, dis)}
    assert table["ni"].disagreements == 1 and table["ra"].disagreements == 0


def test_a_planner_with_another_verdict_disagrees(comp) -> None:
    victim = comp.rows[0].path
    rows = [replace(r, status="infeasible", duration_s=None, stuck_at=0.5)
            if (r.path, r.planner) == (victim, "copp") else r for r in comp.rows]
    dis = check_suite_rows(rows, ISSUE_TOL)
    assert [(d.path, d.planner, d.kind) for d in dis] == [(victim, "copp", "feasibility")]
    rows = [replace(r, max_ratio=1.01) if (r.path, r.planner) == (victim, "ra") else r
            for r in comp.rows]
    assert [(d.planner, d.kind) for d in check_suite_rows(rows, ISSUE_TOL)] == [("ra", "limit")]


def test_a_perturbed_planner_reaches_the_verdict(suite, monkeypatch) -> None:
    """Through run_compare_suite: one path, two planners, copp's durations perturbed by 2%."""
    from torus_bench.studies import compare_suite

    real = compare_suite.run_path

    def run_path(task):  # type: ignore[no-untyped-def]
        return [replace(r, duration_s=r.duration_s * 1.02) if r.planner == "copp" else r
                for r in real(task)]

    monkeypatch.setattr(compare_suite, "run_path", run_path)
    comp = run_compare_suite(suite, ["ra", "copp"], paths=1, gridpoints=100, tolerance=ISSUE_TOL)
    assert [(d.planner, d.kind) for d in comp.disagreements] == [("copp", "duration")]
    assert not comp.agree


def test_bad_suites_and_planners(suite, tmp_path) -> None:
    with pytest.raises(LimitError, match="toppra-native"):
        suite_planners(load_random_suite("random-pair"), f"ra,{NATIVE}")
    with pytest.raises(UnknownChoiceError):
        suite_planners(suite, "ra,rra")
    with pytest.raises(LimitError, match="paths"):
        run_compare_suite(suite, paths=101)
    bad = tmp_path / "bad.toml"
    bad.write_text('generator = "joint"\nsystem = "panda"\npaths = 3\ncolour = "red"\n')
    with pytest.raises(SuiteFileError, match="colour"):
        load_random_suite(bad)
    with pytest.raises(SuiteFileError, match="compare --suite random-panda"):
        load_suite("random-panda")


def test_on_the_sweep_engine_the_rows_are_the_same(suite) -> None:
    """One path on an embedded Dask cluster of one worker: the same durations (to the bit) and
    verdicts as in this process, in suite order."""
    from torus_bench.studies.sweep import open_client

    here = run_compare_suite(suite, ["ra", "copp"], paths=1, gridpoints=100)
    with open_client(1) as client:
        there = run_compare_suite(suite, ["ra", "copp"], paths=1, gridpoints=100, client=client)
    assert there.workers == 1 and here.workers == 0
    assert [(r.path, r.planner, r.status, r.duration_s, r.max_ratio) for r in there.rows] == [
        (r.path, r.planner, r.status, r.duration_s, r.max_ratio) for r in here.rows]

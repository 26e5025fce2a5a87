"""Every figure a command writes reads without the docs (torus_bench.report.figure_check: a
title, axis labels with units, every line and marker in a legend, heat maps with a scale or
their one value), read off the matplotlib artists of the figures `validate`, `compare` and
`map` write on small problems (`reproduce --quick`: tests/cli/test_reproduce_cli.py; `sweep`:
tests/studies/test_sweep.py). The checker itself fails on a figure that lacks them."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

import pytest

from torus_bench.cli.main import main
from torus_bench.report.figure_check import figure_problems, saved_figures
from torus_bench.report.figures import new_figure
from torus_bench.resources import repo_root

PATHS = repo_root() / "validation" / "paths"


def assert_readable(figures: dict[str, Any], expected: int) -> None:
    assert len(figures) >= expected, sorted(figures)
    problems = {name: p for name, fig in figures.items() if (p := figure_problems(fig))}
    assert not problems, problems


def _quiet(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()):
        return main(argv)


SUITE = f"""
name = "small"
[[case]]
path = "{(PATHS / 'case2.toml').as_posix()}"
payloads_kg = {{ left = 2.7215542, pair = 9.0718474 }}
force_limit_n = 300.0
force_limited_payload_kg = 9.0718474
"""


@pytest.fixture(scope="module")
def small_suite(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("suite")
    suite = folder / "small.toml"
    suite.write_text(SUITE, encoding="utf-8")
    profile = folder / "fast.toml"
    text = (repo_root() / "validation" / "profiles" / "paper.toml").read_text()
    profile.write_text(text.replace("gridpoints = 200", "gridpoints = 60"))
    return suite, profile


def test_validate_figures_read_at_a_glance(small_suite: tuple[Path, Path], tmp_path: Path) -> None:
    """Phase planes (titled with the case, s with its unit) and replay torques (limits in the
    legend, the pair's right_psi named) of a one-arm case and the pair."""
    suite, profile = small_suite
    buf = io.StringIO()
    with saved_figures() as figs, contextlib.redirect_stdout(buf):
        assert main(["validate", "--suite", str(suite), "--profile", str(profile), "--out",
                     str(tmp_path), "--no-record", "--no-control"]) == 0
    assert_readable(figs, 6)
    assert "grip err: max |f_MuJoCo - f_plan|" in buf.getvalue().replace("\n", " ")  # columns told
    phase = figs["case2.pair_phase.png"].axes[0]
    assert "case2.pair" in phase.get_title() and phase.get_xlabel() == "path parameter s [-]"
    legend = {t.get_text() for t in figs["case2.pair_torques.png"].legends[0].get_texts()}
    assert any(t.startswith("motor limit") for t in legend), legend
    tracking = figs["case2.pair_torques.png"].axes[-1]  # the right arm's tracking error
    assert any(line.get_label().startswith("right_psi: no joint") for line in tracking.lines)


def test_compare_figure_reads_at_a_glance(small_suite: tuple[Path, Path], tmp_path: Path) -> None:
    suite, _ = small_suite
    with saved_figures() as figs:
        assert _quiet(["compare", "--quiet", "--suite", str(suite), "--gridpoints", "40",
                       "--repeats", "1", "--planners", "ra,toppra", "--out", str(tmp_path)]) in (0, 3)
    assert_readable(figs, 1)


def test_map_figures_read_at_a_glance(tmp_path: Path) -> None:
    """The pair's map (its single-arm panel is one value everywhere: no colour bar, the value
    in the title) and a single arm's, with unreachable cells (the legend names them)."""
    with saved_figures() as figs:
        assert _quiet(["map", "--system", "pair", "--x=-0.2:0.2:3", "--z=0.6:0.8:2",
                       "--force-limit", "200", "--quiet", "--out", str(tmp_path / "pair")]) == 0
        pair = figs.pop("capacity_map.png")
        assert _quiet(["map", "--system", "left", "--x=-0.6:1.4:3", "--z=0.2:0.8:2", "--quiet",
                       "--out", str(tmp_path / "left")]) == 0
        single = figs.pop("capacity_map.png")
    for fig in (pair, single):
        assert not figure_problems(fig), figure_problems(fig)
    titles = [ax.get_title() for ax in pair.axes]
    assert any(t.startswith("stronger single arm") and "constant" in t for t in titles), titles
    labels = {t.get_text() for t in single.legends[0].get_texts()}
    assert {"shoulder (arm base)", "unreachable pose"} <= labels, labels


def test_the_check_finds_what_a_figure_lacks() -> None:
    """An unnamed line, an axis without a unit, a heat map without a scale: each is found."""
    import numpy as np

    fig = new_figure((4.0, 3.0))
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="plan")
    ax.axhline(0.5, color="r")  # a limit line left out of the legend
    ax.set_xlabel("t")
    ax.set_ylabel("torque [N m]")
    ax.legend()
    problems = figure_problems(fig)
    assert any("not in a legend" in p for p in problems)
    assert any("x axis 't' without a unit" in p for p in problems)
    assert any(p == "no title" for p in problems)
    fig = new_figure((4.0, 3.0))
    ax = fig.add_subplot()
    ax.imshow(np.arange(4.0).reshape(2, 2))
    ax.set(title="map", xlabel="x [m]", ylabel="z [m]")
    assert any("heat map without" in p for p in figure_problems(fig))

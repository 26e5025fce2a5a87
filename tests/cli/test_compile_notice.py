"""The first run after an install says on stderr that the planners compile once and how long
that took, instead of sitting silently at its first step (cli/progress.compile_planners)."""

from __future__ import annotations

import contextlib
import io

import pytest

from torus_bench.cli.main import main
from torus_bench.resources import repo_root

CASE1 = str(repo_root() / "validation" / "paths" / "case1.toml")
PLAN = ["plan", CASE1, "--system", "left", "--payload", "2", "--gridpoints", "40", "--json"]


def _stderr(argv: list[str]) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        status = main(argv)
    return status, err.getvalue()


def test_cold_cache_is_announced_with_its_time(monkeypatch: pytest.MonkeyPatch) -> None:
    from torus_bench.planning import warmup

    monkeypatch.setattr(warmup, "kernels_cached", lambda *groups: False)  # as after a fresh install
    status, err = _stderr(PLAN)
    assert status == 0, err
    lines = err.splitlines()
    assert lines[0].startswith("torus-bench: compiling the planners' numba kernels, once"), err
    assert lines[1].startswith("torus-bench: compiled the planners in ") and " s " in lines[1], err


def test_warm_cache_says_nothing() -> None:
    status, err = _stderr(PLAN)
    assert status == 0 and "compil" not in err, err


def test_quiet_compiles_silently(monkeypatch: pytest.MonkeyPatch) -> None:
    from torus_bench.planning import warmup

    monkeypatch.setattr(warmup, "kernels_cached", lambda *groups: False)
    status, err = _stderr(["payload", CASE1, "--system", "left", "--gridpoints", "40", "--tol", "1",
                           "--quiet", "--json"])
    assert status == 0 and err == "", err

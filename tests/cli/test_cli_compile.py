"""`torus-bench compile`: kernels compiled ahead of time land in numba's cache, a second run
compiles nothing, and a cache that does not fill is an error, not a silent success."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from torus_bench.cli.main import main
from torus_bench.planning import warmup


def _compile(cache: Path, *options: str) -> tuple[int, dict]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    res = subprocess.run([sys.executable, "-m", "torus_bench.cli.main", "compile", *options, "--json"],
                         capture_output=True, text=True, env=env, timeout=600)
    return res.returncode, json.loads(res.stdout)


def test_a_cold_cache_fills_and_the_second_run_loads(tmp_path: Path) -> None:
    """The `arm` group (the cheapest, ~2.6 s of CPU) into an empty cache folder: compiled and
    cached after; again: nothing compiled. The cache folders named are inside that folder."""
    status, first = _compile(tmp_path, "--groups", "arm", "--serial")
    assert status == 0, first
    assert first["compiled"] == ["arm"] and first["cached_before"] == [] and first["not_cached"] == []
    assert first["cache_folders"] and all(f.startswith(str(tmp_path)) for f in first["cache_folders"])
    assert any(Path(f).glob("*.nbi") for f in first["cache_folders"])
    status, second = _compile(tmp_path, "--groups", "arm")
    assert status == 0
    assert second["compiled"] == [] and second["cached_before"] == ["arm"]


def test_a_cache_that_stays_empty_is_exit_1(monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """Negative case: numba compiled but wrote nothing (an unwritable cache): one line, exit 1."""
    monkeypatch.setattr(warmup, "kernels_cached", lambda groups=warmup.ALL_GROUPS: False)
    monkeypatch.setattr(warmup, "compile_kernels", lambda *a, **k: 0.0)
    assert main(["compile", "--groups", "ra", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("torus-bench compile: error: numba could not cache")


@pytest.mark.parametrize("groups", ["nope", "ra,nope", ","])
def test_unknown_groups_are_one_line_exit_1(groups: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["compile", "--groups", groups])
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "choose from ra, ni, circuits" in err[0]

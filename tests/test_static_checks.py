"""The static checks run with the tests, so that `.ci/run` (the README's test command) fails
when they fail: mypy on the folders of pyproject's [tool.mypy] `files`, ruff on the sources.

Each check has a negative case: the same command on a small file with a known error must fail,
so a configuration that ignores everything cannot pass unnoticed.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "pyproject.toml"
TIMEOUT_S = 900  # a cold mypy run is ~40 s on a loaded 2-core machine: generous on purpose

# Optional indexed without narrowing, and an ignore that silences nothing: both must be reported.
BAD_TYPES = '''\
from __future__ import annotations


def first(a: list[float] | None) -> float:
    return a[0]


x: int = 1  # type: ignore[assignment]
'''
BAD_LINT = "import os\n"  # F401: imported but unused


def _run(tool: str, *args: str) -> subprocess.CompletedProcess[str]:
    if importlib.util.find_spec(tool) is None:
        pytest.skip(f"{tool} is not installed (pip install -e '.[test]')")
    return subprocess.run([sys.executable, "-m", tool, *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=TIMEOUT_S, check=False)


def _mypy(*files: str) -> subprocess.CompletedProcess[str]:
    return _run("mypy", "--config-file", str(CONFIG), *files)


def _ruff(*files: str) -> subprocess.CompletedProcess[str]:
    return _run("ruff", "check", "--config", str(CONFIG), *files)


def test_mypy_passes() -> None:
    res = _mypy()  # the files of [tool.mypy]
    assert res.returncode == 0, f"mypy failed:\n{res.stdout}{res.stderr}"


def test_mypy_reports_a_known_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad_types.py"
    bad.write_text(BAD_TYPES)
    res = _mypy(str(bad))
    assert res.returncode == 1, res.stdout + res.stderr
    assert "[index]" in res.stdout and "[unused-ignore]" in res.stdout, res.stdout


def test_ruff_passes() -> None:
    res = _ruff("torus_bench", "tests", "benchmarks")
    assert res.returncode == 0, f"ruff failed:\n{res.stdout}{res.stderr}"


def test_ruff_reports_a_known_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad_lint.py"
    bad.write_text(BAD_LINT)
    res = _ruff(str(bad))
    assert res.returncode == 1 and "F401" in res.stdout, res.stdout + res.stderr

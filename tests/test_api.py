"""The curated public API: every name in torus_bench.__all__ resolves, is documented, and the
README's Python example runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

import torus_bench
from torus_bench.resources import repo_root


@pytest.mark.parametrize("name", torus_bench.__all__)
def test_every_public_name_resolves_and_has_a_docstring(name: str) -> None:
    obj = getattr(torus_bench, name)
    assert obj.__doc__ and len(obj.__doc__.strip()) > 20, f"{name} has no docstring"


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'plann'"):
        torus_bench.plann  # noqa: B018


def test_importing_the_package_imports_no_heavy_part() -> None:
    code = ("import sys, torus_bench; print(sorted(m for m in ('matplotlib', 'rerun', 'mujoco', "
            "'pinocchio', 'torus_bench.cli') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_readme_python_example_runs() -> None:
    text = (repo_root() / "README.md").read_text()
    assert "```python\n" in text, "README has no Python example"
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    out = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True,
                         cwd=repo_root(), timeout=300)
    assert out.returncode == 0, out.stderr
    assert "duration" in out.stdout and "max payload" in out.stdout

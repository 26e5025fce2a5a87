"""The planners' compiled kernels: the cold-cache check (planning/warmup.py) says "cached" once
compile_kernels has run (tests/conftest.py runs it first), and "not cached" on an empty numba
cache, without compiling anything."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from torus_bench.planning.warmup import ENTRY_POINTS, compile_kernels, kernels_cached


def test_cached_after_compile_kernels() -> None:
    compile_kernels()  # loads them (the session fixture compiled them)
    assert kernels_cached()


def test_not_cached_in_an_empty_cache(tmp_path: Path) -> None:
    code = "from torus_bench.planning.warmup import kernels_cached; print(kernels_cached())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120, check=True)
    assert out.stdout.strip() == "False", out
    assert not any((tmp_path / "numba").rglob("*.nbc")), "the check compiled something"


def test_entry_points_exist() -> None:
    from numba.core.registry import CPUDispatcher

    from torus_bench.planning.warmup import _dispatchers

    assert len(_dispatchers()) == len(ENTRY_POINTS)
    assert all(isinstance(d, CPUDispatcher) for d in _dispatchers())

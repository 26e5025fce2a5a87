"""Where the repository's data lives (robots/mjcf, validation/suites)."""

from __future__ import annotations

import os
from pathlib import Path

from torus_bench.errors import ModelError


def repo_root() -> Path:
    """The folder holding `robots/` and `validation/`: $TORUS_BENCH_ROOT, else the checkout."""
    env = os.environ.get("TORUS_BENCH_ROOT")
    root = Path(env) if env else Path(__file__).resolve().parent.parent
    if not (root / "robots" / "mjcf").is_dir():
        raise ModelError(
            f"cannot find robots/mjcf under {root}; install with `pip install -e .` from the "
            "checkout or set TORUS_BENCH_ROOT to it"
        )
    return root


def mjcf_dir() -> Path:
    return repo_root() / "robots" / "mjcf"


def suites_dir() -> Path:
    return repo_root() / "validation" / "suites"

"""Where the repository's data lives (robots/mjcf, validation/suites)."""

from __future__ import annotations

import os
from importlib import metadata
from pathlib import Path

from torus_bench.errors import MissingPackageError, ModelError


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


def systems_dir() -> Path:
    """robots/systems: the system files of URDF arms (panda, panda-pair, ...)."""
    return repo_root() / "robots" / "systems"


def robot_data_dir() -> Path:
    """example-robot-data's `robots/` folder (URDFs and meshes, installed by pip, offline)."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise MissingPackageError("the URDF arms need example-robot-data: "
                                  "pip install example-robot-data") from None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not folder.is_dir():
        raise MissingPackageError(f"example-robot-data is installed but {folder} is missing: "
                                  "pip install --force-reinstall example-robot-data")
    return folder

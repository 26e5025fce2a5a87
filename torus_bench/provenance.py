"""Provenance: the versions of torus-bench and the libraries under it, recorded in every result
(a fact about the run, so it lives below the layers that compute and write)."""

from __future__ import annotations

from importlib import metadata

# distribution name -> the name results record it under
VERSIONED_PACKAGES: tuple[tuple[str, str], ...] = (
    ("torus-bench", "torus_bench"), ("numpy", "numpy"), ("scipy", "scipy"), ("pin", "pinocchio"),
    ("proxsuite", "proxsuite"), ("mujoco", "mujoco"), ("toppra", "toppra"), ("numba", "numba"),
    ("copp-py", "copp"), ("rerun-sdk", "rerun"), ("distributed", "dask_distributed"), ("pyarrow", "pyarrow"),
)


def versions() -> dict[str, str | None]:
    """Installed versions of torus-bench and the libraries it stands on (None if missing)."""
    out: dict[str, str | None] = {}
    for dist, label in VERSIONED_PACKAGES:
        try:
            out[label] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[label] = None
    return out


def package_version() -> str:
    """torus-bench's installed version (`torus-bench --version`); the package is meant to be
    installed from its checkout (`pip install -e .`), so a missing one says so."""
    try:
        return metadata.version("torus-bench")
    except metadata.PackageNotFoundError:
        return "unknown (not installed: pip install -e .)"

"""Shared fixtures: systems (built once per session) and closed poses of the pair.

Tests mirror the package (model/, paths/, planning/, sim/, studies/, report/, cli/); helpers
shared between folders (paths/bad_path_files, engine_gap) are importable from every folder.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from torus_bench.model.kinematics import inverse_kinematics
from torus_bench.model.system import System, build_system

sys.path.insert(0, str(Path(__file__).resolve().parent / "paths"))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # engine_gap (tests/model, tests/sim)

HALF_BAR = 0.381  # [m] half the workpiece length (paper's table: H = 0.7620 m)

# Bar poses (x [m], z [m], alpha [rad]) the pair reaches with the elbows below; all away from
# the workspace boundary and from the stretched/folded singularities.
PAIR_POSES: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.6, 0.0),
    (0.1, 0.5, 0.3),
    (-0.15, 0.75, -0.25),
    (0.05, 0.35, 0.15),
)
ELBOWS: dict[str, int] = {"left": -1, "right": 1}  # elbows outward, above the bar


def bar_ends(pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Left and right end (x, z) [m] of the bar at pose (x, z, alpha)."""
    x, z, alpha = pose
    e = HALF_BAR * np.array([np.cos(alpha), np.sin(alpha)])
    centre = np.array([x, z])
    return centre - e, centre + e


def pair_configuration(pose: tuple[float, float, float]) -> np.ndarray:
    """The pair's q = (theta_l, phi_l, psi_l, theta_r, phi_r) holding the bar at pose."""
    left_end, right_end = bar_ends(pose)
    alpha = pose[2]
    q_l = inverse_kinematics("left", left_end[None], np.array([alpha]), ELBOWS["left"])[0]
    q_r = inverse_kinematics("right", right_end[None], np.array([alpha + np.pi]), ELBOWS["right"])[0]
    return np.concatenate([q_l, q_r[:2]])


def loop_velocity_basis(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis (nv x (nv - m)) of velocities that keep the loop closed (J v = 0)."""
    _, _, Vt = np.linalg.svd(J)
    return Vt[J.shape[0]:].T


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """Compile (or load) every group of the planners' numba kernels before any test: a fresh
    clone compiles them (~25 s of CPU, longer under load; planning/warmup.py), and no test's
    time-out or subprocess may pay for that. On a warm cache this loads them (~1 s). In this
    process only: with `-n 2` each worker compiles, and a second process each would put four
    compilers on two cores."""
    from torus_bench.planning.warmup import compile_kernels

    compile_kernels(parallel=False)


@pytest.fixture(scope="session")
def systems() -> Iterator[dict[str, System]]:
    yield {name: build_system(name, payload=5.0) for name in ("left", "right", "pair")}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240601)

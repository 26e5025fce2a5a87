"""problem.motion_dynamics (the fine check's inverse dynamics of the motion itself) against the
planner's affine form a u + b x + c (path_dynamics) on random curved paths."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import PathError
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.planning.problem import Bounds, motion_dynamics, path_dynamics


@pytest.mark.parametrize("name", ["left", "pair"])
@pytest.mark.parametrize("seed", [1, 4])
def test_motion_dynamics_equals_the_affine_form(name: str, seed: int) -> None:
    """At random (u, x): the same torques (1e-9 N m) and grip wrenches (1e-9 N) as the
    affine maps, with the pair's y taken from a random target distribution; the result is
    the closest solution to the target (its correction lies in the row space of A)."""
    system = build_system(name, 11.0)
    try:
        path = random_path(seed)
        s = path.grid(60)
        pd = path_dynamics(system, path, s, Bounds.for_system(system))
    except PathError:
        pytest.skip("unreachable random path")
    rng = np.random.default_rng(seed)
    u = rng.normal(scale=2.0, size=s.size)
    x = rng.uniform(0.0, 3.0, size=s.size)
    coef = np.concatenate([pd.T, pd.Lf], axis=1)
    w_part = np.einsum("nwk,nk->nw", coef[:, :, :2], np.stack([u, x], axis=1)) + np.concatenate(
        [pd.t0, pd.lf0], axis=1)
    target = None
    if pd.k:
        target = w_part + rng.normal(scale=50.0, size=w_part.shape)
        y = np.einsum("nwk,nw->nk", coef[:, :, 2:], target - w_part)
        z = np.concatenate([u[:, None], x[:, None], y], axis=1)
    else:
        z = np.stack([u, x], axis=1)
    md = motion_dynamics(system, path, s, u, x, target)
    assert np.abs(md.tau - pd.torques(z)).max() < 1e-9
    assert np.abs(md.grip - pd.grips(z)).max() < 1e-9
    if pd.k:  # w - target is orthogonal to the null space: nothing closer exists
        N = coef[:, :, 2:]
        assert np.abs(np.einsum("nwk,nw->nk", N, md.w - target)).max() < 1e-8

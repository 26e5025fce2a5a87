"""The URDF systems' rows are affine in the box's mass (planning.spatial.spatial_payload_family,
issue 23): rows from two passes equal rows built directly at a third payload (1e-9 relative),
for one Panda on a random joint path and the pair on the lift; a family built from a
mislabelled pass is caught; the located grid verdict equals the planner's own located one."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.random_suite import load_random_suite
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.payload_family import FIXED_ARRAYS, PayloadFamily
from torus_bench.planning.spatial import (
    grid_verdict,
    locate_infeasible,
    spatial_bounds,
    spatial_dynamics,
    spatial_payload_family,
)
from torus_bench.resources import repo_root

RTOL = 1e-9
THIRD_KG = 3.7  # neither of the family's passes (0 and 1 kg)


@pytest.fixture(scope="module")
def arm():
    system = build_spatial_system("panda")
    path = load_random_suite("random-panda").path(0, system)
    return system, path, path.grid(60), spatial_bounds(system)


@pytest.fixture(scope="module")
def pair():
    system = build_spatial_system("panda-pair")
    lift = load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / "lift.toml", system)
    return system, lift, lift.grid(30), spatial_bounds(system)


@pytest.mark.parametrize("which", ["arm", "pair"])
def test_rows_at_a_third_payload_equal_direct_ones(which: str, request) -> None:
    system, path, s, bounds = request.getfixturevalue(which)
    family = spatial_payload_family(system, path, s, bounds)
    for m in (THIRD_KG, 10.0 * THIRD_KG):
        direct = spatial_dynamics(system.with_payload(m), path, s, bounds)
        assert family.residual(direct, m) <= RTOL
        got = family.at(m)
        for name in FIXED_ARRAYS:
            assert np.array_equal(getattr(got, name), getattr(direct, name)), name
        assert got.row_names == direct.row_names
    # the payload changes the rows (the check above is not comparing constants)
    heavy = spatial_dynamics(system.with_payload(THIRD_KG), path, s, bounds)
    assert family.residual(heavy, 0.0) > 1e-3


@pytest.mark.parametrize("which", ["arm", "pair"])
def test_a_wrong_affine_model_is_caught(which: str, request) -> None:
    """A family whose second pass is at 2 kg but labelled 1 kg (a slope twice the true one)
    misses the rows at a third payload by far more than RTOL."""
    system, path, s, bounds = request.getfixturevalue(which)
    pd0 = spatial_dynamics(system.with_payload(0.0), path, s, bounds)
    pd2 = spatial_dynamics(system.with_payload(2.0), path, s, bounds)
    wrong = PayloadFamily.from_pair(pd0, 0.0, pd2, 1.0)
    direct = spatial_dynamics(system.with_payload(THIRD_KG), path, s, bounds)
    assert wrong.residual(direct, THIRD_KG) > 1e-2
    right = PayloadFamily.from_pair(pd0, 0.0, pd2, 2.0)
    assert right.residual(direct, THIRD_KG) <= RTOL


def test_located_verdict_equals_the_planners_own(arm) -> None:
    """locate_infeasible on the search's unlocated error names the s* and bounds that the
    planner itself names with locate=True (the unlocated error names none)."""
    system, path, s, bounds = arm
    family = spatial_payload_family(system, path, s, bounds)
    pd = family.at(20.0)  # far above random-panda 0's maximum (4.27 kg)
    with pytest.raises(InfeasibleError) as bare:
        grid_verdict(system, pd)
    with pytest.raises(InfeasibleError) as own:
        grid_verdict(system, pd, locate=True)
    assert bare.value.bounds == () and own.value.bounds
    found = locate_infeasible(pd, bare.value)
    assert (found.s_star, found.bounds) == (own.value.s_star, own.value.bounds)
    assert locate_infeasible(pd, own.value) is own.value  # located already: as it is

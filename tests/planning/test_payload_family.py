"""PayloadFamily: the path dynamics of any payload from two Pinocchio passes equal path_dynamics at
that payload, and the payload search that uses it finds the same maxima."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.system import build_system
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.payload_family import AFFINE_FIELDS, FIXED_ARRAYS, PayloadFamily
from torus_bench.planning.problem import path_dynamics
from torus_bench.studies.payload import SearchSettings, max_payload

CASES = [("left", None), ("right", None), ("pair", None), ("pair", 200.0)]
RTOL = 1e-9


@pytest.fixture(scope="module")
def case1():
    return load_suite("paper").case("case1").load_path()


@pytest.mark.parametrize(("name", "force_limit"), CASES)
def test_family_equals_path_dynamics(name: str, force_limit: float | None, case1,
                                     rng: np.random.Generator) -> None:
    system = build_system(name, 7.0)
    bounds = Bounds.for_system(system, force_limit=force_limit)
    s = case1.grid(80)
    family = PayloadFamily.build(system, case1, s, bounds)
    assert system.payload == 7.0  # a value: untouched
    for m in rng.uniform(0.0, 300.0, size=5):
        system = system.with_payload(m)
        want = path_dynamics(system, case1, s, bounds)
        got = family.at(m)
        for f in AFFINE_FIELDS + FIXED_ARRAYS:
            a, b = getattr(got, f), getattr(want, f)
            assert a.shape == b.shape, f
            if b.size == 0:  # Lf, lf0 of an arm (no loop)
                continue
            scale = max(float(np.max(np.abs(b))), 1e-300)
            err = float(np.max(np.abs(a - b)))
            assert err <= RTOL * scale, f"{f} at {m:.3f} kg: {err:.3g} (scale {scale:.3g})"
        assert (got.k, got.row_names, got.actuators, got.hands, got.system) == \
            (want.k, want.row_names, want.actuators, want.hands, want.system)
        np.testing.assert_array_equal(got.hi, want.hi)


def test_other_base_masses(case1) -> None:
    system = build_system("pair", 0.0)
    bounds = Bounds.for_system(system, force_limit=200.0)
    s = case1.grid(20)
    a = PayloadFamily.build(system, case1, s, bounds)
    b = PayloadFamily.build(system, case1, s, bounds, masses=(10.0, 50.0))
    for f in AFFINE_FIELDS:
        want = getattr(a.at(123.0), f)
        np.testing.assert_allclose(getattr(b.at(123.0), f), want, rtol=0,
                                   atol=1e-9 * np.abs(want).max())
    with pytest.raises(ValueError):
        PayloadFamily.build(system, case1, s, bounds, masses=(1.0, 1.0))


# The paper suite's maximum payloads with and without the family (N = 100 keeps it quick).
SEARCHES = [("case1", "left", None), ("case1", "pair", None), ("case1", "pair", 200.0),
            ("case2", "pair", None), ("case3", "right", None), ("case3", "pair", None)]


@pytest.mark.parametrize(("case_name", "name", "force_limit"), SEARCHES)
def test_search_with_family_finds_the_same_maximum(case_name: str, name: str,
                                                   force_limit: float | None) -> None:
    path = load_suite("paper").case(case_name).load_path()
    with_family = max_payload(name, path, Bounds.for_system(name, force_limit), gridpoints=100)
    without = max_payload(name, path, Bounds.for_system(name, force_limit),
                          settings=SearchSettings(gridpoints=100, reuse_dynamics=False))
    assert with_family.max_payload == pytest.approx(without.max_payload, abs=0.01)
    assert with_family.infeasible_above == pytest.approx(without.infeasible_above, abs=0.01)
    assert with_family.limiting_bounds == without.limiting_bounds

"""The URDF payload search (issue 23): the first bracket placed from the payload-0 plan
(payload_guess), the narrowing by the secant on ra's margins with bisection as the safeguard;
fewer plans than the doubling from 4 kg and bisection it replaced, the same contract.

One Panda on random-panda's paths at N = 100 (a plan ~10 ms)."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import InfeasibleError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.random_suite import load_random_suite
from torus_bench.planning.spatial import plan_spatial, spatial_bounds
from torus_bench.studies.spatial import max_spatial_payload, payload_guess, plan_samples

N = 100
TOL = 0.01


@pytest.fixture(scope="module")
def panda():
    return build_spatial_system("panda")


@pytest.fixture(scope="module")
def paths(panda):
    suite = load_random_suite("random-panda")
    return {seed: suite.path(seed, panda) for seed in (0, 1)}


@pytest.fixture(scope="module")
def searches(panda, paths):
    return {seed: max_spatial_payload(panda, path, gridpoints=N, tol_kg=TOL)
            for seed, path in paths.items()}


@pytest.mark.parametrize("seed", [0, 1])
def test_the_answer_is_feasible_and_tol_above_is_not(panda, paths, searches, seed) -> None:
    res = searches[seed]
    assert res.infeasible_above is not None
    assert res.infeasible_above - res.max_payload <= TOL * (1 + 1e-9)
    plan_spatial(panda.with_payload(res.max_payload), paths[seed], gridpoints=N)
    with pytest.raises(InfeasibleError):
        plan_spatial(panda.with_payload(res.infeasible_above), paths[seed], gridpoints=N)


@pytest.mark.parametrize("seed", [0, 1])
def test_fewer_plans_than_doubling_and_bisection(searches, seed) -> None:
    """The search it replaced took 11 plans on both paths at N = 100 (11-12 at N = 400:
    doubling from 4 kg to 8, bisecting a 4 kg bracket); this one 7 and 6 (7 and 7 at 400)."""
    assert searches[seed].evaluations <= 9


def test_payload_guess_puts_a_torque_on_its_bound(panda, paths) -> None:
    """At the guess a torque of the payload-0 motion or of a pose at rest is at its bound
    (ratio 1 to 1e-6), 1% above it beyond: the guess is the root of the fixed motion's
    ratios, not a verdict."""
    from torus_bench.model.dynamics import rnea_batch

    path = paths[0]
    plan = plan_spatial(panda, path, gridpoints=N)
    guess = payload_guess(panda, path, spatial_bounds(panda), plan)
    assert guess is not None and 0.0 < guess < 100.0
    motion = plan_samples(plan, path, panda)
    q, qd, qdd = motion["q"], motion["qd"], motion["qdd"]
    zero = np.zeros_like(q)

    def ratio(m: float, v: np.ndarray, a: np.ndarray) -> float:
        tau = rnea_batch(panda.with_payload(m), q, v, a)
        return float((np.abs(tau) / panda.torque_limits).max())

    rest_at = [ratio(m, zero, zero) for m in (guess, 1.01 * guess)]
    moving_at = [ratio(m, qd, qdd) for m in (guess, 1.01 * guess)]
    # the guess is the larger of the two roots: one of them is at 1, both above at 1.01x
    assert min(abs(rest_at[0] - 1.0), abs(moving_at[0] - 1.0)) < 1e-6
    assert rest_at[1] > 1.0 and moving_at[1] > 1.0


def test_the_pairs_guess_holds_the_object_at_rest_at_the_bound() -> None:
    """The pair's guess: the rest capacity along the lift (~34.2 kg, its maximum 36.04 kg):
    every pose held at rest 1% below it, not 1% above (a negative case); None for a path the
    pair does not take."""
    from torus_bench.paths.spatial_files import load_spatial_path
    from torus_bench.planning.spatial_pair import rest_ratio
    from torus_bench.resources import repo_root
    from torus_bench.studies.spatial import REST_POSES

    pair = build_spatial_system("panda-pair")
    lift = load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / "lift.toml", pair)
    bounds = spatial_bounds(pair)
    guess = payload_guess(pair, lift, bounds, None)  # type: ignore[arg-type]
    assert guess is not None and 30.0 < guess < 36.04
    s = lift.grid(REST_POSES)
    assert rest_ratio(pair.with_payload(0.99 * guess), lift, bounds, s) <= 1.0
    assert rest_ratio(pair.with_payload(1.01 * guess), lift, bounds, s) > 1.0
    assert payload_guess(pair, object(), bounds, None) is None  # type: ignore[arg-type]

"""The URDF payload search (issue 23): the first bracket placed from the payload-0 plan
(payload_guess), the narrowing by the secant on ra's margins with bisection as the safeguard,
all on grid verdicts of the payload family's rows, and one checked plan at the answer; the
same answer as a bisection of plan_spatial's verdicts, the same contract.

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
def test_fewer_verdicts_than_doubling_and_bisection_and_one_checked_plan(searches, seed) -> None:
    """Doubling from 4 kg to 8 and bisecting a 4 kg bracket took 11 verdicts on both paths at
    N = 100 (11-12 at N = 400); this search 7 and 6 (7 and 7 at 400), on the grid, and one
    checked plan (plan_spatial) at the answer, where it passes."""
    res = searches[seed]
    assert res.grid_verdicts <= 9
    assert res.checked_plans == 1
    (last,) = [e for e in res.history if e.by == "checked"]
    assert last.feasible and last.payload == res.max_payload


def _bisect_plan_spatial(system, path, tol: float) -> tuple[float, float]:
    """The reference: (feasible lo, infeasible hi) on tol's grid, hi - lo <= tol, by
    plan_spatial's verdicts alone (doubling from 4 kg, then bisection)."""
    def ok(m: float) -> bool:
        try:
            plan_spatial(system.with_payload(m), path, gridpoints=N)
        except InfeasibleError:
            return False
        return True

    lo, hi = 0.0, 4.0
    while ok(hi):
        lo, hi = hi, 2.0 * hi
    while hi - lo > tol * (1 + 1e-9):
        mid = round(round(0.5 * (lo + hi) / tol) * tol, 10)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, hi


def test_agrees_with_a_bisection_of_plan_spatial_verdicts(panda, paths, searches) -> None:
    """On two random paths the grid-verdict search lands within tol of plain bisection on
    checked plans; the two paths' maxima differ by more than tol (so the comparison can
    fail: a search that ignored its path would miss one of them)."""
    ref = {seed: _bisect_plan_spatial(panda, path, TOL) for seed, path in paths.items()}
    for seed, res in searches.items():
        assert abs(res.max_payload - ref[seed][0]) <= TOL * (1 + 1e-9), (seed, ref[seed])
    assert abs(ref[0][0] - ref[1][0]) > 5 * TOL


def test_checked_search_steps_down_to_a_checked_success() -> None:
    """Where the grid's maximum fails its checked plan, the payload steps down (doubling) to a
    checked success and the checked verdicts are bisected to tol; payload 0 failing raises
    its own error."""
    from torus_bench.studies.payload import checked_search

    calls: list[float] = []
    errors: dict[float, InfeasibleError] = {}

    def checked(m: float) -> float | None:  # a checked plan passes up to 2.37 kg
        calls.append(m)
        if m <= 2.37 + 1e-12:
            return m
        errors[m] = InfeasibleError("fails its check", s_star=0.5)
        return None

    plan, lo, hi = checked_search(checked, 2.5, 2.51, 0.01, errors)
    assert (plan, lo, hi) == (2.37, 2.37, 2.38)
    assert calls[:4] == [2.5, 2.49, 2.47, 2.43]  # steps of 0.01, 0.02, 0.04, ...
    plan, lo, hi = checked_search(checked, 2.0, 2.01, 0.01, errors)  # lo passes: as it is
    assert (plan, lo, hi) == (2.0, 2.0, 2.01)

    def never(m: float) -> None:
        errors[m] = InfeasibleError("fails at every payload", s_star=0.0)

    with pytest.raises(InfeasibleError, match="every payload"):
        checked_search(never, 0.02, 0.03, 0.01, errors)  # steps down to 0, which fails too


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

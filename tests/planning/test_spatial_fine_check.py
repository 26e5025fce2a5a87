"""The Panda's fine check spends inverse dynamics where a torque bound is near (issue 23):
the screened check gives plan_spatial the same answers as rnea at every sample, and spends
fewer rnea samples.

Cases at N = 200 (cheap): unloaded paths (no torque within 10% of its bound) and 3.5-4 kg in
the hand, where 1-5 segments of the first plan have a torque above 1 + REFINE_TARGET, so the
refinement depends on the densely sampled torques (measured when written; asserted below so
that the case keeps testing that branch)."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_random import random_joint_path
from torus_bench.planning import spatial
from torus_bench.planning.pipeline import REFINE_TARGET

N = 200
CASES = [(None, 0), (4.0, 7), (4.0, 4), (3.5, 3)]


@pytest.fixture(scope="module")
def panda():
    return build_spatial_system("panda")


def _system(panda, payload):
    return panda if payload is None else panda.with_payload(payload)


@pytest.fixture
def dense_check(monkeypatch):
    """plan_spatial with rnea at every fine sample (the check before the screen)."""
    original = spatial.fine_check

    def dense(*args, **kwargs):
        return original(*args, **{**kwargs, "screen": False})

    monkeypatch.setattr(spatial, "fine_check", dense)


def _answers(plan):
    return plan.duration, plan.max_ratio, plan.worst, plan.rounds, plan.s.tobytes()


@pytest.fixture(scope="module")
def screened(panda):
    return {c: spatial.plan_spatial(_system(panda, c[0]), random_joint_path(c[1]), gridpoints=N)
            for c in CASES}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}kg-seed{c[1]}")
def test_the_screened_check_gives_the_same_answers(panda, screened, dense_check, case) -> None:
    dense = spatial.plan_spatial(_system(panda, case[0]), random_joint_path(case[1]), gridpoints=N)
    assert _answers(screened[case]) == _answers(dense)


@pytest.mark.parametrize("case", CASES[1:], ids=lambda c: f"{c[0]}kg-seed{c[1]}")
def test_near_torques_are_sampled_densely(panda, case, monkeypatch) -> None:
    """On the first plan: the same segments to refine and the same maximum; the estimate of
    the segments left sparse is above their true values. Negative control: with every segment
    left sparse (NEAR so large that nothing is near) the segments to refine differ."""
    system, path = _system(panda, case[0]), random_joint_path(case[1])
    sol = spatial.solve_spatial(system, path, gridpoints=N)
    bounds = spatial.spatial_bounds(system)
    args = (system, path, bounds, sol.s, sol.x, sol.u, 10)
    exact, names = spatial.fine_check(*args, screen=False)
    fast, _ = spatial.fine_check(*args)
    torque = [i for i, n in enumerate(names) if n.endswith("torque")]
    assert (exact[:, torque].max(axis=1) > 1 + REFINE_TARGET).any()  # the case tests this branch
    assert np.all(fast >= exact - 1e-12)
    assert fast.max() == exact.max()

    def refine(r):
        return np.flatnonzero(r.max(axis=1) > 1.0 + REFINE_TARGET).tolist()

    assert refine(fast) == refine(exact)
    monkeypatch.setattr(spatial, "NEAR", -1.0)  # every estimate counts as far
    blind, _ = spatial.fine_check(*args)
    assert refine(blind) != refine(exact)


def test_the_screen_spends_fewer_rnea_samples(panda, monkeypatch) -> None:
    seen: list[int] = []
    original = spatial.rnea_batch

    def counting(system, q, qd, qdd):
        seen.append(len(q))
        return original(system, q, qd, qdd)

    monkeypatch.setattr(spatial, "rnea_batch", counting)
    path = random_joint_path(0)
    sol = spatial.solve_spatial(panda, path, gridpoints=N)
    args = (panda, path, spatial.spatial_bounds(panda), sol.s, sol.x, sol.u, 10)
    seen.clear()
    spatial.fine_check(*args, screen=False)
    dense = sum(seen)
    seen.clear()
    spatial.fine_check(*args)
    assert dense == 11 * (N - 1) and sum(seen) <= 0.35 * dense  # 3 probes of 11 samples

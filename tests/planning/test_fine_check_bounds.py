"""The fine check's joint bounds (planning/spatial.py, JOINT BOUNDS): per segment, from the
probes, bounds of max |q'| and max |q''| that are above every fine sample on a cubic path, so
that only the entries near their bound are sampled. Negative controls: a cubic through the
probes escapes quadratic_max, and without the knot cut (or on a quintic taken for a cubic) the
acceleration bound falls below the samples."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.joint import JointPath
from torus_bench.paths.spatial_random import random_joint_path
from torus_bench.planning import spatial

FINE = 10


@pytest.fixture(scope="module")
def panda():
    return build_spatial_system("panda")


def _gaps(panda, path: JointPath, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bound - sampled max of |q'|, same of |q''|, both relative to the largest sample) per
    (segment, joint) of a plan on n grid points, and which segments got a bound."""
    sol = spatial.solve_spatial(panda, path, gridpoints=n)
    check = spatial._FineCheck(panda, path, sol.s, sol.x, sol.u, FINE)
    segs = np.arange(sol.u.size)
    probe, q_s = check._kinematics(segs, False, check.probes)
    bound = check._joint_bounds(probe, q_s)
    every = check.samples(segs, False)
    qd = np.abs(every.joint_qd).reshape(segs.size, FINE + 1, -1).max(axis=1)
    qdd = np.abs(every.joint_qdd).reshape(segs.size, FINE + 1, -1).max(axis=1)
    held = np.isfinite(bound.joint_qd[:, 0])
    return (bound.joint_qd - qd) / qd.max(), (bound.joint_qdd - qdd) / qdd.max(), held


def test_quadratic_max_is_the_quadratics_max() -> None:
    rng = np.random.default_rng(3)
    c = rng.normal(size=(500, 3, 4))  # p(t) = c0 + c1 t + c2 t^2
    for m in (0.5, 0.4):
        t = np.array([0.0, m, 1.0])
        probes = c[:, :1] + c[:, 1:2] * t[:, None] + c[:, 2:] * t[:, None] ** 2
        dense = np.linspace(0.0, 1.0, 2001)[:, None]
        true = np.abs(c[:, :1] + c[:, 1:2] * dense + c[:, 2:] * dense ** 2).max(axis=1)
        got = spatial.quadratic_max(probes, m)
        assert np.all(got >= true - 1e-12)
        assert np.allclose(got, true, rtol=1e-5, atol=1e-9)  # the continuous max, not above it


def test_a_cubic_escapes_quadratic_max() -> None:
    """Negative control: t (t - 1/2) (t - 1) is 0 at the probes and not between them."""
    t = np.linspace(0.0, 1.0, 101)
    p = t * (t - 0.5) * (t - 1.0)
    assert spatial.quadratic_max(np.zeros((1, 3, 1)), 0.5)[0, 0] == 0.0 < np.abs(p).max()


@pytest.mark.parametrize("seed", [0, 1, 2, 5])
def test_joint_bounds_are_above_the_samples(panda, seed) -> None:
    path = random_joint_path(seed)
    for n in (9, 50, 200):
        qd, qdd, held = _gaps(panda, path, n)
        assert held.mean() > (0.9 if n == 200 else 0.0)  # the bound is used ...
        assert np.all(qd[held] >= 0.0) and np.all(qdd[held] >= 0.0)  # ... and holds
    assert not _gaps(panda, path, 10)[2].all()  # knots inside segments (n = 10): no bound there


@pytest.mark.parametrize("seed", [0, 2])
def test_without_the_knot_cut_the_bound_breaks(panda, seed) -> None:
    path = random_joint_path(seed)
    path.breakpoints = lambda: np.zeros(0)  # type: ignore[method-assign]
    _, qdd, held = _gaps(panda, path, 9)
    assert held.all() and qdd.min() < -1e-3


def test_a_quintic_gets_no_bound_and_would_break_it(panda) -> None:
    cp = random_joint_path(0).control_points
    quintic = JointPath(np.vstack([cp[:1], cp, cp[-1:]]), degree=5)
    assert not _gaps(panda, quintic, 50)[2].any()  # every entry sampled
    quintic.degree = 3  # taken for a cubic: the quadratics through the probes are wrong
    _, qdd, held = _gaps(panda, quintic, 9)
    assert qdd[held].min() < -1e-3


@pytest.mark.parametrize("seed,degree", [(0, 3), (4, 3), (1, 5)])
def test_screened_entries_are_exact_where_near_and_above_elsewhere(panda, seed, degree) -> None:
    cp = random_joint_path(seed).control_points
    path = JointPath(cp, degree=degree) if degree == 3 else JointPath(
        np.vstack([cp[:1], cp, cp[-1:]]), degree=degree)
    sol = spatial.solve_spatial(panda, path, gridpoints=200)
    args = (panda, path, spatial.spatial_bounds(panda), sol.s, sol.x, sol.u, FINE)
    exact, names = spatial.fine_check(*args, screen=False)
    fast, same = spatial.fine_check(*args)
    near = fast > 1.0 - spatial.NEAR
    assert names == same and np.all(fast >= exact)
    assert np.array_equal(fast[near], exact[near]) and fast.max() == exact.max()
    joint = [i for i, n in enumerate(names) if not n.endswith("torque")]
    bounded = (fast[:, joint] != exact[:, joint]).any()
    assert near.any() and bounded == (degree == 3)  # a quintic's joint rows: all sampled

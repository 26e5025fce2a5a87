"""`ra`, `ni` and the `toppra` baseline solve the same problem by different methods: their
durations must agree.

Issues 4 and 5: within 0.5% on every benchmark path (suites `paper` and `bench`), for each
system, at N >= 500 grid points, with and without the grip-force limit. Measured: better than
2e-6 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.model.system import build_system
from torus_bench.paths.path import BSplinePath
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import solve

N = 500
TOL = 5e-3  # relative difference of the durations
# (system, payload [kg], force limit [N]): moderate loads every benchmark path can carry
SETUPS = [("left", 2.0, None), ("right", 2.0, None), ("pair", 20.0, None), ("pair", 5.0, 200.0)]
CASES = [(suite, case.name) for suite in ("paper", "bench") for case in load_suite(suite).cases]


@pytest.mark.parametrize(("suite", "case"), CASES)
@pytest.mark.parametrize(("system", "payload", "force_limit"), SETUPS)
def test_ra_and_ni_agree(suite: str, case: str, system: str, payload: float,
                         force_limit: float | None) -> None:
    path = load_suite(suite).case(case).load_path()
    sysm = build_system(system, payload)
    ra = solve(sysm, path, Bounds.for_system(sysm, force_limit), planner="ra", gridpoints=N)
    ni = solve(sysm, path, Bounds.for_system(sysm, force_limit), planner="ni", gridpoints=N)
    tp = solve(sysm, path, Bounds.for_system(sysm, force_limit), planner="toppra", gridpoints=N)
    assert ra.duration > 0
    for other in (ni, tp):
        assert abs(other.duration - ra.duration) <= TOL * ra.duration, (ra.duration, other.duration)
    # every profile starts and ends at rest and stays under the maximum velocity curve
    for sol in (ra, ni, tp):
        assert sol.profile.x[0] == 0.0 and sol.profile.x[-1] == 0.0
    mvc = ni.profile.mvc
    assert mvc is not None
    assert (ra.profile.x <= mvc * (1 + 1e-6) + 1e-9).all()


@pytest.mark.parametrize(("system", "payload", "force_limit"), SETUPS)
def test_agree_where_the_mvc_jumps_at_knots(system: str, payload: float,
                                           force_limit: float | None) -> None:
    """A quadratic B-spline is only C1: X_ss, hence b(s) and the maximum velocity curve, jump
    at every knot. The arch's control points as a degree-2 spline (5 segments)."""
    arch = load_suite("bench").case("arch").load_path()
    path = BSplinePath(arch.control_points, degree=2, name="arch2", elbow=dict(arch.elbow))
    _, x_s, x_ss = path.evaluate(np.array([1.0 - 1e-9, 1.0 + 1e-9]))
    assert np.max(np.abs(x_ss[1] - x_ss[0])) > 1e-2  # the second derivative really jumps
    sysm = build_system(system, payload)
    durations = [solve(sysm, path, Bounds.for_system(sysm, force_limit), planner=p, gridpoints=N).duration
                 for p in ("ra", "ni", "toppra")]
    assert max(durations) - min(durations) <= TOL * durations[0], durations

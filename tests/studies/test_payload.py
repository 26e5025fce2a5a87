"""Maximum payload: a threshold of the planner's verdict, the same across planners, and the
static holding capacity (an independent LP over torques and the loop force, scipy HiGHS) for
a path that is nearly a single pose."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from torus_bench.cli.main import main
from torus_bench.errors import InfeasibleError, LimitError
from torus_bench.model.system import System, build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import BSplinePath, arm_joints
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import solve
from torus_bench.resources import repo_root
from torus_bench.studies.payload import SearchSettings, kg_to_lb, max_payload, static_capacity

N = 60  # grid points: the threshold property holds at any N; small keeps the tests fast
CASE1 = repo_root() / "validation" / "paths" / "case1.toml"
HAS_TOPPRA = importlib.util.find_spec("toppra") is not None


@pytest.fixture(scope="module")
def case1() -> BSplinePath:
    return load_path(CASE1)


@pytest.fixture(scope="module")
def results(case1: BSplinePath) -> dict[str, object]:
    return {name: max_payload(name, case1, gridpoints=N) for name in ("left", "right", "pair")}


def feasible(system: System, path: BSplinePath, m: float, planner: str = "ra",
             force_limit: float | None = None, gridpoints: int = N) -> bool:
    system = system.with_payload(m)
    try:
        solve(system, path, Bounds.for_system(system, force_limit), planner=planner,
              gridpoints=gridpoints)
    except InfeasibleError:
        return False
    return True


@pytest.mark.parametrize("name", ["left", "right", "pair"])
def test_max_payload_is_a_threshold(name: str, case1: BSplinePath, results: dict) -> None:
    res = results[name]
    system = build_system(name)
    assert feasible(system, case1, res.max_payload)
    assert not feasible(system, case1, res.max_payload + 0.05)
    assert res.infeasible_above - res.max_payload <= 0.01 + 1e-9
    system = system.with_payload(res.max_payload)
    assert res.duration_at_max == pytest.approx(solve(system, case1, gridpoints=N).duration,
                                                rel=1e-9)
    assert res.max_payload_lb == pytest.approx(res.max_payload / 0.45359237)
    assert res.limiting_bounds  # the bounds that block just above the maximum
    assert case1.s_start <= res.limiting_s <= case1.s_end


def test_single_arm_is_wrist_limited_cantilever(results: dict) -> None:
    """Case 1 ends with the bar level: a single arm holds it as a cantilever from the wrist, so
    the maximum is the wrist limit over the moment arm of the bar's centre (the paper's remark)."""
    wrist_limit, half_bar, g = 67.8, 0.381, 9.81
    cantilever = wrist_limit / (g * half_bar)  # [kg] = 18.14
    for name in ("left", "right"):
        res = results[name]
        assert res.max_payload == pytest.approx(cantilever, abs=0.011)
        assert res.static_capacity_kg == pytest.approx(cantilever, rel=1e-6)
        assert any("psi" in b for b in res.limiting_bounds)


def test_pair_carries_more_and_passes_poses_it_cannot_hold(results: dict) -> None:
    pair = results["pair"]
    assert pair.max_payload > 5 * results["left"].max_payload
    # a moving pair passes an interior pose it could not hold at rest
    assert pair.max_payload >= pair.static_capacity_kg - 0.01
    assert pair.as_dict()["max_payload"] == pair.max_payload


@pytest.mark.skipif(not HAS_TOPPRA, reason="toppra not installed")
@pytest.mark.parametrize("name", ["right", "pair"])
def test_planners_agree_toppra(name: str, case1: BSplinePath, results: dict) -> None:
    other = max_payload(name, case1, planner="toppra", gridpoints=N).max_payload
    assert other == pytest.approx(results[name].max_payload, rel=0.005)


@pytest.mark.parametrize("name", ["left", "pair"])
def test_planners_agree_ni(name: str, case1: BSplinePath, results: dict) -> None:
    other = max_payload(name, case1, planner="ni", gridpoints=N).max_payload
    assert other == pytest.approx(results[name].max_payload, rel=0.005)


def test_force_limited_pair(case1: BSplinePath) -> None:
    res = max_payload("pair", case1, Bounds.for_system("pair", 200.0), gridpoints=40, tol_kg=0.05)
    system = build_system("pair")
    assert feasible(system, case1, res.max_payload, force_limit=200.0, gridpoints=40)
    assert not feasible(system, case1, res.max_payload + 0.05, force_limit=200.0, gridpoints=40)
    assert any("grip" in b for b in res.limiting_bounds)
    # with both hands pushing up at most 200 N each, statics bound the payload by
    # 2 * 200 N / g minus nothing (the bar's weight is all of the payload)
    assert res.max_payload <= 2 * 200.0 / 9.81 + 0.05


# --- statics: an independent LP ---------------------------------------------------------------

def independent_capacity(system: System, q: np.ndarray) -> float:
    """max m s.t. B tau + J^T lam = g(q; m), |tau| <= limits, lam free: HiGHS on (m, tau, lam).

    g(q; m) is affine in m (Pinocchio at 0 and 1 kg); the loop Jacobian is the relative
    velocity of the two loop sites (right bar end and right wrist) in x and z."""
    from torus_bench.model.dynamics import frame_id
    from torus_bench.model.system import LOOP_SITES

    at0, at1 = system.with_payload(0.0), system.with_payload(1.0)
    g0 = pin.computeGeneralizedGravity(at0.pin_model, at0.pin_data, q).copy()
    g1 = pin.computeGeneralizedGravity(at1.pin_model, at1.pin_data, q).copy() - g0
    model, data = system.pin_model, system.pin_data
    B, lim = system.B, system.torque_limits
    p = B.shape[1]
    if system.name == "pair":
        pin.computeJointJacobians(model, data, q)
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ids = [frame_id(system, s) for s in LOOP_SITES]
        J = (pin.getFrameJacobian(model, data, ids[0], rf)
             - pin.getFrameJacobian(model, data, ids[1], rf))[0:3:2]
        A = np.hstack([-g1[:, None], B, J.T])
        k = 2
    else:
        A = np.hstack([-g1[:, None], B])
        k = 0
    c = np.zeros(1 + p + k)
    c[0] = -1.0
    bounds = [(0, None)] + [(-t, t) for t in lim] + [(None, None)] * k
    res = linprog(c, A_eq=A, b_eq=g0, bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return float(res.x[0])


def short_path(pose: tuple[float, float, float], length: float) -> BSplinePath:
    """A straight path of `length` [m] in x through `pose`, bar angle fixed: nearly one pose."""
    x, z, a = pose
    cp = [[x + length * f, z, a] for f in (0.0, 1 / 3, 2 / 3, 1.0)]
    return BSplinePath(np.array(cp), 3, name="short", elbow={"left": -1, "right": 1})


def joints_at(system: System, path: BSplinePath, s: float) -> np.ndarray:
    q = {arm: arm_joints(path, arm, np.array([s]), path.elbow.get(arm)).q[0] for arm in system.arms}
    return np.concatenate([q["left"], q["right"][:2]]) if system.name == "pair" else q[system.arms[0]]


@pytest.mark.parametrize("name, pose", [("left", (-0.1, 0.6, 0.3)), ("pair", (0.0, 0.6, 0.2))])
def test_short_path_approaches_static_capacity(name: str, pose: tuple[float, float, float]) -> None:
    system = build_system(name)
    path = short_path(pose, 1e-3)
    cap_start = independent_capacity(system, joints_at(system, path, path.s_start))
    cap_end = independent_capacity(system, joints_at(system, path, path.s_end))
    static = static_capacity(system, path, gridpoints=20)
    assert static.capacity_kg[0] == pytest.approx(cap_start, rel=1e-6)
    assert static.capacity_kg[-1] == pytest.approx(cap_end, rel=1e-6)
    res = max_payload(system, path, settings=SearchSettings(gridpoints=20, static=static))
    capacity = min(cap_start, cap_end)
    assert res.max_payload == pytest.approx(capacity, abs=0.02 + 1e-3 * capacity)
    assert res.static_capacity_kg == pytest.approx(static.min_kg)


def test_static_capacity_of_the_pair_matches_independent_lp(case1: BSplinePath) -> None:
    system = build_system("pair")
    s = np.array([0.0, 1.3, 2.2, 3.0])
    static = static_capacity(system, case1, s=s)
    for j, sj in enumerate(s):
        assert static.capacity_kg[j] == pytest.approx(independent_capacity(
            system, joints_at(system, case1, sj)), rel=1e-6)


def test_force_limit_on_an_arm_is_bad_input(case1: BSplinePath) -> None:
    with pytest.raises(LimitError):
        max_payload("left", case1, Bounds.for_system("left", 200.0), gridpoints=N)


# --- CLI -------------------------------------------------------------------------------------

def test_cli_json(capsys: pytest.CaptureFixture[str], results: dict) -> None:
    rc = main(["payload", str(CASE1), "--system", "left", "--gridpoints", str(N), "--json",
               "--quiet"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("max_payload", "max_payload_lb", "limiting_s", "limiting_bounds",
                "duration_at_max", "evaluations", "static_capacity_kg"):
        assert key in d
    assert d["max_payload"] == results["left"].max_payload
    assert d["max_payload_lb"] == pytest.approx(kg_to_lb(d["max_payload"]))


@pytest.mark.parametrize("argv", [
    ["--system", "lft"], ["--system", "left", "--force-limit", "200"],
    ["--system", "left", "--gridpoints", "2"], ["--system", "left", "--tol", "0"],
    ["--system", "left", "--planner", "xx"], ["--system", "left", "--bogus"], [],
])
def test_cli_bad_input(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["payload", str(CASE1), *argv, "--quiet"]))
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


@pytest.mark.parametrize("case", ["case1", "case2", "case3", "arch", "reach_high", "rotate"])
@pytest.mark.parametrize("force_limit", [None, 200.0])
def test_static_capacity_by_circuits_equals_the_highs_lp(case: str, force_limit: float | None) -> None:
    """The pair's static capacity is computed on the compiled circuits (the 1-D projection);
    HiGHS on the lifted LP in (m, y) is the independent answer: equal to 1e-9 relative, and
    the rows HiGHS finds binding are among the circuits' binding rows (ties: symmetric poses
    have several binding circuits, HiGHS names one basis)."""
    from torus_bench.paths.suite import load_suite
    from torus_bench.planning import statics as P
    from torus_bench.planning.problem import Bounds

    suite = "paper" if case.startswith("case") else "bench"
    path = load_suite(suite).case(case).load_path()
    pair = build_system("pair")
    a0, a1, Py, _, _ = P._affine_rows(pair, path, path.grid(40), Bounds.for_system(pair, force_limit),
                                      None)
    caps, binding = P._capacity_circuits(a0, a1, Py)
    for j in range(caps.size):
        m, mask = P._capacity_lp(a0[j], a1[j], Py[j])
        assert caps[j] == pytest.approx(m, rel=1e-9)
        assert not np.any(mask & ~binding[j]), j

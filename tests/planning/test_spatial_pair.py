"""Two Pandas holding one box along an object path (issue 22, items 4-5): the dynamics in
(u, x, y) with y the internal wrench, the planners on the support-function projection (all
four; `ra` on its lifted LPs too, lp="proxsuite", here where boundary speeds are tested and in
test_pair_engines.py), the fine check, the replay samples and the payload maximum.

Known answers: the four planners agree within 0.1% (the issue's); every true bound within
1 + 1e-3 on the fine grid; the replay torques equal Pinocchio's rnea of each arm's motion plus
J^T of its hand wrench (rnea and the Jacobian called here per sample, not the planner's
batched maps) and the hand wrenches balance the box's Newton-Euler (with the hand poses from
Pinocchio's forward kinematics, not the path), both to 1e-6 relative; the projected polygon's
support equals the lifted LP's (HiGHS) in random directions; the payload maximum m* is
feasible at 0.99 m* and infeasible at 1.01 m*.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import InfeasibleError, LimitError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.bounds import HandWrenches
from torus_bench.planning.planners.base import X_CAP
from torus_bench.planning.projection import BOX, polygons
from torus_bench.planning.spatial import plan_spatial, spatial_bounds
from torus_bench.planning.spatial_pair import pair_path_dynamics
from torus_bench.planning.spatial_samples import spatial_samples
from torus_bench.planning.trajectory import CHECK_TOL
from torus_bench.resources import repo_root

N = 100
PAYLOAD = 30.0  # [kg]: the torques (rows with y) bind; the maxima are 33-36 kg at N = 100
FORCE_LIMIT, MOMENT_LIMIT = 300.0, 30.0  # [N], [N m] per hand-frame component (transfer only)
PATHS = ("lift", "transfer", "rotate")
PLANNERS = ("ra", "ni", "toppra", "copp")


def _path(name: str, system):
    return load_spatial_path(repo_root() / "validation" / "paths" / "spatial" / f"{name}.toml",
                             system)


@pytest.fixture(scope="module")
def pair():
    return build_spatial_system("panda-pair", payload=PAYLOAD)


@pytest.fixture(scope="module")
def paths(pair):
    return {name: _path(name, pair) for name in PATHS}


def _bounds(pair, name):
    # the transfer carries grip bounds too: the hand-wrench rows (with y) in the LPs
    return spatial_bounds(pair, FORCE_LIMIT, MOMENT_LIMIT) if name == "transfer" else None


@pytest.fixture(scope="module")
def plans(pair, paths):
    return {(name, planner): plan_spatial(pair, paths[name], _bounds(pair, name),
                                          planner=planner, gridpoints=N)
            for name in PATHS for planner in PLANNERS}


@pytest.mark.parametrize("name", PATHS)
def test_planners_agree_and_bounds_hold(plans, name):
    durations = np.array([plans[(name, p)].duration for p in PLANNERS])
    assert np.all(durations > 0.1)
    assert durations.max() / durations.min() - 1.0 < 1e-3, dict(zip(PLANNERS, durations, strict=True))
    for p in PLANNERS:
        assert plans[(name, p)].max_ratio <= 1.0 + CHECK_TOL


def test_grip_bounds_bind_the_transfer(pair, paths, plans):
    """The transfer's grip bounds change its answer (the rows with y are in the LPs): without
    them it is faster."""
    free = plan_spatial(pair, paths["transfer"], planner="ra", gridpoints=N)
    assert free.duration < plans[("transfer", "ra")].duration * (1.0 - 1e-3)


def _independent(pair, path, ss):
    """Torques by Pinocchio per sample (rnea of the arms alone plus J^T of the hand wrenches)
    and the box's Newton-Euler residual, hand poses from forward kinematics."""
    import pinocchio as pin

    model = build_spatial_system("panda-pair", payload=0.0).pin_model
    data = model.createData()
    ids = [model.getFrameId(pair.hand_frame(a)) for a in pair.arms]
    pose = path.evaluate(ss.s)
    m = pair.payload
    size = pair.object_size
    inertia = m / 12.0 * np.diag([size[1]**2 + size[2]**2, size[0]**2 + size[2]**2,
                                  size[0]**2 + size[1]**2])
    tau, residual, scale = [], [], []
    for i in range(ss.s.size):
        t_i = pin.rnea(model, data, ss.q[i], ss.qd[i], ss.qdd[i]).copy()
        pin.computeJointJacobians(model, data, ss.q[i])
        pin.updateFramePlacements(model, data)
        total = np.zeros(6)
        c = pose.p[i]
        for h, fid in enumerate(ids):
            w = ss.wrenches[i, 6 * h:6 * h + 6]
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
            t_i += J.T @ w
            oMh = data.oMf[fid]
            f = oMh.rotation @ w[:3]
            total += np.concatenate([f, oMh.rotation @ w[3:] + np.cross(oMh.translation - c, f)])
        tau.append(t_i)
        R = pose.R[i]
        I_w = R @ inertia @ R.T
        omega = pose.w[i] * ss.sd[i]
        alpha = pose.w[i] * ss.sdd[i] + pose.w_s[i] * ss.sd[i] ** 2
        acc = pose.p_s[i] * ss.sdd[i] + pose.p_ss[i] * ss.sd[i] ** 2
        need = np.concatenate([m * (acc + np.array([0.0, 0.0, pair.gravity])),
                               I_w @ alpha + np.cross(omega, I_w @ omega)])
        residual.append(total - need)
        scale.append(max(np.abs(need).max(), np.abs(ss.wrenches[i]).max()))
    return np.array(tau), np.array(residual), np.array(scale)


def _tree_torques(pair, ss):
    """The same torques a second way: Pinocchio's tree with the box (its own inertia) fixed in
    the first hand, the second hand's wrench acting on the box there and, reversed, on the
    second hand: rnea + J_second^T w_second - J_object^T w_second (moved to the box frame)."""
    import pinocchio as pin

    model = pair.pin_model
    data = model.createData()
    second = model.getFrameId(pair.hand_frame(pair.arms[1]))
    obj = model.getFrameId(pair.object_frame(pair.arms[0]))
    out = []
    for i in range(ss.s.size):
        tau = pin.rnea(model, data, ss.q[i], ss.qd[i], ss.qdd[i]).copy()
        pin.computeJointJacobians(model, data, ss.q[i])
        pin.updateFramePlacements(model, data)
        w = ss.wrenches[i, 6:12]
        tau += pin.getFrameJacobian(model, data, second, pin.ReferenceFrame.LOCAL).T @ w
        oMh, oMo = data.oMf[second], data.oMf[obj]
        f = oMh.rotation @ w[:3]
        m = oMh.rotation @ w[3:] + np.cross(oMh.translation - oMo.translation, f)
        J = pin.getFrameJacobian(model, data, obj, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        out.append(tau - J.T @ np.concatenate([f, m]))
    return np.array(out)


@pytest.mark.parametrize("name", PATHS)
def test_replay_samples_by_pinocchio(pair, paths, plans, name):
    plan = plans[(name, "ra")]
    times = np.linspace(0.0, plan.duration, 40)
    ss = spatial_samples(pair, paths[name], plan, times)
    assert ss.tau.shape == (40, 14) and ss.wrenches.shape == (40, 12) and ss.q.shape == (40, 14)
    assert ss.s[0] == pytest.approx(0.0, abs=1e-12) and ss.s[-1] == pytest.approx(3.0, abs=1e-9)
    tau, residual, scale = _independent(pair, paths[name], ss)
    rel = np.abs(ss.tau - tau).max() / np.abs(tau).max()
    assert rel < 1e-6
    assert np.max(np.abs(residual).max(axis=1) / scale) < 1e-6
    tree = _tree_torques(pair, ss)
    assert np.abs(ss.tau - tree).max() / np.abs(tree).max() < 1e-6
    # the bounds hold at the replay's times too
    assert np.max(np.abs(ss.tau) / pair.torque_limits) <= 1.0 + CHECK_TOL
    if name == "transfer":
        assert np.abs(ss.wrenches[:, [0, 1, 2, 6, 7, 8]]).max() <= FORCE_LIMIT * (1 + CHECK_TOL)
        assert np.abs(ss.wrenches[:, [3, 4, 5, 9, 10, 11]]).max() <= MOMENT_LIMIT * (1 + CHECK_TOL)


def test_replay_check_can_fail(pair, paths, plans):
    """The independent check sees a wrong hand wrench (the J^T term) and a wrong box."""
    plan = plans[("lift", "ra")]
    ss = spatial_samples(pair, paths["lift"], plan, np.linspace(0.0, plan.duration, 5))
    bad = ss.wrenches.copy()
    bad[:, 2] += 1.0  # 1 N more along the left hand's z
    from dataclasses import replace

    tau, residual, scale = _independent(pair, paths["lift"], replace(ss, wrenches=bad))
    assert np.abs(ss.tau - tau).max() / np.abs(tau).max() > 1e-4
    assert np.max(np.abs(residual).max(axis=1) / scale) > 1e-3
    # a box 1% heavier than the plan's: the tree's torques see it
    heavier = build_spatial_system("panda-pair", payload=1.01 * pair.payload)
    tree = _tree_torques(heavier, ss)
    assert np.abs(ss.tau - tree).max() / np.abs(tree).max() > 1e-4


def _support_gap(pd, j, F, g, directions):
    """Largest relative difference between the lifted LP's support (HiGHS, in (u, x, y)) and
    the polygon's, over the directions."""
    Pn, p0 = pd.P[j] / pd.hi[:, None], pd.p0[j] / pd.hi
    nz = Pn.shape[1]
    worst = 0.0
    for d in directions:
        cost = np.zeros(nz)
        cost[:2] = -d
        lifted = linprog(cost, A_ub=np.vstack([Pn, -Pn]), b_ub=np.concatenate([1 - p0, 1 + p0]),
                         bounds=[(-BOX, BOX), (0.0, X_CAP)] + [(None, None)] * (nz - 2))
        flat = linprog(-d, A_ub=F, b_ub=g, bounds=[(None, None)] * 2)
        assert lifted.status == 0 and flat.status == 0
        worst = max(worst, abs(lifted.fun - flat.fun) / (1.0 + abs(lifted.fun)))
    return worst


def test_projection_matches_the_lifted_lp(pair, paths):
    bounds = spatial_bounds(pair, FORCE_LIMIT, MOMENT_LIMIT)
    s = paths["transfer"].grid(12)
    pd = pair_path_dynamics(pair, paths["transfer"], s, bounds)
    assert pd.projection == "support"
    poly = polygons(pd)
    rng = np.random.default_rng(3)
    angles = rng.uniform(0.0, 2.0 * np.pi, 8)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for j in (0, 5, 11):
        F, g = poly.F[j, :poly.count[j]], poly.g[j, :poly.count[j]]
        assert _support_gap(pd, j, F, g, directions) < 1e-7
    # the check can fail: every edge of the polygon moved out by 1% of its offset
    assert _support_gap(pd, 11, F, g + 0.01 * np.abs(g), directions) > 1e-4


def test_hand_wrench_bound_rows_and_checks(pair):
    with pytest.raises(LimitError):
        HandWrenches(force_limit=-1.0)
    with pytest.raises(LimitError):
        spatial_bounds(build_spatial_system("panda"), force_limit=100.0)
    bound = HandWrenches(100.0, None)
    assert bound.check_names(("left", "right")) == (
        "left grip fx", "left grip fy", "left grip fz", "right grip fx", "right grip fy",
        "right grip fz")


def test_max_payload_brackets(pair, paths):
    from torus_bench.studies.spatial import max_spatial_payload

    result = max_spatial_payload(pair, paths["lift"], gridpoints=N, tol_kg=0.1)
    m = result.max_payload
    assert 1.0 < m < result.infeasible_above <= m + 0.1 * (1 + 1e-9)
    assert plan_spatial(pair.with_payload(0.99 * m), paths["lift"], gridpoints=N).duration > 0
    with pytest.raises(InfeasibleError):
        plan_spatial(pair.with_payload(1.01 * m), paths["lift"], gridpoints=N)


def test_fine_check_sees_a_faster_profile(pair, paths, plans):
    """The pair's fine check can fail: the transfer's ra profile 3% faster breaks a bound."""
    from torus_bench.planning.lp import LPSolver
    from torus_bench.planning.spatial_pair import arms_only, pair_fine_check

    plan = plans[("transfer", "ra")]
    bounds = spatial_bounds(pair, FORCE_LIMIT, MOMENT_LIMIT)
    args = (pair, paths["transfer"], bounds)
    free, solver = arms_only(pair), LPSolver()
    ok, _ = pair_fine_check(*args, plan, 4, free, solver)
    assert ok.max() <= 1.0 + CHECK_TOL
    x = 1.03**2 * plan.x
    u = np.diff(x) / (2.0 * np.diff(plan.s))
    fast, names = pair_fine_check(*args, replace(plan, x=x, u=u), 4, free, solver)
    assert fast.max() > 1.0 + 1e-2
    assert len(names) == fast.shape[1]


def test_boundary_speeds(pair, paths, plans):
    """Moving at the ends (s' = 0.3 at the start, 0.2 at the end): ra (lifted LPs) and copp
    (polygons) agree, start and end there, and are faster than rest to rest."""
    from dataclasses import replace

    bounds = spatial_bounds(pair)
    bounds = replace(bounds, limits=replace(bounds.limits, start_speed=0.3, end_speed=0.2))
    got = [plan_spatial(pair, paths["lift"], bounds, planner=p, gridpoints=N, lp=lp)
           for p, lp in (("ra", "proxsuite"), ("copp", None))]
    assert got[0].duration == pytest.approx(got[1].duration, rel=1e-3)
    for plan in got:
        assert plan.x[0] == pytest.approx(0.09) and plan.x[-1] == pytest.approx(0.04)
        assert plan.duration < plans[("lift", "ra")].duration
        assert plan.max_ratio <= 1.0 + CHECK_TOL


def test_a_user_written_pair_plans_as_the_pandas_do() -> None:
    """robots/systems/ur5_pair.toml (two UR5s, a file and no code) on ur5_lift: ra on the
    lifted LPs and copp on the projected polygons agree within 0.1%, every bound within
    1 + 1e-3 on the fine grid (before MAX_CIRCUIT_SUBSETS was lowered, ra's rest check alone
    took 189 s here at N = 40: it enumerated 2e6 circuits per sample)."""
    ur5 = build_spatial_system("ur5-pair", 5.0)
    path = load_spatial_path(repo_root() / "validation/paths/spatial/ur5_lift.toml", ur5)
    ra = plan_spatial(ur5, path, planner="ra", gridpoints=40, lp="proxsuite")
    copp = plan_spatial(ur5, path, planner="copp", gridpoints=40)
    assert ra.duration == pytest.approx(copp.duration, rel=1e-3)
    assert max(ra.max_ratio, copp.max_ratio) <= 1.0 + CHECK_TOL

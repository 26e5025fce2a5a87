"""The contact replay (issue 15): the bar held by the pads' contact and friction in MuJoCo
(robots/mjcf/pair_contact, torus_bench.sim.contact), not welded.

What must hold: at the planned maximum payload of a cone plan on case 1 the bar does not slip
(< 1 mm) and keeps its pose (< 1 mm, < 1 mrad); the same plan with MuJoCo's friction at half the
plan's slips; same result twice. It holds for plans with a grip reserve (the plan keeps
|f . n| <= 0.9 mu f_n and |m| <= 0.9 r f_n; MuJoCo's mu is the plan's mu); a time-optimal plan
without one holds the pads at impending slip wherever the grip binds, and slips (measured on
random paths: the test below asserts it, so that the reason for the reserve stays measured).
Random curved paths at their own maxima: the same (docs/results.md, "Contact replay": 14 of
14 seeds measured).
"""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import SimulationError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.sim.contact import DEFAULT_TIMESTEP, SLIP_LIMIT_M, contact_replay

CASE1 = "validation/paths/case1.toml"
RESERVE = 0.1  # the plans' grip reserve: |f . n| <= (1 - RESERVE) mu f_n
POSE_LIMIT_M, ANGLE_LIMIT_RAD = 1e-3, 1e-3  # validate's position_error_m, angle_error_rad


@pytest.fixture(scope="module")
def light_plan():
    pair = build_system("pair", 6.0)
    return plan(pair, load_path(CASE1),
                Bounds.for_system(pair, 200.0, grip="cone", friction=0.5, grip_reserve=RESERVE),
                gridpoints=100, fine=4)


def _at_maximum(path, reserve: float):
    """The checked cone plan (mu 0.5, F 200 N, N = 200) at the path's planned maximum payload."""
    from torus_bench.studies.payload import max_payload

    res = max_payload("pair", path,
                      Bounds.for_system("pair", 200.0, grip="cone", friction=0.5, grip_reserve=reserve),
                      gridpoints=200)
    pair = build_system("pair", res.max_payload)
    return plan(pair, path,
                Bounds.for_system(pair, 200.0, grip="cone", friction=0.5, grip_reserve=reserve),
                gridpoints=200)


@pytest.fixture(scope="module")
def case1_maximum():
    return _at_maximum(load_path(CASE1), RESERVE)


def _holds(r) -> bool:
    return (r.completed and r.slip_max < SLIP_LIMIT_M and r.position_error_max < POSE_LIMIT_M
            and r.angle_error_max < ANGLE_LIMIT_RAD)


def test_contact_replay_holds_the_bar_at_the_planned_maximum(case1_maximum) -> None:
    """Case 1 at its planned maximum with the reserve (15.41 kg; 16.23 kg without): measured
    slip 0.05 / 0.12 mm, bar 0.11 mm and 0.07 mrad off the plan; MuJoCo's friction = the plan's
    mu. The half-friction control drops the bar (slip 2.2 / 2.7 m)."""
    assert case1_maximum.payload > 15.0
    r = contact_replay(case1_maximum)
    assert r.friction_sim == r.friction_plan == 0.5 and r.grip_reserve == RESERVE
    assert _holds(r), r.metrics()
    half = contact_replay(case1_maximum, friction=0.25)
    assert not (half.slip_max < SLIP_LIMIT_M)


def test_contact_replay_at_the_maximum_is_deterministic(case1_maximum) -> None:
    a = contact_replay(case1_maximum).metrics()
    b = contact_replay(case1_maximum).metrics()
    a.pop("wall_time_s")
    b.pop("wall_time_s")
    assert a == b


def test_a_plan_without_grip_reserve_drops_the_bar() -> None:
    """The time-optimal plan at reserve 0 holds the friction rows at their bound wherever
    friction limits the motion (impending slip): on the first random path at its maximum
    (15.45 kg) the bar slides off (measured: metres; at reserve 0.1 the same path holds to
    0.34 mm, the test below). Case 1 at reserve 0 is borderline: 0.98 / 0.71 mm. The validator
    fails a real plan, and the reserve is not decoration."""
    from torus_bench.paths.random import random_path

    traj = _at_maximum(random_path(0), 0.0)
    r = contact_replay(traj)
    assert not (r.slip_max < SLIP_LIMIT_M)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_validate_contact_passes_random_paths_at_their_maximum(tmp_path, seed: int) -> None:
    """`validate --contact` (the API) on curved paths nobody picked (paths/random.py, the first
    seeds), each at its own planned maximum (cone, mu 0.5, 200 N, grip reserve 0.1, the payload
    search at the profile's 200 grid points): PASS, the bar held, and each half-friction
    control counts as slipped, also when it loses the bar so fast that the replay stops at
    its blow-up guard (seed 1, measured: "speed 13.2 rad/s > 13.2 at t = 1.43 s"; on main that
    read "did not slip" and failed the case, as on every held-out path of issue 20)."""
    from torus_bench.paths.files import path_to_toml
    from torus_bench.paths.random import random_path
    from torus_bench.paths.suite import SuiteCase
    from torus_bench.studies.payload import max_payload
    from torus_bench.studies.validate import RunSpec, load_profile, validate_case, with_grip

    path = random_path(seed)
    profile = with_grip(load_profile("paper"), "cone", 0.5, True, RESERVE)
    res = max_payload("pair", path,
                      Bounds.for_system("pair", 200.0, grip="cone", friction=0.5, grip_reserve=RESERVE),
                      gridpoints=profile.gridpoints)
    file = tmp_path / f"random{seed}.toml"
    file.write_text(path_to_toml(path), encoding="utf-8")
    case = SuiteCase(name=f"random{seed}", path_file=file, payloads_kg={})
    result = validate_case(RunSpec(case.name, "pair", res.max_payload, 200.0), case, profile)
    checks = {c.name: c for c in result.checks}
    assert result.verdict == "PASS", (seed, res.max_payload, [c for c in result.checks
                                                              if not c.passed])
    assert checks["half-friction control slips"].passed
    assert checks["MuJoCo warnings (contact)"].passed
    held = result.metrics["replay_contact"]
    assert held["completed"] and held["slip_max_m"] < 0.5 * SLIP_LIMIT_M  # by a margin
    half = result.metrics["replay_contact_half_friction"]
    assert not half["completed"] or half["slip_max_m"] >= SLIP_LIMIT_M
    if seed == 1:  # the control that blows up, counted as slipped
        assert not half["completed"], half


def test_contact_replay_is_deterministic(light_plan) -> None:
    a = contact_replay(light_plan).metrics()
    b = contact_replay(light_plan).metrics()
    a.pop("wall_time_s")
    b.pop("wall_time_s")
    assert a == b


def test_first_step_contact_forces_are_the_planned_squeeze(light_plan) -> None:
    """At t = 0 the pads' normal forces are the plan's f_n (the squeeze is in the feedforward):
    the left pad within 1% of the plan's (measured at 6 kg: 200.8 N against 200.0 N; the right
    pad 74.5 N against 73.9 N)."""
    r = contact_replay(light_plan)
    assert r.f_n[0, 0] == pytest.approx(r.f_n_ref[0, 0], rel=0.01, abs=1.0)
    assert np.all(r.f_n[0] > 0)


def test_light_plan_holds_and_its_half_friction_control_slips(light_plan) -> None:
    """6 kg (measured: slip 0.19 / 0.25 mm, bar 0.41 mm, 0.58 mrad; without the hands'
    feedforward the bar is 1.03 mm off); half friction: 358 / 230 mm."""
    assert _holds(contact_replay(light_plan))
    r = contact_replay(light_plan, friction=0.25)
    assert r.friction_sim == 0.25 and r.friction_plan == 0.5
    assert not (r.slip_max < SLIP_LIMIT_M)


def test_contact_replay_needs_a_cone_plan() -> None:
    pair = build_system("pair", 6.0)
    traj = plan(pair, load_path(CASE1), Bounds.for_system(pair, 200.0), gridpoints=40, fine=2)
    with pytest.raises(SimulationError, match="cone"):
        contact_replay(traj)
    cone = plan(pair, load_path(CASE1), Bounds.for_system(pair, 200.0, grip="cone", friction=0.5),
                gridpoints=40, fine=2)
    with pytest.raises(SimulationError, match="friction"):
        contact_replay(cone, friction=0.0)


def test_contact_model_loads_and_holds_still_without_warnings() -> None:
    """The MJCF loads; unpowered from the plan's start pose for 0.2 s, MuJoCo raises no
    warning and the state stays finite (the bar falls out of the pads, as it must)."""
    import mujoco

    from torus_bench.sim.contact import _Model, arm_angles

    pair = build_system("pair", 6.0)
    traj = plan(pair, load_path(CASE1), Bounds.for_system(pair, 200.0, grip="cone", friction=0.5),
                gridpoints=40, fine=2)
    model = _Model(6.0, 0.5, DEFAULT_TIMESTEP)
    q0 = arm_angles(traj.q[0])[0]
    model.d.qpos[model.arm_qpos] = q0
    model.d.qpos[model.bar_qpos] = model.bar_pose_for(q0)
    for _ in range(2000):
        mujoco.mj_step(model.m, model.d)
    assert np.all(np.isfinite(model.d.qpos))
    assert not any(model.d.warning[i].number for i in range(int(mujoco.mjtWarning.mjNWARNING)))
    # the replay's default step is the file's (its contacts' 0.2 ms need at least two steps)
    from torus_bench.sim.contact import model_path

    assert mujoco.MjModel.from_xml_path(model_path()).opt.timestep == DEFAULT_TIMESTEP


def test_contact_model_moves_the_bar_with_the_payload_mass() -> None:
    """MuJoCo's mass matrix has the payload on the free bar's rows (diag m, m, m L^2/12). The bar
    is a "simple" body whose rows come from dof_M0, fixed at compile time: without mj_setConst
    the bar moved with the file's 4.54 kg while gravity pulled on the payload (found when the
    first step's accelerations disagreed with the plan's by 2 m/s^2 at 6 kg)."""
    import mujoco

    from torus_bench.sim.contact import _Model

    for payload in (2.0, 16.0):
        model = _Model(payload, 0.5, DEFAULT_TIMESTEP)
        mujoco.mj_forward(model.m, model.d)
        M = np.zeros((model.m.nv, model.m.nv))
        mujoco.mj_fullM(model.m, model.d, M)
        bar = M[np.ix_(model.bar_dof, model.bar_dof)]
        expected = np.diag([payload, payload, payload * model.length**2 / 12.0])
        np.testing.assert_allclose(bar, expected, rtol=1e-12, atol=1e-12)
        mujoco.mj_forward(model.m, model.d)
        assert model.d.qfrc_bias[model.bar_dof[1]] == pytest.approx(payload * 9.81, rel=1e-12)


def test_validate_runs_the_contact_checks_and_their_control() -> None:
    """validate's hook: a cone case gets the contact replay's checks and the half-friction
    control. With the profile's grip reserve 0.1 the contact checks pass (measured at the
    paper's 9.07 kg: slip 0.22 mm, bar 0.28 mm and 0.18 mrad); without a reserve the same case
    fails them (slip 1.7 mm); the control slips in both. With the reserve the whole case
    passes (the welded replay's grip wrenches at 1.0016 of the full cone's rows)."""
    from torus_bench.paths.suite import load_suite
    from torus_bench.studies.validate import RunSpec, load_profile, validate_case, with_grip

    case = load_suite("paper").case("case1")
    spec = RunSpec("case1", "pair", 9.0718474, 200.0)
    contact = ("contact replay completed", "pad-bar slip (contact)",
               "bar position error (contact)", "bar angle error (contact)",
               "half-friction control slips")
    held = validate_case(spec, case, with_grip(load_profile("paper"), "cone", 0.5, True, 0.1))
    checks = {c.name: c for c in held.checks}
    assert {*contact, "grip wrenches vs the cone model"} <= set(checks)
    assert "grip force vs force limit" not in checks  # a world-axis check, not the cone's
    assert all(checks[name].passed for name in contact), [checks[n] for n in contact]
    assert held.verdict == "PASS", [c for c in held.checks if not c.passed]
    assert held.metrics["replay_contact"]["friction_sim"] == 0.5
    assert held.metrics["replay_contact"]["grip_reserve"] == 0.1
    assert held.metrics["replay_contact_half_friction"]["friction_sim"] == 0.25
    bare = validate_case(spec, case, with_grip(load_profile("paper"), "cone", 0.5, True))
    checks = {c.name: c for c in bare.checks}
    assert bare.verdict == "FAIL" and not checks["pad-bar slip (contact)"].passed
    assert checks["half-friction control slips"].passed


def _start_pose_model():
    """The contact model (6 kg, heavy hands) at a light cone plan's first pose, after mj_step1."""
    import mujoco

    from torus_bench.sim.contact import _Model, arm_angles

    pair = build_system("pair", 6.0)
    traj = plan(pair, load_path(CASE1), Bounds.for_system(pair, 200.0, grip="cone", friction=0.5),
                gridpoints=40, fine=2)
    model = _Model(6.0, 0.5, DEFAULT_TIMESTEP)
    q0 = arm_angles(traj.q[0])[0]
    model.d.qpos[model.arm_qpos] = q0
    model.d.qpos[model.bar_qpos] = model.bar_pose_for(q0)
    mujoco.mj_step1(model.m, model.d)
    return model


def test_motion_projector_removes_internal_force_and_keeps_the_motion() -> None:
    """Known answers for the "motion" control's projection at the start pose (pads treated as
    welded): the internal torques T_int produce no acceleration; P removes them (P T_int = 0),
    keeps any torque's accelerations, and leaves grip reactions without internal part."""
    model = _start_pose_model()
    T_int, P = model.motion_projector()
    maps = model.last_maps
    scale = np.abs(maps["qdd_tau"]).max()
    np.testing.assert_allclose(maps["qdd_tau"] @ T_int, 0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(P @ T_int, 0.0, atol=1e-9)
    tau = np.random.default_rng(0).normal(size=6) * model.limits
    np.testing.assert_allclose(maps["qdd_tau"] @ (P @ tau), maps["qdd_tau"] @ tau,
                               atol=1e-9 * scale * np.abs(tau).max())
    internal = maps["P_int"] @ maps["lam_tau"] @ (P @ tau)
    assert np.abs(internal).max() < 1e-9 * np.abs(maps["lam_tau"] @ tau).max()


def test_squeezed_raises_both_pads_and_keeps_the_net_wrench() -> None:
    """The grasp's set point: where the smaller planned f_n is below the floor, both pads'
    f_n rise by the same amount (an internal squeeze along the bar), the forces' sum and the
    moments unchanged; elsewhere the plan's wrenches as they are."""
    from torus_bench.sim.contact import plan_contact_forces_for, squeezed

    alpha = np.array([0.3, -1.2])
    e = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
    nrm = np.stack([-np.sin(alpha), np.cos(alpha)], axis=1)
    # left f_n 40 / 2 N, right 1 / 60 N, shears and moments arbitrary
    grip = np.column_stack([40 * e[:, 0] + 3 * nrm[:, 0], 40 * e[:, 1] + 3 * nrm[:, 1], [0.2, -0.1],
                            -1 * e[:, 0] - 4 * nrm[:, 0], -1 * e[:, 1] - 4 * nrm[:, 1], [0.05, 0.3]])
    grip[1, :2] = 2 * e[1] + 3 * nrm[1]
    grip[1, 3:5] = -60 * e[1] - 4 * nrm[1]
    out = squeezed(grip, alpha, ("left", "right"), 5.0)
    fn, ft, mom = plan_contact_forces_for(("left", "right"), out, alpha)
    np.testing.assert_allclose(fn, [[44.0, 5.0], [5.0, 63.0]], atol=1e-12)
    np.testing.assert_allclose(ft, [[3.0, -4.0], [3.0, -4.0]], atol=1e-12)
    np.testing.assert_allclose(mom, grip[:, [2, 5]], atol=0)
    np.testing.assert_allclose(out[:, :2] + out[:, 3:5], grip[:, :2] + grip[:, 3:5], atol=1e-12)
    np.testing.assert_array_equal(squeezed(grip, alpha, ("left", "right"), 0.5), grip)


def test_internal_torque_changes_only_the_internal_grip_force() -> None:
    """The grasp's force loop at the start pose (pads treated as welded): the torque asked for
    an internal change produces that internal grip wrench (squeeze, shear pair, moments), no
    acceleration, and nothing for a change that is a net wrench on the bar."""
    model = _start_pose_model()
    T_int, _ = model.motion_projector()
    maps = model.last_maps
    change = np.random.default_rng(1).normal(size=6) * [10, 10, 0.5, 10, 10, 0.5]
    tau = model.internal_torque(change, T_int)
    np.testing.assert_allclose(maps["P_int"] @ maps["lam_tau"] @ tau, maps["P_int"] @ change,
                               atol=1e-9 * np.abs(change).max())
    scale = np.abs(maps["qdd_tau"]).max() * np.abs(tau).max()
    np.testing.assert_allclose(maps["qdd_tau"] @ tau, 0.0, atol=1e-9 * scale)
    net = change - maps["P_int"] @ change
    np.testing.assert_allclose(model.internal_torque(net, T_int), 0.0, atol=1e-9 * np.abs(tau).max())


def test_grasp_control_is_deterministic_and_its_half_friction_control_slips(light_plan) -> None:
    """control="grasp" (impratio 100, as measured in docs/results.md, "Fourth attempt"): same
    metrics twice; at half the plan's friction it slips (the bar dropped)."""
    kw = {"control": "grasp", "impratio": 100.0}
    a = contact_replay(light_plan, **kw).metrics()
    b = contact_replay(light_plan, **kw).metrics()
    a.pop("wall_time_s")
    b.pop("wall_time_s")
    assert a == b and a["completed"]
    half = contact_replay(light_plan, friction=0.25, **kw)
    assert not (half.slip_max < SLIP_LIMIT_M)


@pytest.mark.parametrize("draw", [0, 1, 2])
def test_contact_replay_holds_random_bounds_at_their_maximum(draw: int) -> None:
    """Random path, friction and squeeze limit (the first draws of a seeded generator): mu in
    [0.3, 1], F in [100, 300] N. Draw 0 (mu 0.72, F 194 N) is a 53 s plan that crawls through
    a near-static bottleneck: with impratio 1 MuJoCo's friction crept 3.65 mm there; the
    model's impratio 100 holds it to 0.01 mm (docs/results.md)."""
    from torus_bench.paths.random import random_path
    from torus_bench.studies.payload import max_payload

    rng = np.random.default_rng(1000 + draw)
    seed, mu, F = int(rng.integers(100, 10000)), float(rng.uniform(0.3, 1.0)), float(rng.uniform(100, 300))
    path = random_path(seed)
    bounds = Bounds.for_system("pair", F, grip="cone", friction=mu, grip_reserve=RESERVE)
    res = max_payload("pair", path, bounds, gridpoints=200)
    traj = plan(build_system("pair", res.max_payload), path, bounds, gridpoints=200)
    r = contact_replay(traj)
    assert _holds(r), (draw, r.metrics())
    half = contact_replay(traj, friction=0.5 * mu)
    assert not (half.slip_max < SLIP_LIMIT_M)

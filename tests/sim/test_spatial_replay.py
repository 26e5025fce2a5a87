"""The spatial replay (sim/spatial_replay.py) on one Panda and on the Panda pair: the replay's
MuJoCo model agrees with Pinocchio, a plan replays within the profile, a 110% payload planned
with raised limits does not, and the pair's welds close the loop under an internal wrench
(and open it at MuJoCo's default softness). Its feedback (sim/feedback.py): a user's xArm7
tracks with the profile's acceleration gains and the Panda's old N m/rad gains are refused on
it; the loop ratio is the discrete loop's edge."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from engine_gap import engine_gap

import torus_bench.sim.spatial_replay as spatial_replay
from torus_bench.errors import InfeasibleError, SimulationError, UnstableGainsError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.paths.system_joints import system_joints
from torus_bench.planning.spatial import plan_spatial
from torus_bench.planning.spatial_reference import JointReference, PlannedMotion, planned_motion
from torus_bench.resources import repo_root
from torus_bench.sim import feedback
from torus_bench.sim.feedback import InertiaGains, apparent_inertia, fixed_gains_ratio, inertia_matrix
from torus_bench.sim.spatial_replay import replay_model, replay_spatial, rotation_angle
from torus_bench.studies.validate_spatial import (
    load_spatial_profile,
    replay_checks,
    scaled_bounds,
)

SPATIAL = repo_root() / "validation" / "paths" / "spatial"
PROFILE = load_spatial_profile("spatial")
TOL = PROFILE.tolerance
GRID = 150  # planning grid of these tests (the profile's is 200)
REACH_MAX = 5.24  # [kg] panda_reach's maximum payload (bisection, validation/suites/spatial.toml)


@pytest.mark.parametrize("name", ["panda", "panda-pair"])
def test_the_replay_model_agrees_with_pinocchio(name: str) -> None:
    """M and bias forces of the model the replay runs (its copy at the replay's step, welds
    re-asserted) equal Pinocchio's to 1e-9 relative at random states; the same check sees a
    1 kg payload difference (> 1e-4), so it can fail."""
    system = build_spatial_system(name, 2.0)
    m, _ = replay_model(system, PROFILE.timestep_s)
    assert m.opt.timestep == PROFILE.timestep_s
    assert engine_gap(system, m, np.random.default_rng(3)) < 1e-9
    heavier, _ = replay_model(system.with_payload(3.0), PROFILE.timestep_s)
    assert engine_gap(system, heavier, np.random.default_rng(3)) > 1e-4


def test_rotation_angle_is_accurate_near_zero() -> None:
    import pinocchio as pin

    for angle in (1e-9, 1e-5, 0.3, 3.0):
        R = pin.exp3(np.array([0.0, angle, 0.0]))
        assert rotation_angle(np.eye(3), R) == pytest.approx(angle, rel=1e-6)


def test_a_bad_timestep_is_refused() -> None:
    system = build_spatial_system("panda-pair", 1.0)
    with pytest.raises(SimulationError, match="half the welds' solref"):
        replay_model(system, 0.0015)  # > 0.001 s: half the welds' 0.002 s time constant
    with pytest.raises(SimulationError, match="> 0 s"):
        replay_model(system, 0.0)


@pytest.fixture(scope="module")
def reach():
    system = build_spatial_system("panda")
    return system, load_spatial_path(SPATIAL / "panda_reach.toml", system)


def _failed(rep, arms: int = 1) -> list[str]:
    return [c.name for c in replay_checks(rep, TOL, arms) if not c.passed]


def test_the_one_planned_motion_is_the_plan(reach) -> None:
    """planned_motion: s(t) integrates s' (finite differences), tau = rnea at the payload."""
    system, path = reach
    system = system.with_payload(2.0)
    plan = plan_spatial(system, path, gridpoints=GRID)
    motion = planned_motion(system, path, plan)
    assert motion.duration == pytest.approx(plan.duration, rel=1e-12)
    t = np.linspace(0.01, motion.duration - 0.01, 50)
    h = 1e-6
    ref, ahead, behind = motion.at(t), motion.at(t + h), motion.at(t - h)
    assert np.abs((ahead.q - behind.q) / (2 * h) - ref.qd).max() < 1e-5
    assert np.allclose(ref.tau, rnea_batch(system, ref.q, ref.qd, ref.qdd), atol=1e-12)
    empty = rnea_batch(system.with_payload(0.0), ref.q, ref.qd, ref.qdd)
    assert np.abs(ref.tau - empty).max() > 1.0  # the payload is in the hand


def test_a_plan_near_the_maximum_replays_within_the_profile(reach) -> None:
    system, path = reach
    system = system.with_payload(5.2)
    plan = plan_spatial(system, path, gridpoints=GRID)
    rep = replay_spatial(system, planned_motion(system, path, plan),
                         gains=PROFILE.replay_gains(system), timestep=PROFILE.timestep_s)
    assert _failed(rep) == []
    assert rep.joint_error_max < 0.1 * TOL["joint_error_rad"]  # measured 5e-6 rad
    assert rep.torque_excess_ratio < 0.1 * TOL["torque_excess_ratio"]
    assert rep.warning_count == 0 and rep.completed


def test_110_percent_planned_with_raised_limits_fails(reach) -> None:
    """The negative control: 1.1 x the maximum cannot be planned at the true limits; planned
    with limits x 1.25 it replays on the true motors with clipped torques and lost tracking."""
    system, path = reach
    system = system.with_payload(1.1 * REACH_MAX)
    with pytest.raises(InfeasibleError):
        plan_spatial(system, path, gridpoints=GRID)
    plan = plan_spatial(system, path, scaled_bounds(system, 1.25), gridpoints=GRID)
    rep = replay_spatial(system, planned_motion(system, path, plan),
                         gains=PROFILE.replay_gains(system), timestep=PROFILE.timestep_s)
    failed = _failed(rep)
    assert "torque demanded beyond limits" in failed and "joint tracking error" in failed
    assert rep.torque_excess_ratio > 10 * TOL["torque_excess_ratio"]


def test_another_payload_is_refused(reach) -> None:
    system, path = reach
    plan = plan_spatial(system.with_payload(1.0), path, gridpoints=GRID)
    motion = planned_motion(system.with_payload(1.0), path, plan)
    with pytest.raises(SimulationError, match="planned for"):
        replay_spatial(system.with_payload(2.0), motion)


# --- the pair: a closed-chain motion with an internal wrench ----------------------------------

SQUEEZE_N = 30.0  # [N] internal force along the box's x axis, held by the welds
PAIR_T = 1.0  # [s] duration of the test motion


@pytest.fixture(scope="module")
def pair_motion():
    """A consistent reference of the pair along the lift path: a quintic rest-to-rest s(t),
    every joint by the IK, torques = the tree's rnea (the box in the left hand) + J_c^T f, an
    internal squeeze f along world x (J_c: d(object - object@right)/dq), which the welds must
    carry; as the pair's planning will deliver its internal wrench."""
    import pinocchio as pin

    system = build_spatial_system("panda-pair", 2.0)
    path = load_spatial_path(SPATIAL / "lift.toml", system, check=False)
    model, data = system.pin_model, system.pin_data
    fa, fb = model.getFrameId("object"), model.getFrameId("object@right")
    squeeze = np.array([SQUEEZE_N, 0.0, 0.0])

    def at(t: np.ndarray) -> JointReference:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        r = np.clip(t / PAIR_T, 0.0, 1.0)
        span = path.s_end - path.s_start
        s = path.s_start + span * (10 * r**3 - 15 * r**4 + 6 * r**5)
        sd = span * (30 * r**2 - 60 * r**3 + 30 * r**4) / PAIR_T
        sdd = span * (60 * r - 180 * r**2 + 120 * r**3) / PAIR_T**2
        js = system_joints(path, system, s)
        qd = js.q_s * sd[:, None]
        qdd = js.q_s * sdd[:, None] + js.q_ss * (sd**2)[:, None]
        tau = rnea_batch(system, js.q, qd, qdd)
        for k, q in enumerate(js.q):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            Jc = (pin.getFrameJacobian(model, data, fa, pin.LOCAL_WORLD_ALIGNED)
                  - pin.getFrameJacobian(model, data, fb, pin.LOCAL_WORLD_ALIGNED))[:3]
            tau[k] += Jc.T @ squeeze
        return JointReference(t, js.q, qd, qdd, tau)

    return system, PlannedMotion(system.name, system.payload, PAIR_T, at)


def test_the_pair_replay_closes_the_loop_under_an_internal_wrench(pair_motion) -> None:
    system, motion = pair_motion
    rep = replay_spatial(system, motion, gains=PROFILE.replay_gains(system),
                         timestep=PROFILE.timestep_s)
    assert _failed(rep, arms=2) == []
    assert rep.loop_position_max < 0.01 * TOL["loop_residual_m"]  # measured 1.6e-7 m
    assert rep.loop_angle_max < 0.1 * TOL["loop_residual_rad"]  # 6e-7 rad
    # the weld carries the squeeze: its force rows balance the feedforward's J_c^T f, so the
    # x row is -f (measured -29.9995 N; the others < 4e-4 N)
    assert np.nanmedian(rep.weld_force[:, 0]) == pytest.approx(-SQUEEZE_N, rel=1e-3)
    assert np.nanmax(np.abs(rep.weld_force[:, 1:3])) < 1e-3 * SQUEEZE_N
    assert rep.weld_force_max == pytest.approx(SQUEEZE_N, rel=1e-3)


def test_the_default_weld_softness_opens_the_loop(pair_motion, monkeypatch) -> None:
    """MuJoCo's default solref/solimp: the same motion opens the loop beyond the tolerance
    (measured 4.5e-4 m, 1.3e-3 rad): the replay's weld settings are what closes it."""
    system, motion = pair_motion
    monkeypatch.setattr(spatial_replay, "WELD_SOLREF", (0.02, 1.0))
    monkeypatch.setattr(spatial_replay, "WELD_SOLIMP", (0.9, 0.95, 0.001, 0.5, 2.0))
    short = replace(motion, duration=0.5)
    rep = replay_spatial(system, short, gains=PROFILE.replay_gains(system),
                         timestep=PROFILE.timestep_s)
    failed = _failed(rep, arms=2)
    assert "loop closure (weld position)" in failed, failed


def test_the_acceleration_window_passes_a_weld_start_transient_and_fails_a_sustained_excess() -> None:
    """The judged joint acceleration is the mean over ACCELERATION_WINDOW_S: a soft weld's
    start-up offset (3% over the limit at t = 0, decaying with the weld's 2 ms time constant,
    as measured on the pair's rotate path) stays below 1.01; 2% over the limit held for two
    windows does not (the check can fail); a constant value is its own mean."""
    from torus_bench.sim.spatial_replay import ACCELERATION_WINDOW_S, _limit_ratio, _window_mean

    dt, limit = 0.00025, np.array([7.5])
    t = np.arange(0.0, 0.2, dt)
    transient = limit * (1.0 - 0.03 * (t / 0.2)) + limit * 0.03 * np.exp(-t / 0.002)
    assert _limit_ratio(transient[:, None], limit) > 1.02  # instantaneous: over
    assert _limit_ratio(_window_mean(transient[:, None], dt), limit) < 1.01
    sustained = np.where(t < 2 * ACCELERATION_WINDOW_S, 1.02, 0.5) * limit
    assert _limit_ratio(_window_mean(sustained[:, None], dt), limit) == pytest.approx(1.02)
    flat = np.full((50, 2), 3.0)
    np.testing.assert_allclose(_window_mean(flat, dt), 3.0)


# --- the feedback: gains in acceleration units on any arm (sim/feedback.py) -------------------

XARM_SYSTEM = """name = "xarm7"
[[arms]]
name = "arm"
urdf = "xarm_description/urdf/xarm7.urdf"
hand_frame = "link_eef"
grasp_position = [0.0, 0.0, 0.04]
[object]
size = [0.06, 0.06, 0.06]
mass = 0.0
"""
XARM_PATH = """kind = "joint"
name = "xarm_reach"
system = "xarm7.toml"
degree = 3
control_points = [
  [0.0,    -0.3,    0.0,    0.6,    0.0,    0.9,    0.0],
  [0.0889, -0.2222, 0.0333, 0.6778, 0.0444, 0.9111, 0.0556],
  [0.2667, -0.0667, 0.1,    0.8333, 0.1333, 0.9333, 0.1667],
  [0.5333,  0.1667, 0.2,    1.0667, 0.2667, 0.9667, 0.3333],
  [0.7111,  0.3222, 0.2667, 1.2222, 0.3556, 0.9889, 0.4444],
  [0.8,     0.4,    0.3,    1.3,    0.4,    1.0,    0.5],
]
"""
XARM_KG = 2.4  # [kg] about half the path's maximum (4.74 kg, bisection at 200 grid points)


@pytest.fixture(scope="module")
def xarm(tmp_path_factory):
    """A user's xArm7 (example-robot-data's xarm7.urdf, a system file of one's own) on a joint
    reach of one's own at 2.4 kg, planned; its 0.17 kg last link is what the old N m/rad gains
    could not drive."""
    folder = tmp_path_factory.mktemp("xarm")
    (folder / "xarm7.toml").write_text(XARM_SYSTEM)
    (folder / "xarm_reach.toml").write_text(XARM_PATH)
    system = build_spatial_system(folder / "xarm7.toml", XARM_KG)
    path = load_spatial_path(folder / "xarm_reach.toml", system)
    plan = plan_spatial(system, path, gridpoints=GRID)
    return system, planned_motion(system, path, plan)


def _old_gains(system):
    """The spatial profile's gains until 2026-12: 2000 N m/rad, 120 N m s/rad, "limit"."""
    return replace(PROFILE, kp=2000.0, kd=120.0, gain_scaling="limit", kp_per_s2=None,
                   kd_per_s=None).replay_gains(system)


def test_an_xarm_replays_within_the_profile(xarm) -> None:
    """The profile's acceleration gains x each joint's apparent inertia: the xArm tracks
    (measured 4e-5 rad at 200 grid points) with its discrete loop far from the edge."""
    system, motion = xarm
    gains = PROFILE.replay_gains(system)
    assert isinstance(gains, InertiaGains)
    rep = replay_spatial(system, motion, gains=gains, timestep=PROFILE.timestep_s)
    assert _failed(rep) == []
    assert rep.joint_error_max < 0.2 * TOL["joint_error_rad"]
    assert rep.loop_ratio < 0.2  # measured 0.13; <= 0.35 on any 7-joint arm
    assert rep.metrics()["loop_ratio"] == rep.loop_ratio


def test_the_old_panda_gains_on_the_xarm_are_refused_and_would_fail(xarm, monkeypatch) -> None:
    """The Panda's N m/rad gains put the xArm's explicit loop past the edge (ratio 4.2 > 1):
    refused in one line; replayed anyway (the limit lifted) they lose the motion, which is why
    the check refuses them."""
    system, motion = xarm
    with pytest.raises(UnstableGainsError, match="near or past instability") as info:
        replay_spatial(system, motion, gains=_old_gains(system), timestep=PROFILE.timestep_s)
    assert info.value.ratio > 1.0 and "\n" not in str(info.value)
    monkeypatch.setattr(feedback, "LOOP_RATIO_LIMIT", float("inf"))
    rep = replay_spatial(system, motion, gains=_old_gains(system), timestep=PROFILE.timestep_s)
    failed = _failed(rep)
    assert "joint tracking error" in failed and "torque demanded beyond limits" in failed
    assert rep.joint_error_max > 10 * TOL["joint_error_rad"]  # measured 90 mrad, 791% excess


@pytest.mark.parametrize("name", ["panda_reach", "panda_wave"])
def test_the_panda_tracks_as_with_the_old_gains(name: str) -> None:
    """The acceleration gains on the suite's Panda cases: tracking within a factor 3 of the
    old N m/rad gains' (measured 2.1e-6 vs 5.0e-6 rad, 1.4e-5 vs 1.1e-5 at 200 grid points),
    both within a tenth of the profile's tolerances."""
    system = build_spatial_system("panda", {"panda_reach": 5.2, "panda_wave": 6.9}[name])
    path = load_spatial_path(SPATIAL / f"{name}.toml", system)
    motion = planned_motion(system, path, plan_spatial(system, path, gridpoints=GRID))
    new, old = (replay_spatial(system, motion, gains=g, timestep=PROFILE.timestep_s)
                for g in (PROFILE.replay_gains(system), _old_gains(system)))
    for rep in (new, old):
        assert _failed(rep) == []
        assert rep.joint_error_max < 0.1 * TOL["joint_error_rad"]
        assert rep.torque_excess_ratio < 0.1 * TOL["torque_excess_ratio"]
    assert old.joint_error_max / 3 < new.joint_error_max < 3 * old.joint_error_max
    assert 0.8 < old.loop_ratio < 0.9 and new.loop_ratio < 0.2  # measured 0.85, 0.14


def _discrete_radius(M: np.ndarray, kp: np.ndarray, kd: np.ndarray, dt: float) -> float:
    """Spectral radius of semi-implicit Euler with the PD on the step's state, frozen M:
    v' = v - dt M^-1 (Kp x + Kd v), x' = x + dt v'."""
    n = len(M)
    Mi = np.linalg.inv(M)
    Av = np.hstack([-dt * Mi @ np.diag(kp), np.eye(n) - dt * Mi @ np.diag(kd)])
    A = np.vstack([np.hstack([np.eye(n), np.zeros((n, n))]) + dt * Av, Av])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


@pytest.mark.parametrize("name,file,kg", [("panda", "panda_reach", 5.2),
                                          ("panda-pair", "lift", 35.0)])
def test_the_loop_ratio_is_the_edge_of_the_discrete_loop(name: str, file: str, kg: float) -> None:
    """At states along a suite path: gains scaled to 0.95 / ratio are stable (spectral radius
    < 1 of the discrete loop built here), 1.05 / ratio unstable; the apparent inertia's ratio
    is below its bound n (kp dt^2 + 2 kd dt) / 4, while with the locked inertia M_ii the same
    gains are past the edge somewhere on the path (lam_max up to ~190-220 against 2.7 here):
    the reason for 1 / (M^-1)_ii."""
    system = build_spatial_system(name, kg)
    path = load_spatial_path(SPATIAL / f"{file}.toml", system, check=False)
    m, d = system.mujoco_copy()
    dt, gains = PROFILE.timestep_s, PROFILE.replay_gains(system)
    ratios, locked_ratios = [], []
    for q in system_joints(path, system, np.linspace(path.s_start, path.s_end, 7)).q:
        M = inertia_matrix(m, d, q)
        scale = apparent_inertia(M)
        kp, kd = gains.kp * scale, gains.kd * scale
        ratio = fixed_gains_ratio(M, kp, kd, dt)
        assert ratio < gains.bound(dt, system.nv)
        assert _discrete_radius(M, 0.95 / ratio * kp, 0.95 / ratio * kd, dt) < 1.0
        assert _discrete_radius(M, 1.05 / ratio * kp, 1.05 / ratio * kd, dt) > 1.0
        locked = np.diag(M)
        ratios.append(ratio)
        locked_ratios.append(fixed_gains_ratio(M, gains.kp * locked, gains.kd * locked, dt))
    assert max(ratios) < 0.2 and max(locked_ratios) > 1.0  # measured 0.14; 9.5 on panda_reach


def test_bad_inertia_gains_are_refused() -> None:
    with pytest.raises(SimulationError, match="finite and >= 0"):
        InertiaGains(-1.0, 400.0)
    with pytest.raises(SimulationError, match="finite and >= 0"):
        InertiaGains(4e4, float("nan"))

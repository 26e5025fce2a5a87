"""MuJoCo replay of planned motions and the cross-engine inverse-dynamics check (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import SimulationError
from torus_bench.model.system import System, build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.planning.trajectory import Trajectory
from torus_bench.resources import repo_root
from torus_bench.sim.inverse import inverse_check
from torus_bench.sim.reference import ReferenceSignal, reference_at
from torus_bench.sim.replay import Gains, replay
from torus_bench.studies.validate import load_profile

PROFILE = load_profile("paper")
TOL = PROFILE.tolerance
GRID = 100  # grid points: enough for these checks, cheap for the pair


def _path(name: str):
    return load_path(repo_root() / "validation" / "paths" / f"{name}.toml")


@pytest.fixture(scope="module")
def planned() -> dict[str, tuple[System, Trajectory]]:
    """One feasible plan per system at the paper suite's payloads (case 2, and case 1 with
    the force limit for the pair)."""
    out = {}
    for key, (name, payload, case, limit) in {
        "left": ("left", 2.7215542, "case2", None),
        "right": ("right", 4.5359237, "case1", None),
        "pair": ("pair", 9.0718474, "case1", 200.0),
    }.items():
        system = build_system(name, payload)
        out[key] = (system, plan(system, _path(case), Bounds.for_system(system, limit), gridpoints=GRID))
    return out


def _pd(system: System, traj: Trajectory):
    return replay(system, traj, mode="pd", gains=PROFILE.gains(system.model_torque_limits),
                  timestep=PROFILE.timestep_s)


@pytest.mark.parametrize("name", ["left", "right", "pair"])
def test_mj_inverse_matches_planned_torques(planned, name: str) -> None:
    """MuJoCo's inverse dynamics (constraints off) = B tau + J^T lam of the plan to 1e-6 N m,
    with the null-space term removed (pair) and with the planned lam itself."""
    system, traj = planned[name]
    check = inverse_check(system, traj)
    assert check.samples == traj.t.size
    assert check.projected_max < 1e-6
    assert check.full_max < 1e-6


def test_inverse_check_ignores_internal_forces_but_not_wrong_torques(planned) -> None:
    """Adding an internal force (a null-space move of (tau, lam) that changes neither the
    motion nor the equations) keeps the projected residual at 0; 1% more torque does not."""
    from dataclasses import replace

    from torus_bench.model.dynamics import inverse_dynamics

    system, traj = planned["pair"]
    j = traj.t.size // 2
    inv = inverse_dynamics(system, traj.q[j], traj.qd[j], traj.qdd[j])
    y = np.array([5.0, -3.0, 2.0])  # N-space coordinates [N m, N]
    dw = inv.N @ y
    tau = traj.tau.copy()
    tau[j] += dw[: system.n_actuators]
    moved = inverse_check(system, replace(traj, tau=tau))
    assert moved.projected[j] < 1e-6
    assert moved.full[j] > 1e-3  # the planned lam no longer matches the moved torques
    wrong = inverse_check(system, replace(traj, tau=1.01 * traj.tau))
    assert wrong.projected_max > 1e-2


@pytest.mark.parametrize("name", ["left", "right", "pair"])
def test_pd_replay_tracks_within_the_profile(planned, name: str) -> None:
    """Feedforward + PD, clipped at the motor limits, at the profile's timestep and gains:
    joints within 1e-3 rad, bar within 1 mm / 1e-3 rad, PD demand beyond the limits under 1%
    of a limit, grip forces within max(2 N, 1%), loop closed, no warnings, no blow-up."""
    system, traj = planned[name]
    rep = _pd(system, traj)
    print(f"{name}: joints {rep.joint_error_max:.2e} rad, bar {rep.position_error_max:.2e} m, "
          f"excess {rep.torque_excess_max:.3f} N m, grip {rep.grip_force_error_max:.3f} N")
    assert rep.completed and rep.warning_count == 0
    assert rep.joint_error_max < TOL["joint_error_rad"]
    assert rep.position_error_max < TOL["position_error_m"]
    assert rep.angle_error_max < TOL["angle_error_rad"]
    assert rep.torque_excess_ratio < TOL["torque_excess_ratio"]
    assert rep.grip_force_error_max < max(TOL["grip_force_n"], TOL["grip_force_rel"] * rep.grip_force_scale)
    assert rep.loop_residual_max < TOL["loop_residual_m"]
    assert rep.energy_error < TOL["energy_error"]
    # the motors never exceed their limits in the simulation
    assert np.all(np.abs(rep.ctrl) <= rep.limits + 1e-12)
    # saturation (reported, no verdict): the share of time on >= 1 + p - d bounds; in the replay
    # the PD moves motors off their limits by up to a few tenths of a percent, so fewer count
    assert traj.min_active_theory == (4 if name == "pair" else 1)
    print(f"saturated: plan {traj.saturated_fraction:.3f}, replay {rep.saturated_fraction:.3f}")
    assert traj.saturated_fraction > 0.3
    assert rep.saturated_fraction > 0.5 * traj.saturated_fraction


def test_open_loop_drifts_more_than_pd(planned) -> None:
    """Open loop the planned torques alone drift (reported, no verdict); the PD removes most."""
    system, traj = planned["pair"]
    open_loop = replay(system, traj, mode="open_loop", timestep=PROFILE.timestep_s)
    pd = _pd(system, traj)
    assert np.isfinite(open_loop.joint_error_max)
    assert open_loop.pd_ratio_max == 0.0
    assert open_loop.joint_error_max > 2.0 * pd.joint_error_max


def test_grip_forces_from_mujoco_have_the_plan_sign(planned) -> None:
    """The connect's force rows are the force on site1 (the bar's right end): the right hand's
    force on the bar, the plan's sign convention; the left hand's follows by Newton-Euler."""
    system, traj = planned["pair"]
    rep = _pd(system, traj)
    sim, ref = rep.grip, rep.grip_ref
    for col in range(6):
        assert np.corrcoef(sim[:, col], ref[:, col])[0, 1] > 0.99 or np.ptp(ref[:, col]) < 1.0


def test_wrong_torques_fail_tracking(planned) -> None:
    """Control: 5% less feedforward torque and no PD leaves the tolerance far behind."""
    from dataclasses import replace

    system, traj = planned["left"]
    rep = replay(system, replace(traj, tau=0.95 * traj.tau), mode="open_loop",
                 timestep=PROFILE.timestep_s)
    assert rep.joint_error_max > 10 * TOL["joint_error_rad"]


def test_payload_zero_cannot_be_simulated() -> None:
    system = build_system("left", 0.0)
    traj = plan(system, _path("case2"), gridpoints=30)
    with pytest.raises(SimulationError, match="payload 0 kg cannot be simulated"):
        replay(system, traj)


def test_replay_checks_its_inputs(planned) -> None:
    system, traj = planned["left"]
    other = build_system("left", 3.0)
    with pytest.raises(SimulationError, match="payload"):
        replay(other, traj)
    with pytest.raises(SimulationError, match="planned for 'left'"):
        replay(planned["right"][0], traj)
    with pytest.raises(SimulationError, match="solref"):
        replay(*planned["pair"], timestep=0.0015)
    with pytest.raises(SimulationError, match="gains"):
        Gains.of(3, -1.0, 0.0)


def test_replay_restores_the_model(planned) -> None:
    """The replay runs at its own timestep with MuJoCo's energy flag on, and restores both.
    Can fail: the model's timestep (0.001 s) differs from the run's and its energy flag is off
    (asserted first), so a replay that did not restore them would leave 0.0005 s or the flag."""
    import mujoco

    system, traj = planned["pair"]
    m = system.mj_model
    before = (float(m.opt.timestep), int(m.opt.enableflags))
    energy = int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    assert before[0] != 0.0005 and not before[1] & energy
    replay(system, traj, timestep=0.0005)
    assert float(m.opt.timestep) == before[0] and int(m.opt.enableflags) == before[1]


def test_pair_motors_are_limited_per_actuator_not_per_joint(planned) -> None:
    """The pair's motor limits are the actuators' ctrlrange; no joint has an actuatorfrcrange,
    since MuJoCo clamps the SUM of the motors on a joint: the right wrist's tendon motor acts on
    all five joints, and a clamp at 67.8 N m on left psi would cut left psi + right psi
    (135.6 N m) in half. Can fail: with `actuatorfrcrange="-67.8 67.8"` on the wrist class,
    jnt_actfrclimited is set on left psi and qfrc_actuator there is 67.8, not B ctrl = 135.6
    (checked by hand on a modified pair.xml)."""
    import mujoco

    system, _ = planned["pair"]
    m = system.mj_model
    assert not np.any(m.jnt_actfrclimited)
    assert np.all(m.actuator_ctrllimited)
    limits = system.model_torque_limits
    assert np.array_equal(m.actuator_ctrlrange, np.column_stack([-limits, limits]))
    d = mujoco.MjData(m)
    d.ctrl[:] = limits  # every motor at its upper limit
    mujoco.mj_forward(m, d)
    left_psi = system.joint_names.index("left_psi")
    assert np.allclose(d.qfrc_actuator, system.B @ limits, rtol=0.0, atol=1e-9)
    assert d.qfrc_actuator[left_psi] > limits[system.actuator_index("left_psi")] + 1.0


def test_reference_is_right_continuous_and_exact_in_s(planned) -> None:
    """At a segment join (a repeated time) the reference takes the next segment's values;
    s(t) is the plan's constant-s'' parabola; means over a step of a constant are the constant."""
    _, traj = planned["left"]
    joins = np.flatnonzero(np.diff(traj.t) == 0.0)
    j = int(joins[len(joins) // 2])
    ref = reference_at(traj, np.array([traj.t[j]]))
    assert np.allclose(ref.tau[0], traj.tau[j + 1])
    i = j + 3
    tq = np.array([0.5 * (traj.t[i] + traj.t[i + 1])])
    tau = tq[0] - traj.t[i]
    s_exact = traj.s[i] + traj.sd[i] * tau + 0.5 * traj.sdd[i] * tau**2
    assert abs(reference_at(traj, tq).s[0] - s_exact) < 1e-12
    signal = ReferenceSignal(traj)
    means = signal.step_means("tau", np.array([0.0, 0.1]), 1e-3)
    assert means.shape == (2, 3)
    end = reference_at(traj, np.array([traj.duration + 1.0]))
    assert np.allclose(end.q[0], traj.q[-1]) and np.allclose(end.qd[0], 0.0, atol=1e-9)

"""Our static inverse dynamics really holds the pair in MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
from conftest import PAIR_POSES, pair_configuration

from torus_bench.model import dynamics as dyn
from torus_bench.model.system import System

KP = 200.0  # [N m/rad] joint-space PD stiffness, per motor (on actuator_length)
KD = 20.0  # [N m s/rad] joint-space PD damping, per motor (on actuator_velocity)
DURATION = 2.0  # [s]


def holding_torques(system: System, q: np.ndarray) -> np.ndarray:
    """Static (v = a = 0) motor torques from our constrained inverse dynamics.

    Of all solutions w0 + N y, the one with the smallest limit-scaled norm ||tau / limit||
    (least squares over the 3-dim null space of internal forces); it keeps every motor well
    inside its limit at the test payloads where the plain minimum-norm (tau, lam) may not."""
    inv = dyn.inverse_dynamics(system, q, np.zeros(system.nv), np.zeros(system.nv))
    scale = 1.0 / system.torque_limits
    y, *_ = np.linalg.lstsq(scale[:, None] * inv.N[: system.n_actuators],
                            -scale * inv.w0[: system.n_actuators], rcond=None)
    return inv.torques(y)


@dataclass(frozen=True)
class HoldResult:
    loop_residual: float  # [m] max |bar right end - right wrist| over the run
    bar_motion: float  # [m] max distance of the bar centre from its start
    pd_fraction: np.ndarray  # (6,) max |PD torque| / motor limit
    warnings: int


def hold(system: System, q0: np.ndarray, tau: np.ndarray) -> HoldResult:
    """Simulate DURATION s: d.ctrl = tau + PD on each motor's actuator_length/velocity (the
    right wrist motor's is the tendon's), holding the start pose."""
    m, d = system.mj_model, system.mj_data
    mujoco.mj_resetData(m, d)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    length0 = d.actuator_length.copy()
    bar, end, wrist = (m.site(n).id for n in ("bar_center", "bar_right_end", "right_wrist"))
    centre0 = d.site_xpos[bar].copy()
    pd_max = np.zeros(m.nu)
    residual = motion = 0.0
    for _ in range(round(DURATION / m.opt.timestep)):
        pd = -KP * (d.actuator_length - length0) - KD * d.actuator_velocity
        d.ctrl[:] = tau + pd
        mujoco.mj_step(m, d)
        pd_max = np.maximum(pd_max, np.abs(pd))
        residual = max(residual, float(np.linalg.norm(d.site_xpos[end] - d.site_xpos[wrist])))
        motion = max(motion, float(np.linalg.norm(d.site_xpos[bar] - centre0)))
    warnings = int(sum(w.number for w in d.warning))
    return HoldResult(residual, motion, pd_max / system.torque_limits, warnings)


@pytest.mark.parametrize("payload", [5.0, 50.0])
@pytest.mark.parametrize("pose", PAIR_POSES, ids=lambda p: f"x{p[0]}_z{p[1]}_a{p[2]}")
def test_static_torques_hold_the_pair(
    systems: dict[str, System], payload: float, pose: tuple[float, float, float]
) -> None:
    """Feedforward = our static holding torques, plus a light joint PD (Kp 200 N m/rad,
    Kd 20 N m s/rad) through d.ctrl, for 2 s in MuJoCo (timestep 1 ms, connect equality
    solref 0.002 s / solimp 0.9999). Must hold: loop residual < 1e-5 m, no d.warning, bar centre
    moves < 1e-3 m, PD torque < 0.5% of each motor's limit, feedforward inside the limits
    (ctrlrange would clip it otherwise)."""
    system = systems["pair"].with_payload(payload)
    q0 = pair_configuration(pose)
    tau = holding_torques(system, q0)
    assert np.all(np.abs(tau) < system.torque_limits)
    result = hold(system, q0, tau)
    print(f"payload {payload} pose {pose}: loop {result.loop_residual:.1e} m, bar "
          f"{result.bar_motion:.1e} m, PD/limit {result.pd_fraction.max():.1e}")
    assert result.warnings == 0
    assert result.loop_residual < 1e-5
    assert result.bar_motion < 1e-3
    assert np.all(result.pd_fraction < 0.005), result.pd_fraction


def test_wrong_torques_do_not_hold(systems: dict[str, System]) -> None:
    """Control: the same PD with the feedforward torques 10% too small lets the bar sag by more
    than 1 mm or needs more than 0.5% of some limit from the PD, so the test above can fail."""
    system = systems["pair"]
    q0 = pair_configuration(PAIR_POSES[0])
    result = hold(system, q0, 0.9 * holding_torques(system, q0))
    assert result.bar_motion > 1e-3 or np.any(result.pd_fraction > 0.005)

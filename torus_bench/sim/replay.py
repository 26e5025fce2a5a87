"""Replay a planned motion in MuJoCo: open loop, or feedforward plus a PD term, at the motor limits.

The planned torques are held over each simulator step at their mean over that step (the
plan's impulse; the reference is right-continuous at segment joins, see `reference.py`).
MuJoCo's semi-implicit Euler keeps velocities at the step times and positions half a step
ahead, so positions are compared with the plan at t + dt/2 (this removes an O(dt v) offset,
5 mrad at 1 ms on the paper's motions). With `pd`, each motor adds

    kp (L_ref - L) + kd (Ldot_ref - Ldot)

on its own actuator length/velocity (`d.actuator_length`, `d.actuator_velocity`; the pair's right
wrist motor acts through a fixed tendon, so its length is the tendon's), L_ref = B^T q_ref.
The sum is clipped at the motor limits (the actuators' `ctrlrange`), as a real motor would be,
and how far the demand went beyond the limits is kept. The step is split (`mj_step1`, set
`d.ctrl`, `mj_step2`) so that the PD term sees the state of the step it acts on; after
`mj_step2` the constraint forces and `qacc` describe that same state.

Motor limits are the actuators' ctrlrange: the pair's joints carry no actuatorfrcrange, since
MuJoCo would clamp the SUM of the motors on a joint (see robots/mjcf/README.md).

Motor model `linear` (a DC motor with back-EMF): for the run each actuator becomes a `general`
one with gainprm = T, biastype affine, biasprm = (0, 0, -T/w) and ctrl in [-1, 1], so MuJoCo
applies T ctrl - (T/w) v. The controller asks for the torque it wants (feedforward + PD) by
ctrl = (demand + T v / w) / T, clipped to [-1, 1]: whether the torque was there is decided by
the simulator's actuator, not by our bound. (The physical motor is asymmetric: braking against
the motion it can give more than T (1 - |v|/w); the planner's symmetric envelope is the
conservative side of it.) `ctrl` then logs the torque MuJoCo applied (`actuator_force`), and
the excess is |demand - applied|.

Grip wrenches from the simulation: the right hand of the pair from the `connect` equality's
force rows (MuJoCo's force on site1, the bar's right end: the hand's force on the bar) and the
right wrist motor's torque; the other hand (and a single arm's hand) from the bar's
Newton-Euler equations with MuJoCo's accelerations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from torus_bench.errors import SimulationError, UnknownChoiceError
from torus_bench.model.dynamics import bar_grip_wrenches, bar_motion
from torus_bench.model.kinematics import wrap_angle
from torus_bench.model.system import LOOP_SITES, System
from torus_bench.planning.trajectory import ACTIVE_TOL, Trajectory
from torus_bench.sim.mujoco_warnings import capturing, counters, warning_count
from torus_bench.sim.reference import Reference, ReferenceSignal

Mode = Literal["open_loop", "pd"]
MODES: tuple[str, ...] = ("open_loop", "pd")
DEFAULT_KP = 400.0  # [N m/rad] per motor, on its actuator length
DEFAULT_KD = 40.0  # [N m s/rad] per motor, on its actuator velocity
# The simulation has blown up when a joint moves this much faster than the plan ever does
# (plus an absolute margin), or when the state is not finite.
BLOWUP_SPEED_FACTOR = 5.0
BLOWUP_SPEED_MARGIN = 5.0  # [rad/s]
BAR_CENTRE_SITE = "bar_center"


def check_simulable(system: System) -> None:
    """MuJoCo needs every moving dof to carry mass: payload 0 leaves the wrist dof massless."""
    if system.payload <= 0.0:
        raise SimulationError(
            f"{system.name}: payload 0 kg cannot be simulated in MuJoCo: the wrist joint then "
            "moves only the massless bar, the inertia matrix is singular and mj_step warns "
            "'Inertia matrix is too close to singular'. Plan and check torques at payload 0 "
            "with inverse dynamics, or simulate with a payload > 0 kg (e.g. 0.01 kg)."
        )


@dataclass(frozen=True)
class Gains:
    """PD gains per motor: kp [N m/rad], kd [N m s/rad] (on actuator length/velocity)."""

    kp: np.ndarray
    kd: np.ndarray

    @staticmethod
    def uniform(n: int, kp: float = DEFAULT_KP, kd: float = DEFAULT_KD) -> Gains:
        return Gains.of(n, kp, kd)

    @staticmethod
    def of(n: int, kp: float | list[float] | np.ndarray, kd: float | list[float] | np.ndarray) -> Gains:
        kp_arr = np.broadcast_to(np.asarray(kp, dtype=float), (n,)).copy()
        kd_arr = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        if not (np.all(np.isfinite(kp_arr)) and np.all(np.isfinite(kd_arr))) or np.any(kp_arr < 0) \
                or np.any(kd_arr < 0):
            raise SimulationError(f"PD gains must be finite and >= 0, got kp={kp!r}, kd={kd!r}")
        return Gains(kp_arr, kd_arr)


@dataclass(frozen=True)
class Replay:
    """One MuJoCo run of a trajectory. States at times t (K,) = 0, dt, ..., n dt; per-step
    arrays (K - 1 rows) describe step k, i.e. the state at t[k] and the control held to t[k+1].

    qpos, qvel (K, nv); pose, pose_ref (K, 3) bar centre x, z [m] and angle alpha [rad];
    loop (K,) loop-closure residual [m] (0 for a single arm); ctrl (K-1, p) applied torque,
    demand (K-1, p) feedforward + PD before clipping, tracking (K-1, p) the PD part [N m];
    grip, grip_ref (K-1, 3 h) hands' wrenches on the bar from MuJoCo and from the plan;
    active (K-1,) motors (and grip rows) within ACTIVE_TOL of their bound.
    warnings: MuJoCo's warning counters of the run's data by type; warning_messages: the text
    of every warning MuJoCo reported during the replay (sim/mujoco_warnings.py).
    """

    mode: str
    system: str
    payload: float
    timestep: float
    limits: np.ndarray
    force_limit: float | None
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ref: Reference
    pose: np.ndarray
    pose_ref: np.ndarray
    loop: np.ndarray
    ctrl: np.ndarray
    demand: np.ndarray
    tracking: np.ndarray
    grip: np.ndarray
    grip_ref: np.ndarray
    active: np.ndarray
    min_active_theory: int
    warnings: dict[str, int]
    blowup: str | None
    energy_error: float
    wall_time: float
    gains: Gains | None = None
    info: dict[str, object] = field(default_factory=dict)
    motor_model: str = "peak"
    no_load_speed: np.ndarray | None = None
    qacc: np.ndarray | None = None  # (K-1, nv) MuJoCo's accelerations per step
    warning_messages: tuple[str, ...] = ()

    # --- tracking ---------------------------------------------------------------------
    @property
    def completed(self) -> bool:
        return self.blowup is None

    def joint_error(self) -> np.ndarray:
        return self.qpos - self.ref.q

    @property
    def joint_error_max(self) -> float:
        """Largest |q - q_ref| over joints and time [rad] (inf after a blow-up)."""
        return _finite_max(np.abs(self.joint_error()))

    @property
    def joint_error_rms(self) -> float:
        return _finite_rms(self.joint_error())

    @property
    def position_error_max(self) -> float:
        """Largest distance of the bar centre from the planned one [m]."""
        return _finite_max(np.linalg.norm(self.pose[:, :2] - self.pose_ref[:, :2], axis=1))

    @property
    def position_error_rms(self) -> float:
        return _finite_rms(np.linalg.norm(self.pose[:, :2] - self.pose_ref[:, :2], axis=1))

    # The angle errors are wrapped differences: only |error| and error^2 enter, and the wrap
    # conventions (-pi, pi] and [-pi, pi) differ only at an error of exactly +-pi, where both
    # give |error| = pi. So these metrics do not depend on the boundary convention.
    @property
    def angle_error_max(self) -> float:
        """Largest |alpha - alpha_ref| of the bar [rad]."""
        return _finite_max(np.abs(wrap_angle(self.pose[:, 2] - self.pose_ref[:, 2])))

    @property
    def angle_error_rms(self) -> float:
        return _finite_rms(wrap_angle(self.pose[:, 2] - self.pose_ref[:, 2]))

    @property
    def final_joint_error(self) -> float:
        return _finite_max(np.abs(self.joint_error()[-1]))

    # --- torques ----------------------------------------------------------------------
    def excess(self) -> np.ndarray:
        """Demanded torque the motors could not give, per step and motor [N m] (>= 0): beyond
        the limits (peak), beyond what the back-EMF left (linear)."""
        return np.abs(self.demand - self.ctrl)

    @property
    def torque_excess_max(self) -> float:
        """Largest demanded torque beyond a motor's limit [N m]."""
        return _finite_max(self.excess(), empty=0.0)

    @property
    def torque_excess_ratio(self) -> float:
        """Largest demand beyond a limit as a fraction of that limit."""
        return _finite_max(self.excess() / self.limits, empty=0.0)

    @property
    def clipped_time(self) -> float:
        """Time during which some motor's demand was clipped at its limit [s]."""
        return float(np.sum(np.any(self.excess() > 0.0, axis=1)) * self.timestep)

    @property
    def pd_ratio_max(self) -> float:
        """Largest |PD term| as a fraction of the motor's limit."""
        return _finite_max(np.abs(self.tracking) / self.limits, empty=0.0)

    # --- grip forces ------------------------------------------------------------------
    def grip_error(self) -> np.ndarray:
        return self.grip - self.grip_ref

    @property
    def grip_force_error_max(self) -> float:
        """Largest |f_sim - f_plan| of any hand's force component [N]."""
        e = self.grip_error().reshape(len(self.grip), -1, 3)[:, :, :2]
        return _finite_max(np.abs(e), empty=0.0)

    @property
    def grip_force_error_rms(self) -> float:
        e = self.grip_error().reshape(len(self.grip), -1, 3)[:, :, :2]
        return _finite_rms(e)

    @property
    def grip_moment_error_max(self) -> float:
        e = self.grip_error().reshape(len(self.grip), -1, 3)[:, :, 2]
        return _finite_max(np.abs(e), empty=0.0)

    @property
    def grip_force_scale(self) -> float:
        """Largest planned |force component| [N]: the scale of relative grip errors."""
        return float(np.max(np.abs(self.grip_ref.reshape(len(self.grip_ref), -1, 3)[:, :, :2])))

    @property
    def grip_force_max(self) -> float:
        """Largest simulated |force component| of any hand [N]."""
        return _finite_max(np.abs(self.grip.reshape(len(self.grip), -1, 3)[:, :, :2]), empty=0.0)

    # --- closure, saturation ----------------------------------------------------------
    @property
    def loop_residual_max(self) -> float:
        return _finite_max(self.loop, empty=0.0)

    @property
    def warning_count(self) -> int:
        """MuJoCo's warnings in the run (0: none counted and none reported)."""
        return warning_count(self.warnings, self.warning_messages)

    @property
    def saturated_fraction(self) -> float:
        """Share of the steps with at least 1 + p - d active bounds."""
        return float(np.mean(self.active >= self.min_active_theory)) if self.active.size else 0.0

    def metrics(self) -> dict[str, object]:
        """The scalar results, JSON-ready (inf as None)."""
        out: dict[str, object] = {
            "mode": self.mode, "steps": int(len(self.t) - 1), "timestep_s": self.timestep,
            "completed": self.completed, "blowup": self.blowup,
            "joint_error_max_rad": self.joint_error_max, "joint_error_rms_rad": self.joint_error_rms,
            "final_joint_error_rad": self.final_joint_error,
            "position_error_max_m": self.position_error_max,
            "position_error_rms_m": self.position_error_rms,
            "angle_error_max_rad": self.angle_error_max, "angle_error_rms_rad": self.angle_error_rms,
            "torque_excess_max_nm": self.torque_excess_max,
            "torque_excess_ratio": self.torque_excess_ratio, "clipped_time_s": self.clipped_time,
            "pd_ratio_max": self.pd_ratio_max,
            "grip_force_error_max_n": self.grip_force_error_max,
            "grip_force_error_rms_n": self.grip_force_error_rms,
            "grip_moment_error_max_nm": self.grip_moment_error_max,
            "grip_force_scale_n": self.grip_force_scale, "grip_force_max_n": self.grip_force_max,
            "loop_residual_max_m": self.loop_residual_max, "warnings": dict(self.warnings),
            "warning_count": self.warning_count, "warning_messages": list(self.warning_messages),
            "energy_error": self.energy_error, "saturated_fraction": self.saturated_fraction,
            "wall_time_s": self.wall_time,
        }
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def _finite_max(a: np.ndarray, empty: float = 0.0) -> float:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return empty
    if not np.all(np.isfinite(a)):
        return math.inf
    return float(np.max(a))


def _finite_rms(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return 0.0
    if not np.all(np.isfinite(a)):
        return math.inf
    return float(np.sqrt(np.mean(a**2)))


def bar_pose(system: System, d: object) -> np.ndarray:
    """(x, z, alpha) of the bar centre from MuJoCo's site frame (kinematics must be current)."""
    m = system.mj_model
    sid = m.site(BAR_CENTRE_SITE).id
    pos = d.site_xpos[sid]  # type: ignore[attr-defined]
    axis = d.site_xmat[sid].reshape(3, 3)[:, 0]  # type: ignore[attr-defined]
    alpha = math.atan2(axis[2], axis[0])
    if system.name == "right":
        alpha -= math.pi  # the right arm's bar body points from its right end to the left
    # alpha in (-pi, pi], as the paths' hand angles; it only enters the metrics through
    # wrapped differences (see Replay.angle_error_max), so the convention is immaterial there
    return np.array([pos[0], pos[2], wrap_angle(np.array(alpha)).item()])


def kinematics(system: System, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bar poses (K, 3) and loop-closure residuals (K,) [m] (0 for a single arm) at joint
    samples q (K, nv), by MuJoCo kinematics on a scratch MjData."""
    import mujoco

    m = system.mj_model
    d = mujoco.MjData(m)
    pose = np.empty((len(q), 3))
    loop = np.zeros(len(q))
    ends = tuple(m.site(name).id for name in LOOP_SITES) if system.name == "pair" else ()
    for k, qk in enumerate(q):
        d.qpos[:] = qk
        mujoco.mj_kinematics(m, d)
        pose[k] = bar_pose(system, d)
        if ends:
            loop[k] = float(np.linalg.norm(d.site_xpos[ends[0]] - d.site_xpos[ends[1]]))
    return pose, loop


def _connect_rows(system: System, d: object) -> np.ndarray:
    """efc indices of the loop closure's force rows (x, y, z world) at the current step."""
    import mujoco

    efc_type = np.asarray(d.efc_type)  # type: ignore[attr-defined]
    efc_id = np.asarray(d.efc_id)  # type: ignore[attr-defined]
    eq = system.mj_model.equality("right_grip").id
    rows = np.flatnonzero((efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (efc_id == eq))
    if rows.size != 3:
        raise SimulationError(f"expected 3 force rows of the connect equality, found {rows.size}")
    return rows


def simulated_grips(system: System, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                    loop_force: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
    """Hands' wrenches on the bar (n, 3 h) from a MuJoCo run: the right hand of the pair from
    the loop force (n, 2) and the right wrist motor; the rest from the bar's Newton-Euler
    equations with MuJoCo's accelerations (bar kinematics evaluated by Pinocchio)."""
    n = len(qacc)
    alpha = np.empty(n)
    a_com = np.empty((n, 2))
    alpha_dd = np.empty(n)
    for k in range(n):
        _, alpha[k], a_com[k], alpha_dd[k] = bar_motion(system, qpos[k], qvel[k], qacc[k])
    m = system.payload
    inertia = m * system.bar.length**2 / 12.0
    right = None
    if system.name == "pair":
        k_psi = system.actuator_index("right_psi")
        right = np.column_stack([loop_force, ctrl[:, k_psi]])
    out = bar_grip_wrenches(m, inertia, system.gravity, system.bar.length, alpha, a_com, alpha_dd,
                            system.arms, right)
    return np.concatenate([out[h] for h in system.arms], axis=1)


def _check_timestep(system: System, dt: float) -> None:
    m = system.mj_model
    if not (math.isfinite(dt) and dt > 0):
        raise SimulationError(f"timestep must be > 0 s, got {dt!r}")
    if m.neq:
        timeconst = float(np.min(m.eq_solref[:, 0]))
        if dt > 0.5 * timeconst:
            raise SimulationError(
                f"timestep {dt:g} s is more than half the loop closure's solref time constant "
                f"{timeconst:g} s: MuJoCo would soften the closure; use <= {0.5 * timeconst:g} s")


@capturing
def replay(system: System, traj: Trajectory, *, mode: Mode = "pd", gains: Gains | None = None,
           timestep: float | None = None, motor_model: str | None = None,
           no_load_speed: np.ndarray | list[float] | float | None = None) -> Replay:
    """Simulate `traj` in MuJoCo from its start state, `mode` "open_loop" (planned torques
    only) or "pd" (planned torques + PD, clipped at the motor limits). The system must be the
    one the trajectory was planned for (same name and payload); its planning torque limits do
    not matter here: the motors clip at the model's ctrlrange. `timestep` [s] overrides the
    model's for this run (at most half the loop closure's solref time constant).
    `motor_model` (default: the one the trajectory was planned with) and `no_load_speed`
    [rad/s] per motor (default: the trajectory's) choose the motors MuJoCo simulates.
    MuJoCo's warnings during the run are in the result (`warnings`, `warning_messages`), not
    in MUJOCO_LOG.TXT."""
    limits = _checked_limits(system, traj, mode)
    model, w = _motor(system, traj, motor_model, no_load_speed)
    if gains is None:
        gains = Gains.uniform(system.n_actuators)
    dt = float(system.mj_model.opt.timestep) if timestep is None else float(timestep)
    _check_timestep(system, dt)
    schedule = _schedule(system, traj, dt)
    tracking_gains = gains if mode == "pd" else None
    run = _step_loop(system, traj, schedule, limits, tracking_gains, w if model == "linear" else None)
    return replace(_outcome(system, traj, mode, schedule, run, limits, tracking_gains),
                   motor_model=model, no_load_speed=w, qacc=run.qacc)


def _motor(system: System, traj: Trajectory, model: str | None,
           no_load_speed: np.ndarray | list[float] | float | None) -> tuple[str, np.ndarray | None]:
    planned = traj.limits
    model = model or planned.motor_model
    if model not in ("peak", "linear"):
        raise UnknownChoiceError("motor model", model, ("peak", "linear"))
    if model == "peak":
        return model, None
    w = planned.no_load_speed if no_load_speed is None else np.broadcast_to(
        np.asarray(no_load_speed, dtype=float), (system.n_actuators,)).copy()
    if w.shape != (system.n_actuators,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise SimulationError(f"linear motors need a finite no-load speed > 0 per motor, got {w!r}")
    return model, w


def _checked_limits(system: System, traj: Trajectory, mode: str) -> np.ndarray:
    """The replay's input checks; returns the motor limits (the actuators' symmetric ctrlrange)."""
    if mode not in MODES:
        raise UnknownChoiceError("replay mode", mode, MODES)
    if traj.system != system.name:
        raise SimulationError(f"trajectory planned for {traj.system!r}, system is {system.name!r}")
    if not math.isclose(traj.payload, system.payload, rel_tol=1e-12, abs_tol=1e-12):
        raise SimulationError(f"trajectory planned at payload {traj.payload:g} kg, system carries "
                              f"{system.payload:g} kg")
    check_simulable(system)
    ctrlrange = np.asarray(system.mj_model.actuator_ctrlrange, dtype=float)
    if not np.allclose(ctrlrange[:, 0], -ctrlrange[:, 1]):
        raise SimulationError("motor ctrlrange must be symmetric")
    return ctrlrange[:, 1].copy()


@dataclass(frozen=True)
class _Schedule:
    """The run's time grid and what each step is driven by and compared with.

    Semi-implicit Euler (MuJoCo's Euler/implicitfast) keeps velocities at the step times and
    positions half a step ahead: v_k+1 = v_k + dt a_k, q_k+1 = q_k + dt v_k+1, so q_k is
    q(t_k + dt/2) to second order when the force is the planned mean over the step. The
    reference follows that staggering; held torques are the plan's means over each step."""

    dt: float
    times: np.ndarray  # (K,) 0, dt, ..., n_steps dt
    ref: Reference  # at times, positions at times + dt/2
    tau_ff: np.ndarray  # planned torques, means over the steps from `times`
    grip_ref: np.ndarray  # (n_steps, 3 h) planned grip wrenches, means over the steps
    length_ref: np.ndarray  # (K, p) actuator lengths B^T q_ref
    speed_ref: np.ndarray  # (K, p) actuator velocities B^T qd_ref
    speed_cap: float  # [rad/s] a joint faster than this means a blow-up

    @property
    def n_steps(self) -> int:
        return len(self.times) - 1


def _schedule(system: System, traj: Trajectory, dt: float) -> _Schedule:
    n_steps = max(1, int(round(traj.duration / dt)))
    times = np.arange(n_steps + 1) * dt
    signal = ReferenceSignal(traj)
    ref = replace(signal.at(times), q=signal.values("q", times + 0.5 * dt))
    B = system.B
    return _Schedule(
        dt=dt, times=times, ref=ref, tau_ff=signal.step_means("tau", times, dt),
        grip_ref=signal.step_means("grip", times[:n_steps], dt),
        length_ref=ref.q @ B,  # hinge and fixed-tendon lengths are linear in q
        speed_ref=ref.qd @ B,
        speed_cap=BLOWUP_SPEED_FACTOR * float(np.max(np.abs(traj.qd))) + BLOWUP_SPEED_MARGIN,
    )


@dataclass(frozen=True)
class _Run:
    """What the step loop logged: states (K rows), per-step arrays (n_steps rows), NaN where
    the run did not get to after a blow-up (the tracking term stays 0 there and open loop)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    demand: np.ndarray
    tracking: np.ndarray
    qacc: np.ndarray
    loop_force: np.ndarray  # (n_steps, 2) the loop closure's x and z force rows (pair)
    energy: np.ndarray  # (K,) potential + kinetic
    last: int  # index of the last state the loop reached
    blowup: str | None
    warnings: dict[str, int]
    wall_time: float


def _step_loop(system: System, traj: Trajectory, schedule: _Schedule, limits: np.ndarray,
               tracking_gains: Gains | None, no_load_speed: np.ndarray | None = None) -> _Run:
    """Run MuJoCo from the plan's start state over the schedule, on a copy of the model with
    the run's timestep, energy flag and motors. Each step is split (mj_step1, set
    ctrl, mj_step2) so that the tracking term sees the state of the step it acts on."""
    import mujoco

    m, d = system.mujoco_copy()  # its own: the run sets the timestep, energy flag and motors
    dt, times, n_steps = schedule.dt, schedule.times, schedule.n_steps
    tau_ff, length_ref, speed_ref = schedule.tau_ff, schedule.length_ref, schedule.speed_ref
    speed_cap = schedule.speed_cap
    B = system.B
    p = system.n_actuators
    pair = system.name == "pair"
    nv = system.nv
    K = n_steps + 1
    qpos = np.full((K, nv), np.nan)
    qvel = np.full((K, nv), np.nan)
    ctrl_log = np.full((n_steps, p), np.nan)
    demand_log = np.full((n_steps, p), np.nan)
    tracking_log = np.zeros((n_steps, p))
    qacc_log = np.full((n_steps, nv), np.nan)
    force_log = np.full((n_steps, 2), np.nan)
    energy = np.full(K, np.nan)
    lo, hi = -limits, limits

    m.opt.timestep = dt
    m.opt.enableflags = int(m.opt.enableflags) | int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    linear = no_load_speed is not None
    if linear:  # DC motors with back-EMF: T ctrl - (T / w) v, ctrl in [-1, 1]
        m.actuator_gainprm[:, 0] = limits
        m.actuator_biastype[:] = int(mujoco.mjtBias.mjBIAS_AFFINE)
        m.actuator_biasprm[:, :3] = 0.0
        m.actuator_biasprm[:, 2] = -limits / no_load_speed
        m.actuator_ctrlrange[:] = (-1.0, 1.0)
        lo, hi = -np.ones(p), np.ones(p)
    blowup: str | None = None
    t0 = time.perf_counter()
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    mujoco.mj_resetData(m, d)
    d.qpos[:] = traj.q[0]
    d.qvel[:] = traj.qd[0]
    mujoco.mj_forward(m, d)
    if not np.allclose(d.actuator_length, d.qpos @ B, atol=1e-9):
        raise SimulationError("actuator lengths are not B^T q: a motor is not on a joint or "
                              "a fixed tendon")
    rows = _connect_rows(system, d)[[0, 2]] if pair else None
    k = 0
    for k in range(K):
        step1(m, d)  # positions and velocities of state k
        qpos[k], qvel[k] = d.qpos, d.qvel
        energy[k] = d.energy[0] + d.energy[1]
        fastest = float(np.max(np.abs(qvel[k])))
        if not (fastest <= speed_cap):  # also catches NaN
            blowup = (f"state not finite at t = {times[k]:.4f} s" if not np.isfinite(fastest)
                      else f"joint speed {fastest:.3g} rad/s > {speed_cap:.3g} at t = "
                           f"{times[k]:.4f} s")
            break
        if k == n_steps:
            break
        demand = tau_ff[k]
        if tracking_gains is not None:
            tracking = (tracking_gains.kp * (length_ref[k] - d.actuator_length)
                        + tracking_gains.kd * (speed_ref[k] - d.actuator_velocity))
            tracking_log[k] = tracking
            demand = demand + tracking
        demand_log[k] = demand
        if linear:
            d.ctrl[:] = np.clip((demand + limits / no_load_speed * d.actuator_velocity) / limits, lo, hi)
        else:
            d.ctrl[:] = ctrl_log[k] = np.clip(demand, lo, hi)
        step2(m, d)  # forces and accelerations of state k, then integrate
        if linear:
            ctrl_log[k] = d.actuator_force  # what the motor gave
        qacc_log[k] = d.qacc
        if pair:
            if d.nefc != 3:
                raise SimulationError(f"expected only the loop closure's 3 constraint rows, "
                                      f"found {d.nefc} at t = {times[k]:.4f} s")
            force_log[k] = d.efc_force[rows]
    warnings = counters(d)
    return _Run(qpos=qpos, qvel=qvel, ctrl=ctrl_log, demand=demand_log, tracking=tracking_log,
                qacc=qacc_log, loop_force=force_log, energy=energy, last=k, blowup=blowup,
                warnings=warnings, wall_time=time.perf_counter() - t0)


def _outcome(system: System, traj: Trajectory, mode: str, schedule: _Schedule, run: _Run,
             limits: np.ndarray, tracking_gains: Gains | None) -> Replay:
    """Post-processing: bar poses and loop residuals, simulated grips, active-bound counts and
    the energy balance of the run."""
    n_steps = schedule.n_steps
    done = n_steps if run.blowup is None else max(0, min(run.last, n_steps))
    reached = done + 1 if run.blowup is None else done
    K = n_steps + 1
    pose = np.full((K, 3), np.nan)
    loop = np.full(K, np.nan)
    pose[:reached], loop[:reached] = kinematics(system, run.qpos[:reached])
    grip = np.full((n_steps, 3 * len(system.arms)), np.nan)
    if done:
        grip[:done] = simulated_grips(system, run.qpos[:done], run.qvel[:done], run.qacc[:done],
                                      run.loop_force[:done], run.ctrl[:done])
    return Replay(
        mode=mode, system=system.name, payload=system.payload, timestep=schedule.dt,
        limits=limits, force_limit=traj.bounds.force_limit, t=schedule.times, qpos=run.qpos,
        qvel=run.qvel, ref=schedule.ref, pose=pose, pose_ref=kinematics(system, schedule.ref.q)[0],
        loop=loop, ctrl=run.ctrl, demand=run.demand, tracking=run.tracking, grip=grip,
        grip_ref=schedule.grip_ref, active=_active_bounds(system, traj, run.ctrl, grip, limits),
        min_active_theory=traj.min_active_theory, warnings=run.warnings, blowup=run.blowup,
        energy_error=_energy_error(system, run, schedule.dt), wall_time=run.wall_time,
        gains=tracking_gains,
    )


def _active_bounds(system: System, traj: Trajectory, ctrl: np.ndarray, grip: np.ndarray,
                   limits: np.ndarray) -> np.ndarray:
    """Per step, the motors within ACTIVE_TOL of their limit, plus (pair with a force limit)
    the hands' force components within ACTIVE_TOL of the bound."""
    n_steps = len(ctrl)
    active = (np.abs(ctrl) >= (1.0 - ACTIVE_TOL) * limits).sum(axis=1)
    if traj.bounds.force_limit is not None and system.name == "pair":
        forces = np.abs(grip.reshape(n_steps, -1, 3)[:, :, :2]).reshape(n_steps, -1)
        active = active + (forces >= (1.0 - ACTIVE_TOL) * traj.bounds.force_limit).sum(axis=1)
    return active


def _energy_error(system: System, run: _Run, dt: float) -> float:
    """Largest |energy change - motor work| over the run, relative to the larger of the two
    (inf after a blow-up); the work over each step with the step's mean actuator speed."""
    if run.blowup is not None:
        return math.inf
    energy = run.energy
    speeds = 0.5 * (run.qvel[:-1] + run.qvel[1:]) @ system.B
    work = np.concatenate([[0.0], np.cumsum(np.sum(run.ctrl * speeds, axis=1) * dt)])
    finite = np.isfinite(energy)
    scale = max(float(np.max(np.abs(work[finite]))) if finite.any() else 0.0,
                float(np.max(np.abs(energy[finite] - energy[0]))) if finite.any() else 0.0, 1e-9)
    balance = energy - energy[0] - work
    return float(np.max(np.abs(balance[finite])) / scale) if finite.any() else math.inf

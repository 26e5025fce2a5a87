"""Replay a planned motion of a URDF system (one Panda, a pair holding a box) in MuJoCo:
feedforward + joint PD, clipped at the motor limits, the chain closed by the system's welds.

The reference is a `PlannedMotion` (planning/spatial_reference.py): at any times every joint's
q, qd, qdd and the feedforward torques (n, nu), as the one-arm plan and the pair's plan give
them. The run works on its own copy of the system's MuJoCo model (`system.mujoco_copy()`: the
run sets the timestep and re-asserts the welds' softness) and is thread-safe.

As sim/replay.py for the planar systems: the feedforward torque held over a step is the plan's
mean over that step (MEAN_SUBSAMPLES midpoints), each motor adds kp (q_ref - q) + kd (qd_ref -
qd) on its own joint, the sum is clipped at the actuators' ctrlrange (the URDF's efforts) and
the demand beyond it is kept. With `InertiaGains` (sim/feedback.py) kp [1/s^2] and kd [1/s] are
in acceleration units, times each joint's apparent inertia 1 / (M^-1)_ii at the reference: the
same loop on every arm. Gains whose explicit discrete loop is near instability are refused
before the run (feedback.UnstableGainsError; the ratio is in the metrics, `loop_ratio`).
Semi-implicit Euler keeps positions half a step ahead of the velocities, so positions are
compared with the plan at t + dt/2. The step is split (mj_step1, set ctrl, mj_step2) so the PD
sees the state of the step it acts on.

Loop closure: the welds between `object` (the box in the first hand) and `object@<arm>` (where
each further arm's grasp puts it), with solref/solimp as the planar pair's closure
(model/spatial.py: WELD_SOLREF, WELD_SOLIMP; MuJoCo's defaults opened the planar loop by 0.14 m,
STACK_NOTES); the residual is the distance [m] and the rotation angle [rad] between the two
site frames. The held box's pose is compared with its planned pose (the `object` site at q_ref).
MuJoCo's warnings during the run are in the result (sim/mujoco_warnings.py), not in
MUJOCO_LOG.TXT.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.errors import SimulationError, UnstableGainsError
from torus_bench.model.spatial import OBJECT_FRAME, WELD_SOLIMP, WELD_SOLREF, SpatialSystem, grasp_frame
from torus_bench.planning.spatial_reference import JointReference, PlannedMotion
from torus_bench.sim import feedback
from torus_bench.sim.feedback import (
    InertiaGains,
    apparent_inertia,
    fixed_gains_ratio,
    inertia_matrix,
)
from torus_bench.sim.mujoco_warnings import capturing, counters, warning_count
from torus_bench.sim.replay import BLOWUP_SPEED_FACTOR, BLOWUP_SPEED_MARGIN, Gains

DEFAULT_TIMESTEP = 0.00025  # [s], as the planar validation (first-order error of the step)
MEAN_SUBSAMPLES = 8  # midpoints per step for the held (mean) feedforward torque


@dataclass(frozen=True)
class SpatialReplay:
    """One MuJoCo run of a planned motion. States at times t (K,) = 0, dt, ..., n dt; per-step
    arrays (K - 1 rows) describe step k (the state at t[k] and the control held to t[k+1]).

    qpos, qvel (K, nv) and their plan q_ref (at t + dt/2), qd_ref (at t); tau_ff, demand, ctrl,
    tracking (K-1, nu) [N m]: the held feedforward, feedforward + PD before clipping, the applied
    torque, the PD part; qacc (K-1, nv); object_error (K, 2): the held box's distance [m] and
    rotation angle [rad] from its planned pose; loop_ratio: the discrete PD loop's distance to
    instability (sim/feedback.py; 1 = unstable); loop (K, 2): the largest weld residual [m, rad]
    (zeros for one arm); weld_force (K-1, 6 per weld): MuJoCo's equality force rows;
    limit_steps: steps on which a joint-range constraint was active; warnings, warning_messages:
    MuJoCo's warning counters and text; blowup: why the run stopped early (None: completed).
    """

    system: str
    payload: float
    timestep: float
    limits: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    gains: Gains | InertiaGains
    loop_ratio: float
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    tau_ff: np.ndarray
    demand: np.ndarray
    ctrl: np.ndarray
    tracking: np.ndarray
    qacc: np.ndarray
    object_error: np.ndarray
    loop: np.ndarray
    weld_force: np.ndarray
    limit_steps: int
    warnings: dict[str, int]
    blowup: str | None
    wall_time: float
    warning_messages: tuple[str, ...] = ()

    @property
    def completed(self) -> bool:
        return self.blowup is None

    @property
    def joint_error_max(self) -> float:
        """Largest |q - q_ref| over joints and time [rad] (inf after a blow-up)."""
        return _finite_max(np.abs(self.qpos - self.q_ref))

    @property
    def object_position_error_max(self) -> float:
        """Largest distance of the held box from its planned position [m]."""
        return _finite_max(self.object_error[:, 0])

    @property
    def object_angle_error_max(self) -> float:
        """Largest rotation of the held box from its planned orientation [rad]."""
        return _finite_max(self.object_error[:, 1])

    def excess(self) -> np.ndarray:
        """Demanded torque the motors could not give, per step and motor [N m] (>= 0)."""
        return np.abs(self.demand - self.ctrl)

    @property
    def torque_excess_max(self) -> float:
        return _finite_max(self.excess())

    @property
    def torque_excess_ratio(self) -> float:
        """Largest demand beyond a limit as a fraction of that limit."""
        return _finite_max(self.excess() / self.limits)

    @property
    def clipped_time(self) -> float:
        """Time during which some motor's demand was clipped at its limit [s]."""
        return float(np.sum(np.any(self.excess() > 0.0, axis=1)) * self.timestep)

    @property
    def pd_ratio_max(self) -> float:
        """Largest |PD term| as a fraction of the motor's limit."""
        return _finite_max(np.abs(self.tracking) / self.limits)

    @property
    def loop_position_max(self) -> float:
        """Largest weld residual, distance [m] (0 for one arm)."""
        return _finite_max(self.loop[:, 0])

    @property
    def loop_angle_max(self) -> float:
        """Largest weld residual, rotation angle [rad] (0 for one arm)."""
        return _finite_max(self.loop[:, 1])

    @property
    def weld_force_max(self) -> float:
        """Largest |force row| [N] of the welds (0 for one arm): the internal force they carry
        (MuJoCo's rows on `object`, world axes: a feedforward J_c^T f gives rows -f)."""
        if self.weld_force.shape[1] == 0:
            return 0.0
        forces = self.weld_force.reshape(len(self.weld_force), -1, 6)[:, :, :3]
        return _finite_max(np.abs(forces))

    @property
    def joint_speed_ratio(self) -> float:
        """Largest |qd| / velocity limit of MuJoCo's motion (limited joints only)."""
        return _limit_ratio(self.qvel[:-1], self.velocity_limits)

    @property
    def joint_acceleration_ratio(self) -> float:
        """Largest |qdd| / acceleration limit of MuJoCo's motion (limited joints only), qdd the
        mean over ACCELERATION_WINDOW_S (the velocity change over that window / its length).

        Why a window: a soft weld's regularisation (MuJoCo caps solimp at 0.9999) offsets the
        instantaneous qacc by R f of its force, and the weld's stretch cancels that within its
        solref time constant. Measured on the pair's rotate path at 33.2 kg (planned
        accelerations <= 1.00007 of the limit): instantaneous 1.0296 at t = 0, decaying to 1.0009
        by 1.75 ms; the raw maximum stays in the metrics (joint_acceleration_ratio_instant)."""
        return _limit_ratio(_window_mean(self.qacc, self.timestep), self.acceleration_limits)

    @property
    def joint_acceleration_ratio_instant(self) -> float:
        """Largest |qacc| / acceleration limit at single MuJoCo steps (reported, not judged)."""
        return _limit_ratio(self.qacc, self.acceleration_limits)

    @property
    def warning_count(self) -> int:
        return warning_count(self.warnings, self.warning_messages)

    def metrics(self) -> dict[str, object]:
        """The scalar results, JSON-ready (inf as None)."""
        out: dict[str, object] = {
            "steps": int(len(self.t) - 1), "timestep_s": self.timestep,
            "completed": self.completed, "blowup": self.blowup,
            "joint_error_max_rad": self.joint_error_max,
            "final_joint_error_rad": _finite_max(np.abs(self.qpos[-1] - self.q_ref[-1])),
            "object_position_error_max_m": self.object_position_error_max,
            "object_angle_error_max_rad": self.object_angle_error_max,
            "torque_excess_max_nm": self.torque_excess_max,
            "torque_excess_ratio": self.torque_excess_ratio, "clipped_time_s": self.clipped_time,
            "pd_ratio_max": self.pd_ratio_max, "loop_ratio": self.loop_ratio,
            "gains": _describe(self.gains),
            "loop_position_max_m": self.loop_position_max,
            "loop_angle_max_rad": self.loop_angle_max, "weld_force_max_n": self.weld_force_max,
            "joint_speed_ratio": self.joint_speed_ratio,
            "joint_acceleration_ratio": self.joint_acceleration_ratio,
            "joint_acceleration_ratio_instant": self.joint_acceleration_ratio_instant,
            "joint_range_steps": self.limit_steps,
            "warnings": dict(self.warnings), "warning_count": self.warning_count,
            "warning_messages": list(self.warning_messages), "wall_time_s": self.wall_time,
        }
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in out.items()}


# 5 solref time constants of the welds: the soft weld's start-up offset has decayed to e^-5
ACCELERATION_WINDOW_S = 5 * WELD_SOLREF[0]


def _window_mean(values: np.ndarray, timestep: float) -> np.ndarray:
    """Sliding means of per-step rows over ACCELERATION_WINDOW_S (all rows when shorter)."""
    w = max(1, min(len(values), int(round(ACCELERATION_WINDOW_S / timestep))))
    c = np.cumsum(np.vstack([np.zeros((1, values.shape[1])), values]), axis=0)
    return (c[w:] - c[:-w]) / w


def _describe(gains: Gains | InertiaGains) -> str:
    if isinstance(gains, InertiaGains):
        return gains.describe()
    return f"kp {np.array2string(gains.kp, precision=4)} N m/rad, kd " \
           f"{np.array2string(gains.kd, precision=4)} N m s/rad"


def loop_ratio(m: Any, q_ref: np.ndarray, times: np.ndarray, gains: Gains | InertiaGains,
               dt: float) -> tuple[float, float]:
    """(ratio, t): the discrete PD loop's largest loop_ratio (sim/feedback.py) at LOOP_SAMPLES
    reference states and the time [s] of the worst."""
    import mujoco

    scratch = mujoco.MjData(m)
    picks = np.unique(np.linspace(0, len(q_ref) - 1, feedback.LOOP_SAMPLES).round().astype(int))
    ratios = []
    for k in picks:
        M = inertia_matrix(m, scratch, q_ref[k])
        if isinstance(gains, InertiaGains):
            scale = apparent_inertia(M)
            ratios.append(fixed_gains_ratio(M, gains.kp * scale, gains.kd * scale, dt))
        else:
            ratios.append(fixed_gains_ratio(M, gains.kp, gains.kd, dt))
    worst = int(np.argmax(ratios))
    return float(ratios[worst]), float(times[picks[worst]])


def _finite_max(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return 0.0
    if not np.all(np.isfinite(a)):
        return math.inf
    return float(np.max(a))


def _limit_ratio(values: np.ndarray, limits: np.ndarray) -> float:
    on = np.isfinite(limits)
    if not on.any():
        return 0.0
    return _finite_max(np.abs(values[:, on]) / limits[on])


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle [rad] of the rotation Ra^T Rb (atan2 of its sine and cosine: accurate near 0)."""
    R = Ra.T @ Rb
    sin = 0.5 * math.sqrt((R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2
                          + (R[1, 0] - R[0, 1]) ** 2)
    return math.atan2(sin, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0))


def replay_model(system: SpatialSystem, timestep: float) -> tuple[Any, Any]:
    """(model, data): the replay's own copy of the system's MuJoCo model at `timestep` [s], the
    welds' solref/solimp set to WELD_SOLREF/WELD_SOLIMP.

    Raises:
        SimulationError: a timestep <= 0 or above half the welds' solref time constant (MuJoCo
            would soften the closure).
    """
    dt = float(timestep)
    if not (math.isfinite(dt) and dt > 0.0):
        raise SimulationError(f"timestep must be > 0 s, got {timestep!r}")
    m, d = system.mujoco_copy()
    m.opt.timestep = dt
    if m.neq:
        m.eq_solref[:] = WELD_SOLREF
        m.eq_solimp[:] = WELD_SOLIMP
        if dt > 0.5 * WELD_SOLREF[0]:
            raise SimulationError(f"timestep {dt:g} s is more than half the welds' solref time "
                                  f"constant {WELD_SOLREF[0]:g} s: MuJoCo would soften the "
                                  f"closure; use <= {0.5 * WELD_SOLREF[0]:g} s")
    return m, d


def _held_torques(motion: PlannedMotion, times: np.ndarray, dt: float) -> np.ndarray:
    """The feedforward torque's mean over each step [t_k, t_k + dt] (midpoint rule)."""
    offsets = (np.arange(MEAN_SUBSAMPLES) + 0.5) / MEAN_SUBSAMPLES * dt
    samples = (times[:, None] + offsets[None, :]).reshape(-1)
    tau = motion.at(samples).tau
    return tau.reshape(len(times), MEAN_SUBSAMPLES, -1).mean(axis=1)


@capturing
def replay_spatial(system: SpatialSystem, motion: PlannedMotion, *, gains: Gains | None = None,
                   timestep: float = DEFAULT_TIMESTEP) -> SpatialReplay:
    """Simulate `motion` in MuJoCo from its start state: feedforward + joint PD, clipped at
    the motor limits (the actuators' ctrlrange), welds closing the chain.

    Args:
        system: the SpatialSystem the motion was planned for (same name and payload).
        motion: the plan (planning/spatial_reference.py: planned_motion, or the pair's).
        gains: InertiaGains [1/s^2, 1/s] (times each joint's apparent inertia at q_ref;
            default: the spatial profile's, feedback.DEFAULT_KP_PER_S2 / DEFAULT_KD_PER_S), or
            PD gains per motor [N m/rad, N m s/rad] (sim.replay.Gains).
        timestep: MuJoCo's step [s] for this run (at most half the welds' solref time constant).

    Returns:
        The SpatialReplay (tracking, torque excess, weld residuals, MuJoCo's warnings).

    Raises:
        SimulationError: another system or payload, a bad timestep or gains, a reference of
            the wrong shape; UnstableGainsError (one): gains whose discrete loop_ratio is
            above feedback.LOOP_RATIO_LIMIT along the reference.
    """
    if motion.system != system.name or not math.isclose(motion.payload, system.payload,
                                                        rel_tol=1e-12, abs_tol=1e-12):
        raise SimulationError(f"motion planned for {motion.system!r} at {motion.payload:g} kg, "
                              f"system is {system.name!r} at {system.payload:g} kg")
    m, d = replay_model(system, timestep)
    dt = float(m.opt.timestep)
    nv, nu = system.nv, system.n_actuators
    gains = gains or InertiaGains(feedback.DEFAULT_KP_PER_S2, feedback.DEFAULT_KD_PER_S)
    if isinstance(gains, Gains) and gains.kp.shape != (nu,):
        raise SimulationError(f"{nu} motors, gains for {gains.kp.size}")
    ctrlrange = np.asarray(m.actuator_ctrlrange, dtype=float)
    if not np.allclose(ctrlrange[:, 0], -ctrlrange[:, 1]):
        raise SimulationError("motor ctrlrange must be symmetric")
    limits = ctrlrange[:, 1].copy()
    n_steps = max(1, int(round(motion.duration / dt)))
    times = np.arange(n_steps + 1) * dt
    at_t: JointReference = motion.at(times)
    q_ref = motion.at(times + 0.5 * dt).q  # semi-implicit Euler: positions half a step ahead
    if at_t.q.shape != (len(times), nv) or at_t.tau.shape != (len(times), nu):
        raise SimulationError(f"reference of shape q {at_t.q.shape}, tau {at_t.tau.shape}; the "
                              f"system has {nv} joints and {nu} motors")
    ratio, worst_t = loop_ratio(m, at_t.q, times, gains, dt)
    if ratio > feedback.LOOP_RATIO_LIMIT:
        hint = ("lower kp_per_s2 / kd_per_s or the timestep" if isinstance(gains, InertiaGains)
                else "give the gains in acceleration units (kp_per_s2, kd_per_s: scaled by "
                     "each arm's inertia) or lower them")
        desc = _describe(gains)
        raise UnstableGainsError(ratio, feedback.LOOP_RATIO_LIMIT, dt, worst_t, desc, hint)
    tau_ff = _held_torques(motion, times[:-1], dt)
    speed_cap = BLOWUP_SPEED_FACTOR * float(np.max(np.abs(at_t.qd))) + BLOWUP_SPEED_MARGIN
    run = _step_loop(m, d, at_t, q_ref, tau_ff, limits, gains, speed_cap)
    lo_v = system.velocity_limits
    return SpatialReplay(
        system=system.name, payload=system.payload, timestep=dt, limits=limits,
        velocity_limits=lo_v, acceleration_limits=system.acceleration_limits, gains=gains,
        loop_ratio=ratio, t=times, q_ref=q_ref, qd_ref=at_t.qd, tau_ff=tau_ff, **run)


def _site_pairs(m: Any) -> tuple[int, list[tuple[int, int]]]:
    """The box's site and (object, object@<arm>) site pairs of every weld."""
    import mujoco

    box = m.site(OBJECT_FRAME).id
    pairs = []
    for k in range(m.neq):
        if m.eq_type[k] != mujoco.mjtEq.mjEQ_WELD or m.eq_objtype[k] != mujoco.mjtObj.mjOBJ_SITE:
            raise SimulationError(f"equality {k} is not a weld between sites")
        pairs.append((int(m.eq_obj1id[k]), int(m.eq_obj2id[k])))
    names = {m.site(b).name for _, b in pairs}
    if not all(n.startswith(grasp_frame("")) for n in names):
        raise SimulationError(f"welds between unexpected sites: {sorted(names)}")
    return box, pairs


def _step_loop(m: Any, d: Any, ref: JointReference, q_ref: np.ndarray, tau_ff: np.ndarray,
               limits: np.ndarray, gains: Gains | InertiaGains, speed_cap: float
               ) -> dict[str, Any]:
    import mujoco

    K = len(ref.t)
    n_steps = K - 1
    nv, nu = q_ref.shape[1], tau_ff.shape[1]
    qpos = np.full((K, nv), np.nan)
    qvel = np.full((K, nv), np.nan)
    ctrl = np.full((n_steps, nu), np.nan)
    demand_log = np.full((n_steps, nu), np.nan)
    tracking_log = np.zeros((n_steps, nu))
    qacc = np.full((n_steps, nv), np.nan)
    object_error = np.full((K, 2), np.nan)
    box, pairs = _site_pairs(m)
    loop = np.full((K, 2), np.nan) if pairs else np.zeros((K, 2))
    weld_force = np.full((n_steps, 6 * len(pairs)), np.nan)
    planned = mujoco.MjData(m)  # the planned box pose by MuJoCo's own kinematics
    inertia = mujoco.MjData(m)  # scratch of M(q_ref) for InertiaGains
    lo, hi = -limits, limits
    blowup: str | None = None
    limit_steps = 0
    t0 = time.perf_counter()
    mujoco.mj_resetData(m, d)
    d.qpos[:] = ref.q[0]
    d.qvel[:] = ref.qd[0]
    mujoco.mj_forward(m, d)
    if not np.allclose(d.actuator_length, d.qpos, atol=1e-12):
        raise SimulationError("every motor must act on its own joint (actuator length = q)")
    eq_rows = mujoco.mjtConstraint.mjCNSTR_EQUALITY
    for k in range(K):
        mujoco.mj_step1(m, d)  # positions, velocities and kinematics of state k
        qpos[k], qvel[k] = d.qpos, d.qvel
        fastest = float(np.max(np.abs(qvel[k])))
        if not fastest <= speed_cap:  # also NaN
            blowup = (f"state not finite at t = {ref.t[k]:.4f} s" if not math.isfinite(fastest)
                      else f"joint speed {fastest:.3g} rad/s > {speed_cap:.3g} at t = "
                           f"{ref.t[k]:.4f} s")
            break
        planned.qpos[:] = q_ref[k]
        mujoco.mj_kinematics(m, planned)
        object_error[k] = (float(np.linalg.norm(d.site_xpos[box] - planned.site_xpos[box])),
                           rotation_angle(planned.site_xmat[box].reshape(3, 3),
                                          d.site_xmat[box].reshape(3, 3)))
        if pairs:
            loop[k] = np.max([(float(np.linalg.norm(d.site_xpos[a] - d.site_xpos[b])),
                               rotation_angle(d.site_xmat[a].reshape(3, 3),
                                              d.site_xmat[b].reshape(3, 3)))
                              for a, b in pairs], axis=0)
        if k == n_steps:
            break
        tracking = gains.kp * (q_ref[k] - d.qpos) + gains.kd * (ref.qd[k] - d.qvel)
        if isinstance(gains, InertiaGains):  # at q_ref[k], where MuJoCo evaluates this step's M
            tracking *= apparent_inertia(inertia_matrix(m, inertia, q_ref[k]))
        tracking_log[k] = tracking
        demand_log[k] = tau_ff[k] + tracking
        d.ctrl[:] = ctrl[k] = np.clip(demand_log[k], lo, hi)
        mujoco.mj_step2(m, d)  # forces and accelerations of state k, then integrate
        qacc[k] = d.qacc
        rows = np.flatnonzero(np.asarray(d.efc_type) == eq_rows)
        if rows.size == weld_force.shape[1]:
            weld_force[k] = d.efc_force[rows]
        if d.nefc > rows.size:
            limit_steps += 1
    return dict(qpos=qpos, qvel=qvel, ctrl=ctrl, demand=demand_log, tracking=tracking_log,
                qacc=qacc, object_error=object_error, loop=loop, weld_force=weld_force,
                limit_steps=limit_steps, warnings=counters(d), blowup=blowup,
                wall_time=time.perf_counter() - t0)

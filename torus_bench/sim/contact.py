"""Replay a pair plan in MuJoCo with the bar held by contact and friction, not welded.

Model: robots/mjcf/pair_contact (the pair's links and motors; each wrist carries a light hand
with a flat pad whose face lies on the bar's end face; the bar is a free body of the x-z plane;
only pad-bar contacts exist, condim 3, elliptic cone, stiff: solref 0.2 ms at a 0.1 ms step,
impratio 100).
The code sets the bar's mass and inertia to the plan's payload and the pads' and bar's friction
to `friction` (default: the plan's mu, so MuJoCo's Coulomb cone is the physical one the plan
was made for; a plan with a grip reserve R kept |f . n| <= (1 - R) mu f_n and
|m| <= (1 - R) r f_n).

Control, as in sim/replay.py: each motor holds the plan's torque (its mean over the step),
which includes the planned squeeze (the internal force the LP chose through y), plus the
torques that move the model's hands (0.1 kg, 5e-3 kg m^2; the plan's hands are massless:
`_Model.hands_torques`, MuJoCo's inverse dynamics of the hands alone along the reference),
plus a PD on its joint: kp (q_ref - q) + kd (qd_ref - qd), clamped at the motor limits. The PD
is MuJoCo's own affine actuator bias (ctrl = tau_ff + kp q_ref + kd qd_ref, bias -kp q - kd qd),
so implicitfast integrates its damping implicitly. The right wrist is a hinge here
(psi_r = alpha + pi - theta_r - phi_r along the plan), so every motor acts on its own joint
and the plan's torques mean what they mean in the welded model.

What holds the bar (docs/results.md, "Contact replay"): the contact's stiffness and a grip
reserve in the plan. MuJoCo's soft contact lets a pressed pad creep along the face at a rate
proportional to the contacts' time constant (measured 1.53 / 0.71 / 0.30 mm over case 1 at
2 / 1 / 0.5 ms), hence 0.2 ms; light hands (5e-5 kg m^2) let the pads tip and chatter, hence
5e-3 kg m^2; impratio 100 stops the friction's creep under a steady load (a 53 s plan: 3.65 ->
0.01 mm). A time-optimal plan without a reserve holds the friction rows at their bound
(impending slip) wherever friction limits the motion, and every disturbance then slides the
bar (case 1 at its maximum only just holds, 0.98 mm; random paths: the bar drops); with a grip
reserve of 0.1 the bar holds (case 1 at its planned maximum 15.41 kg: 0.05 / 0.12 mm).

Other controls (`control`: "motion", "grasp"; sim/contact_control.py, measured in
docs/results.md, "Third/Fourth attempt", with the earlier, softer model). `hand_mass`,
`hand_inertia` and `impratio` override the MJCF's values for such measurements.

The run starts at the plan's first pose, bar between the pads with the preload overlap
(PRELOAD_OVERLAP_M); the contacts take up their load within a few steps. The bar's mass and
inertia are written into the model and `mj_setConst` recomputes MuJoCo's constant inertia of
the free bar (a "simple" body: without it the bar moved with the file's mass). Measured:

- slip: the bar's end point in each pad's frame, its component along the pad face (across the
  bar) relative to the start of the motion [m]; also along the normal and the relative angle;
- the bar's pose against the plan's;
- the contact force on the bar of each pad (mj_contactForce summed over the pad's contacts):
  f_n and f . n against the plan's, and the moment about the grip point.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from torus_bench.errors import SimulationError, UnknownChoiceError
from torus_bench.planning.trajectory import Trajectory
from torus_bench.resources import repo_root
from torus_bench.sim.contact_control import (
    CONTROLS,
    GRASP_GAIN,
    GRASP_INTEGRAL,
    GRASP_STIFFNESS,
    SQUEEZE_FLOOR_N,
    make_control,
)
from torus_bench.sim.mujoco_warnings import capturing, counters, warning_count
from torus_bench.sim.reference import ReferenceSignal
from torus_bench.sim.replay import BLOWUP_SPEED_FACTOR, BLOWUP_SPEED_MARGIN

MODEL_FOLDER = "pair_contact"
HANDS: tuple[str, ...] = ("left", "right")
ARM_JOINTS: tuple[str, ...] = ("left_theta", "left_phi", "left_psi", "right_theta", "right_phi",
                               "right_psi")
BAR_JOINTS: tuple[str, ...] = ("bar_x", "bar_z", "bar_alpha")
DEFAULT_TIMESTEP = 0.0001  # [s] the MJCF's: the contacts' time constant (0.2 ms) needs <= half
DEFAULT_KP = 2000.0  # [N m/rad] shoulders; the others scaled by their limit (as validate's "limit")
DEFAULT_KD = 120.0
SLIP_LIMIT_M = 1e-3
FORCE_WINDOW_S = 1e-3  # [s] running mean of the contact forces compared with the plan's
# The bar's contact box is this much longer than the bar at each end [m]: MuJoCo detects a
# contact only at negative distance (margin 0), so the pads start pressed in by this much
# (about the penetration of the planned squeeze with the stiff contacts: at 6 kg the first
# step's f_n is 199.9 N against the planned 200.0 N; 1e-7 m gave 210 N).
PRELOAD_OVERLAP_M = 1e-8


def model_path() -> str:
    return str(repo_root() / "robots" / "mjcf" / MODEL_FOLDER / "scene.xml")


@dataclass(frozen=True)
class ContactReplay:
    """A contact replay: times t (K,) from the motion's start;
    per-state arrays (K, ...): pose, pose_ref (x, z, alpha); slip, normal_shift, tilt (K, 2)
    per hand; per-step arrays (K - 1, ...): f_n, f_t, moment (per hand, the pads' contact
    wrench on the bar in the bar frame), and the plan's f_n_ref, f_t_ref, moment_ref."""

    friction_plan: float
    friction_sim: float
    grip_reserve: float  # the plan's: its rows held (1 - reserve) of the friction and tipping
    payload: float
    timestep: float
    t: np.ndarray
    pose: np.ndarray
    pose_ref: np.ndarray
    slip: np.ndarray
    normal_shift: np.ndarray
    tilt: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    moment: np.ndarray
    f_n_ref: np.ndarray
    f_t_ref: np.ndarray
    moment_ref: np.ndarray
    joint_error: np.ndarray
    ctrl: np.ndarray
    demand: np.ndarray
    limits: np.ndarray
    lost_contact_steps: np.ndarray  # (2,) steps in which a pad touched the bar nowhere
    blowup: str | None
    warnings: dict[str, int]
    wall_time: float
    info: dict[str, object] = field(default_factory=dict)
    warning_messages: tuple[str, ...] = ()  # text of MuJoCo's warnings in the run

    @property
    def completed(self) -> bool:
        return self.blowup is None

    @property
    def warning_count(self) -> int:
        """MuJoCo's warnings in the run (0: none counted and none reported)."""
        return warning_count(self.warnings, self.warning_messages)

    @property
    def slip_reached(self) -> float:
        """Largest slip of either pad over the states the run reached [m] (finite also after
        a blow-up: how far the bar had slid when the run stopped)."""
        a = np.abs(self.slip)
        a = a[np.isfinite(a)]
        return float(np.max(a)) if a.size else 0.0

    def slipped(self, limit: float = SLIP_LIMIT_M) -> bool:
        """The pads lost the bar: it slid `limit` [m] or more, or the run stopped at the
        blow-up guard (the same plan and model with only the friction changed: what runs away
        is the bar the friction no longer holds)."""
        return not self.completed or not self.slip_max < limit

    @property
    def slip_max(self) -> float:
        """Largest slip of either pad along its face over the motion [m] (inf after a blow-up)."""
        return _max(np.abs(self.slip))

    @property
    def position_error_max(self) -> float:
        return _max(np.linalg.norm(self.pose[:, :2] - self.pose_ref[:, :2], axis=1))

    @property
    def angle_error_max(self) -> float:
        d = self.pose[:, 2] - self.pose_ref[:, 2]
        return _max(np.abs((d + np.pi) % (2 * np.pi) - np.pi))

    @property
    def joint_error_max(self) -> float:
        return _max(np.abs(self.joint_error))

    @property
    def torque_excess_ratio(self) -> float:
        return _max(np.maximum(np.abs(self.demand) - self.limits, 0.0) / self.limits)

    def force_errors(self) -> dict[str, float]:
        """Largest |sim - plan| of f_n, f . n [N] and the moment [N m] over hands and steps."""
        return {"f_n": _max(np.abs(self.f_n - self.f_n_ref)),
                "f_t": _max(np.abs(self.f_t - self.f_t_ref)),
                "moment": _max(np.abs(self.moment - self.moment_ref))}

    def windowed(self, name: str, window: float = FORCE_WINDOW_S) -> np.ndarray:
        """A per-step array (f_n, f_t, moment or their _ref) as running means over `window` [s]
        (valid part only): the stiff contacts chatter at the step scale (a pad's force swings by
        up to ~250 N between steps), their impulses over a millisecond are what moves the bar."""
        values = np.asarray(getattr(self, name), dtype=float)
        n = max(1, int(round(window / self.timestep)))
        if len(values) < n:
            return np.empty((0, values.shape[1]))
        c = np.cumsum(np.vstack([np.zeros((1, values.shape[1])), np.nan_to_num(values)]), axis=0)
        return (c[n:] - c[:-n]) / n

    def windowed_force_errors(self, window: float = FORCE_WINDOW_S) -> dict[str, float]:
        """force_errors of the running means over `window` [s]."""
        return {k: _max(np.abs(self.windowed(k, window) - self.windowed(f"{k}_ref", window)))
                for k in ("f_n", "f_t", "moment")}

    def metrics(self) -> dict[str, object]:
        fe = self.force_errors()
        fw = self.windowed_force_errors()
        out: dict[str, object] = {
            "friction_plan": self.friction_plan, "friction_sim": self.friction_sim,
            "grip_reserve": self.grip_reserve, "timestep_s": self.timestep,
            "steps": int(len(self.t) - 1),
            "completed": self.completed, "blowup": self.blowup,
            "slip_max_m": self.slip_max, "slip_reached_m": self.slip_reached,
            "slip_max_per_hand_m": [_max(np.abs(self.slip[:, h])) for h in range(2)],
            "normal_shift_max_m": _max(np.abs(self.normal_shift)),
            "tilt_max_rad": _max(np.abs(self.tilt)),
            "position_error_max_m": self.position_error_max,
            "angle_error_max_rad": self.angle_error_max,
            "joint_error_max_rad": self.joint_error_max,
            "torque_excess_ratio": self.torque_excess_ratio,
            "f_n_error_max_n": fe["f_n"], "f_t_error_max_n": fe["f_t"],
            "moment_error_max_nm": fe["moment"],
            "force_window_s": FORCE_WINDOW_S, "f_n_error_windowed_max_n": fw["f_n"],
            "f_t_error_windowed_max_n": fw["f_t"], "moment_error_windowed_max_nm": fw["moment"],
            "f_n_plan_range_n": [_min(self.f_n_ref), _max(self.f_n_ref)],
            "f_n_sim_range_n": [_min(self.f_n), _max(self.f_n)],
            "friction_use_max": _max(np.abs(self.f_t) / np.maximum(self.f_n, 1e-9)
                                     / self.friction_sim),
            "lost_contact_steps": self.lost_contact_steps.tolist(),
            "warnings": dict(self.warnings), "warning_count": self.warning_count,
            "warning_messages": list(self.warning_messages), "wall_time_s": self.wall_time,
        }
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in out.items()}


def _max(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return 0.0
    return float(np.max(a)) if np.all(np.isfinite(a)) else math.inf


def _min(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.min(a)) if a.size and np.all(np.isfinite(a)) else math.nan


def arm_angles(q: np.ndarray) -> np.ndarray:
    """The contact model's six arm angles from the pair's q (theta_l, phi_l, psi_l, theta_r,
    phi_r): psi_r = alpha + pi - theta_r - phi_r, alpha = theta_l + phi_l + psi_l."""
    q = np.atleast_2d(q)
    psi_r = q[:, 0] + q[:, 1] + q[:, 2] + np.pi - q[:, 3] - q[:, 4]
    return np.column_stack([q, psi_r])


def arm_rates(qd: np.ndarray) -> np.ndarray:
    """arm_angles for rates or accelerations of the pair's q: without psi_r's constant pi."""
    out = arm_angles(qd)
    out[:, 5] -= np.pi
    return out


def plan_contact_forces_for(hands: tuple[str, ...], grip: np.ndarray, alpha: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """f_n, f . n [N] and moment [N m] per hand (n, 2) from grip wrenches (n, 6) of `hands`."""
    e = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
    nrm = np.stack([-np.sin(alpha), np.cos(alpha)], axis=1)
    fn = np.empty((len(grip), 2))
    ft = np.empty((len(grip), 2))
    for h, hand in enumerate(hands):
        f = grip[:, 3 * h:3 * h + 2]
        fn[:, h] = np.sum(f * (e if hand == "left" else -e), axis=1)
        ft[:, h] = np.sum(f * nrm, axis=1)
    return fn, ft, grip[:, [2, 5]]


def squeezed(grip: np.ndarray, alpha: np.ndarray, hands: tuple[str, ...], floor: float
             ) -> np.ndarray:
    """Grip wrenches (n, 6) with both pads' normal forces raised by the same amount where the
    smaller is below `floor` [N] (an internal squeeze along the bar: the net wrench unchanged)."""
    fn, _, _ = plan_contact_forces_for(hands, grip, alpha)
    lift = np.maximum(floor - fn.min(axis=1), 0.0)
    e = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
    out = np.array(grip, dtype=float, copy=True)
    for h, hand in enumerate(hands):
        out[:, 3 * h:3 * h + 2] += (lift[:, None] * (e if hand == "left" else -e))
    return out


class _Model:
    """The contact model with the payload and friction set, and its ids."""

    def __init__(self, payload: float, friction: float, timestep: float,
                 overlap: float = PRELOAD_OVERLAP_M, hand_inertia: float | None = None,
                 impratio: float | None = None, hand_mass: float | None = None) -> None:
        import mujoco

        m = mujoco.MjModel.from_xml_path(model_path())
        m.opt.timestep = timestep
        if impratio is not None:
            m.opt.impratio = impratio
        if hand_inertia is not None:
            for h in HANDS:
                m.body_inertia[m.body(f"{h}_hand").id] = hand_inertia
        if hand_mass is not None:
            for h in HANDS:
                m.body_mass[m.body(f"{h}_hand").id] = hand_mass
        bar = m.body("bar").id
        length = 2.0 * float(m.geom("bar").size[0])
        m.geom_size[m.geom("bar").id][0] = 0.5 * length + overlap
        m.body_mass[bar] = payload
        transverse = payload * length**2 / 12.0
        m.body_inertia[bar] = [1e-4 * payload, transverse, transverse]
        self.pads = tuple(m.geom(f"{h}_pad").id for h in HANDS)
        self.bar_geom = m.geom("bar").id
        for g in (*self.pads, self.bar_geom):
            m.geom_friction[g] = [friction, 0.0, 0.0]
        self.m = m
        self.d = mujoco.MjData(m)
        # The bar is a "simple" body (sliders and a hinge at its centre of mass): MuJoCo builds
        # its rows of M from dof_M0, fixed when the model is compiled, not from body_mass. Without
        # this the bar moved with the file's 4.54 kg while gravity pulled on the payload.
        mujoco.mj_setConst(m, self.d)
        self.scratch = mujoco.MjData(m)
        self.length = length
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS])
        self.arm_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in ARM_JOINTS])
        self.bar_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in BAR_JOINTS])
        self.bar_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in BAR_JOINTS])
        self.grip_sites = tuple(m.site(f"{h}_grip").id for h in HANDS)
        self.end_sites = (m.site("bar_left_end").id, m.site("bar_right_end").id)
        self.limits = np.asarray(m.actuator_forcerange[:, 1], dtype=float).copy()
        self.bar_body = m.body("bar").id
        self.B = np.zeros((m.nv, 6))
        self.B[self.arm_dof, np.arange(6)] = 1.0
        trn = np.asarray(m.actuator_trnid[:, 0])
        if not np.array_equal(trn, [m.joint(j).id for j in ARM_JOINTS]):
            raise SimulationError("pair_contact: the motors must be on the arm joints in order")

    def hands_torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """(K, 6) motor torques that move the hands alone (their mass and inertia, which the
        plan's massless hands lack) along arm angles, rates and accelerations (K, 6): MuJoCo's
        inverse dynamics on a copy of the model where only the hands have mass, no contacts."""
        import mujoco

        m = copy.copy(self.m)
        keep = {m.body(f"{h}_hand").id for h in HANDS} | {self.bar_body}  # bar: decoupled
        for b in range(m.nbody):
            if b not in keep:
                m.body_mass[b] = 0.0
                m.body_inertia[b] = 0.0
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        # no mj_setConst here: it evaluates the model at qpos0, where each arm is stretched
        # (singular) and, with only the hands carrying mass, MuJoCo warned "Inertia matrix is
        # too close to singular ... at DOF 3" on every contact replay; the torques are the
        # same without it (measured: 5e-16 N m on random states; the bar, the one simple body,
        # keeps its mass and is decoupled from the arms)
        d = mujoco.MjData(m)
        out = np.empty((len(q), 6))
        for k in range(len(q)):
            d.qpos[self.arm_qpos], d.qvel[self.arm_dof], d.qacc[self.arm_dof] = q[k], qd[k], qdd[k]
            mujoco.mj_inverse(m, d)
            out[k] = d.qfrc_inverse[self.arm_dof]
        return out

    def bar_pose_for(self, arm_q: np.ndarray, check: bool = True) -> np.ndarray:
        """Bar centre (x, z) and alpha held by the hands at arm angles arm_q (6,) (on the
        model's scratch data)."""
        import mujoco

        d = self.scratch
        d.qpos[self.arm_qpos] = arm_q
        mujoco.mj_kinematics(self.m, d)
        left = d.site_xpos[self.grip_sites[0]][[0, 2]]
        right = d.site_xpos[self.grip_sites[1]][[0, 2]]
        alpha = float(arm_q[0] + arm_q[1] + arm_q[2])
        e = np.array([math.cos(alpha), math.sin(alpha)])
        if check and np.linalg.norm(right - left - self.length * e) > 1e-6:
            raise SimulationError("pair_contact: the start pose does not hold the bar between the "
                                  "pads (hands not a bar length apart)")
        c = left + 0.5 * self.length * e
        return np.array([c[0], c[1], alpha])

    def relative(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per hand: the bar end point in the pad frame, (along the normal, along the face),
        and the angle of the bar relative to the pad (kinematics must be current)."""
        d = self.d
        normal, face, tilt = np.empty(2), np.empty(2), np.empty(2)
        bar_R = d.xmat[self.m.body("bar").id].reshape(3, 3)
        bar_angle = math.atan2(bar_R[2, 0], bar_R[0, 0])
        for h in range(2):
            R = d.site_xmat[self.grip_sites[h]].reshape(3, 3)
            r = R.T @ (d.site_xpos[self.end_sites[h]] - d.site_xpos[self.grip_sites[h]])
            normal[h], face[h] = r[0], r[2]
            hand_angle = math.atan2(R[2, 0], R[0, 0])
            rel = bar_angle - hand_angle + (0.0 if h == 0 else math.pi)
            tilt[h] = (rel + math.pi) % (2 * math.pi) - math.pi
        return normal, face, tilt

    def grasp_jacobian(self) -> np.ndarray:
        """(6, nv): per hand, the velocity (x, z, angle about -y) of the pad's grip frame minus
        that of the bar's end frame: the rows a rigid grasp would hold at zero."""
        import mujoco

        m, d = self.m, self.d
        out = np.empty((6, m.nv))
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for h in range(2):
            mujoco.mj_jacSite(m, d, jp, jr, self.grip_sites[h])
            hand = np.vstack([jp[0], jp[2], -jr[1]])
            mujoco.mj_jacSite(m, d, jp, jr, self.end_sites[h])
            out[3 * h:3 * h + 3] = hand - np.vstack([jp[0], jp[2], -jr[1]])
        return out

    def motion_projector(self) -> tuple[np.ndarray, np.ndarray]:
        """For the current state (after mj_step1), as if the pads were welded to the bar:
        T_int (6, 3), the motor torques that produce no acceleration (only internal force), and
        the (6, 6) map P that removes from a torque its internal-force effect and keeps its
        effect on the motion: the grip wrenches of P tau lie in the span of G^T (G: the bar's
        net wrench from the two grip wrenches), the accelerations are those of tau."""
        import mujoco

        m, d = self.m, self.d
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        J = self.grasp_jacobian()
        Minv_JT = np.linalg.solve(M, J.T)
        Minv_B = np.linalg.solve(M, self.B)
        Lam = np.linalg.inv(J @ Minv_JT)
        lam_tau = Lam @ (J @ Minv_B)  # grip reaction per unit motor torque (6, 6)
        qdd_tau = Minv_B - Minv_JT @ lam_tau  # accelerations per unit motor torque (nv, 6)
        _, _, Vt = np.linalg.svd(qdd_tau)
        T_int = Vt[3:].T
        G = J[:, self.bar_dof].T  # (3, 6): net generalised force on the bar
        P_int = np.eye(6) - np.linalg.pinv(G) @ G
        C = P_int @ lam_tau
        CT = C @ T_int
        P = np.eye(6) - T_int @ np.linalg.lstsq(CT, C, rcond=None)[0]
        self.last_maps = {"qdd_tau": qdd_tau, "lam_tau": lam_tau, "P_int": P_int}
        return T_int, P

    def internal_torque(self, change: np.ndarray, T_int: np.ndarray) -> np.ndarray:
        """Motor torque (6,) along the internal directions T_int (6, 3) whose internal grip
        wrench, with the pads treated as welded, is the internal part of `change` (6,: per
        hand the force on the bar (x, z) and its moment about the grip point, as
        contact_wrenches); after motion_projector for the same state."""
        maps = self.last_maps
        C = maps["P_int"] @ maps["lam_tau"] @ T_int  # (6, 3), rank 3
        return T_int @ np.linalg.lstsq(C, maps["P_int"] @ change, rcond=None)[0]

    def contact_wrenches(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pad: the world force (2,) on the bar, its moment about the grip point (the bar's
        end point), summed over that pad's contacts, and the contact count."""
        import mujoco

        m, d = self.m, self.d
        force = np.zeros((2, 2))
        moment = np.zeros(2)
        count = np.zeros(2, dtype=int)
        buf = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            for h in range(2):
                if pair != {self.pads[h], self.bar_geom}:
                    continue
                mujoco.mj_contactForce(m, d, i, buf)
                frame = np.asarray(c.frame).reshape(3, 3)
                f_world = frame.T @ buf[:3]  # force of geom1 on geom2, world axes
                if int(c.geom2) != self.bar_geom:
                    f_world = -f_world
                r = np.asarray(c.pos) - d.site_xpos[self.end_sites[h]]
                force[h] += f_world[[0, 2]]
                # moment about -y (counter-clockwise in x-z): r_x f_z - r_z f_x
                moment[h] += r[0] * f_world[2] - r[2] * f_world[0]
                count[h] += 1
        return force, moment, count


@capturing
def contact_replay(traj: Trajectory, *, friction: float | None = None,
                   timestep: float = DEFAULT_TIMESTEP, kp: float | np.ndarray = DEFAULT_KP,
                   kd: float | np.ndarray = DEFAULT_KD, gain_scaling: str = "limit",
                   control: str = "joint", hand_inertia: float | None = None,
                   impratio: float | None = None, hand_mass: float | None = None,
                   grasp_gain: float = GRASP_GAIN, grasp_integral: float = GRASP_INTEGRAL,
                   squeeze_floor: float = SQUEEZE_FLOOR_N,
                   grasp_stiffness: float = GRASP_STIFFNESS,
                   hands_feedforward: bool = True) -> ContactReplay:
    """Replay the pair trajectory `traj` (planned with the cone grip) with the bar held by the
    pads' contact. `friction`: MuJoCo's coefficient (default the plan's mu). kp, kd: PD gains
    (per motor, or one value scaled by each motor's limit over the largest when gain_scaling
    is "limit"). control: one of CONTROLS ("joint", MuJoCo's implicit joint PD, the default;
    the others explicit, see the module docstring). hand_inertia [kg m^2], hand_mass [kg],
    impratio: override the MJCF's values (None: the file's). grasp_gain (per step),
    grasp_integral [1/s], squeeze_floor [N], grasp_stiffness: control "grasp" only.
    hands_feedforward: add the torques that move the model's hands along the plan (the plan's
    hands are massless; without it the bar's pose is off by up to 1.06 mm at 6 kg).
    MuJoCo's warnings during the run (also of the helper data of `hands_torques`) are in the
    result (`warnings`, `warning_messages`), not in MUJOCO_LOG.TXT."""
    import mujoco

    if traj.system != "pair":
        raise SimulationError(f"the contact replay holds the bar with two hands: trajectory is "
                              f"for {traj.system!r}")
    if traj.bounds.grip != "cone" or traj.bounds.friction is None:
        raise SimulationError("the contact replay needs a plan with the cone grip (its squeeze "
                              f"and friction); this plan's grip is {traj.bounds.grip!r}")
    mu_plan = float(traj.bounds.friction)
    mu = mu_plan if friction is None else float(friction)
    if not (math.isfinite(mu) and mu > 0):
        raise SimulationError(f"friction must be > 0, got {friction!r}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise SimulationError(f"timestep must be > 0 s, got {timestep!r}")
    if traj.payload <= 0:
        raise SimulationError("payload 0 kg: the free bar would be massless in MuJoCo")
    model = _Model(traj.payload, mu, timestep, hand_inertia=hand_inertia, impratio=impratio,
                   hand_mass=hand_mass)
    m, d = model.m, model.d
    limits = model.limits
    kp_arr = np.broadcast_to(np.asarray(kp, dtype=float), (6,)).copy()
    kd_arr = np.broadcast_to(np.asarray(kd, dtype=float), (6,)).copy()
    if gain_scaling == "limit":
        kp_arr, kd_arr = kp_arr * limits / limits.max(), kd_arr * limits / limits.max()
    if not (np.all(np.isfinite(kp_arr)) and np.all(kp_arr >= 0) and np.all(np.isfinite(kd_arr))
            and np.all(kd_arr >= 0)):
        raise SimulationError(f"PD gains must be finite and >= 0, got kp={kp!r}, kd={kd!r}")
    if control not in CONTROLS:
        raise UnknownChoiceError("contact control", control, CONTROLS)
    m.actuator_gainprm[:, 0] = 1.0
    if control == "joint":  # the implicit PD lives in MuJoCo's actuators
        m.actuator_biasprm[:, :3] = np.column_stack([np.zeros(6), -kp_arr, -kd_arr])
    else:
        m.actuator_biasprm[:, :3] = 0.0

    signal = ReferenceSignal(traj)
    n_steps = max(1, int(round(traj.duration / timestep)))
    times = np.arange(n_steps + 1) * timestep
    ref = signal.at(times)
    # positions half a step ahead (semi-implicit Euler, as sim/replay.py)
    q_ref = arm_angles(signal.values("q", times + 0.5 * timestep))
    qd_ref = arm_rates(ref.qd)
    # angles as the plan's (psi_r is defined modulo 2 pi by the formula)
    turn = 2 * np.pi * np.round((arm_angles(traj.q[0])[0, 5] - traj.arm_q["right"][0, 2])
                                / (2 * np.pi))
    q_ref[:, 5] -= turn
    tau_ff = signal.step_means("tau", times[:n_steps], timestep)
    if hands_feedforward:  # the model's hands have mass and inertia, the plan's do not
        mid = times[:n_steps] + 0.5 * timestep
        q_mid = arm_angles(signal.values("q", mid))
        q_mid[:, 5] -= turn
        tau_ff = tau_ff + model.hands_torques(q_mid, arm_rates(signal.values("qd", mid)),
                                              arm_rates(signal.values("qdd", mid)))
    grip_ref = signal.step_means("grip", times[:n_steps], timestep)
    alpha_ref = signal.step_means("bar_angle", times[:n_steps], timestep)
    fn_ref, ft_ref, mom_ref = plan_contact_forces_for(traj.hands, grip_ref, alpha_ref)
    q0 = arm_angles(traj.q[0])[0]
    q0[5] -= turn
    mujoco.mj_resetData(m, d)
    pose0 = model.bar_pose_for(q0)
    pose0[2] = float(traj.bar_angle[0]) if traj.bar_angle is not None else pose0[2]
    pose_ref = np.empty((n_steps + 1, 3))
    for k in range(n_steps + 1):
        pose_ref[k] = model.bar_pose_for(q_ref[k], check=False)
    pose_ref[:, 2] += pose0[2] - pose_ref[0, 2]  # the same branch of alpha as the bar's qpos
    mujoco.mj_resetData(m, d)
    d.qpos[model.arm_qpos] = q0
    d.qvel[model.arm_dof] = qd_ref[0]
    d.qpos[model.bar_qpos] = pose0
    mujoco.mj_forward(m, d)

    K = n_steps + 1
    pose = np.full((K, 3), np.nan)
    slip = np.full((K, 2), np.nan)
    normal_shift = np.full((K, 2), np.nan)
    tilt = np.full((K, 2), np.nan)
    joint_error = np.full((K, 6), np.nan)
    f_n = np.full((n_steps, 2), np.nan)
    f_t = np.full((n_steps, 2), np.nan)
    moment = np.full((n_steps, 2), np.nan)
    ctrl_log = np.full((n_steps, 6), np.nan)
    demand_log = np.full((n_steps, 6), np.nan)
    lost = np.zeros(2, dtype=int)
    controller = make_control(control, squeezed(grip_ref, alpha_ref, traj.hands, squeeze_floor),
                              timestep, gain=grasp_gain, integral=grasp_integral,
                              stiffness=grasp_stiffness)
    speed_cap = BLOWUP_SPEED_FACTOR * float(np.max(np.abs(traj.qd))) + BLOWUP_SPEED_MARGIN
    blowup: str | None = None
    t_wall = time.perf_counter()
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    normal_start, face_start, tilt_start = model.relative()
    for k in range(K):
        step1(m, d)
        normal, face, tl = model.relative()
        pose[k] = d.qpos[model.bar_qpos]
        slip[k], normal_shift[k], tilt[k] = face - face_start, normal - normal_start, tl - tilt_start
        q = d.qpos[model.arm_qpos]
        joint_error[k] = q - q_ref[k]
        fastest = float(np.max(np.abs(d.qvel)))
        if not fastest <= speed_cap:
            blowup = f"speed {fastest:.3g} rad/s or m/s > {speed_cap:.3g} at t = {times[k]:.4f} s"
            break
        if k == n_steps:
            break
        tau_pd = kp_arr * (q_ref[k] - q) + kd_arr * (qd_ref[k] - d.qvel[model.arm_dof])
        if controller.implicit:
            d.ctrl[:] = tau_ff[k] + kp_arr * q_ref[k] + kd_arr * qd_ref[k]
        else:
            tau_pd = controller.torque(model, k, tau_pd)
            d.ctrl[:] = tau_ff[k] + tau_pd
        demand_log[k] = tau_ff[k] + tau_pd
        step2(m, d)  # forces of state k (damping implicit), then integrate
        ctrl_log[k] = d.actuator_force
        force, mom, count = model.contact_wrenches()
        lost += count == 0
        controller.observe(np.concatenate([force[0], mom[:1], force[1], mom[1:]]))
        a = pose[k, 2]
        e = np.array([math.cos(a), math.sin(a)])
        nrm = np.array([-math.sin(a), math.cos(a)])
        f_n[k] = [force[0] @ e, -(force[1] @ e)]
        f_t[k] = [force[0] @ nrm, force[1] @ nrm]
        moment[k] = mom
    warnings = counters(d)
    return ContactReplay(
        friction_plan=mu_plan, friction_sim=mu,
        grip_reserve=float(traj.bounds.grip_reserve), payload=traj.payload,
        timestep=timestep,
        t=times, pose=pose, pose_ref=pose_ref, slip=slip, normal_shift=normal_shift, tilt=tilt,
        f_n=f_n, f_t=f_t, moment=moment, f_n_ref=fn_ref, f_t_ref=ft_ref, moment_ref=mom_ref,
        joint_error=joint_error, ctrl=ctrl_log, demand=demand_log, limits=limits,
        lost_contact_steps=lost, blowup=blowup, warnings=warnings,
        wall_time=time.perf_counter() - t_wall,
        info={"kp": kp_arr.tolist(), "kd": kd_arr.tolist(), "model": model_path(), "control": control},
    )

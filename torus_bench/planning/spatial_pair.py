"""Two URDF arms holding one object along an object path: the dynamics in z = (u, x, y).

Along the object path X(s) (paths/se3.py) each arm follows its IK joint path q(s)
(paths/ik.py), u = s'', x = s'^2. The object (a uniform box, mass = the payload, centred on
its frame) needs the wrench, at its centre, world axes,

    f = m (p_s u + p_ss x) + m g e_z,   n = I_w (w u + w_s x) + x w x (I_w w)

(w = angular velocity per unit s'; I_w = R I R^T), which the hands' wrenches on it must sum
to. 12 unknowns, 6 equations: y in R^6 is the internal wrench, in the object's axes at its
centre, that the first hand adds and the second takes away (a basis of the grasp matrix's null
space with physical units: y[:3] [N], y[3:] [N m]):

    w_first = f/2 + R y,   w_second = f/2 - R y   (both at the centre, world axes; R = diag(R_o, R_o))

Each hand's wrench on the object is bounded in the hand frame (bounds/hand.py): its force and
its moment about the hand frame's origin, hand axes (HAND_COMPONENTS). Each arm's torques are
its own inverse dynamics plus the object's reaction on the hand:

    tau = M q'' + h + J_hand^T w_hand       (J_hand: Pinocchio's LOCAL frame Jacobian)

with M, h of the arms alone (the system at payload 0) as three batched rnea passes
(problem.rhs_terms). So tau, the hand wrenches and the joint derivatives are all affine in
z = (u, x, y): the PathDynamics with k = 6 that every planner takes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.se3 import ObjectPath, PoseSamples
from torus_bench.paths.system_joints import system_joints
from torus_bench.planning.bounds import Bounds, CheckSamples, MotorTorques, PathTerms
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.minimax_kernel import minimax_certified
from torus_bench.planning.planners.base import PhaseProfile
from torus_bench.planning.problem import PathDynamics, rhs_terms
from torus_bench.planning.trajectory import CHECK_TOL

K_PAIR = 6  # free internal-wrench coordinates of two rigid grasps


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x for rows of v (n, 3) -> (n, 3, 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _grasp(system: SpatialSystem, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """(R_g, p_g): the object frame in `arm`'s hand frame (the system file's grasp)."""
    import pinocchio as pin

    spec = system._arm_spec(arm)
    return pin.exp3(np.asarray(spec.grasp_rotation, dtype=float)), np.asarray(
        spec.grasp_position, dtype=float)


def arms_only(system: SpatialSystem) -> SpatialSystem:
    """The same arms without the object (payload 0): M and h of the arms alone."""
    return system.with_payload(0.0)


def hand_jacobians(system: SpatialSystem, q: np.ndarray) -> dict[str, np.ndarray]:
    """Each hand frame's LOCAL Jacobian (n, 6, nv) at the samples q (n, nv)."""
    import pinocchio as pin

    model = system.pin_model
    data = model.createData()
    ids = {arm: model.getFrameId(system.hand_frame(arm)) for arm in system.arms}
    out = {arm: np.empty((q.shape[0], 6, model.nv)) for arm in system.arms}
    for i, qi in enumerate(q):
        pin.computeJointJacobians(model, data, qi)
        pin.updateFramePlacements(model, data)
        for arm, fid in ids.items():
            out[arm][i] = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
    return out


def object_wrench_terms(system: SpatialSystem, pose: PoseSamples) -> np.ndarray:
    """The wrench (f, n) (n, 6, 3) the hands must put on the object, at its centre, world axes,
    as columns (coefficient of u, of x, constant): Newton-Euler of the uniform box."""
    m = system.payload
    inertia = np.diag(system._t.spec.object.inertia_diag(m))
    I_w = pose.R @ inertia @ np.transpose(pose.R, (0, 2, 1))
    out = np.zeros((pose.s.size, 6, 3))
    out[:, :3, 0] = m * pose.p_s
    out[:, :3, 1] = m * pose.p_ss
    out[:, 2, 2] = m * system.gravity
    Iw = np.einsum("nij,nj->ni", I_w, pose.w)
    out[:, 3:, 0] = Iw
    out[:, 3:, 1] = np.einsum("nij,nj->ni", I_w, pose.w_s) + np.cross(pose.w, Iw)
    return out


def centre_to_hand(system: SpatialSystem, arm: str, pose: PoseSamples) -> np.ndarray:
    """L (n, 6, 6): a wrench at the object's centre in world axes -> the same wrench in `arm`'s
    hand frame (force, moment about the hand frame's origin, hand axes)."""
    R_g, p_g = _grasp(system, arm)
    R_h = pose.R @ R_g.T  # X_object = X_hand X_grasp
    p_h = pose.p - np.einsum("nij,j->ni", R_h, p_g)
    Rt = np.transpose(R_h, (0, 2, 1))
    L = np.zeros((pose.s.size, 6, 6))
    L[:, :3, :3] = Rt
    L[:, 3:, 3:] = Rt
    L[:, 3:, :3] = Rt @ _skew(pose.p - p_h)  # moment about the hand: n + (c - p_h) x f
    return L


@dataclass(frozen=True)
class HandMaps:
    """What is affine in z = (u, x, y) at samples without the arms' torques: hand wrenches
    H (n, 12, 2+k) + h0 (n, 12) (6 per hand, HAND_COMPONENTS, hand frames, `hands` order),
    the joint samples, the hands' LOCAL Jacobians and the IK pose: all the fine check needs
    at every sample (its torques are the motion's own inverse dynamics, motion_torques)."""

    H: np.ndarray
    h0: np.ndarray
    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray
    jac: dict[str, np.ndarray]
    pose: PoseSamples


@dataclass(frozen=True)
class PairMaps:
    """What is affine in z = (u, x, y) at samples, before the bounds: hand wrenches H (n, 12,
    2+k) + h0 (n, 12) (6 per hand, HAND_COMPONENTS, hand frames, `hands` order), torques
    T (n, nv, 2+k) + t0, the joint samples and the IK pose."""

    T: np.ndarray
    t0: np.ndarray
    H: np.ndarray
    h0: np.ndarray
    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray
    rhs: np.ndarray  # (n, nv, 3): the arms' own a, b, c
    jac: dict[str, np.ndarray]
    pose: PoseSamples


def pair_maps(system: SpatialSystem, path: ObjectPath, s: np.ndarray,
              free: SpatialSystem | None = None) -> PairMaps:
    """The affine maps of hand wrenches and torques in z at samples s (module docstring);
    `free`: the arms without the object (arms_only(system); passed to reuse it)."""
    free = free or arms_only(system)
    return with_torques(system, free, hand_maps(system, path, s, free))


def hand_maps(system: SpatialSystem, path: ObjectPath, s: np.ndarray,
              free: SpatialSystem) -> HandMaps:
    """pair_maps without the torque map (HandMaps): no rnea."""
    if len(system.arms) != 2:
        raise LimitError(f"{system.name}: the pair's dynamics need two arms, it has "
                         f"{len(system.arms)}")
    if not isinstance(path, ObjectPath):
        raise LimitError(f"{system.name} holds an object: it plans object paths (kind = \"se3\")")
    js = system_joints(path, system, s)
    n = js.q.shape[0]
    pose = path.evaluate(js.s)
    need = object_wrench_terms(system, pose)  # (n, 6, 3)
    # hand wrenches at the centre, world axes: W_h = (need/2) [u, x, 1] +/- E y
    E = np.zeros((n, 6, 6))
    E[:, :3, :3] = pose.R
    E[:, 3:, 3:] = pose.R
    H = np.zeros((n, 12, 2 + K_PAIR))
    h0 = np.zeros((n, 12))
    for h, (arm, sign) in enumerate(zip(system.arms, (1.0, -1.0), strict=True)):
        L = centre_to_hand(system, arm, pose)
        rows = slice(6 * h, 6 * h + 6)
        H[:, rows, :2] = L @ (0.5 * need[:, :, :2])
        h0[:, rows] = np.einsum("nij,nj->ni", L, 0.5 * need[:, :, 2])
        H[:, rows, 2:] = sign * (L @ E)
    return HandMaps(H=H, h0=h0, q=js.q, q_s=js.q_s, q_ss=js.q_ss,
                    jac=hand_jacobians(free, js.q), pose=pose)


def with_torques(system: SpatialSystem, free: SpatialSystem, hm: HandMaps) -> PairMaps:
    """The PairMaps of `hm`: the arms' own a, b, c (three batched rnea passes of `free`) plus
    J^T of the hand wrenches."""
    rhs = rhs_terms(free, hm.q, hm.q_s, hm.q_ss)
    T = np.zeros((hm.q.shape[0], system.nv, 2 + K_PAIR))
    T[:, :, :2] = rhs[:, :, :2]
    t0 = rhs[:, :, 2].copy()
    for h, arm in enumerate(system.arms):
        rows = slice(6 * h, 6 * h + 6)
        JT = np.transpose(hm.jac[arm], (0, 2, 1))
        T += JT @ hm.H[:, rows]
        t0 += np.einsum("nvi,ni->nv", JT, hm.h0[:, rows])
    return PairMaps(T=T, t0=t0, H=hm.H, h0=hm.h0, q=hm.q, q_s=hm.q_s, q_ss=hm.q_ss, rhs=rhs,
                    jac=hm.jac, pose=hm.pose)


def pair_path_dynamics(system: SpatialSystem, path: ObjectPath, s: np.ndarray, bounds: Bounds,
                       free: SpatialSystem | None = None) -> PathDynamics:
    """The pair's PathDynamics (k = 6) at samples s: the rows of `bounds` (motor torques, joint
    speeds and accelerations, boundary speeds, HandWrenches in `bounds.extra`) in z = (u, x, y).

    G, g0 are the hand wrenches (12 columns, hand frames); Lf, lf0 the second hand's (the
    wrench closing the loop); X the object's origin (n, 3) with its s-derivatives; A = [I, J^T]
    (motors, both hands' wrenches)."""
    return dynamics_of(system, pair_maps(system, path, s, free), bounds)


def dynamics_of(system: SpatialSystem, maps: PairMaps, bounds: Bounds) -> PathDynamics:
    """pair_path_dynamics from the maps already made."""
    q, q_s, q_ss, n = maps.q, maps.q_s, maps.q_ss, maps.q.shape[0]
    terms = PathTerms(T=maps.T, t0=maps.t0, G=maps.H, g0=maps.h0, alpha=np.zeros(n),
                      hands=system.arms, joint_q_s=q_s, joint_q_ss=q_ss, motor_s=q_s)
    items = bounds.items(system.name, system.actuator_names, system.arms)
    blocks = [b.rows(terms) for b in items]
    lim = bounds.motion_limits(system.name)
    A = np.concatenate([np.broadcast_to(np.eye(system.nv), (n, system.nv, system.nv))]
                       + [np.transpose(maps.jac[a], (0, 2, 1)) for a in system.arms], axis=2)
    second = slice(6, 12)
    pose = maps.pose
    return PathDynamics(
        system=system.name, s=pose.s, k=K_PAIR, T=maps.T, t0=maps.t0, G=maps.H, g0=maps.h0,
        Lf=maps.H[:, second].copy(), lf0=maps.h0[:, second].copy(),
        P=np.concatenate([r.P for r in blocks], axis=1),
        p0=np.concatenate([r.p0 for r in blocks], axis=1),
        hi=np.concatenate([r.hi for r in blocks]).astype(float),
        row_names=tuple(name for r in blocks for name in r.names),
        actuators=system.actuator_names, hands=system.arms, q=q, q_s=q_s, q_ss=q_ss,
        arm_q={a: (q[:, list(j)], q_s[:, list(j)], q_ss[:, list(j)])
               for a, j in system.arm_joints.items()},
        X=pose.p, X_s=pose.p_s, X_ss=pose.p_ss, A=A, rhs=maps.rhs, motor_s=q_s,
        n_motor_rows=sum(len(r.names) for r, b in zip(blocks, items, strict=True)
                         if isinstance(b, MotorTorques)),
        x_start=lim.start_speed ** 2, x_end=lim.end_speed ** 2, projection="support",
    )


def hand_wrenches(maps: HandMaps | PairMaps, u: np.ndarray, x: np.ndarray,
                  y: np.ndarray) -> np.ndarray:
    """The hand wrenches (n, 12) at z = (u, x, y) per sample."""
    z = np.concatenate([u[:, None], x[:, None], y], axis=1)
    return np.einsum("nrk,nk->nr", maps.H, z) + maps.h0


def motion_torques(free: SpatialSystem, maps: HandMaps | PairMaps, u: np.ndarray, x: np.ndarray,
                   wrenches: np.ndarray, arms: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """(tau (n, nv), qd, qdd) of the motion s'' = u, s'^2 = x by inverse dynamics of the joint
    motion itself (one batched rnea of the arms alone at (q, q', q'')) plus J^T of the given
    hand wrenches (n, 12): not the planner's affine map."""
    sd = np.sqrt(np.maximum(x, 0.0))[:, None]
    qd = maps.q_s * sd
    qdd = maps.q_s * u[:, None] + maps.q_ss * x[:, None]
    tau = rnea_batch(free, maps.q, qd, qdd)
    for h, arm in enumerate(arms):
        tau = tau + np.einsum("niv,ni->nv", maps.jac[arm], wrenches[:, 6 * h:6 * h + 6])
    return tau, qd, qdd


def object_balance(system: Any, pose: PoseSamples, u: np.ndarray, x: np.ndarray,
                   wrenches: np.ndarray) -> np.ndarray:
    """Residual (n, 6) of the object's Newton-Euler: the sum of the hand wrenches (moved to the
    centre, world axes) minus m a + m g e_z and I w' + w' x I w' (zero when balanced)."""
    need = object_wrench_terms(system, pose)
    want = need[:, :, 0] * u[:, None] + need[:, :, 1] * x[:, None] + need[:, :, 2]
    total = np.zeros_like(want)
    for h, arm in enumerate(system.arms):
        L = centre_to_hand(system, arm, pose)
        total += np.linalg.solve(L, wrenches[:, 6 * h:6 * h + 6, None])[..., 0]
    return total - want


# The fine check's minimax LPs stop within this relative gap: any y near the smallest ratio is
# a valid internal wrench, and the check judges the y it returns, not the optimum.
CHECK_GAP = 1e-6


def internal_wrench(system: SpatialSystem, maps: PairMaps, bounds: Bounds, u: np.ndarray,
                    x: np.ndarray, solver: LPSolver) -> np.ndarray:
    """At each sample of `maps`, the internal wrench y (n, 6) with the smallest largest
    |row| / bound of every bound at s'' = u, s'^2 = x: one small LP per sample (minimise t,
    -t <= rows <= t), by the compiled dual simplex, each answer certified optimal, and in one
    ProxSuite batch where it cannot certify (minimax_kernel.minimax_certified)."""
    pd = dynamics_of(system, maps, bounds)
    # rows without y (joint speeds and accelerations) are the same for every y: left out
    with_y = np.any(pd.P[:, :, 2:] != 0.0, axis=(0, 2))
    Cp = pd.P[:, with_y] / pd.hi[None, with_y, None]
    up = 1.0 - pd.p0[:, with_y] / pd.hi[None, with_y]
    _, y, _ = minimax_certified(Cp, up, np.stack([u, x], axis=1), solver, CHECK_GAP)
    return y


class Profile(Protocol):
    """A phase-plane profile: x = s'^2 on the grid s, u = s'' per segment."""

    @property
    def s(self) -> np.ndarray: ...
    @property
    def x(self) -> np.ndarray: ...
    @property
    def u(self) -> np.ndarray: ...


def pair_fine_check(system: SpatialSystem, path: ObjectPath, bounds: Bounds, profile: Profile,
                    fine: int, free: SpatialSystem, solver: LPSolver
                    ) -> tuple[np.ndarray, list[str]]:
    """(the largest |value| / bound per segment and bound (N, r), the bounds' names) of the true
    bounds at `fine` + 1 samples per segment of the profile (x on the grid s, u per segment:
    a planner's PhaseProfile or a SpatialPlan).

    The internal wrench y is the smallest-ratio one (internal_wrench), solved at both ends of
    every segment with the segment's u, and interpolated linearly in s between them; at the
    fine samples where that y breaks a bound it is solved there too, and the samples are
    judged with it. So a bound is reported broken only where no y meets it (the planners `ni`,
    `toppra` and `copp` give no y of their own, and the check must not blame a y of its own
    choosing); the LPs at the ends alone cost 2 per segment instead of `fine` + 1.
    Torques by inverse dynamics of the motion itself (rnea of the arms at (q, q', q'')) plus
    J^T of the hand wrenches (motion_torques), not the rows' affine map."""
    s, x, u = profile.s, profile.x, profile.u
    theta = np.linspace(0.0, 1.0, fine + 1)
    n_seg = u.size
    seg = np.repeat(np.arange(n_seg), fine + 1)
    s_f = np.clip(s[seg] + np.tile(theta, n_seg) * (s[seg + 1] - s[seg]), s[0], s[-1])
    x_f = np.maximum(x[seg] + 2.0 * u[seg] * (s_f - s[seg]), 0.0)
    u_f = u[seg]
    # the torque map (three rnea passes) only where internal_wrench needs the rows
    maps = hand_maps(system, path, s_f, free)
    ends = np.concatenate([np.arange(n_seg) * (fine + 1), np.arange(n_seg) * (fine + 1) + fine])
    y_ends = internal_wrench(system, with_torques(system, free, _take(maps, ends)), bounds,
                             u_f[ends], x_f[ends], solver)
    y_a, y_b = y_ends[:n_seg], y_ends[n_seg:]
    w = np.tile(theta, n_seg)[:, None]
    y = (1.0 - w) * y_a[seg] + w * y_b[seg]
    items = bounds.items(system.name, system.actuator_names, system.arms)

    def judge(idx: np.ndarray, y_idx: np.ndarray) -> np.ndarray:
        m = _take(maps, idx)
        wrenches = hand_wrenches(m, u_f[idx], x_f[idx], y_idx)
        tau, qd, qdd = motion_torques(free, m, u_f[idx], x_f[idx], wrenches, system.arms)
        motion = CheckSamples(tau=tau, motor_speed=qd, grip=wrenches, bar_angle=None,
                              hands=system.arms, joint_qd=qd, joint_qdd=qdd)
        return np.hstack([b.ratios(motion) for b in items])

    all_idx = np.arange(s_f.size)
    ratios = judge(all_idx, y)
    bad = np.flatnonzero(ratios.max(axis=1) > 1.0 + CHECK_TOL)
    if bad.size:
        y_bad = internal_wrench(system, with_torques(system, free, _take(maps, bad)), bounds,
                                u_f[bad], x_f[bad], solver)
        ratios[bad] = judge(bad, y_bad)  # the smallest largest ratio any y gives there
    names = [n for b in items for n in b.check_names(system.arms)]
    return ratios.reshape(n_seg, fine + 1, -1).max(axis=1), names


def _take(maps: HandMaps, idx: np.ndarray) -> HandMaps:
    """The maps at a subset of their samples."""
    p = maps.pose
    pose = PoseSamples(s=p.s[idx], p=p.p[idx], p_s=p.p_s[idx], p_ss=p.p_ss[idx], R=p.R[idx],
                       w=p.w[idx], w_s=p.w_s[idx])
    return HandMaps(H=maps.H[idx], h0=maps.h0[idx], q=maps.q[idx], q_s=maps.q_s[idx],
                    q_ss=maps.q_ss[idx], jac={a: j[idx] for a, j in maps.jac.items()}, pose=pose)


def rest_ratio(system: SpatialSystem, path: ObjectPath, bounds: Bounds, s: np.ndarray) -> float:
    """The largest |value| / bound of the pair holding the object at rest (s' = s'' = 0) at
    the poses s of the path, each with its best internal wrench (pair_fine_check on a motion
    at rest, its samples the poses and the segments' midpoints).

    Args:
        system: the pair at its payload; path: the object path; bounds: the true bounds;
            s: (n >= 2,) increasing poses of the path.

    Returns:
        The worst ratio (<= 1: every pose can be held).
    """
    s = np.asarray(s, dtype=float)
    rest = PhaseProfile("rest", s, np.zeros_like(s), np.zeros(s.size - 1))
    ratios, _ = pair_fine_check(system, path, bounds, rest, 1, arms_only(system), LPSolver())
    return float(ratios.max())

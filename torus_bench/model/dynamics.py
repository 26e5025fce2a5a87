"""Dynamics of the arms and of the closed chain, from Pinocchio.

The pair is a tree of 5 joints (left theta, phi, psi with the bar as the left arm's third link;
right theta, phi) closed by one planar point constraint: the bar's right end meets the right
wrist point. Its equations of motion are

    M(q) a + h(q, v) = B tau + J(q)^T lam,      J(q) a + Jdot(q, v) v = 0,

with tau the 6 motor torques and lam (2,) the force the right hand puts on the bar (world x, z).
The right hand's grip wrench is (lam, tau_right_psi); the left hand's follows from the bar's
Newton-Euler equations. Planar quantities use world x (index 0) and z (index 2); angles are
counter-clockwise seen with x right and z up, i.e. about -y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.model.frames import RevoluteTree, frame_points_and_jacobians
from torus_bench.model.system import LOOP_SITES, ModelValue, System

PLANAR_LINEAR = (0, 2)  # rows of a world 3-vector that live in the x-z plane


@dataclass(frozen=True)
class ChainTerms:
    """M [kg m^2], h = C v + g [N m], loop Jacobian J (m x nv) and drift Jdot v (m,) [m/s^2]."""

    M: np.ndarray
    h: np.ndarray
    J: np.ndarray
    drift: np.ndarray


def _frame_ids(system: System) -> dict[str, int]:
    cache = getattr(system, "_frame_ids", None)
    if cache is None:
        model = system.pin_model
        cache = {f.name: i for i, f in enumerate(model.frames)}
        # a constant of the model, kept on the System, which declares no attribute for it
        system._frame_ids = cache  # type: ignore[attr-defined]
    return cache


def frame_id(system: System, name: str) -> int:
    return _frame_ids(system)[name]


def n_loop_rows(system: System) -> int:
    return 2 if system.name == "pair" else 0


def _cache(system: System) -> dict:
    """Per-system constants for the hot path (index arrays, frame ids), built once."""
    cache = getattr(system, "_dyn_cache", None)
    if cache is None:
        n = system.nv
        lower = np.ravel_multi_index(np.tril_indices(n, -1), (n, n))
        upper = np.ravel_multi_index(np.tril_indices(n, -1)[::-1], (n, n))
        ids = tuple(frame_id(system, s) for s in LOOP_SITES) if system.name == "pair" else ()
        cache = {"lower": lower, "upper": upper, "loop_ids": ids, "zero_v": np.zeros(n)}
        system._dyn_cache = cache  # type: ignore[attr-defined]  # as _frame_ids
    return cache


def chain_terms(system: System, q: np.ndarray, v: np.ndarray) -> ChainTerms:
    """One evaluation of M, h, J and drift (for a single arm J and drift are empty).

    computeAllTerms gives M, h and the joint Jacobians in one pass; the loop rows then need
    only the two frame Jacobians and a second-order kinematics pass at zero acceleration.
    """
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    c = _cache(system)
    pin.computeAllTerms(model, data, q, v)
    M = data.M.copy()
    flat = M.reshape(-1)
    flat[c["lower"]] = flat[c["upper"]]  # crba fills the upper triangle only
    h = data.nle.copy()
    if system.name != "pair":
        return ChainTerms(M, h, np.zeros((0, system.nv)), np.zeros(0))
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    a, b = c["loop_ids"]
    J = pin.getFrameJacobian(model, data, a, rf) - pin.getFrameJacobian(model, data, b, rf)
    pin.forwardKinematics(model, data, q, v, c["zero_v"])
    acc = (pin.getFrameClassicalAcceleration(model, data, a, rf).linear
           - pin.getFrameClassicalAcceleration(model, data, b, rf).linear)
    return ChainTerms(M, h, J[0:3:2], acc[0:3:2])


def _pool(system: ModelValue):  # noqa: ANN202 (a pinocchio.ModelPool)
    """Pinocchio's ModelPool for batched calls: this thread's own (a pool holds Data, scratch
    that two threads must not share), made once per system and thread."""
    import pinocchio as pin

    pool = getattr(system.scratch, "pin_pool", None)
    if pool is None:
        pool = system.scratch.pin_pool = pin.ModelPool(system.pin_model, 1)
    return pool


def rnea_batch(system: ModelValue, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Inverse dynamics M a + C v + g at n samples (rows of q, v, a: (n, nv)) in one call of
    Pinocchio's rneaInParallel (one thread: sweeps run processes side by side); (n, nv)."""
    import pinocchio as pin

    out = pin.rneaInParallel(1, _pool(system), np.asfortranarray(q.T), np.asfortranarray(v.T),
                             np.asfortranarray(a.T))
    return np.ascontiguousarray(out.T)


def loop_jacobians(system: System, q: np.ndarray) -> np.ndarray:
    """d(loop_residual)/dq at n samples (n, 2, nv): batched forward kinematics of the revolute
    tree (model/frames.py), Pinocchio's per-sample frame Jacobians for other joint types."""
    ids = tuple(frame_id(system, s) for s in LOOP_SITES)
    try:
        tree = getattr(system, "_revolute_tree", None) or RevoluteTree.of(system.pin_model)
    except NotImplementedError:
        return np.stack([loop_jacobian(system, qj) for qj in q])
    system._revolute_tree = tree  # type: ignore[attr-defined]  # as _frame_ids
    _, jac = frame_points_and_jacobians(system.pin_model, tree, q, ids)
    return (jac[:, 0] - jac[:, 1])[:, PLANAR_LINEAR, :]


def loop_residual(system: System, q: np.ndarray) -> np.ndarray:
    """Bar right end minus right wrist point, (x, z) [m]; zero when the loop is closed."""
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    pin.framesForwardKinematics(model, data, q)
    a, b = (frame_id(system, s) for s in LOOP_SITES)
    return (data.oMf[a].translation - data.oMf[b].translation)[list(PLANAR_LINEAR)]


def loop_jacobian(system: System, q: np.ndarray) -> np.ndarray:
    """d(loop_residual)/dq (2 x nv)."""
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    pin.computeJointJacobians(model, data, q)
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    a, b = (frame_id(system, s) for s in LOOP_SITES)
    Ja = pin.getFrameJacobian(model, data, a, rf)
    Jb = pin.getFrameJacobian(model, data, b, rf)
    return (Ja - Jb)[list(PLANAR_LINEAR)]


def loop_drift(system: System, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Jdot(q, v) v (2,): the loop's acceleration at zero joint acceleration [m/s^2]."""
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    pin.forwardKinematics(model, data, q, v, np.zeros(system.nv))
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    a, b = (frame_id(system, s) for s in LOOP_SITES)
    acc = (pin.getFrameClassicalAcceleration(model, data, a, rf).linear
           - pin.getFrameClassicalAcceleration(model, data, b, rf).linear)
    return acc[list(PLANAR_LINEAR)]


def bar_motion(
    system: System, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> tuple[np.ndarray, float, np.ndarray, float]:
    """Bar centre position (x, z) [m], angle alpha [rad], centre acceleration (x, z) [m/s^2]
    and angular acceleration [rad/s^2], alpha being the direction from its left to right end."""
    import pinocchio as pin

    model, data = system.pin_model, system.pin_data
    pin.forwardKinematics(model, data, q, v, a)
    fid = frame_id(system, "bar_center")
    pin.updateFramePlacement(model, data, fid)
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    acc = pin.getFrameClassicalAcceleration(model, data, fid, rf)
    oMf = data.oMf[fid]
    axis = oMf.rotation[:, 0]  # bar body x axis: from the holding hand along the bar
    alpha = float(np.arctan2(axis[2], axis[0]))
    if system.name == "right":
        alpha -= np.pi  # the right hand holds the right end: its x axis points along alpha + pi
    centre = oMf.translation[list(PLANAR_LINEAR)]
    return centre, alpha, acc.linear[list(PLANAR_LINEAR)], float(-acc.angular[1])


def bar_grip_wrenches(
    mass: float, inertia: float, gravity: float, length: float,
    alpha: np.ndarray, a_com: np.ndarray, alpha_dd: np.ndarray,
    held_by: tuple[str, ...], right_wrench: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Grip wrenches (fx [N], fz [N], moment [N m]) each hand exerts on the bar, world axes,
    the moment taken about that hand's grip point (its bar end). Vectorised over samples.

    Newton-Euler of the bar: F_L + F_R = m (a_c - g),  sum of moments about the centre = I alpha''.
    With one hand, that hand carries everything; with two, the right hand's wrench is given.
    """
    alpha = np.asarray(alpha, dtype=float)
    a_com = np.asarray(a_com, dtype=float)
    alpha_dd = np.asarray(alpha_dd, dtype=float)
    e = np.stack([np.cos(alpha), np.sin(alpha)], axis=-1) * (0.5 * length)
    force = mass * (a_com - np.array([0.0, -gravity]))
    moment = inertia * alpha_dd

    def wrench_at(r: np.ndarray, f: np.ndarray, m_total: np.ndarray) -> np.ndarray:
        # a wrench (f, m) at offset r from the centre contributes m + r x f about the centre
        return np.concatenate([f, (m_total - (r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0]))[..., None]],
                              axis=-1)

    if len(held_by) == 1:
        r = -e if held_by[0] == "left" else e
        return {held_by[0]: wrench_at(r, force, moment)}
    if right_wrench is None:
        raise ValueError("two hands: the right hand's wrench is needed to split the load")
    wr = np.asarray(right_wrench, dtype=float)
    f_r = wr[..., :2]
    m_r_centre = wr[..., 2] + (e[..., 0] * f_r[..., 1] - e[..., 1] * f_r[..., 0])
    return {"left": wrench_at(-e, force - f_r, moment - m_r_centre), "right": wr.copy()}


@dataclass(frozen=True)
class InverseDynamics:
    """All (tau, lam) with B tau + J^T lam = M a + h at one state: w = w0 + N y.

    `w0` is the minimum-norm solution (p + m,), `N` an orthonormal null-space basis
    ((p + m) x k, k = 0 for a single arm, 3 for the pair) and `residual` the equation's
    residual at w0 [N m].
    """

    rhs: np.ndarray
    A: np.ndarray
    w0: np.ndarray
    N: np.ndarray
    residual: float
    n_actuators: int

    def torques(self, y: np.ndarray | None = None) -> np.ndarray:
        return self.solution(y)[: self.n_actuators]

    def loop_force(self, y: np.ndarray | None = None) -> np.ndarray:
        return self.solution(y)[self.n_actuators:]

    def solution(self, y: np.ndarray | None = None) -> np.ndarray:
        if y is None or self.N.shape[1] == 0:
            return self.w0.copy()
        return self.w0 + self.N @ np.asarray(y, dtype=float)


def actuation_and_loop(system: System, q: np.ndarray) -> np.ndarray:
    """A = [B, J^T] (nv x (p + m)): generalised force of the motors and of the loop force."""
    if system.name != "pair":
        return system.B.copy()
    return np.hstack([system.B, loop_jacobian(system, q).T])


def inverse_dynamics(system: System, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> InverseDynamics:
    """Constrained inverse dynamics: every (tau, lam) that produces acceleration a.

    For the pair, (q, v, a) must be consistent with the loop (use `loop_residual` to check).
    """
    import pinocchio as pin

    rhs = pin.rnea(system.pin_model, system.pin_data, q, v, a).copy()
    A = actuation_and_loop(system, q)
    U, S, Vt = np.linalg.svd(A)
    rank = int(np.sum(S > S[0] * 1e-12))
    w0 = Vt[:rank].T @ ((U[:, :rank].T @ rhs) / S[:rank])
    N = Vt[rank:].T
    residual = float(np.linalg.norm(A @ w0 - rhs))
    return InverseDynamics(rhs, A, w0, N, residual, system.n_actuators)


def grip_wrenches(
    system: System, q: np.ndarray, v: np.ndarray, a: np.ndarray, w: np.ndarray
) -> dict[str, np.ndarray]:
    """Each hand's wrench on the bar (fx, fz, moment about its grip point; world axes) for the
    motion (q, v, a) produced by w = (tau, lam)."""
    _, alpha, a_com, alpha_dd = bar_motion(system, q, v, a)
    m = system.payload
    inertia = m * system.bar.length**2 / 12.0
    right = None
    if system.name == "pair":
        k = system.actuator_index("right_psi")
        right = np.array([w[system.n_actuators], w[system.n_actuators + 1], w[k]])
    return bar_grip_wrenches(m, inertia, system.gravity, system.bar.length, np.array(alpha),
                             a_com, np.array(alpha_dd), system.arms, right)


def forward_dynamics(
    system: System, q: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Our constrained forward dynamics (KKT solve): acceleration a and loop force lam."""
    terms = chain_terms(system, q, v)
    rhs = system.B @ np.asarray(tau, dtype=float) - terms.h
    m = terms.J.shape[0]
    if m == 0:
        return np.linalg.solve(terms.M, rhs), np.zeros(0)
    K = np.block([[terms.M, -terms.J.T], [terms.J, np.zeros((m, m))]])
    sol = np.linalg.solve(K, np.concatenate([rhs, -terms.drift]))
    return sol[: system.nv], sol[system.nv:]

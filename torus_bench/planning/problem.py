"""The time-optimal problem along a path, in the form every planner shares.

Along a path q(s), with u = s'' and x = s'^2, the equations of motion are linear in (u, x):

    B tau + J^T lam = a(s) u + b(s) x + c(s),   a = M q_s,  b = M q_ss + C(q, q_s) q_s,  c = g(q)

(the paper's equation 8). With w = (tau, lam) and A = [B, J^T], every solution is
w = A^+ (a u + b x + c) + N y, y in R^k free (k = 0 for an arm, 3 for the pair: 8 unknowns,
5 equations). So at each sample s_j the torques, the loop force and both hands' grip wrenches
are affine in z = (u, x, y), and the bounds are rows  -hi <= P_j z + p0_j <= hi.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.dynamics import bar_grip_wrenches, loop_jacobians, rnea_batch
from torus_bench.model.path_dynamics import revolute_dynamics
from torus_bench.model.system import System
from torus_bench.paths.path import WorkpiecePath, arm_joints
from torus_bench.planning.bounds import Bounds, MotorTorques, PathTerms
from torus_bench.planning.limits import TANGENT_CAP, joint_samples

WRENCH_COMPONENTS = ("fx", "fz", "m")


@dataclass(frozen=True)
class PathDynamics:
    """Everything affine in z = (u, x, y) at samples s (n,).

    tau = T z + t0 (n, p, 2+k); grip = G z + g0 (n, 3 h, 2+k), components (fx, fz, m) per hand
    in `hands` order, world axes, moment about the grip point; loop force lam = Lf z + lf0.
    Bounded rows: P z + p0 in [-hi, hi], named by `row_names`: the first `n_motor_rows` are the
    motors' (p for peak motors, 2 p tangent cuts for `linear`, at tangent points `tangent_x`),
    then the grip model's rows (planning/grip.py: a row lo <= v <= up enters centred,
    p0 = v0 - (lo + up)/2), then the joint speed and acceleration rows.
    motor_s (n, p) = B^T q_s: each motor's speed per unit s'. x_start, x_end: s'^2 at the ends.
    q, q_s, q_ss are the system's generalised coordinates (n, nv); `arm_q` holds each arm's
    3 joint angles (theta, phi, psi) and derivatives. X, X_s, X_ss: workpiece pose (n, 3).
    """

    system: str
    s: np.ndarray
    k: int
    T: np.ndarray
    t0: np.ndarray
    G: np.ndarray
    g0: np.ndarray
    Lf: np.ndarray
    lf0: np.ndarray
    P: np.ndarray
    p0: np.ndarray
    hi: np.ndarray
    row_names: tuple[str, ...]
    actuators: tuple[str, ...]
    hands: tuple[str, ...]
    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray
    arm_q: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    X: np.ndarray
    X_s: np.ndarray
    X_ss: np.ndarray
    A: np.ndarray  # (n, nv, p + m): [B, J^T]
    rhs: np.ndarray  # (n, nv, 3): columns a, b, c
    motor_s: np.ndarray | None = None
    n_motor_rows: int | None = None
    tangent_x: np.ndarray | None = None
    x_start: float = 0.0
    x_end: float = 0.0
    # how the exact (u, x) polygons of k > 0 are made (planning.projection.polygons): "circuits"
    # (the circuit enumeration, the planar pair) or "support" (support-function LPs,
    # planning.projection_lp: k = 6 with ~50 rows, where the circuits do not scale)
    projection: str = "circuits"
    # the polygons (projection.Polygons) when made already: every planner then takes these
    polygons: Any = None

    @property
    def n(self) -> int:
        return int(self.s.size)

    @property
    def n_rows(self) -> int:
        return int(self.hi.size)

    def torques(self, z: np.ndarray) -> np.ndarray:
        return np.einsum("npk,nk->np", self.T, z) + self.t0

    def grips(self, z: np.ndarray) -> np.ndarray:
        return np.einsum("nrk,nk->nr", self.G, z) + self.g0

    def ratios(self, z: np.ndarray) -> np.ndarray:
        """|row| / bound for every bounded row at every sample (n, r)."""
        return np.abs(np.einsum("nrk,nk->nr", self.P, z) + self.p0) / self.hi


def _joint_samples(system: System, path: WorkpiecePath, s: np.ndarray,
                   elbow: dict[str, int] | None):
    elbow = elbow or {}
    arm_q = {}
    for arm in system.arms:
        samples = arm_joints(path, arm, s, elbow.get(arm))
        arm_q[arm] = (samples.q, samples.q_s, samples.q_ss)
    if system.name == "pair":
        parts = [np.hstack([arm_q["left"][i], arm_q["right"][i][:, :2]]) for i in range(3)]
    else:
        parts = list(arm_q[system.arms[0]])
    return parts[0], parts[1], parts[2], arm_q


def rhs_terms(system: Any, q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray) -> np.ndarray:
    """The rhs columns (a, b, c) (n, nv, 3) of tau = a u + b x + c along q(s), for any system
    value with a Pinocchio model (planar or URDF): three batched calls (c = g,
    a = M q_s = rnea(q, 0, q_s) - g, b = rnea(q, q_s, q_ss) - g)."""
    n, nv = q.shape
    zero = np.zeros_like(q)
    g = rnea_batch(system, q, zero, zero)
    rhs = np.empty((n, nv, 3))
    rhs[:, :, 2] = g
    rhs[:, :, 0] = rnea_batch(system, q, zero, q_s) - g
    rhs[:, :, 1] = rnea_batch(system, q, q_s, q_ss) - g
    return rhs


def path_coefficients(system: Any, q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray) -> np.ndarray:
    """rhs_terms (a, b, c) (n, nv, 3) by one compiled RNEA pass where every joint is revolute
    (model/path_dynamics.py: the three right-hand sides share the joint placements; 0.8 ms
    instead of 3.6 ms on one Panda at N = 1000), by rhs_terms otherwise. The same numbers to
    round-off (~1e-15 relative), not bit for bit."""
    dyn = revolute_dynamics(system)
    return rhs_terms(system, q, q_s, q_ss) if dyn is None else dyn.coefficients(q, q_s, q_ss)


def _rnea_terms(system: System, q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """rhs columns (a, b, c) per sample (rhs_terms), and A = [B, J^T] (for the pair with the
    loop Jacobians of all samples at once)."""
    return rhs_terms(system, q, q_s, q_ss), _actuation(system, q)


def _actuation(system: System, q: np.ndarray) -> np.ndarray:
    """A = [B, J^T] (n, nv, p + m) at samples q: the generalised forces of the motors and, for
    the pair, of the loop force."""
    n, nv = q.shape
    pair = system.name == "pair"
    A = np.empty((n, nv, system.n_actuators + (2 if pair else 0)))
    A[:, :, : system.n_actuators] = system.B
    if pair:
        A[:, :, system.n_actuators:] = np.transpose(loop_jacobians(system, q), (0, 2, 1))
    return A


RANK_TOL = 1e-9  # A = [B, J^T] loses rank where sigma_min < RANK_TOL sigma_max


def _solutions(A: np.ndarray, rhs: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-norm solutions W = A^+ rhs (n, nw, 3) and an orthonormal null-space basis N
    (n, nw, nw - nv) of A (n, nv, nw), full row rank (else LimitError). A constant A (an arm:
    A = B) is decomposed once; otherwise by batched QR, A^T = Q R: A^+ = Q1 R1^-T, N = Q2
    (a fraction of a batched SVD's cost). sigma_min / sigma_max of R1 lies within a factor nv
    of 1 / (|R1|_F |R1^-1|_F): samples below RANK_TOL by that estimate get the exact SVD."""
    n, nv, nw = A.shape
    if nw < nv:
        raise LimitError(f"{nw} actuation columns cannot produce {nv} joint accelerations")
    if np.array_equal(A, np.broadcast_to(A[0], A.shape)):
        U, S, Vt = np.linalg.svd(A[0])
        if S[-1] < RANK_TOL * S[0]:
            raise LimitError("the actuation matrix loses rank (a joint without a motor)")
        pinv = Vt[:nv].T @ (U.T / S[:, None])
        return pinv @ rhs, np.broadcast_to(Vt[nv:].T, (n, nw, nw - nv)).copy()
    Q, R = np.linalg.qr(np.transpose(A, (0, 2, 1)), mode="complete")
    R1 = R[:, :nv, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = np.linalg.inv(R1)
        est = 1.0 / (np.linalg.norm(R1, axis=(1, 2)) * np.linalg.norm(inv, axis=(1, 2)))
    suspect = ~(est >= RANK_TOL)
    if suspect.any():
        S = np.linalg.svd(A[suspect], compute_uv=False)
        ratio = S[:, -1] / S[:, 0]
        if np.any(~(ratio >= RANK_TOL)):
            j = int(np.flatnonzero(suspect)[np.argmin(np.nan_to_num(ratio, nan=-1.0))])
            raise LimitError(f"actuation loses rank at s = {s[j]:.4g} (loop Jacobian singular)")
    W = Q[:, :, :nv] @ (np.transpose(inv, (0, 2, 1)) @ rhs)  # matmul: einsum is 10x slower here
    return W, Q[:, :, nv:]


def path_dynamics(system: System, path: WorkpiecePath, s: np.ndarray, bounds: Bounds,
                  elbow: dict[str, int] | None = None, tangent_x: np.ndarray | None = None
                  ) -> PathDynamics:
    """The affine maps and bounded rows at samples s of `path` for `system` at its payload;
    `tangent_x` (n,): tangent points of the linear motor envelope's cuts (see with_tangents)."""
    s = path.check_s(s)
    p = system.n_actuators
    X, X_s, X_ss = path.evaluate(s)
    q, q_s, q_ss, arm_q = _joint_samples(system, path, s, elbow)
    rhs, A = _rnea_terms(system, q, q_s, q_ss)
    W, N = _solutions(A, rhs, s)
    k = A.shape[2] - A.shape[1]  # free internal-force coordinates (A has full row rank)
    coef = np.concatenate([W[:, :, :2], N], axis=2)  # (n, nw, 2 + k): w = coef z + W[..., 2]
    w0 = W[:, :, 2]
    T, t0 = coef[:, :p], w0[:, :p]
    Lf, lf0 = coef[:, p:], w0[:, p:]
    G, g0 = _grip_maps(system, X, X_s, X_ss, coef, w0)
    limits = bounds.motion_limits(system.name)
    motor_s = q_s @ system.B
    _, jq_s, jq_ss = joint_samples(arm_q, system.arms)
    terms = PathTerms(T=T, t0=t0, G=G, g0=g0, alpha=X[:, 2], hands=system.arms, joint_q_s=jq_s,
                      joint_q_ss=jq_ss, motor_s=motor_s,
                      tangent_x=None if tangent_x is None else np.asarray(tangent_x, dtype=float))
    items = bounds.items(system.name, system.actuator_names, system.arms)
    blocks = [bound.rows(terms) for bound in items]
    n_motor_rows = sum(len(r.names) for r, bound in zip(blocks, items, strict=True)
                       if isinstance(bound, MotorTorques))
    names = [name for r in blocks for name in r.names]
    return PathDynamics(
        system=system.name, s=s, k=k, T=T, t0=t0, G=G, g0=g0, Lf=Lf, lf0=lf0,
        P=np.concatenate([r.P for r in blocks], axis=1),
        p0=np.concatenate([r.p0 for r in blocks], axis=1),
        hi=np.concatenate([r.hi for r in blocks]).astype(float), row_names=tuple(names),
        actuators=system.actuator_names, hands=system.arms, q=q, q_s=q_s, q_ss=q_ss,
        arm_q=arm_q, X=X, X_s=X_s, X_ss=X_ss, A=A, rhs=rhs, motor_s=motor_s,
        n_motor_rows=n_motor_rows, tangent_x=None if tangent_x is None else np.asarray(tangent_x),
        x_start=limits.start_speed ** 2, x_end=limits.end_speed ** 2,
    )


@dataclass(frozen=True)
class MotionSamples:
    """Inverse dynamics of one given motion along the path, at samples s (n,): joint samples
    (as PathDynamics), the workpiece pose X (n, 3), w = (tau, lam) (n, p + m) and each hand's
    grip wrench `grip` (n, 3 h; fx, fz, m about the grip point, world axes)."""

    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray
    arm_q: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    X: np.ndarray
    w: np.ndarray
    grip: np.ndarray
    n_actuators: int

    @property
    def tau(self) -> np.ndarray:
        return self.w[:, : self.n_actuators]


def motion_dynamics(system: System, path: WorkpiecePath, s: np.ndarray, u: np.ndarray,
                    x: np.ndarray, w_target: np.ndarray | None = None,
                    elbow: dict[str, int] | None = None) -> MotionSamples:
    """The torques (and loop force) that produce the motion s'' = u, s'^2 = x at samples s,
    from inverse dynamics of the joint motion itself (one batched rnea at (q, q', q''), not
    the planner's a u + b x + c): the solution of B tau + J^T lam = rnea closest to `w_target`
    (n, p + m) in the 2-norm (None: the minimum-norm one; an arm's is unique). This is the
    fine-grid check's independent evaluation."""
    s = path.check_s(s)
    X, X_s, X_ss = path.evaluate(s)
    q, q_s, q_ss, arm_q = _joint_samples(system, path, s, elbow)
    sd = np.sqrt(np.maximum(x, 0.0))[:, None]
    rhs = rnea_batch(system, q, q_s * sd, q_s * u[:, None] + q_ss * x[:, None])
    p = system.n_actuators
    if system.name == "pair":
        A = _actuation(system, q)
        target = np.zeros((s.size, A.shape[2])) if w_target is None else np.asarray(w_target, float)
        # w = target + A^T (A A^T)^-1 (rhs - A target): the closest solution to the target
        res = rhs - np.einsum("nvw,nw->nv", A, target)
        try:
            y = np.linalg.solve(A @ np.transpose(A, (0, 2, 1)), res[..., None])[..., 0]
        except np.linalg.LinAlgError as exc:
            raise LimitError("actuation loses rank along the motion (loop Jacobian singular)") from exc
        w = target + np.einsum("nvw,nv->nw", A, y)
        right = np.stack([w[:, p], w[:, p + 1], w[:, system.actuator_index("right_psi")]], axis=1)
    else:
        w = np.linalg.solve(system.B, rhs.T).T
        right = None
    m = system.payload
    a_com = X_s[:, :2] * u[:, None] + X_ss[:, :2] * x[:, None]
    alpha_dd = X_s[:, 2] * u + X_ss[:, 2] * x
    out = bar_grip_wrenches(m, m * system.bar.length**2 / 12.0, system.gravity, system.bar.length,
                            X[:, 2], a_com, alpha_dd, system.arms, right)
    grip = np.concatenate([out[h] for h in system.arms], axis=1)
    return MotionSamples(q, q_s, q_ss, arm_q, X, w, grip, p)


def with_tangents(pd: PathDynamics, bounds: Bounds, x0: np.ndarray,
                  cap: float | np.ndarray = TANGENT_CAP) -> PathDynamics:
    """The same problem with the linear motor envelope cut at tangent points x0 (n,), clipped
    at `cap` (a number or one per sample) x each motor's no-load s'^2 (limits.tangent_points):
    only the motor rows change (no new dynamics)."""
    limits = bounds.motion_limits(pd.system)
    if not limits.linear or pd.motor_s is None or pd.n_motor_rows is None:
        raise LimitError("tangent points apply to the linear motor model only")
    motor = next(b for b in bounds.items(pd.system, pd.actuators, pd.hands)
                 if isinstance(b, MotorTorques))
    empty = np.zeros((pd.n, 0))
    motors = motor.rows(PathTerms(T=pd.T, t0=pd.t0, G=pd.G, g0=pd.g0, alpha=pd.X[:, 2],
                                  hands=pd.hands, joint_q_s=empty, joint_q_ss=empty,
                                  motor_s=pd.motor_s, tangent_x=np.asarray(x0, dtype=float),
                                  tangent_cap=cap))
    m = pd.n_motor_rows
    return replace(pd, P=np.concatenate([motors.P, pd.P[:, m:]], axis=1),
                   p0=np.concatenate([motors.p0, pd.p0[:, m:]], axis=1),
                   tangent_x=np.asarray(x0, dtype=float).copy())


def _grip_maps(system: System, X: np.ndarray, X_s: np.ndarray, X_ss: np.ndarray,
               coef: np.ndarray, w0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grip wrenches are affine in z: evaluate the bar's Newton-Euler at z = 0 and z = e_j."""
    n, _, nz = coef.shape
    m = system.payload
    inertia = m * system.bar.length**2 / 12.0
    p = system.n_actuators
    pair = system.name == "pair"
    k_psi = system.actuator_index("right_psi") if pair else -1

    def grips(Z: np.ndarray, with_offset: bool) -> np.ndarray:
        """Wrenches (n, b, 3 h) for b values of z at once (rows of Z (b, nz))."""
        u, x = Z[:, 0], Z[:, 1]
        a_com = X_s[:, None, :2] * u[None, :, None] + X_ss[:, None, :2] * x[None, :, None]
        alpha_dd = X_s[:, None, 2] * u[None, :] + X_ss[:, None, 2] * x[None, :]
        w = np.einsum("nwk,bk->nbw", coef, Z) + (w0[:, None, :] if with_offset else 0.0)
        right = np.stack([w[..., p], w[..., p + 1], w[..., k_psi]], axis=-1) if pair else None
        g = system.gravity if with_offset else 0.0
        alpha = np.broadcast_to(X[:, None, 2], alpha_dd.shape)
        out = bar_grip_wrenches(m, inertia, g, system.bar.length, alpha, a_com, alpha_dd,
                                system.arms, right)
        return np.concatenate([out[h] for h in system.arms], axis=-1)

    g0 = grips(np.zeros((1, nz)), True)[:, 0]
    G = np.transpose(grips(np.eye(nz), False), (0, 2, 1))
    return G, g0

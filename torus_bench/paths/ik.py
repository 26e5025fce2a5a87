"""Inverse kinematics of redundant arms along an object path: one continuous joint path per arm.

Each arm must put its object frame (`object` for the first arm, `object@<arm>` for the others:
the hand pose times the grasp) on the object's pose X(s). The redundancy (7 joints, 6 pose
components for a Panda) is resolved by a posture task: along s the joints move as the
differential IK q_s = J^+ V + N k (q_start - q) (J the frame's 6 x n Jacobian, V the object's
twist per unit s, N = I - J^+ J its null-space projector, k POSTURE_GAIN), integrated by a
predictor (second order in the step) and a Newton corrector (minimum-norm steps on SE(3)'s
log, to NEWTON_TOL) at SAMPLES_PER_SEGMENT samples per unit s. Each segment of the path (one
unit of s: there the path is polynomial, q(s) analytic) is then interpolated by a quintic
spline, so q, q_s and q_ss are one spline and its exact derivatives: a planner's grid and a
finer check grid see one and the same joint path. That spline is checked on a grid
CHECK_FACTOR times finer than the samples: pose error, joint ranges and the hand Jacobian's
smallest singular value.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from torus_bench.errors import PathError
from torus_bench.paths.se3 import ObjectPath

SAMPLES_PER_SEGMENT = 100  # dense IK samples per unit of s
CHECK_FACTOR = 10  # the spline's check grid is this many times finer
NEWTON_TOL = 1e-12  # |log6(X^-1 F(q))| at every dense sample [m, rad]
MAX_NEWTON_STEPS = 12
POSTURE_GAIN = 1.0  # [1 / unit of s]: the null space pulls back towards the start posture
POSE_TOL_M = 1e-6  # the spline's pose error allowed on the check grid
POSE_TOL_RAD = 1e-6
# The hand Jacobian's smallest singular value (TCP point, [m] or [m/rad] mixed as Pinocchio
# gives them): below this the arm is called too close to a singularity (joint rates per unit
# of hand speed grow as 1 / sigma_min).
MIN_SIGMA = 0.02
SEEDS = 24  # start configurations tried when no start angles are given (mid-range, then random)
_SEED = 0


@dataclass(frozen=True)
class IKSettings:
    """Tolerances and resolutions of the IK along a path (defaults: the module's constants)."""

    samples_per_segment: int = SAMPLES_PER_SEGMENT
    check_factor: int = CHECK_FACTOR
    posture_gain: float = POSTURE_GAIN
    min_sigma: float = MIN_SIGMA
    pose_tol_m: float = POSE_TOL_M
    pose_tol_rad: float = POSE_TOL_RAD
    limit_margin_rad: float = 0.0  # joints must stay this far inside their ranges


@dataclass(frozen=True)
class ArmJointPath:
    """q(s) of one arm's joints (indices `joints` into the system's q) along an object path, a
    C^2 spline with exact derivatives, and what its check on the fine grid measured."""

    arm: str
    joints: tuple[int, ...]
    joint_names: tuple[str, ...]
    s_start: float
    s_end: float
    spline: BSpline
    max_position_error_m: float  # spline pose error on the check grid
    max_rotation_error_rad: float
    max_twist_error: float  # |J q_s - V| on the check grid [m or rad per unit s]
    min_sigma: float  # smallest singular value of the hand Jacobian, and where
    s_min_sigma: float
    min_limit_margin_rad: float  # closest approach to a joint limit, which joint, where
    limit_joint: str
    s_limit_margin: float
    dense_samples: int
    check_samples: int

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q_s, q_ss (n, arm joints) at s (n,) in [s_start, s_end] (not checked here)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self.spline(s), self.spline(s, 1), self.spline(s, 2)


class _Arm:
    """One arm's frame, joints and Pinocchio scratch for the solver."""

    def __init__(self, system: Any, arm: str) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = system.pin_model
        self.data = self.model.createData()  # own scratch: no other caller shares it
        self.arm = arm
        self.cols = np.array(system.arm_joints[arm])
        self.names = tuple(system.joint_names[i] for i in self.cols)
        self.frame = self.model.getFrameId(system.object_frame(arm))
        self.hand = self.model.getFrameId(system.hand_frame(arm))
        lower, upper = system.position_limits
        self.lower, self.upper = lower[self.cols], upper[self.cols]
        self.q = pin.neutral(self.model)

    def full(self, qa: np.ndarray) -> np.ndarray:
        self.q[self.cols] = qa
        return self.q

    def error(self, qa: np.ndarray, target: Any) -> tuple[np.ndarray, Any]:
        """log6(X^-1 F(q)) (local frame, (v, w)) and X^-1 F(q)."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, self.full(qa))
        rel = target.actInv(pin.updateFramePlacement(self.model, self.data, self.frame))
        return pin.log6(rel).vector, rel

    def newton_matrix(self, qa: np.ndarray, rel: Any) -> np.ndarray:
        pin = self.pin
        jac = pin.computeFrameJacobian(self.model, self.data, self.full(qa), self.frame,
                                       pin.ReferenceFrame.LOCAL)[:, self.cols]
        return pin.Jlog6(rel) @ jac

    def jacobian(self, qa: np.ndarray, frame: int) -> np.ndarray:
        pin = self.pin
        return pin.computeFrameJacobian(self.model, self.data, self.full(qa), frame,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, self.cols]

    def drift(self, qa: np.ndarray, qa_s: np.ndarray) -> np.ndarray:
        """J_s q_s: the frame's classical acceleration at q_ss = 0 (world-aligned)."""
        pin = self.pin
        v = np.zeros(self.model.nv)
        v[self.cols] = qa_s
        pin.forwardKinematics(self.model, self.data, self.full(qa), v, np.zeros(self.model.nv))
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame,
                                                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return acc.vector

    def newton(self, qa: np.ndarray, target: Any, steps: int = MAX_NEWTON_STEPS
               ) -> tuple[np.ndarray, float]:
        """Minimum-norm Newton steps to |log6| <= NEWTON_TOL; (q, final error norm)."""
        err, rel = self.error(qa, target)
        for _ in range(steps):
            if np.linalg.norm(err) <= NEWTON_TOL:
                break
            qa = qa - np.linalg.lstsq(self.newton_matrix(qa, rel), err, rcond=None)[0]
            err, rel = self.error(qa, target)
        return qa, float(np.linalg.norm(err))

    def solve_from(self, seed: np.ndarray, target: Any) -> tuple[np.ndarray, float]:
        """Damped least squares from `seed` inside the joint ranges, then Newton."""
        qa = seed.copy()
        for _ in range(200):
            err, rel = self.error(qa, target)
            n = float(np.linalg.norm(err))
            if n < 1e-4:
                break
            a = self.newton_matrix(qa, rel)
            dq = -a.T @ np.linalg.solve(a @ a.T + (1e-4 + 0.1 * n * n) * np.eye(6), err)
            dq *= min(1.0, 0.3 / max(float(np.abs(dq).max()), 1e-300))  # small steps
            qa = np.clip(qa + dq, self.lower, self.upper)
        return self.newton(qa, target)


def _se3(pin: Any, rot: np.ndarray, p: np.ndarray) -> Any:
    return pin.SE3(np.ascontiguousarray(rot), np.ascontiguousarray(p))


def _start(a: _Arm, path: ObjectPath, target: Any) -> np.ndarray:
    given = path.start.get(a.arm)
    if given is not None:
        if len(given) != len(a.cols):
            raise PathError(f"[start] gives {len(given)} joint angles, the arm has "
                            f"{len(a.cols)} ({', '.join(a.names)})", s=path.s_start, arm=a.arm)
        seeds = [np.asarray(given, dtype=float)]
    else:
        rng = np.random.default_rng(_SEED)
        mid = 0.5 * (a.lower + a.upper)
        seeds = [mid] + [rng.uniform(a.lower, a.upper) for _ in range(SEEDS - 1)]
    best, outside = np.inf, ""
    for seed in seeds:
        q, err = a.solve_from(seed, target)
        if given is None and err <= NEWTON_TOL * 10:
            q, err = _settle(a, q, target)
        if err <= NEWTON_TOL * 10:
            try:
                _check_sample(a, q, path.s_start, 0.0)
            except PathError as exc:
                outside = outside or exc.reason
                continue
            return q
        best = min(best, err)
    how = "from the given [start] angles" if given is not None else f"from {len(seeds)} starts"
    if outside:
        raise PathError(f"the start pose is reached only outside the joint ranges ({how}: "
                        f"{outside})", s=path.s_start, arm=a.arm)
    raise PathError(f"the start pose is unreachable: the IK {how} ends {best:.3g} (m, rad) away "
                    "from it", s=path.s_start, arm=a.arm)


def _settle(a: _Arm, q: np.ndarray, target: Any, steps: int = 100) -> tuple[np.ndarray, float]:
    """Move a start solution along its self-motion (null space) towards the middle of the
    joint ranges, each step Newton-corrected back onto the pose: a start posture away from the
    limits when the file gives none."""
    mid, scale = 0.5 * (a.lower + a.upper), 1.0 / (a.upper - a.lower) ** 2
    err = 0.0
    for _ in range(steps):
        jac = a.jacobian(q, a.frame)
        null = np.eye(len(q)) - np.linalg.pinv(jac) @ jac
        step = null @ (scale * (mid - q)) / scale.max()
        if np.abs(step).max() < 1e-6:
            break
        q, err = a.newton(q + 0.5 * step, target)
        if err > NEWTON_TOL * 10:
            break
    return a.newton(q, target)


def _check_sample(a: _Arm, qa: np.ndarray, s: float, margin: float) -> None:
    low, high = qa - a.lower, a.upper - qa
    bad = np.minimum(low, high) < margin
    if bad.any():
        j = int(np.argmax(bad))
        side, limit = ("lower", a.lower[j]) if low[j] < high[j] else ("upper", a.upper[j])
        raise PathError(f"joint {a.names[j]} reaches its {side} limit ({qa[j]:.6g} rad, limit "
                        f"{limit:.6g} rad)", s=s, arm=a.arm)


def _sigma_min(jacobians: np.ndarray) -> np.ndarray:
    return np.linalg.svd(jacobians, compute_uv=False)[..., -1]


def _march(a: _Arm, path: ObjectPath, s: np.ndarray, settings: IKSettings) -> np.ndarray:
    """Joint samples at the dense grid s, continuous from the start posture."""
    pin = a.pin
    pose = path.evaluate(s)
    targets = [_se3(pin, pose.R[i], pose.p[i]) for i in range(len(s))]
    twist, acc = pose.twist(), pose.acceleration()
    qs = np.empty((len(s), len(a.cols)))
    q = _start(a, path, targets[0])
    posture, pred = q.copy(), q
    for i in range(len(s)):
        q, err = a.newton(pred, targets[i])
        if err > NEWTON_TOL * 10:
            raise PathError(f"unreachable: the IK ends {err:.3g} (m, rad) from the object pose "
                            "(out of reach or through a singularity)", s=float(s[i]), arm=a.arm)
        _check_sample(a, q, float(s[i]), settings.limit_margin_rad)
        sigma = _sigma_min(a.jacobian(q, a.hand))
        if sigma < settings.min_sigma:
            raise PathError(f"too close to a singularity: the hand Jacobian's smallest singular "
                            f"value is {sigma:.4g} < {settings.min_sigma:g}", s=float(s[i]),
                            arm=a.arm)
        qs[i] = q
        if i + 1 < len(s):
            jac = a.jacobian(q, a.frame)
            pinv = np.linalg.pinv(jac)
            null = np.eye(len(q)) - pinv @ jac
            q_s = pinv @ twist[i] + null @ (settings.posture_gain * (posture - q))
            q_ss = pinv @ (acc[i] - a.drift(q, q_s))
            h = s[i + 1] - s[i]
            pred = q + h * q_s + 0.5 * h * h * q_ss
    return qs


def _piecewise_quintic(s: np.ndarray, q: np.ndarray, per_segment: int) -> BSpline:
    """One quintic interpolant per unit of s, joined (knots of multiplicity 6 at the joins:
    the path's own knots, where its higher derivatives jump) into one BSpline."""
    knots, coefs = [], []
    for j in range(0, len(s) - 1, per_segment):
        piece = make_interp_spline(s[j:j + per_segment + 1], q[j:j + per_segment + 1], k=5)
        knots.append(piece.t if not knots else piece.t[6:])
        coefs.append(piece.c)
    return BSpline(np.concatenate(knots), np.concatenate(coefs), 5, extrapolate=False)


def _check_spline(a: _Arm, path: ObjectPath, spline: BSpline, settings: IKSettings,
                  n_dense: int) -> ArmJointPath:
    pin = a.pin
    n_seg = int(round(path.s_end - path.s_start))
    s = np.linspace(path.s_start, path.s_end, n_seg * settings.samples_per_segment
                    * settings.check_factor + 1)
    pose = path.evaluate(s)
    q, q_s = spline(s), spline(s, 1)
    twist = pose.twist()
    pos_err, rot_err, tw_err = np.empty(len(s)), np.empty(len(s)), np.empty(len(s))
    hand_jac = np.empty((len(s), 6, len(a.cols)))
    for i in range(len(s)):
        pin.forwardKinematics(a.model, a.data, a.full(q[i]))
        frame = pin.updateFramePlacement(a.model, a.data, a.frame)
        pos_err[i] = np.linalg.norm(frame.translation - pose.p[i])
        rot_err[i] = np.linalg.norm(pin.log3(pose.R[i].T @ frame.rotation))
        pin.computeJointJacobians(a.model, a.data, a.q)
        jac = pin.getFrameJacobian(a.model, a.data, a.frame,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, a.cols]
        tw_err[i] = np.linalg.norm(jac @ q_s[i] - twist[i])
        hand_jac[i] = pin.getFrameJacobian(a.model, a.data, a.hand,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, a.cols]
    for err, tol, what in ((pos_err, settings.pose_tol_m, "m"),
                           (rot_err, settings.pose_tol_rad, "rad")):
        if err.max() > tol:
            i = int(np.argmax(err))
            raise PathError(f"the joint spline misses the object pose by {err[i]:.3g} {what} "
                            f"(allowed {tol:g}): more samples per segment needed",
                            s=float(s[i]), arm=a.arm)
    margin = np.minimum(q - a.lower, a.upper - q)
    i, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
    if margin[i, j] < settings.limit_margin_rad:
        _check_sample(a, q[i], float(s[i]), settings.limit_margin_rad)
    sigma = _sigma_min(hand_jac)
    k = int(np.argmin(sigma))
    if sigma[k] < settings.min_sigma:
        raise PathError(f"too close to a singularity: the hand Jacobian's smallest singular "
                        f"value is {sigma[k]:.4g} < {settings.min_sigma:g}", s=float(s[k]),
                        arm=a.arm)
    return ArmJointPath(
        arm=a.arm, joints=tuple(int(c) for c in a.cols), joint_names=a.names,
        s_start=path.s_start, s_end=path.s_end, spline=spline,
        max_position_error_m=float(pos_err.max()), max_rotation_error_rad=float(rot_err.max()),
        max_twist_error=float(tw_err.max()), min_sigma=float(sigma[k]), s_min_sigma=float(s[k]),
        min_limit_margin_rad=float(margin[i, j]), limit_joint=a.names[j],
        s_limit_margin=float(s[i]), dense_samples=n_dense, check_samples=len(s),
    )


_CACHE: weakref.WeakKeyDictionary[ObjectPath, dict[tuple[str, str, IKSettings], ArmJointPath]]
_CACHE = weakref.WeakKeyDictionary()
# Threads planning on one path wait for one IK instead of each solving it (same answer).
_LOCK = threading.RLock()


def arm_path(path: ObjectPath, system: Any, arm: str, settings: IKSettings | None = None
             ) -> ArmJointPath:
    """The joint path of `arm` of a SpatialSystem along `path`, checked (cached per path).

    Args:
        path: the object's pose X(s).
        system: a SpatialSystem (model/spatial.py); only its kinematics matter.
        arm: one of system.arms.
        settings: resolutions and tolerances (default IKSettings()).

    Returns:
        ArmJointPath: q(s) as a C^2 quintic spline, with the errors and margins measured.

    Raises:
        PathError (arm, s, reason): the start pose or a later one is unreachable, a joint
        leaves its range, the hand comes within min_sigma of a singularity, or the spline
        misses the pose by more than the tolerance.
    """
    settings = settings or IKSettings()
    if arm not in system.arms:
        raise PathError(f"unknown arm {arm!r}; choose one of: {', '.join(system.arms)}", arm=arm)
    key = (system.file, arm, settings)
    with _LOCK:
        cache = _CACHE.setdefault(path, {})
        if key not in cache:
            a = _Arm(system, arm)
            n_seg = int(round(path.s_end - path.s_start))
            s = np.linspace(path.s_start, path.s_end, n_seg * settings.samples_per_segment + 1)
            q = _march(a, path, s, settings)
            spline = _piecewise_quintic(s, q, settings.samples_per_segment)
            cache[key] = _check_spline(a, path, spline, settings, len(s))
        return cache[key]

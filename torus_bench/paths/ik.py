"""Inverse kinematics of redundant arms along an object path: one continuous joint path per arm.

Each arm must put its object frame (`object` for the first arm, `object@<arm>` for the others:
the hand pose times the grasp) on the object's pose X(s). The redundancy (7 joints, 6 pose
components for a Panda) is resolved by a posture task, exactly: q(s) is the solution of

    log6(X(s)^-1 F(q)) = 0   (6 equations: the pose)
    N(q) W (q - q_post) = 0  (the posture: no self-motion brings q closer to q_post)

that continues from the start, N = I - J^+ J the projector onto the self-motions (J the
frame's Jacobian), W = diag(1 / range^2) and q_post the file's start angles, else the middle
of the joint ranges. So q(s) is a function of s alone, the same on any grid (and analytic on
each polynomial piece of the path). It is solved at SAMPLES_PER_SEGMENT samples per unit of s
(twice as many, up to MAX_SAMPLE_FACTOR times, while the spline below misses the pose) by a
predictor (the exact q_s of both conditions) and a Newton corrector on both (NEWTON_TOL),
then every piece [j, j + 1] is interpolated by a quintic spline through its samples and three
more beyond each end on the same polynomial continued (so its ends are as accurate as its
middle): q, q_s, q_ss are that spline and its exact derivatives, so a planner's grid and a
finer check grid see one and the same joint path. The spline is checked on a grid
CHECK_FACTOR times finer: pose error, joint ranges and the hand Jacobian's smallest singular
value.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from torus_bench.errors import PathError
from torus_bench.paths.se3 import ObjectPath, PoseSamples

SAMPLES_PER_SEGMENT = 100  # dense IK samples per unit of s
# A spline that misses the pose is solved again at twice the samples, up to this many times the
# given ones: a long or fast-turning piece needs more than 100 (a 4-point cubic moving the box
# 0.45 m out and back missed by 2.1e-6 rad at 100, 1.1e-8 at 200).
MAX_SAMPLE_FACTOR = 8
EXTRA_SAMPLES = 3  # samples beyond each end of a piece, on its polynomial continued
CHECK_FACTOR = 10  # the spline's check grid is this many times finer
NEWTON_TOL = 1e-12  # |pose residual| and |posture residual| at every dense sample
MAX_NEWTON_STEPS = 12
POSE_TOL_M = 1e-6  # the spline's pose error allowed on the check grid
POSE_TOL_RAD = 1e-6
# The hand Jacobian's smallest singular value (TCP point, [m] or [m/rad] mixed as Pinocchio
# gives them): below this the arm is called too close to a singularity (joint rates per unit
# of hand speed grow as 1 / sigma_min).
MIN_SIGMA = 0.02
# A Newton correction larger than this [rad] after a predictor step may have jumped to
# another branch: the step is retried in halves; at the smallest it means the solution left
# the branch it followed (a fold of the posture-optimal set, or a singularity).
MAX_CORRECTION_RAD = 0.05
MAX_HALVINGS = 4  # such a step is retried in halves, down to 1/16 of the sample spacing
SEEDS = 24  # start configurations tried when no start angles are given (mid-range, then random)
_SEED = 0
_FD_STEP = 1e-7  # [rad] finite differences of the posture condition (its Jacobian, not its value)


@dataclass(frozen=True)
class IKSettings:
    """Tolerances and resolutions of the IK along a path (defaults: the module's constants)."""

    samples_per_segment: int = SAMPLES_PER_SEGMENT
    check_factor: int = CHECK_FACTOR
    min_sigma: float = MIN_SIGMA
    pose_tol_m: float = POSE_TOL_M
    pose_tol_rad: float = POSE_TOL_RAD
    limit_margin_rad: float = 0.0  # joints must stay this far inside their ranges

    def __post_init__(self) -> None:
        if isinstance(self.samples_per_segment, bool) or not isinstance(
                self.samples_per_segment, int) or self.samples_per_segment < 6:
            raise PathError(f"samples_per_segment must be an integer >= 6, got "
                            f"{self.samples_per_segment!r}")
        if isinstance(self.check_factor, bool) or not isinstance(self.check_factor, int) \
                or self.check_factor < 1:
            raise PathError(f"check_factor must be an integer >= 1, got {self.check_factor!r}")
        for name in ("min_sigma", "pose_tol_m", "pose_tol_rad", "limit_margin_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise PathError(f"{name} must be a finite number >= 0, got {value!r}")


class PieceSpline:
    """A joint path made of one quintic spline per unit of s (the path's polynomial pieces),
    called like a BSpline: spline(s, nu) is the nu-th derivative at s (n,), shape (n, joints).
    Piece j answers for s in [j, j + 1) (the last one up to s_end inclusive)."""

    def __init__(self, pieces: list[BSpline], s_start: float) -> None:
        self.pieces, self.s_start = tuple(pieces), float(s_start)

    def __call__(self, s: np.ndarray, nu: int = 0) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        index = np.clip(np.floor(s - self.s_start).astype(int), 0, len(self.pieces) - 1)
        out = np.empty((len(s), self.pieces[0].c.shape[1]))
        for j in np.unique(index):
            mask = index == j
            out[mask] = self.pieces[j](s[mask], nu)
        return out


@dataclass(frozen=True)
class ArmJointPath:
    """q(s) of one arm's joints (indices `joints` into the system's q) along an object path, a
    C^2 spline with exact derivatives, and what its check on the fine grid measured."""

    arm: str
    joints: tuple[int, ...]
    joint_names: tuple[str, ...]
    s_start: float
    s_end: float
    spline: PieceSpline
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
        return self.spline(s), self.spline(s, 1), self.spline(s, 2)


class _Arm:
    """One arm's frame, joints, posture task and Pinocchio scratch for the solver."""

    def __init__(self, system: Any, arm: str, posture: np.ndarray | None) -> None:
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
        self.weight = 1.0 / (self.upper - self.lower) ** 2
        self.weight /= self.weight.max()
        self.posture = 0.5 * (self.lower + self.upper) if posture is None else posture
        self.q = pin.neutral(self.model)

    def full(self, qa: np.ndarray) -> np.ndarray:
        self.q[self.cols] = qa
        return self.q

    def jacobian(self, qa: np.ndarray, frame: int, local: bool = False) -> np.ndarray:
        pin = self.pin
        ref = pin.ReferenceFrame.LOCAL if local else pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return pin.computeFrameJacobian(self.model, self.data, self.full(qa), frame,
                                        ref)[:, self.cols]

    def posture_residual(self, qa: np.ndarray) -> np.ndarray:
        """N(q) W (q - q_post): zero where no self-motion decreases the weighted distance."""
        basis = np.linalg.qr(self.jacobian(qa, self.frame, local=True).T)[0]  # range of J^T
        x = self.weight * (qa - self.posture)
        return x - basis @ (basis.T @ x)  # N x with N = I - J^+ J = I - Q Q^T

    def posture_jacobian(self, qa: np.ndarray, g: np.ndarray) -> np.ndarray:
        out = np.empty((len(qa), len(qa)))
        for i in range(len(qa)):
            step = np.zeros(len(qa))
            step[i] = _FD_STEP
            out[:, i] = (self.posture_residual(qa + step) - g) / _FD_STEP
        return out

    def residual(self, qa: np.ndarray, target: Any) -> tuple[np.ndarray, np.ndarray, Any]:
        """(pose residual log6(X^-1 F(q)) in the frame, posture residual, X^-1 F(q))."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, self.full(qa))
        rel = target.actInv(pin.updateFramePlacement(self.model, self.data, self.frame))
        return pin.log6(rel).vector, self.posture_residual(qa), rel

    def newton(self, qa: np.ndarray, target: Any, steps: int = MAX_NEWTON_STEPS,
               max_step: float = np.inf) -> tuple[np.ndarray, float, np.ndarray]:
        """Newton on both conditions to NEWTON_TOL: (q, final residual norm, the posture
        condition's Jacobian). That Jacobian (finite differences, 7 Jacobians) is made once
        at the first iterate and kept while the steps are small (a chord method: linear
        convergence at a rate ~ the step, i.e. ~1e-6 or better after a predictor)."""
        pin = self.pin
        e, g, rel = self.residual(qa, target)
        pjac, dq_last = None, np.inf
        for _ in range(steps):
            if max(np.linalg.norm(e), np.linalg.norm(g)) <= NEWTON_TOL:
                break
            if pjac is None or dq_last > 1e-3:  # far from the answer: a fresh Jacobian
                pjac = self.posture_jacobian(qa, g)
            pose = pin.Jlog6(rel) @ self.jacobian(qa, self.frame, local=True)
            dq = -np.linalg.lstsq(np.vstack([pose, pjac]), np.concatenate([e, g]),
                                  rcond=None)[0]
            norm = float(np.abs(dq).max())
            qa = qa + (dq if norm <= max_step else dq * (max_step / norm))
            dq_last = min(norm, max_step)
            e, g, rel = self.residual(qa, target)
        if pjac is None:
            pjac = self.posture_jacobian(qa, g)
        return qa, float(max(np.linalg.norm(e), np.linalg.norm(g))), pjac

    def rate(self, qa: np.ndarray, twist: np.ndarray, pjac: np.ndarray) -> np.ndarray:
        """q_s with J q_s = V (world-aligned twist per unit s) keeping the posture condition
        (pjac its Jacobian near qa: a predictor needs no more)."""
        a = np.vstack([self.jacobian(qa, self.frame), pjac])
        return np.linalg.lstsq(a, np.concatenate([twist, np.zeros(len(qa))]), rcond=None)[0]

    def pose_only(self, seed: np.ndarray, target: Any) -> np.ndarray:
        """Damped least squares on the pose alone from `seed`, inside the joint ranges."""
        pin = self.pin
        qa = seed.copy()
        for _ in range(200):
            pin.forwardKinematics(self.model, self.data, self.full(qa))
            rel = target.actInv(pin.updateFramePlacement(self.model, self.data, self.frame))
            err = pin.log6(rel).vector
            n = float(np.linalg.norm(err))
            if n < 1e-6:
                break
            a = pin.Jlog6(rel) @ self.jacobian(qa, self.frame, local=True)
            dq = -a.T @ np.linalg.solve(a @ a.T + (1e-4 + 0.1 * n * n) * np.eye(6), err)
            dq *= min(1.0, 0.3 / max(float(np.abs(dq).max()), 1e-300))  # small steps
            qa = np.clip(qa + dq, self.lower, self.upper)
        return qa


def _se3(pin: Any, rot: np.ndarray, p: np.ndarray) -> Any:
    return pin.SE3(np.ascontiguousarray(rot), np.ascontiguousarray(p))


def _targets(pin: Any, pose: PoseSamples) -> list[Any]:
    return [_se3(pin, pose.R[i], pose.p[i]) for i in range(len(pose.s))]


def _check_limits(a: _Arm, qa: np.ndarray, s: float, margin: float) -> None:
    low, high = qa - a.lower, a.upper - qa
    bad = np.minimum(low, high) < margin
    if bad.any():
        j = int(np.argmax(bad))
        side, limit = ("lower", a.lower[j]) if low[j] < high[j] else ("upper", a.upper[j])
        raise PathError(f"joint {a.names[j]} reaches its {side} limit ({qa[j]:.6g} rad, limit "
                        f"{limit:.6g} rad)", s=s, arm=a.arm)


def _check_sigma(a: _Arm, sigma: float, s: float, settings: IKSettings) -> None:
    if sigma < settings.min_sigma:
        raise PathError(f"too close to a singularity: the hand Jacobian's smallest singular "
                        f"value is {sigma:.4g} < {settings.min_sigma:g}", s=s, arm=a.arm)


def _check_sample(a: _Arm, qa: np.ndarray, s: float, settings: IKSettings) -> None:
    _check_limits(a, qa, s, settings.limit_margin_rad)
    _check_sigma(a, float(_sigma_min(a.jacobian(qa, a.hand))), s, settings)


def _start(a: _Arm, path: ObjectPath, target: Any, given: bool) -> np.ndarray:
    if given:
        seeds = [a.posture.copy()]
    else:
        rng = np.random.default_rng(_SEED)
        seeds = [a.posture.copy()] + [rng.uniform(a.lower, a.upper) for _ in range(SEEDS - 1)]
    best, outside = np.inf, ""
    for seed in seeds:
        q, err, _ = a.newton(a.pose_only(seed, target), target, steps=60, max_step=0.2)
        if err <= 10 * NEWTON_TOL:
            try:
                _check_limits(a, q, path.s_start, 0.0)
            except PathError as exc:
                outside = outside or exc.reason
                continue
            return q
        best = min(best, err)
    how = "from the given [start] angles" if given else f"from {len(seeds)} starts"
    if outside:
        raise PathError(f"the start pose is reached only outside the joint ranges ({how}: "
                        f"{outside})", s=path.s_start, arm=a.arm)
    raise PathError(f"the start pose is unreachable: the IK {how} ends {best:.3g} (m, rad) away "
                    "from it", s=path.s_start, arm=a.arm)


def _step(a: _Arm, q: np.ndarray, q_s: np.ndarray, s0: float, s1: float,
          pose_at: Callable[[np.ndarray], PoseSamples], depth: int = 0
          ) -> tuple[np.ndarray, np.ndarray]:
    """q at s1 from q, q_s at s0 (predictor + Newton), halving the step where Newton fails or
    corrects by more than MAX_CORRECTION_RAD (fast self-motion): (q, posture Jacobian)."""
    pred = q + (s1 - s0) * q_s
    target = _targets(a.pin, pose_at(np.array([s1])))[0]
    q1, err, pjac = a.newton(pred, target)
    jump = float(np.abs(q1 - pred).max())
    if err <= 10 * NEWTON_TOL and jump <= MAX_CORRECTION_RAD:
        return q1, pjac
    if depth < MAX_HALVINGS:
        mid = 0.5 * (s0 + s1)
        qm, pjac = _step(a, q, q_s, s0, mid, pose_at, depth + 1)
        qm_s = a.rate(qm, pose_at(np.array([mid])).twist()[0], pjac)
        return _step(a, qm, qm_s, mid, s1, pose_at, depth + 1)
    if err > 10 * NEWTON_TOL:
        raise PathError(f"unreachable: the IK ends {err:.3g} (m, rad) from the object pose "
                        "(out of reach or through a singularity)", s=s1, arm=a.arm)
    raise PathError(f"the IK leaves its branch: Newton moved the joints {jump:.3g} rad from "
                    f"the prediction even at steps of {(s1 - s0):.2g} in s (a singularity or "
                    "a fold of the posture task)", s=s1, arm=a.arm)


def _follow(a: _Arm, q: np.ndarray, s: np.ndarray,
            pose_at: Callable[[np.ndarray], PoseSamples],
            settings: IKSettings | None = None) -> np.ndarray:
    """Joint samples along s (s[0] where q is solved, then in order), predictor + Newton;
    PathError at the first sample the branch cannot be followed to, or (with settings) that
    fails the limit and singularity checks."""
    twist = pose_at(s).twist()
    out = np.empty((len(s), len(q)))
    out[0] = q
    if settings is not None:
        _check_sample(a, q, float(s[0]), settings)
    q_s = a.rate(q, twist[0], a.posture_jacobian(q, a.posture_residual(q)))
    for i in range(1, len(s)):
        q, pjac = _step(a, q, q_s, float(s[i - 1]), float(s[i]), pose_at)
        if settings is not None:
            _check_sample(a, q, float(s[i]), settings)
        out[i] = q
        q_s = a.rate(q, twist[i], pjac)
    return out


def _sigma_min(jacobians: np.ndarray) -> np.ndarray:
    return np.linalg.svd(jacobians, compute_uv=False)[..., -1]


def _pieces(a: _Arm, path: ObjectPath, settings: IKSettings) -> tuple[PieceSpline, int]:
    """Solve along the path, then one quintic per piece through its samples and EXTRA_SAMPLES
    beyond each end on the piece's own polynomial (fewer where those are out of reach)."""
    m, n_seg = settings.samples_per_segment, int(round(path.s_end - path.s_start))
    s = np.linspace(path.s_start, path.s_end, n_seg * m + 1)
    pose = path.evaluate(s)
    q0 = _start(a, path, _targets(a.pin, pose)[0], a.arm in path.start)
    a.posture = q0  # along the path the arm keeps as close as it can to its start posture
    q = _follow(a, q0, s, path.evaluate, settings)
    h = 1.0 / m
    pieces = []
    for j in range(n_seg):
        s_j, q_j = s[j * m:(j + 1) * m + 1], q[j * m:(j + 1) * m + 1]
        piece = path.piece(j)
        before, after = (s_j[0] - h * np.arange(0, EXTRA_SAMPLES + 1),
                         s_j[-1] + h * np.arange(0, EXTRA_SAMPLES + 1))
        extra = []
        for ends, q0 in ((before, q_j[0]), (after, q_j[-1])):
            try:
                extra.append(_follow(a, q0, ends, piece)[1:])
            except PathError:  # the continuation leaves the workspace: interpolate without it
                extra.append(np.empty((0, len(q0))))
        s_fit = np.concatenate([before[1:1 + len(extra[0])][::-1], s_j,
                                after[1:1 + len(extra[1])]])
        q_fit = np.concatenate([extra[0][::-1], q_j, extra[1]])
        pieces.append(make_interp_spline(s_fit, q_fit, k=5))
    return PieceSpline(pieces, path.s_start), len(s)


def _check_spline(a: _Arm, path: ObjectPath, spline: PieceSpline, settings: IKSettings,
                  n_dense: int, last: bool = True) -> ArmJointPath | None:
    """The spline's errors and margins on the check grid; None when it misses the pose and
    this is not the `last` resolution (the caller samples the IK more densely)."""
    pin = a.pin
    n_seg = int(round(path.s_end - path.s_start))
    s = np.linspace(path.s_start, path.s_end, n_seg * settings.samples_per_segment
                    * settings.check_factor + 1)
    pose = path.evaluate(s)
    q, q_s = spline(s), spline(s, 1)
    twist = pose.twist()
    pos_err, rot_err, tw_err = np.empty(len(s)), np.empty(len(s)), np.empty(len(s))
    hand_jac = np.empty((len(s), 6, len(a.cols)))
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for i in range(len(s)):
        pin.forwardKinematics(a.model, a.data, a.full(q[i]))
        frame = pin.updateFramePlacement(a.model, a.data, a.frame)
        pos_err[i] = np.linalg.norm(frame.translation - pose.p[i])
        rot_err[i] = np.linalg.norm(pin.log3(pose.R[i].T @ frame.rotation))
        pin.computeJointJacobians(a.model, a.data, a.q)
        jac = pin.getFrameJacobian(a.model, a.data, a.frame, lwa)[:, a.cols]
        tw_err[i] = np.linalg.norm(jac @ q_s[i] - twist[i])
        hand_jac[i] = pin.getFrameJacobian(a.model, a.data, a.hand, lwa)[:, a.cols]
    for err, tol, what in ((pos_err, settings.pose_tol_m, "m"),
                           (rot_err, settings.pose_tol_rad, "rad")):
        if err.max() > tol:
            if not last:
                return None
            i = int(np.argmax(err))
            raise PathError(f"the joint spline misses the object pose by {err[i]:.3g} {what} "
                            f"(allowed {tol:g}) even at {settings.samples_per_segment} IK "
                            "samples per unit of s: the joints move too fast per unit of s "
                            "here (near a singularity, or a long piece: add control points)",
                            s=float(s[i]), arm=a.arm)
    margin = np.minimum(q - a.lower, a.upper - q)
    i, j = (int(v) for v in np.unravel_index(int(np.argmin(margin)), margin.shape))
    _check_limits(a, q[i], float(s[i]), settings.limit_margin_rad)
    sigma = _sigma_min(hand_jac)
    k = int(np.argmin(sigma))
    _check_sigma(a, float(sigma[k]), float(s[k]), settings)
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
        ArmJointPath: q(s) as a C^2 quintic spline per path piece, with the errors and
        margins measured.

    Raises:
        PathError (arm, s, reason): the start pose or a later one is unreachable, a joint
        leaves its range, the hand comes within min_sigma of a singularity, the IK leaves its
        branch, or the spline misses the pose by more than the tolerance.
    """
    settings = settings or IKSettings()
    if arm not in system.arms:
        raise PathError(f"unknown arm {arm!r}; choose one of: {', '.join(system.arms)}", arm=arm)
    key = (system.file, arm, settings)
    with _LOCK:
        cache = _CACHE.setdefault(path, {})
        if key not in cache:
            given = path.start.get(arm)
            n = len(system.arm_joints[arm])
            if given is not None and len(given) != n:
                names = ", ".join(system.joint_names[i] for i in system.arm_joints[arm])
                raise PathError(f"[start] gives {len(given)} joint angles, the arm has {n} "
                                f"({names})", s=path.s_start, arm=arm)
            a = _Arm(system, arm, None if given is None else np.asarray(given, dtype=float))
            cache[key] = _solve(a, path, settings)
        return cache[key]


def _solve(a: _Arm, path: ObjectPath, settings: IKSettings) -> ArmJointPath:
    """The checked spline, the IK sampled twice as densely while the spline misses the pose
    (up to MAX_SAMPLE_FACTOR times the settings' samples)."""
    top = settings.samples_per_segment * MAX_SAMPLE_FACTOR
    while True:
        spline, n_dense = _pieces(a, path, settings)
        last = 2 * settings.samples_per_segment > top
        checked = _check_spline(a, path, spline, settings, n_dense, last)
        if checked is not None:
            return checked
        settings = replace(settings, samples_per_segment=2 * settings.samples_per_segment)

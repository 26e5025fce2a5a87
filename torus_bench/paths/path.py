"""Workpiece paths X(s) = (x, z, alpha) and each arm's joint angles along them.

A path gives the bar's pose and its first two derivatives with respect to s, vectorised over
many s at once. `arm_joints` turns that into q(s), q_s(s), q_ss(s) of one arm through the
closed-form inverse kinematics, with the elbow branch kept along the path and the angles
unwrapped, after checking the whole path on a dense grid (reach, singularity, jumps, NaN).
"""

from __future__ import annotations

import abc
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from torus_bench.errors import PathError
from torus_bench.model import kinematics as kin
from torus_bench.paths.spline import (  # noqa: F401 (CHECK_SAMPLES_*: re-exported)
    CHECK_SAMPLES_MIN,
    CHECK_SAMPLES_PER_UNIT_S,
    MAX_DEGREE,
    MIN_DEGREE,
    ParametrisedPath,
    check_degree,
    check_moves,
    clamped_spline,
)

# Elbow branch preferred when a path does not say: "elbows out", mirror images of each other
# (left phi < 0, right phi > 0). With the workpiece above and between the shoulders this puts
# each elbow outboard of its arm's base-to-wrist line, so the two arms do not cross (with
# left +1 / right -1 they cross in all three paper cases). Without joint limits both branches
# reach the same poses with the same margin, so this preference decides unless the preferred
# branch fails a check.
DEFAULT_ELBOW: Mapping[str, int] = MappingProxyType({"left": -1, "right": 1})

# |sin phi| below this is treated as an elbow singularity: det J = K L sin(phi), so joint rates
# are amplified by up to 1 / |sin phi| (20x at 0.05) compared with a well-bent elbow.
DEFAULT_MIN_SIN_PHI = 0.05

# A step of the reference grid is a jump when the joint change differs from the trapezoid of
# q_s by more than this (smooth motion: error ~ ds^3 q_sss / 12, i.e. ~1e-9 rad here).
_JUMP_TOL_RAD = 1e-3


class WorkpiecePath(ParametrisedPath):
    """The bar's pose X(s) = (x [m], z [m], alpha [rad]) for s in [s_start, s_end]."""

    @abc.abstractmethod
    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X, X_s, X_ss, each (n, 3), for s already checked to be finite and in range."""

    @property
    def elbow(self) -> Mapping[str, int]:
        """Elbow branches the path asks for ({} = choose automatically)."""
        return MappingProxyType({})

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X, X_s, X_ss, each (n, 3), for s (n,). Raises PathError for s outside the range."""
        s = self.check_s(s)
        x, x_s, x_ss = self._evaluate(s)
        for what, arr in (("pose", x), ("first derivative", x_s), ("second derivative", x_ss)):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                raise PathError(f"workpiece {what} is not finite", s=float(s[np.argmax(bad)]))
        return x, x_s, x_ss

    def hand_poses(
        self, arm: str, s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hand pose (wrist x, wrist z, hand angle) of `arm` and its s-derivatives, each (n, 3)."""
        return kin.hand_pose(arm, *self.evaluate(s))


class BSplinePath(WorkpiecePath):
    """Clamped B-spline with uniform knots through control points of the pose (x, z, alpha).

    Interior knots at the integers, s in [0, n_ctrl - degree]: a clamped cubic with 6 control
    points is the paper's three connected segments with s in [0, 3].

    Args:
        control_points: (n, 3) poses (x [m], z [m], alpha [rad]).
        degree: 2 to 5.
        name, description: for reports; elbow: {arm: +1 or -1} branches the path asks for.

    Raises:
        PathError for a bad degree, shape or a non-finite control point.
    """

    def __init__(
        self,
        control_points: np.ndarray,
        degree: int = 3,
        *,
        name: str = "bspline",
        description: str = "",
        elbow: Mapping[str, int] | None = None,
    ) -> None:
        degree = check_degree(degree)
        cp = np.asarray(control_points, dtype=float)
        if cp.ndim != 2 or cp.shape[1] != 3:
            raise PathError(f"control points must have shape (n, 3), got {cp.shape}")
        if cp.shape[0] < degree + 1:
            raise PathError(
                f"too few control points: a degree-{degree} B-spline needs at least "
                f"{degree + 1}, got {cp.shape[0]}"
            )
        if not np.isfinite(cp).all():
            i = int(np.argmax(~np.isfinite(cp).all(axis=1)))
            raise PathError(f"control point {i} is not finite: {cp[i].tolist()}")
        elbow = dict(elbow or {})
        for arm, branch in elbow.items():
            kin.check_arm(arm)
            kin.check_elbow(branch)
        self.name = name
        self.description = description
        self.degree = int(degree)
        self.control_points = cp.copy()
        self.control_points.setflags(write=False)
        self._elbow = MappingProxyType(elbow)
        n_seg = cp.shape[0] - degree
        self.s_start, self.s_end = 0.0, float(n_seg)
        self._spline = clamped_spline(cp, degree)
        self.knots = self._spline.t
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    @property
    def elbow(self) -> Mapping[str, int]:
        return self._elbow

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._spline(s), self._d1(s), self._d2(s)

    def __repr__(self) -> str:
        return (
            f"BSplinePath(name={self.name!r}, degree={self.degree}, "
            f"n_ctrl={len(self.control_points)}, s=[{self.s_start:g}, {self.s_end:g}])"
        )


class ArcPath(WorkpiecePath):
    """The bar rotating rigidly about a fixed pivot: alpha = alpha0 + rate * s.

    The bar centre turns about `pivot_xz` with it, keeping its distance. With the pivot at an
    arm's shoulder that arm's wrist stays at a fixed radius: phi and psi are constant and
    theta moves at `rate`, a closed-form answer for tests. Pivot = bar centre: rotation only.
    """

    def __init__(
        self,
        start: tuple[float, float, float],
        pivot_xz: tuple[float, float],
        rate: float = 1.0,
        s_end: float = 1.0,
        *,
        name: str = "arc",
        description: str = "",
        elbow: Mapping[str, int] | None = None,
    ) -> None:
        values = [*start, *pivot_xz, rate, s_end]
        if len(start) != 3 or len(pivot_xz) != 2 or not np.isfinite(values).all():
            raise PathError("ArcPath needs a finite start (x, z, alpha), pivot (x, z) and rate")
        if not s_end > 0:
            raise PathError(f"s_end must be > 0, got {s_end}")
        self.name, self.description = name, description
        self.start = np.asarray(start, dtype=float)
        self.pivot = np.asarray(pivot_xz, dtype=float)
        self.rate = float(rate)
        self.s_start, self.s_end = 0.0, float(s_end)
        self._elbow = MappingProxyType(dict(elbow or {}))

    @property
    def elbow(self) -> Mapping[str, int]:
        return self._elbow

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ang = self.rate * s
        c, si = np.cos(ang), np.sin(ang)
        dx, dz = self.start[:2] - self.pivot
        rx, rz = c * dx - si * dz, si * dx + c * dz  # R(ang) (centre - pivot)
        w, w2 = self.rate, self.rate**2
        x = np.column_stack([self.pivot[0] + rx, self.pivot[1] + rz, self.start[2] + ang])
        x_s = np.column_stack([-w * rz, w * rx, np.full_like(s, w)])
        x_ss = np.column_stack([-w2 * rx, -w2 * rz, np.zeros_like(s)])
        return x, x_s, x_ss


@dataclass(frozen=True)
class ArmSamples:
    """Joint angles of one arm along a path: q (n, 3) and its s-derivatives, at s (n,)."""

    s: np.ndarray
    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray
    elbow: int
    arm: str = ""

    @property
    def sin_phi(self) -> np.ndarray:
        return np.sin(self.q[:, 1])


@dataclass(frozen=True)
class _Reference:
    """The checked dense-grid solution of one arm and branch: used to unwrap other grids."""

    s: np.ndarray
    q: np.ndarray
    min_sin_phi: float
    s_min_sin_phi: float
    reach_margin_m: float
    s_reach_margin: float
    psi_turns: int  # psi = hand - theta - phi - 2 pi psi_turns, so that psi(s_start) in (-pi, pi]


def _solve(
    path: WorkpiecePath, arm: str, s: np.ndarray, elbow: int, min_sin_phi: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-sample IK with the reach/singularity checks; angles wrapped to (-pi, pi]."""
    p, p_s, p_ss = path.hand_poses(arm, s)
    q, c2 = kin.ik_unchecked(arm, p[:, :2], p[:, 2], elbow)
    out = np.isnan(q[:, 1])
    if out.any():
        i = int(np.argmax(out))
        raise PathError(kin.reach_reason(arm, p[i, :2]), s=float(s[i]), arm=arm)
    sin_phi = np.abs(np.sin(q[:, 1]))
    i = int(np.argmin(sin_phi)) if s.size else 0
    if s.size and sin_phi[i] < min_sin_phi:
        pose = "stretched, phi = 0" if c2[i] > 0 else "folded, phi = pi"
        if sin_phi[i] < 1e-6:
            raise PathError(
                f"passes through the elbow singularity (arm fully {pose}): the elbow branch "
                f"would flip here (|sin phi| = {sin_phi[i]:.2g})", s=float(s[i]), arm=arm,
            )
        raise PathError(
            f"too close to the elbow singularity (arm nearly {pose}): |sin phi| = "
            f"{sin_phi[i]:.4f} < {min_sin_phi:g}", s=float(s[i]), arm=arm,
        )
    q_s, q_ss = kin.joint_derivatives(q, p_s, p_ss)
    return q, q_s, q_ss, p, sin_phi


def _unwrap_like(q: np.ndarray, s: np.ndarray, hand: np.ndarray, ref: _Reference) -> np.ndarray:
    """Shift theta by multiples of 2 pi onto the unwrapped reference; psi takes up the rest.

    psi = hand - theta - phi - 2 pi n with the reference's constant n, so th + ph + ps is the
    hand angle (alpha, or alpha + pi) up to one fixed number of turns along the whole path.
    """
    q = q.copy()
    target = np.interp(s, ref.s, ref.q[:, 0])
    q[:, 0] += 2.0 * np.pi * np.round((target - q[:, 0]) / (2.0 * np.pi))
    q[:, 2] = hand - q[:, 0] - q[:, 1] - 2.0 * np.pi * ref.psi_turns
    return q


# Checked reference solutions per path object (dropped with it), arm, branch and tolerance.
_REFERENCES: weakref.WeakKeyDictionary[WorkpiecePath, dict[tuple[str, int, float], _Reference]]
_REFERENCES = weakref.WeakKeyDictionary()


def _reference(path: WorkpiecePath, arm: str, elbow: int, min_sin_phi: float) -> _Reference:
    key = (arm, elbow, float(min_sin_phi))
    cache = _REFERENCES.setdefault(path, {})
    if key in cache:
        return cache[key]
    s = path.check_grid()
    q, q_s, _, p, sin_phi = _solve(path, arm, s, elbow, min_sin_phi)
    q[:, 0] = np.unwrap(q[:, 0])
    psi = p[:, 2] - q[:, 0] - q[:, 1]
    turns = int(np.round(psi[0] / (2.0 * np.pi)))
    q[:, 2] = psi - 2.0 * np.pi * turns
    # A continuous path moves the joints by the integral of q_s; anything else is a jump.
    step = np.diff(q, axis=0) - 0.5 * (q_s[1:] + q_s[:-1]) * np.diff(s)[:, None]
    bad = np.abs(step) > _JUMP_TOL_RAD + 0.25 * np.abs(np.diff(q, axis=0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        jump = float(np.diff(q, axis=0)[i, j])
        raise PathError(
            f"joint {('theta', 'phi', 'psi')[j]} jumps by {jump:.4f} rad between "
            f"s = {s[i]:.6g} and {s[i + 1]:.6g} (the path or its IK is not continuous)",
            s=float(s[i]), arm=arm,
        )
    margin = kin.reach_margin(arm, p[:, :2])
    i_sin, i_reach = int(np.argmin(sin_phi)), int(np.argmin(margin))
    ref = _Reference(
        s=s, q=q, min_sin_phi=float(sin_phi[i_sin]), s_min_sin_phi=float(s[i_sin]),
        reach_margin_m=float(margin[i_reach]), s_reach_margin=float(s[i_reach]),
        psi_turns=turns,
    )
    cache[key] = ref
    return ref


def choose_elbow(
    path: WorkpiecePath, arm: str, elbow: int | None = None,
    min_sin_phi: float = DEFAULT_MIN_SIN_PHI,
) -> int:
    """The elbow branch for `arm`: the given one, else the path's, else the first valid one.

    Candidates are tried in the order DEFAULT_ELBOW[arm], then its opposite; a branch is valid
    when the whole path passes the checks with it. If none does, the preferred branch's error
    is raised.
    """
    kin.check_arm(arm)
    if elbow is None:
        elbow = path.elbow.get(arm)
    if elbow is not None:
        elbow = kin.check_elbow(elbow)
        _reference(path, arm, elbow, min_sin_phi)
        return elbow
    first_error: PathError | None = None
    for candidate in (DEFAULT_ELBOW[arm], -DEFAULT_ELBOW[arm]):
        try:
            _reference(path, arm, candidate, min_sin_phi)
        except PathError as exc:
            first_error = first_error or exc
            continue
        return candidate
    assert first_error is not None
    raise first_error


def arm_joints(
    path: WorkpiecePath, arm: str, s: np.ndarray, elbow: int | None = None, *,
    min_sin_phi: float = DEFAULT_MIN_SIN_PHI,
) -> ArmSamples:
    """Joint angles of `arm` and their first two s-derivatives at s (any order, in range).

    The whole path is checked first on a dense grid (reach, |sin phi| >= min_sin_phi, joint
    jumps, NaN), and the samples at s themselves too. theta and psi are unwrapped onto the
    dense-grid solution, which starts in (-pi, pi] at s_start: the same s gives the same q
    whatever grid it comes in. elbow None: see `choose_elbow`.
    """
    branch = choose_elbow(path, arm, elbow, min_sin_phi)
    ref = _reference(path, arm, branch, min_sin_phi)
    s = path.check_s(s)
    q, q_s, q_ss, p, _ = _solve(path, arm, s, branch, min_sin_phi)
    q = _unwrap_like(q, s, p[:, 2], ref)
    return ArmSamples(s=s, q=q, q_s=q_s, q_ss=q_ss, elbow=branch, arm=arm)


def elbow_branches(
    path: WorkpiecePath, elbow: Mapping[str, int] | None = None, *,
    min_sin_phi: float = DEFAULT_MIN_SIN_PHI,
) -> dict[str, int]:
    """The elbow branch used for each arm: {'left': +-1, 'right': +-1} (see `choose_elbow`)."""
    elbow = elbow or {}
    return {arm: choose_elbow(path, arm, elbow.get(arm), min_sin_phi) for arm in kin.ARMS}


@dataclass(frozen=True)
class ArmReport:
    """How far one arm stays from trouble along a whole path."""

    arm: str
    elbow: int
    min_sin_phi: float  # min over s of |sin phi| (0 = singular)
    s_min_sin_phi: float
    reach_margin_m: float  # min over s of the wrist's distance from the workspace boundary
    s_reach_margin: float


@dataclass(frozen=True)
class PathReport:
    """What `torus-bench path` prints: extent of the path and each arm's margins."""

    name: str
    description: str
    s_start: float
    s_end: float
    length_m: float  # arc length of the bar centre
    alpha_min: float  # [rad]
    alpha_max: float
    arms: tuple[ArmReport, ...]

    def as_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "description": self.description,
            "s_range": [self.s_start, self.s_end],
            "length_m": self.length_m,
            "alpha_range_rad": [self.alpha_min, self.alpha_max],
            "arms": {
                a.arm: {
                    "elbow": a.elbow,
                    "min_sin_phi": a.min_sin_phi,
                    "s_min_sin_phi": a.s_min_sin_phi,
                    "reach_margin_m": a.reach_margin_m,
                    "s_reach_margin": a.s_reach_margin,
                }
                for a in self.arms
            },
        }


def check_path(
    path: WorkpiecePath, elbow: Mapping[str, int] | None = None, *,
    min_sin_phi: float = DEFAULT_MIN_SIN_PHI,
) -> PathReport:
    """Check the path for both arms (each alone and so the pair) and report the margins.

    Raises PathError naming the arm and s at the first failure.
    """
    branches = elbow_branches(path, elbow, min_sin_phi=min_sin_phi)
    arms = []
    for arm, branch in branches.items():
        ref = _reference(path, arm, branch, min_sin_phi)
        arms.append(ArmReport(
            arm=arm, elbow=branch, min_sin_phi=ref.min_sin_phi, s_min_sin_phi=ref.s_min_sin_phi,
            reach_margin_m=ref.reach_margin_m, s_reach_margin=ref.s_reach_margin,
        ))
    s = path.check_grid()
    x, x_s, _ = path.evaluate(s)
    check_moves(x_s)
    speed = np.hypot(x_s[:, 0], x_s[:, 1])
    length = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(s)))
    return PathReport(
        name=path.name, description=path.description, s_start=path.s_start, s_end=path.s_end,
        length_m=length, alpha_min=float(x[:, 2].min()), alpha_max=float(x[:, 2].max()),
        arms=tuple(arms),
    )

"""Rotation vectors, vectorised: exp, the left Jacobian of SO(3) and its derivative along a
curve, so that a B-spline r(s) of rotation vectors has an exact angular velocity and
acceleration per unit s (world frame): R = exp([r]), R_s R^T = [J_l(r) r_s],
w_s = J_l(r) r_ss + (d/ds J_l(r)) r_s.

Near theta = |r| = 0 the coefficients are summed as Taylor series in theta^2 (the closed forms
cancel there); above SERIES_BELOW the closed forms lose at most ~1e-14 relative.
"""

from __future__ import annotations

import math

import numpy as np

SERIES_BELOW = 0.1  # [rad]
_TERMS = 8  # theta^16 / 16! < 1e-29 at theta = 0.1: the series is exact to round-off


def hat(v: np.ndarray) -> np.ndarray:
    """[v]: (n, 3, 3) skew matrices of (n, 3) vectors (v x w = [v] w)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _series(t: np.ndarray, coef: list[float]) -> np.ndarray:
    return np.asarray(sum(c * t**k for k, c in enumerate(coef)))  # the same array (typed)


def _coefficients(theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """sin(th)/th, (1 - cos th)/th^2, (th - sin th)/th^3 and the derivatives of the last two
    with respect to th, divided by th."""
    small = theta < SERIES_BELOW
    th = np.where(small, 1.0, theta)  # closed forms only where they are accurate
    t = theta**2
    f = math.factorial
    sinc = np.where(small, _series(t, [(-1) ** k / f(2 * k + 1) for k in range(_TERMS)]),
                    np.sin(th) / th)
    a = np.where(small, _series(t, [(-1) ** k / f(2 * k + 2) for k in range(_TERMS)]),
                 (1.0 - np.cos(th)) / th**2)
    b = np.where(small, _series(t, [(-1) ** k / f(2 * k + 3) for k in range(_TERMS)]),
                 (th - np.sin(th)) / th**3)
    # d/dth of g(th^2) over th = 2 g'(t): the series' coefficients times 2 k
    da = np.where(small, _series(t, [2 * (k + 1) * (-1) ** (k + 1) / f(2 * k + 4)
                                     for k in range(_TERMS)]),
                  (th * np.sin(th) - 2.0 * (1.0 - np.cos(th))) / th**4)
    db = np.where(small, _series(t, [2 * (k + 1) * (-1) ** (k + 1) / f(2 * k + 5)
                                     for k in range(_TERMS)]),
                  (1.0 - np.cos(th)) / th**4 - 3.0 * (th - np.sin(th)) / th**5)
    return sinc, a, b, da, db


def exp(r: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors (n, 3) [rad] (Rodrigues)."""
    r = np.asarray(r, dtype=float)
    sinc, a, _, _, _ = _coefficients(np.linalg.norm(r, axis=-1))
    k = hat(r)
    return np.eye(3) + sinc[..., None, None] * k + a[..., None, None] * (k @ k)


def left_jacobian(r: np.ndarray) -> np.ndarray:
    """J_l(r) (n, 3, 3): the world-frame angular velocity of exp([r]) is J_l(r) r_dot."""
    r = np.asarray(r, dtype=float)
    _, a, b, _, _ = _coefficients(np.linalg.norm(r, axis=-1))
    k = hat(r)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def angular_rates(r: np.ndarray, r_s: np.ndarray, r_ss: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R, w, w_s of the curve exp([r(s)]): rotations (n, 3, 3), angular velocity and its
    s-derivative (n, 3), world frame, per unit s [rad] and [rad] (exact, no differencing)."""
    r, r_s, r_ss = (np.asarray(x, dtype=float) for x in (r, r_s, r_ss))
    sinc, a, b, da, db = _coefficients(np.linalg.norm(r, axis=-1))
    k, k_s = hat(r), hat(r_s)
    k2 = k @ k
    rot = np.eye(3) + sinc[..., None, None] * k + a[..., None, None] * k2
    jl = np.eye(3) + a[..., None, None] * k + b[..., None, None] * k2
    dot = np.einsum("...i,...i->...", r, r_s)  # th th_s
    jl_s = ((da * dot)[..., None, None] * k + a[..., None, None] * k_s
            + (db * dot)[..., None, None] * k2 + b[..., None, None] * (k_s @ k + k @ k_s))
    w = np.einsum("...ij,...j->...i", jl, r_s)
    w_s = np.einsum("...ij,...j->...i", jl, r_ss) + np.einsum("...ij,...j->...i", jl_s, r_s)
    return rot, w, w_s


def log(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) of rotation matrices (n, 3, 3), angle in [0, pi] (via
    Pinocchio's log3, robust near pi)."""
    import pinocchio as pin

    rot = np.asarray(rot, dtype=float).reshape(-1, 3, 3)
    return np.array([pin.log3(m) for m in rot])

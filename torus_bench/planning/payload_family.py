"""The path dynamics of every payload from two Pinocchio passes.

The bar is uniform with a fixed centre of mass and an inertia proportional to its mass, so its
inertial parameters (m, m c, I) are linear in m and inverse dynamics is linear in the inertial
parameters: the rhs columns a, b, c of `path_dynamics` are affine in m. A = [B, J^T] is
kinematic (independent of m), hence so are its pseudo-inverse and null space, and
w = A^+ (a u + b x + c) + N y is affine in m: T, t0, Lf, lf0 are. The grip maps G, g0 come from
the bar's Newton-Euler, m (a_c - g) and (m L^2 / 12) alpha'', with the right hand's wrench taken
from w: affine in m as well, and so are the bounded rows P, p0 (torque and grip rows stacked).
Everything else (s, poses, joint samples, A, the bounds hi, the names) does not depend on m.

So with pd0, pd1 at payloads m0 != m1, pd(m) = pd0 + (m - m0) / (m1 - m0) (pd1 - pd0) exactly
(to round-off) for the affine fields: `PayloadFamily.at(m)` needs no Pinocchio.

The URDF systems (`PayloadFamily.of` with planning.spatial.spatial_dynamics) carry a uniform box
whose inertia is m times that of a unit box (model/system_file.py inertia_diag) about a fixed
centre. One arm holds it rigidly in its hand: the hand's inertial parameters are the link's plus
the box's, linear in m, so rnea's a, b, c and the torque rows are affine in m. The pair's arms
are planned at payload 0 (M, h, J of the arms alone) and the box enters only by its
Newton-Euler wrench, m (p_s u + p_ss x + g e_z) and m I_1 (w u + w_s x) + x w x (m I_1 w): the
hand wrenches G, g0, Lf, lf0 and the torques through J^T are affine in m, the internal-wrench
columns and A = [I, J^T] are not touched. Measured: rows at a third payload within 1e-15
(relative) of directly built ones (tests/planning/test_spatial_payload_family.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import SolverError
from torus_bench.model.system import System, check_payload
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.problem import Bounds, PathDynamics, path_dynamics

AFFINE_FIELDS: tuple[str, ...] = ("T", "t0", "G", "g0", "Lf", "lf0", "P", "p0", "rhs")
FIXED_ARRAYS: tuple[str, ...] = ("s", "hi", "q", "q_s", "q_ss", "X", "X_s", "X_ss", "A")


@dataclass(frozen=True)
class PayloadFamily:
    """PathDynamics affine in the payload: `base` at payload 0 and `slope` (d/dm per kg) of the
    fields in AFFINE_FIELDS."""

    base: PathDynamics
    slope: dict[str, np.ndarray]

    @staticmethod
    def build(system: System, path: WorkpiecePath, s: np.ndarray, bounds: Bounds,
              elbow: dict[str, int] | None = None,
              masses: tuple[float, float] = (0.0, 1.0)) -> PayloadFamily:
        """Two path_dynamics passes, on the system at each mass (new values: `system` is not
        touched)."""
        return PayloadFamily.of(
            lambda m: path_dynamics(system.with_payload(m), path, s, bounds, elbow), masses)

    @staticmethod
    def of(dynamics: Callable[[float], PathDynamics],
           masses: tuple[float, float] = (0.0, 1.0)) -> PayloadFamily:
        """The family from `dynamics(m)`, the PathDynamics at payload m [kg] (any system whose
        rows are affine in m, e.g. a URDF system's: planning.spatial.spatial_dynamics), called
        at the two masses."""
        m0, m1 = (check_payload(m) for m in masses)
        if m0 == m1:
            raise ValueError(f"two different masses are needed, got {masses!r}")
        return PayloadFamily.from_pair(dynamics(m0), m0, dynamics(m1), m1)

    @staticmethod
    def from_pair(pd0: PathDynamics, m0: float, pd1: PathDynamics, m1: float) -> PayloadFamily:
        for name in FIXED_ARRAYS:
            # A is kinematic: its SVD (and so pinv, null space) is bit-identical in both passes
            if not np.array_equal(getattr(pd0, name), getattr(pd1, name)):
                raise SolverError(f"payload family: {name} depends on the payload")
        if (pd0.k, pd0.row_names) != (pd1.k, pd1.row_names):
            raise SolverError("payload family: the two passes have different rows")
        slope = {f: (getattr(pd1, f) - getattr(pd0, f)) / (m1 - m0) for f in AFFINE_FIELDS}
        base = dataclasses.replace(pd0, **{f: getattr(pd0, f) - m0 * slope[f] for f in AFFINE_FIELDS})
        return PayloadFamily(base, slope)

    @property
    def s(self) -> np.ndarray:
        return self.base.s

    def at(self, mass: float) -> PathDynamics:
        """The PathDynamics at payload `mass` [kg] (a linear combination, no Pinocchio)."""
        m = check_payload(mass)
        b = self.base
        return dataclasses.replace(b, **{f: getattr(b, f) + m * self.slope[f] for f in AFFINE_FIELDS})

    def residual(self, pd: PathDynamics, mass: float) -> float:
        """The largest difference between `at(mass)` and rows built directly at that payload,
        over the affine fields, relative to each field's largest entry (round-off, ~1e-15,
        when the rows are affine in the payload and the family was built from true passes)."""
        at = self.at(mass)
        worst = 0.0
        for name in AFFINE_FIELDS:
            want, got = getattr(pd, name), getattr(at, name)
            if want.shape != got.shape:
                return float("inf")
            if want.size:
                scale = max(float(np.abs(want).max()), np.finfo(float).tiny)
                worst = max(worst, float(np.abs(got - want).max()) / scale)
        return worst

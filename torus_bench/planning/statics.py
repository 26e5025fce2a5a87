"""Static holding capacity: the largest payload each pose of a path can hold at rest.

At u = s'' = 0, x = s'^2 = 0 every bounded row (motor torque, grip force component) is affine
in the payload m and in the free internal-force coordinates y, because the workpiece's mass
enters the equations of motion linearly. So the capacity of one pose is an LP in (m, y):
maximise m subject to the rows; closed form for a single arm (k = 0), the circuits of the
free columns for the pair (projection_kernels), HiGHS as the independent check.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from torus_bench.errors import SolverError
from torus_bench.model.system import System
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning import projection_kernels as pk
from torus_bench.planning.bounds import BoundsLike
from torus_bench.planning.bounds.set import Bounds
from torus_bench.planning.payload_family import PayloadFamily
from torus_bench.planning.problem import path_dynamics

DEFAULT_GRIDPOINTS = 400
STATIC_CAP_KG = 1e5  # a pose whose rows never bind below this is reported as unbounded (inf)


@dataclass(frozen=True)
class StaticCapacity:
    """Largest payload [kg] each grid pose can hold at rest (np.inf: not limited below
    STATIC_CAP_KG; negative: cannot hold even the empty bar), with the binding bounds."""

    s: np.ndarray
    capacity_kg: np.ndarray
    bounds: tuple[tuple[str, ...], ...]
    # Capacity from the rows no motion can change (their u, x and y coefficients vanish, e.g.
    # the wrist torque holding a level bar that does not rotate): above it no planner is needed.
    fixed_capacity_kg: np.ndarray | None = None
    fixed_bounds: tuple[tuple[str, ...], ...] = ()

    def fixed_violation(self, m: float) -> tuple[float, tuple[str, ...]] | None:
        """(s, bounds) of a pose whose motion-independent rows cannot carry m, else None."""
        if self.fixed_capacity_kg is None:
            return None
        bad = np.flatnonzero(self.fixed_capacity_kg < m)
        if bad.size == 0:
            return None
        j = int(bad[np.argmin(self.fixed_capacity_kg[bad])])
        return float(self.s[j]), self.fixed_bounds[j]

    @property
    def index_min(self) -> int:
        return int(np.argmin(self.capacity_kg))

    @property
    def min_kg(self) -> float:
        return float(self.capacity_kg[self.index_min])

    @property
    def s_min(self) -> float:
        return float(self.s[self.index_min])

    @property
    def bounds_min(self) -> tuple[str, ...]:
        return self.bounds[self.index_min]

    @property
    def ends_kg(self) -> float:
        """The smaller capacity of the two end poses, where the motion is at rest."""
        return float(min(self.capacity_kg[0], self.capacity_kg[-1]))


FIXED_ROW_TOL = 1e-10  # |coefficient| of u, x, y (rows scaled by their bound) counted as 0


def _affine_rows(system: System, path: WorkpiecePath, s: np.ndarray, bounds: Bounds,
                 elbow: dict[str, int] | None, family: PayloadFamily | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]:
    """Rows at rest as a0 + m a1 + Py y (each scaled by its bound): (a0, a1, Py, names, fixed),
    fixed (n, r): rows whose u, x and y coefficients vanish at every payload.

    Evaluated at payloads 0 and 1 kg (from `family` when given, on its grid); the y-columns
    must not depend on m (checked)."""
    if family is not None:
        pd0, pd1 = family.at(0.0), family.at(1.0)
    else:
        pd0 = path_dynamics(system.with_payload(0.0), path, s, bounds, elbow)
        pd1 = path_dynamics(system.with_payload(1.0), path, s, bounds, elbow)
    hi = pd0.hi[None, :]
    a0 = pd0.p0 / hi
    a1 = (pd1.p0 - pd0.p0) / hi
    Py0 = pd0.P[:, :, 2:] / hi[:, :, None]
    Py1 = pd1.P[:, :, 2:] / hi[:, :, None]
    if not np.allclose(Py0, Py1, rtol=1e-9, atol=1e-12):
        raise SolverError("static capacity: the internal-force directions depend on the payload")
    coef = np.maximum(np.abs(pd0.P / hi[:, :, None]).max(axis=2),
                      np.abs(pd1.P / hi[:, :, None]).max(axis=2))
    return a0, a1, Py0, pd0.row_names, coef < FIXED_ROW_TOL


def _capacity_single(a0: np.ndarray, a1: np.ndarray) -> tuple[float, np.ndarray]:
    """max m with -1 <= a0 + m a1 <= 1 (rows of one pose): (m, binding rows mask)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(a1 > 0, (1.0 - a0) / a1, np.where(a1 < 0, (-1.0 - a0) / a1, np.inf))
    m = float(np.min(up))
    return m, up <= m + 1e-9 * max(1.0, abs(m))


def _capacity_lp(a0: np.ndarray, a1: np.ndarray, Py: np.ndarray) -> tuple[float, np.ndarray]:
    """max m over (m, y) with -1 <= a0 + m a1 + Py y <= 1 (HiGHS): (m, binding rows mask)."""
    k = Py.shape[1]
    A = np.hstack([a1[:, None], Py])
    res = linprog(np.r_[-1.0, np.zeros(k)], A_ub=np.vstack([A, -A]),
                  b_ub=np.r_[1.0 - a0, 1.0 + a0],
                  bounds=[(-STATIC_CAP_KG, STATIC_CAP_KG)] + [(None, None)] * k, method="highs")
    if res.status != 0:
        raise SolverError(f"static capacity LP: HiGHS failed: {res.message}")
    m = float(res.x[0])
    if m >= STATIC_CAP_KG * (1 - 1e-9):
        return math.inf, np.zeros(a0.size, dtype=bool)
    # binding rows: those with a nonzero multiplier (the ones that stop m from growing)
    marg = np.asarray(res.ineqlin.marginals)
    r = a0.size
    return m, (np.abs(marg[:r]) + np.abs(marg[r:])) > 1e-9


def _capacity_circuits(a0: np.ndarray, a1: np.ndarray, Py: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """max m over (m, y) with -1 <= a0 + m a1 + Py y <= 1 at every pose at once, by the circuits
    of Py's rows (planning/projection_kernels.py; `_capacity_lp` is the HiGHS form of the same
    LP, kept as the independent check in the tests): (capacities, binding rows)."""
    n, r, k = Py.shape
    scale = np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)  # as the projection does
    subsets = np.array(list(itertools.combinations(range(r), k + 1)), dtype=np.int64)
    upper, lower, binding = pk.capacity_circuits(np.ascontiguousarray(a0), np.ascontiguousarray(a1),
                                                 np.ascontiguousarray(Py / scale), subsets,
                                                 STATIC_CAP_KG)
    bad = np.flatnonzero(lower > upper * (1 + 1e-12) + 1e-12)
    if bad.size:
        raise SolverError(f"static capacity: no payload in [-{STATIC_CAP_KG:g}, {STATIC_CAP_KG:g}] kg "
                          f"holds pose {int(bad[0])} (rows contradict each other)")
    caps = np.where(upper >= STATIC_CAP_KG * (1 - 1e-9), np.inf, upper)
    binding[~np.isfinite(caps)] = False
    return caps, binding


def static_capacity(system: System, path: WorkpiecePath, bounds: BoundsLike = None, *,
                    gridpoints: int = DEFAULT_GRIDPOINTS, s: np.ndarray | None = None,
                    family: PayloadFamily | None = None,
                    elbow: dict[str, int] | None = None) -> StaticCapacity:
    """Static holding capacity [kg] at each pose of `path`.

    Args:
        system: the system (its payload does not matter).
        path: the workpiece path.
        bounds: a Bounds value, a sequence of Bound objects or None (the defaults).
        gridpoints: the poses: a grid of this size, or `s` itself, or the grid of `family`
            (whose dynamics are then used instead of Pinocchio).
        elbow: the arms' elbow branches (None: the path's or automatic).

    Returns:
        The StaticCapacity per pose, with the binding bounds.

    Raises:
        LimitError (bad bounds), PathError, SolverError.
    """
    bounds = Bounds.of(system, bounds)
    if family is not None:
        s = family.s
    s = path.grid(int(gridpoints)) if s is None else path.check_s(s)
    a0, a1, Py, names, fixed = _affine_rows(system, path, s, bounds, elbow, family)
    caps = np.empty(s.size)
    binding: list[tuple[str, ...]] = []
    fixed_caps = np.full(s.size, np.inf)
    fixed_binding: list[tuple[str, ...]] = []
    if Py.shape[2] > 0:  # the pair: all poses at once on the compiled circuits (1-D projection)
        lp_caps, lp_bind = _capacity_circuits(a0, a1, Py)
    for j in range(s.size):
        rows = np.flatnonzero(fixed[j])
        names_j: tuple[str, ...] = ()
        if rows.size:
            m, mask = _capacity_single(a0[j, rows], a1[j, rows])
            fixed_caps[j] = m
            names_j = tuple(names[rows[i]] for i in np.flatnonzero(mask))
        fixed_binding.append(names_j)
        if Py.shape[2] == 0:
            m, mask = _capacity_single(a0[j], a1[j])
        else:
            m, mask = lp_caps[j], lp_bind[j]
        caps[j] = m
        binding.append(tuple(names[i] for i in np.flatnonzero(mask)))
    return StaticCapacity(s=s, capacity_kg=caps, bounds=tuple(binding),
                          fixed_capacity_kg=fixed_caps, fixed_bounds=tuple(fixed_binding))

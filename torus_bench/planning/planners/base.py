"""The planner interface: a planner turns PathDynamics into a PhaseProfile x(s) = s'^2 on the grid.

Planners are chosen by name (`get_planner`); each returns the same PhaseProfile type and raises
InfeasibleError (with s* and the blocking bounds) instead of returning a status to check.
"""

from __future__ import annotations

import abc
import functools
import importlib
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from torus_bench.errors import InfeasibleError, UnknownChoiceError
from torus_bench.planning import projection_kernels as pk
from torus_bench.planning.lp import INF, LPBatch, LPSolver, solve_batch
from torus_bench.planning.problem import PathDynamics
from torus_bench.planning.projection import circuit_subsets, rank_deficient
from torus_bench.planning.segments import SegmentRows

X_CAP = 1e6  # [1/s^2 in s units] cap on s'^2 so that no LP is unbounded
# Above this many (k + 1)-subsets of rows the circuits are not enumerated and the minimax LPs
# decide instead (the Panda pair: k = 6, ~50 rows, C(54, 7) = 1.8e8; the planar pair's largest
# is C(36, 4) = 58905, which stays on the circuits). At 2e6 the UR5 pair (C(r, 7) just below it)
# spent 189 s of a 194 s plan at N = 40 enumerating them.
MAX_CIRCUIT_SUBSETS = 200_000
# How `ra` and `ni` solve their sequential LPs: compiled 2-variable kernels on the exact (u, x)
# polygons (torus_bench.planning.kernels), or the lifted LPs in (u, x, y) by ProxSuite from Python.
LP_ENGINES = ("kernel", "proxsuite")


@dataclass(frozen=True)
class PhaseProfile:
    """The planned motion in the phase plane: x = s'^2 at grid points s (n,), u = s'' per
    segment (n-1,), and the maximum velocity curve x_mvc (n,) when the planner computed it."""

    planner: str
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    mvc: np.ndarray | None = None
    info: dict[str, object] = field(default_factory=dict)


class Planner(abc.ABC):
    name: str = ""

    def __init__(self, solver: LPSolver | None = None, lp: str = "kernel") -> None:
        self.solver = solver or LPSolver()
        self.lp = lp
        # locate s* and the blocking bounds when infeasible (static LPs along the path); a
        # search that only needs the verdict turns it off
        self.locate = True

    @property
    def lp(self) -> str:
        """The LP engine of the sequential passes (one of LP_ENGINES; `toppra` ignores it)."""
        return self._lp_engine

    @lp.setter
    def lp(self, lp: str) -> None:
        if lp not in LP_ENGINES:
            raise UnknownChoiceError("lp", lp, LP_ENGINES)
        self._lp_engine = lp

    @abc.abstractmethod
    def plan(self, pd: PathDynamics, rows: SegmentRows) -> PhaseProfile:
        """Rest-to-rest time-optimal profile; raises InfeasibleError."""

    def check_feasible(self, pd: PathDynamics, rows: SegmentRows) -> None:
        """Raise InfeasibleError if no rest-to-rest motion exists; planners that can decide
        this without the whole profile override it."""
        self.plan(pd, rows)


_REGISTRY: dict[str, str] = {
    "ra": "torus_bench.planning.planners.ra:ReachabilityPlanner",
    "ni": "torus_bench.planning.planners.ni:IntegrationPlanner",
    "toppra": "torus_bench.planning.planners.toppra_baseline:ToppraPlanner",
    "copp": "torus_bench.planning.planners.copp_baseline:CoppPlanner",
}


def planner_names() -> tuple[str, ...]:
    """Names of the registered planners, for `plan(planner=...)`.

    Args:
        none.

    Returns:
        ('ra', 'ni', 'toppra', 'copp'): a planner may still need its optional package.

    Raises:
        nothing.
    """
    return tuple(_REGISTRY)


def require_planner(name: str) -> None:
    """Raise before any work if planner `name` is unknown or cannot load (a baseline whose
    package is missing raises MissingPackageError naming it)."""
    if name not in _REGISTRY:
        raise UnknownChoiceError("planner", name, planner_names())
    importlib.import_module(_REGISTRY[name].split(":")[0])


def get_planner(name: str, solver: LPSolver | None = None, lp: str = "kernel") -> Planner:
    if name not in _REGISTRY:
        raise UnknownChoiceError("planner", name, planner_names())
    module, cls = _REGISTRY[name].split(":")
    # a registered planner whose module is missing fails loudly (ModuleNotFoundError names it)
    planner_cls = getattr(importlib.import_module(module), cls)
    return planner_cls(solver, lp)


def maximum_velocity_curve(rows: SegmentRows, solver: LPSolver) -> np.ndarray:
    """x_mvc(s_j) = max s'^2 such that some (u, y) meets the bounds at s_j: one LP in x per
    grid point (no bisection), all solved in parallel. -1 where no x >= 0 is feasible."""
    n, r, nz = rows.Cp.shape
    cost = np.zeros((n, nz))
    cost[:, 1] = -1.0
    lb = np.full((n, nz), -INF)
    ub = np.full((n, nz), INF)
    lb[:, 1] = 0.0
    ub[:, 1] = X_CAP
    results = solve_batch(LPBatch(cost, rows.Cp, rows.lp, rows.up, lb, ub), solver)
    return np.array([res.point[1] if res.feasible else -1.0 for res in results])


def minimax_ratios(Cp: np.ndarray, up: np.ndarray, fixed: np.ndarray,
                   solver: LPSolver, gap_tol: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For each sample, min over y of the largest |row|/bound with (u, x) fixed: (t, y).

    Cp (n, r, 2+k) and up (n, r) are scaled point rows (row value = Cp z + 1 - up, bound 1);
    fixed (n, 2) holds (u, x). Minimise t s.t. -t <= c + Cy y <= t: one LP per sample, all
    solved in parallel. Single arms (k = 0) need no LP. t is always attained by the returned y
    (verified); with a loose `gap_tol` it may exceed the true minimum by that relative amount.
    """
    n, r, nz = Cp.shape
    k = nz - 2
    c = np.einsum("nrk,nk->nr", Cp[:, :, :2], fixed) + (1.0 - up)  # row values at y = 0
    if k == 0:
        return np.max(np.abs(c), axis=1), np.zeros((n, 0))
    Cy = Cp[:, :, 2:]
    ones = np.ones((n, r, 1))
    C = np.concatenate([np.concatenate([Cy, -ones], axis=2), np.concatenate([Cy, ones], axis=2)], axis=1)
    lo = np.concatenate([np.full((n, r), -INF), -c], axis=1)
    hi = np.concatenate([-c, np.full((n, r), INF)], axis=1)
    lb = np.tile(np.concatenate([np.full(k, -INF), [0.0]]), (n, 1))
    ub = np.full((n, k + 1), INF)
    cost = np.zeros((n, k + 1))
    cost[:, -1] = 1.0
    results = solve_batch(LPBatch(cost, C, lo, hi, lb, ub), solver, gap_tol=gap_tol)
    if not all(res.feasible for res in results):  # cannot happen: a large t is always feasible
        raise RuntimeError("minimax LP reported infeasible")
    z = np.array([res.z for res in results])
    return z[:, -1], z[:, :k]


def minimax_by_circuits(Cp: np.ndarray, up: np.ndarray, fixed: np.ndarray, solver: LPSolver,
                        gap_tol: float | None = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """`minimax_ratios` (the same answer: t and a y attaining it), from the circuits
    (projection_kernels.minimax_circuits, exact, compiled). Where the tight rows leave y
    underdetermined, the remaining rows are minimised over the tight rows' affine set (the same
    circuits in fewer dimensions); what is left after that (or where Py loses rank) is solved
    by the LPs (to `gap_tol`: any y near the minimax is a valid choice, the fine-grid check
    judges it)."""
    n, r, nz = Cp.shape
    if nz == 2 or math.comb(r, nz - 1) > MAX_CIRCUIT_SUBSETS:
        return minimax_ratios(Cp, up, fixed, solver, None if nz == 2 else gap_tol)
    c = np.einsum("nrk,nk->nr", Cp[:, :, :2], fixed) + (1.0 - up)
    t, y = _minimax_rec(c, Cp[:, :, 2:])
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        t[bad], y[bad] = minimax_ratios(Cp[bad], up[bad], fixed[bad], solver, gap_tol)
    return t, y


@functools.cache
def _lexicographic_subsets(r: int, k: int) -> np.ndarray:
    """The (k + 1)-subsets of r rows in itertools order (the minimax's ties are resolved in
    this order). Cached: do not write into it."""
    return np.array(list(itertools.combinations(range(r), k + 1)), dtype=np.int64).reshape(-1, k + 1)


def _minimax_rec(c: np.ndarray, Py: np.ndarray, depth: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """min_y max |c + Py y| per sample by circuits; t = inf where unresolved. The samples
    the circuits leave open are reduced to their tight rows' affine set and solved again,
    grouped by the reduced problem's shape (one compiled call per shape, not per sample)."""
    n, r, k = Py.shape
    subsets = _lexicographic_subsets(r, k)
    t, y, ok, tight, target = pk.minimax_circuits(np.ascontiguousarray(c), np.ascontiguousarray(Py),
                                                  subsets)
    groups: dict[tuple[int, int], list[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]] = {}
    for i in np.flatnonzero(~ok).tolist():  # Python ints, as the groups hold
        if depth >= 3 or not tight[i].any():  # no circuit (Py without rank): the LP decides
            t[i] = np.inf
            continue
        # y = y_t + N w: the tight rows hold at +-t; minimise the other rows over w
        A = Py[i, tight[i]]
        y_t = np.linalg.lstsq(A, target[i, tight[i]] - c[i, tight[i]], rcond=None)[0]
        _, sv, vt = np.linalg.svd(A)
        rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size else 0
        N = vt[rank:].T
        free = ~tight[i]
        if N.shape[1] == 0 or not free.any():
            t[i] = np.inf
            continue
        c2 = c[i, free] + Py[i, free] @ y_t
        Py2 = Py[i, free] @ N
        groups.setdefault(Py2.shape, []).append((i, y_t, N, c2, Py2))
    for members in groups.values():
        t2, w = _minimax_rec(np.stack([m[3] for m in members]), np.stack([m[4] for m in members]),
                             depth + 1)
        for (i, y_t, N, _, _), t2_i, w_i in zip(members, t2, w, strict=True):
            if np.isfinite(t2_i) and t2_i <= t[i] * (1 + 1e-9) + 1e-12:
                y[i] = y_t + N @ w_i
            else:
                t[i] = np.inf
    return t, y


def blocking_bounds(pd: PathDynamics, rows: SegmentRows, j: int, solver: LPSolver) -> list[str]:
    """The bounds that cannot be met holding the pose at grid point j at rest (u = x = 0):
    the rows at the minimax ratio (from the circuits; LPs only where they leave y open)."""
    t_, y_ = minimax_by_circuits(rows.Cp[j:j + 1], rows.up[j:j + 1], np.zeros((1, 2)), solver)
    t = float(t_[0])
    z = np.concatenate([[0.0, 0.0], y_[0]])
    ratio = np.abs(rows.Cp[j] @ z + (1.0 - rows.up[j]))
    return [pd.row_names[i] for i in np.flatnonzero(ratio >= max(t, 1e-12) * (1 - 1e-6))]


def static_ratios(pd: PathDynamics, rows: SegmentRows, solver: LPSolver,
                  gap_tol: float | None = None) -> np.ndarray:
    """Best achievable max |row|/bound holding each grid pose at rest (>1: cannot hold).

    By LP duality min_y max |c + Py y| = max over circuits mu of Py's rows (sum |mu| = 1) of
    |mu^T c|, so with free internal forces the ratio is read off the compiled circuit strips
    (exact, all poses at once); where Py loses rank (no circuits) the minimax LPs decide."""
    if rows.k > 0:
        ratios = circuit_ratios(rows.Cp, rows.up)
        if ratios is not None:
            return ratios
    return minimax_ratios(rows.Cp, rows.up, np.zeros((pd.n, 2)), solver, gap_tol)[0]


def circuit_ratios(Cp: np.ndarray, up: np.ndarray) -> np.ndarray | None:
    """max |row| at rest minimised over the free y, from the circuits (None: Py rank-deficient
    somewhere, use the LP)."""
    n, r, nz = Cp.shape
    k = nz - 2
    if math.comb(r, k + 1) > MAX_CIRCUIT_SUBSETS:
        return None
    Py = Cp[:, :, 2:]
    Py = Py / np.linalg.norm(Py, axis=1, keepdims=True).clip(min=1e-300)
    if np.any(rank_deficient(Py)):
        return None
    subsets = circuit_subsets(r, k)  # the order does not matter for the largest |mu^T c|
    _, h = pk.circuit_strips(np.ascontiguousarray(Cp[:, :, :2]), np.ascontiguousarray(1.0 - up),
                             np.ascontiguousarray(Py), subsets)
    # strip s: rows 2s, 2s + 1 with h = 1 -/+ mu^T c at (u, x) = 0; dropped subsets give 1, 1
    return np.max(np.abs(1.0 - h), axis=1)


def infeasible(pd: PathDynamics, rows: SegmentRows, from_index: int, planner: str | Planner,
               solver: LPSolver, message: str) -> InfeasibleError:
    """Locate s*: the pose at or after `from_index` that is hardest to hold at rest (unless
    the planner was told not to: then s* is where it failed and no bounds are named)."""
    if isinstance(planner, Planner):
        if not planner.locate:
            return InfeasibleError(message, s_star=float(pd.s[from_index]), planner=planner.name)
        planner = planner.name
    # 0.1% is plenty to find the hardest pose; the blocking rows there are found exactly
    ratios = static_ratios(pd, rows, solver, gap_tol=1e-3)
    j = from_index + int(np.argmax(ratios[from_index:]))
    return InfeasibleError(message, s_star=float(pd.s[j]), bounds=blocking_bounds(pd, rows, j, solver),
                           planner=planner)

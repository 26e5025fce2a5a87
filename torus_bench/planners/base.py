"""The planner interface: a planner turns PathDynamics into a Profile x(s) = s'^2 on the grid.

Planners are chosen by name (`get_planner`); each returns the same Profile type and raises
InfeasibleError (with s* and the blocking bounds) instead of returning a status to check.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from torus_bench.errors import InfeasibleError, UnknownChoiceError
from torus_bench.lp import INF, LPSolver, solve_batch
from torus_bench.planners.segments import SegmentRows
from torus_bench.problem import PathDynamics

X_CAP = 1e6  # [1/s^2 in s units] cap on s'^2 so that no LP is unbounded


@dataclass(frozen=True)
class Profile:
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

    def __init__(self, solver: LPSolver | None = None) -> None:
        self.solver = solver or LPSolver()

    @abc.abstractmethod
    def plan(self, pd: PathDynamics, rows: SegmentRows) -> Profile:
        """Rest-to-rest time-optimal profile; raises InfeasibleError."""


_REGISTRY: dict[str, str] = {
    "ra": "torus_bench.planners.ra:ReachabilityPlanner",
    "ni": "torus_bench.planners.ni:IntegrationPlanner",
    "toppra": "torus_bench.planners.toppra_baseline:ToppraPlanner",
}


def planner_names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get_planner(name: str, solver: LPSolver | None = None) -> Planner:
    import importlib

    if name not in _REGISTRY:
        raise UnknownChoiceError("planner", name, planner_names())
    module, cls = _REGISTRY[name].split(":")
    try:
        planner_cls = getattr(importlib.import_module(module), cls)
    except ModuleNotFoundError as exc:
        raise UnknownChoiceError("planner", name, [p for p in _REGISTRY if p != name]) from exc
    return planner_cls(solver)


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
    results = solve_batch(cost, rows.Cp, rows.lp, rows.up, lb, ub, solver)
    return np.array([res.z[1] if res.feasible else -1.0 for res in results])


def minimax_ratio(Cp: np.ndarray, lp: np.ndarray, up: np.ndarray, fixed: np.ndarray,
                  solver: LPSolver) -> tuple[float, np.ndarray]:
    """min over y of the largest |row|/bound at one sample with (u, x) fixed: (t, y).

    Rows are scaled to [-1, 1]: with c = rows at y = 0, minimise t s.t. -t <= c + Cy y <= t
    """
    r, nz = Cp.shape
    k = nz - 2
    c = Cp[:, :2] @ fixed + (1.0 - up)  # row value at y = 0 (up = 1 - p0 in scaled rows)
    if k == 0:
        return float(np.max(np.abs(c))), np.zeros(0)
    Cy = Cp[:, 2:]
    ones = np.ones((r, 1))
    C = np.vstack([np.hstack([Cy, -ones]), np.hstack([Cy, ones])])
    lo = np.concatenate([np.full(r, -INF), -c])
    hi = np.concatenate([-c, np.full(r, INF)])
    lb = np.concatenate([np.full(k, -INF), [0.0]])
    ub = np.full(k + 1, INF)
    cost = np.zeros(k + 1)
    cost[-1] = 1.0
    res = solver.solve(cost, C, lo, hi, lb, ub)
    if not res.feasible:  # cannot happen: t large is always feasible
        raise RuntimeError("minimax LP reported infeasible")
    return float(res.z[-1]), res.z[:k]


def blocking_bounds(pd: PathDynamics, rows: SegmentRows, j: int, solver: LPSolver) -> list[str]:
    """The bounds that cannot be met holding the pose at grid point j at rest (u = x = 0):
    the rows at the minimax ratio."""
    t, y = minimax_ratio(rows.Cp[j], rows.lp[j], rows.up[j], np.zeros(2), solver)
    z = np.concatenate([[0.0, 0.0], y])
    ratio = np.abs(rows.Cp[j] @ z + (1.0 - rows.up[j]))
    return [pd.row_names[i] for i in np.flatnonzero(ratio >= max(t, 1e-12) * (1 - 1e-6))]


def static_ratios(pd: PathDynamics, rows: SegmentRows, solver: LPSolver) -> np.ndarray:
    """Best achievable max |row|/bound holding each grid pose at rest (>1: cannot hold)."""
    return np.array([minimax_ratio(rows.Cp[j], rows.lp[j], rows.up[j], np.zeros(2), solver)[0]
                     for j in range(pd.n)])


def infeasible(pd: PathDynamics, rows: SegmentRows, from_index: int, planner: str,
               solver: LPSolver, message: str) -> InfeasibleError:
    """Locate s*: the pose at or after `from_index` that is hardest to hold at rest."""
    ratios = static_ratios(pd, rows, solver)
    j = from_index + int(np.argmax(ratios[from_index:]))
    return InfeasibleError(message, s_star=float(pd.s[j]), bounds=blocking_bounds(pd, rows, j, solver),
                           planner=planner)

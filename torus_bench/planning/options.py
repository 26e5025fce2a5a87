"""How a plan is computed, beyond the bounds, the planner and the grid: one value."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from torus_bench.planning.lp import LPSolver

LP_ENGINES: tuple[str, ...] = ("kernel", "proxsuite")


@dataclass(frozen=True)
class PlanOptions:
    """elbow: the arms' elbow branches ({arm: +1 or -1}; None: the path's or automatic);
    solver: the checked LP solver (its statistics are reported; None: a new one per plan);
    lp: the LP engine of `ra` and `ni` ("kernel" or "proxsuite"); max_gridpoints: the largest
    grid the fine check's refinement may reach (None: planning.pipeline's default).

    Args:
        elbow, solver, lp, max_gridpoints: as above.

    Raises:
        Nothing here: planning.pipeline checks them.
    """

    elbow: dict[str, int] | None = None
    solver: LPSolver | None = None
    lp: str = "kernel"
    max_gridpoints: int | None = None

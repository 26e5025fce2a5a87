"""The heaviest object URDF arms carry along a path (issue 22): a bisection on the payload of
a SpatialSystem, every verdict a whole plan_spatial (planner, fine-grid check and refinement).

Assumes feasibility is monotone in the payload near the threshold (a heavier box never helps
the motors or the grips). The answer m* is feasible itself and the bracket's upper end, which
is not, lies within a factor 1 + rel_tol above it: with the default rel_tol = 0.004 a plan at
0.99 m* is feasible and one at 1.01 m* is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from torus_bench.errors import InfeasibleError, PayloadError
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.spatial import SpatialPlan, plan_spatial

DEFAULT_REL_TOL = 0.004
FIRST_GUESS_KG = 10.0
MAX_PAYLOAD_KG = 1e4  # a bracket that has not closed by here is refused


@dataclass(frozen=True)
class SpatialPayloadResult:
    """max_payload [kg] (feasible), infeasible_above [kg] (the smallest payload found
    infeasible), where and why the heavier one fails (`limiting_s`, `limiting_bounds`), the
    duration [s] at the maximum and the number of plans made."""

    system: str
    path_name: str
    planner: str
    gridpoints: int
    max_payload: float
    infeasible_above: float
    limiting_s: float
    limiting_bounds: tuple[str, ...]
    duration_at_max: float
    evaluations: int

    def as_dict(self) -> dict[str, object]:
        return {"system": self.system, "path_name": self.path_name, "planner": self.planner,
                "gridpoints": self.gridpoints, "max_payload": self.max_payload,
                "infeasible_above": self.infeasible_above, "limiting_s": self.limiting_s,
                "limiting_bounds": list(self.limiting_bounds),
                "duration_at_max": self.duration_at_max, "evaluations": self.evaluations}


def max_payload_spatial(system: SpatialSystem, path: JointPath | ObjectPath,
                        bounds: Bounds | None = None, *, planner: str = "ra",
                        gridpoints: int = 200, fine: int = 10,
                        rel_tol: float = DEFAULT_REL_TOL) -> SpatialPayloadResult:
    """Largest payload [kg] the system carries along `path` rest to rest (bisection).

    Args:
        system: a SpatialSystem at any payload (the search makes its own: with_payload).
        path: its path (a JointPath for one arm, an ObjectPath for a pair).
        bounds: None: the system's own limits (planning.spatial.spatial_bounds); none of them
            depends on the payload.
        planner, gridpoints, fine: as plan_spatial.
        rel_tol: the bracket [m*, above] closes at above <= (1 + rel_tol) m*.

    Returns:
        SpatialPayloadResult.

    Raises:
        InfeasibleError: not even payload 0 can be carried. PayloadError: the bracket does
        not close below MAX_PAYLOAD_KG, or a bad rel_tol.
    """
    if not (math.isfinite(rel_tol) and 0.0 < rel_tol < 1.0):
        raise PayloadError(f"rel_tol must be in (0, 1), got {rel_tol!r}")
    count = 0

    def attempt(m: float) -> SpatialPlan | InfeasibleError:
        nonlocal count
        count += 1
        try:
            return plan_spatial(system.with_payload(m), path, bounds, planner=planner,
                                gridpoints=gridpoints, fine=fine)
        except InfeasibleError as exc:
            return exc

    first = attempt(0.0)
    if isinstance(first, InfeasibleError):
        raise first
    lo, best = 0.0, first
    hi = FIRST_GUESS_KG
    fail = attempt(hi)
    while not isinstance(fail, InfeasibleError):
        lo, best = hi, fail
        hi *= 2.0
        if hi > MAX_PAYLOAD_KG:
            raise PayloadError(f"{system.name} carries more than {MAX_PAYLOAD_KG:g} kg along "
                               f"{getattr(path, 'name', 'the path')}: no maximum found")
        fail = attempt(hi)
    while hi > lo * (1.0 + rel_tol):
        mid = 0.5 * (lo + hi)
        got = attempt(mid)
        if isinstance(got, InfeasibleError):
            hi, fail = mid, got
        else:
            lo, best = mid, got
    return SpatialPayloadResult(
        system=system.name, path_name=getattr(path, "name", ""), planner=planner,
        gridpoints=int(gridpoints), max_payload=lo, infeasible_above=hi,
        limiting_s=fail.s_star, limiting_bounds=fail.bounds, duration_at_max=best.duration,
        evaluations=count)

"""Boundary speeds: the path speed s' [1/s] the motion starts and ends with (0: at rest). No
rows: the planners start and end their passes there; a speed above the maximum velocity
curve at its end is refused before planning (planning/pipeline.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.limits import MAX_BOUNDARY_SPEED
from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows


@dataclass(frozen=True, eq=False)
class BoundarySpeeds(Bound):
    """start, end: s' at s_start and s_end [1/s], finite, 0 <= s' <= MAX_BOUNDARY_SPEED."""

    start: float = 0.0
    end: float = 0.0
    order = 40

    def __post_init__(self) -> None:
        for which, v in (("start speed", self.start), ("end speed", self.end)):
            if not (np.isfinite(v) and 0.0 <= v <= MAX_BOUNDARY_SPEED):
                raise LimitError(f"{which} must be a finite path speed from 0 to "
                                 f"{MAX_BOUNDARY_SPEED:g} 1/s, got {v!r}")

    @property
    def x_start(self) -> float:
        return float(self.start) ** 2

    @property
    def x_end(self) -> float:
        return float(self.end) ** 2

    def rows(self, terms: PathTerms) -> Rows:
        return Rows.empty(terms.n, terms.k)

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        return ()

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        return np.zeros((motion.tau.shape[0], 0))

    def as_dict(self) -> dict[str, object]:
        return {"start_speed": self.start, "end_speed": self.end}

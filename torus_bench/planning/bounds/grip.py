"""The pair's grip bound: a grip model (planning/grip.py: world, bar or a friction cone with
its reserve) as rows in the grip wrenches, which are affine in z."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.errors import TorusBenchError
from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows
from torus_bench.planning.grip import GripModel


@dataclass(frozen=True, eq=False)
class GripWrenches(Bound):
    """Each hand's wrench on the workpiece inside `model`'s set (a bounded model)."""

    model: GripModel
    order = 10

    def rows(self, terms: PathTerms) -> Rows:
        g = self.model.rows(terms.alpha, terms.hands)
        if not g.names:
            return Rows.empty(terms.n, terms.k)
        # centred: |L w - c| <= h with w = G z + g0
        return Rows(np.einsum("nrc,nck->nrk", g.L, terms.G),
                    np.einsum("nrc,nc->nr", g.L, terms.g0) - g.centre, g.half, g.names)

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        return self.model.rows(np.zeros(1), hands).names

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        if motion.bar_angle is None:
            raise TorusBenchError("a trajectory with grip rows needs its workpiece angles")
        return self.model.rows(motion.bar_angle, motion.hands).ratios(motion.grip)

    def as_dict(self) -> dict[str, object]:
        return self.model.as_dict()

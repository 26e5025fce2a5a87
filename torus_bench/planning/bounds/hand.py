"""Grip bounds of URDF arms holding one object: each hand's wrench on the object, in its hand
frame, inside a box. The spatial analogue of GripWrenches (planning/bounds/grip.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows

FORCE_COMPONENTS = ("fx", "fy", "fz")
MOMENT_COMPONENTS = ("mx", "my", "mz")
HAND_COMPONENTS = FORCE_COMPONENTS + MOMENT_COMPONENTS  # the order of each hand's 6 columns


@dataclass(frozen=True, eq=False)
class HandWrenches(Bound):
    """|f_c| <= force_limit [N] and |m_c| <= moment_limit [N m] for every component c of every
    hand's wrench on the object, in the hand frame's axes, the moment about the hand frame's
    origin (None: that half unbounded).

    Box-shaped: each of the 6 components is bounded on its own (|fx|, |fy|, |fz| <= F, not
    |f| <= F), so the rows stay linear and the check judges exactly what the rows hold; a
    friction cone for pad grips is not modelled here. Terms' G holds the wrenches as 6
    columns per hand (HAND_COMPONENTS) in `hands` order.

    Raises:
        LimitError: a limit that is not a finite number > 0.
    """

    force_limit: float | None = None
    moment_limit: float | None = None
    order = 11

    def __post_init__(self) -> None:
        for name, value in (("force_limit", self.force_limit), ("moment_limit", self.moment_limit)):
            if value is not None and (not isinstance(value, int | float) or isinstance(value, bool)
                                      or not math.isfinite(value) or value <= 0):
                raise LimitError(f"{name} must be a finite value > 0, got {value!r}")

    def _columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounded component indices within a hand's 6 and their limits."""
        idx, lim = [], []
        if self.force_limit is not None:
            idx += [0, 1, 2]
            lim += [float(self.force_limit)] * 3
        if self.moment_limit is not None:
            idx += [3, 4, 5]
            lim += [float(self.moment_limit)] * 3
        return np.array(idx, dtype=int), np.array(lim)

    def _all(self, hands: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        idx, lim = self._columns()
        cols = np.concatenate([6 * h + idx for h in range(len(hands))]).astype(int)
        return cols, np.tile(lim, len(hands))

    def rows(self, terms: PathTerms) -> Rows:
        cols, lim = self._all(terms.hands)
        if not cols.size:
            return Rows.empty(terms.n, terms.k)
        if terms.G.shape[1] != 6 * len(terms.hands):
            raise LimitError("hand wrench bounds need 6 wrench components per hand (a spatial pair)")
        return Rows(terms.G[:, cols].copy(), terms.g0[:, cols].copy(), lim,
                    self.check_names(terms.hands))

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        idx, _ = self._columns()
        return tuple(f"{h} grip {HAND_COMPONENTS[c]}" for h in hands for c in idx)

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        cols, lim = self._all(motion.hands)
        if not cols.size:
            return np.zeros((motion.tau.shape[0], 0))
        return np.abs(motion.grip[:, cols]) / lim[None, :]

    def as_dict(self) -> dict[str, object]:
        return {"grip": "hand box", "force_limit": self.force_limit,
                "moment_limit": self.moment_limit}

"""Joint speed and acceleration bounds. Along the path q_j' = q_j,s s' and
q_j'' = q_j,s u + q_j,ss x, so |q_j'| <= v_j is |q_j,s^2 x| <= v_j^2 (exact: x >= 0) and
|q_j''| <= a_j is |q_j,s u + q_j,ss x| <= a_j (planning/limits.py). Joints with an infinite
limit have no row."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows


def _checked(name: str, joints: tuple[str, ...], values: np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (len(joints),) or np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise LimitError(f"{name} must be > 0 (inf: none), one per joint ({', '.join(joints)}), "
                         f"got {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class JointSpeeds(Bound):
    """|q_j'| <= velocity_j [rad/s] for the `joints` (the limited joints' order)."""

    joints: tuple[str, ...]
    velocity: np.ndarray
    order = 20

    def __post_init__(self) -> None:
        _checked("joint velocity limit", self.joints, self.velocity)

    @property
    def limited(self) -> np.ndarray:
        return np.flatnonzero(np.isfinite(self.velocity))

    def rows(self, terms: PathTerms) -> Rows:
        j = self.limited
        if not j.size:
            return Rows.empty(terms.n, terms.k)
        P = np.zeros((terms.n, j.size, 2 + terms.k))
        P[:, :, 1] = terms.joint_q_s[:, j] ** 2
        return Rows(P, np.zeros((terms.n, j.size)), self.velocity[j] ** 2,
                    self.check_names(terms.hands))

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(f"{self.joints[j]} speed" for j in self.limited)

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        j = self.limited
        return np.abs(motion.joint_qd[:, j]) / self.velocity[j]

    def row_ratio(self, row: int, qd: np.ndarray) -> np.ndarray:
        """ratios' column `row` from its joint's speeds alone (M,): the same numbers."""
        return np.abs(qd) / self.velocity[self.limited[row]]


@dataclass(frozen=True, eq=False)
class JointAccelerations(Bound):
    """|q_j''| <= acceleration_j [rad/s^2] for the `joints`."""

    joints: tuple[str, ...]
    acceleration: np.ndarray
    order = 30

    def __post_init__(self) -> None:
        _checked("joint acceleration limit", self.joints, self.acceleration)

    @property
    def limited(self) -> np.ndarray:
        return np.flatnonzero(np.isfinite(self.acceleration))

    def rows(self, terms: PathTerms) -> Rows:
        j = self.limited
        if not j.size:
            return Rows.empty(terms.n, terms.k)
        P = np.zeros((terms.n, j.size, 2 + terms.k))
        P[:, :, 0] = terms.joint_q_s[:, j]
        P[:, :, 1] = terms.joint_q_ss[:, j]
        return Rows(P, np.zeros((terms.n, j.size)), self.acceleration[j].astype(float),
                    self.check_names(terms.hands))

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(f"{self.joints[j]} acceleration" for j in self.limited)

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        j = self.limited
        return np.abs(motion.joint_qdd[:, j]) / self.acceleration[j]

    def row_ratio(self, row: int, qdd: np.ndarray) -> np.ndarray:
        """ratios' column `row` from its joint's accelerations alone (M,): the same numbers."""
        return np.abs(qdd) / self.acceleration[self.limited[row]]

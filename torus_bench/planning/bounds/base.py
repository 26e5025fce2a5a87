"""The bound protocol: every bound yields its rows for a path's dynamics and judges a motion.

A planner sees only rows |P z + p0| <= hi in z = (u, x, y), u = s'', x = s'^2 and y the free
internal-force coordinates (problem.py). A `Bound` makes its rows from the `PathTerms` (what
is affine in z at the samples: torques, grip wrenches, joint derivatives, motor speeds) and
judges the TRUE bound on a `CheckSamples` (the fine grid's motion, by inverse dynamics), which
may differ from its rows (a linear motor's rows are tangent cuts of its envelope). Rows and
judged columns come in the same order, named by `check_names`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Rows:
    """A block of bounded rows: P (n, r, 2+k), p0 (n, r), hi (r,), names."""

    P: np.ndarray
    p0: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]

    @staticmethod
    def empty(n: int, k: int) -> Rows:
        return Rows(np.zeros((n, 0, 2 + k)), np.zeros((n, 0)), np.zeros(0), ())


@dataclass(frozen=True)
class PathTerms:
    """What is affine in z = (u, x, y) at n samples of a path, for the bounds' rows.

    T, t0: motor torques tau = T z + t0 (n, p, 2+k), (n, p); G, g0: grip wrenches (n, 3 h, 2+k),
    (n, 3 h) of `hands`; alpha (n,): the workpiece angle (the grip models' axes); joint_q_s,
    joint_q_ss (n, j): path derivatives of the limited joints; motor_s (n, p) = B^T q_s (each
    motor's speed per unit s'); tangent_x (n,) or None: the linear envelope's tangent points,
    clipped at tangent_cap (a number or one per sample) x each motor's no-load s'^2."""

    T: np.ndarray
    t0: np.ndarray
    G: np.ndarray
    g0: np.ndarray
    alpha: np.ndarray
    hands: tuple[str, ...]
    joint_q_s: np.ndarray
    joint_q_ss: np.ndarray
    motor_s: np.ndarray
    tangent_x: np.ndarray | None = None
    tangent_cap: float | np.ndarray | None = None  # None: planning.limits.TANGENT_CAP

    @property
    def n(self) -> int:
        return int(self.T.shape[0])

    @property
    def k(self) -> int:
        return int(self.T.shape[2]) - 2


@dataclass(frozen=True)
class CheckSamples:
    """A motion at M fine samples, as the check judges it: tau (M, p) [N m], motor_speed (M, p)
    [rad/s], grip (M, 3 h) wrenches of `hands`, bar_angle (M,) [rad] (None for a single arm),
    joint_qd, joint_qdd (M, j) of the limited joints [rad/s, rad/s^2]."""

    tau: np.ndarray
    motor_speed: np.ndarray
    grip: np.ndarray
    bar_angle: np.ndarray | None
    hands: tuple[str, ...]
    joint_qd: np.ndarray
    joint_qdd: np.ndarray


class Bound(abc.ABC):
    """One kind of bound. Subclasses are frozen dataclasses that check their numbers when made.

    `order` places a bound's rows among the others (motors 0, grips 10, joint speeds 20,
    joint accelerations 30; a new kind takes a number of its own). A plan takes any number of
    them (`plan(system, path, [bound, ...])` or `Bounds.with_extra`).

    Args:
        A subclass's fields (its numbers).

    Raises:
        LimitError from a subclass whose numbers are bad.
    """

    order: int = 100

    @abc.abstractmethod
    def rows(self, terms: PathTerms) -> Rows:
        """Its rows |P z + p0| <= hi at the samples of `terms`."""

    @abc.abstractmethod
    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        """Names of the columns `ratios` returns (and of its rows, but for motor cuts)."""

    @abc.abstractmethod
    def ratios(self, motion: CheckSamples) -> np.ndarray:
        """The true bound as |value| / bound (M, r): <= 1 inside."""

    def as_dict(self) -> dict[str, object]:
        """The bound's numbers, for results."""
        return {}

"""A generated family of paths: short straight moves of the bar, centred on the cells of an
(x, z) grid, in given directions, with the bar's angle fixed (a capacity map needs no
hand-written path files).

A line from centre - length/2 d to centre + length/2 d (d = (cos direction, sin direction)) is
a clamped cubic B-spline through 4 evenly spaced collinear control points: the bar centre moves
at constant speed in s on [0, 1], so s is the fraction of the move. Nothing here checks reach:
a line the arms cannot follow is still a path (the study that uses it reports the failure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.paths.path import BSplinePath


@dataclass(frozen=True)
class GridRange:
    """`count` evenly spaced values from `start` to `stop` [m] (count 1: start alone)."""

    start: float
    stop: float
    count: int

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            raise LimitError(f"range ends must be finite, got {self.start!r}:{self.stop!r}")
        if isinstance(self.count, bool) or int(self.count) != self.count or self.count < 1:
            raise LimitError(f"range count must be an integer >= 1, got {self.count!r}")
        if self.count > 1 and not self.stop > self.start:
            raise LimitError(f"range needs min < max when count > 1, got {self.start:g}:{self.stop:g}")
        if self.count == 1 and self.stop != self.start:
            raise LimitError(f"range with count 1 needs min = max, got {self.start:g}:{self.stop:g}")

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, int(self.count))

    @staticmethod
    def parse(text: str, what: str = "range") -> GridRange:
        """'MIN:MAX:COUNT' (e.g. '-0.6:0.6:13') -> GridRange; bad text raises LimitError."""
        parts = text.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise LimitError(f"{what} must be MIN:MAX:COUNT (e.g. -0.6:0.6:13), got {text!r}") from None
        try:
            return GridRange(start, stop, count)
        except LimitError as exc:
            raise LimitError(f"{what}: {exc}") from None


@dataclass(frozen=True)
class LineSpec:
    """One move of the family: centre (x, z) [m], direction [rad from +x], length [m], bar
    angle alpha [rad] (fixed along the move)."""

    x: float
    z: float
    direction: float
    length: float
    alpha: float

    @property
    def name(self) -> str:
        deg = math.degrees(self.direction)
        return (f"line_x{self.x:+.3f}_z{self.z:+.3f}_d{deg:+07.2f}_l{self.length:.3f}"
                f"_a{self.alpha:+.3f}")

    def path(self) -> BSplinePath:
        if not (self.length > 0 and math.isfinite(self.length)):
            raise LimitError(f"line length must be a finite value > 0 m, got {self.length!r}")
        d = np.array([math.cos(self.direction), math.sin(self.direction)])
        start = np.array([self.x, self.z]) - 0.5 * self.length * d
        cp = [[*(start + f * self.length * d), self.alpha] for f in (0.0, 1 / 3, 2 / 3, 1.0)]
        deg = math.degrees(self.direction)
        return BSplinePath(np.array(cp), 3, name=self.name,
                           description=f"straight move of {self.length:g} m at {deg:g} deg through "
                                       f"({self.x:g}, {self.z:g}) m, bar angle {self.alpha:g} rad")


def line_family(x: GridRange, z: GridRange, directions: list[float], length: float,
                alpha: float = 0.0) -> list[LineSpec]:
    """Every (z, x, direction) combination, z outermost."""
    if not directions:
        raise LimitError("a line family needs at least one direction")
    return [LineSpec(float(xi), float(zi), float(d), float(length), float(alpha))
            for zi in z.values for xi in x.values for d in directions]

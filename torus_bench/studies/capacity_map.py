"""The static holding capacity over the workspace: at every bar pose (x, z, alpha) of a grid, the
largest payload [kg] the system can hold at rest (torques within the motor limits, the pair's
grip forces within `force_limit`).

One pose is a constant path (ArcPath with rate 0: the bar stays put), so each cell is exactly
`planning.statics.static_capacity` at one sample: the LP in (payload, free internal forces) for
the pair (HiGHS), the closed form for one arm. A pose an arm cannot take (out of reach, or within
the elbow-singularity margin of paths.path.DEFAULT_MIN_SIN_PHI) is unreachable: NaN with the
reason, never 0. For the pair the map also gives the ratio to the stronger single arm at the
same pose (each arm holding the bar alone at its own end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError, PathError
from torus_bench.model.grip import DEFAULT_GRIP
from torus_bench.model.system import System, build_system
from torus_bench.paths.lines import GridRange
from torus_bench.paths.path import ArcPath
from torus_bench.planning.bounds import Bounds, BoundsLike
from torus_bench.planning.statics import static_capacity
from torus_bench.progress import Progress, duration_text, tell

# The largest grid a map may have. One pose took 13 ms for an arm and 17-25 ms for the pair
# (its LP; world, 200 N and cone grips), measured on 200 poses at load 8 on 2 cores: about
# POSE_S for the pair with its ratio to both arms. MAX_CELLS poses then take about 40 min;
# the README's 41 x 33 map is 1353.
POSE_S = 0.05
MAX_CELLS = 50_000


def map_size_error(cells: int) -> str | None:
    """Why a map of `cells` poses is too large to compute (None: it is not)."""
    if cells <= MAX_CELLS:
        return None
    return (f"{cells} poses is more than the {MAX_CELLS} a map may have (about "
            f"{POSE_S * 1e3:.0f} ms per pose for the pair and its ratio: {cells} would take "
            f"about {duration_text(cells * POSE_S)}, {MAX_CELLS} about "
            f"{duration_text(MAX_CELLS * POSE_S)})")


@dataclass(frozen=True)
class CapacityMap:
    """capacity[i, j] at z[i], x[j] [kg] (NaN: unreachable, `reason[i][j]` says why);
    `bounds[i][j]` the bounds that bind there. For the pair: `single` (the stronger arm's
    capacity at the same pose) and `ratio` = capacity / single."""

    system: str
    alpha: float
    force_limit: float | None
    x: np.ndarray
    z: np.ndarray
    capacity: np.ndarray
    bounds: tuple[tuple[tuple[str, ...], ...], ...]
    reason: tuple[tuple[str, ...], ...]
    single: np.ndarray | None = None
    ratio: np.ndarray | None = None
    grip: dict[str, object] | None = None  # the pair's grip model (GripModel.as_dict())

    @property
    def reachable(self) -> np.ndarray:
        return ~np.isnan(self.capacity)

    def best(self) -> tuple[float, float, float]:
        """(capacity, x, z) of the strongest reachable pose."""
        return self._at(np.nanargmax(self.capacity))

    def worst(self) -> tuple[float, float, float]:
        return self._at(np.nanargmin(self.capacity))

    def _at(self, flat: int) -> tuple[float, float, float]:
        i, j = np.unravel_index(int(flat), self.capacity.shape)
        return float(self.capacity[i, j]), float(self.x[j]), float(self.z[i])

    def as_dict(self) -> dict[str, object]:
        def grid(a: np.ndarray | None) -> list[list[float | None]] | None:
            if a is None:
                return None
            return [[float(v) if math.isfinite(v) else None for v in row] for row in a]

        out: dict[str, object] = {
            "system": self.system, "alpha": self.alpha, "force_limit": self.force_limit,
            "grip": (self.grip or {}).get("grip", DEFAULT_GRIP),
            "friction": (self.grip or {}).get("friction"),
            "moment_limit": (self.grip or {}).get("moment_limit"),
            "x": self.x.tolist(), "z": self.z.tolist(), "capacity": grid(self.capacity),
            "reachable_cells": int(self.reachable.sum()), "cells": int(self.capacity.size),
            "bounds": [[list(b) for b in row] for row in self.bounds],
            "unreachable_reason": [list(row) for row in self.reason],
        }
        if self.reachable.any():
            for key, (c, x, z) in (("best", self.best()), ("worst", self.worst())):
                out[key] = {"capacity": c, "x": x, "z": z}
        if self.ratio is not None:
            out["single"] = grid(self.single)
            out["ratio"] = grid(self.ratio)
        return out


def pose_path(x: float, z: float, alpha: float) -> ArcPath:
    """The bar held still at (x, z, alpha): a constant path on s in [0, 1]."""
    return ArcPath((x, z, alpha), (x, z), rate=0.0, s_end=1.0, name=f"pose_x{x:+.3f}_z{z:+.3f}")


def pose_capacity(system: System, x: float, z: float, alpha: float, bounds: Bounds | None = None
                  ) -> tuple[float, tuple[str, ...], str]:
    """(capacity [kg], binding bounds, "") at one pose, or (NaN, (), reason) if unreachable;
    `bounds` (None: the system's defaults) as planning.statics.static_capacity takes them."""
    try:
        cap = static_capacity(system, pose_path(x, z, alpha), bounds, s=np.array([0.0]))
    except PathError as exc:
        return math.nan, (), str(exc)
    return float(cap.capacity_kg[0]), cap.bounds[0], ""


def capacity_map(system: str | System, bounds: BoundsLike = None, *, x: GridRange, z: GridRange,
                 alpha: float = 0.0, with_ratio: bool = True,
                 progress: Progress | None = None) -> CapacityMap:
    """The static holding capacity at every (x, z) of the grid, bar angle `alpha` [rad].

    Args:
        system: a name or a System.
        bounds: a Bounds value, a sequence of Bound objects or None (the defaults): the pair's
            grip model among them (planning/grip.py).
        x, z: the grid [m]; alpha: the bar angle [rad].
        with_ratio: for the pair, also the single arms' maps (unbounded: they hold the bar
            rigidly) and the ratio pair / stronger arm where that arm holds more than 0 kg.
        progress: called after each cell.

    Returns:
        The CapacityMap (NaN and the reason where a pose is unreachable).

    Raises:
        LimitError for a bad angle or bounds.
    """
    if not math.isfinite(alpha):
        raise LimitError(f"alpha must be a finite angle [rad], got {alpha!r}")
    if (why := map_size_error(int(x.count) * int(z.count))) is not None:  # before any work
        raise LimitError(f"the (x, z) grid: {why}")
    sysm = build_system(system) if isinstance(system, str) else system
    bounds0 = Bounds.of(sysm, bounds)  # a grip bound on an arm: bad input, now
    xs, zs = x.values, z.values
    ratio_too = sysm.name == "pair" and with_ratio
    total = zs.size * xs.size * (3 if ratio_too else 1)
    cap, bounds, reason = _grid(sysm, xs, zs, alpha, bounds0, progress, 0, total)
    single = ratio = None
    if ratio_too:
        arms = []
        for k, arm in enumerate(("left", "right"), start=1):
            arm_system = build_system(arm)  # each arm holds the bar rigidly: its own defaults
            arms.append(_grid(arm_system, xs, zs, alpha, Bounds.for_system(arm_system), progress,
                              k * cap.size, total)[0])
        single = np.fmax(arms[0], arms[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(single > 0, cap / single, np.nan)
    return CapacityMap(system=sysm.name, alpha=float(alpha), force_limit=bounds0.force_limit, x=xs, z=zs,
                       capacity=cap, bounds=tuple(tuple(r) for r in bounds),
                       reason=tuple(tuple(r) for r in reason), single=single, ratio=ratio,
                       grip=bounds0.grip_model.as_dict() if sysm.name == "pair" else None)


def _grid(system: System, xs: np.ndarray, zs: np.ndarray, alpha: float, bound_set: Bounds,
          progress: Progress | None, done: int, total: int
          ) -> tuple[np.ndarray, list[list[tuple[str, ...]]], list[list[str]]]:
    """(capacity, bounds, reasons) of one system over the grid; progress after every pose
    (the CLI draws it at most every few seconds in a log), counted from `done` of `total`."""
    cap = np.full((zs.size, xs.size), np.nan)
    bounds: list[list[tuple[str, ...]]] = []
    reason: list[list[str]] = []
    for i, zi in enumerate(zs):
        bounds.append([])
        reason.append([])
        for j, xj in enumerate(xs):
            c, b, why = pose_capacity(system, float(xj), float(zi), alpha, bound_set)
            cap[i, j] = c
            bounds[i].append(b)
            reason[i].append(why)
            done += 1
            tell(progress, done, total, f"{system.name}: x = {xj:+.3f} m, z = {zi:+.3f} m")
    return cap, bounds, reason

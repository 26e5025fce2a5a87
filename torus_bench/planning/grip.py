"""How the pair's hands hold the bar: the grip models and their linear rows in the grip wrenches.

Each hand's wrench on the bar is (fx, fz, m): world-axis force [N] and the moment about its
grip point (its bar end) [N m], the layout of `problem.PathDynamics.grips`. e = (cos a, sin a)
is the bar's axis (from its left end to its right end), n = (-sin a, cos a) (e turned by +90
degrees in the x-z plane). With F the force limit, M the moment limit, mu the friction:

- `world`: |f_x| <= F, |f_z| <= F per hand (the bound on "squeezing and pulling" read in world
  axes; today's behaviour and the default).
- `bar`:   |f . e| <= F (squeeze or pull along the bar), |f . n| <= F (shear across it).
- `cone`:  each hand presses on its end face along the axis: f_n = f . e (left), f . (-e)
  (right); 0 <= f_n <= F (the squeeze a gripper can apply), |f . n| <= mu f_n (Coulomb
  friction carries the part across the bar) and |m| <= r f_n: a flat pad transmits a moment
  only by moving its centre of pressure, which stays on the contact patch of half-height r
  (default: the bar's half-thickness, read from the MJCF; r = inf drops these rows, the
  idealised cone whose hands carry any moment). Without that row the LP may ask a pad for a
  moment no contact can carry. With a grip reserve rho the plan keeps |f . n| <= (1 - rho) mu
  f_n and |m| <= (1 - rho) r f_n: the pads away from impending slip and impending tipping, the
  rest of the contact's capacity left for what the plan does not model (the fine-grid check
  holds the plan to the reduced rows; a simulation is judged against the full ones).
- every model: |m| <= M when a moment limit is given.

Every row is linear in the six grip-wrench components, so it is one more bounded row of the
path dynamics. The planners, the projection, the static capacity and the fine-grid check
share one row form, |P z + p0| <= hi. A two-sided row lo <= v <= up is that form exactly, as
|v - c| <= h with c = (lo + up)/2, h = (up - lo)/2 (`interval`). The cone's friction rows are
one-sided (f . n - mu f_n <= 0); their other side is made redundant, not dropped: with
0 <= f_n <= F and both friction rows, f . n - mu f_n >= -2 mu f_n >= -2 mu F, so
-2 mu F <= f . n - mu f_n <= 0 is the same set (likewise the tipping rows with r). So the cone
is the exact set, in the shared symmetric form, with no change to the planners.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError

# The grip models' names and checks are data (model.grip), so that suite files can check them.
from torus_bench.model.grip import (  # noqa: F401 - GRIP_MODELS re-exported
    DEFAULT_GRIP,
    GRIP_MODELS,
    check_grip_model,
    check_grip_reserve,
)


@dataclass(frozen=True)
class GripRows:
    """Rows  |L w - centre| <= half  on the grip wrenches w (n, 3 h): L (n, r, 3 h)."""

    L: np.ndarray
    centre: np.ndarray  # (r,)
    half: np.ndarray  # (r,)
    names: tuple[str, ...]

    def values(self, grip: np.ndarray) -> np.ndarray:
        """L w (n, r): the rows' physical values (before centring)."""
        return np.einsum("nrc,nc->nr", self.L, grip)

    def ratios(self, grip: np.ndarray) -> np.ndarray:
        """|L w - centre| / half (n, r): <= 1 inside the model's set."""
        return np.abs(self.values(grip) - self.centre) / self.half


def interval(lo: float, up: float) -> tuple[float, float]:
    """(centre, half-width) of lo <= v <= up: the symmetric form |v - c| <= h."""
    if not (math.isfinite(lo) and math.isfinite(up) and up > lo):
        raise LimitError(f"a bounded row needs finite lo < up, got [{lo!r}, {up!r}]")
    return 0.5 * (lo + up), 0.5 * (up - lo)


@dataclass(frozen=True)
class GripModel:
    """A grip model with its numbers: `name` in GRIP_MODELS, force_limit F [N], moment_limit
    M [N m], friction mu (cone), pad_half_height r [m] (cone's tipping rows), grip_reserve
    rho (cone: the rows hold |f . n| <= (1 - rho) mu f_n, |m| <= (1 - rho) r f_n)."""

    name: str = DEFAULT_GRIP
    force_limit: float | None = None
    moment_limit: float | None = None
    friction: float | None = None
    pad_half_height: float | None = None
    grip_reserve: float = 0.0

    @staticmethod
    def make(name: str = DEFAULT_GRIP, force_limit: float | None = None,
             moment_limit: float | None = None, friction: float | None = None,
             pad_half_height: float | None = None,
             grip_reserve: float | None = None) -> GripModel:
        """Checked (model.grip.check_grip_model): friction only (and always) with `cone`;
        `bar` and `cone` need F; a grip reserve only with `cone`."""
        mu, pad_half_height = check_grip_model(name, force_limit, moment_limit, friction,
                                               pad_half_height)
        reserve = check_grip_reserve(grip_reserve, name)
        return GripModel(name, force_limit, moment_limit, mu, pad_half_height, reserve)

    @property
    def planned_friction(self) -> float | None:
        """The friction coefficient the cone's rows use: (1 - reserve) mu."""
        return None if self.friction is None else (1.0 - self.grip_reserve) * self.friction

    @property
    def planned_pad_half_height(self) -> float | None:
        """The centre of pressure's reach the cone's tipping rows use: (1 - reserve) r."""
        r = self.pad_half_height
        return None if r is None else (1.0 - self.grip_reserve) * r

    def without_reserve(self) -> GripModel:
        """The same contact with its full capacity (what a simulation is judged against)."""
        return dataclasses.replace(self, grip_reserve=0.0)

    @property
    def bounded(self) -> bool:
        return self.force_limit is not None or self.moment_limit is not None

    def as_dict(self) -> dict[str, object]:
        return {"grip": self.name, "force_limit": self.force_limit,
                "moment_limit": self.moment_limit, "friction": self.friction,
                "pad_half_height": self.pad_half_height, "grip_reserve": self.grip_reserve}

    def rows(self, alpha: np.ndarray, hands: tuple[str, ...]) -> GripRows:
        """The model's rows at bar angles alpha (n,) for the hands (in grip-vector order)."""
        alpha = np.asarray(alpha, dtype=float)
        n, nh = alpha.size, len(hands)
        e = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
        nrm = np.stack([-np.sin(alpha), np.cos(alpha)], axis=1)
        rows: list[np.ndarray] = []
        centre: list[float] = []
        half: list[float] = []
        names: list[str] = []

        def add(h: int, force: np.ndarray | None, moment: float, c: float, w: float, name: str) -> None:
            L = np.zeros((n, 3 * nh))
            if force is not None:
                L[:, 3 * h:3 * h + 2] = force
            L[:, 3 * h + 2] = moment
            rows.append(L)
            centre.append(c)
            half.append(w)
            names.append(f"{hands[h]} grip {name}")

        F, M = self.force_limit, self.moment_limit
        if self.name in ("world", "bar") and F is not None:
            if self.name == "world":
                axes = ((np.broadcast_to([1.0, 0.0], (n, 2)), "fx"),
                        (np.broadcast_to([0.0, 1.0], (n, 2)), "fz"))
            else:
                axes = ((e, "f.e"), (nrm, "f.n"))
            for direction, label in axes:
                for h in range(nh):
                    add(h, direction, 0.0, 0.0, F, label)
        if self.name == "cone":
            assert F is not None and self.friction is not None and self.pad_half_height is not None
            mu, r = self.planned_friction, self.planned_pad_half_height
            assert mu is not None and r is not None
            for h, hand in enumerate(hands):
                inward = e if hand == "left" else -e  # f_n = f . inward
                c, w = interval(0.0, F)
                add(h, inward, 0.0, c, w, "f_n")
                c, w = interval(-2.0 * mu * F, 0.0)
                add(h, nrm - mu * inward, 0.0, c, w, "friction +")
                add(h, -nrm - mu * inward, 0.0, c, w, "friction -")
                if math.isfinite(r):
                    c, w = interval(-2.0 * r * F, 0.0)
                    add(h, -r * inward, 1.0, c, w, "tipping +")
                    add(h, -r * inward, -1.0, c, w, "tipping -")
        if M is not None:
            for h in range(nh):
                add(h, None, 1.0, 0.0, M, "m")
        if not rows:
            return GripRows(np.zeros((n, 0, 3 * nh)), np.zeros(0), np.zeros(0), ())
        return GripRows(np.stack(rows, axis=1), np.array(centre), np.array(half), tuple(names))

    def utilisation(self, grip: np.ndarray, alpha: np.ndarray, hands: tuple[str, ...]
                    ) -> dict[str, float]:
        """Peak of each grip row's physical quantity over samples, as a fraction of its bound:
        |component| / F, |m| / M; cone: f_n / F, |f . n| / (mu f_n), |m| / (r f_n) (inf where
        a pad needs friction or a moment at f_n = 0); also the smallest f_n / F."""
        grip = np.asarray(grip, dtype=float)
        alpha = np.asarray(alpha, dtype=float)
        out: dict[str, float] = {}
        e = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
        nrm = np.stack([-np.sin(alpha), np.cos(alpha)], axis=1)
        for h, hand in enumerate(hands):
            f, m = grip[:, 3 * h:3 * h + 2], grip[:, 3 * h + 2]
            if self.name == "world" and self.force_limit is not None:
                out[f"{hand} grip fx"] = float(np.max(np.abs(f[:, 0])) / self.force_limit)
                out[f"{hand} grip fz"] = float(np.max(np.abs(f[:, 1])) / self.force_limit)
            if self.name == "bar":
                assert self.force_limit is not None
                out[f"{hand} grip f.e"] = float(np.max(np.abs(np.sum(f * e, 1))) / self.force_limit)
                out[f"{hand} grip f.n"] = float(np.max(np.abs(np.sum(f * nrm, 1))) / self.force_limit)
            if self.name == "cone":
                assert self.force_limit is not None and self.friction and self.pad_half_height
                fn = np.sum(f * (e if hand == "left" else -e), axis=1)
                ft = np.sum(f * nrm, axis=1)
                out[f"{hand} grip f_n"] = float(np.max(fn) / self.force_limit)
                out[f"{hand} grip f_n min"] = float(np.min(fn) / self.force_limit)
                pos = fn > 0
                safe = np.where(pos, fn, 1.0)
                assert self.planned_friction is not None
                fr = np.where(pos, np.abs(ft) / (self.planned_friction * safe),
                              np.where(ft != 0, np.inf, 0.0))
                reach = self.planned_pad_half_height
                assert reach is not None
                tp = np.where(pos, np.abs(m) / (reach * safe), np.where(m != 0, np.inf, 0.0))
                out[f"{hand} grip friction"] = float(np.max(fr))
                if math.isfinite(self.pad_half_height):
                    out[f"{hand} grip tipping"] = float(np.max(tp))
            if self.moment_limit is not None:
                out[f"{hand} grip m"] = float(np.max(np.abs(m)) / self.moment_limit)
        return out

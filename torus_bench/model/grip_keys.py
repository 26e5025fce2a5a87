"""The grip keys the TOML dialects share, read in one place: a suite file's [[case]] (the
force-limited pair's grip), a validation profile's [plan] and a sweep spec's top level.

Each dialect allows the keys it has (`keys`), as they appear in its file: `grip` (the grip
model, model/grip.py), `friction`, `pad_half_height` [m], `grip_reserve` (a fraction in
[0, 1)), `moment_limit_nm` [N m]. Every error names the file, line and key (tomlfile.Table),
with the reason the planner would give. What a dialect adds stays in its reader: a suite's
grip keys need the case's force limit, a sweep's `grip` and `friction` are lists (a grid of
rows, not one grip) and its reserve needs "cone" among them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from torus_bench.errors import TorusBenchError
from torus_bench.model.grip import DEFAULT_GRIP, GRIP_MODELS, check_grip_model, check_grip_reserve
from torus_bench.tomlfile import Table

GRIP_KEYS: tuple[str, ...] = ("grip", "friction", "pad_half_height", "grip_reserve", "moment_limit_nm")


@dataclass(frozen=True)
class GripKeys:
    """The grip keys a table gave (the defaults for the others).

    Args:
        grip: the grip model's name; friction: its friction coefficient (cone);
        pad_half_height: [m] (None: the bar's half-thickness); grip_reserve: the cone's unused
        share (None: not given); moment_limit: [N m] (None: none); given: the keys the table
        named, in the order of GRIP_KEYS.

    Raises:
        Nothing: `read_grip_keys` checks the values.
    """

    grip: str = DEFAULT_GRIP
    friction: float | None = None
    pad_half_height: float | None = None
    grip_reserve: float | None = None
    moment_limit: float | None = None
    given: tuple[str, ...] = ()

    def bounds_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of `Bounds.for_system(system, force_limit, **kwargs)`.

        Returns:
            grip, friction, pad_half_height, grip_reserve, moment_limit.
        """
        return {"grip": self.grip, "friction": self.friction,
                "pad_half_height": self.pad_half_height, "grip_reserve": self.grip_reserve,
                "moment_limit": self.moment_limit}


def read_grip_keys(table: Table, keys: Sequence[str] = GRIP_KEYS, *,
                   force_limit: float | None = None, check_model: bool = False,
                   reserve_for: str | None = None) -> GripKeys:
    """Read and check the grip keys of `table` that `keys` allows.

    Args:
        table: the TOML table holding the keys (its unknown keys are its reader's to reject).
        keys: the grip keys of this dialect (a subset of GRIP_KEYS).
        force_limit: [N] the grip force limit the model bounds (with `check_model`).
        check_model: check the model as a whole as the planner does (check_grip_model: a cone
            needs friction and a force limit, friction only with a cone, ...); off where the
            force limit is not known yet (a profile's grip serves each suite case's limit).
        reserve_for: the grip model the reserve is checked against (None: the table's `grip`);
            "cone" where the reserve serves the cone rows whatever the table's own grip.

    Returns:
        The GripKeys (`bounds_kwargs()` for Bounds.for_system).

    Raises:
        The table's error type (file:line [key]: reason): a value of the wrong type or range, an
        unknown grip model, a model the planner would reject, a reserve outside [0, 1) or on a
        model without the cone's rows.
    """
    unknown = [k for k in keys if k not in GRIP_KEYS]
    if unknown:
        raise ValueError(f"not grip keys: {unknown}")  # a programming error, not a file's
    given = tuple(k for k in GRIP_KEYS if k in keys and k in table)

    def number(key: str) -> float | None:
        if key not in given:
            return None
        return table.number(key) if key == "grip_reserve" else table.number(key, positive=True)

    grip = (table.choice("grip", GRIP_MODELS, DEFAULT_GRIP, what="grip model") if "grip" in keys
            else DEFAULT_GRIP)
    out = GripKeys(grip=grip, friction=number("friction"), pad_half_height=number("pad_half_height"),
                   grip_reserve=number("grip_reserve"), moment_limit=number("moment_limit_nm"),
                   given=given)
    if check_model:
        pad = math.inf if out.pad_half_height is None else out.pad_half_height
        try:
            check_grip_model(out.grip, force_limit, out.moment_limit, out.friction, pad)
        except TorusBenchError as exc:
            raise table.fail(str(exc), "grip" if "grip" in given else given[0] if given else None) from None
    if "grip_reserve" in given:
        try:
            check_grip_reserve(out.grip_reserve, reserve_for or out.grip)
        except TorusBenchError as exc:
            raise table.fail(str(exc), "grip_reserve") from None
    return out

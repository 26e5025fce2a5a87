"""The pair's grip models as data: their names and the checks of their numbers (the rows they
give the planners are planning/grip.py's). Here, below the paths layer, so that a suite file's
per-case grip keys are checked when it is read, with the file and line."""

from __future__ import annotations

import math

from torus_bench.errors import LimitError, UnknownChoiceError

GRIP_MODELS: tuple[str, ...] = ("world", "bar", "cone")
DEFAULT_GRIP = "world"


def check_friction(friction: float | None) -> float | None:
    if friction is None:
        return None
    try:
        mu = float(friction)
    except (TypeError, ValueError):
        raise LimitError(f"friction must be a number > 0, got {friction!r}") from None
    if not (math.isfinite(mu) and mu > 0):
        raise LimitError(f"friction must be a finite coefficient > 0, got {friction!r}")
    return mu


def check_grip_reserve(reserve: float | None, name: str) -> float:
    """The cone's grip reserve: the fraction of the pads' friction (mu f_n) and tipping (r f_n)
    capacity a plan leaves unused (0 <= reserve < 1; None: 0). Only the `cone` model has those
    rows."""
    if reserve is None:
        return 0.0
    try:
        value = float(reserve)
    except (TypeError, ValueError):
        raise LimitError(f"grip reserve must be a number in [0, 1), got {reserve!r}") from None
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise LimitError(f"grip reserve must be a fraction in [0, 1), got {reserve!r}")
    if value > 0.0 and name != "cone":
        raise LimitError(f"--grip-reserve applies to the 'cone' grip model, not {name!r}")
    return value


def check_grip_model(name: str, force_limit: float | None, moment_limit: float | None,
                     friction: float | None, pad_half_height: float | None
                     ) -> tuple[float | None, float | None]:
    """(friction, pad half-height) of a valid grip model, else LimitError/UnknownChoiceError:
    friction only (and always) with `cone`; `bar` and `cone` need a force limit; `cone` a pad
    half-height > 0 (inf: no tipping rows). Only `cone` keeps the pad half-height."""
    if name not in GRIP_MODELS:
        raise UnknownChoiceError("grip model", str(name), GRIP_MODELS)
    mu = check_friction(friction)
    if name == "cone":
        if mu is None:
            raise LimitError("grip model 'cone' needs a friction coefficient (--friction MU)")
        if force_limit is None:
            raise LimitError("grip model 'cone' needs the squeeze a hand can apply "
                             "(--force-limit N)")
        if pad_half_height is None or not (pad_half_height > 0):  # inf: no tipping rows
            raise LimitError(f"grip model 'cone' needs a pad half-height > 0 m (inf: no "
                             f"moment bound from the pad), got {pad_half_height!r}")
        return mu, pad_half_height
    if mu is not None:
        raise LimitError(f"--friction applies to the 'cone' grip model, not {name!r}")
    if name == "bar" and force_limit is None:
        raise LimitError("grip model 'bar' needs a force limit (--force-limit N)")
    return None, None

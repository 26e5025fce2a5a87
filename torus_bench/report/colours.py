"""The colours every figure and recording shares, so an arm reads the same everywhere: the left
arm blue and the right arm red (matplotlib's C0 and C3, as the path figures always drew them),
the bar goldenrod, bounds and limits red (in plots, where no arm is drawn)."""

from __future__ import annotations

from collections.abc import Mapping

ARM_RGB: Mapping[str, tuple[int, int, int]] = {"left": (31, 119, 180), "right": (214, 39, 40)}
BAR_RGB: tuple[int, int, int] = (218, 165, 32)  # matplotlib's "goldenrod"
LIMIT_RGB: tuple[int, int, int] = (214, 39, 40)


def hex_colour(rgb: tuple[int, int, int]) -> str:
    """'#rrggbb' for matplotlib."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)


ARM_COLOURS: Mapping[str, str] = {arm: hex_colour(rgb) for arm, rgb in ARM_RGB.items()}
BAR_COLOUR: str = hex_colour(BAR_RGB)

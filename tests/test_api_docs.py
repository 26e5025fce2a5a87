"""Every name of the public API (torus_bench.__all__) says what it takes, gives and raises.

The rule: functions have Args, Returns and Raises sections in their docstrings; classes have
Args (what the constructor takes) and Raises. A name added to __all__ without them fails."""

from __future__ import annotations

import inspect

import pytest

import torus_bench

SECTIONS = {"function": ("Args:", "Returns:", "Raises:"), "class": ("Args:", "Raises:")}


def missing_sections(obj: object) -> list[str]:
    kind = "class" if inspect.isclass(obj) else "function"
    doc = inspect.getdoc(obj) or ""
    return [s for s in SECTIONS[kind] if s not in doc]


@pytest.mark.parametrize("name", torus_bench.__all__)
def test_public_name_is_documented(name: str) -> None:
    missing = missing_sections(getattr(torus_bench, name))
    assert not missing, f"torus_bench.{name} lacks {', '.join(missing)} in its docstring"


def test_the_rule_can_fail() -> None:
    def undocumented(x: int) -> int:
        """Twice x."""
        return 2 * x

    class Bare:
        """A class."""

    assert missing_sections(undocumented) == ["Args:", "Returns:", "Raises:"]
    assert missing_sections(Bare) == ["Args:", "Raises:"]

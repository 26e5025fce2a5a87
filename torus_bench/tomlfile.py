"""TOML data files (paths, suites, profiles): by name from a folder or by file, parse errors
reported with their line."""

from __future__ import annotations

import os
import re
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from torus_bench.errors import UnknownChoiceError

_TOML_POS = re.compile(r"\s*\(at line (\d+), column (\d+)\)")


def decode_error(exc: tomllib.TOMLDecodeError, text: str) -> tuple[str, int | None]:
    """tomllib's message without its position, and the line (the last one when the
    document ended too early)."""
    msg = str(exc)
    m = _TOML_POS.search(msg)
    line = int(m.group(1)) if m else None
    if m is None and "end of document" in msg:
        line = len(text.splitlines()) or 1
    reason = _TOML_POS.sub("", msg)
    if m:
        reason += f" (column {m.group(2)})"
    return f"malformed TOML: {reason}", line


def parse_toml(text: str, error: Callable[..., Exception], file: str | None) -> dict[str, Any]:
    """Parse TOML text; a syntax error raises error(reason, file=..., line=...)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        reason, line = decode_error(exc, text)
        raise error(reason, file=file, line=line) from None


def read_toml(file: Path, error: Callable[..., Exception]) -> dict[str, Any]:
    """Read and parse a TOML file; missing, unreadable or malformed files raise `error`."""
    fname = os.fspath(file)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error("no such file", file=fname) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read: {exc}", file=fname) from None
    return parse_toml(text, error, fname)


def named_file(name_or_file: str | os.PathLike[str], folder: Path, kind: str,
               available: Callable[[], Sequence[str]]) -> Path:
    """A name ('paper' -> folder/paper.toml) or a path to a TOML file."""
    text = os.fspath(name_or_file)
    if text.endswith(".toml") or os.sep in text or "/" in text:
        return Path(text)
    candidate = folder / f"{text}.toml"
    if not candidate.is_file():
        raise UnknownChoiceError(kind, text, available())
    return candidate

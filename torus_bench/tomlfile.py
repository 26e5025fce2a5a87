"""TOML data files (paths, suites, profiles, specs): by name from a folder or by file, and the one
schema checker they share (`Table`): unknown keys, required keys, typed values with ranges and
choices; every error is the file's own error type with file:line [key].
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Callable, Iterator, Sequence
from functools import lru_cache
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


def line_of(text: str, key: str | None) -> int | None:
    """1-based line where `key` (or `table.key`) is assigned, best effort."""
    if key is None:
        return None
    lines = text.splitlines()
    table, _, leaf = key.rpartition(".")
    start = 0
    if table:
        header = re.compile(rf"^\s*\[\s*{re.escape(table)}\s*\]")
        for i, line in enumerate(lines):
            if header.match(line):
                start = i + 1
                break
        dotted = re.compile(rf"^\s*{re.escape(key)}\s*=")
        for i, line in enumerate(lines):
            if dotted.match(line):
                return i + 1
    assign = re.compile(rf"^\s*[\"']?{re.escape(leaf)}[\"']?\s*=")
    for i in range(start, len(lines)):
        if not table and lines[i].lstrip().startswith("["):
            break  # top-level keys end at the first table header
        if assign.match(lines[i]):
            return i + 1
    if table:
        return line_of(text, table)
    return None


_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z_\"'][\w\-\"' .]*?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-\"'][\w\-\"' .]*?)\s*=(.*)$")


@lru_cache(maxsize=32)
def key_lines(text: str) -> dict[str, int]:
    """1-based line of every table header and key assignment, by its full dotted key with
    array-of-tables indices: "name", "plan.gridpoints", "case[1]", "case[1].limits",
    "case[1].limits.start_speed" (best effort: multi-line strings and arrays are skipped)."""
    out: dict[str, int] = {}
    counts: dict[str, int] = {}  # array of tables -> index of its latest [[table]]
    current, depth, in_string = "", 0, False
    for i, line in enumerate(text.splitlines(), 1):
        if in_string:
            in_string = line.count('"""') % 2 == 0
            continue
        if depth > 0:
            depth += _depth(line)
            continue
        m = _HEADER.match(line)
        if m:
            path = ""
            names = [n.strip().strip("\"'") for n in m.group(2).split(".")]
            for j, name in enumerate(names):
                path = f"{path}.{name}" if path else name
                if j == len(names) - 1 and m.group(1) == "[[":
                    counts[path] = counts.get(path, -1) + 1
                if path in counts:
                    path = f"{path}[{counts[path]}]"
            current = path
            out.setdefault(path, i)
            continue
        m = _ASSIGN.match(line)
        if m is None or line.lstrip().startswith("#"):
            continue
        key = ".".join(k.strip().strip("\"'") for k in m.group(1).split("."))
        out.setdefault(f"{current}.{key}" if current else key, i)
        value = m.group(2)
        in_string = value.count('"""') % 2 == 1
        depth = _depth(value)
    return out


def _depth(text: str) -> int:
    """Brackets opened minus closed on a line, outside quoted strings (best effort)."""
    text = re.sub(r'"(?:[^"\\]|\\.)*"|\'[^\']*\'|#.*$', "", text)
    return text.count("[") + text.count("{") - text.count("]") - text.count("}")


def key_line(text: str, key: str | None) -> int | None:
    """The line of `key` (a full dotted key, see key_lines), else of the nearest table that
    holds it, else line_of's guess."""
    if key is None:
        return None
    lines = key_lines(text)
    k = key
    while k:
        if k in lines:
            return lines[k]
        k = k.rpartition(".")[0]
    return line_of(text, key.split("[")[0])


_NOT_GIVEN: Any = object()


class Table:
    """A TOML table of a data file and the checks every loader needs.

    `error` is the file's error type (a DataFileError: file, line, key); `where` the dotted
    key of this table inside the file ("" at the top, "case[2]" inside an array of tables).
    Every check raises `error(reason, file=..., line=..., key=...)`, the line found from the
    key in the text (best effort), so a user sees `file:line [key]: reason`.
    """

    def __init__(self, data: dict[str, Any], *, text: str, file: str | None,
                 error: Callable[..., Exception], where: str = "") -> None:
        self.data, self.text, self.file, self.error, self.where = data, text, file, error, where

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def __iter__(self) -> Iterator[str]:
        return iter(self.data)

    def key(self, key: str | None) -> str | None:
        """The full dotted key of `key` in this table."""
        if key is None:
            return self.where or None
        return f"{self.where}.{key}" if self.where else key

    def fail(self, reason: str, key: str | None = None, *, line_key: str | None = None) -> Exception:
        full = self.key(key)
        line = line_of(self.text, line_key) if line_key is not None else key_line(self.text, full)
        return self.error(reason, file=self.file, line=line, key=full)

    def only(self, allowed: Sequence[str]) -> None:
        for key in self.data:
            if key not in allowed:
                raise self.fail(f"unknown key {key!r}; allowed keys: {', '.join(allowed)}", key)

    def require(self, *keys: str) -> None:
        for key in keys:
            if key not in self.data:
                raise self.missing(key)

    def missing(self, key: str) -> Exception:
        """A required key that is not here; when it was written below a [table] header (TOML
        puts every key after a header into that table), the error says where it went."""
        for name, value in self.data.items():
            last = value[-1] if isinstance(value, list) and value else value
            if isinstance(last, dict) and key in last:
                brackets = ("[[", "]]") if isinstance(value, list) else ("[", "]")
                header = f"{brackets[0]}{self.key(name)}{brackets[1]}"
                inner = f"{name}[{len(value) - 1}]" if isinstance(value, list) else name
                return self.fail(f"missing required key {key!r}: it is written below {header}, so "
                                 f"TOML puts it in that table; write {key} above {header}",
                                 f"{inner}.{key}")
        return self.fail(f"missing required key {key!r}", None)

    def get(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def string(self, key: str, default: Any = _NOT_GIVEN, *, nonempty: bool = False) -> str:
        value = self._value(key, default)
        if not isinstance(value, str) or (nonempty and not value.strip()):
            kind = "a non-empty string" if nonempty else "a string"
            raise self.fail(f"{key} must be {kind}, got {value!r}", key)
        return value

    def integer(self, key: str, default: Any = _NOT_GIVEN, *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        value = self._value(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"{key} must be an integer, got {value!r}", key)
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            raise self.fail(f"{key} must be {_range_text(minimum, maximum)}, got {value}", key)
        return int(value)

    def number(self, key: str, default: Any = _NOT_GIVEN, *, positive: bool = False,
               minimum: float | None = None) -> float:
        value = self._value(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.fail(f"{key} must be a finite number, got {value!r}", key)
        if positive and value <= 0:
            raise self.fail(f"{key} must be a finite number > 0, got {value!r}", key)
        if minimum is not None and value < minimum:
            raise self.fail(f"{key} must be a finite number >= {minimum:g}, got {value!r}", key)
        return float(value)

    def choice(self, key: str, choices: Sequence[str], default: Any = _NOT_GIVEN,
               *, what: str | None = None) -> str:
        value = self._value(key, default)
        if value not in choices:
            raise self.fail(f"unknown {what or key} {value!r}; choose one of: {', '.join(choices)}",
                            key)
        return str(value)

    def table(self, key: str, allowed: Sequence[str] | None = None, *,
              required: bool = False) -> Table:
        """The sub-table `key` ({} when absent unless required), its keys checked."""
        if required and key not in self.data:
            raise self.fail(f"missing required table [{self.key(key)}]", None)
        value = self.data.get(key, {})
        if not isinstance(value, dict):
            raise self.fail(f"{key} must be a table, got {value!r}", key)
        sub = Table(value, text=self.text, file=self.file, error=self.error, where=self.key(key) or key)
        if allowed is not None:
            sub.only(allowed)
        return sub

    def tables(self, key: str, *, minimum: int = 0) -> list[Table]:
        """An array of tables ([[key]]), each as a Table with where = key[i]."""
        value = self.data.get(key, [])
        if not isinstance(value, list) or len(value) < minimum:
            raise self.fail(f"needs at least {minimum} [[{key}]] table(s)", key)
        out = []
        for i, item in enumerate(value):
            where = f"{self.key(key)}[{i}]"
            if not isinstance(item, dict):
                raise self.error(f"each {key} must be a table", file=self.file,
                                 line=line_of(self.text, key), key=where)
            out.append(Table(item, text=self.text, file=self.file, error=self.error, where=where))
        return out

    def _value(self, key: str, default: Any) -> Any:
        if key in self.data:
            return self.data[key]
        if default is _NOT_GIVEN:
            raise self.missing(key)
        return default


def _range_text(minimum: int | None, maximum: int | None) -> str:
    if minimum is not None and maximum is not None:
        return f"from {minimum} to {maximum}"
    return f">= {minimum}" if minimum is not None else f"<= {maximum}"


def read_table(file: Path, error: Callable[..., Exception]) -> Table:
    """Read, parse and wrap a TOML file; missing, unreadable or malformed files raise `error`."""
    fname = os.fspath(file)
    if file.is_dir():
        raise error("is a folder, not a TOML file", file=fname)
    if file.exists() and not file.is_file():  # a FIFO or a device: reading it would block
        raise error("not a regular file", file=fname)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error("no such file", file=fname) from None
    except UnicodeDecodeError as exc:
        raise error(f"cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})", file=fname) from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", file=fname) from None
    return Table(parse_toml(text, error, fname), text=text, file=fname, error=error)


def parse_table(text: str, error: Callable[..., Exception], file: str | None) -> Table:
    return Table(parse_toml(text, error, file), text=text, file=file, error=error)

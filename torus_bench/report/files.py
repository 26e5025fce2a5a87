"""Writing files: atomically (a temp file in the same folder, then os.replace), output
folders created with a one-line error, strict JSON, and the versions every result records.

A reader never sees a half-written file, and an interrupted run leaves the old one intact.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

from torus_bench.errors import OutputError
from torus_bench.provenance import versions


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temp path next to `path` (same suffix); on success it replaces `path`.

    Usage: `with atomic_path("fig.png") as tmp: fig.savefig(tmp)`. On an exception the temp
    file is removed and `path` is left as it was. OSError becomes OutputError.
    """
    target = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(
            dir=target.parent if str(target.parent) else ".",
            prefix=f".{target.name}.", suffix=f".tmp{target.suffix}",
        )
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp makes the file 0600; give it the mode open() would (0666 minus the umask)
    umask = os.umask(0)
    os.umask(umask)
    with contextlib.suppress(OSError):  # a file system without modes keeps what it has
        os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


def output_folder(path: str | os.PathLike[str]) -> Path:
    """Create the output folder `path` (and parents) if missing; OSError becomes OutputError,
    so an unwritable --out is one line, not a traceback."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {folder}: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise OutputError(f"cannot write into output folder {folder}: permission denied")
    return folder


def json_safe(value: object) -> object:
    """A value strict JSON can hold: numpy arrays and scalars as lists and plain numbers,
    tuples as lists, mapping keys as strings, non-finite floats as null."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, str):
        return json_safe(value.tolist())  # type: ignore[union-attr]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(value: object) -> str:
    """Strict, indented JSON text of `value` (after json_safe), ending in a newline."""
    return json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n"


def with_versions(record: Mapping[str, object]) -> dict[str, object]:
    """`record` and the versions of torus-bench and its libraries, as every result file holds
    them (a result is traced back to what made it)."""
    return {**record, "versions": versions()}


def write_json(path: str | os.PathLike[str], value: object) -> None:
    write_text_atomic(path, json_text(value))


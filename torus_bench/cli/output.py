"""What every subcommand prints: strict JSON for machines (`--json`), text for people."""

from __future__ import annotations

import sys

from torus_bench.report.files import json_text


def print_json(value: object) -> None:
    """One strict JSON object on stdout (numpy values plain, non-finite numbers null)."""
    sys.stdout.write(json_text(value))
    sys.stdout.flush()

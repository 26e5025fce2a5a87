"""What every subcommand prints: strict JSON for machines (`--json`), text for people."""

from __future__ import annotations

import math
import sys

from torus_bench.cli.exits import EXIT_INFEASIBLE
from torus_bench.errors import InfeasibleError
from torus_bench.report.files import json_text


def kg_text(mass: float, tol_kg: float) -> str:
    """A payload [kg] with the decimals its search resolved (at least 2): at --tol 1e-6 the
    answer and the infeasible payload above it differ in the 6th decimal, not the 2nd."""
    decimals = max(2, math.ceil(-math.log10(tol_kg) - 1e-9))
    return f"{mass:.{decimals}f}"


def print_json(value: object) -> None:
    """One strict JSON object on stdout (numpy values plain, non-finite numbers null)."""
    sys.stdout.write(json_text(value))
    sys.stdout.flush()


def print_payload_infeasible(exc: InfeasibleError, *, system: str, path_name: str, path_file: str,
                             as_json: bool) -> int:
    """A payload search that cannot carry even 0 kg (planar and URDF systems alike): its JSON
    or its one line; returns EXIT_INFEASIBLE."""
    if as_json:
        print_json({"feasible": False, "system": system, "path": path_file,
                    "max_payload": None, "max_payload_lb": None, "limiting_s": exc.s_star,
                    "limiting_bounds": list(exc.bounds), "message": str(exc)})
    else:
        print(f"{path_name}: {system}: {exc}")
    return EXIT_INFEASIBLE

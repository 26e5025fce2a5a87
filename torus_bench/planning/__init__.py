"""Layer 3, the time-optimal problem and its solvers: the dynamics along a path in (u, x) =
(s'', s'^2) form (`problem`: bounded rows), the bounds as objects (`bounds/`: each kind yields
its rows and judges a motion), per-segment rows (`segments`), checked LPs (`lp`, ProxSuite),
the exact feasible polygons (`projection`), the planners (`planners/`: ra, ni, toppra and copp
baselines), the checked trajectory (`trajectory`), the quick checks before any planning
(`prechecks`), the static capacity (`statics`) and the one call from a system and a path to a
trajectory (`pipeline`: plan, solve, check_feasible, dynamics_verdict).

The door for the layers above: the names of `__all__` (imported lazily). Studies and the CLI
use these and never a planner module, the kernels or the LP layer (tests/test_layout.py checks
it); `LPSolver` is here for a caller that passes its own (PlanOptions.solver) to read its
statistics (`plan --json`'s "lp").

Belongs here: a new kind of bound (a class in bounds/), a new planner (a module in planners/
and a line in planners.base._REGISTRY). May import: paths, model, errors, resources, jit, progress
(the kernels' warm-up). No plotting, no recording, no files, no CLI (tests/test_layout.py
checks it).
"""

from __future__ import annotations

import importlib
from typing import Any

_API: dict[str, str] = {
    "Bound": "torus_bench.planning.bounds",
    "Bounds": "torus_bench.planning.bounds",
    "BoundsLike": "torus_bench.planning.bounds",
    "LPSolver": "torus_bench.planning.lp",
    "PlanOptions": "torus_bench.planning.options",
    "StaticCapacity": "torus_bench.planning.statics",
    "Trajectory": "torus_bench.planning.trajectory",
    "check_feasible": "torus_bench.planning.pipeline",
    "dynamics_verdict": "torus_bench.planning.pipeline",
    "plan": "torus_bench.planning.pipeline",
    "planner_names": "torus_bench.planning.planners.base",
    "require_planner": "torus_bench.planning.planners.base",
    "solve": "torus_bench.planning.pipeline",
    "static_capacity": "torus_bench.planning.statics",
}
__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'torus_bench.planning' has no attribute {name!r}")

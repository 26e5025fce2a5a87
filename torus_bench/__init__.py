"""torus-bench: time-optimal motion of cooperating robots (the paper's planar arms, URDF arms),
validated in MuJoCo.

The public API (`__all__`), imported lazily so that `import torus_bench.planning` stays free of
plotting, recording and the CLI:

    from torus_bench import Bounds, build_system, load_path, plan, max_payload
    system = build_system("pair", payload=20.0)             # kg
    path = load_path("validation/paths/case1.toml")
    bounds = Bounds.for_system(system, force_limit=200.0)  # N: the grip bound, with the motors'
    traj = plan(system, path, bounds)                      # raises InfeasibleError
    print(traj.duration, traj.max_ratio)                   # s, max |row|/bound on the fine grid
    print(max_payload("pair", path, bounds).max_payload)   # kg

Layers (each subpackage's docstring says what belongs there and what it may import): model,
paths, planning, sim, studies, report, cli. Here at the top, the foundation modules every layer
uses (errors, resources, tomlfile, interrupts, progress, provenance).

May import: the foundation modules, each other only; this __init__ (the API, lazily) and
__main__ (the CLI) are the doors above every layer.

Imports are at the top of each module, except the heavy optional parts: matplotlib, rerun,
toppra, copp_py, dask/distributed and pyarrow are imported inside the function that needs them
(or at the top of a module that is itself loaded on demand: the toppra and copp planners, by
the planner registry); so are mujoco, pinocchio and proxsuite, where a module must stay
importable without paying for them (model/, sim/, planning/lp.py, report/, cli/: building a
path, reading a file or parsing the CLI loads none of them). Any other import inside a
function breaks an import cycle and says why in a `# here: <why>` comment above it.
tests/test_layout.py checks this rule.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it
_API: dict[str, str] = {
    "System": "torus_bench.model.system",
    "build_system": "torus_bench.model.system",
    "BSplinePath": "torus_bench.paths.path",
    "load_path": "torus_bench.paths.files",
    "load_suite": "torus_bench.paths.suite",
    "Bound": "torus_bench.planning.bounds",
    "Bounds": "torus_bench.planning.bounds",
    "PlanOptions": "torus_bench.planning.options",
    "plan": "torus_bench.planning.pipeline",
    "solve": "torus_bench.planning.pipeline",
    "Trajectory": "torus_bench.planning.trajectory",
    "planner_names": "torus_bench.planning.planners.base",
    "max_payload": "torus_bench.studies.payload",
    "static_capacity": "torus_bench.planning.statics",
    "run_compare": "torus_bench.studies.compare",
    "load_profile": "torus_bench.studies.validate",
    "run_suite": "torus_bench.studies.validate",
    "TorusBenchError": "torus_bench.errors",
    "InfeasibleError": "torus_bench.errors",
}
__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value  # later lookups skip __getattr__
        return value
    raise AttributeError(f"module 'torus_bench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])

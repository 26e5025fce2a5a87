"""The planners' numba kernels, compiled once: whether the on-disk cache holds them, and the
one small job that fills it.

The kernels (planning/kernels.py, planning/projection_kernels.py, planning/support_kernels.py,
and the URDF arms' path dynamics, model/path_dynamics.py: 2.6 s of CPU cold) are
`njit(cache=True)`: the first plan after an install (or after a kernel's source changes)
compiles them: 45-50 s of CPU on the 2-core VM, 53 s wall at a load of 2, 117 s at 6,
370 s at 14 (2026-12-22, numba 0.68.1, cache removed: 34 s of CPU, 118 s wall at a load of 6-9; the largest
minimax_circuits, project_polygons, ni_plan and kernels.prepare; 7 nested kernels compile a
second time for a literal 0 or bool argument); later processes load them from `__pycache__`
in ~0.5 s. The CLI asks `kernels_cached()` before its work and, on a
cold cache, runs `compile_kernels` with a message, so a first run says why it waits; the
tests compile first (tests/conftest.py), so that no time-out pays the compile.
"""

from __future__ import annotations

import time

import numpy as np

from torus_bench.model import path_dynamics
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning import kernels, projection_kernels, support_kernels
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.planning.statics import static_capacity
from torus_bench.progress import Progress, tell
from torus_bench.resources import repo_root

# The kernels called from Python that compile_kernels reaches; their callees compile (and are
# cached) with them. A kernel missing here compiles silently on its first use instead.
ENTRY_POINTS: tuple[tuple[str, str], ...] = (
    ("kernels", "ra_backward"), ("kernels", "ra_forward"), ("kernels", "ni_plan"),
    ("projection_kernels", "project_polygons"), ("projection_kernels", "y_free_rows"),
    ("projection_kernels", "minimax_circuits"), ("projection_kernels", "capacity_circuits"),
    ("path_dynamics", "_coefficients"), ("support_kernels", "support_batch"),
)


def _dispatchers() -> list[object]:
    modules = {"kernels": kernels, "projection_kernels": projection_kernels,
               "path_dynamics": path_dynamics, "support_kernels": support_kernels}
    return [getattr(modules[m], name) for m, name in ENTRY_POINTS]


def kernels_cached() -> bool:
    """Whether every entry point has a compiled version in numba's on-disk cache that numba
    would load: same numba version and source file (the index's stamp), same bytecode and CPU
    (the entry's key, recomputed as numba does). Reads the cache's index files, compiles
    nothing. Unknown (a numba whose cache internals differ) counts as cached: no false alarm."""
    for dispatcher in _dispatchers():
        try:
            cache = dispatcher._cache  # type: ignore[attr-defined]
            codegen = dispatcher.targetctx.codegen()  # type: ignore[attr-defined]
            index = cache._cache_file._load_index()
            keys = [cache._index_key(key[0], codegen) for key in index]
        except AttributeError:
            return True
        except Exception:  # an unreadable or corrupt index: numba recompiles, so do we
            return False
        if not any(key == want for key, want in zip(index, keys, strict=True)):
            return False
    return True


def compile_kernels(progress: Progress | None = None) -> float:
    """Compile (or load) every entry point by planning a few coarse motions: `ra` and `ni` on
    the left arm and on the pair with a 200 N grip bound, and one static capacity. Returns the
    seconds it took. Tells `progress` before and after."""
    tell(progress, 0, None, "compiling the planners' numba kernels, once after an install "
                            "(about 1 min, more under load; later runs load them in ~0.5 s) ...")
    t0 = time.perf_counter()
    path = load_path(repo_root() / "validation" / "paths" / "case1.toml")
    for planner in ("ra", "ni"):
        plan(build_system("left", payload=2.0), path, planner=planner, gridpoints=40)
        pair = build_system("pair", payload=20.0)
        plan(pair, path, Bounds.for_system(pair, force_limit=200.0), planner=planner, gridpoints=40)
    static_capacity(build_system("pair", payload=0.0), path, gridpoints=5)
    left = build_system("left", payload=2.0)  # the URDF arms' coefficient pass, on a planar arm
    rest = np.zeros((2, left.nv))
    path_dynamics.RevoluteDynamics.of(left.pin_model).coefficients(rest, rest, rest)
    # the URDF pair's support LPs (planning/projection_lp.py): a square in (u, x), y free of it
    Pn = np.zeros((1, 3, 3))
    Pn[0, :, :] = np.eye(3)
    support_kernels.support_batch(Pn, np.zeros((1, 3)), np.zeros(1, dtype=np.int64),
                                  np.array([[1.0, 0.0]]), 1e8, 1e6)
    seconds = time.perf_counter() - t0
    tell(progress, 1, None, f"compiled the planners in {seconds:.1f} s (cached for later runs)")
    return seconds

"""The planners' numba kernels, compiled once: whether the on-disk cache holds them, and the
one small job that fills it, per group of kernels so that a run compiles only what it needs.

The kernels (planning/kernels.py, planning/projection_kernels.py, planning/support_kernels.py,
planning/minimax_kernel.py, model/frames.py, model/path_dynamics.py) are compiled with
`cache=True` (torus_bench/jit.py): the first run after an install (or after a kernel's source
changes) compiles the ones it reaches; later processes load them from `__pycache__` in ~0.5 s.
`GROUPS`, with the CPU seconds each takes alone with the cache removed (numba 0.68.1,
2026-12-22, 2-core VM, load ~2, after the compile-time habits of planning/kernels.py's
docstring; `COST_S`): ra 3.4 (4.4 before), ni 4.8 (`prepare` shared with ra; 6.1), circuits 5.0
(the minimax of the planar end checks and trajectories; 6.7; 10.4 with numba's lstsq and det,
now own loops: projection_kernels.lu_det, lstsq_min_norm), pair 6.4 (the planar pair's
projection and loop kinematics; 7.3), statics 5.6 (capacities; 7.1), arm 2.5 (the URDF arms'
path coefficients; 2.6), support 5.2 (the URDF pair's support LPs and its check's minimax LPs;
6.0); ra, circuits and pair in one process 13.0 (16.6; docs/benchmarks.md).

`torus-bench compile` (cli/compile.py; the README's setup commands end with it) compiles every
group ahead of time: 15.3 s wall on the quiet 2-core VM. Otherwise the CLI asks
`kernels_cached(groups)` for the groups its run reaches (`groups_for`) and, on a cold cache,
runs `compile_kernels(progress, groups)` with a message, so that a first run says why it waits
and for how long it did: a Panda `ra` plan 4.7 s, a planar arm's plan 6.8 s, the planar pair's
9.0 s, `validate` 8.7 s at a load below 1 (benchmarks/bench_first_run.py, docs/benchmarks.md).
With two shares of work and a load below one per core a second process compiles the larger one
at the same time (numba's cache is files: this process loads its share afterwards, and compiles
whatever it did not write). The tests load or compile every group first (tests/conftest.py), so
that no time-out pays.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterable

import numba
import numpy as np
from numba import typeof

from torus_bench.errors import UnknownChoiceError
from torus_bench.model import frames, path_dynamics
from torus_bench.planning import kernels, minimax_kernel, projection_kernels, support_kernels
from torus_bench.progress import Progress, tell

_MODULES = {"kernels": kernels, "projection_kernels": projection_kernels, "frames": frames,
            "path_dynamics": path_dynamics, "support_kernels": support_kernels,
            "minimax_kernel": minimax_kernel}

# The kernels called from Python, by group; their callees compile (and are cached) with them.
# A kernel missing here compiles silently on its first use instead.
GROUPS: dict[str, tuple[tuple[str, str], ...]] = {
    "ra": (("kernels", "prepare"), ("kernels", "ra_backward"), ("kernels", "ra_forward")),
    "ni": (("kernels", "prepare"), ("kernels", "ni_plan")),
    "circuits": (("projection_kernels", "minimax_circuits"),),
    "pair": (("projection_kernels", "project_polygons"), ("projection_kernels", "y_free_rows"),
             ("frames", "_frames_kernel")),
    "statics": (("projection_kernels", "capacity_circuits"), ("projection_kernels", "circuit_strips"),
                ("projection_kernels", "rank_unsure"), ("frames", "_frames_kernel")),
    "arm": (("path_dynamics", "_coefficients"),),
    "support": (("support_kernels", "support_batch"), ("minimax_kernel", "minimax_batch")),
}
ALL_GROUPS: tuple[str, ...] = tuple(GROUPS)
ENTRY_POINTS: tuple[tuple[str, str], ...] = tuple(dict.fromkeys(e for g in GROUPS.values() for e in g))
# CPU seconds each group takes alone (measured, see above): only to share the work out
COST_S = {"ra": 3.4, "ni": 4.8, "circuits": 5.0, "pair": 6.4, "statics": 5.6, "arm": 2.5,
          "support": 5.2}


def groups_for(planners: Iterable[str], *, pair: bool, spatial: bool = False,
               statics: bool = False) -> tuple[str, ...]:
    """The groups a run of `planners` reaches (the tests check the CLI's runs against it).

    Planar systems: every plan checks its ends and builds its trajectory on the circuits; the
    pair adds its projection and loop kinematics; `statics` (payload searches, maps) the
    capacity. URDF (spatial) systems: one arm its compiled path coefficients and ra / ni on
    the kernels; a pair the support LPs of its projection and ra / ni on the kernels (its ra on
    the polygons by default: planning.spatial.PAIR_RA_LP)."""
    planners = set(planners)
    if spatial:
        return tuple(g for g in ALL_GROUPS
                     if (g in ("ra", "ni") and g in planners) or g == ("support" if pair else "arm"))
    wanted = {g for g in ("ra", "ni") if g in planners} | {"circuits"}
    if pair:
        wanted.add("pair")
    if statics:
        wanted.add("statics")
    return tuple(g for g in ALL_GROUPS if g in wanted)


def _dispatchers(groups: Iterable[str] = ALL_GROUPS) -> list[object]:
    entries = dict.fromkeys(e for g in _checked(groups) for e in GROUPS[g])
    return [getattr(_MODULES[m], name) for m, name in entries]


def _checked(groups: Iterable[str]) -> tuple[str, ...]:
    groups = tuple(groups)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise UnknownChoiceError("kernel group", unknown[0], ALL_GROUPS)
    return groups


def kernels_cached(groups: Iterable[str] = ALL_GROUPS) -> bool:
    """Whether every entry point of `groups` has a compiled version in numba's on-disk cache
    that numba would load: same numba version and source file (the index's stamp), same
    bytecode and CPU (the entry's key, recomputed as numba does). Reads the cache's index
    files, compiles nothing. Unknown (a numba whose cache internals differ) counts as cached:
    no false alarm."""
    for dispatcher in _dispatchers(groups):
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


def _examples() -> dict[str, tuple[object, ...]]:
    """Arguments of each entry point's one signature, as its callers pass them (C-contiguous
    float64 / int64 arrays, Python floats): compiling for their types is what a run loads."""
    f1, f2, f3 = np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1, 1))
    i1, i2 = np.zeros(1, np.int64), np.zeros((1, 1), np.int64)
    seg = kernels.Segments(f3, f2, i1, f2, f1)
    return {
        "prepare": (f3, f2, i1, 1.0),
        "ra_backward": (seg, 1.0, 1.0, 1.0, 1.0, 1.0),
        "ra_forward": (seg, f1, f1, 1.0, 1.0),
        "ni_plan": (seg, 1.0, 1.0, 1.0, 1.0),
        "minimax_circuits": (f2, f3, i2),
        "project_polygons": (f3, f2, f1, i1, i1, i2),
        "y_free_rows": (f3,),
        "capacity_circuits": (f2, f2, f3, i2, 1.0),
        "circuit_strips": (f3, f2, f3, i2),
        "rank_unsure": (f3,),
        "_frames_kernel": (f2, i1, f3, f2, f2, i1, i1, i1, f2, np.zeros((1, 1), np.bool_), 1),
        # q, q_s, q_ss, parents, R0, p0, axis, q_index, v_index, mass, com, inertia, armature,
        # gravity (path_dynamics.RevoluteDynamics.kernel_args)
        "_coefficients": (f2, f2, f2, i1, f3, f2, f2, i1, i1, f1, f2, f3, f1, f1),
        "support_batch": (f3, f2, i1, f2, 1.0, 1.0),
        "minimax_batch": (f3, f2),
    }


def compile_here(groups: Iterable[str] = ALL_GROUPS) -> None:
    """Compile (or load from the cache) every entry point of `groups` in this process."""
    examples = _examples()
    for m, name in dict.fromkeys(e for g in _checked(groups) for e in GROUPS[g]):
        getattr(_MODULES[m], name).compile(tuple(typeof(a) for a in examples[name]))


def _share(groups: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(here, other): the groups split into two shares of about equal cost, ra and ni (which
    share their callees) together; the larger share goes to the other process."""
    units: list[tuple[str, ...]] = [tuple(g for g in groups if g in ("ra", "ni"))]
    units = [u for u in units if u] + [(g,) for g in groups if g not in ("ra", "ni")]
    units.sort(key=lambda u: -sum(COST_S[g] for g in u))
    a: list[str] = []
    b: list[str] = []
    for unit in units:  # greedy: the next largest into the lighter share
        (a if sum(COST_S[g] for g in a) <= sum(COST_S[g] for g in b) else b).extend(unit)
    big, small = (a, b) if sum(COST_S[g] for g in a) >= sum(COST_S[g] for g in b) else (b, a)
    return tuple(small), tuple(big)


def compile_kernels(progress: Progress | None = None, groups: Iterable[str] = ALL_GROUPS,
                    parallel: bool | None = None, *, ahead: bool = False) -> float:
    """Compile (or load) the entry points of `groups` (default: all). Those not cached yet
    are compiled in two processes when there are two shares of work and the load is below one
    per core (`parallel` None: decide so; False: here only; True: two processes). Returns the
    seconds it took. Tells `progress` before and after (`ahead`: asked for ahead of time, by
    `torus-bench compile`, rather than by a run that needs them)."""
    groups = _checked(groups)
    todo = tuple(g for g in groups if not kernels_cached((g,)))
    why = ("ahead of time" if ahead else "once after an install")
    hint = "" if ahead else "; `torus-bench compile` compiles them all ahead of time"
    tell(progress, 0, None, f"compiling the planners' numba kernels, {why}: "
                            f"{', '.join(todo or groups)} (seconds, a minute under load; later "
                            f"runs load them in ~0.5 s{hint}) ...")
    t0 = time.perf_counter()
    here, other = _share(todo)
    if parallel is None:  # a second process only below a load of one per core: at 3.5 on 2
        # cores it was a wash (25 and 34 s against 29 s in one process), at 1.7 14 s against 19
        cores = os.cpu_count() or 1
        parallel = cores >= 2 and os.getloadavg()[0] < cores
    child = _spawn(other) if parallel and here and other else None
    try:
        compile_here(here if child is not None else todo)
        if child is not None:
            child.wait()  # whatever it managed is on disk; the rest compiles below
    finally:
        if child is not None and child.poll() is None:  # interrupted here: stop it too
            child.kill()
            child.wait()
    compile_here(groups)  # loads what is cached (the other process's share), compiles the rest
    seconds = time.perf_counter() - t0
    tell(progress, 1, None, f"compiled the planners in {seconds:.1f} s (cached for later runs)")
    return seconds


def _spawn(groups: tuple[str, ...]) -> subprocess.Popen[bytes] | None:
    """A process compiling `groups` into the same on-disk cache (its environment: this one's,
    NUMBA_CACHE_DIR included), or None where it cannot start."""
    code = f"from torus_bench.planning.warmup import compile_here; compile_here({list(groups)!r})"
    try:
        return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None


def cache_folders(groups: Iterable[str] = ALL_GROUPS) -> list[str]:
    """The folders numba's cache of `groups` lives in (beside the modules, or NUMBA_CACHE_DIR's
    or the user's cache where those are not writable), for messages."""
    folders: dict[str, None] = {}
    for dispatcher in _dispatchers(groups):
        path = getattr(getattr(dispatcher, "_cache", None), "_cache_path", None)
        if path:
            folders[str(path)] = None
    return list(folders)


def numba_version() -> str:
    return str(numba.__version__)

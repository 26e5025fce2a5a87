"""The two ways the project compiles a numba function (cached on disk: planning/warmup.py).

`kernel`: called from Python (the planners, the tests). `inner`: called only from other
compiled functions, so compiled without the CPython wrapper (the boxing and unboxing of its
arguments and results, a NamedTuple of arrays included); neither kind has the C-callable
wrapper (nothing takes a kernel's address). numba generates both wrappers for every function
unless told not to, and LLVM compiles them: ~1.1 s of the ~15 s of CPU that the planar pair's
kernel groups (ra, circuits, pair) took to compile (numba 0.68, docs/benchmarks.md). The
function's own code is the same, so are its results, bit for bit. Calling an `inner` function
from Python raises numba's TypeError: make it a `kernel` instead.
"""

from __future__ import annotations

from numba import njit

# numba's type stubs name only njit's documented options; these two are its dispatcher's own
kernel = njit(cache=True, no_cfunc_wrapper=True)  # type: ignore[call-overload]
inner = njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)  # type: ignore[call-overload]

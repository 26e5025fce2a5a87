"""The planners' compiled kernels: the cold-cache check (planning/warmup.py) says "cached" once
compile_kernels has run (tests/conftest.py runs it first), and "not cached" on an empty numba
cache, without compiling anything; a group compiled alone is cached and the others are not,
and what it compiled is what a run of that group loads (no compile afterwards)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from torus_bench.errors import UnknownChoiceError
from torus_bench.planning.warmup import (
    ALL_GROUPS,
    ENTRY_POINTS,
    GROUPS,
    _share,
    compile_kernels,
    groups_for,
    kernels_cached,
)
from torus_bench.resources import repo_root


def test_cached_after_compile_kernels() -> None:
    compile_kernels()  # loads them (the session fixture compiled them)
    assert kernels_cached()
    assert all(kernels_cached((g,)) for g in ALL_GROUPS)


def test_not_cached_in_an_empty_cache(tmp_path: Path) -> None:
    code = "from torus_bench.planning.warmup import kernels_cached; print(kernels_cached())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120, check=True)
    assert out.stdout.strip() == "False", out
    assert not any((tmp_path / "numba").rglob("*.nbc")), "the check compiled something"


# In an empty cache: compile the groups a URDF run needs alone (~7-10 s of CPU), ask every
# group, then plan it with ra and list what numba compiled during the plan.
ONE_GROUP = """
import json, sys
from numba.core import event
from torus_bench.planning import warmup
groups = json.loads(sys.argv[1])
warmup.compile_kernels(None, groups, parallel=False)
cached = {g: warmup.kernels_cached((g,)) for g in warmup.ALL_GROUPS}
late = []
class Late(event.Listener):
    def on_start(self, ev):
        late.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Late())
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.spatial import plan_spatial
system = build_spatial_system(sys.argv[2], float(sys.argv[4]))
path = load_spatial_path(sys.argv[3], system)
plan_spatial(system, path, gridpoints=40, planner="ra")
print(json.dumps({"cached": cached, "late": late}))
"""


@pytest.mark.parametrize(("system", "path", "payload", "pair"), [
    ("panda", "panda_wave", 2.0, False),
    ("panda-pair", "lift", 20.0, True),
])
def test_a_group_compiles_alone_and_is_what_its_run_loads(
        tmp_path: Path, system: str, path: str, payload: float, pair: bool) -> None:
    groups = groups_for(["ra"], pair=pair, spatial=True)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    file = str(repo_root() / "validation" / "paths" / "spatial" / f"{path}.toml")
    out = subprocess.run([sys.executable, "-c", ONE_GROUP, json.dumps(groups), system, file,
                          str(payload)], capture_output=True, text=True, env=env, timeout=900,
                         check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # ni shares `prepare` with ra but not ni_plan: not cached
    assert got["cached"] == {g: g in groups for g in ALL_GROUPS}, got
    assert got["late"] == [], f"the plan compiled {got['late']}: groups_for or compile_here's " \
                              "signatures differ from the run's"


def test_groups_for_the_runs() -> None:
    assert groups_for(["ra"], pair=False, spatial=True) == ("ra", "arm")  # a Panda
    assert groups_for(["ni"], pair=False, spatial=True) == ("ni", "arm")
    assert groups_for(["ra"], pair=True, spatial=True) == ("ra", "support")  # on the polygons
    assert groups_for(["ni"], pair=True, spatial=True) == ("ni", "support")
    assert groups_for(["toppra"], pair=False, spatial=True) == ("arm",)
    assert groups_for(["ra"], pair=False) == ("ra", "circuits")  # a planar arm
    assert groups_for(["toppra"], pair=False) == ("circuits",)
    assert groups_for(["ni"], pair=True) == ("ni", "circuits", "pair")
    assert groups_for(["ra", "ni"], pair=True, statics=True) == ("ra", "ni", "circuits", "pair",
                                                                   "statics")


def test_unknown_group_is_refused() -> None:
    with pytest.raises(UnknownChoiceError, match="kernel group 'rra'"):
        kernels_cached(("rra",))


def test_two_shares_keep_ra_and_ni_together() -> None:
    here, other = _share(("ra", "ni", "circuits", "pair"))
    assert here and other and set(here) | set(other) == {"ra", "ni", "circuits", "pair"}
    assert {"ra", "ni"} <= set(here) or {"ra", "ni"} <= set(other)
    assert _share(("ra",)) == ((), ("ra",))  # one group: no second process


def test_entry_points_exist() -> None:
    from numba.core.registry import CPUDispatcher

    from torus_bench.planning.warmup import _dispatchers, _examples

    assert len(_dispatchers()) == len(ENTRY_POINTS)
    assert all(isinstance(d, CPUDispatcher) for d in _dispatchers())
    assert set(_examples()) == {name for _, name in ENTRY_POINTS}
    assert all(GROUPS[g] for g in ALL_GROUPS)

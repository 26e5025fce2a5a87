"""Time-optimal planners behind one interface (base.Planner, chosen by name from
base._REGISTRY): `ra`, `ni` (ours: reachability and numerical integration on the compiled
kernels and ProxSuite LPs), `toppra` and `copp` (the baselines, loaded on demand).

May import: errors, planning.problem, planning.segments, planning.lp, planning.projection,
planning.projection_kernels, planning.kernels. Studies reach the planners through planning's
door only (tests/test_layout.py).
"""

from torus_bench.planning.planners.base import PhaseProfile, Planner, get_planner, planner_names

__all__ = ["Planner", "PhaseProfile", "get_planner", "planner_names"]

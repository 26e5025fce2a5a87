"""Time-optimal planners behind one interface: `ra`, `ni` (ours, ProxSuite LPs), `toppra`."""

from torus_bench.planning.planners.base import PhaseProfile, Planner, get_planner, planner_names

__all__ = ["Planner", "PhaseProfile", "get_planner", "planner_names"]

"""Layer 3, the time-optimal problem and its solvers: the dynamics along a path in (u, x) =
(s'', s'^2) form (`problem`: bounded rows), per-segment rows (`segments`), checked LPs
(`lp`, ProxSuite), the exact feasible polygons (`projection`), the planners (`planners/`:
ra, ni, toppra baseline), the checked trajectory (`trajectory`), the quick checks before any
planning (`prechecks`: sizes, magnitudes, end poses no motion can hold) and the one call from
a system and a path to a trajectory (`solve`: plan, solve, check_feasible).

Belongs here: a new bound (a row family in `problem`), a new planner (a module in planners/ and
a line in planners.base._REGISTRY). May import: paths, model, errors. No plotting, no
recording, no files, no CLI (tests/test_layout.py checks it).
"""

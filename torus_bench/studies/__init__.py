"""Layer 5, questions asked of many plans: maximum payload, path optimisation, planner
comparison, the paper's reproduction, validation suites in MuJoCo. Compute only: each study
returns a result object (with `as_dict()`); report/ renders and writes it, cli/ prints it.

Belongs here: a new study (a module with a function that returns a frozen result). May import:
sim, planning, paths, model and the foundation modules; never report or cli. Long studies take
a `progress` callback (torus_bench.progress.Progress) instead of printing.
"""

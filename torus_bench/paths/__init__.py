"""Layer 2, where the workpiece goes: B-spline paths of the bar's pose X(s) = (x, z, alpha),
each arm's joint angles along them (IK with checks), path files (read, and the text a writer
writes) and suites (TOML files naming paths and payloads).

Belongs here: anything that defines or checks a path. May import: model, errors, resources,
tomlfile. Writing a path file to disk is report.paths' job.
"""

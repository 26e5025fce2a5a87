"""Layer 2, where the workpiece goes: B-spline paths of the bar's pose X(s) = (x, z, alpha),
each arm's joint angles along them (IK with checks), path files (read, and the text a writer
writes) and suites (TOML files naming paths and payloads). For the URDF systems: joint-space
paths (joint.py), object paths in SE(3) (se3.py, so3.py), the IK of redundant arms along them
(ik.py), the whole system's joints and loop closure (system_joints.py), their files
(spatial_files.py) and seeded random ones (spatial_random.py).

Belongs here: anything that defines or checks a path. May import: model, errors, resources,
tomlfile. Writing a path file to disk is report.paths' job.
"""

"""Layer 1, the robots: systems (`left`, `right`, `pair`) built from one MJCF for MuJoCo and
Pinocchio, the arms' kinematics (geometry read from the MJCF), and the closed-chain dynamics.

Also the data of its bounds read from TOML (limits.py: joint and motor limits; grip.py and
grip_keys.py: grip models and the grip keys of suite files, profiles and sweep specs) and the
URDF system files (system_file.py).

Belongs here: anything that describes a robot or evaluates its equations of motion at a state.
May import: torus_bench.errors, torus_bench.resources, torus_bench.tomlfile (reading only),
torus_bench.jit (how a kernel is compiled).
Nothing about paths or planning.
A new robot: a model folder in robots/mjcf and its name in system.MODEL_FOLDERS.
"""

"""Layer 1, the robots: systems (`left`, `right`, `pair`) built from one MJCF for MuJoCo and
Pinocchio, the arms' kinematics (geometry read from the MJCF), and the closed-chain dynamics.

Belongs here: anything that describes a robot or evaluates its equations of motion at a state.
May import: torus_bench.errors, torus_bench.resources. Nothing about paths, planning or files.
A new robot: a model folder in robots/mjcf and its name in system.MODEL_FOLDERS.
"""

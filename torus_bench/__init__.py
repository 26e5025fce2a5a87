"""torus-bench: time-optimal motion of cooperating planar robots, validated in MuJoCo."""

__version__ = "0.1.0"

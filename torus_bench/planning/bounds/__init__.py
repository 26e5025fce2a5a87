"""Bounds as objects: each kind of bound yields its rows for a path's dynamics and judges a
motion on the fine grid (base.Bound); `Bounds` is the one value a plan takes.

May import: errors, model, planning.grip and planning.limits (the grip and limit math).
"""

from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows
from torus_bench.planning.bounds.boundary import BoundarySpeeds
from torus_bench.planning.bounds.grip import GripWrenches
from torus_bench.planning.bounds.hand import HandWrenches
from torus_bench.planning.bounds.joints import JointAccelerations, JointSpeeds
from torus_bench.planning.bounds.motors import MotorTorques
from torus_bench.planning.bounds.set import Bounds, BoundsLike

__all__ = ["Bound", "BoundarySpeeds", "Bounds", "BoundsLike", "CheckSamples", "GripWrenches",
           "HandWrenches",
           "JointAccelerations", "JointSpeeds", "MotorTorques", "PathTerms", "Rows"]

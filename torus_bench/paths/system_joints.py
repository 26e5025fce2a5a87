"""The joints of a whole spatial system along a path, and the check that its loops close.

`system_joints` is the spatial twin of paths/path.py's `arm_joints`: q, q_s, q_ss of every
joint in the SpatialSystem's order at samples s, from a JointPath (the joint angles
themselves) or an ObjectPath (each arm's IK spline, paths/ik.py). `loop_closure` measures how
far each further arm's `object@<arm>` frame lies from the first arm's `object` frame.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.errors import PathError
from torus_bench.paths.ik import IKSettings, arm_path
from torus_bench.paths.joint import JointPath, check_joint_ranges
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.spline import check_moves

CLOSURE_TOL_M = 1e-6  # loop closure residual allowed at the check samples
CLOSURE_TOL_RAD = 1e-6


@dataclass(frozen=True)
class JointSamples:
    """q, q_s, q_ss (n, nv) of all of a system's joints (its order) at s (n,)."""

    s: np.ndarray
    q: np.ndarray
    q_s: np.ndarray
    q_ss: np.ndarray


def check_spatial_path(path: JointPath | ObjectPath, system: Any,
                       settings: IKSettings | None = None) -> None:
    """PathError (arm, s, reason) unless the system can follow the path: a JointPath's columns
    and ranges; an ObjectPath's IK for every arm (see ik.arm_path) and its loop closure."""
    if isinstance(path, JointPath):
        check_moves(path.evaluate(path.check_grid())[1])
        lower, upper = system.position_limits
        arm = system.arms[0] if len(system.arms) == 1 else None
        check_joint_ranges(path, lower, upper, system.joint_names, arm=arm)
        return
    key = (system.file, settings or IKSettings())
    with _LOCK:
        done = _CHECKED.setdefault(path, set())
        if key in done:
            return
        pose = path.evaluate(path.check_grid())
        check_moves(np.hstack([pose.p_s, pose.w]))
        for arm in system.arms:
            arm_path(path, system, arm, settings)
        check_loop_closure(path, system, settings=settings)
        done.add(key)


# Object paths already checked, per path object (dropped with it), system file and settings.
_CHECKED: weakref.WeakKeyDictionary[ObjectPath, set[tuple[str, IKSettings]]]
_CHECKED = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def system_joints(path: JointPath | ObjectPath, system: Any, s: np.ndarray,
                  settings: IKSettings | None = None) -> JointSamples:
    """All joints of `system` (a SpatialSystem) and their s-derivatives at s along `path`.

    The path is checked first (`check_spatial_path`; its IK is cached per path), so the same s
    gives the same q on any grid. Raises PathError for a path the system cannot follow or s
    outside the path's range.
    """
    check_spatial_path(path, system, settings)
    s = path.check_s(s)
    if isinstance(path, JointPath):
        q, q_s, q_ss = path.evaluate(s)
        return JointSamples(s=s, q=q, q_s=q_s, q_ss=q_ss)
    q, q_s, q_ss = (np.zeros((len(s), system.nv)) for _ in range(3))
    for arm in system.arms:
        ap = arm_path(path, system, arm, settings)
        cols = list(ap.joints)
        q[:, cols], q_s[:, cols], q_ss[:, cols] = ap.evaluate(s)
    return JointSamples(s=s, q=q, q_s=q_s, q_ss=q_ss)


@dataclass(frozen=True)
class LoopClosure:
    """The largest distance between `object` and each `object@<arm>` over the samples."""

    max_position_m: float
    max_rotation_rad: float
    s_worst: float
    arm_worst: str | None


def loop_closure(system: Any, samples: JointSamples) -> LoopClosure:
    """Residual of every loop (frame `object` vs `object@<arm>`) at the given joint samples
    (zero for a one-arm system)."""
    import pinocchio as pin

    model = system.pin_model
    data = model.createData()
    first = model.getFrameId(system.object_frame(system.arms[0]))
    others = {arm: model.getFrameId(system.object_frame(arm)) for arm in system.arms[1:]}
    worst = (0.0, 0.0, float(samples.s[0]) if len(samples.s) else 0.0, None)
    for i, q in enumerate(samples.q):
        pin.framesForwardKinematics(model, data, q)
        for arm, fid in others.items():
            rel = data.oMf[first].actInv(data.oMf[fid])
            pos, rot = float(np.linalg.norm(rel.translation)), float(np.linalg.norm(
                pin.log3(rel.rotation)))
            if max(pos / CLOSURE_TOL_M, rot / CLOSURE_TOL_RAD) > max(
                    worst[0] / CLOSURE_TOL_M, worst[1] / CLOSURE_TOL_RAD):
                worst = (pos, rot, float(samples.s[i]), arm)
    return LoopClosure(*worst)


def check_loop_closure(path: ObjectPath, system: Any, s: np.ndarray | None = None, *,
                       settings: IKSettings | None = None) -> LoopClosure:
    """LoopClosure at s (default: the IK's check grid); PathError (arm, s) when a loop is open
    by more than CLOSURE_TOL_M / CLOSURE_TOL_RAD."""
    if s is None:
        settings = settings or IKSettings()
        n_seg = int(round(path.s_end - path.s_start))
        s = np.linspace(path.s_start, path.s_end,
                        n_seg * settings.samples_per_segment * settings.check_factor + 1)
    q, q_s, q_ss = (np.zeros((len(s), system.nv)) for _ in range(3))
    for arm in system.arms:
        ap = arm_path(path, system, arm, settings)
        q[:, list(ap.joints)] = ap.evaluate(s)[0]
    closure = loop_closure(system, JointSamples(s=np.asarray(s, dtype=float), q=q, q_s=q_s,
                                                q_ss=q_ss))
    if closure.max_position_m > CLOSURE_TOL_M or closure.max_rotation_rad > CLOSURE_TOL_RAD:
        raise PathError(f"the loop through the object is open by {closure.max_position_m:.3g} m "
                        f"/ {closure.max_rotation_rad:.3g} rad (allowed {CLOSURE_TOL_M:g} m / "
                        f"{CLOSURE_TOL_RAD:g} rad)", s=closure.s_worst, arm=closure.arm_worst)
    return closure

"""What `torus-bench path` says about a spatial path file: its extent and, per arm, the margins
the checks measured (joint ranges; for object paths the IK's pose error, singularity margin and
the loop closure)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.paths.ik import IKSettings, arm_path
from torus_bench.paths.joint import JointPath, extremes
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.system_joints import check_loop_closure, check_spatial_path


@dataclass(frozen=True)
class SpatialArmReport:
    arm: str
    min_limit_margin_rad: float  # closest approach to a joint limit, which joint, where
    limit_joint: str
    s_limit_margin: float
    min_sigma: float | None = None  # object paths: the hand Jacobian's sigma_min, where
    s_min_sigma: float | None = None
    max_position_error_m: float | None = None
    max_rotation_error_rad: float | None = None


@dataclass(frozen=True)
class SpatialPathReport:
    name: str
    description: str
    kind: str  # "joint" | "se3"
    system: str
    s_start: float
    s_end: float
    degree: int
    n_control_points: int
    length_m: float | None  # object paths: arc length of the object frame's origin
    arms: tuple[SpatialArmReport, ...]
    loop_closure_m: float | None = None
    loop_closure_rad: float | None = None

    def as_dict(self) -> dict[str, object]:
        out = {k: v for k, v in self.__dict__.items() if k != "arms"}
        out["arms"] = {a.arm: {k: v for k, v in a.__dict__.items() if k != "arm"}
                       for a in self.arms}
        return out


def spatial_path_report(path: JointPath | ObjectPath, system: Any,
                        settings: IKSettings | None = None) -> SpatialPathReport:
    """Check `path` on `system` (PathError as check_spatial_path) and report its margins."""
    check_spatial_path(path, system, settings)
    lower, upper = system.position_limits
    common = dict(name=path.name, description=path.description, system=system.name,
                  s_start=path.s_start, s_end=path.s_end, degree=path.degree)
    if isinstance(path, JointPath):
        q_min, s_min, q_max, s_max = extremes(path)
        arms = []
        for arm, cols in system.arm_joints.items():
            c = list(cols)
            low, high = q_min[c] - lower[c], upper[c] - q_max[c]
            j = int(np.argmin(np.minimum(low, high)))
            s_at = s_min[c][j] if low[j] < high[j] else s_max[c][j]
            arms.append(SpatialArmReport(arm, float(min(low[j], high[j])),
                                         system.joint_names[c[j]], float(s_at)))
        return SpatialPathReport(kind="joint", n_control_points=len(path.control_points),
                                 length_m=None, arms=tuple(arms), **common)
    reports = []
    for arm in system.arms:
        ap = arm_path(path, system, arm, settings)
        reports.append(SpatialArmReport(
            arm, ap.min_limit_margin_rad, ap.limit_joint, ap.s_limit_margin, ap.min_sigma,
            ap.s_min_sigma, ap.max_position_error_m, ap.max_rotation_error_rad))
    p = path.evaluate(path.grid(2001)).p
    closure = check_loop_closure(path, system, settings=settings)
    return SpatialPathReport(
        kind="se3", n_control_points=len(path.positions),
        length_m=float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()), arms=tuple(reports),
        loop_closure_m=closure.max_position_m, loop_closure_rad=closure.max_rotation_rad,
        **common)

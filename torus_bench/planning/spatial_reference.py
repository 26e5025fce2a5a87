"""A planned motion of a URDF system read at any time: what a replay tracks and feeds forward.

`JointReference` is the shape every spatial plan hands to the replay (sim/spatial_replay.py):
at times t, every joint's q, qd, qdd, the feedforward torques and (for arms holding one object
together) each hand's wrench on the object. `planned_motion` makes it from plan_spatial's
SpatialPlan through planning/spatial_samples.py: between two grid points s'' = u is constant, so
s(t) = s_i + s'_i tau + u tau^2 / 2 exactly (tau = t - t_i), q = q(s), qd = q_s s',
qdd = q_s u + q_ss s'^2; one arm's torques are Pinocchio's rnea of that motion on the system's
own model (the box of the system's payload in the hand, as the planning's torques include it),
a pair's the arms' rnea plus J^T of the hand wrenches. Right-continuous at grid points.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.planning.spatial import SpatialPlan
from torus_bench.planning.spatial_samples import path_at_times, segment_wrenches, spatial_samples


@dataclass(frozen=True)
class JointReference:
    """Planned values at times t (n,) [s]: joint angles q [rad], rates qd [rad/s] and
    accelerations qdd [rad/s^2] (n, nv), feedforward torques tau (n, nu) [N m], and the hands'
    wrenches on the object (n, 6 per hand: force [N], moment [N m] about the hand frame's
    origin, hand-frame axes, as planning/spatial_samples.py), None for one arm on a joint path."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    wrench: np.ndarray | None = None


@dataclass(frozen=True)
class PlannedMotion:
    """A plan as the replay sees it: system name and payload it was planned for, its duration
    [s], and `at(t)` -> JointReference (times clamped to [0, duration])."""

    system: str
    payload: float
    duration: float
    at: Callable[[np.ndarray], JointReference]


def path_parameter(plan: SpatialPlan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, s', s'') of the plan at times t, clamped to [0, duration] (exact on each segment)."""
    return path_at_times(plan, np.clip(np.asarray(t, dtype=float), 0.0, plan.duration))


def planned_motion(system: SpatialSystem, path: JointPath | ObjectPath, plan: SpatialPlan
                   ) -> PlannedMotion:
    """A plan of plan_spatial as the replay's PlannedMotion (planning/spatial_samples.py): one
    arm on a joint path (rnea torques, wrench None) or a pair on an object path (rnea of the
    arms + J^T of the hand wrenches at the smallest-ratio internal wrench).

    Args:
        system: the SpatialSystem the plan was made for (at its payload).
        path: the path planned on; plan: plan_spatial's result.

    Returns:
        The PlannedMotion.

    Raises:
        LimitError: a path the system does not plan.
    """
    if len(system.arms) == 1 and (not isinstance(path, JointPath) or path.n_joints != system.nv):
        raise LimitError(f"{system.name}: one arm follows a joint path of its {system.nv} joints")
    if len(system.arms) == 2 and not isinstance(path, ObjectPath):
        raise LimitError(f"{system.name} holds an object: it follows object paths")
    pair = len(system.arms) == 2
    ends = segment_wrenches(system, path, plan) if isinstance(path, ObjectPath) else None

    def at(t: np.ndarray) -> JointReference:
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, plan.duration)
        got = spatial_samples(system, path, plan, t, ends)
        return JointReference(t=got.t, q=got.q, qd=got.qd, qdd=got.qdd, tau=got.tau,
                              wrench=got.wrenches if pair else None)

    return PlannedMotion(system.name, system.payload, plan.duration, at)

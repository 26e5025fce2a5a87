"""A planned motion of a URDF system read at any time: what a replay tracks and feeds forward.

`JointReference` is the shape every spatial plan hands to the replay (sim/spatial_replay.py):
at times t, every joint's q, qd, qdd, the feedforward torques and (for arms holding one object
together) each hand's wrench on the object. `arm_reference` makes it for one arm on a joint
path (planning/spatial.py's SpatialPlan): between two grid points s'' = u is constant, so
s(t) = s_i + s'_i tau + u tau^2 / 2 exactly (tau = t - t_i), q = q(s), qd = q_s s',
qdd = q_s u + q_ss s'^2, and the torques are Pinocchio's rnea of that motion on the system's
own model (the box of the system's payload in the hand, as the planning's torques include it).
Right-continuous at grid points: at a join the values of the segment that starts there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.planning.spatial import SpatialPlan
from torus_bench.planning.trajectory import segment_times


@dataclass(frozen=True)
class JointReference:
    """Planned values at times t (n,) [s]: joint angles q [rad], rates qd [rad/s] and
    accelerations qdd [rad/s^2] (n, nv), feedforward torques tau (n, nu) [N m], and the hands'
    wrenches on the object (n, 6 per hand: force [N], moment [N m] about the object frame's
    origin, world axes), None when the plan has none (one arm on a joint path)."""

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
    """(s, s', s'') of the plan at times t (clamped to the motion), exact on each segment."""
    t_grid = np.concatenate([[0.0], np.cumsum(segment_times(plan.s, plan.x))])
    t = np.clip(np.asarray(t, dtype=float), 0.0, t_grid[-1])
    i = np.clip(np.searchsorted(t_grid, t, side="right") - 1, 0, plan.u.size - 1)
    tau = t - t_grid[i]
    sd0 = np.sqrt(np.maximum(plan.x[i], 0.0))
    u = plan.u[i]
    s = np.minimum(plan.s[i] + sd0 * tau + 0.5 * u * tau**2, plan.s[i + 1])
    sd = np.sqrt(np.maximum(sd0**2 + 2.0 * u * (s - plan.s[i]), 0.0))
    return np.clip(s, plan.s[0], plan.s[-1]), sd, u


def arm_reference(system: SpatialSystem, path: JointPath, plan: SpatialPlan) -> PlannedMotion:
    """The one-arm plan as a PlannedMotion: joint motion along the path and rnea torques.

    Args:
        system: the one-arm SpatialSystem the plan was made for (its payload in the hand).
        path: the JointPath planned on; plan: plan_spatial's result.

    Returns:
        The PlannedMotion (wrench None).

    Raises:
        LimitError: a system of several arms, or a path of other joints.
    """
    if len(system.arms) != 1 or path.n_joints != system.nv:
        raise LimitError(f"{system.name}: arm_reference is for one arm on a joint path of its "
                         f"{system.nv} joints")
    duration = float(np.sum(segment_times(plan.s, plan.x)))

    def at(t: np.ndarray) -> JointReference:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, u = path_parameter(plan, t)
        q, q_s, q_ss = path.evaluate(s)
        qd = q_s * sd[:, None]
        qdd = q_s * u[:, None] + q_ss * (sd**2)[:, None]
        return JointReference(t=t, q=q, qd=qd, qdd=qdd, tau=rnea_batch(system, q, qd, qdd))

    return PlannedMotion(system.name, system.payload, duration, at)

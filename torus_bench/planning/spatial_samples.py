"""A planned spatial motion at given times, as a replay needs it: every joint's q, q', q'',
the feedforward torques and the hand wrenches they assume.

The plan (planning/spatial.py) gives x = s'^2 on its grid and a constant u = s'' per segment,
so on segment i, t in [t_i, t_i+1]: s = s_i + s'_i tau + u_i tau^2 / 2, s' = s'_i + u_i tau
(tau = t - t_i), exactly. For a pair the internal wrench is the one the plan's fine check
judges (spatial_pair.pair_fine_check): the smallest-ratio y at both ends of every segment with
the segment's u (two small LPs per segment, `segment_wrenches`), linear in s between them. Any
y gives the same motion (it is internal), so this continuous choice is as exact as a per-time
LP, and it does not jump between times (a squeeze that jumps shakes a soft weld); the torques
are inverse dynamics of the motion itself (rnea of the arms) plus J^T of the hand wrenches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.dynamics import rnea_batch
from torus_bench.model.spatial import SpatialSystem
from torus_bench.paths.joint import JointPath
from torus_bench.paths.se3 import ObjectPath
from torus_bench.planning.lp import LPSolver
from torus_bench.planning.spatial import SpatialPlan, spatial_bounds
from torus_bench.planning.spatial_pair import (
    arms_only,
    hand_wrenches,
    internal_wrench,
    motion_torques,
    pair_maps,
)
from torus_bench.planning.trajectory import segment_times


@dataclass(frozen=True)
class SpatialSamples:
    """The motion at times t (n,) [s]: path s, s' [1/s], s'' [1/s^2] (n,); q [rad],
    qd [rad/s], qdd [rad/s^2], tau [N m] (n, nv) in the system's joint order (`joints`);
    wrenches (n, 6 h): each hand's wrench on the object in its hand frame (fx, fy, fz [N],
    mx, my, mz [N m] about the hand frame's origin; bounds/hand.HAND_COMPONENTS), `hands`
    order, (n, 0) for one arm; y (n, k): the pair's internal wrench (object axes, at its
    centre)."""

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    wrenches: np.ndarray
    y: np.ndarray
    joints: tuple[str, ...]
    hands: tuple[str, ...]


def path_at_times(plan: SpatialPlan, times: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, s', s'') at times (n,) in [0, plan.duration] (exact for constant s'' per segment)."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(t < 0.0) \
            or np.any(t > plan.duration * (1.0 + 1e-12)):
        raise LimitError(f"times must be finite, within [0, {plan.duration:.6g}] s (the plan's "
                         "duration)")
    t_grid = np.concatenate([[0.0], np.cumsum(segment_times(plan.s, plan.x))])
    i = np.clip(np.searchsorted(t_grid, t, side="right") - 1, 0, plan.u.size - 1)
    tau = t - t_grid[i]
    sd0 = np.sqrt(np.maximum(plan.x[i], 0.0))
    u = plan.u[i]
    s = np.clip(plan.s[i] + sd0 * tau + 0.5 * u * tau**2, plan.s[i], plan.s[i + 1])
    sd = np.maximum(sd0 + u * tau, 0.0)
    return s, sd, u


def segment_wrenches(system: SpatialSystem, path: ObjectPath, plan: SpatialPlan
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(y_a, y_b) (N-1, 6): a pair's smallest-ratio internal wrench at the start and the end of
    every segment of the plan, with the segment's u (as pair_fine_check solves them).

    Raises:
        LimitError: a system that is not a pair.
    """
    if len(system.arms) != 2:
        raise LimitError(f"{system.name}: internal wrenches are a pair's")
    n_seg = plan.u.size
    s_ends = np.concatenate([plan.s[:-1], plan.s[1:]])
    x_ends = np.concatenate([plan.x[:-1], plan.x[1:]])
    maps = pair_maps(system, path, s_ends, arms_only(system))
    y = internal_wrench(system, maps, plan.bounds or spatial_bounds(system),
                        np.concatenate([plan.u, plan.u]), x_ends, LPSolver())
    return y[:n_seg], y[n_seg:]


def spatial_samples(system: SpatialSystem, path: JointPath | ObjectPath, plan: SpatialPlan,
                    times: np.ndarray, ends: tuple[np.ndarray, np.ndarray] | None = None
                    ) -> SpatialSamples:
    """What a replay of `plan` needs at `times`: joint motion, feedforward torques, hand wrenches.

    Args:
        system: the SpatialSystem the plan is for (at the plan's payload).
        path: the plan's path (a JointPath for one arm, an ObjectPath for a pair).
        plan: plan_spatial's answer.
        times: (n,) [s] within [0, plan.duration].
        ends: a pair's segment_wrenches(system, path, plan), when already at hand (None: made
            here; a caller sampling one plan many times passes them).

    Returns:
        SpatialSamples (joints in system.joint_names order; wrenches 6 per hand).

    Raises:
        LimitError: times outside the plan, or a path the system does not plan.
    """
    s, sd, sdd = path_at_times(plan, times)
    x = sd**2
    t = np.atleast_1d(np.asarray(times, dtype=float))
    if len(system.arms) == 2:
        if not isinstance(path, ObjectPath):
            raise LimitError(f"{system.name} holds an object: it plans object paths")
        free = arms_only(system)
        maps = pair_maps(system, path, s, free)
        y_a, y_b = ends if ends is not None else segment_wrenches(system, path, plan)
        i = np.clip(np.searchsorted(plan.s, s, side="right") - 1, 0, plan.u.size - 1)
        w = ((s - plan.s[i]) / (plan.s[i + 1] - plan.s[i]))[:, None]
        y = (1.0 - w) * y_a[i] + w * y_b[i]
        wrenches = hand_wrenches(maps, sdd, x, y)
        tau, qd, qdd = motion_torques(free, maps, sdd, x, wrenches, system.arms)
        q = maps.q
    else:
        if not isinstance(path, JointPath):
            raise LimitError(f"{system.name}: one arm plans joint paths")
        q, q_s, q_ss = path.evaluate(s)
        qd = q_s * sd[:, None]
        qdd = q_s * sdd[:, None] + q_ss * x[:, None]
        tau = rnea_batch(system, q, qd, qdd)
        wrenches, y = np.zeros((s.size, 0)), np.zeros((s.size, 0))
    return SpatialSamples(t=t, s=s, sd=sd, sdd=sdd, q=q, qd=qd, qdd=qdd, tau=tau,
                          wrenches=wrenches, y=y, joints=system.joint_names,
                          hands=system.arms if len(system.arms) == 2 else ())

"""The planned motion as a reference signal: the trajectory's fine samples read at any time.

Between two fine samples the path parameter follows the plan exactly: s'' is constant on a
segment, so s(t) = s_i + s'_i tau + u tau^2 / 2 (tau = t - t_i). Everything else is
interpolated linearly in s (where it is smooth), not in t: near rest s ~ t^2 and an
interpolation in t would be off by ~1e-4 rad over the first samples. Joint velocities are
q_s(s) s'(t) with q_s = qd / s' interpolated in s.

A trajectory samples each segment at both ends, so a segment join appears twice with the same
t (each side with its own s'', hence its own torques). The reference is right-continuous: at a
join it takes the values of the segment that starts there, which is what a motor commanded
from that instant on must produce.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.planning.trajectory import Trajectory

MEAN_SUBSAMPLES = 16  # midpoint rule per simulator step for the held (mean) torques


@dataclass(frozen=True)
class Reference:
    """Planned values at times `t` (K,): joints q, qd, qdd (K, nv), torques tau (K, p) [N m],
    grip wrenches (K, 3 h), path parameter s and s' (K,), active-bound count (K,)."""

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    grip: np.ndarray
    active_count: np.ndarray


def sample_indices(t_plan: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each time (clamped to the plan), the sample i with t_i <= t < t_i+1 (right-continuous
    at repeated times) and the time since it [s]."""
    t_plan = np.asarray(t_plan, dtype=float)
    times = np.clip(np.asarray(times, dtype=float), t_plan[0], t_plan[-1])
    i = np.searchsorted(t_plan, times, side="right") - 1
    i = np.clip(i, 0, t_plan.size - 2)
    return i, times - t_plan[i]


def _joint_rates(traj: Trajectory) -> np.ndarray:
    """q_s = qd / s' at every sample; where s' = 0 (rest) extrapolated from the neighbours."""
    sd = traj.sd
    moving = sd > 1e-9 * max(float(np.max(sd)), 1e-300)
    q_s = np.zeros_like(traj.qd)
    q_s[moving] = traj.qd[moving] / sd[moving, None]
    idx = np.flatnonzero(moving)
    for j in np.flatnonzero(~moving):
        after = idx[idx > j][:2]
        before = idx[idx < j][-2:]
        pair = after if after.size == 2 else before
        if pair.size < 2:
            continue
        a, b = pair
        ds = traj.s[b] - traj.s[a]
        w = (traj.s[j] - traj.s[a]) / ds if ds != 0 else 0.0
        q_s[j] = q_s[a] + w * (q_s[b] - q_s[a])
    return q_s


class ReferenceSignal:
    """Evaluate a trajectory at arbitrary times (vectorised)."""

    def __init__(self, traj: Trajectory) -> None:
        self.traj = traj
        self.q_s = _joint_rates(traj)

    def _locate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tr = self.traj
        i, tau = sample_indices(tr.t, times)
        u = tr.sdd[i]
        s = tr.s[i] + tr.sd[i] * tau + 0.5 * u * tau**2
        lo, hi = tr.s[i], tr.s[i + 1]
        s = np.clip(s, np.minimum(lo, hi), np.maximum(lo, hi))
        sd = np.maximum(tr.sd[i] + u * tau, 0.0)
        span = hi - lo
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(span > 0, (s - lo) / span, 0.0)
        return i, np.clip(w, 0.0, 1.0), s, sd

    @staticmethod
    def _lerp(values: np.ndarray, i: np.ndarray, w: np.ndarray) -> np.ndarray:
        shape = (-1,) + (1,) * (values.ndim - 1)
        return values[i] * (1.0 - w.reshape(shape)) + values[i + 1] * w.reshape(shape)

    def at(self, times: np.ndarray) -> Reference:
        """The planned motion at `times` [s] (clamped to [0, duration])."""
        tr = self.traj
        times = np.asarray(times, dtype=float)
        i, w, s, sd = self._locate(times)
        q_s = self._lerp(self.q_s, i, w)
        return Reference(
            t=times, s=s, sd=sd, q=self._lerp(tr.q, i, w), qd=q_s * sd[:, None],
            qdd=self._lerp(tr.qdd, i, w), tau=self._lerp(tr.tau, i, w),
            grip=self._lerp(tr.grip, i, w), active_count=tr.active_count[np.where(w < 0.5, i, i + 1)],
        )

    def values(self, name: str, times: np.ndarray) -> np.ndarray:
        """One sampled array of the trajectory (`tau`, `grip`, `q`, ...) interpolated in s."""
        i, w, _, _ = self._locate(np.asarray(times, dtype=float))
        return self._lerp(getattr(self.traj, name), i, w)

    def step_means(self, name: str, starts: np.ndarray, dt: float,
                   subsamples: int = MEAN_SUBSAMPLES) -> np.ndarray:
        """Mean of `name` over [t, t + dt] for each start t (midpoint rule, `subsamples` points):
        the constant a motor must hold over a simulator step to deliver the planned impulse."""
        starts = np.asarray(starts, dtype=float)
        offsets = (np.arange(subsamples) + 0.5) / subsamples * dt
        grid = (starts[:, None] + offsets[None, :]).reshape(-1)
        vals = self.values(name, grid)
        return vals.reshape(starts.size, subsamples, *vals.shape[1:]).mean(axis=1)


def reference_at(traj: Trajectory, times: np.ndarray) -> Reference:
    """The planned motion at `times` [s] (clamped to [0, duration])."""
    return ReferenceSignal(traj).at(times)

"""The planned motion, sampled densely, that checks itself against its bounds.

From a PhaseProfile (x = s'^2 on the grid, u = s'' per segment) the trajectory is sampled `fine`
times per segment (both ends included in the check). Torques and grip wrenches are
re-evaluated there by inverse dynamics of the motion itself (problem.motion_dynamics: one
batched Pinocchio rnea at (q, q', q'') of the fine samples, not the planner's coefficients).
For the pair, whose torques are not unique, the torque distribution at each segment end is
the one with the smallest largest |row|/bound (exact, from the circuits of the rows:
planners.base.minimax_by_circuits), linearly blended along the segment and projected back
onto the equations of motion (the closest solution of them).

The check judges the TRUE bounds, not the planner's rows: motors by |tau|/T (peak) or
|tau|/T + |v|/w (the linear envelope itself, not its tangent cuts), joint speeds |q'|/v and
accelerations |q''|/a from the motion at the fine samples (`check_row_names`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from torus_bench.errors import LimitViolation, TorusBenchError
from torus_bench.model.system import System
from torus_bench.paths.path import WorkpiecePath
from torus_bench.planning.bounds import Bounds, CheckSamples
from torus_bench.planning.limits import MotionLimits, joint_samples
from torus_bench.planning.lp import INF, LPBatch, LPSolver, solve_batch
from torus_bench.planning.options import PlanOptions
from torus_bench.planning.planners.base import PhaseProfile, minimax_by_circuits
from torus_bench.planning.problem import PathDynamics, motion_dynamics
from torus_bench.planning.segments import SegmentRows

ACTIVE_TOL = 5e-3  # a bound counts as active at |row| >= (1 - 0.5%) of it
CHECK_TOL = 1e-3  # the plan must keep max |row|/bound <= 1 + 1e-3 on the fine grid


@dataclass(frozen=True)
class Trajectory:
    """Time-parameterised rest-to-rest motion. Arrays over M fine samples unless named grid_*:
    `fine` + 1 samples per segment, both ends included, so a segment join appears twice (same
    t and s, each side with its own s'').

    t [s], s, sd = s' [1/s], sdd = s'' [1/s^2]; q, qd, qdd: generalised coordinates;
    arm_q: per arm (M, 3) angles theta, phi, psi [rad]; tau (M, p) [N m]; grip (M, 3 h):
    (fx [N], fz [N], m [N m]) per hand on the bar; ratios (M, r) |row|/bound of the bounded
    rows named `row_names`; active_count (M,) number of rows within ACTIVE_TOL of their bound.
    joint_qd, joint_qdd (M, 3 per arm): speed [rad/s] and acceleration [rad/s^2] of every joint
    in `limits.joints` order (the pair's passive right wrist included); motor_speed (M, p)
    [rad/s] = B^T q'. `limits`: the joint limits, motor model and boundary speeds planned for.

    Args:
        The fields above; `planning.plan` makes it (build_trajectory), checked.

    Raises:
        Nothing on construction; `check()` raises LimitViolation.
    """

    planner: str
    system: str
    payload: float
    bounds: Bounds
    gridpoints: int
    duration: float
    grid_s: np.ndarray
    grid_x: np.ndarray
    grid_u: np.ndarray
    mvc: np.ndarray | None
    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    arm_q: dict[str, np.ndarray]
    arm_qd: dict[str, np.ndarray]
    tau: np.ndarray
    grip: np.ndarray
    ratios: np.ndarray
    row_names: tuple[str, ...]
    actuators: tuple[str, ...]
    hands: tuple[str, ...]
    min_active_theory: int
    fine: int
    solve_time: float
    joint_qd: np.ndarray
    joint_qdd: np.ndarray
    motor_speed: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)
    info: dict[str, object] = field(default_factory=dict)
    bar_angle: np.ndarray | None = None  # (M,) alpha [rad] at the fine samples: the grip rows' axes

    @property
    def limits(self) -> MotionLimits:
        return self.bounds.motion_limits(self.system)

    @property
    def peak_joint_speed(self) -> np.ndarray:
        """Largest |q_j'| per joint over the fine grid [rad/s], `limits.joints` order."""
        return np.max(np.abs(self.joint_qd), axis=0)

    @property
    def peak_joint_acceleration(self) -> np.ndarray:
        """Largest |q_j''| per joint over the fine grid [rad/s^2]."""
        return np.max(np.abs(self.joint_qdd), axis=0)

    @property
    def max_joint_speed(self) -> float:
        return float(np.max(self.peak_joint_speed))

    @property
    def max_joint_acceleration(self) -> float:
        return float(np.max(self.peak_joint_acceleration))

    @property
    def max_torque_ratio(self) -> float:
        return float(np.max(np.abs(self.tau) / self.bounds.torque_limits))

    @property
    def max_force(self) -> float | None:
        """Largest grip force component of any hand [N] (None for single arms)."""
        if self.system != "pair":
            return None
        forces = self.grip.reshape(len(self.t), -1, 3)[:, :, :2]
        return float(np.max(np.abs(forces)))

    @property
    def max_force_ratio(self) -> float | None:
        """world grip: largest |force component| / F; bar, cone: the largest grip row's
        |row| / bound (fine grid); None without a force limit."""
        if self.bounds.force_limit is None or self.system != "pair":
            return None
        if self.bounds.grip != "world":
            return float(np.max(self.bound_ratios()[:, len(self.actuators):]))
        force = self.max_force
        assert force is not None, "a pair's trajectory has grip forces"
        return float(force / self.bounds.force_limit)

    def grip_row_peaks(self) -> dict[str, float]:
        """Peak |row| / bound of each grip row (the grip model's rows, fine grid)."""
        ratios = self.bound_ratios()[:, len(self.actuators):]
        names = self.row_names[len(self.actuators):]
        return {name: float(np.max(ratios[:, j])) for j, name in enumerate(names)}

    def grip_utilisation(self) -> dict[str, float]:
        """Physical peaks of the grip quantities (GripModel.utilisation), {} for an arm."""
        if self.system != "pair" or self.bar_angle is None:
            return {}
        return self.bounds.grip_model.utilisation(self.grip, self.bar_angle, self.hands)

    @property
    def max_ratio(self) -> float:
        return float(np.max(self.bound_ratios()))

    def bound_ratios(self) -> np.ndarray:
        """|row| / bound (M, r) recomputed from the torques and grip wrenches this trajectory
        carries, rows in `row_names` order (the order of problem.path_dynamics). At build time
        it equals `ratios`; a trajectory whose tau or grip were changed afterwards is judged
        by what it now commands, not by the stored ratios. Motors against their TRUE envelope,
        the grip model's rows (planning/grip.py) from the grip wrenches and bar angles, joints
        against their speed and acceleration limits (see check_row_names)."""
        motion = CheckSamples(tau=self.tau, motor_speed=self.motor_speed, grip=self.grip,
                              bar_angle=self.bar_angle, hands=self.hands, joint_qd=self.joint_qd,
                              joint_qdd=self.joint_qdd)
        items = self.bounds.items(self.system, self.actuators, self.hands)
        return np.hstack([bound.ratios(motion) for bound in items])

    @property
    def active(self) -> np.ndarray:
        """(M, r) which bounded rows (`row_names`) are within ACTIVE_TOL of their bound."""
        return self.bound_ratios() >= 1.0 - ACTIVE_TOL

    @property
    def active_count(self) -> np.ndarray:
        """(M,) how many bounded rows are active at each sample."""
        return self.active.sum(axis=1)

    @property
    def saturated_fraction(self) -> float:
        """Share of the duration with at least 1 + p - d active bounds (Bobrow & McCarthy)."""
        ok = self.active_count >= self.min_active_theory
        dt = np.diff(self.t)
        mid = ok[:-1] & ok[1:]
        return float(np.sum(dt[mid]) / self.duration) if self.duration > 0 else 0.0

    def check(self, tol: float = CHECK_TOL) -> None:
        """Raise LimitViolation if any bounded row exceeds 1 + tol on the fine grid."""
        ratios = self.bound_ratios()
        worst = np.unravel_index(int(np.argmax(ratios)), ratios.shape)
        ratio = float(ratios[worst])
        if ratio > 1.0 + tol:
            raise LimitViolation(self.row_names[worst[1]], ratio, float(self.s[worst[0]]), CHECK_TOL)

    def phase_plane(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, s') of the trajectory on the planning grid."""
        return self.grid_s, np.sqrt(np.maximum(self.grid_x, 0.0))


def segment_times(s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Time of each segment with constant s'': 2 ds / (s'_i + s'_i+1)."""
    sd = np.sqrt(np.maximum(x, 0.0))
    denom = sd[:-1] + sd[1:]
    if np.any(denom <= 0):
        raise TorusBenchError("profile stands still on a segment (s' = 0 at both ends)")
    return 2.0 * np.diff(s) / denom


@dataclass(frozen=True)
class Solution:
    """A planner's profile on the grid, with the problem it solved (no fine-grid check yet)."""

    profile: PhaseProfile
    dynamics: PathDynamics
    rows: SegmentRows
    bounds: Bounds
    timings: dict[str, float]

    @property
    def duration(self) -> float:
        return float(np.sum(segment_times(self.profile.s, self.profile.x)))

    @property
    def solve_time(self) -> float:
        return self.timings["dynamics"] + self.timings["planner"]


def _end_distributions(pd: PathDynamics, rows: SegmentRows, profile: PhaseProfile,
                       solver: LPSolver) -> tuple[np.ndarray, np.ndarray]:
    """w = (tau, lam) at the start (a) and end (b) of each segment: the minimax-ratio y."""
    coef = np.concatenate([pd.T, pd.Lf], axis=1)
    w0 = np.concatenate([pd.t0, pd.lf0], axis=1)
    n_seg = rows.n_segments
    idx = np.concatenate([np.arange(n_seg), np.arange(1, n_seg + 1)])  # sample of each end
    fixed = np.stack([np.tile(profile.u, 2), profile.x[idx]], axis=1)
    # the exact minimax y from the circuits (LPs only where the circuits leave y open); the
    # fine-grid check judges the torques actually chosen
    t, y = minimax_by_circuits(rows.Cp[idx], rows.up[idx], fixed, solver)
    if pd.n_rows > len(pd.actuators) and _grip_margin_wanted(pd):
        y = _widest_grip_margin(rows.Cp[idx], rows.up[idx], fixed, len(pd.actuators), t, y, solver)
    w = np.einsum("nwk,nk->nw", coef[idx], np.concatenate([fixed, y], axis=1)) + w0[idx]
    return w[:n_seg], w[n_seg:]


def _grip_margin_wanted(pd: PathDynamics) -> bool:
    """A friction grip: its squeeze is chosen for the widest margin (see _widest_grip_margin)."""
    return any(name.endswith("grip f_n") for name in pd.row_names)


def _widest_grip_margin(Cp: np.ndarray, up: np.ndarray, fixed: np.ndarray, p: int, t: np.ndarray,
                        y: np.ndarray, solver: LPSolver) -> np.ndarray:
    """Second pass for a friction grip: with (u, x) fixed and every torque row kept within
    max(t, 1) (the first pass's minimax), the y that minimises the largest grip row ratio, so
    that the pads squeeze and carry with the widest margin the motors allow (the first pass
    stops at the binding torque and may leave a pad at its friction or tipping edge). Falls
    back to the first pass's y where the second LP does not improve it."""
    n, r, nz = Cp.shape
    k = nz - 2
    c = np.einsum("nrk,nk->nr", Cp[:, :, :2], fixed) + (1.0 - up)
    Cy = Cp[:, :, 2:]
    cap = np.maximum(t, 1.0) * (1.0 + 1e-9)
    g = r - p  # grip rows
    zeros = np.zeros((n, p, 1))
    ones = np.ones((n, g, 1))
    C = np.concatenate([np.concatenate([Cy[:, :p], zeros], axis=2),
                        np.concatenate([Cy[:, p:], -ones], axis=2),
                        np.concatenate([Cy[:, p:], ones], axis=2)], axis=1)
    lo = np.concatenate([-cap[:, None] - c[:, :p], np.full((n, g), -INF), -c[:, p:]], axis=1)
    hi = np.concatenate([cap[:, None] - c[:, :p], -c[:, p:], np.full((n, g), INF)], axis=1)
    lb = np.tile(np.concatenate([np.full(k, -INF), [0.0]]), (n, 1))
    ub = np.full((n, k + 1), INF)
    cost = np.zeros((n, k + 1))
    cost[:, -1] = 1.0
    results = solve_batch(LPBatch(cost, C, lo, hi, lb, ub), solver, gap_tol=float("inf"))
    out = y.copy()
    before = np.max(np.abs(c[:, p:] + np.einsum("nrk,nk->nr", Cy[:, p:], y)), axis=1)
    for i, res in enumerate(results):
        if not res.feasible:
            continue
        yi = np.asarray(res.point[:k])
        vals = c[i] + Cy[i] @ yi
        if np.max(np.abs(vals[:p])) <= cap[i] * (1 + 1e-6) and np.max(np.abs(vals[p:])) < before[i]:
            out[i] = yi
    return out


def build_trajectory(system: System, path: WorkpiecePath, sol: Solution, *, fine: int = 10,
                     options: PlanOptions | None = None) -> Trajectory:
    """The trajectory of a solution, sampled `fine` times per segment, with its bounds' ratios
    on those samples (by inverse dynamics of the motion itself)."""
    options = options or PlanOptions()
    solver = options.solver or LPSolver()
    elbow = options.elbow
    pd, rows, profile, bounds = sol.dynamics, sol.rows, sol.profile, sol.bounds
    solve_time, timings = sol.solve_time, sol.timings
    s_grid, x_grid, u_grid = profile.s, profile.x, profile.u
    n_seg = u_grid.size
    seg_t = segment_times(s_grid, x_grid)
    t_grid = np.concatenate([[0.0], np.cumsum(seg_t)])
    # fine samples: segment i, theta = j / fine, j = 0..fine (both ends, for the check)
    theta = np.linspace(0.0, 1.0, fine + 1)
    seg = np.repeat(np.arange(n_seg), fine + 1)
    th = np.tile(theta, n_seg)
    s_f = s_grid[seg] + th * (s_grid[seg + 1] - s_grid[seg])
    s_f = np.clip(s_f, s_grid[0], s_grid[-1])
    x_f = np.maximum(x_grid[seg] + 2.0 * u_grid[seg] * (s_f - s_grid[seg]), 0.0)
    sd_f = np.sqrt(x_f)
    sd_i = np.sqrt(np.maximum(x_grid[seg], 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(sd_i + sd_f > 0, 2.0 * (s_f - s_grid[seg]) / (sd_i + sd_f), 0.0)
    t_f = t_grid[seg] + dt
    u_f = u_grid[seg]
    w_lin = None
    if pd.k:  # the pair: the planned distributions at the segment ends, blended
        wa, wb = _end_distributions(pd, rows, profile, solver)
        w_lin = (1.0 - th)[:, None] * wa[seg] + th[:, None] * wb[seg]
    fd = motion_dynamics(system, path, s_f, u_f, x_f, w_lin, elbow)
    tau = fd.tau
    grip = fd.grip
    qd = fd.q_s * sd_f[:, None]
    qdd = fd.q_s * u_f[:, None] + fd.q_ss * x_f[:, None]
    arm_q = {arm: v[0] for arm, v in fd.arm_q.items()}
    arm_qd = {arm: v[1] * sd_f[:, None] for arm, v in fd.arm_q.items()}
    _, jq_s, jq_ss = joint_samples(fd.arm_q, system.arms)
    joint_qd = jq_s * sd_f[:, None]
    joint_qdd = jq_s * u_f[:, None] + jq_ss * x_f[:, None]
    d = 3  # degrees of freedom: an arm has 3 joints, the closed pair 5 joints - 2 loop rows
    traj = Trajectory(
        planner=profile.planner, system=system.name, payload=system.payload, bounds=bounds,
        gridpoints=s_grid.size, duration=float(t_grid[-1]), grid_s=s_grid, grid_x=x_grid,
        grid_u=u_grid, mvc=profile.mvc, t=t_f, s=s_f, sd=sd_f, sdd=u_f, q=fd.q, qd=qd, qdd=qdd,
        arm_q=arm_q, arm_qd=arm_qd, tau=tau, grip=grip, ratios=np.zeros((s_f.size, 0)),
        row_names=check_row_names(system.actuator_names, system.arms, bounds, system.name),
        actuators=system.actuator_names, hands=system.arms,
        min_active_theory=1 + system.n_actuators - d, fine=fine, solve_time=solve_time,
        timings=dict(timings or {}), info=dict(profile.info), joint_qd=joint_qd,
        joint_qdd=joint_qdd, motor_speed=qd @ system.B, bar_angle=fd.X[:, 2].copy(),
    )
    return replace(traj, ratios=traj.bound_ratios())


def check_row_names(actuators: tuple[str, ...], hands: tuple[str, ...], bounds: Bounds,
                    system: str) -> tuple[str, ...]:
    """Names of the fine check's columns (Trajectory.bound_ratios), in the bounds' order: motors,
    grip rows, joint speeds, joint accelerations, then any further bounds."""
    return tuple(name for bound in bounds.items(system, actuators, hands)
                 for name in bound.check_names(tuple(hands)))

"""The spatial replay's joint feedback: PD gains in acceleration units scaled by each joint's
apparent inertia, and how close the explicit discrete PD loop is to instability.

`InertiaGains(kp, kd)`: tau_i = tau_ff,i + m_i(q_ref) (kp e_i + kd e_dot_i), kp [1/s^2], kd [1/s]
the same for every joint, m_i = 1 / (M^-1)_ii the inertia joint i's motor feels with the other
joints free (M: MuJoCo's joint-space inertia of the tree at the reference). Fixed N m/rad gains
(`sim.replay.Gains`) put the loop's speed in the arm: the Panda profile's gains on an xArm7's
0.17 kg last link give kd dt / M_77 ~ 86, and the replay failed.

The discrete loop: MuJoCo's semi-implicit Euler, PD on the state at the step's start, frozen M
and no Coriolis terms. For gain matrices Kp = kp D, Kd = kd D (D diagonal) every mode of
M^-1 D (eigenvalue lam > 0) is a scalar loop with a = kp dt^2 lam, b = kd dt lam, stable iff
b < 2 and a + 2 b < 4 (Jury). `loop_ratio` = lam_max (kp dt^2 + 2 kd dt) / 4: 1 is the edge,
1 / ratio the gain margin. Measured on panda_reach at 5.2 kg with the old N m/rad gains (ratio
0.85) scaled up: ratio 1.02 still tracked to 4e-6 rad, 1.11 lost it (2.3 mrad, 32% of a limit
beyond the limits). The replay refuses a ratio above LOOP_RATIO_LIMIT (errors.
UnstableGainsError: such a replay measures the loop's own ringing, not the plan) and reports
it in its metrics. The welds of a pair only stiffen the effective inertia (the constrained
M^-1 is <= the tree's), so the tree's ratio bounds the closed chain's.

Why m_i = 1 / (M^-1)_ii: with D = diag(m) the diagonal of M^-1 D is all ones, so its
eigenvalues (those of an SPD matrix) sum to n and lam_max < n, on any arm: the profile's gains
are stable on every 7-joint arm and every 14-joint pair, whatever the masses. The diagonal M_ii
(the inertia with the other joints locked) has no such bound: lam_max of M^-1 diag(M) is 190 to
475 on the spatial suite (presumably: the wrist can turn the hand about the box, a motion of small inertia,
while each M_ii carries the box's m r^2) against <= 2.8 for 1 / (M^-1)_ii. The full matrix
(computed torque, M (kp e + kd e_dot)) decouples the joints exactly but not once a motor is
clipped: a clipped joint's error keeps pushing the others through M's off-diagonal terms; the
pair's lift at 35 kg (torque-limited) blew up at kp 2500, kd 100 and tracked at 20 kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.errors import SimulationError

# refuse a replay whose loop_ratio is above this (a gain margin below 1.1): the measured edge
# is between 1.02 and 1.11, and the Panda's old N m/rad profile gains (0.85) still pass
LOOP_RATIO_LIMIT = 0.9
LOOP_SAMPLES = 64  # reference states at which the ratio is evaluated
# the spatial profile's gains and the replay's default (validation/profiles/spatial.toml):
# critically damped (kd = 2 sqrt(kp)), 200 rad/s; ratio < 0.35 on any 7-joint arm at 0.25 ms
DEFAULT_KP_PER_S2 = 40000.0
DEFAULT_KD_PER_S = 400.0


@dataclass(frozen=True)
class InertiaGains:
    """PD in acceleration units: tau_pd,i = m_i(q_ref) (kp e_i + kd e_dot_i), kp [1/s^2],
    kd [1/s], m_i = 1 / (M^-1)_ii (`apparent_inertia`)."""

    kp: float
    kd: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp) and math.isfinite(self.kd)) or self.kp < 0 or self.kd < 0:
            raise SimulationError(f"PD gains must be finite and >= 0, got kp={self.kp!r} 1/s^2, "
                                  f"kd={self.kd!r} 1/s")

    def bound(self, dt: float, n: int) -> float:
        """The largest loop_ratio these gains can have on any system of n joints (lam < n)."""
        return n * (self.kp * dt * dt + 2.0 * self.kd * dt) / 4.0

    def describe(self) -> str:
        return f"kp {self.kp:g} 1/s^2, kd {self.kd:g} 1/s (x 1/(M^-1)_ii)"


def inertia_matrix(m: Any, d: Any, q: np.ndarray) -> np.ndarray:
    """MuJoCo's joint-space inertia (dense, nv x nv) of the tree at positions q (on d's
    scratch: kinematics, com positions, composite rigid bodies)."""
    import mujoco

    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_makeM(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def apparent_inertia(M: np.ndarray) -> np.ndarray:
    """m_i = 1 / (M^-1)_ii [kg m^2]: joint i's inertia with the other joints free."""
    return 1.0 / np.diag(np.linalg.inv(M))


def fixed_gains_ratio(M: np.ndarray, kp: np.ndarray, kd: np.ndarray, dt: float) -> float:
    """loop_ratio of per-motor gains kp [N m/rad], kd [N m s/rad] at inertia M: with
    lam_max(M^-1 K) the largest eigenvalue (real: M^-1 times a diagonal >= 0), exact when kp
    and kd are proportional (the profiles' "limit" and "uniform" scalings are)."""
    def lam(k: np.ndarray) -> float:
        return float(np.max(np.linalg.eigvals(np.linalg.solve(M, np.diag(k))).real))

    return (dt * dt * lam(kp) + 2.0 * dt * lam(kd)) / 4.0

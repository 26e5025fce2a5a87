"""Cross-engine check: MuJoCo's inverse dynamics on the planned motion against the planned torques.

`mj_inverse` is run with constraints disabled, so it returns the tree's generalised force
f = M(q) qdd + h(q, qd) at each planned sample, computed by MuJoCo alone. The plan says
f = B tau + J^T lam (lam: the right hand's force on the bar, the plan's right grip fx, fz).

For the pair the torques are not unique: any internal-force term in the null space of
[B, J^T] may be added. Two residuals are reported:

- `full`: |M qdd + h - B tau - J^T lam| with the planned lam, i.e. the plan's own (tau, lam);
- `projected`: the same with the loop force projected out: Z^T (M qdd + h - B tau), where the
  columns of Z span the loop's admissible velocities (J Z = 0), so that J^T lam drops out.
  This is the check "up to the null-space term": it holds for every torque distribution.

For a single arm both are |M qdd + h - tau| (B = I). Units N m (joint torques).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.model.system import LOOP_SITES, System
from torus_bench.planning.trajectory import Trajectory


@dataclass(frozen=True)
class InverseCheck:
    """Residuals per sample (M,) [N m] and their maxima; `samples` = number of planned samples."""

    full: np.ndarray
    projected: np.ndarray
    samples: int

    @property
    def full_max(self) -> float:
        return float(np.max(self.full))

    @property
    def projected_max(self) -> float:
        return float(np.max(self.projected))

    def metrics(self) -> dict[str, object]:
        return {"samples": self.samples, "full_max_nm": self.full_max,
                "projected_max_nm": self.projected_max}


def mujoco_inverse(system: System, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's tree inverse dynamics (constraints off) at samples (M, nv): the generalised
    forces (M, nv) [N m] and, for the pair, the loop Jacobians (M, 2, nv) d(bar end - right
    wrist)/dq (x, z rows) from `mj_jacSite`."""
    import mujoco

    m, d = system.mujoco_copy()  # its own: the constraints are switched off for this pass
    m.opt.disableflags = int(m.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    pair = system.name == "pair"
    sites = tuple(m.site(name).id for name in LOOP_SITES) if pair else ()
    n = len(q)
    forces = np.empty((n, system.nv))
    jac = np.zeros((n, 2, system.nv))
    jp_a = np.zeros((3, system.nv))
    jp_b = np.zeros((3, system.nv))
    for k in range(n):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(m, d)
        forces[k] = d.qfrc_inverse
        if pair:
            mujoco.mj_jacSite(m, d, jp_a, None, sites[0])
            mujoco.mj_jacSite(m, d, jp_b, None, sites[1])
            jac[k] = (jp_a - jp_b)[[0, 2]]
    return forces, jac


def inverse_check(system: System, traj: Trajectory) -> InverseCheck:
    """Compare MuJoCo's inverse dynamics with the planned (tau, lam) at every planned sample."""
    forces, jac = mujoco_inverse(system, traj.q, traj.qd, traj.qdd)
    rhs = traj.tau @ system.B.T
    if system.name == "pair":
        k = traj.hands.index("right")
        lam = traj.grip[:, 3 * k:3 * k + 2]
        full = forces - rhs - np.einsum("nmv,nm->nv", jac, lam)
        _, _, Vt = np.linalg.svd(jac)
        Z = np.transpose(Vt[:, 2:], (0, 2, 1))  # (M, nv, nv - 2), orthonormal, J Z = 0
        projected = np.einsum("nvk,nv->nk", Z, forces - rhs)
    else:
        full = forces - rhs
        projected = full
    return InverseCheck(full=np.max(np.abs(full), axis=1), projected=np.max(np.abs(projected), axis=1),
                        samples=len(traj.t))

"""Pinocchio vs MuJoCo on one URDF system at random states: the known answer that the system
files' two engines agree (tests/model) and that the replay's model keeps them agreeing
(tests/sim). Importable from every test folder (tests/conftest.py)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def engine_gap(system, m, rng: np.random.Generator, states: int = 10,
               frames: Sequence[str] = ()) -> float:
    """Worst relative difference of M (Frobenius) and of the bias forces, Pinocchio (system)
    vs the MuJoCo model m, at `states` random states inside the joint ranges (|v| <= 2 rad/s),
    and of the `frames`' positions [m] and rotation entries (sites of m of the same names)."""
    import mujoco
    import pinocchio as pin

    d = mujoco.MjData(m)
    lower, upper = system.position_limits
    worst = 0.0
    for _ in range(states):
        q, v = rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, system.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        M_mj = np.zeros((system.nv, system.nv))
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(system.pin_model, system.pin_data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(system.pin_model, system.pin_data, q, v)
        worst = max(worst, np.linalg.norm(M - M_mj) / np.linalg.norm(M_mj),
                    np.linalg.norm(h - d.qfrc_bias) / np.linalg.norm(d.qfrc_bias))
        if frames:
            pin.framesForwardKinematics(system.pin_model, system.pin_data, q)
        for f in frames:
            oMf = system.pin_data.oMf[system.pin_model.getFrameId(f)]
            sid = m.site(f).id
            worst = max(worst, float(np.abs(oMf.translation - d.site_xpos[sid]).max()),
                        float(np.abs(oMf.rotation.reshape(-1) - d.site_xmat[sid]).max()))
    return worst

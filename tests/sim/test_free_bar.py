"""The plan's grip wrenches against MuJoCo's free-body dynamics of the bar alone (no arms, no
contact): applied open loop at the bar's centre (force sum; moments about each grip point
moved to the centre), they carry a free bar along the planned pose. This separates the
contact replay's slip (tests/sim/test_contact.py) from the plan: the wrenches are right."""

from __future__ import annotations

import mujoco
import numpy as np

from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.resources import repo_root

CASE1 = repo_root() / "validation" / "paths" / "case1.toml"


def _free_bar_error(scale: float, horizon: float = 0.1) -> float:
    """Largest |pose - planned pose| over [0, horizon] s (m; alpha in rad times 0.381 m) of a
    free MuJoCo bar driven by `scale` x the plan's grip wrenches (gravity unscaled)."""
    pair = build_system("pair", 6.0)
    path = load_path(CASE1)
    tr = plan(pair, path, Bounds.for_system(pair, 200.0, grip="cone", friction=0.5), gridpoints=200)
    length = pair.bar.length
    X, _, _ = path.evaluate(tr.s)
    t, idx = np.unique(tr.t, return_index=True)  # a segment join appears twice
    grip, pose = tr.grip[idx], X[idx]
    m = pair.payload
    xml = f"""<mujoco><option timestep="0.0001" gravity="0 0 -{pair.gravity}" integrator="RK4"/>
    <worldbody><body name="bar"><joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 0 1"/>
    <joint type="hinge" axis="0 -1 0"/><inertial pos="0 0 0" mass="{m}"
    diaginertia="{1e-4 * m} {m * length ** 2 / 12} {m * length ** 2 / 12}"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qpos[:] = pose[0]
    worst = 0.0
    while data.time < horizon:
        tm = data.time + 0.5 * model.opt.timestep
        g = np.array([np.interp(tm, t, grip[:, j]) for j in range(6)]) * scale
        a = np.interp(tm, t, pose[:, 2])
        e = 0.5 * length * np.array([np.cos(a), np.sin(a)])
        force = g[0:2] + g[3:5]
        moment = g[2] + g[5] + (-e[0] * g[1] + e[1] * g[0]) + (e[0] * g[4] - e[1] * g[3])
        data.xfrc_applied[1] = [force[0], 0.0, force[1], 0.0, -moment, 0.0]  # ccw = about -y
        mujoco.mj_step(model, data)
        ref = np.array([np.interp(data.time, t, pose[:, j]) for j in range(3)])
        err = np.abs(data.qpos - ref) * np.array([1.0, 1.0, 0.5 * length])
        worst = max(worst, float(err.max()))
    return worst


def test_plan_grip_wrenches_carry_a_free_bar_along_the_planned_pose() -> None:
    """Measured: 6.2e-5 m over the first 0.1 s, 9.3e-5 m over 0.2 s (open loop, the wrenches
    interpolated linearly between the fine samples). Tolerance 1e-4 m, far below the contact
    replay's 1 mm slip tolerance."""
    assert _free_bar_error(1.0) < 1e-4


def test_wrenches_half_a_percent_short_leave_the_planned_pose() -> None:
    """Negative control: 0.5% less grip wrench (0.3 N of the bar's 59 N weight) leaves the
    pose by 0.6 mm within 0.1 s (measured), above the tolerance."""
    assert _free_bar_error(0.995) > 1e-4


def test_free_bar_check_is_deterministic() -> None:
    assert _free_bar_error(1.0, 0.02) == _free_bar_error(1.0, 0.02)

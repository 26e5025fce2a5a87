"""Systems are values: nothing a plan, a payload search or a replay does changes a system, and
any number of threads planning on one system get the serial answers bit for bit."""

from __future__ import annotations

import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from torus_bench import build_system, load_path, plan
from torus_bench.model.system import System
from torus_bench.paths.random import random_path
from torus_bench.resources import repo_root
from torus_bench.studies.payload import max_payload, static_capacity

CASE1 = repo_root() / "validation" / "paths" / "case1.toml"
N = 120


def _same(a, b) -> bool:
    """Two trajectories equal to the last bit: duration, times, joints and torques."""
    return (a.duration == b.duration and np.array_equal(a.t, b.t) and np.array_equal(a.q, b.q)
            and np.array_equal(a.tau, b.tau))


def test_with_payload_is_a_new_value_and_leaves_the_old_one() -> None:
    pair = build_system("pair", 20.0)
    heavy = pair.with_payload(60.0)
    assert heavy is not pair and heavy.payload == 60.0 and pair.payload == 20.0
    bar = pair.mj_model.body("bar").id
    assert pair.mj_model.body_mass[bar] == 20.0 and heavy.mj_model.body_mass[bar] == 60.0
    joint = pair.pin_model.getJointId(pair.joint_names[2])
    assert pair.pin_model.inertias[joint].mass == 20.0
    assert heavy.pin_model.inertias[joint].mass == 60.0
    assert pair.with_payload(20.0) is pair
    weak = pair.with_torque_limits(pair.model_torque_limits * 0.5)
    np.testing.assert_array_equal(weak.torque_limits, 0.5 * pair.model_torque_limits)
    np.testing.assert_array_equal(pair.torque_limits, pair.model_torque_limits)
    assert pair.with_gravity(1.62).gravity == 1.62 and pair.gravity == 9.81
    with pytest.raises(ValueError):  # the shared read-only arrays cannot be written to
        pair.B[0, 0] = 1.0


def test_a_system_travels_as_its_settings() -> None:
    """Pickled (Dask, multiprocessing): the same system, models rebuilt."""
    left = build_system("left", 3.5, gravity=9.0, torque_limits=[400.0, 200.0, 60.0])
    back = pickle.loads(pickle.dumps(left))
    assert isinstance(back, System)
    assert (back.name, back.payload, back.gravity) == ("left", 3.5, 9.0)
    np.testing.assert_array_equal(back.torque_limits, [400.0, 200.0, 60.0])
    q = np.array([0.3, 1.1, -0.4])
    from torus_bench.model.dynamics import chain_terms

    np.testing.assert_array_equal(chain_terms(back, q, q).h, chain_terms(left, q, q).h)


def test_threads_planning_on_one_system_get_the_serial_answers() -> None:
    """Eight threads on ONE pair at 60 kg: plans of case 1 and of a random curved path, while
    other threads run the payload search and the static capacity on the same system (on main
    these set the payload in place: 19 of 20 plans came back planned for another payload).
    Every plan equals its serial answer bit for bit, and the system is unchanged after."""
    pair = build_system("pair", 60.0)
    paths = (load_path(CASE1), random_path(3))
    serial = [plan(pair, p, gridpoints=N) for p in paths]
    cap_serial = static_capacity(pair, paths[0], gridpoints=60).min_kg
    max_serial = max_payload(pair, paths[1], gridpoints=60, tol_kg=0.5).max_payload

    def job(k: int) -> tuple[str, int, object]:
        kind = ("plan", "plan", "capacity", "max")[k % 4]
        i = (k // 4) % 2
        if kind == "plan":
            return kind, i, plan(pair, paths[i], gridpoints=N)
        if kind == "capacity":
            return kind, i, static_capacity(pair, paths[0], gridpoints=60).min_kg
        return kind, i, max_payload(pair, paths[1], gridpoints=60, tol_kg=0.5).max_payload

    with ThreadPoolExecutor(max_workers=8) as pool:
        results = list(pool.map(job, range(24)))
    plans = [(i, r) for kind, i, r in results if kind == "plan"]
    assert len(plans) == 12
    for i, traj in plans:
        assert _same(traj, serial[i]), (i, traj.duration, serial[i].duration)
    assert all(r == cap_serial for kind, _, r in results if kind == "capacity")
    assert all(r == max_serial for kind, _, r in results if kind == "max")
    assert pair.payload == 60.0
    assert pair.mj_model.body_mass[pair.mj_model.body("bar").id] == 60.0


def test_threads_replaying_one_system_get_the_serial_replay() -> None:
    """Replays of one plan on one system from four threads: each runs on its own copy of the
    MuJoCo model and data, so each equals the serial replay, and the system's model keeps its
    options (the replay sets its own timestep)."""
    from torus_bench.sim.replay import replay

    left = build_system("left", 4.0)
    traj = plan(left, load_path(CASE1), gridpoints=80)
    timestep = float(left.mj_model.opt.timestep)
    serial = replay(left, traj, timestep=0.5 * timestep)
    with ThreadPoolExecutor(max_workers=4) as pool:
        runs = list(pool.map(lambda _: replay(left, traj, timestep=0.5 * timestep), range(4)))
    for run in runs:
        np.testing.assert_array_equal(run.qpos, serial.qpos)
        np.testing.assert_array_equal(run.ctrl, serial.ctrl)
    assert float(left.mj_model.opt.timestep) == timestep

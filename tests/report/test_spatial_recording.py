"""3-D Rerun recordings of a spatial case (report/spatial_recording.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from torus_bench.errors import OutputError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.spatial_files import load_spatial_path
from torus_bench.planning.spatial import plan_spatial
from torus_bench.planning.spatial_reference import planned_motion
from torus_bench.report.recording import check_recording, read_recording
from torus_bench.report.spatial_recording import frame_poses, link_meshes, record_spatial_case
from torus_bench.resources import repo_root
from torus_bench.sim.spatial_replay import replay_spatial

PATH = repo_root() / "validation" / "paths" / "spatial" / "panda_reach.toml"


@pytest.fixture(scope="module")
def case():
    system = build_spatial_system("panda", 2.0)
    path = load_spatial_path(PATH, system)
    plan = plan_spatial(system, path, gridpoints=100)
    motion = planned_motion(system, path, plan)
    return system, plan, motion, replay_spatial(system, motion, timestep=0.001)


def test_every_link_has_its_stl_mesh() -> None:
    meshes = link_meshes(build_spatial_system("panda-pair"))
    assert {(m.arm, m.link) for m in meshes} >= {
        (arm, f"panda_link{i}") for arm in ("left", "right") for i in range(8)}
    assert all(m.file.suffix == ".stl" and m.file.is_file() for m in meshes)


def test_the_mesh_poses_are_the_arms_kinematics() -> None:
    """The hand mesh's frame is where Pinocchio puts the hand: its pose differs between two
    joint states (the meshes move) and equals the kinematics' frame."""
    import pinocchio as pin

    system = build_spatial_system("panda")
    q = np.array([[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
                  [0.3, -0.2, 0.1, -1.5, 0.2, 1.8, 0.4]])
    poses = frame_poses(system, q, ["arm_panda_hand"])
    pin.framesForwardKinematics(system.pin_model, system.pin_data, q[1])
    hand = system.pin_data.oMf[system.pin_model.getFrameId("arm_panda_hand")].homogeneous
    assert np.allclose(poses[1, 0], hand, atol=1e-12)
    assert np.abs(poses[1, 0, :3, 3] - poses[0, 0, :3, 3]).max() > 0.05


def test_the_recording_opens_with_meshes_ghost_box_torques_and_phase(case, tmp_path: Path) -> None:
    system, plan, motion, rep = case
    file = tmp_path / "reach.rrd"
    info = record_spatial_case(file, system, motion, plan, rep, title="reach")
    assert file.is_file() and check_recording(file) > 0
    assert not [p for p in tmp_path.iterdir() if p.name != "reach.rrd"]  # atomic: no leftovers
    chunks = read_recording(file)
    for entity in ("world/sim/arm/panda_link3/mesh", "world/planned/arm/panda_link3/mesh",
                   "world/sim/object/box", "world/planned/object/box",
                   "torque/arm_panda_joint6/planned", "torque/arm_panda_joint6/applied",
                   "torque/arm_panda_joint6/limit_hi", "phase/trajectory", "phase/now"):
        assert entity in chunks, entity
    columns = {name for b in chunks["world/sim/arm/panda_link3/mesh"] for name in b.schema.names}
    assert any(name.startswith("Asset3D:") for name in columns), columns
    assert info.entities["world/sim/arm/panda_link3"] == info.frames  # posed at every frame
    assert info.entities["torque/arm_panda_joint6/applied"] == len(rep.t) - 1


def test_a_plan_without_replay_records_the_ghost_only(case, tmp_path: Path) -> None:
    system, plan, motion, _ = case
    info = record_spatial_case(tmp_path / "plan.rrd", system, motion, plan, None)
    assert not any(e.startswith("world/sim") for e in info.entities)
    assert any(e.startswith("world/planned") for e in info.entities)


def test_an_unwritable_target_is_an_output_error(case, tmp_path: Path) -> None:
    system, plan, motion, rep = case
    with pytest.raises(OutputError):
        record_spatial_case(tmp_path / "missing" / "x.rrd", system, motion, plan, rep)

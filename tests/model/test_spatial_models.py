"""URDF arms from system files (issue 22, items 1-2): the Panda and the Panda pair, and a pair
a user writes for other arms of example-robot-data (a Panda and a UR5), built in Pinocchio and
MuJoCo from the same URDFs. Known answers: the URDF's limits and the file's; Pinocchio vs MuJoCo
on M, the bias forces and the object frames at random states."""

from __future__ import annotations

import pickle
import textwrap
from pathlib import Path

import numpy as np
import pytest
from engine_gap import engine_gap

from torus_bench.errors import SystemFileError, UnknownChoiceError
from torus_bench.model.spatial import OBJECT_FRAME, build_spatial_system, grasp_frame
from torus_bench.model.system_file import system_file_names
from torus_bench.resources import robot_data_dir

PANDA_ACC = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]  # Franka's published limits [rad/s^2]

PANDA_UR5 = """\
    name = "panda-ur5"
    description = "a Panda and a UR5 holding one box"

    [[arms]]
    name = "left"
    urdf = "panda_description/urdf/panda.urdf"
    locked_joints = ["panda_finger_joint1", "panda_finger_joint2"]
    base_position = [-0.5, 0.0, 0.0]
    hand_frame = "panda_hand_tcp"
    grasp_position = [0.0, 0.0, 0.12]
    grasp_rotation = [0.0, -1.5707963267948966, 0.0]

    [[arms]]
    name = "right"
    urdf = "ur_description/urdf/ur5_robot.urdf"
    base_position = [0.5, 0.0, 0.0]
    base_rotation = [0.0, 0.0, 3.141592653589793]
    hand_frame = "tool0"
    grasp_position = [0.0, 0.0, 0.12]
    grasp_rotation = [0.0, 1.5707963267948966, 0.0]
    joint_acceleration_rad_s2 = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]

    [object]
    size = [0.24, 0.08, 0.08]
    mass = 3.0
    """


@pytest.fixture(scope="module")
def panda_ur5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    file = tmp_path_factory.mktemp("systems") / "panda_ur5.toml"
    file.write_text(textwrap.dedent(PANDA_UR5))
    return file


def test_the_system_files_are_listed() -> None:
    assert {"panda", "panda-pair"} <= set(system_file_names())
    with pytest.raises(UnknownChoiceError, match="panda-pair"):
        build_spatial_system("panda-trio")


def test_limits_come_from_the_urdf_and_the_file() -> None:
    pair = build_spatial_system("panda-pair")
    assert pair.nv == 14 and pair.arms == ("left", "right")
    np.testing.assert_array_equal(pair.torque_limits, [87.0] * 4 + [12.0] * 3 + [87.0] * 4 + [12.0] * 3)
    np.testing.assert_array_equal(pair.velocity_limits, [2.175] * 4 + [2.61] * 3 + [2.175] * 4 + [2.61] * 3)
    np.testing.assert_array_equal(pair.acceleration_limits, PANDA_ACC * 2)
    lower, upper = pair.position_limits
    assert lower[3] == pytest.approx(-3.0718) and upper[3] == pytest.approx(-0.0698)
    m = pair.mj_model
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], pair.torque_limits)
    assert m.neq == 1 and m.nu == 14


def _engines_agree(system, rng: np.random.Generator, states: int = 20) -> float:
    """Worst relative difference of M (Frobenius) and the bias forces, Pinocchio vs MuJoCo, and
    of the object frames' positions [m]."""
    frames = [OBJECT_FRAME] + [grasp_frame(a) for a in system.arms[1:]]
    return engine_gap(system, system.mj_model, rng, states, frames)


@pytest.mark.parametrize("name", ["panda", "panda-pair", "panda-ur5", "ur5-pair"])
@pytest.mark.parametrize("payload", [0.0, 2.5, 12.0])
def test_pinocchio_and_mujoco_agree(name: str, payload: float, panda_ur5: Path) -> None:
    """M and bias to 1e-9 relative, object frames to 1e-9 m / 1e-9 (rotation entries), 20
    random states inside the joint ranges, at three payloads."""
    source = panda_ur5 if name == "panda-ur5" else name
    system = build_spatial_system(source, payload)
    worst = _engines_agree(system, np.random.default_rng(7))
    assert worst < 1e-9, worst


def test_the_payload_reaches_both_engines() -> None:
    """The box's weight: the wrist torques differ by the payload's gravity, in both engines, and
    a system is a value (the light one is unchanged)."""
    import mujoco

    light = build_spatial_system("panda", 0.0)
    heavy = light.with_payload(3.0)
    assert light.payload == 0.0 and heavy.payload == 3.0
    q = np.array([0.0, 0.3, 0.0, -1.8, 0.0, 2.1, 0.8])
    g = {}
    for s in (light, heavy):
        d = mujoco.MjData(s.mj_model)
        d.qpos[:] = q
        mujoco.mj_forward(s.mj_model, d)
        g[s.payload] = d.qfrc_bias.copy()
    import pinocchio as pin

    g_pin = (pin.computeGeneralizedGravity(heavy.pin_model, heavy.pin_data, q)
             - pin.computeGeneralizedGravity(light.pin_model, light.pin_data, q))
    np.testing.assert_allclose(g[3.0] - g[0.0], g_pin, atol=1e-9)
    assert np.abs(g_pin).max() > 1.0  # 3 kg at the hand is felt [N m]
    back = pickle.loads(pickle.dumps(heavy))
    assert back.payload == 3.0 and back.name == "panda"


def test_a_second_pair_from_the_same_package(panda_ur5: Path) -> None:
    system = build_spatial_system(panda_ur5)
    assert system.name == "panda-ur5" and system.nv == 13 and system.payload == 3.0
    np.testing.assert_array_equal(system.torque_limits[7:], [150.0] * 3 + [28.0] * 3)
    assert np.isinf(system.acceleration_limits[:7]).all()  # the file gives none for the Panda
    np.testing.assert_array_equal(system.acceleration_limits[7:], [10.0] * 6)


@pytest.mark.parametrize("edit, message", [
    (("hand_frame = \"tool0\"", "hand_frame = \"tool9\""), "no frame 'tool9'"),
    (("urdf = \"ur_description/urdf/ur5_robot.urdf\"", "urdf = \"ur_description/urdf/ur7.urdf\""),
     "no URDF"),
    (("size = [0.24, 0.08, 0.08]", "size = [0.24, -0.08, 0.08]"), "size must be"),
    (("mass = 3.0", "mass = -3.0"), "mass"),
    (("base_position = [0.5, 0.0, 0.0]", "base_position = [0.5, 0.0]"), "base_position must be"),
    (("name = \"right\"", "name = \"left\""), "share a name"),
    (("[object]", "colour = \"red\"\n[object]"), "unknown key 'colour'"),
    (("locked_joints = [\"panda_finger_joint1\", \"panda_finger_joint2\"]",
      "locked_joints = [\"panda_finger_joint7\"]"), "no joint 'panda_finger_joint7'"),
    (("joint_acceleration_rad_s2 = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]",
      "joint_acceleration_rad_s2 = [10.0, 10.0]"), "2 acceleration limits for 6 joints"),
    # below the range the planners resolve: planned as "infeasible" before (as --joint-acceleration-limit)
    (("joint_acceleration_rad_s2 = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]",
      "joint_acceleration_rad_s2 = [10.0, 10.0, 10.0, 10.0, 10.0, 1e-9]"),
     r"joint_acceleration_rad_s2\]: joint acceleration limit must be from 0.001 to 1e\+12"),
])
def test_bad_system_files_are_one_typed_error(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    text = textwrap.dedent(PANDA_UR5)
    assert edit[0] in text
    file = tmp_path / "bad.toml"
    file.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(SystemFileError, match=message) as info:
        build_spatial_system(file)
    assert str(file) in str(info.value)


XARM = """\
    name = "xarm"
    [[arms]]
    name = "arm"
    urdf = "xarm_description/urdf/xarm7.urdf"
    hand_frame = "link_eef"
    [object]
    size = [0.1, 0.1, 0.1]
    mass = 1.0
    """


def test_urdf_joint_friction_is_in_neither_engine(tmp_path: Path) -> None:
    """The xArm's URDF gives every joint <dynamics damping=... friction="1"/>: Pinocchio's rnea
    has neither, so MuJoCo must not either (a 1 N m dry friction the plan never saw, and its
    constraint rows were counted by the replay as joint-range hits)."""
    file = tmp_path / "xarm.toml"
    file.write_text(textwrap.dedent(XARM))
    text = (robot_data_dir() / "xarm_description/urdf/xarm7.urdf").read_text()
    assert 'friction="1"' in text  # the known answer's premise: the URDF declares it
    m = build_spatial_system(file).mj_model
    assert m.nv == 7
    np.testing.assert_array_equal(m.dof_frictionloss, np.zeros(7))
    np.testing.assert_array_equal(m.dof_damping, np.zeros(7))

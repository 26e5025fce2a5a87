"""One URDF arm in both engines: Pinocchio (joints locked, names prefixed) and a MuJoCo spec.

The URDF's `package://example-robot-data/robots/` paths are rewritten to the installed
package; MuJoCo reads the STL collision meshes (the .dae visuals are discarded) and keeps the
fixed-joint frames as bodies (`fusestatic="false"`), so that the hand frame exists in both.
Locked joints are removed in MuJoCo (their children welded at joint value 0, as Pinocchio's
`buildReducedModel` at the neutral pose) together with the URDF's mimic equalities.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from torus_bench.errors import SystemFileError
from torus_bench.model.system_file import ArmSpec
from torus_bench.resources import robot_data_dir

PACKAGE_PREFIX = "package://example-robot-data/robots/"
_ROBOT_TAG = re.compile(r"(<robot\b[^>]*>)")
MUJOCO_COMPILER = '<mujoco><compiler fusestatic="false" discardvisual="true" strippath="false"/></mujoco>'


def urdf_file(arm: ArmSpec, file: str | None = None) -> Path:
    path = robot_data_dir() / arm.urdf
    if not path.is_file():
        raise SystemFileError(f"arm {arm.name}: no URDF {arm.urdf} in example-robot-data "
                              f"({robot_data_dir()})", file=file, key="urdf")
    return path


@cache
def _urdf_text(path: Path, robots: Path) -> str:
    text = path.read_text(encoding="utf-8").replace(PACKAGE_PREFIX, f"{robots}/")
    return _ROBOT_TAG.sub(lambda m: m.group(1) + MUJOCO_COMPILER, text, count=1)


def pinocchio_arm(arm: ArmSpec, file: str | None = None) -> Any:
    """The arm's Pinocchio model: locked joints fixed at 0, every joint and frame name prefixed
    with `<arm>_`, the base where the URDF puts it (the system places it)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(urdf_file(arm, file)))
    missing = [j for j in arm.locked_joints if not full.existJointName(j)]
    if missing:
        raise SystemFileError(f"arm {arm.name}: {arm.urdf} has no joint {missing[0]!r} to lock",
                              file=file, key="locked_joints")
    if not full.existFrame(arm.hand_frame):
        raise SystemFileError(f"arm {arm.name}: {arm.urdf} has no frame {arm.hand_frame!r}",
                              file=file, key="hand_frame")
    ids = [full.getJointId(j) for j in arm.locked_joints]
    model = pin.buildReducedModel(full, ids, pin.neutral(full)) if ids else full
    if model.nq != model.nv:
        raise SystemFileError(f"arm {arm.name}: only revolute and prismatic joints are supported "
                              f"(nq {model.nq} != nv {model.nv})", file=file, key="urdf")
    if arm.joint_acceleration is not None and len(arm.joint_acceleration) != model.nv:
        raise SystemFileError(f"arm {arm.name}: {len(arm.joint_acceleration)} acceleration limits "
                              f"for {model.nv} joints", file=file, key="joint_acceleration_rad_s2")
    for i in range(1, model.njoints):
        model.names[i] = f"{arm.name}_{model.names[i]}"
    for i in range(model.nframes):
        frame = model.frames[i]
        frame.name = f"{arm.name}_{frame.name}"
        model.frames[i] = frame
    return model


def mujoco_arm(arm: ArmSpec, file: str | None = None) -> Any:
    """The arm as a MuJoCo spec (unprefixed; the system attaches it with prefix `<arm>_`)."""
    import mujoco

    path = urdf_file(arm, file)
    spec = mujoco.MjSpec.from_string(_urdf_text(path, robot_data_dir()))
    for eq in list(spec.equalities):  # URDF mimic joints; a locked finger has none left
        spec.delete(eq)
    for name in arm.locked_joints:
        spec.delete(spec.joint(name))
    return spec


def pose_matrix(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """4 x 4 homogeneous transform of a position [m] and a rotation vector [rad]."""
    import pinocchio as pin

    T = np.eye(4)
    T[:3, :3] = pin.exp3(np.asarray(rotation, dtype=float))
    T[:3, 3] = position
    return T

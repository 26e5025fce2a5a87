"""System files (robots/systems/*.toml): robots made of URDF arms holding one box.

Each `[[arms]]` table names its URDF (relative to example-robot-data's `robots/` folder), the
joints to lock, its base pose in the world, the hand frame and the grasp (the object frame in
the hand frame), and the joint acceleration limits a URDF cannot hold; `[object]` is the box
(edge lengths, default mass). Poses are a position [m] and a rotation vector [rad]. The first
arm holds the object in the dynamics' tree; every further arm closes a loop on it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torus_bench.errors import LimitError, SystemFileError, UnknownChoiceError
from torus_bench.model.limits import check_rate_range
from torus_bench.resources import systems_dir
from torus_bench.tomlfile import Table, read_table

ARM_KEYS = ("name", "urdf", "locked_joints", "base_position", "base_rotation", "hand_frame",
            "grasp_position", "grasp_rotation", "joint_acceleration_rad_s2")
OBJECT_KEYS = ("size", "mass")
_ARM_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")


@dataclass(frozen=True)
class ArmSpec:
    """One arm of a system file."""

    name: str
    urdf: str  # relative to example-robot-data's robots/ folder
    locked_joints: tuple[str, ...]
    base_position: np.ndarray  # (3,) [m]
    base_rotation: np.ndarray  # (3,) rotation vector [rad]
    hand_frame: str
    grasp_position: np.ndarray  # (3,) object frame origin in the hand frame [m]
    grasp_rotation: np.ndarray  # (3,) [rad]
    joint_acceleration: tuple[float, ...] | None  # [rad/s^2] per unlocked joint, or None


@dataclass(frozen=True)
class ObjectSpec:
    """The held box: edges (a, b, c) along the object frame's x, y, z [m], default mass [kg]."""

    size: np.ndarray
    mass: float

    def inertia_diag(self, mass: float) -> np.ndarray:
        """Principal inertia of a uniform box of `mass` [kg m^2] about its centre."""
        a, b, c = self.size
        return mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class SystemFile:
    name: str
    description: str
    arms: tuple[ArmSpec, ...]
    object: ObjectSpec
    file: str


def system_file_names() -> tuple[str, ...]:
    """Names of the system files in robots/systems (file stem with '_' read as '-')."""
    folder = systems_dir()
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.stem.replace("_", "-") for p in folder.glob("*.toml")))


def system_file_path(name_or_file: str | os.PathLike[str]) -> Path:
    """`panda-pair` -> robots/systems/panda_pair.toml; a path to a .toml file as it is."""
    text = os.fspath(name_or_file)
    if text.endswith(".toml"):
        return Path(text)
    path = systems_dir() / f"{text.replace('-', '_')}.toml"
    if not path.is_file():
        raise UnknownChoiceError("system", text, system_file_names())
    return path


def system_beside(name: str, folder: str | os.PathLike[str]) -> str:
    """A `system` written in a data file (a path file, a suite, a sweep spec): a system file's
    relative path is relative to the folder of the file that names it (made absolute, so the
    current folder does not matter); a name such as `panda-pair` as it is."""
    if not name.endswith(".toml") or os.path.isabs(name):
        return name
    return os.path.abspath(os.path.join(folder, name))


def load_system_file(name_or_file: str | os.PathLike[str]) -> SystemFile:
    """Read and check a system file. Raises SystemFileError (file:line [key]) or
    UnknownChoiceError for a name that is no file."""
    path = system_file_path(name_or_file)
    top = read_table(path, SystemFileError)
    top.only(("name", "description", "arms", "object"))
    name = top.string("name", nonempty=True)
    arms = tuple(_arm(t) for t in top.tables("arms", minimum=1))
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise top.fail(f"two arms share a name: {names}", "arms")
    obj = top.table("object", OBJECT_KEYS, required=True)
    size = _vector(obj, "size", positive=True)
    return SystemFile(name=name, description=top.string("description", ""), arms=arms,
                      object=ObjectSpec(size, obj.number("mass", 0.0, minimum=0.0)), file=str(path))


def _arm(t: Table) -> ArmSpec:
    t.only(ARM_KEYS)
    name = t.string("name", nonempty=True)
    if not _ARM_NAME.match(name):
        raise t.fail(f"arm name {name!r} must be letters and digits, starting with a letter", "name")
    locked = t.get("locked_joints", [])
    if not isinstance(locked, list) or not all(isinstance(j, str) for j in locked):
        raise t.fail(f"locked_joints must be a list of joint names, got {locked!r}", "locked_joints")
    acc = t.get("joint_acceleration_rad_s2")
    if acc is not None:
        values = _vector(t, "joint_acceleration_rad_s2", size=None, positive=True)
        try:  # the range the planners resolve, as for --joint-acceleration-limit
            check_rate_range("joint acceleration limit", values)
        except LimitError as exc:
            raise t.fail(str(exc), "joint_acceleration_rad_s2") from None
        acc = tuple(values.tolist())
    return ArmSpec(
        name=name, urdf=t.string("urdf", nonempty=True), locked_joints=tuple(locked),
        base_position=_vector(t, "base_position", default=[0.0, 0.0, 0.0]),
        base_rotation=_vector(t, "base_rotation", default=[0.0, 0.0, 0.0]),
        hand_frame=t.string("hand_frame", nonempty=True),
        grasp_position=_vector(t, "grasp_position", default=[0.0, 0.0, 0.0]),
        grasp_rotation=_vector(t, "grasp_rotation", default=[0.0, 0.0, 0.0]),
        joint_acceleration=acc,
    )


def _vector(t: Table, key: str, *, size: int | None = 3, default: list[float] | None = None,
            positive: bool = False) -> np.ndarray:
    value = t.get(key, default)
    if value is None:
        raise t.missing(key)
    ok = isinstance(value, list) and all(isinstance(v, int | float) and not isinstance(v, bool)
                                         for v in value)
    arr = np.asarray(value, dtype=float) if ok else np.zeros(0)
    if not ok or (size is not None and arr.shape != (size,)) or arr.size == 0 \
            or not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        what = f"{size} " if size is not None else ""
        sign = " > 0" if positive else ""
        raise t.fail(f"{key} must be a list of {what}finite numbers{sign}, got {value!r}", key)
    arr.setflags(write=False)
    return arr

"""Spatial systems from system files: URDF arms (e.g. two 7-joint Pandas) holding one box.

Like the planar `System`, a `SpatialSystem` is a value: the payload (the box's mass) and gravity
are fixed when it is made (`with_payload` makes another); the system file and URDFs are read
once per process into a read-only template. Pinocchio holds the tree: every arm at its base
pose, the box rigidly in the first arm's hand at its grasp; frame `object` is the box frame
held by the first arm and `object@<arm>` where each further arm's grasp puts it (the loop
closes where the two coincide). MuJoCo's model is built from the same URDFs with MjSpec (made
on first use): the arms attached at their bases, the box a body in the first hand, a weld
between `object` and `object@<arm>` for every further arm, one motor per joint with the
URDF's effort limit as its ctrlrange, no contacts (the arms' self-collision is not modelled).
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from torus_bench.errors import ModelError, UnknownChoiceError
from torus_bench.model.system import DEFAULT_GRAVITY, ModelValue, check_gravity, check_payload
from torus_bench.model.system_file import SystemFile, load_system_file, system_file_path
from torus_bench.model.urdf import mujoco_arm, pinocchio_arm, pose_matrix

OBJECT_FRAME = "object"
# MuJoCo's weld closing the loop: a time constant >= 2 timesteps and solimp at its cap kept
# the planar pair's loop closed to ~1e-6 m (STACK_NOTES, MuJoCo); the same numbers here.
WELD_SOLREF = (0.002, 1.0)
WELD_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
TIMESTEP = 0.001  # [s]


def grasp_frame(arm: str) -> str:
    """Name of the frame where `arm`'s grasp puts the object."""
    return f"{OBJECT_FRAME}@{arm}"


def _quat_wxyz(rotation: np.ndarray) -> list[float]:
    import pinocchio as pin

    q = pin.Quaternion(pin.exp3(np.asarray(rotation, dtype=float)))
    return [q.w, q.x, q.y, q.z]


def _read_only(a: npt.ArrayLike) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class _SpatialTemplate:
    """What a system file and its URDFs give, read once per process and never written to."""

    spec: SystemFile
    pin_model: Any  # the arms at their bases, frames `object` and `object@<arm>`, no payload
    joint_names: tuple[str, ...]
    arm_joints: dict[str, tuple[int, ...]]  # indices into q of each arm's joints
    effort: np.ndarray  # [N m] per joint (the URDF's)
    velocity: np.ndarray  # [rad/s]
    acceleration: np.ndarray  # [rad/s^2] (inf where the system file gives none)
    lower: np.ndarray  # joint range [rad]
    upper: np.ndarray
    object_joint: int  # the Pinocchio joint the box is fixed to
    object_placement: Any  # SE3 of the box frame in that joint's frame


_LOCK = threading.Lock()


def _template(name_or_file: str | os.PathLike[str]) -> _SpatialTemplate:
    path = system_file_path(name_or_file).resolve()
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:  # no such file, unreadable: the reader's one line (SystemFileError)
        load_system_file(path)
        raise
    with _LOCK:
        return _template_at(path, stamp)


@cache
def _template_at(path: Path, mtime_ns: int) -> _SpatialTemplate:
    import pinocchio as pin

    spec = load_system_file(path)
    model = pin.Model()
    arm_joints: dict[str, tuple[int, ...]] = {}
    acc: list[float] = []
    for arm in spec.arms:
        arm_model = pinocchio_arm(arm, spec.file)
        base = pin.SE3(pose_matrix(arm.base_position, arm.base_rotation))
        start = model.nv
        model = pin.appendModel(model, arm_model, 0, base)
        arm_joints[arm.name] = tuple(range(start, model.nv))
        acc.extend(arm.joint_acceleration or [math.inf] * arm_model.nv)
    placements = {}
    for arm in spec.arms:
        hand = model.frames[model.getFrameId(f"{arm.name}_{arm.hand_frame}")]
        grasp = pin.SE3(pose_matrix(arm.grasp_position, arm.grasp_rotation))
        name = OBJECT_FRAME if arm is spec.arms[0] else grasp_frame(arm.name)
        placement = hand.placement * grasp
        model.addFrame(pin.Frame(name, hand.parentJoint, placement, pin.FrameType.OP_FRAME))
        placements[arm.name] = (hand.parentJoint, placement)
    joint, placement = placements[spec.arms[0].name]
    return _SpatialTemplate(
        spec=spec, pin_model=model, joint_names=tuple(model.names[1:]), arm_joints=arm_joints,
        effort=_read_only(model.effortLimit), velocity=_read_only(model.velocityLimit),
        acceleration=_read_only(acc), lower=_read_only(model.lowerPositionLimit),
        upper=_read_only(model.upperPositionLimit), object_joint=int(joint),
        object_placement=placement,
    )


class SpatialSystem(ModelValue):
    """URDF arms holding one box, at a payload: Pinocchio (`pin_model`, per-thread `pin_data`)
    and MuJoCo (`mj_model`, made on first use); joint limits from the URDFs and the file.

    Generalised coordinates are every arm's joints in the file's order (7 per Panda); every
    joint has its own motor (B = I). A value: nothing here changes after it is made.
    """

    def __init__(self, name_or_file: str | os.PathLike[str], payload: float | None = None, *,
                 gravity: float = DEFAULT_GRAVITY) -> None:
        import pinocchio as pin

        t = _template(name_or_file)
        self._t = t
        self._source = os.fspath(name_or_file)
        self._payload = check_payload(t.spec.object.mass if payload is None else payload)
        self._gravity = check_gravity(gravity)
        model = t.pin_model.copy()
        box = pin.Inertia(self._payload, np.zeros(3), np.diag(t.spec.object.inertia_diag(self._payload)))
        model.appendBodyToJoint(t.object_joint, box, t.object_placement)
        model.gravity.linear = np.array([0.0, 0.0, -self._gravity])
        self._pin_model = model
        self._init_scratch()

    @property
    def name(self) -> str:
        return self._t.spec.name

    @property
    def arms(self) -> tuple[str, ...]:
        """The arms, the first one holding the box in the tree."""
        return tuple(a.name for a in self._t.spec.arms)

    @property
    def arm_joints(self) -> dict[str, tuple[int, ...]]:
        """Indices into q of each arm's joints."""
        return dict(self._t.arm_joints)

    def hand_frame(self, arm: str) -> str:
        """Pinocchio frame of `arm`'s hand (the system file's hand_frame, prefixed)."""
        return f"{arm}_{self._arm_spec(arm).hand_frame}"

    def object_frame(self, arm: str) -> str:
        """Pinocchio frame where `arm`'s grasp puts the object: `object` for the first arm,
        `object@<arm>` for the others."""
        return OBJECT_FRAME if self._arm_spec(arm) is self._t.spec.arms[0] else grasp_frame(arm)

    def _arm_spec(self, arm: str) -> Any:
        for spec in self._t.spec.arms:
            if spec.name == arm:
                return spec
        raise UnknownChoiceError("arm", arm, self.arms)

    @property
    def nv(self) -> int:
        return int(self._pin_model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._t.joint_names

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return self._t.joint_names  # one motor per joint, named after it

    @property
    def n_actuators(self) -> int:
        return self.nv

    @property
    def B(self) -> np.ndarray:
        out = np.eye(self.nv)
        out.setflags(write=False)
        return out

    @property
    def torque_limits(self) -> np.ndarray:
        """The URDF's effort limits [N m] (a copy)."""
        return self._t.effort.copy()

    @property
    def velocity_limits(self) -> np.ndarray:
        """The URDF's joint velocity limits [rad/s] (a copy)."""
        return self._t.velocity.copy()

    @property
    def acceleration_limits(self) -> np.ndarray:
        """The system file's joint acceleration limits [rad/s^2] (inf: none; a copy)."""
        return self._t.acceleration.copy()

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The URDF's joint ranges (lower, upper) [rad] (copies)."""
        return self._t.lower.copy(), self._t.upper.copy()

    @property
    def payload(self) -> float:
        """Mass of the held box [kg]."""
        return self._payload

    @property
    def gravity(self) -> float:
        return self._gravity

    @property
    def file(self) -> str:
        return self._t.spec.file

    @property
    def object_size(self) -> np.ndarray:
        """Edges of the box [m]."""
        return self._t.spec.object.size.copy()

    def with_payload(self, payload: float) -> SpatialSystem:
        """This system holding a box of `payload` [kg] (self when it already does)."""
        mass = check_payload(payload)
        if mass == self._payload:
            return self
        return SpatialSystem(self._source, mass, gravity=self._gravity)

    def with_gravity(self, gravity: float) -> SpatialSystem:
        return SpatialSystem(self._source, self._payload, gravity=gravity)

    def _make_mj_model(self) -> Any:
        import mujoco

        spec = self._t.spec
        world = mujoco.MjSpec()
        world.modelname = spec.name.replace("-", "_")
        world.option.timestep = TIMESTEP
        world.option.gravity = [0.0, 0.0, -self._gravity]
        world.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        for arm in spec.arms:
            frame = world.worldbody.add_frame(pos=arm.base_position.tolist(),
                                              quat=_quat_wxyz(arm.base_rotation))
            world.attach(mujoco_arm(arm, spec.file), prefix=f"{arm.name}_", frame=frame)
        first = spec.arms[0]
        hand = world.body(f"{first.name}_{first.hand_frame}")
        size = spec.object.size
        box = hand.add_body(name=OBJECT_FRAME, pos=first.grasp_position.tolist(),
                            quat=_quat_wxyz(first.grasp_rotation))
        box.explicitinertial = True
        box.ipos = [0.0, 0.0, 0.0]  # explicit: left unset, MuJoCo put the inertia at `pos` again
        box.iquat = [1.0, 0.0, 0.0, 0.0]
        box.mass = self._payload
        box.inertia = spec.object.inertia_diag(self._payload).tolist()
        box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=(0.5 * size).tolist(), density=0.0,
                     contype=0, conaffinity=0, rgba=[0.9, 0.6, 0.2, 1.0])
        box.add_site(name=OBJECT_FRAME)
        for arm in spec.arms[1:]:
            other = world.body(f"{arm.name}_{arm.hand_frame}")
            other.add_site(name=grasp_frame(arm.name), pos=arm.grasp_position.tolist(),
                           quat=_quat_wxyz(arm.grasp_rotation))
            world.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_SITE,
                               name1=OBJECT_FRAME, name2=grasp_frame(arm.name),
                               solref=list(WELD_SOLREF), solimp=list(WELD_SOLIMP),
                               name=f"grip_{arm.name}")
        for joint in world.joints:
            joint.damping = [0.0, 0.0, 0.0]  # Pinocchio's dynamics have none: both engines, one model
            joint.armature = 0.0
            joint.frictionloss = 0.0  # nor dry friction (a URDF <dynamics friction>)
        for name, effort in zip(self.joint_names, self._t.effort, strict=True):
            act = world.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-float(effort), float(effort)]
        try:
            m = world.compile()
        except ValueError as exc:
            raise ModelError(f"{spec.file}: MuJoCo cannot compile the system: {exc}") from exc
        mj_joints = tuple(m.joint(i).name for i in range(m.njnt))
        if mj_joints != self.joint_names or m.nv != self.nv:
            raise ModelError(f"{spec.file}: joint order differs: MuJoCo {mj_joints}, Pinocchio "
                             f"{self.joint_names}")
        return m

    def __reduce__(self) -> tuple[Any, ...]:
        return (SpatialSystem, (self._source, self._payload), {"_gravity_arg": self._gravity})

    def __setstate__(self, state: dict[str, Any]) -> None:
        if state.get("_gravity_arg", DEFAULT_GRAVITY) != self._gravity:
            # rebuilt in place at the pickled gravity (mypy: __init__ on an instance is unsound)
            self.__init__(self._source, self._payload, gravity=state["_gravity_arg"])  # type: ignore[misc]

    def __repr__(self) -> str:
        return (f"SpatialSystem({self.name!r}, payload={self._payload:g} kg, nv={self.nv}, "
                f"arms={', '.join(self.arms)})")


def build_spatial_system(name_or_file: str | os.PathLike[str], payload: float | None = None, *,
                         gravity: float = DEFAULT_GRAVITY) -> SpatialSystem:
    """A system of URDF arms from its system file.

    Args:
        name_or_file: a name in robots/systems (`panda`, `panda-pair`) or a .toml path.
        payload: the box's mass [kg] (default: the file's).
        gravity: [m/s^2] along -z.

    Returns:
        The SpatialSystem (a value).

    Raises:
        UnknownChoiceError, SystemFileError, MissingPackageError (no example-robot-data),
        PayloadError, LimitError, ModelError.
    """
    return SpatialSystem(name_or_file, payload, gravity=gravity)

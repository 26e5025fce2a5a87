"""Systems `left`, `right` and `pair`: one MJCF gives both the MuJoCo and the Pinocchio model.

The workpiece (the paper's link H) is the bar body; its mass is the payload and is changed in
place in both engines (no re-parse), because the payload search changes it hundreds of times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torus_bench.errors import LimitError, ModelError, PayloadError, UnknownChoiceError
from torus_bench.resources import mjcf_dir

SYSTEMS: tuple[str, ...] = ("left", "right", "pair")
MODEL_FOLDERS: dict[str, str] = {"left": "left_arm", "right": "right_arm", "pair": "pair"}
SYSTEM_ARMS: dict[str, tuple[str, ...]] = {"left": ("left",), "right": ("right",), "pair": ("left", "right")}
JOINTS_PER_ARM: tuple[str, ...] = ("theta", "phi", "psi")
DEFAULT_GRAVITY = 9.81  # [m/s^2]
BAR_BODY = "bar"
# Transverse inertia of the bar per kg, about its own axis: irrelevant to planar motion, kept
# small and positive so that MuJoCo accepts the body (a rod of radius ~1.4 cm).
BAR_AXIAL_INERTIA_PER_KG = 1e-4  # [m^2]
# The loop of the pair closes here: bar end (site1) meets the right wrist point (site2).
LOOP_SITES: tuple[str, str] = ("bar_right_end", "right_wrist")


def check_system_name(name: str) -> str:
    if name not in SYSTEMS:
        raise UnknownChoiceError("system", name, SYSTEMS)
    return name


def check_payload(payload: float) -> float:
    try:
        value = float(payload)
    except (TypeError, ValueError):
        raise PayloadError(payload) from None  # type: ignore[arg-type]
    if not math.isfinite(value) or value < 0.0:
        raise PayloadError(payload)
    return value


def model_file(name: str, scene: bool = False) -> Path:
    """The MJCF of a system: `<folder>/<folder>.xml`, or its `scene.xml` (adds only the world)."""
    folder = mjcf_dir() / MODEL_FOLDERS[check_system_name(name)]
    path = folder / ("scene.xml" if scene else f"{folder.name}.xml")
    if not path.is_file():
        raise ModelError(f"model file missing: {path}")
    return path


@dataclass(frozen=True)
class BarGeometry:
    """The workpiece as read from the model: a uniform bar held at its end by the bar joint."""

    length: float  # [m]
    com_local: np.ndarray  # (3,) centre of mass in the bar body frame [m]


class System:
    """A robot system at a payload: MuJoCo (`mj_model`, `mj_data`) and Pinocchio (`pin_model`,
    `pin_data`) built from one MJCF; joints, actuators, limits and the actuation matrix B.

    Generalised coordinates are the tree joints (3 for an arm, 5 for the pair:
    left theta, phi, psi, right theta, phi); actuators are the 3 or 6 motors. B (nv x p) maps
    motor torques to generalised forces; for the pair the right wrist motor acts through a
    fixed tendon (see robots/mjcf/pair/pair.xml).
    """

    def __init__(
        self, name: str, payload: float = 0.0, *, gravity: float = DEFAULT_GRAVITY,
        torque_limits: np.ndarray | list[float] | None = None,
    ) -> None:
        import mujoco
        import pinocchio as pin

        self.name = check_system_name(name)
        self.arms = SYSTEM_ARMS[name]
        self.model_path = model_file(name)
        try:
            self.mj_model = mujoco.MjModel.from_xml_path(str(model_file(name, scene=True)))
            self.pin_model = pin.buildModelFromMJCF(str(self.model_path))
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"cannot load {self.model_path}: {exc}") from exc
        self.mj_data = mujoco.MjData(self.mj_model)
        self.pin_data = self.pin_model.createData()
        self.nv = int(self.pin_model.nv)
        if self.mj_model.nv != self.nv:
            raise ModelError(
                f"{name}: MuJoCo has {self.mj_model.nv} dofs, Pinocchio {self.nv} "
                "(does the MJCF keep every body under one root?)"
            )
        self.joint_names = tuple(self.pin_model.names[1:])
        mj_joints = tuple(self.mj_model.joint(i).name for i in range(self.mj_model.njnt))
        if mj_joints != self.joint_names:
            raise ModelError(f"{name}: joint order differs: MuJoCo {mj_joints}, Pinocchio "
                             f"{self.joint_names}")
        self.actuator_names = tuple(self.mj_model.actuator(i).name for i in range(self.mj_model.nu))
        self.n_actuators = len(self.actuator_names)
        self.model_torque_limits = np.array(
            [self.mj_model.actuator_ctrlrange[i, 1] for i in range(self.n_actuators)]
        )
        self._check_limits_agree()
        self.B = self._actuation_matrix()
        self._bar_mj = self.mj_model.body(BAR_BODY).id
        self._bar_joint = int(self.pin_model.frames[self.pin_model.getFrameId(BAR_BODY)].parentJoint)
        self.bar = BarGeometry(
            length=2.0 * float(self.mj_model.body_ipos[self._bar_mj][0]),
            com_local=self.mj_model.body_ipos[self._bar_mj].copy(),
        )
        self._torque_limits = self.model_torque_limits.copy()
        if torque_limits is not None:
            self.set_torque_limits(torque_limits)
        self._gravity = DEFAULT_GRAVITY
        self.set_gravity(gravity)
        self._payload = -1.0
        self.set_payload(payload)

    # --- limits -------------------------------------------------------------------------
    def _check_limits_agree(self) -> None:
        """Where a joint has an actuatorfrcrange (what Pinocchio reads as effortLimit), it must
        match its motor's ctrlrange. The pair's joints have none: several motors act on each."""
        for j, joint in enumerate(self.joint_names):
            if joint in self.actuator_names and self.mj_model.jnt_actfrclimited[j]:
                k = self.actuator_names.index(joint)
                pin_limit = float(self.pin_model.effortLimit[j])
                if not math.isclose(pin_limit, self.model_torque_limits[k], rel_tol=1e-12):
                    raise ModelError(f"{self.name}: {joint} limit {pin_limit} N m in "
                                     f"actuatorfrcrange, {self.model_torque_limits[k]} in ctrlrange")

    def _actuation_matrix(self) -> np.ndarray:
        import mujoco

        m, d = self.mj_model, self.mj_data
        mujoco.mj_forward(m, d)
        B = np.zeros((self.nv, self.n_actuators))
        moment = d.actuator_moment  # sparse rows in MuJoCo >= 3.1
        if moment.ndim == 2:
            B[:] = moment.T
        else:
            for k in range(self.n_actuators):
                adr, n = d.moment_rowadr[k], d.moment_rownnz[k]
                B[d.moment_colind[adr:adr + n], k] = moment[adr:adr + n]
        return B

    @property
    def torque_limits(self) -> np.ndarray:
        """Symmetric motor limits [N m], one per actuator (a copy)."""
        return self._torque_limits.copy()

    def set_torque_limits(self, limits: np.ndarray | list[float]) -> None:
        arr = np.asarray(limits, dtype=float).reshape(-1)
        if arr.shape != (self.n_actuators,):
            raise LimitError(f"{self.name} has {self.n_actuators} motors "
                             f"({', '.join(self.actuator_names)}); got {arr.size} torque limits")
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise LimitError(f"torque limits must be finite and > 0 N m, got {arr.tolist()}")
        self._torque_limits = arr

    @property
    def gravity(self) -> float:
        return self._gravity

    def set_gravity(self, g: float) -> None:
        g = float(g)
        if not math.isfinite(g):
            raise LimitError(f"gravity must be finite, got {g}")
        self._gravity = g
        self.pin_model.gravity.linear = np.array([0.0, 0.0, -g])
        self.mj_model.opt.gravity[:] = (0.0, 0.0, -g)

    # --- payload ------------------------------------------------------------------------
    @property
    def payload(self) -> float:
        """Mass of the workpiece bar [kg]."""
        return self._payload

    def bar_inertia_diag(self, mass: float) -> np.ndarray:
        transverse = mass * self.bar.length**2 / 12.0  # uniform slender rod
        return np.array([BAR_AXIAL_INERTIA_PER_KG * mass, transverse, transverse])

    def set_payload(self, payload: float) -> None:
        """Change the bar mass in both engines, in place (about 10 us)."""
        import pinocchio as pin

        mass = check_payload(payload)
        if mass == self._payload:
            return
        diag = self.bar_inertia_diag(mass)
        self.pin_model.inertias[self._bar_joint] = pin.Inertia(mass, self.bar.com_local, np.diag(diag))
        self.mj_model.body_mass[self._bar_mj] = mass
        self.mj_model.body_inertia[self._bar_mj] = diag
        self._payload = mass

    # --- helpers ------------------------------------------------------------------------
    def actuator_index(self, name: str) -> int:
        if name not in self.actuator_names:
            raise UnknownChoiceError("actuator", name, self.actuator_names)
        return self.actuator_names.index(name)

    def __repr__(self) -> str:
        return (f"System({self.name!r}, payload={self._payload:g} kg, nv={self.nv}, "
                f"actuators={self.n_actuators})")


def build_system(
    name: str, payload: float = 0.0, *, gravity: float = DEFAULT_GRAVITY,
    torque_limits: np.ndarray | list[float] | None = None,
) -> System:
    """Build `left`, `right` or `pair` at a payload [kg] from its MJCF.

    Args: name of the system; payload, the bar's mass [kg] (changed in place later with
    `set_payload`); gravity [m/s^2]; torque_limits, one per motor [N m] (default: the MJCF's).
    Returns the System (MuJoCo and Pinocchio models). Raises UnknownChoiceError, PayloadError,
    LimitError, ModelError.
    """
    return System(name, payload, gravity=gravity, torque_limits=torque_limits)

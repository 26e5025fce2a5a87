"""Systems `left`, `right` and `pair`: one MJCF gives both the MuJoCo and the Pinocchio model.

A `System` is a value: its payload (the bar's mass, the paper's link H), gravity and motor
limits are fixed when it is made; `with_payload`, `with_torque_limits` and `with_gravity`
return new systems. The MJCF is parsed once per process into a read-only template; each
system holds its own copy of the Pinocchio model (13 us) and, made on first use, of the MuJoCo
model (1.3 ms: planning never needs it). Scratch space (`pin_data`, `mj_data`, the rnea pool)
is per thread, so any number of threads can plan on one system at once.
"""

from __future__ import annotations

import copy
import math
import threading
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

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
    """`name` if it is a known system; UnknownChoiceError naming the choices otherwise."""
    if name not in SYSTEMS:
        raise UnknownChoiceError("system", name, SYSTEMS)
    return name


def check_payload(payload: float) -> float:
    """The payload as a float [kg]; PayloadError unless finite and >= 0."""
    try:
        value = float(payload)
    except (TypeError, ValueError):
        raise PayloadError(payload) from None
    if not math.isfinite(value) or value < 0.0:
        raise PayloadError(payload)
    return value


def check_gravity(gravity: float) -> float:
    """Gravity [m/s^2] as a float; LimitError unless finite."""
    try:
        g = float(gravity)
    except (TypeError, ValueError):
        raise LimitError(f"gravity must be a number, got {gravity!r}") from None
    if not math.isfinite(g):
        raise LimitError(f"gravity must be finite, got {g}")
    return g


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


def bar_inertia_diag(length: float, mass: float) -> np.ndarray:
    """Principal inertia (axial, transverse, transverse) of the bar [kg m^2]."""
    transverse = mass * length**2 / 12.0  # uniform slender rod
    return np.array([BAR_AXIAL_INERTIA_PER_KG * mass, transverse, transverse])


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class _Template:
    """What one MJCF gives, parsed once per process and never written to: systems copy the
    models before they set their payload and gravity."""

    name: str
    model_path: Path
    mj_model: Any
    pin_model: Any
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    model_torque_limits: np.ndarray
    B: np.ndarray
    bar_mj: int
    bar_joint: int
    bar: BarGeometry


_TEMPLATE_LOCK = threading.Lock()


@cache
def _template_at(name: str, model_path: Path, scene_path: Path) -> _Template:
    import mujoco
    import pinocchio as pin

    try:
        mj_model = mujoco.MjModel.from_xml_path(str(scene_path))
        pin_model = pin.buildModelFromMJCF(str(model_path))
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"cannot load {model_path}: {exc}") from exc
    nv = int(pin_model.nv)
    if mj_model.nv != nv:
        raise ModelError(f"{name}: MuJoCo has {mj_model.nv} dofs, Pinocchio {nv} "
                         "(does the MJCF keep every body under one root?)")
    joint_names = tuple(pin_model.names[1:])
    mj_joints = tuple(mj_model.joint(i).name for i in range(mj_model.njnt))
    if mj_joints != joint_names:
        raise ModelError(f"{name}: joint order differs: MuJoCo {mj_joints}, Pinocchio {joint_names}")
    actuator_names = tuple(mj_model.actuator(i).name for i in range(mj_model.nu))
    limits = np.array([mj_model.actuator_ctrlrange[i, 1] for i in range(mj_model.nu)])
    _check_limits_agree(name, mj_model, pin_model, joint_names, actuator_names, limits)
    bar_mj = mj_model.body(BAR_BODY).id
    bar = BarGeometry(length=2.0 * float(mj_model.body_ipos[bar_mj][0]),
                      com_local=_read_only(mj_model.body_ipos[bar_mj]))
    return _Template(
        name=name, model_path=model_path, mj_model=mj_model, pin_model=pin_model,
        joint_names=joint_names, actuator_names=actuator_names,
        model_torque_limits=_read_only(limits), B=_read_only(_actuation_matrix(mj_model, nv)),
        bar_mj=bar_mj, bar_joint=int(pin_model.frames[pin_model.getFrameId(BAR_BODY)].parentJoint),
        bar=bar,
    )


def _template(name: str) -> _Template:
    with _TEMPLATE_LOCK:  # two threads building the first system parse the MJCF once
        return _template_at(check_system_name(name), model_file(name), model_file(name, scene=True))


def _check_limits_agree(name: str, mj_model: Any, pin_model: Any, joints: tuple[str, ...],
                        actuators: tuple[str, ...], limits: np.ndarray) -> None:
    """Where a joint has an actuatorfrcrange (what Pinocchio reads as effortLimit), it must
    match its motor's ctrlrange. The pair's joints have none: several motors act on each."""
    for j, joint in enumerate(joints):
        if joint in actuators and mj_model.jnt_actfrclimited[j]:
            k = actuators.index(joint)
            pin_limit = float(pin_model.effortLimit[j])
            if not math.isclose(pin_limit, limits[k], rel_tol=1e-12):
                raise ModelError(f"{name}: {joint} limit {pin_limit} N m in actuatorfrcrange, "
                                 f"{limits[k]} in ctrlrange")


def _actuation_matrix(mj_model: Any, nv: int) -> np.ndarray:
    import mujoco

    d = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, d)
    B = np.zeros((nv, mj_model.nu))
    moment = d.actuator_moment  # sparse rows in MuJoCo >= 3.1
    if moment.ndim == 2:
        B[:] = moment.T
    else:
        for k in range(mj_model.nu):
            adr, n = d.moment_rowadr[k], d.moment_rownnz[k]
            B[d.moment_colind[adr:adr + n], k] = moment[adr:adr + n]
    return B


def check_torque_limits(name: str, limits: np.ndarray | list[float] | tuple[float, ...]) -> np.ndarray:
    """One finite limit > 0 [N m] per motor of system `name`, as a read-only array."""
    t = _template(name)
    try:
        arr = np.asarray(limits, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise LimitError(f"torque limits must be numbers, got {limits!r}") from None
    if arr.shape != (len(t.actuator_names),):
        raise LimitError(f"{name} has {len(t.actuator_names)} motors "
                         f"({', '.join(t.actuator_names)}); got {arr.size} torque limits")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise LimitError(f"torque limits must be finite and > 0 N m, got {arr.tolist()}")
    return _read_only(arr)


class ModelValue:
    """What a system value holds of the engines: its own Pinocchio model, per-thread scratch
    (`pin_data`, `scratch`), and its own MuJoCo model made on first use (`_make_mj_model`).
    Subclasses set `_pin_model` and call `_init_scratch()` in their constructor."""

    _pin_model: Any

    def _init_scratch(self) -> None:
        self._mj_model: Any = None
        self._mj_lock = threading.Lock()
        self._local = threading.local()

    def _make_mj_model(self) -> Any:
        raise NotImplementedError

    @property
    def pin_model(self) -> Any:
        """Pinocchio model at this payload and gravity (this system's own; never write to it)."""
        return self._pin_model

    @property
    def pin_data(self) -> Any:
        """Pinocchio Data of this thread."""
        data = getattr(self._local, "pin_data", None)
        if data is None:
            data = self._local.pin_data = self._pin_model.createData()
        return data

    @property
    def scratch(self) -> threading.local:
        """A namespace of this thread's own (caches of per-thread work space)."""
        return self._local

    @property
    def mj_model(self) -> Any:
        """MuJoCo model at this payload and gravity (this system's own, made on first use; never
        write to it: copy it first)."""
        if self._mj_model is None:
            with self._mj_lock:
                if self._mj_model is None:
                    self._mj_model = self._make_mj_model()
        return self._mj_model

    @property
    def mj_data(self) -> Any:
        """MuJoCo MjData of this thread, for `mj_model`."""
        import mujoco

        data = getattr(self._local, "mj_data", None)
        if data is None:
            data = self._local.mj_data = mujoco.MjData(self.mj_model)
        return data

    def mujoco_copy(self) -> tuple[Any, Any]:
        """(model, data): a copy of `mj_model` and a new MjData for it, for a run that changes
        the model's options or parameters (a replay's timestep, its motors)."""
        import mujoco

        m = copy.copy(self.mj_model)
        return m, mujoco.MjData(m)


class System(ModelValue):
    """A robot system at a payload: MuJoCo (`mj_model`, `mj_data`) and Pinocchio (`pin_model`,
    `pin_data`) built from one MJCF; joints, actuators, limits and the actuation matrix B.

    Generalised coordinates are the tree joints (3 for an arm, 5 for the pair:
    left theta, phi, psi, right theta, phi); actuators are the 3 or 6 motors. B (nv x p) maps
    motor torques to generalised forces; for the pair the right wrist motor acts through a
    fixed tendon (see robots/mjcf/pair/pair.xml).

    A value: payload, gravity and torque limits never change (`with_payload` and its siblings
    make new systems); its models are its own and must not be written to (a replay that changes
    the MuJoCo options works on `copy.copy(system.mj_model)`); `pin_data`, `mj_data` and
    `scratch` are per thread.

    Args:
        name: 'left', 'right' or 'pair'.
        payload: the bar's mass [kg].
        gravity: [m/s^2] along -z.
        torque_limits: one per motor [N m] (None: the MJCF's ctrlrange).

    Raises:
        UnknownChoiceError, PayloadError, LimitError, ModelError.
    """

    def __init__(
        self, name: str, payload: float = 0.0, *, gravity: float = DEFAULT_GRAVITY,
        torque_limits: np.ndarray | list[float] | None = None,
    ) -> None:
        import pinocchio as pin

        t = _template(name)
        self._t = t
        self._payload = check_payload(payload)
        self._gravity = check_gravity(gravity)
        self._torque_limits = (t.model_torque_limits if torque_limits is None
                               else check_torque_limits(name, torque_limits))
        pm = t.pin_model.copy()
        pm.inertias[t.bar_joint] = pin.Inertia(self._payload, t.bar.com_local.copy(),
                                               np.diag(self.bar_inertia_diag(self._payload)))
        pm.gravity.linear = np.array([0.0, 0.0, -self._gravity])
        self._pin_model = pm
        self._init_scratch()

    # --- what the MJCF says ---------------------------------------------------------------
    @property
    def name(self) -> str:
        """left, right or pair."""
        return self._t.name

    @property
    def arms(self) -> tuple[str, ...]:
        """The arms holding the bar."""
        return SYSTEM_ARMS[self._t.name]

    @property
    def model_path(self) -> Path:
        """The MJCF file."""
        return self._t.model_path

    @property
    def nv(self) -> int:
        """Number of generalised velocities."""
        return int(self._pin_model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._t.joint_names

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return self._t.actuator_names

    @property
    def n_actuators(self) -> int:
        return len(self._t.actuator_names)

    @property
    def B(self) -> np.ndarray:
        """Actuation matrix (nv x p), read-only."""
        return self._t.B

    @property
    def bar(self) -> BarGeometry:
        """The bar's geometry."""
        return self._t.bar

    @property
    def model_torque_limits(self) -> np.ndarray:
        """The MJCF's motor limits (ctrlrange) [N m] (a copy)."""
        return self._t.model_torque_limits.copy()

    # --- the value's settings -------------------------------------------------------------
    @property
    def payload(self) -> float:
        """Mass of the workpiece bar [kg]."""
        return self._payload

    @property
    def gravity(self) -> float:
        """Gravity [m/s^2] along -z."""
        return self._gravity

    @property
    def torque_limits(self) -> np.ndarray:
        """Symmetric motor limits [N m], one per actuator (a copy)."""
        return self._torque_limits.copy()

    def with_payload(self, payload: float) -> System:
        """This system carrying `payload` [kg] (self when it already does).

        Raises PayloadError unless payload is finite and >= 0."""
        mass = check_payload(payload)
        if mass == self._payload:
            return self
        return System(self.name, mass, gravity=self._gravity, torque_limits=self._torque_limits)

    def with_torque_limits(self, limits: np.ndarray | list[float] | None) -> System:
        """This system with motor limits `limits` [N m] (None: the MJCF's). Raises LimitError."""
        return System(self.name, self._payload, gravity=self._gravity, torque_limits=limits)

    def with_gravity(self, gravity: float) -> System:
        """This system under gravity `gravity` [m/s^2]. Raises LimitError unless finite."""
        return System(self.name, self._payload, gravity=gravity, torque_limits=self._torque_limits)

    def bar_inertia_diag(self, mass: float) -> np.ndarray:
        """Principal inertia of the bar at mass `mass` [kg m^2]."""
        return bar_inertia_diag(self.bar.length, mass)

    def _make_mj_model(self) -> Any:
        m = copy.copy(self._t.mj_model)
        bar = self._t.bar_mj
        m.body_mass[bar] = self._payload
        m.body_inertia[bar] = self.bar_inertia_diag(self._payload)
        m.opt.gravity[:] = (0.0, 0.0, -self._gravity)
        return m

    # --- helpers ------------------------------------------------------------------------
    def actuator_index(self, name: str) -> int:
        """Index of motor `name`; UnknownChoiceError naming the motors otherwise."""
        if name not in self.actuator_names:
            raise UnknownChoiceError("actuator", name, self.actuator_names)
        return self.actuator_names.index(name)

    def __reduce__(self) -> tuple[Any, ...]:
        # a value travels as its settings (Dask, multiprocessing); the models are rebuilt
        return (_rebuild, (self.name, self._payload, self._gravity, tuple(self._torque_limits)))

    def __repr__(self) -> str:
        return (f"System({self.name!r}, payload={self._payload:g} kg, nv={self.nv}, "
                f"actuators={self.n_actuators})")


def _rebuild(name: str, payload: float, gravity: float, torque_limits: tuple[float, ...]) -> System:
    return System(name, payload, gravity=gravity, torque_limits=list(torque_limits))


def build_system(
    name: str, payload: float = 0.0, *, gravity: float = DEFAULT_GRAVITY,
    torque_limits: np.ndarray | list[float] | None = None,
) -> System:
    """Build `left`, `right` or `pair` at a payload from its MJCF (parsed once per process).

    Args:
        name: the system, one of SYSTEMS.
        payload: the bar's mass [kg]; `System.with_payload` gives the system at another.
        gravity: [m/s^2] along -z.
        torque_limits: one per motor [N m] (default: the MJCF's ctrlrange).

    Returns:
        The System, a value: MuJoCo and Pinocchio models of its own.

    Raises:
        UnknownChoiceError, PayloadError, LimitError, ModelError.
    """
    return System(name, payload, gravity=gravity, torque_limits=torque_limits)


def bar_half_thickness(system: System) -> float:
    """Half the bar's thickness in the plane (its box geom's z half-size) [m]: the contact
    patch of a pad on its end face."""
    m = system.mj_model
    body = m.body(BAR_BODY).id
    sizes = [float(m.geom_size[g][2]) for g in range(m.ngeom)
             if m.geom_bodyid[g] == body and m.geom_type[g] == 6]  # mjGEOM_BOX
    if len(sizes) != 1:
        raise LimitError(f"{system.name}: expected one box geom on the bar, found {len(sizes)}")
    return sizes[0]

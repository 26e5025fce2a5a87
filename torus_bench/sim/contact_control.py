"""How the contact replay's arms track the plan: the controls behind one small protocol.

Each control turns the joint PD's torque (kp (q_ref - q) + kd (qd_ref - qd), per motor) into
the torque added to the plan's feedforward at one step, or leaves the PD to MuJoCo's actuators
(`implicit`: biasprm, integrated implicitly, the default "joint"). Kept are the ones the
measurements of docs/results.md ("Contact replay", third and fourth attempts) and the tests
use:

- "joint": MuJoCo's implicit joint PD (the default; what holds the bar with a grip reserve);
- "motion": the PD projected onto the closed chain's motion directions (the pads treated as
  welded: torques that only change internal grip forces removed, `_Model.motion_projector`);
- "grasp": "motion"'s PD in the motion directions, `stiffness` of its internal part, and a
  force loop in the internal directions on the pads' measured wrench (one step old) against the
  plan's grip wrench raised to a least squeeze.

"bar" and "bar+motion" (a PD on the free bar's pose) blew up in every run of those tables and
were removed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from torus_bench.errors import UnknownChoiceError

GRASP_GAIN = 0.1  # fraction of the internal-force error corrected per step (2: unstable)
GRASP_INTEGRAL = 20.0  # [1/s] integral gain on the internal-force error
GRASP_STIFFNESS = 0.3  # fraction of the joint PD's internal part kept (0: drifts)
SQUEEZE_FLOOR_N = 5.0  # [N] least normal force per pad in the grasp's set point


class Control(Protocol):
    """A tracking control of the contact replay."""

    name: str
    implicit: bool  # the joint PD runs in MuJoCo's actuators (no explicit torque)

    def torque(self, model: Any, k: int, tau_pd: np.ndarray) -> np.ndarray:
        """The torque (6,) added to the feedforward at step k, from the joint PD's `tau_pd`."""

    def observe(self, grip_measured: np.ndarray) -> None:
        """The pads' measured wrench after the step (6,: per hand fx, fz, m)."""


@dataclass
class JointPD:
    """MuJoCo's implicit joint PD (the default)."""

    name: str = "joint"
    implicit: bool = True

    def torque(self, model: Any, k: int, tau_pd: np.ndarray) -> np.ndarray:
        return tau_pd

    def observe(self, grip_measured: np.ndarray) -> None:
        pass


@dataclass
class MotionPD:
    """The joint PD without its internal-force part (explicit, per step)."""

    name: str = "motion"
    implicit: bool = False

    def torque(self, model: Any, k: int, tau_pd: np.ndarray) -> np.ndarray:
        _, P = model.motion_projector()
        return P @ tau_pd

    def observe(self, grip_measured: np.ndarray) -> None:
        pass


@dataclass
class GraspControl:
    """Position control in the motion directions, force control in the internal ones.

    grip_set (n_steps, 6): the plan's grip wrench per step with the least squeeze; timestep [s];
    gain (per step), integral [1/s], stiffness: see the module docstring."""

    grip_set: np.ndarray
    timestep: float
    gain: float = GRASP_GAIN
    integral: float = GRASP_INTEGRAL
    stiffness: float = GRASP_STIFFNESS
    name: str = "grasp"
    implicit: bool = False
    _measured: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    _integral: np.ndarray = field(default_factory=lambda: np.zeros(6), repr=False)

    def __post_init__(self) -> None:
        self._measured = self.grip_set[0].copy()  # none measured before t = 0

    def torque(self, model: Any, k: int, tau_pd: np.ndarray) -> np.ndarray:
        T_int, P = model.motion_projector()
        err = model.last_maps["P_int"] @ (self.grip_set[k] - self._measured)
        self._integral += err * self.timestep
        return (P @ tau_pd + self.stiffness * (tau_pd - P @ tau_pd)
                + model.internal_torque(self.gain * err + self.integral * self._integral, T_int))

    def observe(self, grip_measured: np.ndarray) -> None:
        self._measured = grip_measured


CONTROLS: tuple[str, ...] = ("joint", "motion", "grasp")


def make_control(name: str, grip_set: np.ndarray, timestep: float, *, gain: float = GRASP_GAIN,
                 integral: float = GRASP_INTEGRAL, stiffness: float = GRASP_STIFFNESS) -> Control:
    """The control `name` (one of CONTROLS) for a run of `grip_set`'s steps.

    Raises:
        UnknownChoiceError naming the controls.
    """
    if name == "joint":
        return JointPD()
    if name == "motion":
        return MotionPD()
    if name == "grasp":
        return GraspControl(grip_set, timestep, gain, integral, stiffness)
    raise UnknownChoiceError("contact control", name, CONTROLS)

"""`Bounds`: every bound a plan keeps, one value (motors, the pair's grip, joint speeds and
accelerations, boundary speeds, and any further `Bound` objects in `extra`).

Its fields are the numbers a user gives (torque limits, the grip model's numbers, the resolved
joint limits); `items(...)` are the Bound objects made of them, sorted by `Bound.order`: the
rows of a path's dynamics and the fine check's columns come from those, in that order. The one
place that turns a user's options into this value is `Bounds.for_system`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from torus_bench.errors import LimitError
from torus_bench.model.limits import LimitSpec, MotionLimits
from torus_bench.model.system import System, bar_half_thickness, build_system
from torus_bench.planning.bounds.base import Bound
from torus_bench.planning.bounds.boundary import BoundarySpeeds
from torus_bench.planning.bounds.grip import GripWrenches
from torus_bench.planning.bounds.joints import JointAccelerations, JointSpeeds
from torus_bench.planning.bounds.motors import MotorTorques
from torus_bench.planning.grip import DEFAULT_GRIP, GripModel


@dataclass(frozen=True)
class Bounds:
    """Motor limits [N m] (one per actuator); for the pair the grip model's numbers
    (planning/grip.py): `grip` model name, `force_limit` F [N], `moment_limit` M [N m],
    `friction` mu, `pad_half_height` r [m] and `grip_reserve` (cone only); joint speed and
    acceleration limits, the motor model and the boundary speeds in `limits`
    (torus_bench.planning.limits; None: none, peak motors, rest to rest); `extra`: further
    Bound objects (a new kind of bound needs nothing else).

    Args:
        The fields above; build it with `Bounds.for_system` (checked) or `Bounds.of`.

    Raises:
        Nothing itself: the builders raise LimitError and UnknownChoiceError.
    """

    torque_limits: np.ndarray
    force_limit: float | None = None
    moment_limit: float | None = None
    limits: MotionLimits | None = None
    grip: str = DEFAULT_GRIP
    friction: float | None = None
    pad_half_height: float | None = None
    grip_reserve: float = 0.0
    extra: tuple[Bound, ...] = ()

    @staticmethod
    def for_system(system: System | str, force_limit: float | None = None,
                   moment_limit: float | None = None,
                   limits: LimitSpec | MotionLimits | None = None, *, grip: str = DEFAULT_GRIP,
                   friction: float | None = None, pad_half_height: float | None = None,
                   grip_reserve: float | None = None) -> Bounds:
        """The checked bounds of `system` from a user's options.

        Args:
            system: the system the bounds are for, or its name (its motors' limits are taken).
            force_limit, moment_limit: the pair's grip bounds [N], [N m] (None: none).
            limits: joint speed/acceleration limits, motor model, boundary speeds (None: the
                system's defaults, robots/mjcf/<folder>/limits.toml).
            grip, friction, pad_half_height, grip_reserve: the grip model (planning/grip.py);
                `pad_half_height` (cone) defaults to the bar's half-thickness.

        Returns:
            The Bounds value.

        Raises:
            LimitError (a bad number, a grip bound on a single arm), UnknownChoiceError.
        """
        # here: planning.limits imports planning.bounds.base, which runs this package's __init__
        from torus_bench.planning.limits import resolve_limits

        if isinstance(system, str):
            system = build_system(system)

        for name, value in (("force_limit", force_limit), ("moment_limit", moment_limit)):
            if value is not None and (not math.isfinite(value) or value <= 0):
                raise LimitError(f"{name} must be a finite value > 0, got {value!r}")
        if system.name != "pair" and (force_limit is not None or moment_limit is not None
                                      or grip != DEFAULT_GRIP or friction is not None
                                      or pad_half_height is not None
                                      or grip_reserve not in (None, 0.0)):
            raise LimitError("grip bounds apply to the pair: a single arm holds the bar rigidly "
                             "and its grip carries the whole load")
        pad = pad_half_height
        if grip == "cone" and pad is None:
            pad = bar_half_thickness(system)
        model = GripModel.make(grip, force_limit, moment_limit, friction, pad, grip_reserve)
        return Bounds(system.torque_limits, force_limit, moment_limit,
                      resolve_limits(system, limits), grip=model.name, friction=model.friction,
                      pad_half_height=model.pad_half_height,
                      grip_reserve=model.grip_reserve)

    @staticmethod
    def of(system: System, bounds: BoundsLike) -> Bounds:
        """`bounds` as a Bounds value for `system`: a Bounds as it is, None the system's
        defaults (Bounds.for_system(system)), a sequence of Bound objects the defaults with
        each standard kind replaced by the one given (motors, joint speeds and accelerations,
        boundary speeds, grip) and every other kind added.

        Raises:
            LimitError when a bound does not fit the system.
        """
        if isinstance(bounds, Bounds):
            if np.asarray(bounds.torque_limits).shape != (system.n_actuators,):
                raise LimitError(f"bounds with {np.size(bounds.torque_limits)} torque limits do "
                                 f"not fit {system.name!r} ({system.n_actuators} motors)")
            return bounds
        base = Bounds.for_system(system)
        if bounds is None:
            return base
        lim = base.motion_limits(system.name)
        fields: dict[str, object] = {}
        extra: list[Bound] = []
        for b in bounds:
            if isinstance(b, MotorTorques):
                if b.actuators != system.actuator_names:
                    raise LimitError(f"motor bounds for {b.actuators} do not fit {system.name!r}")
                fields["torque_limits"] = np.asarray(b.torque_limits, dtype=float)
                lim = replace(lim, motor_model=b.model, no_load_speed=(
                    lim.no_load_speed if b.no_load_speed is None else np.asarray(b.no_load_speed)))
            elif isinstance(b, JointSpeeds | JointAccelerations):
                if b.joints != lim.joints:
                    raise LimitError(f"joint bounds for {b.joints} do not fit {system.name!r}")
                lim = (replace(lim, velocity=np.asarray(b.velocity, dtype=float))
                       if isinstance(b, JointSpeeds)
                       else replace(lim, acceleration=np.asarray(b.acceleration, dtype=float)))
            elif isinstance(b, BoundarySpeeds):
                lim = replace(lim, start_speed=float(b.start), end_speed=float(b.end))
            elif isinstance(b, GripWrenches):
                if system.name != "pair":
                    raise LimitError("grip bounds apply to the pair")
                fields.update(force_limit=b.model.force_limit, moment_limit=b.model.moment_limit,
                              grip=b.model.name, friction=b.model.friction,
                              pad_half_height=b.model.pad_half_height,
                              grip_reserve=b.model.grip_reserve)
            elif isinstance(b, Bound):
                extra.append(b)
            else:
                raise LimitError(f"not a bound: {b!r} (a planning.bounds.Bound)")
        return replace(base, limits=lim, extra=tuple(extra), **fields)  # type: ignore[arg-type]

    def motion_limits(self, system: str) -> MotionLimits:
        """The joint limits, motor model and boundary speeds (none: `MotionLimits.none`)."""
        return self.limits if self.limits is not None else MotionLimits.none(system)

    @property
    def grip_model(self) -> GripModel:
        return GripModel(self.grip, self.force_limit, self.moment_limit, self.friction,
                         self.pad_half_height, self.grip_reserve)

    def with_motor_model(self, system: str, model: str) -> Bounds:
        """The same bounds with the motors `model` ("peak" or "linear")."""
        return replace(self, limits=replace(self.motion_limits(system), motor_model=model))

    def with_extra(self, *bounds: Bound) -> Bounds:
        """These bounds and `bounds` as well."""
        return replace(self, extra=self.extra + tuple(bounds))

    def items(self, system: str, actuators: Sequence[str], hands: Sequence[str]) -> tuple[Bound, ...]:
        """The Bound objects, in row order (Bound.order, then as given)."""
        lim = self.motion_limits(system)
        out: list[Bound] = [
            MotorTorques(np.asarray(self.torque_limits, dtype=float), tuple(actuators),
                         lim.motor_model, lim.no_load_speed if lim.linear else None),
            JointSpeeds(lim.joints, lim.velocity), JointAccelerations(lim.joints, lim.acceleration),
            BoundarySpeeds(lim.start_speed, lim.end_speed),
        ]
        model = self.grip_model
        if len(hands) > 1 and model.bounded:
            out.append(GripWrenches(model))
        out.extend(self.extra)
        return tuple(sorted(out, key=lambda b: b.order))

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"torque_limits": np.asarray(self.torque_limits).tolist(),
                                  **self.grip_model.as_dict()}
        if self.limits is not None:
            out.update(self.limits.as_dict())
        if self.extra:
            out["extra"] = [{"kind": type(bound).__name__, **bound.as_dict()} for bound in self.extra]
        return out


# What a plan takes as its bounds: one value, a sequence of Bound objects, or the defaults.
BoundsLike = Bounds | Sequence[Bound] | None

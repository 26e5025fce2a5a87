"""Motor torque bounds: peak motors |tau_k| <= T_k, or DC motors whose torque falls linearly
with speed, |tau_k| <= T_k (1 - |v_k| / w_k). The linear envelope's rows are tangent cuts
(planning/limits.py: conservative, exact at the tangent points the planner refines); its
check is the envelope itself."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.errors import LimitError, UnknownChoiceError
from torus_bench.model.limits import MOTOR_MODELS
from torus_bench.planning.bounds.base import Bound, CheckSamples, PathTerms, Rows


@dataclass(frozen=True, eq=False)
class MotorTorques(Bound):
    """torque_limits T (p,) [N m] of `actuators`; model "peak" or "linear" with no_load_speed
    w (p,) [rad/s] (finite for every motor when linear)."""

    torque_limits: np.ndarray
    actuators: tuple[str, ...]
    model: str = "peak"
    no_load_speed: np.ndarray | None = None
    order = 0

    def __post_init__(self) -> None:
        T = np.asarray(self.torque_limits, dtype=float)
        if T.shape != (len(self.actuators),) or not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise LimitError(f"torque limits must be finite and > 0 N m, one per motor "
                             f"({', '.join(self.actuators)}), got {T.tolist()}")
        if self.model not in MOTOR_MODELS:
            raise UnknownChoiceError("motor model", self.model, MOTOR_MODELS)
        if self.linear:
            w = np.asarray(self.no_load_speed if self.no_load_speed is not None else [], dtype=float)
            if w.shape != T.shape or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise LimitError("motor model 'linear' needs a finite no-load speed > 0 for every "
                                 f"motor, got {w.tolist()}")

    @property
    def linear(self) -> bool:
        return self.model == "linear"

    def rows(self, terms: PathTerms) -> Rows:
        # here: planning.limits imports planning.bounds.base, which runs this package's __init__
        from torus_bench.planning.limits import TANGENT_CAP, motor_rows

        cap = TANGENT_CAP if terms.tangent_cap is None else terms.tangent_cap
        # motor_rows reads `linear` and `no_load_speed`, which this bound carries
        return motor_rows(self, self.torque_limits, self.actuators, terms.T, terms.t0,  # type: ignore[arg-type]
                          terms.motor_s, terms.tangent_x, cap)

    def check_names(self, hands: tuple[str, ...]) -> tuple[str, ...]:
        motor = "torque envelope" if self.linear else "torque"
        return tuple(f"{a} {motor}" for a in self.actuators)

    def ratios(self, motion: CheckSamples) -> np.ndarray:
        ratio = np.abs(motion.tau) / self.torque_limits[None, :]
        if self.linear:
            assert self.no_load_speed is not None
            ratio = ratio + np.abs(motion.motor_speed) / self.no_load_speed[None, :]
        return ratio

    def as_dict(self) -> dict[str, object]:
        return {"torque_limits": np.asarray(self.torque_limits).tolist(), "motor_model": self.model}

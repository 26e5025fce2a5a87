"""One root error type; children carry the data needed to debug (s, arm, bound, valid choices)."""

from __future__ import annotations

from collections.abc import Sequence


class TorusBenchError(Exception):
    """Root of every error torus-bench raises on purpose.

    Args:
        The message (subclasses take the data they carry: s*, bounds, file:line).

    Raises:
        (an exception type)
    """


class ModelError(TorusBenchError):
    """A model file is missing or cannot be built."""


class UnknownChoiceError(TorusBenchError, ValueError):
    """A name that is not one of the valid choices (system, planner, suite, ...)."""

    def __init__(self, kind: str, value: str, choices: Sequence[str]) -> None:
        self.kind = kind
        self.value = value
        self.choices = tuple(choices)
        super().__init__(f"unknown {kind} {value!r}; choose one of: {', '.join(self.choices)}")


class PayloadError(TorusBenchError, ValueError):
    """A payload that is negative, NaN or infinite, or above `maximum` (the largest payload the
    planners handle, planning.prechecks.MAX_PAYLOAD_KG)."""

    def __init__(self, payload: float, maximum: float | None = None) -> None:
        self.payload = payload
        self.maximum = maximum
        if maximum is None:
            super().__init__(f"payload must be a finite mass >= 0 kg, got {payload!r}")
        else:
            super().__init__(f"payload must be at most {maximum:g} kg (no system here holds more than "
                             f"a few tens of kg), got {payload!r}")


class LimitError(TorusBenchError, ValueError):
    """A bound (torque limit, force limit, gravity, grid size) that makes no sense."""


class PathError(TorusBenchError, ValueError):
    """A path that cannot be followed: carries the arm and the path parameter s where it fails."""

    def __init__(self, reason: str, *, s: float | None = None, arm: str | None = None) -> None:
        self.reason = reason
        self.s = s
        self.arm = arm
        where = []
        if arm is not None:
            where.append(f"{arm} arm")
        if s is not None:
            where.append(f"s = {s:.6g}")
        prefix = f"{', '.join(where)}: " if where else ""
        super().__init__(prefix + reason)


class DataFileError(TorusBenchError, ValueError):
    """A TOML data file (path, suite, profile, spec) that is malformed: carries the file, the
    line and the key when known."""

    kind = "data file"

    def __init__(
        self, reason: str, *, file: str | None = None, line: int | None = None,
        key: str | None = None,
    ) -> None:
        self.reason = reason
        self.file = file
        self.line = line
        self.key = key
        where = file or f"<{self.kind}>"
        if line is not None:
            where += f":{line}"
        if key is not None:
            where += f" [{key}]"
        super().__init__(f"{where}: {reason}")


class PathFileError(DataFileError):
    """A path file that is malformed."""

    kind = "path"


class InfeasibleError(TorusBenchError):
    """No motion along the path satisfies the bounds: the system gets stuck at s_star.

    `bounds` names the bound(s) that block it (e.g. "left_psi torque", "right grip fz").

    Args:
        message: why; s_star: where on the path; bounds: the blocking bounds' names;
        planner: which planner said so.

    Raises:
        (an exception type: plan, solve, max_payload raise it)
    """

    def __init__(
        self, message: str, *, s_star: float, bounds: Sequence[str] = (),
        planner: str | None = None,
    ) -> None:
        self.reason = message
        self.s_star = float(s_star)
        self.bounds = tuple(bounds)
        self.planner = planner
        blocking = f"; blocking: {', '.join(self.bounds)}" if self.bounds else ""
        super().__init__(f"infeasible: stuck at s* = {self.s_star:.4f}{blocking} ({message})")


class SolverError(TorusBenchError):
    """A numerical solver failed in a way that is not an answer (not infeasibility)."""


class PathCheckError(PathError):
    """A path file that parses but cannot be followed: a PathError that also names the file."""

    def __init__(
        self, reason: str, *, s: float | None = None, arm: str | None = None,
        file: str | None = None,
    ) -> None:
        super().__init__(reason, s=s, arm=arm)
        self.file = file
        if file is not None:
            self.args = (f"{file}: {self.args[0]}",)


class OutputError(TorusBenchError, OSError):
    """An output file (figure, table) that cannot be written."""


class SuiteFileError(PathFileError):
    """A suite file that is malformed (file, line and key as for a path file)."""

    kind = "suite"


class LimitsFileError(DataFileError):
    """A model folder's limits.toml (joint speed/acceleration limits, motor model) that is
    malformed (file, line and key when known)."""

    kind = "limits"


class ProfileError(DataFileError):
    """A validation profile that is missing or malformed (file, line and key when known)."""

    kind = "profile"


class LimitViolation(TorusBenchError):
    """A plan that exceeds one of its bounds on the fine check grid by more than `tolerance`."""

    def __init__(self, what: str, ratio: float, s: float, tolerance: float) -> None:
        self.what, self.ratio, self.s, self.tolerance = what, ratio, s, tolerance
        super().__init__(f"{what} reaches {ratio:.5f} of its bound at s = {s:.4f} "
                         f"(allowed 1 + {tolerance:g})")


class SimulationError(TorusBenchError):
    """A trajectory that cannot be replayed in MuJoCo (payload 0, wrong system, bad gains)."""


class UnstableGainsError(SimulationError):
    """PD gains that put the replay's explicit discrete loop near or past instability: the
    ratio (1 = unstable), the limit, the step dt [s], the time t [s] of the worst reference
    state and the gains' description."""

    def __init__(self, ratio: float, limit: float, dt: float, t: float, gains: str,
                 hint: str) -> None:
        self.ratio, self.limit, self.dt, self.t, self.gains = ratio, limit, dt, t, gains
        super().__init__(f"PD gains {gains} put the replay's discrete loop at dt = "
                         f"{dt * 1e3:g} ms near or past instability: (kp dt^2 + 2 kd dt) "
                         f"lam_max(M^-1 K) / 4 = {ratio:.3g} at t = {t:.4g} s (1: unstable; at "
                         f"most {limit:g}); {hint}")


class MissingPackageError(TorusBenchError, ImportError):
    """An optional package that a chosen feature needs (e.g. copp-py for planner `copp`) is not
    installed; the message names the pip command."""


class SweepSpecError(DataFileError):
    """A sweep spec (TOML) that is malformed or names what does not exist (file, line, key)."""

    kind = "sweep spec"


class LimitCheckError(InfeasibleError):
    """A plan that the fine-grid check cannot bring within its bounds: after refining the grid
    up to `gridpoints`, `bound` still reaches `ratio` of its limit at path parameter `s`
    (allowed 1 + `tolerance`). An InfeasibleError: no verified plan exists on the grids tried."""

    def __init__(self, bound: str, ratio: float, s: float, tolerance: float, gridpoints: int,
                 *, planner: str | None = None) -> None:
        self.bound, self.ratio, self.tolerance, self.gridpoints = bound, ratio, tolerance, gridpoints
        super().__init__(f"the plan reaches {ratio:.5f} of {bound} between grid points, allowed "
                         f"1 + {tolerance:g}, even on a refined grid of {gridpoints} points",
                         s_star=s, bounds=(bound,), planner=planner)


class SystemFileError(DataFileError):
    """A system file (robots/systems/*.toml: arms from URDF, bases, grasps, the object) that is
    malformed or names what its URDF does not have (file, line and key when known)."""

    kind = "system"

"""The cases of a validation run: each suite case on each of its systems at its payload (and
the force-limited pair), and the negative controls of the profile, as `RunSpec` values; what
every case's result says (`Judged`: the verdict, the failed checks, its JSON), planar and
spatial alike."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from torus_bench.model.grip_keys import GripKeys
from torus_bench.paths.suite import Suite
from torus_bench.studies.validation.checks import Check
from torus_bench.studies.validation.profile import ValidationProfile

PASS, FAIL, ERROR = "PASS", "FAIL", "ERROR"


@dataclass
class Judged:
    """The fields of a case's result (run.CaseResult, validate_spatial.SpatialCaseResult) and
    what it says about itself; `summary()` is the result's own table row."""

    spec: Any  # a RunSpec or SpatialRunSpec (label, control, limit_scale): each result's own
    planner: str
    verdict: str
    checks: list[Check] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    timings: dict[str, float] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        raise NotImplementedError

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    def failed_checks(self) -> list[str]:
        return [c.name for c in self.checks if not c.passed]

    def as_dict(self) -> dict[str, Any]:
        """The table's row with the checks, metrics, error, timings and files."""
        out = self.summary()
        out.update(control=self.spec.control, limit_scale=self.spec.limit_scale,
                   checks=[c.as_dict() for c in self.checks], failed=self.failed_checks(),
                   metrics=self.metrics, error=self.error, timings=self.timings, files=self.files)
        return out


@dataclass(frozen=True)
class RunSpec:
    """One case to validate: a suite case on one system at one payload (and force limit)."""

    case: str
    system: str
    payload_kg: float
    force_limit_n: float | None = None
    limit_scale: float = 1.0
    control: bool = False
    replay_no_load_speed: float | None = None  # motor control: plan peak, replay linear motors
    limits: Any = None  # the suite case's [case.limits] (None: the profile's)
    grip: Mapping[str, Any] | None = field(default=None, hash=False)  # the case's (None: profile's)

    @property
    def label(self) -> str:
        name = f"{self.case}.{self.system}"
        if self.force_limit_n is not None:
            name += f"_f{self.force_limit_n:g}"
        if self.replay_no_load_speed is not None:
            return name + "_motor_control"
        return name + ("_control" if self.control else "")


def run_specs(suite: Suite, profile: ValidationProfile) -> list[RunSpec]:
    """The suite's cases in order: each system at its payload (profile overrides by
    'case.system'), then the pair with the force limit where the case sets one. A case's
    [case.limits] replace the profile's [limits]; its grip keys the profile's grip (unless the
    CLI gave one: `with_grip`)."""
    specs = []
    for case in suite.cases:
        for system, payload in case.payloads_kg.items():
            payload = profile.payloads_kg.get(f"{case.name}.{system}", payload)
            specs.append(RunSpec(case.name, system, payload, limits=case.limits))
        if case.force_limit_n is not None and case.force_limited_payload_kg is not None:
            payload = profile.payloads_kg.get(f"{case.name}.pair_force_limited",
                                              case.force_limited_payload_kg)
            grip = case.grip_kwargs()
            own = grip != GripKeys().bounds_kwargs()  # the case named a grip key
            specs.append(RunSpec(case.name, "pair", payload, case.force_limit_n, limits=case.limits,
                                 grip=grip if own and not profile.grip_override else None))
    return specs


def motor_control_spec(profile: ValidationProfile) -> RunSpec | None:
    mc = profile.motor_control
    if mc is None:
        return None
    return RunSpec(mc.case, mc.system, mc.payload_kg, None, 1.0, control=True,
                   replay_no_load_speed=mc.no_load_speed)


def control_spec(profile: ValidationProfile) -> RunSpec | None:
    nc = profile.negative_control
    if nc is None:
        return None
    return RunSpec(nc.case, nc.system, nc.payload_kg, None, nc.limit_scale, control=True)


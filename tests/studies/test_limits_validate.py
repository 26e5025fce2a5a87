"""validate with limits: a linear-motor plan replayed on velocity-biased MuJoCo actuators passes,
the peak plan replayed on the same motors FAILS (the motor negative control), and MuJoCo's
joint speeds are checked against the limits."""

from __future__ import annotations

from dataclasses import replace

from torus_bench.paths.suite import load_suite
from torus_bench.planning.limits import LimitSpec
from torus_bench.studies.validate import (
    FAIL,
    PASS,
    RunSpec,
    load_profile,
    motor_control_spec,
    validate_case,
)


def test_linear_motor_case_passes_and_motor_control_fails() -> None:
    suite = load_suite("paper")
    profile = replace(load_profile("paper"), gridpoints=80,
                      limits=LimitSpec(motor_model="linear", joint_velocity=8.0))
    res = validate_case(RunSpec("case1", "left", 4.5359237), suite.case("case1"), profile)
    assert res.verdict == PASS, res.failed_checks()
    names = [c.name for c in res.checks]
    assert "MuJoCo joint speed vs limit" in names
    assert res.metrics["plan"]["limits"]["motor_model"] == "linear"
    assert res.replay_tracking.motor_model == "linear"
    spec = motor_control_spec(load_profile("paper"))
    assert spec is not None and spec.replay_no_load_speed == 15.0
    ctrl = validate_case(spec, suite.case(spec.case), replace(load_profile("paper"), gridpoints=80))
    assert ctrl.verdict == FAIL
    assert "torque demanded beyond limits" in ctrl.failed_checks()
    assert ctrl.traj.limits.motor_model == "peak" and ctrl.replay_tracking.motor_model == "linear"

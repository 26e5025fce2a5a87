"""Verdicts of a validation suite in MuJoCo: the names of torus_bench.studies.validation
(profile, cases, checks, run), kept importable from here for the CLI, report/, the reproduction
and the tests."""

from torus_bench.errors import ProfileError
from torus_bench.studies.validation.cases import (
    RunSpec,
    control_spec,
    motor_control_spec,
    run_specs,
)
from torus_bench.studies.validation.checks import (
    Check,
    contact_checks,
    extrapolated_grips,
    grip_force_check,
)
from torus_bench.studies.validation.profile import (
    GAIN_SCALINGS,
    TOLERANCE_KEYS,
    ZERO_TOLERANCES,
    MotorControl,
    NegativeControl,
    ValidationProfile,
    available_profiles,
    load_profile,
    profile_file,
    profiles_dir,
    with_grip,
)
from torus_bench.studies.validation.run import (
    ERROR,
    FAIL,
    PASS,
    CaseResult,
    SuiteRun,
    run_suite,
    validate_case,
)

__all__ = [
    "ERROR", "FAIL", "GAIN_SCALINGS", "PASS", "TOLERANCE_KEYS", "ZERO_TOLERANCES", "CaseResult",
    "Check", "MotorControl", "NegativeControl", "ProfileError", "RunSpec", "SuiteRun",
    "ValidationProfile", "available_profiles", "contact_checks", "control_spec",
    "extrapolated_grips", "grip_force_check", "load_profile", "motor_control_spec",
    "profile_file", "profiles_dir", "run_specs", "run_suite", "validate_case", "with_grip",
]

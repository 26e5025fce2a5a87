"""Verdicts: plan each case of a suite, check it in MuJoCo, and say PASS or FAIL with stated tolerances.

A case is one (path, system, payload, force limit). Its checks, each against a tolerance of
the validation profile (validation/profiles/<name>.toml):

- the plan exists and keeps its own bounds on the fine grid (`plan_ratio`);
- MuJoCo's inverse dynamics on the planned motion equals the planned (tau, lam) up to the
  internal-force term (`inverse_dynamics_nm`);
- replayed with feedforward + PD, clipped at the motor limits: joint, bar position and bar
  angle tracking errors; the torque the PD asked for beyond the limits; simulated against
  planned grip forces and grip forces against the force limit or grip model (extrapolated to
  step 0 from a second replay at half the step: the replay's grip error is first order in its
  step, `extrapolated_grips`); loop closure; MuJoCo warnings (counted and with their text,
  sim/mujoco_warnings.py; the profile's `mujoco_warnings`); blow-ups (NaN, runaway speeds,
  energy balance);
- cone cases with `contact`: the contact replay holds the bar (`contact_checks`), and its
  half-friction control loses it (it slides, or it runs away to the blow-up guard).

Reported without a verdict: the open-loop drift, the time spent clipped, the share of time
with at least 1 + p - d active bounds in the plan and in the replay.

Every suite run also runs a negative control (the profile's `[negative_control]`): a payload
known to be infeasible, planned with raised torque limits and replayed with the true ones. It
must FAIL; if it passes, the validator cannot tell and the run fails.

Limits (the profile's `[limits]`: joint speed/acceleration limits, motor model, no-load speeds,
boundary speeds; schema below) are planned with, the replay runs on the motors the plan was
made for (`linear`: velocity-biased MuJoCo actuators, so the simulator decides whether the
torque was there), and the joint speeds and accelerations MuJoCo produced are checked against
the limits (`joint_limit_ratio`). The `[motor_control]` negative control plans a case with
`peak` motors and replays it on `linear` ones of the given no-load speeds, where the derating
binds: it must FAIL too. A suite case's `[case.limits]` replace the profile's `[limits]` for
that case, and its grip keys (`grip`, `friction`, ...) the profile's `plan.grip` for its
force-limited pair, unless the command line gives `--grip`/`--friction` (`with_grip`).

Rooms: profile.py (the profile schema and its TOML reader, `with_grip`; `ProfileSettings`,
`read_tolerances`: what the spatial profile of studies/validate_spatial.py shares), cases.py
(the RunSpec of each case and control; `Judged`: the fields and verdict of every case's
result, planar and spatial), checks.py (each check a `Check` that can fail), run.py
(`validate_case`, `run_suite`: plan, replay, judge, the negative controls). The names other
modules use are re-exported by torus_bench.studies.validate.

May import: sim, planning, paths, model and the foundation modules (a study's); never report
or cli.
"""

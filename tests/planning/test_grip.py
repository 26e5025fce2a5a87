"""Grip models of the pair (issue 15): statics against an independent LP, the models' limits,
planner agreement per model, the fine-grid check on grip rows, bad inputs.

The independent LP (`_independent_capacity`) is written from the paper's numbers and the bar's
and arms' statics by hand: variables the six grip-wrench components (fx, fz, m per hand) and
the payload; equalities the bar's equilibrium; inequalities the six motor limits (each arm's
gravity torque plus J^T of the hand's wrench) and the grip model's own rows, written here
again from their definitions (not from planning/grip.py). HiGHS solves it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from torus_bench.errors import LimitError, LimitViolation, UnknownChoiceError
from torus_bench.model.system import build_system
from torus_bench.paths.files import load_path
from torus_bench.paths.path import BSplinePath, arm_joints
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan, solve
from torus_bench.studies.payload import static_capacity

CASE1 = "validation/paths/case1.toml"
G = 9.81
# the paper's Section 7 table
L1, L2, M1, M2, BAR = 0.6136, 0.5128, 29.5, 6.81, 0.762
BASES = {"left": -0.25, "right": 0.25}
LIMITS = {"left": (452.0, 226.0, 67.8), "right": (452.0, 226.0, 67.8)}
PAD = 0.018  # the bar's half-thickness in robots/mjcf/pair/pair.xml


def _arm_statics(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gravity torques dV/dq (3,) and the wrench map W (3 x 3): tau = dV/dq + W (fx, fz, m)."""
    th, ph, _ = q
    a1, a2 = th, th + ph
    dV = np.array([M1 * G * L1 / 2 * math.cos(a1) + M2 * G * (L1 * math.cos(a1) + L2 / 2 * math.cos(a2)),
                   M2 * G * L2 / 2 * math.cos(a2), 0.0])
    Jx = np.array([-L1 * math.sin(a1) - L2 * math.sin(a2), -L2 * math.sin(a2), 0.0])
    Jz = np.array([L1 * math.cos(a1) + L2 * math.cos(a2), L2 * math.cos(a2), 0.0])
    return dV, np.column_stack([Jx, Jz, np.ones(3)])


def _independent_capacity(qs: dict[str, np.ndarray], alpha: float, model: str, F: float | None,
                          mu: float | None = None, M: float | None = None,
                          pad: float = PAD) -> float:
    from scipy.optimize import linprog

    # variables v = (fxL, fzL, mL, fxR, fzR, mR, mass)
    e = np.array([math.cos(alpha), math.sin(alpha)])
    nrm = np.array([-math.sin(alpha), math.cos(alpha)])
    A_eq = np.zeros((3, 7))
    A_eq[0, [0, 3]] = 1.0
    A_eq[0, 6] = 0.0
    A_eq[1, [1, 4]] = 1.0
    A_eq[1, 6] = -G  # fzL + fzR = mass g
    rL, rR = -e * BAR / 2, e * BAR / 2  # grip points from the centre
    A_eq[2, [2, 5]] = 1.0  # moments about the centre: mL + mR + rL x fL + rR x fR = 0
    A_eq[2, 0], A_eq[2, 1] = -rL[1], rL[0]
    A_eq[2, 3], A_eq[2, 4] = -rR[1], rR[0]
    ub_rows, ub = [], []

    def le(row: np.ndarray, b: float) -> None:
        ub_rows.append(row)
        ub.append(b)

    for h, hand in enumerate(("left", "right")):
        dV, W = _arm_statics(qs[hand])
        for j in range(3):
            row = np.zeros(7)
            row[3 * h:3 * h + 3] = W[j]
            le(row, LIMITS[hand][j] - dV[j])
            le(-row, LIMITS[hand][j] + dV[j])
        f = slice(3 * h, 3 * h + 2)
        if model == "world" and F is not None:
            for c in (0, 1):
                row = np.zeros(7)
                row[3 * h + c] = 1.0
                le(row, F)
                le(-row, F)
        if model == "bar":
            for d in (e, nrm):
                row = np.zeros(7)
                row[f] = d
                le(row, F)
                le(-row, F)
        if model == "cone":
            inward = e if hand == "left" else -e
            fn = np.zeros(7)
            fn[f] = inward
            le(-fn, 0.0)
            le(fn, F)
            for sign in (1.0, -1.0):
                t = np.zeros(7)
                t[f] = sign * nrm
                le(t - mu * fn, 0.0)
                if math.isfinite(pad):
                    mom = np.zeros(7)
                    mom[3 * h + 2] = sign
                    le(mom - pad * fn, 0.0)
        if M is not None:
            row = np.zeros(7)
            row[3 * h + 2] = 1.0
            le(row, M)
            le(-row, M)
    c = np.zeros(7)
    c[6] = -1.0
    res = linprog(c, A_ub=np.array(ub_rows), b_ub=np.array(ub), A_eq=A_eq, b_eq=np.zeros(3),
                  bounds=[(None, None)] * 6 + [(0.0, 1e5)], method="highs")
    assert res.status == 0, res.message
    return float(res.x[6])


MODELS = [("world", 200.0, None, None), ("bar", 200.0, None, None), ("cone", 200.0, 0.5, None),
          ("cone", 120.0, 0.3, 2.0), ("world", None, None, 3.0)]


@pytest.mark.parametrize(("model", "F", "mu", "M"), MODELS)
def test_statics_match_an_independent_lp(model: str, F: float | None, mu: float | None,
                                         M: float | None) -> None:
    path = load_path(CASE1)
    pair = build_system("pair", 5.0)
    s = np.linspace(path.s_range[0], path.s_range[1], 6) if hasattr(path, "s_range") else \
        path.grid(6)
    st = static_capacity(pair, path, Bounds.for_system(pair, F, moment_limit=M, grip=model, friction=mu),
                         s=s)
    X, _, _ = path.evaluate(s)
    qs = {arm: arm_joints(path, arm, s).q for arm in ("left", "right")}
    for j in range(s.size):
        ref = _independent_capacity({a: qs[a][j] for a in qs}, float(X[j, 2]), model, F, mu, M)
        assert st.capacity_kg[j] == pytest.approx(ref, rel=1e-3), (model, s[j])


def test_the_independent_lp_can_tell_models_apart() -> None:
    """Negative control: the LP above gives different answers for different grips, so the
    agreement is not trivial."""
    path = load_path(CASE1)
    s = path.grid(3)
    X, _, _ = path.evaluate(s)
    qs = {arm: arm_joints(path, arm, s).q[0] for arm in ("left", "right")}
    world = _independent_capacity(qs, float(X[0, 2]), "world", 200.0)
    cone = _independent_capacity(qs, float(X[0, 2]), "cone", 200.0, 0.5)
    assert cone < 0.8 * world


def _level_path() -> BSplinePath:
    cp = np.array([[-0.1, 0.55, 0.0], [-0.05, 0.6, 0.0], [0.05, 0.6, 0.0], [0.1, 0.55, 0.0]])
    return BSplinePath(cp, degree=3, name="level", elbow={"left": -1, "right": 1})


def test_cone_with_huge_friction_and_squeeze_is_the_unbounded_pair_that_only_pushes() -> None:
    """mu, F, pad -> inf: the cone is the unbounded pair with f_n >= 0 (pads cannot pull).
    Where the unbounded pair's best load sharing squeezes the bar, the two are equal; where it
    pulls (case 1's end poses, found by the independent LP too) the cone carries less."""
    path = load_path(CASE1)
    pair = build_system("pair", 20.0)
    s = path.grid(9)
    free = static_capacity(pair, path, s=s)
    cone = static_capacity(pair, path,
                           Bounds.for_system(pair, 1e6, grip="cone", friction=1e3, pad_half_height=math.inf),
                           s=s)
    assert np.all(cone.capacity_kg <= free.capacity_kg * (1 + 1e-9))
    X, _, _ = path.evaluate(s)
    qs = {arm: arm_joints(path, arm, s).q for arm in ("left", "right")}
    squeezing = 0
    for j in range(s.size):
        q = {a: qs[a][j] for a in qs}
        pushes = _independent_capacity(q, float(X[j, 2]), "cone", 1e6, 1e3, pad=math.inf)
        assert cone.capacity_kg[j] == pytest.approx(pushes, rel=1e-6)
        if np.isclose(pushes, free.capacity_kg[j], rtol=1e-6):
            squeezing += 1
            assert cone.capacity_kg[j] == pytest.approx(free.capacity_kg[j], rel=1e-6)
    assert 0 < squeezing < s.size  # both kinds of pose are on the path
    # in motion the unbounded pair pulls too (measured on the level path: 0.1655 s against
    # 0.2183 s for the push-only cone): the cone can only be slower
    level = _level_path()
    a = solve(pair, level, gridpoints=80).duration
    b = solve(pair, level,
              Bounds.for_system(pair, 1e6, grip="cone", friction=1e3, pad_half_height=math.inf),
              gridpoints=80).duration
    assert b >= a * (1 - 1e-9)
    # a realistic cone is far from it (the comparison can fail)
    real = static_capacity(pair, path, Bounds.for_system(pair, 200.0, grip="cone", friction=0.5), s=s)
    assert real.min_kg < 0.5 * free.min_kg


def test_bar_grip_on_a_level_bar_is_the_world_grip() -> None:
    path = _level_path()
    pair = build_system("pair", 20.0)
    w = static_capacity(pair, path, Bounds.for_system(pair, 150.0), gridpoints=15)
    b = static_capacity(pair, path, Bounds.for_system(pair, 150.0, grip="bar"), gridpoints=15)
    np.testing.assert_allclose(b.capacity_kg, w.capacity_kg, rtol=1e-9)
    tw = solve(pair, path, Bounds.for_system(pair, 150.0), gridpoints=80).duration
    tb = solve(pair, path, Bounds.for_system(pair, 150.0, grip="bar"), gridpoints=80).duration
    assert tb == pytest.approx(tw, rel=1e-9)
    # on a tilted bar the two differ (case 1 at its start pose tilts)
    tilted = load_path(CASE1)
    w1 = static_capacity(pair, tilted, Bounds.for_system(pair, 150.0), gridpoints=15)
    b1 = static_capacity(pair, tilted, Bounds.for_system(pair, 150.0, grip="bar"), gridpoints=15)
    assert np.max(np.abs(b1.capacity_kg - w1.capacity_kg)) > 1e-3


@pytest.mark.parametrize(("mu", "F"), [(0.5, 60.0), (0.3, 100.0)])
def test_cone_on_a_level_bar_carries_two_mu_f_over_g(mu: float, F: float) -> None:
    path = _level_path()
    pair = build_system("pair", 5.0)
    st = static_capacity(pair, path, Bounds.for_system(pair, F, grip="cone", friction=mu), gridpoints=9)
    np.testing.assert_allclose(st.capacity_kg, 2 * mu * F / pair.gravity, rtol=1e-6)
    assert all(not any("torque" in b for b in bounds) for bounds in st.bounds)


@pytest.mark.parametrize(("grip", "F", "mu", "payload"),
                         [("world", 200.0, None, 15.0), ("bar", 200.0, None, 15.0),
                          ("cone", 200.0, 0.5, 8.0)])
def test_planners_agree_per_grip_model(grip: str, F: float, mu: float | None, payload: float) -> None:
    path = load_path(CASE1)
    pair = build_system("pair", payload)
    durations = {name: solve(pair, path, Bounds.for_system(pair, F, grip=grip, friction=mu),
                             planner=name, gridpoints=200).duration for name in ("ra", "ni", "toppra")}
    ref = durations["ra"]
    for t in durations.values():
        assert abs(t - ref) <= 5e-3 * ref, (grip, durations)


def test_fine_grid_check_holds_for_grip_rows_and_can_fail() -> None:
    import dataclasses

    path = load_path(CASE1)
    pair = build_system("pair", 10.0)
    traj = plan(pair, path, Bounds.for_system(pair, 200.0, grip="cone", friction=0.5), gridpoints=300,
                fine=4)
    traj.check()
    peaks = traj.grip_row_peaks()
    assert set(peaks) >= {"left grip f_n", "right grip friction +", "left grip tipping -"}
    assert max(peaks.values()) > 0.99  # the grip binds somewhere: the rows are live
    # recomputed from what the trajectory commands, not stored: less squeeze must fail
    g = traj.grip.copy()
    g[:, [0, 1, 3, 4]] *= 0.5
    weak = dataclasses.replace(traj, grip=g)
    with pytest.raises(LimitViolation, match="grip"):
        weak.check()


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(grip="cone", force_limit=200.0), "friction"),
    (dict(grip="cone", friction=0.0, force_limit=200.0), "friction"),
    (dict(grip="cone", friction=-1.0, force_limit=200.0), "friction"),
    (dict(grip="cone", friction=math.nan, force_limit=200.0), "friction"),
    (dict(grip="cone", friction=0.5), "force-limit"),
    (dict(grip="world", friction=0.5), "cone"),
    (dict(grip="cone", friction=0.5, force_limit=200.0, grip_reserve=-0.1), "reserve"),
    (dict(grip="cone", friction=0.5, force_limit=200.0, grip_reserve=1.0), "reserve"),
    (dict(grip="cone", friction=0.5, force_limit=200.0, grip_reserve=math.nan), "reserve"),
    (dict(grip="bar", force_limit=200.0, grip_reserve=0.1), "cone"),
])
def test_bad_grip_inputs(kwargs: dict, match: str) -> None:
    pair = build_system("pair", 5.0)
    with pytest.raises(LimitError, match=match):
        Bounds.for_system(pair, **kwargs)


def test_grip_on_a_single_arm_and_unknown_model_are_bad_input() -> None:
    with pytest.raises(LimitError, match="pair"):
        Bounds.for_system(build_system("left", 5.0), grip="cone", friction=0.5, force_limit=200.0)
    with pytest.raises(UnknownChoiceError):
        Bounds.for_system(build_system("pair", 5.0), grip="glue", force_limit=200.0)


@pytest.mark.parametrize("argv", [
    ["plan", CASE1, "--system", "pair", "--payload", "5", "--grip", "cone", "--force-limit", "200"],
    ["plan", CASE1, "--system", "pair", "--payload", "5", "--grip", "cone", "--force-limit", "200",
     "--friction", "0"],
    ["plan", CASE1, "--system", "pair", "--payload", "5", "--grip", "cone", "--force-limit", "200",
     "--friction", "nan"],
    ["plan", CASE1, "--system", "left", "--payload", "5", "--grip", "bar", "--force-limit", "200"],
    ["payload", CASE1, "--system", "pair", "--grip", "cone", "--friction", "-1",
     "--force-limit", "200"],
    ["validate", "--grip", "cone", "--no-record"],
    ["plan", CASE1, "--system", "pair", "--payload", "5", "--grip", "cone", "--force-limit", "200",
     "--friction", "0.5", "--grip-reserve", "1"],
    ["plan", CASE1, "--system", "pair", "--payload", "5", "--grip", "world", "--force-limit", "200",
     "--grip-reserve", "0.1"],
    ["plan", CASE1, "--system", "left", "--payload", "5", "--grip-reserve", "0.1"],
    ["validate", "--grip", "cone", "--friction", "0.5", "--grip-reserve", "-0.2", "--no-record"],
])
def test_bad_grip_options_are_one_line_exit_1(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    from torus_bench.cli.main import main

    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


def test_plan_json_reports_grip_and_row_peaks(capsys: pytest.CaptureFixture) -> None:
    import json

    from torus_bench.cli.main import main

    rc = main(["plan", CASE1, "--system", "pair", "--payload", "6", "--grip", "cone",
               "--friction", "0.5", "--force-limit", "200", "--gridpoints", "60", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc in (0,) and d["grip"] == "cone" and d["friction"] == 0.5
    assert "right grip friction +" in d["grip_row_peaks"]
    peaks = d["grip_row_peaks"].values()
    assert all(v >= 0 for v in peaks) and 0.9 < max(peaks) <= d["max_ratio"] + 1e-12


def test_grip_reserve_is_the_cone_with_reduced_friction_and_pad() -> None:
    """A reserve R plans with the rows |f . n| <= (1 - R) mu f_n and |m| <= (1 - R) r f_n: the
    same durations, grip wrenches and static capacities as the cone at mu (1 - R) and pad
    half-height r (1 - R) without a reserve; the rows' peaks are reported against the reduced
    bounds; the bounds record mu, r and R (not the products)."""
    path = load_path(CASE1)
    pair = build_system("pair", 8.0)
    kept = plan(pair, path, Bounds.for_system(pair, 200.0, grip="cone", friction=0.5, grip_reserve=0.2),
                gridpoints=120, fine=4)
    same = plan(pair, path,
                Bounds.for_system(pair, 200.0, grip="cone", friction=0.4, pad_half_height=0.8 * PAD),
                gridpoints=120, fine=4)
    assert kept.duration == pytest.approx(same.duration, rel=1e-12)
    np.testing.assert_allclose(kept.grip, same.grip, rtol=0, atol=1e-9)
    assert kept.bounds.friction == 0.5 and kept.bounds.grip_reserve == 0.2
    assert kept.bounds.pad_half_height == PAD
    assert kept.bounds.as_dict()["grip_reserve"] == 0.2
    util = kept.bounds.grip_model.utilisation(kept.grip, kept.bar_angle, kept.hands)
    assert max(util["left grip friction"], util["right grip friction"],
               util["left grip tipping"], util["right grip tipping"]) > 0.99
    full = plan(pair, path, Bounds.for_system(pair, 200.0, grip="cone", friction=0.5), gridpoints=120,
                fine=4)
    assert full.duration < kept.duration  # the reserve costs time: it is live
    a = static_capacity(pair, path,
                        Bounds.for_system(pair, 200.0, grip="cone", friction=0.5, grip_reserve=0.2),
                        gridpoints=9)
    b = static_capacity(pair, path,
                        Bounds.for_system(pair, 200.0, grip="cone", friction=0.4, pad_half_height=0.8 * PAD),
                        gridpoints=9)
    np.testing.assert_allclose(a.capacity_kg, b.capacity_kg, rtol=1e-12)
    # judged with the full contact (a simulation's yardstick), the plan has room left
    full_rows = kept.bounds.grip_model.without_reserve().rows(kept.bar_angle, kept.hands)
    assert 0.5 < float(np.max(full_rows.ratios(kept.grip))) <= 1.0 + 1e-9


def test_suite_grip_reserve_is_checked_with_file_and_key(tmp_path) -> None:
    from torus_bench.errors import TorusBenchError
    from torus_bench.paths.suite import load_suite

    root = Path(__file__).resolve().parents[2]
    body = (f'name = "r"\n[[case]]\nname = "c1"\npath = "{root / CASE1}"\n'
            'payloads_kg = {{ pair = 5.0 }}\nforce_limit_n = 200.0\nforce_limited_payload_kg = 5.0\n'
            'grip = "cone"\nfriction = 0.5\ngrip_reserve = {}\n')
    good = tmp_path / "good.toml"
    good.write_text(body.format(0.1), encoding="utf-8")
    assert load_suite(good).cases[0].grip_kwargs()["grip_reserve"] == 0.1
    bad = tmp_path / "bad.toml"
    bad.write_text(body.format(1.5), encoding="utf-8")
    with pytest.raises(TorusBenchError, match=r"bad\.toml.*grip_reserve"):
        load_suite(bad)

"""Paths: B-spline/arc poses and joint angles along s against finite differences and known
answers; the bad-file table through the API."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from bad_path_files import BAD_FILES, BadFile

from torus_bench.errors import PathCheckError, PathError, PathFileError, UnknownChoiceError
from torus_bench.model import kinematics as kin
from torus_bench.paths.files import load_path, parse_path
from torus_bench.paths.path import (
    DEFAULT_ELBOW,
    ArcPath,
    BSplinePath,
    WorkpiecePath,
    arm_joints,
    check_path,
    elbow_branches,
)
from torus_bench.resources import repo_root

PATH_DIR = repo_root() / "validation" / "paths"
ALL_FILES = sorted(PATH_DIR.glob("*.toml"))


def _fd_samples(path: WorkpiecePath, n: int = 37) -> np.ndarray:
    """Many s, including every knot and both ends."""
    s = np.concatenate([path.grid(n), np.arange(math.ceil(path.s_start), path.s_end + 1e-9)])
    return np.unique(s)


def _fd(
    f: Callable[[np.ndarray], np.ndarray], s: np.ndarray, path: WorkpiecePath, h: float,
    one_sided_at_knots: bool = False,
) -> np.ndarray:
    """Second-order finite difference of f (n, 3): central inside, one-sided at the ends.

    one_sided_at_knots: differentiate from the right at the integer knots too, where f's
    second derivative jumps (f = X_s of a cubic: central differences are only O(h) there).
    """
    out = np.empty((s.size, 3))
    inner = (s - h >= path.s_start) & (s + h <= path.s_end)
    if one_sided_at_knots:
        inner &= np.abs(s - np.round(s)) > 2 * h
    si = s[inner]
    out[inner] = (f(si + h) - f(si - h)) / (2 * h)
    lo = ~inner & (s + 2 * h <= path.s_end)
    out[lo] = (-3 * f(s[lo]) + 4 * f(s[lo] + h) - f(s[lo] + 2 * h)) / (2 * h)
    hi = ~inner & ~lo
    out[hi] = (3 * f(s[hi]) - 4 * f(s[hi] - h) + f(s[hi] - 2 * h)) / (2 * h)
    return out


def _assert_rel(actual: np.ndarray, expected: np.ndarray, rel: float = 1e-6) -> None:
    """|a - e| <= rel * max(1, |e|): relative, with unit floor for values near zero."""
    err = np.abs(actual - expected) / np.maximum(1.0, np.abs(expected))
    assert err.max() <= rel, f"max relative error {err.max():.3g}"


def _paths() -> list[WorkpiecePath]:
    out: list[WorkpiecePath] = [load_path(f) for f in ALL_FILES]
    out.append(ArcPath((0.0, 0.6, 0.2), pivot_xz=(0.05, 0.55), rate=0.8, s_end=1.0))
    return out


@pytest.mark.parametrize("path", _paths(), ids=lambda p: p.name)
def test_pose_derivatives_match_finite_differences(path: WorkpiecePath) -> None:
    s = _fd_samples(path)
    h = 1e-5
    x, x_s, x_ss = path.evaluate(s)
    _assert_rel(x_s, _fd(lambda v: path.evaluate(v)[0], s, path, h))
    _assert_rel(x_ss, _fd(lambda v: path.evaluate(v)[1], s, path, h, one_sided_at_knots=True))


@pytest.mark.parametrize("path", _paths(), ids=lambda p: p.name)
@pytest.mark.parametrize("arm", kin.ARMS)
def test_joint_derivatives_match_finite_differences(path: WorkpiecePath, arm: str) -> None:
    s = _fd_samples(path)
    h = 2e-6  # small: near-singular paths have large higher derivatives
    a = arm_joints(path, arm, s)
    _assert_rel(a.q_s, _fd(lambda v: arm_joints(path, arm, v).q, s, path, h))
    _assert_rel(a.q_ss, _fd(lambda v: arm_joints(path, arm, v).q_s, s, path, h,
                            one_sided_at_knots=True))


def test_degree_two_derivatives_one_sided_at_knots() -> None:
    # A quadratic's second derivative jumps at the knots: check it from the right there
    # (scipy evaluates a knot with the interval that starts at it).
    cp = [[-0.1, 0.5, 0.0], [0.0, 0.7, 0.2], [0.2, 0.6, 0.1], [0.1, 0.45, -0.1], [0.0, 0.5, 0.0]]
    path = BSplinePath(np.array(cp), degree=2)
    knots = np.arange(0.0, path.s_end)  # 0, 1, 2 (not the end)
    h = 1e-5
    x_s = path.evaluate(knots)[1]
    right = (-3 * x_s + 4 * path.evaluate(knots + h)[1] - path.evaluate(knots + 2 * h)[1]) / (2 * h)
    _assert_rel(path.evaluate(knots)[2], right)
    mid = knots + 0.5
    _assert_rel(path.evaluate(mid)[1], _fd(lambda v: path.evaluate(v)[0], mid, path, h))
    for arm in kin.ARMS:
        a = arm_joints(path, arm, mid)
        _assert_rel(a.q_s, _fd(lambda v, arm=arm: arm_joints(path, arm, v).q, mid, path, h))


@pytest.mark.parametrize("path", _paths(), ids=lambda p: p.name)
def test_fk_of_ik_puts_hands_at_bar_ends(path: WorkpiecePath) -> None:
    s = path.grid(1001)
    x, _, _ = path.evaluate(s)
    half = 0.5 * kin.BAR_LENGTH * np.column_stack([np.cos(x[:, 2]), np.sin(x[:, 2])])
    ends = {"left": (x[:, :2] - half, x[:, 2]), "right": (x[:, :2] + half, x[:, 2] + np.pi)}
    for arm, (end, angle) in ends.items():
        a = arm_joints(path, arm, s)
        wrist, hand = kin.forward_kinematics(arm, a.q)
        assert np.abs(wrist - end).max() <= 1e-12
        turns = (hand - angle) / (2 * np.pi)
        assert np.abs(turns - np.round(turns)).max() * 2 * np.pi <= 1e-12
        assert np.ptp(np.round(turns)) == 0  # one fixed number of turns: psi is continuous
        assert np.all(np.sign(a.q[:, 1]) == a.elbow)
        assert np.abs(np.diff(a.q, axis=0)).max() < 0.05  # continuous (unwrapped) on this grid


def test_straight_control_points_give_a_straight_path(rng: np.random.Generator) -> None:
    a, b = np.array([-0.3, 0.8, 0.5]), np.array([0.4, 0.45, -0.2])
    t = np.sort(rng.uniform(0, 1, 7))
    t[0], t[-1] = 0.0, 1.0
    path = BSplinePath(a + t[:, None] * (b - a))
    x, x_s, x_ss = path.evaluate(path.grid(501))
    u = (b - a) / np.linalg.norm(b - a)
    off_line = (x - a) - np.outer((x - a) @ u, u)
    assert np.abs(off_line).max() < 1e-14
    assert np.abs(x_s - np.outer(x_s @ u, u)).max() < 1e-13
    # At the Greville abscissae the same line is linear in s: the paper's case-1 form.
    case1 = load_path(PATH_DIR / "case1.toml")
    x, x_s, x_ss = case1.evaluate(case1.grid(301))
    x0, x3 = case1.control_points[0], case1.control_points[-1]
    np.testing.assert_allclose(x, x0 + np.outer(case1.grid(301) / 3, x3 - x0), atol=1e-15)
    np.testing.assert_allclose(x_ss, 0.0, atol=1e-13)


def test_arc_about_the_left_shoulder_is_closed_form() -> None:
    # The left wrist turns rigidly about the left shoulder: phi, psi constant, theta_s = rate.
    rate = 0.7
    path = ArcPath((0.1, 0.6, 0.3), pivot_xz=(kin.BASE_X["left"], 0.0), rate=rate, s_end=1.2)
    a = arm_joints(path, "left", path.grid(50))
    np.testing.assert_allclose(a.q_s, np.broadcast_to([rate, 0, 0], a.q.shape), atol=1e-12)
    np.testing.assert_allclose(a.q_ss, 0.0, atol=1e-12)
    np.testing.assert_allclose(a.q[:, 0] - a.q[0, 0], rate * a.s, atol=1e-12)


def test_rotation_about_the_bar_centre_keeps_the_centre() -> None:
    path = ArcPath((0.0, 0.6, -0.5), pivot_xz=(0.0, 0.6), rate=1.0, s_end=1.0)
    x, x_s, x_ss = path.evaluate(path.grid(11))
    np.testing.assert_allclose(x[:, :2], [[0.0, 0.6]] * 11, atol=1e-15)
    np.testing.assert_allclose(x[:, 2], np.linspace(-0.5, 0.5, 11), atol=1e-15)
    assert check_path(path).length_m == pytest.approx(0.0, abs=1e-12)


def test_theta_is_unwrapped_across_pi() -> None:
    # The left wrist swings through the -x direction of its shoulder (atan2 wraps at pi there).
    pivot = (kin.BASE_X["left"], 0.0)
    # Left wrist 0.7 m from the shoulder at 2.0 rad: theta starts near 2.8 rad (elbow -1).
    start = (pivot[0] + 0.7 * np.cos(2.0) + 0.381, 0.7 * np.sin(2.0), 0.0)
    path = ArcPath(start, pivot_xz=pivot, rate=0.8, s_end=1.0)
    a = arm_joints(path, "left", path.grid(400))
    np.testing.assert_allclose(np.diff(a.q[:, 0]), 0.8 * np.diff(a.s), atol=1e-12)
    wrapped = np.angle(np.exp(1j * a.q[:, 0]))
    assert np.abs(np.diff(wrapped)).max() > np.pi  # theta did cross pi: per sample it would jump


def test_same_s_gives_same_q_on_any_grid(rng: np.random.Generator) -> None:
    path = load_path(PATH_DIR / "arch.toml")
    s = rng.uniform(path.s_start, path.s_end, 100)
    for arm in kin.ARMS:
        shuffled = arm_joints(path, arm, s)
        order = np.argsort(s)
        sorted_ = arm_joints(path, arm, s[order])
        np.testing.assert_array_equal(shuffled.q[order], sorted_.q)
        one = arm_joints(path, arm, s[:1])
        np.testing.assert_array_equal(one.q[0], shuffled.q[0])


def test_elbow_branches_default_file_and_override() -> None:
    arch = load_path(PATH_DIR / "arch.toml")  # no [elbow] table
    assert arch.elbow == {}
    assert elbow_branches(arch) == dict(DEFAULT_ELBOW) == {"left": -1, "right": 1}
    assert elbow_branches(arch, {"left": 1}) == {"left": 1, "right": 1}
    text = 'name = "e"\ncontrol_points = [[0, 0.5, 0], [0, 0.6, 0], [0, 0.7, 0], [0, 0.8, 0]]\n'
    path = parse_path(text + "[elbow]\nright = -1\n")
    assert elbow_branches(path) == {"left": -1, "right": -1}
    assert arm_joints(path, "right", np.array([0.5])).elbow == -1
    assert arm_joints(path, "right", np.array([0.5]), elbow=1).elbow == 1


def test_check_path_report() -> None:
    report = check_path(load_path(PATH_DIR / "case3.toml"))
    assert report.length_m == pytest.approx(1.44, rel=1e-9)
    assert (report.s_start, report.s_end) == (0.0, 3.0)
    assert report.alpha_min == report.alpha_max == 0.0
    by_arm = {a.arm: a for a in report.arms}
    assert by_arm["left"].min_sin_phi == pytest.approx(by_arm["right"].min_sin_phi)  # mirror
    assert report.as_dict()["arms"]["left"]["elbow"] == -1


def test_arm_joints_is_vectorised(monkeypatch: pytest.MonkeyPatch) -> None:
    """One batched IK call for all 20000 samples, not a Python loop per sample (its time is
    measured in benchmarks/bench_dynamics.py, not asserted here)."""
    path = load_path(PATH_DIR / "case1.toml")
    arm_joints(path, "left", path.grid(10))  # build the reference once
    calls: list[int] = []
    real = kin.ik_unchecked

    def counting(arm: str, wrist: np.ndarray, hand: np.ndarray, elbow: int):  # noqa: ANN202
        calls.append(len(wrist))
        return real(arm, wrist, hand, elbow)

    monkeypatch.setattr(kin, "ik_unchecked", counting)
    a = arm_joints(path, "left", path.grid(20000))
    assert a.q.shape == (20000, 3)
    assert calls == [20000]


@pytest.mark.parametrize("bad", BAD_FILES, ids=lambda b: b.id)
def test_bad_file_gives_its_own_error(bad: BadFile, tmp_path: Path) -> None:
    file = tmp_path / f"{bad.id}.toml"
    file.write_text(bad.text)
    with pytest.raises(bad.error, match=bad.match) as info:
        load_path(file)
    exc = info.value
    assert str(file) in str(exc)
    if bad.line is not None:
        assert exc.line == bad.line
    if bad.key is not None:
        assert exc.key == bad.key
    if bad.arm is not None:
        assert isinstance(exc, PathCheckError)
        assert exc.arm == bad.arm
        assert exc.s is not None
        if not math.isnan(bad.s):
            assert exc.s == pytest.approx(bad.s, abs=2e-3)


def test_bad_file_messages_are_distinct() -> None:
    assert len({b.match for b in BAD_FILES}) == len(BAD_FILES) >= 15


def test_missing_file() -> None:
    with pytest.raises(PathFileError, match="no such file"):
        load_path("/nonexistent/path.toml")


class _StepPath(WorkpiecePath):
    """Alpha steps by 0.5 rad at s = 0.5: a discontinuous custom path."""

    name = "step"
    s_start, s_end = 0.0, 1.0

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.column_stack([np.zeros_like(s), np.full_like(s, 0.6), 0.5 * (s > 0.5)])
        return x, np.zeros_like(x), np.zeros_like(x)


class _NanPath(_StepPath):
    name = "nan"

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, x_s, x_ss = super()._evaluate(s)
        x_s[s > 0.25, 0] = np.nan
        return x, x_s, x_ss


def test_api_errors_name_reason_s_and_arm() -> None:
    case2 = load_path(PATH_DIR / "case2.toml")
    with pytest.raises(PathError, match=r"left arm, s = 0\.5\d*: joint theta jumps by") as info:
        arm_joints(_StepPath(), "left", np.array([0.1]))
    assert info.value.arm == "left" and 0.49 < info.value.s < 0.51
    with pytest.raises(PathError, match=r"s = 0\.25\d*: workpiece first derivative is not "
                                        r"finite"):
        arm_joints(_NanPath(), "right", np.array([0.1]))
    with pytest.raises(PathError, match=r"s = 3\.5: s outside the path's range \[0, 3\]"):
        arm_joints(case2, "left", np.array([1.0, 3.5]))
    with pytest.raises(PathError, match=r"s must be finite"):
        case2.evaluate(np.array([np.nan]))
    with pytest.raises(PathError, match=r"elbow branch must be \+1 or -1, got 0"):
        arm_joints(case2, "left", np.array([1.0]), elbow=0)
    with pytest.raises(UnknownChoiceError, match="unknown arm 'lft'; choose one of: left, right"):
        arm_joints(case2, "lft", np.array([1.0]))
    with pytest.raises(PathError, match="degree must be from 2 to 5"):
        BSplinePath(np.zeros((8, 3)), degree=6)
    with pytest.raises(PathError, match=r"control points must have shape \(n, 3\)"):
        BSplinePath(np.zeros((8, 2)))
    with pytest.raises(PathError, match="control point 2 is not finite"):
        BSplinePath(np.array([[0, 0.5, 0]] * 2 + [[np.inf, 0, 0]] + [[0, 0.5, 0]] * 2))


def test_a_path_that_does_not_move_is_refused() -> None:
    """Every control point the same pose: nothing bounded s' but the planners' cap on s'^2,
    and `plan` answered a 'time-optimal' 0.00104 s."""
    from torus_bench.paths.path import check_path

    with pytest.raises(PathError, match="the path does not move"):
        check_path(BSplinePath(np.array([[0.0, 0.6, 0.0]] * 4)))
    turning = BSplinePath(np.array([[0.0, 0.6, 0.0]] * 3 + [[0.0, 0.6, 0.2]]))  # alpha alone moves
    assert check_path(turning).alpha_max == pytest.approx(0.2)

"""Joint-space and SE(3) paths: derivatives against finite differences, the exact joint-range
check (both sides of a limit), SO(3) helpers against Pinocchio, malformed inputs refused."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import PathError
from torus_bench.paths import so3
from torus_bench.paths.joint import JointPath, check_joint_ranges, extremes
from torus_bench.paths.se3 import ObjectPath

RNG = np.random.default_rng(7)
JOINTS = [f"j{i}" for i in range(1, 4)]


def _off_knots(s_end: float, n: int = 29) -> np.ndarray:
    """Samples away from the integer knots (where the second derivative of a cubic jumps)."""
    s = np.linspace(0.0, s_end, n)[1:-1] + 0.0137
    return s[np.abs(s - np.round(s)) > 1e-3]


def _fd(f, s: np.ndarray, h: float = 1e-5) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(s + h) - f(s - h)) / (2.0 * h)


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_joint_path_derivatives_match_finite_differences(degree: int) -> None:
    path = JointPath(RNG.uniform(-1, 1, size=(7, 3)), degree)
    assert path.s_start == 0.0 and path.s_end == 7 - degree
    s = _off_knots(path.s_end)
    q, q_s, q_ss = path.evaluate(s)
    assert np.abs(_fd(lambda x: path.evaluate(x)[0], s) - q_s).max() < 1e-8
    assert np.abs(_fd(lambda x: path.evaluate(x)[1], s) - q_ss).max() < 1e-6
    # clamped: the curve starts and ends on the first and last control points
    ends = path.evaluate([0.0, path.s_end])[0]
    assert np.allclose(ends, path.control_points[[0, -1]], atol=1e-14)


def test_joint_extremes_are_exact_and_the_range_check_has_both_sides() -> None:
    cp = np.array([[0.0, 0.0, 0.0], [0.9, -0.5, 0.2], [-0.3, 0.8, 0.1], [0.6, 0.2, -0.9],
                   [0.0, 0.1, 0.0]])
    path = JointPath(cp, 3)
    q_min, s_min, q_max, s_max = extremes(path)
    dense = path.evaluate(path.grid(200001))[0]
    assert np.all(q_max >= dense.max(axis=0) - 1e-15) and np.all(q_max - dense.max(axis=0) < 1e-9)
    assert np.all(q_min <= dense.min(axis=0) + 1e-15) and np.all(dense.min(axis=0) - q_min < 1e-9)
    assert np.allclose(path.evaluate(s_max)[0].diagonal(), q_max, atol=1e-14)
    # the curve stays well inside its control points' hull: limits at the extremes +- 1e-6 rad
    margin = 1e-6
    check_joint_ranges(path, q_min - margin, q_max + margin, JOINTS)
    upper = q_max + margin
    upper[1] = q_max[1] - margin
    with pytest.raises(PathError, match="joint j2 leaves its range.*above its upper") as info:
        check_joint_ranges(path, q_min - margin, upper, JOINTS, arm="arm")
    assert info.value.s == pytest.approx(s_max[1]) and info.value.arm == "arm"
    lower = q_min - margin
    lower[2] = q_min[2] + margin
    with pytest.raises(PathError, match="joint j3 .*below its lower") as info:
        check_joint_ranges(path, lower, q_max + margin, JOINTS)
    assert info.value.s == pytest.approx(s_min[2])
    with pytest.raises(PathError, match="3 joint columns, the system 2 joints"):
        check_joint_ranges(path, q_min[:2], q_max[:2], JOINTS[:2])


@pytest.mark.parametrize(("cp", "match"), [
    (np.zeros((3, 7)), "too few control points"),
    (np.zeros(7), "shape"),
    (np.array([[0.0, np.nan]] * 5), "not finite"),
])
def test_joint_path_refuses_bad_control_points(cp: np.ndarray, match: str) -> None:
    with pytest.raises(PathError, match=match):
        JointPath(cp, 3)


def test_so3_helpers_agree_with_pinocchio_also_near_zero() -> None:
    pin = pytest.importorskip("pinocchio")
    for scale in (1e-7, 1e-3, 0.099, 0.101, 1.0, 3.0):  # both sides of the series switch
        r = RNG.normal(size=(6, 3)) * scale
        rot, jl = so3.exp(r), so3.left_jacobian(r)
        for i in range(6):
            assert np.abs(rot[i] - pin.exp3(r[i])).max() < 1e-14
            assert np.abs(jl[i] - pin.Jexp3(-r[i])).max() < 1e-12  # J_l(r) = J_r(-r)
        short = np.linalg.norm(r, axis=1) < np.pi - 0.1  # log answers angles in [0, pi]
        assert np.abs(so3.log(rot)[short] - r[short]).max(initial=0.0) < 1e-9
        assert np.abs(so3.exp(so3.log(rot)) - rot).max() < 1e-12


def _object_path(scale: float) -> ObjectPath:
    p = RNG.uniform(-0.3, 0.3, size=(6, 3))
    r = np.cumsum(RNG.normal(0.0, 0.4, size=(6, 3)), axis=0) * scale
    return ObjectPath(p, r, 3, name="t")


@pytest.mark.parametrize("scale", [1.0, 1e-3, 3.0])  # |r| ~ 1, near 0 (series), up to ~4 rad
def test_se3_derivatives_match_finite_differences(scale: float) -> None:
    path = _object_path(scale)
    s = _off_knots(path.s_end)
    x, h = path.evaluate(s), 1e-5
    up, down = path.evaluate(s + h), path.evaluate(s - h)
    # R_s R^T = [w] (world frame angular velocity per unit s)
    w_mat = (up.R - down.R) / (2 * h) @ np.transpose(x.R, (0, 2, 1))
    w_fd = np.stack([w_mat[:, 2, 1], w_mat[:, 0, 2], w_mat[:, 1, 0]], axis=1)
    assert np.abs(w_fd - x.w).max() < 1e-8
    assert np.abs((up.w - down.w) / (2 * h) - x.w_s).max() < 1e-7
    assert np.abs((up.p - down.p) / (2 * h) - x.p_s).max() < 1e-9
    assert np.abs((up.p_s - down.p_s) / (2 * h) - x.p_ss).max() < 1e-8
    assert np.allclose(x.R, so3.exp(path.rotation_vectors(s)), atol=1e-15)
    if scale >= 1.0:  # a wrong convention is caught by the same comparison: the body frame's w
        body = np.einsum("nji,nj->ni", x.R, x.w)
        assert np.abs(w_fd - body).max() > 1e-2


def test_se3_path_refuses_bad_input() -> None:
    p, r = np.zeros((5, 3)), np.zeros((5, 3))
    with pytest.raises(PathError, match="positions has 5 rows, rotations 4"):
        ObjectPath(p, r[:4])
    with pytest.raises(PathError, match=r"rotations must have shape \(n, 3\)"):
        ObjectPath(p, np.zeros((5, 4)))
    jump = r.copy()
    jump[3] = [0.0, 0.0, 3.2]
    with pytest.raises(PathError, match=r"rotations\[2\] and rotations\[3\] differ by 3.2"):
        ObjectPath(p, jump)
    jump[3] = [0.0, 0.0, 3.1]  # just under pi: a legal (large) step
    ObjectPath(p, jump)
    with pytest.raises(PathError, match="start angles of arm 'left'"):
        ObjectPath(p, r, start={"left": [0.0, float("nan")]})
    with pytest.raises(PathError, match="outside the path's range"):
        ObjectPath(p, r).evaluate([2.5])

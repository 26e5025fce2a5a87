"""IK of the panda-pair along object paths: the joint splines' pose error on samples finer
than the IK's, q_s / q_ss against finite differences of q and against the object's twist,
continuity at the path's knots, the loop closure, one path on every grid, and the refusals
(unreachable, joint limit, singularity margin, a spline too coarse, an open loop)."""

from __future__ import annotations

import numpy as np
import pytest

from torus_bench.errors import PathError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths import system_joints as sj
from torus_bench.paths.ik import IKSettings, arm_path
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.system_joints import (
    JointSamples,
    check_loop_closure,
    loop_closure,
    system_joints,
)

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def pair():  # type: ignore[no-untyped-def]
    return build_spatial_system("panda-pair")


@pytest.fixture(scope="module")
def curve() -> ObjectPath:
    """A curved move with the box turning on two axes, s in [0, 3]."""
    p = [[-0.06, 0.40, 0.45], [-0.03, 0.36, 0.52], [0.0, 0.32, 0.55], [0.04, 0.34, 0.60],
         [0.06, 0.38, 0.58], [0.05, 0.40, 0.52]]
    r = [[0.0, 0.0, 0.0], [0.05, -0.1, 0.1], [0.1, -0.15, 0.15], [0.05, 0.0, 0.1],
         [0.0, 0.1, 0.0], [-0.05, 0.15, -0.1]]
    return ObjectPath(p, r, 3, name="curve")


def _off_knots(path: ObjectPath, n: int = 211) -> np.ndarray:
    s = np.linspace(path.s_start, path.s_end, n)[1:-1] + 1.1e-3
    return s[np.abs(s - np.round(s)) > 1e-3]


def test_pose_error_on_samples_finer_than_the_ik_grid(pair, curve) -> None:  # type: ignore[no-untyped-def]
    s = np.sort(np.random.default_rng(3).uniform(0.0, curve.s_end, 4000))
    x = curve.evaluate(s)
    js = system_joints(curve, pair, s)
    model, data = pair.pin_model, pair.pin_model.createData()
    worst = 0.0
    for arm in pair.arms:
        fid = model.getFrameId(pair.object_frame(arm))
        ap = arm_path(curve, pair, arm)
        assert ap.check_samples == 10 * (ap.dense_samples - 1) + 1
        assert ap.max_position_error_m < 1e-9 and ap.max_rotation_error_rad < 1e-9  # 1000x margin
        for i in range(len(s)):
            pin.framesForwardKinematics(model, data, js.q[i])
            frame = data.oMf[fid]
            worst = max(worst, np.linalg.norm(frame.translation - x.p[i]),
                        np.linalg.norm(pin.log3(x.R[i].T @ frame.rotation)))
    assert worst < 1e-9  # the bound is 1e-6 m / 1e-6 rad


def test_joint_derivatives_are_those_of_q_and_follow_the_object(pair, curve) -> None:  # type: ignore[no-untyped-def]
    s, h = _off_knots(curve), 1e-5
    js, up, down = (system_joints(curve, pair, x) for x in (s, s + h, s - h))
    assert np.abs((up.q - down.q) / (2 * h) - js.q_s).max() < 1e-7
    assert np.abs((up.q_s - down.q_s) / (2 * h) - js.q_ss).max() < 1e-5
    # and they are the IK's derivatives: J q_s = the object's twist, J q_ss + J_s q_s = its
    # acceleration (world-aligned), for every arm
    x = curve.evaluate(s)
    model, data = pair.pin_model, pair.pin_model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for arm in pair.arms:
        fid = model.getFrameId(pair.object_frame(arm))
        for i in range(0, len(s), 7):
            pin.forwardKinematics(model, data, js.q[i], js.q_s[i], js.q_ss[i])
            pin.computeJointJacobians(model, data, js.q[i])
            pin.updateFramePlacements(model, data)
            jac = pin.getFrameJacobian(model, data, fid, lwa)
            assert np.abs(jac @ js.q_s[i] - x.twist()[i]).max() < 1e-6
            acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector
            assert np.abs(acc - x.acceleration()[i]).max() < 1e-4


def test_joint_paths_are_continuous_at_the_knots(pair, curve) -> None:  # type: ignore[no-untyped-def]
    eps = 1e-9
    for knot in (1.0, 2.0):
        before, after = (system_joints(curve, pair, [knot + d]) for d in (-eps, eps))
        # measured ~1e-11 / 1e-9: each piece's spline also fits samples beyond its ends
        assert np.abs(after.q - before.q).max() < 1e-8
        assert np.abs(after.q_s - before.q_s).max() < 1e-8
        assert np.abs(after.q_ss - before.q_ss).max() < 1e-6


def test_the_loop_closes_and_the_check_can_fail(pair, curve, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    closure = check_loop_closure(curve, pair)
    assert closure.max_position_m < 1e-9 and closure.max_rotation_rad < 1e-9
    js = system_joints(curve, pair, curve.grid(50))
    bent = js.q.copy()
    bent[:, pair.arm_joints["right"][3]] += 1e-3  # the right elbow moved: the loop opens
    opened = loop_closure(pair, JointSamples(s=js.s, q=bent, q_s=js.q_s, q_ss=js.q_ss))
    assert opened.max_position_m > 1e-5 and opened.arm_worst == "right"
    monkeypatch.setattr(sj, "CLOSURE_TOL_M", 0.1 * closure.max_position_m)
    monkeypatch.setattr(sj, "CLOSURE_TOL_RAD", 0.1 * closure.max_rotation_rad)
    with pytest.raises(PathError, match="the loop through the object is open"):
        check_loop_closure(curve, pair)


def test_one_joint_path_on_every_grid(pair, curve) -> None:  # type: ignore[no-untyped-def]
    coarse = curve.grid(31)
    fine = np.concatenate([curve.grid(301)[::-1], coarse])
    a, b = system_joints(curve, pair, coarse), system_joints(curve, pair, fine)
    assert np.array_equal(a.q, b.q[-31:]) and np.array_equal(a.q_ss, b.q_ss[-31:])
    assert a.q.shape == (31, pair.nv)
    left = list(pair.arm_joints["left"])
    assert np.array_equal(a.q[:, left], arm_path(curve, pair, "left").evaluate(coarse)[0])


def _line(end: list[float]) -> ObjectPath:
    start = np.array([0.0, 0.36, 0.5])
    f = np.array([0.0, 1 / 9, 1 / 3, 2 / 3, 8 / 9, 1.0])[:, None]
    return ObjectPath(start + f * (np.array(end) - start), np.zeros((6, 3)), 3, name="line")


def test_refusals_name_the_arm_s_and_the_reason(pair, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    far = _line([0.0, 1.5, 0.5])  # 1.5 m in front: beyond the Panda's ~0.85 m reach
    with pytest.raises(PathError, match="left arm, s = .*too close to a singularity") as info:
        arm_path(far, pair, "left")  # the arm stretches out before it cannot follow
    s_stretch = info.value.s
    with pytest.raises(PathError, match="left arm, s = .*unreachable") as info:
        arm_path(far, pair, "left", IKSettings(min_sigma=0.0))
    assert 0.0 < s_stretch < info.value.s < 3.0 and info.value.arm == "left"
    near = _line([0.0, 0.40, 0.55])  # well inside, a short move
    ap = arm_path(near, pair, "left")
    # limits: refused when the arm must stay further inside than it does, passes just below
    ok = IKSettings(limit_margin_rad=0.9 * ap.min_limit_margin_rad)
    arm_path(near, pair, "left", ok)
    with pytest.raises(PathError, match=r"joint left_panda_joint\d reaches its (upper|lower) limit"):
        arm_path(near, pair, "left", IKSettings(limit_margin_rad=1.1 * ap.min_limit_margin_rad))
    # singularity margin: both sides of the measured sigma_min
    arm_path(near, pair, "left", IKSettings(min_sigma=0.9 * ap.min_sigma))
    with pytest.raises(PathError, match="too close to a singularity"):
        arm_path(near, pair, "left", IKSettings(min_sigma=1.1 * ap.min_sigma))
    # a spline through too few samples misses the pose between them (refinement off: one
    # doubling, to 12 samples, fits this short move to 3e-15)
    from torus_bench.paths import ik

    monkeypatch.setattr(ik, "MAX_SAMPLE_FACTOR", 1)
    with pytest.raises(PathError, match="misses the object pose"):
        arm_path(near, pair, "left", IKSettings(samples_per_segment=6, pose_tol_m=1e-13,
                                                  pose_tol_rad=1e-13))
    with pytest.raises(PathError, match="unknown arm 'middle'"):
        arm_path(near, pair, "middle")


def test_start_angles_pick_the_branch_and_bad_ones_are_refused(pair) -> None:  # type: ignore[no-untyped-def]
    auto = _line([0.0, 0.40, 0.55])
    q0 = arm_path(auto, pair, "right").evaluate(0.0)[0][0]
    given = ObjectPath(auto.positions, auto.rotations, 3, start={"right": (q0 + 0.01).tolist()})
    assert np.abs(arm_path(given, pair, "right").evaluate(0.0)[0][0] - q0).max() < 0.05
    short = ObjectPath(auto.positions, auto.rotations, 3, start={"right": [0.0] * 6})
    with pytest.raises(PathError, match=r"right arm, s = 0: \[start\] gives 6 joint angles"):
        arm_path(short, pair, "right")


def test_the_joint_path_is_a_function_of_s_not_of_the_ik_grid(pair, curve) -> None:  # type: ignore[no-untyped-def]
    # the redundancy is resolved by a condition at each s (posture), not by integrating along
    # the samples: a different sample spacing gives the same q(s) up to interpolation error
    s = _off_knots(curve, 97)
    a = arm_path(curve, pair, "right").evaluate(s)
    b = arm_path(curve, pair, "right", IKSettings(samples_per_segment=70)).evaluate(s)
    assert np.abs(a[0] - b[0]).max() < 1e-9 and np.abs(a[2] - b[2]).max() < 1e-5
    # the posture condition itself: no self-motion brings q closer to the start posture
    from torus_bench.paths.ik import _Arm

    arm = _Arm(pair, "right", arm_path(curve, pair, "right").evaluate(0.0)[0][0])  # q_post
    worst = max(np.abs(arm.posture_residual(q)).max() for q in a[0])
    assert worst < 1e-9
    assert np.abs(arm.posture_residual(a[0][0] + 0.01)).max() > 1e-4  # it can fail


def test_a_step_that_jumps_is_halved_then_refused(pair, curve, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from torus_bench.paths import ik

    path = ObjectPath(curve.positions, curve.rotations, 3)  # a new object: no cached IK
    monkeypatch.setattr(ik, "MAX_CORRECTION_RAD", 1e-12)  # every correction "jumps"
    monkeypatch.setattr(ik, "MAX_HALVINGS", 1)
    with pytest.raises(PathError, match=r"left arm, s = 0.005: the IK leaves its branch: .* "
                       r"steps of 0.005 in s"):
        arm_path(path, pair, "left")


def test_a_long_piece_is_sampled_more_densely_until_the_spline_fits(pair, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """One cubic piece taking the box 0.45 m out and back: at 100 IK samples per unit of s the
    quintic spline misses the pose by 2.1e-6 rad (allowed 1e-6), which refused a reachable path
    (and told the user to change a setting no command has); 200 samples fit it to 1e-8."""
    from torus_bench.paths import ik

    def out_and_back() -> ObjectPath:  # a new object each time: no cached IK
        return ObjectPath([[0.0, 0.35, 0.4], [0.0, 0.6, 0.4], [0.0, 1.0, 0.4], [0.0, 0.35, 0.4]],
                          [[0.0, 0.0, 0.0]] * 4, 3, name="out_and_back")

    ap = arm_path(out_and_back(), pair, "left")
    assert ap.dense_samples == 2 * ik.SAMPLES_PER_SEGMENT + 1  # one doubling
    assert ap.max_position_error_m < 1e-7 and ap.max_rotation_error_rad < 1e-7
    monkeypatch.setattr(ik, "MAX_SAMPLE_FACTOR", 1)  # no refinement: the refusal, in words
    with pytest.raises(PathError, match=r"left arm, s = 0.9\d*: the joint spline misses the object "
                       r"pose by 2.\d+e-06 rad \(allowed 1e-06\) even at 100 IK samples"):
        arm_path(out_and_back(), pair, "left")

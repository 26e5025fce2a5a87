"""Batched frame Jacobians (model/frames.py) and batched inverse dynamics (model/dynamics.py
rnea_batch, loop_jacobians) against Pinocchio's per-sample calls."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from torus_bench.model.dynamics import loop_jacobian, loop_jacobians, rnea_batch
from torus_bench.model.frames import RevoluteTree, frame_points_and_jacobians
from torus_bench.model.system import build_system

RF = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _per_sample(model, q: np.ndarray, fids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    pos, jac = [], []
    for qj in q:
        pin.computeJointJacobians(model, data, qj)
        pin.updateFramePlacements(model, data)
        pos.append([data.oMf[f].translation.copy() for f in fids])
        jac.append([pin.getFrameJacobian(model, data, f, RF)[:3].copy() for f in fids])
    return np.array(pos), np.array(jac)


@pytest.mark.parametrize("which", ["pair", "left", "manipulator"])
def test_frame_jacobians_match_pinocchio(which: str) -> None:
    """Positions and linear Jacobians of every frame, 50 random configurations, within 1e-12
    (m, m/rad); the 6-joint 3-D sample manipulator (RX, RY, RZ axes) included."""
    model = (pin.buildSampleModelManipulator() if which == "manipulator"
             else build_system(which, 7.0).pin_model)
    rng = np.random.default_rng(3)
    q = rng.uniform(-3.0, 3.0, size=(50, model.nq))
    fids = list(range(1, len(model.frames)))
    tree = RevoluteTree.of(model)
    pos, jac = frame_points_and_jacobians(model, tree, q, tuple(fids))
    ref_pos, ref_jac = _per_sample(model, q, fids)
    assert np.abs(pos - ref_pos).max() < 1e-12
    assert np.abs(jac - ref_jac).max() < 1e-12


def test_other_joint_types_are_refused() -> None:
    with pytest.raises(NotImplementedError, match="revolute"):
        RevoluteTree.of(pin.buildSampleModelHumanoidRandom())


def test_loop_jacobians_match_the_per_sample_ones() -> None:
    pair = build_system("pair", 5.0)
    q = np.random.default_rng(1).uniform(-2.0, 2.0, size=(20, pair.nv))
    ref = np.stack([loop_jacobian(pair, qj) for qj in q])
    assert np.abs(loop_jacobians(pair, q) - ref).max() < 1e-12


def test_rnea_batch_matches_rnea_and_follows_the_payload() -> None:
    """rneaInParallel on a pool of model copies: the system at another payload has its own
    pool, or the batch would use the old bar (the second comparison catches that)."""
    pair = build_system("pair", 5.0)
    rng = np.random.default_rng(2)
    q, v, a = (rng.normal(size=(30, pair.nv)) for _ in range(3))

    def ref() -> np.ndarray:
        return np.stack([pin.rnea(pair.pin_model, pair.pin_data, *x) for x in zip(q, v, a, strict=True)])

    before = rnea_batch(pair, q, v, a)
    assert np.abs(before - ref()).max() < 1e-10
    pair = pair.with_payload(80.0)
    after = rnea_batch(pair, q, v, a)
    assert np.abs(after - ref()).max() < 1e-10
    assert np.abs(after - before).max() > 1.0  # 75 kg more on the bar changes the torques

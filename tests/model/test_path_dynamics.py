"""The compiled path coefficients (model/path_dynamics.py: a = M q_s, b = M q_ss + C q_s, c = g
in one RNEA pass; planning.problem.path_coefficients) against Pinocchio's three rnea
(planning.problem.rhs_terms)."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from torus_bench.model.path_dynamics import RevoluteDynamics, revolute_dynamics
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system import build_system
from torus_bench.planning.problem import path_coefficients, rhs_terms


def _value(model) -> SimpleNamespace:  # noqa: ANN001 (pinocchio.Model)
    """What path_coefficients and rnea_batch read of a system: its model and per-thread scratch."""
    return SimpleNamespace(pin_model=model, scratch=threading.local())


def _samples(nv: int, seed: int, n: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q, q_s, q_ss = (rng.uniform(-3.0, 3.0, size=(n, nv)) for _ in range(3))
    return q, q_s, q_ss


def _close(new: np.ndarray, ref: np.ndarray) -> bool:
    """Within 1e-12 of the largest magnitude of each coefficient column (a, b, c)."""
    scale = np.abs(ref).max(axis=(0, 1))
    return bool(np.all(np.abs(new - ref).max(axis=(0, 1)) <= 1e-12 * scale))


@pytest.mark.parametrize("which", ["panda", "pair", "manipulator"])
def test_matches_pinocchio(which: str) -> None:
    """The Panda (RZ joints, a 3-kg box in the hand), the planar pair (a tree of two branches,
    unaligned axes) and Pinocchio's 3-D sample manipulator (RX, RY, RZ), random states."""
    if which == "panda":
        system = build_spatial_system("panda", 3.0)
    elif which == "pair":
        system = build_system("pair", 7.0)
    else:
        system = _value(pin.buildSampleModelManipulator())
    assert revolute_dynamics(system) is not None
    q, q_s, q_ss = _samples(system.pin_model.nv, 4)
    ref = rhs_terms(system, q, q_s, q_ss)
    new = path_coefficients(system, q, q_s, q_ss)
    assert new.shape == ref.shape
    assert _close(new, ref)


def test_armature_enters_a_and_b() -> None:
    """Rotor inertia (Pinocchio adds armature * qdd): set on a copy, matched; and a model
    without it is off by about the armature, which this comparison sees."""
    model = pin.buildSampleModelManipulator()
    model.armature = np.linspace(0.5, 1.0, model.nv)
    q, q_s, q_ss = _samples(model.nv, 5)
    ref = rhs_terms(_value(model), q, q_s, q_ss)
    assert _close(path_coefficients(_value(model), q, q_s, q_ss), ref)
    plain = RevoluteDynamics.of(pin.buildSampleModelManipulator()).coefficients(q, q_s, q_ss)
    assert not _close(plain, ref)


def test_another_payload_is_seen() -> None:
    """Each system value has its own constants (per-thread scratch): the Panda's coefficients
    at 0 kg do not pass for those at 3 kg (the comparison can fail)."""
    light, heavy = build_spatial_system("panda", 0.0), build_spatial_system("panda", 3.0)
    q, q_s, q_ss = _samples(light.nv, 6)
    assert _close(path_coefficients(light, q, q_s, q_ss), rhs_terms(light, q, q_s, q_ss))
    assert not _close(path_coefficients(light, q, q_s, q_ss), rhs_terms(heavy, q, q_s, q_ss))


def _slider_arm() -> pin.Model:
    """A prismatic joint carrying two revolute ones (nq = nv = 3)."""
    model = pin.Model()
    parent = 0
    for name, joint in (("slide", pin.JointModelPZ()), ("shoulder", pin.JointModelRY()),
                        ("elbow", pin.JointModelRY())):
        parent = model.addJoint(parent, joint, pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.3])), name)
        model.appendBodyToJoint(parent, pin.Inertia(1.5, np.array([0.2, 0.0, 0.0]), np.diag([0.1, 0.2, 0.3])),
                                pin.SE3.Identity())
    return model


def test_other_joints_use_pinocchio() -> None:
    """A model with a joint that is not revolute (a slider) has no compiled constants and gets
    Pinocchio's rnea, exactly; the compiled pass refuses it."""
    system = _value(_slider_arm())
    assert revolute_dynamics(system) is None
    with pytest.raises(NotImplementedError, match="revolute"):
        RevoluteDynamics.of(system.pin_model)
    q, q_s, q_ss = _samples(3, 7)
    ref = rhs_terms(system, q, q_s, q_ss)
    assert np.abs(ref[:, 0, 2]).max() > 1.0  # the slider carries the weight
    assert np.array_equal(path_coefficients(system, q, q_s, q_ss), ref)

"""Every model folder is complete, loads in both engines, steps cleanly; errors are typed."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import pair_configuration

from torus_bench.errors import LimitError, ModelError, PayloadError, TorusBenchError, UnknownChoiceError
from torus_bench.model.system import MODEL_FOLDERS, SYSTEMS, System, build_system
from torus_bench.resources import mjcf_dir

FOLDERS = sorted(p for p in mjcf_dir().iterdir() if p.is_dir())
# the contact replay's model is MuJoCo only (tests/test_contact.py loads and steps it)
SYSTEM_FOLDERS = [p for p in FOLDERS if p.name in MODEL_FOLDERS.values()]


def test_every_system_has_a_folder_and_every_folder_a_system() -> None:
    """... or is the contact replay's model (MuJoCo only, torus_bench.sim.contact)."""
    from torus_bench.sim.contact import MODEL_FOLDER as CONTACT_FOLDER

    assert sorted([*(MODEL_FOLDERS[s] for s in SYSTEMS), CONTACT_FOLDER]) == [p.name for p in FOLDERS]
    assert (mjcf_dir() / "README.md").is_file()


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_folder_has_mjcf_scene_and_readme(folder: Path) -> None:
    for name in (f"{folder.name}.xml", "scene.xml", "README.md"):
        assert (folder / name).is_file(), f"{folder.name}/{name} missing"
    # scene.xml only adds the world around the model (menagerie layout)
    assert f'<include file="{folder.name}.xml"/>' in (folder / "scene.xml").read_text()


@pytest.mark.parametrize("folder", SYSTEM_FOLDERS, ids=lambda p: p.name)
def test_model_loads_in_both_engines_and_steps_without_warnings(folder: Path) -> None:
    """MuJoCo from scene.xml, Pinocchio from the model xml: same dofs; 1000 steps (1 s) of the
    unpowered model falling under gravity from a bent pose raise no d.warning."""
    m = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    d = mujoco.MjData(m)
    model = pin.buildModelFromMJCF(str(folder / f"{folder.name}.xml"))
    assert model.nv == m.nv
    assert tuple(model.names[1:]) == tuple(m.joint(i).name for i in range(m.njnt))
    if folder.name == "pair":  # start closed: bar level at (0, 0.6) m
        d.qpos[:] = pair_configuration((0.0, 0.6, 0.0))
    else:
        d.qpos[:] = [0.6, 0.9, -0.4]
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.all(np.isfinite(d.qpos))
    assert m.body("bar").mass > 0  # MuJoCo needs every moving body massive


@pytest.mark.parametrize("name", SYSTEMS)
def test_build_system_matches_models(name: str) -> None:
    system = build_system(name, payload=3.0)
    assert system.payload == 3.0
    assert system.B.shape == (system.nv, system.n_actuators)
    assert system.nv == (5 if name == "pair" else 3)


# --- typed errors ------------------------------------------------------------------------------
def test_unknown_system_names_the_choices() -> None:
    with pytest.raises(UnknownChoiceError) as info:
        build_system("lft")
    message = str(info.value)
    assert "'lft'" in message
    for choice in SYSTEMS:
        assert choice in message
    assert info.value.choices == SYSTEMS
    assert isinstance(info.value, TorusBenchError)


@pytest.mark.parametrize("payload", [-1.0, -1e-12, math.nan, math.inf, -math.inf, "heavy"])
def test_bad_payload_is_a_payload_error(payload: object) -> None:
    with pytest.raises(PayloadError):
        build_system("left", payload=payload)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def left() -> System:
    return build_system("left", payload=5.0)


@pytest.mark.parametrize("payload", [-0.5, math.nan, math.inf])
def test_bad_payload_for_a_new_value_keeps_the_old_one(left: System, payload: float) -> None:
    with pytest.raises(PayloadError):
        left.with_payload(payload)
    assert left.payload == 5.0
    assert left.mj_model.body("bar").mass[0] == 5.0


def test_missing_root_is_a_model_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TORUS_BENCH_ROOT", str(tmp_path))
    with pytest.raises(ModelError, match="TORUS_BENCH_ROOT"):
        build_system("pair")


def test_missing_model_file_is_a_model_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "robots" / "mjcf" / "pair").mkdir(parents=True)
    monkeypatch.setenv("TORUS_BENCH_ROOT", str(tmp_path))
    with pytest.raises(ModelError, match="pair.xml"):
        build_system("pair")


def test_broken_model_file_is_a_model_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "robots" / "mjcf" / "left_arm"
    folder.mkdir(parents=True)
    (folder / "left_arm.xml").write_text("<mujoco><worldbody><body></mujoco>")
    (folder / "scene.xml").write_text('<mujoco><include file="left_arm.xml"/></mujoco>')
    monkeypatch.setenv("TORUS_BENCH_ROOT", str(tmp_path))
    with pytest.raises(ModelError, match="cannot load"):
        build_system("left")


@pytest.mark.parametrize("limits", [[452.0, 226.0], [452.0, 226.0, 67.8, 1.0]])
def test_wrong_number_of_torque_limits(limits: list[float]) -> None:
    with pytest.raises(LimitError, match="3 motors"):
        build_system("left", torque_limits=limits)


def test_wrong_number_of_torque_limits_for_a_new_value(left: System) -> None:
    with pytest.raises(LimitError, match="3 motors"):
        left.with_torque_limits([1.0] * 6)
    with pytest.raises(LimitError):
        left.with_torque_limits([452.0, -226.0, 67.8])
    np.testing.assert_array_equal(left.torque_limits, [452.0, 226.0, 67.8])

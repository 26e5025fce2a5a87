"""`torus-bench models`: the numbers read back from the models are the paper's table."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from torus_bench.cli.main import main

# The paper's Sec. 7 table (the one place they are typed: to check the models against them).
PAPER = {"K": (0.6136, 29.5), "L": (0.5128, 6.81)}  # (length [m], mass [kg])
BAR_LENGTH = 0.7620  # [m]
MOTORS = {"theta": 452.0, "phi": 226.0, "psi": 67.8}  # [N m], symmetric
BASE_X = {"left": -0.25, "right": 0.25}  # [m]: 0.5 m apart
TEN_LB = 4.5359237  # [kg]


@pytest.fixture(scope="module")
def table() -> dict:
    result = subprocess.run([sys.executable, "-m", "torus_bench.cli.main", "models", "--json"],
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def test_json_has_every_system(table: dict) -> None:
    assert [m["system"] for m in table["models"]] == ["left", "right", "pair"]
    assert [sorted(m["arms"]) for m in table["models"]] == [["left"], ["right"], ["left", "right"]]


def test_numbers_are_the_papers(table: dict) -> None:
    """Read-back values equal the paper's to 1e-9 (m, kg, N m)."""
    for model in table["models"]:
        for arm, a in model["arms"].items():
            for link, (length, mass) in PAPER.items():
                assert a[link]["length_m"] == pytest.approx(length, abs=1e-9)
                assert a[link]["mass_kg"] == pytest.approx(mass, abs=1e-9)
                # uniform slender rod: m l^2 / 12 about the joint axis
                assert a[link]["inertia_kg_m2"] == pytest.approx(mass * length**2 / 12, rel=1e-9)
            for joint, limit in MOTORS.items():
                assert a["motors"][joint]["max_n_m"] == pytest.approx(limit, abs=1e-9)
                assert a["motors"][joint]["min_n_m"] == pytest.approx(-limit, abs=1e-9)
            assert a["base_xz_m"] == pytest.approx([BASE_X[arm], 0.0], abs=1e-12)
        assert model["bar"]["length_m"] == pytest.approx(BAR_LENGTH, abs=1e-9)
        assert model["bar"]["default_payload_kg"] == pytest.approx(TEN_LB, abs=1e-9)
        assert model["bar"]["default_payload_lb"] == pytest.approx(10.0, abs=1e-9)
        assert model["gravity_m_s2"] == pytest.approx(9.81, abs=1e-12)
    pair = table["models"][2]
    assert pair["base_spacing_m"] == pytest.approx(0.5, abs=1e-12)
    assert table["models"][0]["base_spacing_m"] is None


def test_readable_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    rows = [line.split() for line in lines if line.split()[:1] in (["left"], ["right"], ["pair"])]
    arm_rows = [r for r in rows if r[1] in ("left", "right")]
    assert len(arm_rows) == 4
    for r in arm_rows:
        assert [float(x) for x in r[3:7]] == [0.6136, 29.5, 0.5128, 6.81]
        assert " ".join(r[7:]) == "-452..452 / -226..226 / -67.8..67.8"
    assert "base spacing 0.5000 m" in out
    assert out.count("length 0.7620 m") == 3


def test_json_via_main(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["models", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["models"]) == 3


def test_urdf_systems_are_listed_with_their_limits(table: dict) -> None:
    """The system files' arms, read back from the built models: the Panda's URDF limits and
    Franka's published acceleration limits (robots/systems/panda.toml)."""
    systems = {m["system"]: m for m in table["urdf_systems"]}
    assert {"panda", "panda-pair"} <= set(systems)
    arm = systems["panda"]["arms"]["arm"]
    assert arm["effort_n_m"] == [87.0] * 4 + [12.0] * 3
    assert arm["velocity_rad_s"] == [2.175] * 4 + [2.61] * 3
    assert arm["acceleration_rad_s2"] == [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
    assert sorted(systems["panda-pair"]["arms"]) == ["left", "right"]

"""Sweeps on the URDF systems (issue 22, item 7): a spec with systems = ["panda", "panda-pair"]
gives the rows of direct plan_spatial / max_spatial_payload calls, on a one-worker cluster on
loopback; its path files pair with the systems of their kind; `[random]` paths are drawn per
system; what a spatial spec cannot take is one line with file:line [key]."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from torus_bench.errors import SweepSpecError  # noqa: E402
from torus_bench.model.spatial import build_spatial_system  # noqa: E402
from torus_bench.paths.spatial_files import load_spatial_path, parse_spatial_path  # noqa: E402
from torus_bench.paths.spatial_random import random_object_path  # noqa: E402
from torus_bench.planning.spatial import plan_spatial  # noqa: E402
from torus_bench.report.sweep import write_spatial_paths  # noqa: E402
from torus_bench.resources import repo_root  # noqa: E402
from torus_bench.studies.spatial import max_spatial_payload  # noqa: E402
from torus_bench.studies.sweep import load_spec, open_client, run_sweep, run_task  # noqa: E402

N = 60
SPATIAL = repo_root() / "validation" / "paths" / "spatial"
LIFT, REACH = SPATIAL / "lift.toml", SPATIAL / "panda_reach.toml"
CASE3 = repo_root() / "validation" / "paths" / "case3.toml"


def _spec(folder: Path, body: str) -> Path:
    spec = folder / "spec.toml"
    spec.write_text(textwrap.dedent(body))
    return spec


@pytest.fixture(scope="module")
def plan_rows(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    """Two tasks (the pair on lift, one Panda on panda_reach, each at 1 kg) on one worker."""
    folder = tmp_path_factory.mktemp("spatial-sweep")
    spec = load_spec(_spec(folder, f"""\
        name = "spatial"
        study = "plan"
        systems = ["panda", "panda-pair"]
        paths = ["{LIFT}", "{REACH}"]
        payloads = [1.0]
        gridpoints = {N}
        """))
    tasks = spec.tasks()
    assert [(t.path_name, t.system) for t in tasks] == [("lift", "panda-pair"),
                                                       ("panda_reach", "panda")]
    rows: list[dict] = []
    with open_client(workers=1) as client:
        run = run_sweep(tasks, client, on_row=rows.append)
    assert run.done == 2 and run.failed == 0
    return sorted(rows, key=lambda r: r["system"])


def test_plan_rows_equal_direct_plans(plan_rows: list[dict]) -> None:
    for row, (name, file) in zip(plan_rows, (("panda", REACH), ("panda-pair", LIFT)), strict=True):
        system = build_spatial_system(name, 1.0)
        direct = plan_spatial(system, load_spatial_path(file, system), gridpoints=N)
        assert row["status"] == "ok" and row["feasible"] and row["error"] is None, row
        # the same numbers: BLAS on one thread in the worker (the nanny) and here may differ in
        # the last bits of a sum, far below 1e-9 s
        assert row["duration"] == pytest.approx(direct.duration, rel=1e-9, abs=0.0)
        assert row["system"] == name and row["payload"] == 1.0 and row["gridpoints"] == N


def test_max_payload_row_equals_the_direct_search(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, f"""\
        name = "spatial-max"
        study = "max_payload"
        systems = ["panda"]
        paths = ["{REACH}"]
        gridpoints = {N}
        tol_kg = 0.5
        """))
    (task,) = spec.tasks()
    row = run_task(task)
    system = build_spatial_system("panda")
    direct = max_spatial_payload(system, load_spatial_path(REACH, system), gridpoints=N,
                                 tol_kg=0.5)
    assert row["status"] == "ok" and row["feasible"], row
    assert row["max_payload"] == direct.max_payload > 0
    assert row["limiting_bounds"] == list(direct.limiting_bounds) and row["limiting_bounds"]
    assert row["limiting_s"] == direct.limiting_s


def test_random_paths_are_drawn_per_system_and_written(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, f"""\
        name = "spatial-random"
        study = "plan"
        systems = ["panda-pair"]
        payloads = [0.5, 1.0]
        gridpoints = {N}
        [random]
        count = 1
        seed = 3
        """))
    assert spec.task_count == 2
    drawn = spec.generated_spatial_paths()
    files = write_spatial_paths(drawn, tmp_path / "out")
    tasks = spec.tasks((), files)
    assert len(tasks) == 2 and {t.payload for t in tasks} == {0.5, 1.0}
    # the written file reads back to the path random_object_path draws for that seed
    back = parse_spatial_path(Path(files[0][0]).read_text(), file=files[0][0])
    ref = random_object_path(3, build_spatial_system("panda-pair"))
    assert (back.positions == ref.positions).all() and (back.rotations == ref.rotations).all()
    assert tasks[0].path_name == "random-se3-3" and tasks[0].system == "panda-pair"
    assert len({t.task_id for t in tasks}) == 2


BAD_SPATIAL_SPECS = [
    ('name = "a"\nstudy = "plan"\nsystems = ["pair", "panda-pair"]\npaths = ["lift.toml"]\n'
     'payloads = [1.0]\n', ":3 [systems]: systems mixes the planar systems"),
    ('name = "a"\nstudy = "compare"\nsystems = ["panda-pair"]\npaths = ["lift.toml"]\n'
     'payloads = [1.0]\n', ":2 [study]: study compare runs on the planar systems"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\npaths = ["lift.toml"]\n'
     'force_limits = [200.0]\n', ":5 [force_limits]: force_limits is for the planar systems"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\npaths = ["case3.toml"]\n',
     ":4 [paths]: paths: " + "{case3} is a planar path file"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\npaths = ["reach.toml"]\n',
     ":4 [paths]: paths: no system in systems plans these paths"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pear"]\npaths = ["lift.toml"]\n',
     ":3 [systems]: unknown system 'panda-pear'; choose one of: left, right, pair, panda"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["nothere.toml"]\npaths = ["lift.toml"]\n',
     ":3 [systems]: system 'nothere.toml'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["case3.toml"]\n'
     '[random]\ncount = 2\n', "[random]: [random] draws paths for URDF systems"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\n[random]\ncount = 0\n',
     ":5 [random.count]: count must be"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\n[random]\ncount = 1\n'
     'seeds = 2\n', "[random.seeds]: unknown key 'seeds'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["panda-pair"]\n',
     "a sweep needs paths = [...] or a [random] table"),
]


@pytest.mark.parametrize("text, message", BAD_SPATIAL_SPECS)
def test_bad_spatial_spec_is_one_typed_error(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "lift.toml").write_text(LIFT.read_text())
    (tmp_path / "reach.toml").write_text(REACH.read_text())
    (tmp_path / "case3.toml").write_text(CASE3.read_text())
    spec = _spec(tmp_path, text)
    with pytest.raises(SweepSpecError) as exc:
        load_spec(spec)
    text = str(exc.value)
    assert str(spec) in text and message.format(case3=tmp_path / "case3.toml") in text, text
    assert "\n" not in text

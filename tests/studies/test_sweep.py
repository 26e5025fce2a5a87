"""Sweeps on Dask: the spec's checks, rows equal to single runs, resume, faults (a failing task,
a run killed half-way, a worker killed mid-task). Clusters on 127.0.0.1 only, shut down after."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from torus_bench.cli.main import main  # noqa: E402
from torus_bench.errors import LimitError, SweepSpecError  # noqa: E402
from torus_bench.report.sweep import read_results  # noqa: E402
from torus_bench.resources import repo_root  # noqa: E402
from torus_bench.studies.sweep import (  # noqa: E402
    RESULT_COLUMNS,
    load_spec,
    open_client,
    run_sweep,
    run_task,
)

N, TOL = 60, 0.05
CASE3 = repo_root() / "validation" / "paths" / "case3.toml"
UNREACHABLE = textwrap.dedent("""\
    name = "too_high"
    control_points = [[0.0, 2.0, 0.0], [0.0, 2.1, 0.0], [0.0, 2.2, 0.0], [0.0, 2.3, 0.0]]
    """)


def write_spec(folder: Path, body: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "paths").mkdir(exist_ok=True)
    (folder / "paths" / "too_high.toml").write_text(UNREACHABLE)
    (folder / "paths" / "broken.toml").write_text('name = "broken"\ncontrol_points = [[0.0, 0.6]]\n')
    spec = folder / "spec.toml"
    spec.write_text(textwrap.dedent(body))
    return spec


MAX_PAYLOAD_SPEC = f"""\
    name = "small"
    study = "max_payload"
    paths = ["paths/*.toml"]
    systems = ["left", "pair"]
    force_limits = [200.0]
    gridpoints = {N}
    tol_kg = {TOL}

    [lines]
    x = [-0.1, 0.1, 2]
    z = [0.6, 0.6, 1]
    directions = [0.0, 90.0]
    angle_unit = "deg"
    length = 0.15
    """


@pytest.fixture(scope="module")
def cluster():
    """An existing cluster (2 worker processes on loopback), as --scheduler sees one."""
    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                     dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    yield c
    c.close()


@pytest.fixture(scope="module")
def swept(cluster, tmp_path_factory: pytest.TempPathFactory) -> dict:
    folder = tmp_path_factory.mktemp("sweep")
    spec = write_spec(folder, MAX_PAYLOAD_SPEC)
    out = folder / "out"
    argv = ["sweep", str(spec), "--out", str(out), "--scheduler", cluster.scheduler_address,
            "--json", "--quiet"]
    proc = _cli(argv)
    assert proc[0] == 0, proc
    return {"spec": spec, "out": out, "summary": json.loads(proc[1]), "argv": argv,
            "rows": read_results(out / "results.parquet")}


# A Dask worker runs BLAS on one thread (the nanny sets OMP_NUM_THREADS=1); so does a single run
# here, so both compute the same numbers to the last bit (with a multi-threaded BLAS a duration
# at a payload's feasibility threshold can move by ~1e-8 s).
ONE_THREAD = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _cli(argv: list[str]) -> tuple[int, str, str]:
    """The CLI in a subprocess (exit status, stdout, stderr): what a user runs."""
    p = subprocess.run([sys.executable, "-m", "torus_bench", *argv], capture_output=True, text=True,
                       timeout=300, env=ONE_THREAD)
    return p.returncode, p.stdout, p.stderr


# --- the spec -----------------------------------------------------------------------------------

def test_spec_tasks_and_ids(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, MAX_PAYLOAD_SPEC))
    files = [tmp_path / f"{p.name}.toml" for p in spec.generated_paths()]
    for p, f in zip(spec.generated_paths(), files, strict=True):
        f.write_text(__import__("torus_bench.paths.files", fromlist=["x"]).path_to_toml(p))
    tasks = spec.tasks(files)
    # (2 files + 4 lines) x (left, pair, pair F<=200)
    assert len(tasks) == 6 * 3
    assert len({t.task_id for t in tasks}) == len(tasks)
    assert {(t.system, t.force_limit) for t in tasks} == {("left", None), ("pair", None), ("pair", 200.0)}
    # the id follows the settings and the path's text, nothing else
    again = load_spec(tmp_path / "spec.toml").tasks(files)
    assert [t.task_id for t in again] == [t.task_id for t in tasks]
    (tmp_path / "spec.toml").write_text(MAX_PAYLOAD_SPEC.replace(f"gridpoints = {N}", "gridpoints = 61")
                                        .replace("\n    ", "\n").lstrip())
    changed = load_spec(tmp_path / "spec.toml").tasks(files)
    assert not {t.task_id for t in changed} & {t.task_id for t in tasks}


BAD_SPECS = [
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["p.toml"]\ncolour = 1\n',
     ":5 [colour]: unknown key 'colour'"),
    ('name = "a"\nstudy = "fly"\nsystems = ["left"]\n', ":2 [study]: unknown study 'fly'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["lft"]\n', ":3 [systems]: unknown system 'lft'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["nope/*.toml"]\n',
     ":4 [paths]: paths: 'nope/*.toml' matches no file"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\n', "needs paths = [...] or a [lines]"),
    ('name = "a"\nstudy = "plan"\nsystems = ["left"]\npaths = ["p.toml"]\n', "study plan needs payloads"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["p.toml"]\npayloads = [1.0]\n',
     ":5 [payloads]: payloads are for study plan"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\nforce_limits = [200.0]\npaths = ["p.toml"]\n',
     ':4 [force_limits]: force_limits bound the pair'),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\ngridpoints = 2\npaths = ["p.toml"]\n',
     ":4 [gridpoints]: gridpoints must be >= 3"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\n[lines]\nx = [0.5, 0.1, 3]\nz = [0.6, 0.6, 1]\n'
     'directions = [0.0]\nlength = 0.1\n', ":5 [lines.x]: x: range needs min < max"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\n[lines]\nx = [0.0, 0.1, 0]\nz = [0.6, 0.6, 1]\n'
     'directions = [0.0]\nlength = 0.1\n', "[lines.x]: x: range count must be an integer >= 1"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\n[lines]\nx = [0.0, 0.1, 2]\nz = [0.6, 0.6, 1]\n'
     'directions = [0.0]\nlength = -0.1\nwidth = 2\n', "[lines.width]: unknown key 'width'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"\n', "malformed TOML"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\ngrip = ["cone"]\n',
     ":5 [grip]: grip models bound the force-limited pair rows: add force_limits"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'grip = ["world", "glue"]\n', ":6 [grip]: unknown grip model 'glue'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'grip = ["cone"]\n', ":6 [grip]: grip model 'cone' needs friction"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'friction = [0.5]\n', ":6 [friction]: friction is for the 'cone' grip model"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'grip = ["cone"]\nfriction = [0.0]\n', ":7 [friction]: friction must hold numbers > 0"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'grip = ["bar"]\ngrip_reserve = 0.1\n', ":7 [grip_reserve]: grip_reserve is for the 'cone' grip model"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\nforce_limits = [200.0]\n'
     'grip = ["cone"]\nfriction = [0.5]\ngrip_reserve = 1.5\n',
     ":8 [grip_reserve]: grip reserve must be a fraction in [0, 1)"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["pair"]\npaths = ["p.toml"]\n[limits]\nspeed = 1.0\n',
     ":6 [limits.speed]: unknown key 'speed'"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left", "pair"]\npaths = ["p.toml"]\n[limits]\n'
     'joint_velocity_rad_s = [1.0, 2.0, 3.0]\n', ":5 [limits]: joint velocity limit: 3 values for 6"),
    ('name = "a"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["p.toml"]\n[limits]\n'
     'start_speed = -1.0\n', ":6 [limits.start_speed]: start_speed must be a finite number >= 0"),
]


@pytest.mark.parametrize("text, message", BAD_SPECS)
def test_bad_spec_is_a_typed_error_with_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "p.toml").write_text(CASE3.read_text())
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    with pytest.raises(SweepSpecError) as exc:
        load_spec(spec)
    assert str(spec) in str(exc.value) and message in str(exc.value)


def test_bad_spec_in_the_cli_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(BAD_SPECS[0][0])
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key 'colour'" in err[0]
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 1
    assert "no such file" in capsys.readouterr().err


def test_no_scheduler_there_is_bad_input() -> None:
    with pytest.raises(LimitError, match="cannot connect"):
        with open_client(scheduler="tcp://127.0.0.1:9", timeout=2):
            pass
    with pytest.raises(LimitError, match="workers must be"):
        with open_client(workers=0):
            pass


# --- a sweep's rows -------------------------------------------------------------------------------

def test_every_task_is_a_row(swept: dict) -> None:
    rows, summary = swept["rows"], swept["summary"]
    assert summary["tasks"] == 18 and summary["done"] == 18 and summary["skipped"] == 0
    for key in ("tasks", "done", "skipped", "failed", "elapsed", "out"):
        assert key in summary
    assert len(rows) == 18 and len({r["task_id"] for r in rows}) == 18
    assert set(RESULT_COLUMNS) <= set(rows[0])
    assert {r["force_limit"] for r in rows} == {None, 200.0}
    assert all(r["study"] == "max_payload" and r["gridpoints"] == N for r in rows)
    assert all(Path(r["path_file"]).is_file() for r in rows)  # every row can be re-run alone
    versions = json.loads(rows[0]["versions"])
    assert versions["torus_bench"] and versions["numpy"]
    meta = json.loads((swept["out"] / "sweep.json").read_text())
    assert meta["spec"]["gridpoints"] == N and meta["versions"]["pinocchio"]
    assert (swept["out"] / "map.png").stat().st_size > 1000


def test_a_failing_task_is_an_error_row(swept: dict) -> None:
    bad = [r for r in swept["rows"] if r["path_name"] == "too_high"]
    assert len(bad) == 3 and swept["summary"]["failed"] == 6
    for r in bad:
        assert r["status"] == "error" and r["error_type"] == "PathCheckError"
        assert "out of reach" in r["error"] and r["max_payload"] is None
    broken = [r for r in swept["rows"] if r["path_name"] == "broken"]  # named by its file's stem
    assert len(broken) == 3 and all(r["status"] == "error" and r["error_type"] == "PathFileError"
                                    and "control_points[0]" in r["error"] for r in broken)
    good = [r for r in swept["rows"] if r["path_name"] not in ("too_high", "broken")]
    assert all(r["status"] == "ok" and r["feasible"] and r["max_payload"] > 0 for r in good)
    assert all(r["error"] is None for r in good)


@pytest.mark.parametrize("pick", [0, 5])
def test_rows_equal_single_runs(swept: dict, pick: int) -> None:
    good = [r for r in swept["rows"] if r["status"] == "ok"]
    row = good[pick % len(good)] if pick == 0 else next(r for r in good if r["force_limit"])
    argv = ["payload", row["path_file"], "--system", row["system"], "--gridpoints", str(N),
            "--tol", str(TOL), "--json", "--quiet"]
    if row["force_limit"] is not None:
        argv += ["--force-limit", str(row["force_limit"])]
    rc, out, err = _cli(argv)
    assert rc == 0, err
    single = json.loads(out)
    assert row["max_payload"] == pytest.approx(single["max_payload"], abs=0.01)
    assert row["duration"] == pytest.approx(single["duration_at_max"], abs=1e-9)
    assert row["limiting_bounds"] == single["limiting_bounds"]


def test_map_figure_reads_at_a_glance(swept: dict, tmp_path: Path) -> None:
    """The sweep's map.png, drawn again from its rows as the sweep draws it: every panel titled,
    axes with units, the shoulders and the cells without an answer in a legend; the single arm
    (one value on every cell of this grid) without a colour bar, its value in the title."""
    from torus_bench.report.figure_check import figure_problems, saved_figures
    from torus_bench.report.sweep import NO_ANSWER, SHOULDER, write_line_map

    with saved_figures() as figs:
        assert write_line_map(swept["rows"], tmp_path) is not None
    fig = figs["map.png"]
    assert not figure_problems(fig), figure_problems(fig)
    left = [ax for ax in fig.axes if ax.get_title().startswith("left,")]
    assert left and all("constant" in ax.get_title() and ax.images[0].colorbar is None for ax in left)
    labels = {t.get_text() for t in fig.legends[0].get_texts()}
    assert SHOULDER in labels, labels
    if any(r["status"] != "ok" for r in swept["rows"] if r.get("line_x") is not None):
        assert NO_ANSWER in labels, labels


def test_resume_runs_nothing_again(swept: dict) -> None:
    rows_dir = swept["out"] / "rows"
    stamps = {f.name: f.stat().st_mtime_ns for f in rows_dir.glob("*.json")}
    rc, out, err = _cli(swept["argv"])
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["skipped"] == 18 and summary["done"] == 0
    assert {f.name: f.stat().st_mtime_ns for f in rows_dir.glob("*.json")} == stamps
    assert len(read_results(swept["out"] / "results.parquet")) == 18


def test_plan_and_compare_rows_equal_single_plans(cluster, tmp_path: Path) -> None:
    spec = write_spec(tmp_path, f"""\
        name = "plans"
        study = "compare"
        paths = ["{CASE3}", "paths/too_high.toml"]
        systems = ["right"]
        payloads = [5.0, 30.0]
        planners = ["ra", "ni"]
        gridpoints = {N}
        """)
    tasks = load_spec(spec).tasks()
    assert len(tasks) == 2 * 2 * 2
    rows: list[dict] = []
    from distributed import Client

    with Client(cluster.scheduler_address, timeout=60) as client:
        run = run_sweep(tasks, client, on_row=rows.append)
    assert run.done == 8 and run.failed == 4
    ok = [r for r in rows if r["path_name"] == "case3"]
    assert {(r["payload"], r["feasible"]) for r in ok} == {(5.0, True), (30.0, False)}
    heavy = [r for r in ok if not r["feasible"]]
    assert all(r["limiting_bounds"] and r["limiting_s"] is not None for r in heavy)
    for r in (x for x in ok if x["feasible"]):
        rc, out, err = _cli(["plan", str(CASE3), "--system", "right", "--payload", str(r["payload"]),
                             "--planner", r["planner"], "--gridpoints", str(N), "--json"])
        assert rc == 0, err
        assert r["duration"] == pytest.approx(json.loads(out)["duration"], abs=1e-9)


GRIP_SPEC = f"""\
    name = "grips"
    study = "max_payload"
    paths = ["{CASE3}"]
    systems = ["pair"]
    force_limits = [200.0]
    grip = ["world", "bar", "cone"]
    friction = [0.5, 1.0]
    gridpoints = {N}
    tol_kg = {TOL}
    """


def test_spec_grips_frictions_limits_and_ids(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, GRIP_SPEC))
    tasks = spec.tasks()
    assert [(t.force_limit, t.grip, t.friction) for t in tasks] == [
        (None, None, None), (200.0, "world", None), (200.0, "bar", None), (200.0, "cone", 0.5),
        (200.0, "cone", 1.0)]
    assert len({t.task_id for t in tasks}) == 5
    # the default grip and no limits keep the ids a spec without these keys had
    text = GRIP_SPEC.replace('    grip = ["world", "bar", "cone"]\n', "")
    text = text.replace("    friction = [0.5, 1.0]\n", "")
    plain = load_spec(write_spec(tmp_path / "plain", text)).tasks()
    assert [t.task_id for t in plain] == [t.task_id for t in tasks[:2]]
    text = GRIP_SPEC + "\n    [limits]\n    joint_velocity_rad_s = 3.0\n    start_speed = 0.5\n"
    limited = load_spec(write_spec(tmp_path / "lim", text)).tasks()
    assert all(t.limits is not None and t.limits.joint_velocity == 3.0 for t in limited)
    assert not {t.task_id for t in limited} & {t.task_id for t in tasks}
    assert load_spec(tmp_path / "lim" / "spec.toml").as_dict()["limits"]["start_speed"] == 0.5


def test_grip_reserve_rows_and_ids(tmp_path: Path) -> None:
    """A spec's grip_reserve goes to its cone rows only (the world and bar rows keep their ids),
    changes the cone rows' ids, and the row is the single run's (`payload --grip-reserve`)."""
    base = load_spec(write_spec(tmp_path / "base", GRIP_SPEC.replace("[0.5, 1.0]", "[0.5]"))).tasks()
    kept = load_spec(write_spec(tmp_path / "kept", GRIP_SPEC.replace("[0.5, 1.0]", "[0.5]")
                                + "    grip_reserve = 0.1\n")).tasks()
    assert [t.grip_reserve for t in kept] == [None, None, None, 0.1]
    assert [t.task_id for t in kept[:3]] == [t.task_id for t in base[:3]]
    assert kept[3].task_id != base[3].task_id
    row = run_task(kept[3])
    assert row["status"] == "ok" and row["grip_reserve"] == 0.1, row
    rc, out, err = _cli(["payload", str(CASE3), "--system", "pair", "--force-limit", "200",
                         "--grip", "cone", "--friction", "0.5", "--grip-reserve", "0.1",
                         "--gridpoints", str(N), "--tol", str(TOL), "--json", "--quiet"])
    assert rc == 0, err
    single = json.loads(out)
    assert single["grip_reserve"] == 0.1
    assert row["max_payload"] == pytest.approx(single["max_payload"], abs=0.01)
    assert row["max_payload"] < run_task(base[3])["max_payload"]


def test_grip_and_limit_rows_equal_single_runs(cluster, tmp_path: Path) -> None:
    spec = write_spec(tmp_path, GRIP_SPEC.replace("[0.5, 1.0]", "[0.5]"))
    plans = write_spec(tmp_path / "plans", f"""\
        name = "plans"
        study = "plan"
        paths = ["{CASE3}"]
        systems = ["pair"]
        force_limits = [200.0]
        grip = ["bar"]
        payloads = [5.0]
        gridpoints = {N}

        [limits]
        joint_velocity_rad_s = 3.0
        start_speed = 0.5
        """)
    tasks = load_spec(spec).tasks()[2:] + load_spec(plans).tasks()[1:]  # bar, cone; the bar plan
    rows: list[dict] = []
    from distributed import Client

    with Client(cluster.scheduler_address, timeout=60) as client:
        run_sweep(tasks, client, on_row=rows.append)
    by = {(r["study"], r["grip"]): r for r in rows}
    assert set(by) == {("max_payload", "bar"), ("max_payload", "cone"), ("plan", "bar")}
    assert all(r["status"] == "ok" and r["feasible"] for r in rows)
    for grip, extra in (("bar", []), ("cone", ["--friction", "0.5"])):
        row = by["max_payload", grip]
        assert row["friction"] == (0.5 if grip == "cone" else None) and row["limits"] is None
        rc, out, err = _cli(["payload", str(CASE3), "--system", "pair", "--force-limit", "200",
                             "--grip", grip, *extra, "--gridpoints", str(N), "--tol", str(TOL),
                             "--json", "--quiet"])
        assert rc == 0, err
        single = json.loads(out)
        assert row["max_payload"] == pytest.approx(single["max_payload"], abs=0.01)
        assert row["duration"] == pytest.approx(single["duration_at_max"], abs=1e-9)
    row = by["plan", "bar"]
    assert json.loads(row["limits"])["joint_velocity"] == 3.0
    rc, out, err = _cli(["plan", str(CASE3), "--system", "pair", "--payload", "5", "--force-limit", "200",
                         "--grip", "bar", "--joint-velocity-limit", "3", "--start-speed", "0.5",
                         "--gridpoints", str(N), "--json"])
    assert rc == 0, err
    assert row["duration"] == pytest.approx(json.loads(out)["duration"], abs=1e-9)
    # the parquet columns
    from torus_bench.report.sweep import write_parquet

    write_parquet(rows, tmp_path / "r.parquet")
    back = {(r["study"], r["grip"]): r for r in read_results(tmp_path / "r.parquet")}
    assert back["max_payload", "cone"]["friction"] == 0.5
    assert json.loads(back["plan", "bar"]["limits"])["start_speed"] == 0.5


# --- faults ---------------------------------------------------------------------------------------

def _rows_written(out: Path) -> list[Path]:
    """The row files a run has finished: not the hidden temp file of a row being written (a
    SIGKILL can leave one behind; pathlib's "*" matches hidden names)."""
    return [f for f in (out / "rows").glob("*.json") if not f.name.startswith(".")]


def test_killed_run_resumes_with_every_row_once(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, MAX_PAYLOAD_SPEC.replace('paths = ["paths/*.toml"]\n    ', ""))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "torus_bench", "sweep", str(spec), "--out", str(out),
            "--workers", "1", "--quiet", "--json"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while len(_rows_written(out)) < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no rows written"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its cluster and its worker at once
        proc.communicate()
    done_before = len(_rows_written(out))
    assert 3 <= done_before < 12, "the run was not killed half-way"
    # the killed run's results.parquet (when it got to write one) is whole, never half-written
    if (out / "results.parquet").exists():
        partial = read_results(out / "results.parquet")
        assert len(partial) <= done_before and len({r["task_id"] for r in partial}) == len(partial)
    rc, stdout, err = _cli(argv[3:])
    assert rc == 0, err
    summary = json.loads(stdout)
    assert summary["tasks"] == 12 and summary["skipped"] == done_before
    assert summary["done"] == 12 - done_before
    rows = read_results(out / "results.parquet")
    assert sorted(r["task_id"] for r in rows) == sorted({r["task_id"] for r in rows})
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)


def test_a_killed_worker_does_not_lose_its_task(tmp_path: Path) -> None:
    """Kill the worker process that runs a task: the scheduler runs it again on the other
    worker, and the row equals the row of the same task run in this process."""
    from distributed import Client, LocalCluster

    spec = write_spec(tmp_path, MAX_PAYLOAD_SPEC.replace('paths = ["paths/*.toml"]\n    ', "")
                      .replace(f"gridpoints = {N}", "gridpoints = 150"))
    from torus_bench.report.sweep import write_generated_paths

    s = load_spec(spec)
    task = next(t for t in s.tasks(write_generated_paths(s.generated_paths(), tmp_path / "o"))
                if t.system == "pair" and t.force_limit and t.line.direction > 0)
    loopback = {"dashboard_address": "127.0.0.1:0"}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, scheduler_kwargs=loopback) as cluster, \
            Client(cluster, timeout=60) as client:
        pids_before = client.run(os.getpid)
        fut = client.submit(run_task, task, key="sweep-task-victim", pure=False)
        deadline = time.monotonic() + 60
        victim = None
        while victim is None:
            assert time.monotonic() < deadline, "the task never started"
            victim = next((w for w, keys in client.processing().items() if "sweep-task-victim" in keys),
                          None)
            time.sleep(0.05)
        time.sleep(0.3)  # into the task (it takes seconds)
        assert not fut.done()
        os.kill(pids_before[victim], signal.SIGKILL)
        row = fut.result(timeout=120)
        assert row["status"] == "ok", row
        assert not row["worker"].endswith(f":{pids_before[victim]}")  # finished by another process
        pids_after = client.run(os.getpid)
        assert pids_before[victim] not in pids_after.values()  # the victim really died
    local = run_task(task)
    assert row["max_payload"] == local["max_payload"]
    # the duration at a maximum payload is ill-conditioned (the motion nearly stalls): last-bit
    # differences between processes (BLAS threads, alignment) move it by up to ~1e-6 relative
    assert row["duration"] == pytest.approx(local["duration"], rel=1e-5)


def test_a_glob_beside_the_spec_skips_the_spec(tmp_path: Path) -> None:
    """paths = ["*.toml"] in a folder that holds the spec too: the spec is no path file (it was
    read as one: 'missing required key'); named explicitly it still is an error."""
    case1 = (repo_root() / "validation" / "paths" / "case1.toml").read_text()
    (tmp_path / "a.toml").write_text(case1)
    spec = tmp_path / "spec.toml"
    spec.write_text('name = "g"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["*.toml"]\n')
    assert load_spec(spec).path_files == (str(tmp_path / "a.toml"),)
    spec.write_text('name = "g"\nstudy = "max_payload"\nsystems = ["left"]\npaths = ["spec.toml"]\n')
    assert str(spec) in load_spec(spec).path_files  # explicit: the task reports what is wrong

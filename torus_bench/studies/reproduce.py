"""The paper's results with our planners (Larochelle & McCarthy 1991, Sec. 7): maximum payloads
of each arm alone and of the pair (with and without the +-200 N grip-force bound) on cases 1-3,
the durations at those payloads, the pair/single ratios, and case 1's path optimisation at the
pair's maximum payload; each maximal motion replayed in MuJoCo (torus_bench.studies.validate).

`reproduce()` computes (no files); `write_report()` writes report.md, results.json and the
figures. The paths are the reconstructed ones of the `paper` suite (validation/suites).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from torus_bench.studies.optimize import METHODS, OptimizeResult, Replan
from torus_bench.studies.payload import PayloadResult, Progress, kg_to_lb

# Rows of the table, in order: (key, system, uses the suite's force limit)
ROWS: tuple[tuple[str, str, bool], ...] = (
    ("left", "left", False), ("right", "right", False),
    ("pair_force_limited", "pair", True), ("pair", "pair", False),
)
PAPER_FORCE_LIMIT_N = 200.0
# The paper's elapsed times at the maximum payloads (Figs. 5-7, case 1 only) [s]
PAPER_DURATIONS_S: Mapping[tuple[str, str], float] = MappingProxyType(
    {("case1", "left"): 4.90, ("case1", "right"): 2.51, ("case1", "pair"): 1.93})
PAPER_OPTIMISATION_PERCENT = 18.0  # case 1, pair at 218 lb


@dataclass(frozen=True)
class Settings:
    planner: str = "ra"
    gridpoints: int = 300
    tol_kg: float = 0.01
    optimise_planner: str | None = None  # default: toppra when installed
    optimise_budget: int = 300
    compare_methods: bool = True
    validate: bool = True
    force_limit_n: float = PAPER_FORCE_LIMIT_N
    cases: tuple[str, ...] = ("case1", "case2", "case3")

    @staticmethod
    def quick() -> Settings:
        """Coarse and short, for tests: N = 40, 0.05 kg, 12 optimiser calls, no MuJoCo."""
        return Settings(gridpoints=40, tol_kg=0.05, optimise_budget=12, compare_methods=False,
                        validate=False)

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Validation:
    """MuJoCo verdict of one maximal motion (torus_bench.studies.validate): PASS / FAIL / ERROR."""

    verdict: str
    failed: tuple[str, ...]
    detail: str = ""
    metrics: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Row:
    case: str
    key: str  # left, right, pair_force_limited, pair
    result: PayloadResult
    paper_lb: float | None
    paper_duration_s: float | None
    validation: Validation | None

    def as_dict(self) -> dict[str, object]:
        v = self.validation
        return {"case": self.case, "key": self.key, **self.result.as_dict(),
                "paper_max_payload_lb": self.paper_lb, "paper_duration_s": self.paper_duration_s,
                "mujoco": None if v is None else {"verdict": v.verdict, "failed": list(v.failed),
                                                   "detail": v.detail, "metrics": dict(v.metrics)}}


@dataclass(frozen=True)
class Optimisation:
    """Case 1's path optimisation for the pair at its maximum payload."""

    best: OptimizeResult
    replans: tuple[Replan, ...]
    methods: Mapping[str, OptimizeResult]  # every method compared (same budget), incl. best's

    def as_dict(self) -> dict[str, object]:
        return {**self.best.as_dict(), "replans": [r.as_dict() for r in self.replans],
                "paper_reduction_percent": PAPER_OPTIMISATION_PERCENT,
                "methods": {m: {"duration": r.duration, "reduction_percent": r.reduction_percent,
                                "evaluations": r.evaluations, "rejected": r.rejected,
                                "elapsed": r.elapsed, "message": r.message}
                            for m, r in self.methods.items()}}


@dataclass(frozen=True)
class Reproduction:
    settings: Settings
    rows: tuple[Row, ...]
    optimisation: Optimisation | None
    timings: Mapping[str, float]
    versions: Mapping[str, str]

    def row(self, case: str, key: str) -> Row | None:
        return next((r for r in self.rows if r.case == case and r.key == key), None)

    def ratio(self, case: str, key: str) -> tuple[float | None, float | None]:
        """(ours, paper): the pair's maximum payload over the stronger single arm's."""
        pair = self.row(case, key)
        singles = [r for r in (self.row(case, "left"), self.row(case, "right")) if r is not None]
        if pair is None or not singles:
            return None, None
        ours = pair.result.max_payload / max(r.result.max_payload for r in singles)
        paper_single = [r.paper_lb for r in singles if r.paper_lb]
        paper = (pair.paper_lb / max(paper_single)) if pair.paper_lb and paper_single else None
        return ours, paper

    def as_dict(self) -> dict[str, object]:
        ratios = {}
        for case in self.settings.cases:
            for key in ("pair_force_limited", "pair"):
                ours, paper = self.ratio(case, key)
                if ours is not None:
                    ratios[f"{case}.{key}"] = {"ours": ours, "paper": paper}
        return {"settings": self.settings.as_dict(), "rows": [r.as_dict() for r in self.rows],
                "ratios": ratios,
                "optimisation": None if self.optimisation is None else self.optimisation.as_dict(),
                "timings": dict(self.timings), "versions": dict(self.versions)}


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {}
    for pkg in ("torus-bench", "pin", "proxsuite", "mujoco", "scipy", "numpy", "toppra"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            continue
    return out


def _validate(case: str, suite_case: object, system: str, payload: float,
              force_limit: float | None, settings: Settings) -> Validation:
    """Replay the maximal motion in MuJoCo with the `paper` validation profile (our grid)."""
    from torus_bench.studies.validate import RunSpec, load_profile, validate_case

    profile = replace(load_profile("paper"), planner=settings.planner,
                      gridpoints=settings.gridpoints)
    res = validate_case(RunSpec(case, system, payload, force_limit), suite_case,  # type: ignore[arg-type]
                        profile)
    summary = res.summary()
    metrics = {k: summary[k] for k in ("joint_error_max_rad", "position_error_max_m",
                                      "torque_excess_max_nm", "grip_force_error_max_n")}
    return Validation(res.verdict, tuple(res.failed_checks()), res.error or "", metrics)


def reproduce(settings: Settings | None = None, *, progress: Progress | None = None
              ) -> Reproduction:
    """Run every maximum-payload search of the table, the MuJoCo checks and the optimisation."""
    from torus_bench.model.system import build_system
    from torus_bench.studies.optimize import compare_methods, optimize_path, replan
    from torus_bench.studies.payload import max_payload
    from torus_bench.paths.suite import load_suite

    settings = settings or Settings()
    say = progress or (lambda _msg: None)
    suite = load_suite("paper")
    systems = {name: build_system(name) for name in ("left", "right", "pair")}
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    rows: list[Row] = []
    for case_name in settings.cases:
        case = suite.case(case_name)
        path = case.load_path()
        for key, system, limited in ROWS:
            force = settings.force_limit_n if limited else None
            say(f"{case_name} {key}: maximum payload (planner {settings.planner}, "
                f"N = {settings.gridpoints})")
            t0 = time.perf_counter()
            res = max_payload(systems[system], path, force, planner=settings.planner,
                              gridpoints=settings.gridpoints, tol_kg=settings.tol_kg,
                              progress=progress)
            timings[f"{case_name}.{key}.payload_s"] = time.perf_counter() - t0
            say(f"  -> {res.max_payload:.2f} kg ({res.max_payload_lb:.1f} lb), "
                f"{res.duration_at_max:.3f} s at the maximum; {res.evaluations} calls, "
                f"{res.search_time:.1f} s")
            validation = None
            if settings.validate:
                say(f"  MuJoCo replay at {res.max_payload:.2f} kg ...")
                t0 = time.perf_counter()
                validation = _validate(case_name, case, system, res.max_payload, force, settings)
                timings[f"{case_name}.{key}.mujoco_s"] = time.perf_counter() - t0
                say(f"  -> {validation.verdict}"
                    + (f" ({', '.join(validation.failed)})" if validation.failed else ""))
            paper_key = key
            rows.append(Row(case_name, key, res, case.paper_max_payload_lb.get(paper_key),
                            PAPER_DURATIONS_S.get((case_name, key)), validation))

    optimisation = None
    pair_row = next((r for r in rows if r.case == "case1" and r.key == "pair"), None)
    if pair_row is not None and settings.optimise_budget > 0:
        path = suite.case("case1").load_path()
        payload = pair_row.result.max_payload
        kwargs = dict(planner=settings.optimise_planner, gridpoints=settings.gridpoints,
                      budget=settings.optimise_budget)
        t0 = time.perf_counter()
        if settings.compare_methods:
            say(f"case1 pair: path optimisation at {payload:.2f} kg, methods {', '.join(METHODS)}"
                f" ({settings.optimise_budget} planner calls each)")
            methods = compare_methods(systems["pair"], path, payload, progress=progress,
                                      **kwargs)  # type: ignore[arg-type]
        else:
            say(f"case1 pair: path optimisation at {payload:.2f} kg (nelder-mead, "
                f"{settings.optimise_budget} planner calls)")
            methods = {"nelder-mead": optimize_path(systems["pair"], path, payload,
                                                    method="nelder-mead", progress=progress,
                                                    **kwargs)}  # type: ignore[arg-type]
        timings["optimisation_s"] = time.perf_counter() - t0
        best = min(methods.values(), key=lambda r: r.duration)
        replans = [replan(best, system=systems["pair"])]
        if best.planner != "ra":
            replans.append(replan(best, planner="ra", system=systems["pair"]))
        optimisation = Optimisation(best, tuple(replans), MappingProxyType(dict(methods)))
        say(f"  -> {best.initial_duration:.4f} s -> {best.duration:.4f} s "
            f"(-{best.reduction_percent:.1f}%, {best.method}); re-planned "
            + ", ".join(f"{r.planner} {r.duration:.4f} s" for r in replans))
    timings["total_s"] = time.perf_counter() - t_start
    return Reproduction(settings, tuple(rows), optimisation, MappingProxyType(timings),
                        MappingProxyType(_versions()))


# --- report -------------------------------------------------------------------------------

REPORT_FILES: dict[str, str] = {
    "report_md": "report.md", "results_json": "results.json", "paths_png": "case1_optimised.png",
    "payloads_png": "max_payloads.png", "path_toml": "case1_optimised.toml",
}
KEY_LABELS: Mapping[str, str] = MappingProxyType({
    "left": "left arm", "right": "right arm", "pair_force_limited": "pair, grip ±200 N",
    "pair": "pair, unbounded"})


def _fmt(v: float | None, spec: str, empty: str = "-") -> str:
    return empty if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def report_markdown(rep: Reproduction, files: Mapping[str, str] | None = None) -> str:
    s = rep.settings
    lines = [
        "# The paper's results, reproduced",
        "",
        f"Larochelle & McCarthy (1991), Sec. 7, on our reconstructed paths (`validation/paths`). "
        f"Planner `{s.planner}`, N = {s.gridpoints} grid points, payload bisection to "
        f"{s.tol_kg:g} kg on the planner's feasibility verdict; run time "
        f"{rep.timings.get('total_s', math.nan):.0f} s. Why the absolute numbers differ from the "
        "paper's: `docs/results.md` in the repository.",
        "",
        "## Maximum payloads",
        "",
        "| case | system | max payload [kg] | [lb] | paper [lb] | duration at max [s] | paper [s] "
        "| stuck above at s* | static min [kg] (s) | calls | MuJoCo |",
        "|---|---|---:|---:|---:|---:|---:|---|---|---:|---|",
    ]
    for r in rep.rows:
        res = r.result
        mj = "not run" if r.validation is None else r.validation.verdict + (
            f" ({', '.join(r.validation.failed)})" if r.validation.failed else "")
        bounds = ", ".join(b.replace(" torque", "") for b in res.limiting_bounds)
        lines.append(
            f"| {r.case} | {KEY_LABELS[r.key]} | {res.max_payload:.2f} | {res.max_payload_lb:.1f} "
            f"| {_fmt(r.paper_lb, 'g')} | {res.duration_at_max:.3f} | {_fmt(r.paper_duration_s, '.2f')} "
            f"| {res.limiting_s:.3f} ({bounds}) | {res.static_capacity_kg:.2f} "
            f"({res.static_capacity_s:.2f}) | {res.evaluations} | {mj} |")
    lines += ["", "## Cooperation: pair / single arm", "",
              "The pair's maximum payload over the stronger single arm's, on the same path.", "",
              "| case | pair | ours | paper |", "|---|---|---:|---:|"]
    for case in s.cases:
        for key in ("pair_force_limited", "pair"):
            ours, paper = rep.ratio(case, key)
            if ours is not None:
                lines.append(f"| {case} | {KEY_LABELS[key]} | {ours:.2f} | {_fmt(paper, '.2f')} |")
    opt = rep.optimisation
    if opt is not None:
        b = opt.best
        lines += ["", "## Case 1: path optimisation at the pair's maximum payload", "",
                  f"Pair at {b.payload:.2f} kg ({kg_to_lb(b.payload):.1f} lb), interior control "
                  f"points free, end poses fixed; planner `{b.planner}` in the loop, N = "
                  f"{b.gridpoints}, {s.optimise_budget} planner calls per method.", "",
                  "| method | duration [s] | reduction | calls (rejected) | time [s] |",
                  "|---|---:|---:|---:|---:|"]
        for m, r in opt.methods.items():
            lines.append(f"| {m} | {r.duration:.4f} | {r.reduction_percent:.1f}% | "
                         f"{r.evaluations} ({r.rejected}) | {r.elapsed:.1f} |")
        lines += ["", f"Initial {b.initial_duration:.4f} s, optimised {b.duration:.4f} s: "
                  f"**-{b.reduction_percent:.1f}%** (paper: -{PAPER_OPTIMISATION_PERCENT:g}%). "
                  "The optimised path file re-plans to "
                  + ", ".join(f"{r.duration:.6f} s ({r.planner}, fine-grid max ratio "
                              f"{r.max_ratio:.4f})" for r in opt.replans) + "."]
    if files:
        lines += ["", "## Figures", ""]
        if "paths_png" in files:
            lines.append(f"![case 1: initial and optimised path]({_name(files['paths_png'])})")
        if "payloads_png" in files:
            lines.append(f"![maximum payloads]({_name(files['payloads_png'])})")
        for k, v in files.items():
            if k.startswith("phase_"):
                lines.append(f"![{k}]({_name(v)})")
        if "path_toml" in files:
            lines += ["", f"Optimised path file: `{_name(files['path_toml'])}` "
                      "(`torus-bench plan` accepts it)."]
    lines += ["", "Versions: " + ", ".join(f"{k} {v}" for k, v in rep.versions.items()), ""]
    return "\n".join(lines)


def _name(file: str) -> str:
    from pathlib import Path

    return Path(file).name


def write_report(rep: Reproduction, out: str, *, phase_planes: bool = True) -> dict[str, str]:
    """Write report.md, results.json, the figures and the optimised path file into `out`."""
    import json
    from pathlib import Path

    from torus_bench.report.files import write_text_atomic
    from torus_bench.cli.plan import json_safe
    from torus_bench.errors import OutputError
    from torus_bench.report.path_writer import write_path_file
    from torus_bench.report.study_figures import save_path_comparison, save_payload_bars

    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {folder}: {exc.strerror or exc}") from None
    files: dict[str, str] = {}
    cases = rep.settings.cases
    keys = tuple(k for k, _, _ in ROWS)
    ours = {(r.case, r.key): r.result.max_payload_lb for r in rep.rows}
    paper = {(r.case, r.key): float(r.paper_lb) for r in rep.rows if r.paper_lb}
    files["payloads_png"] = str(folder / REPORT_FILES["payloads_png"])
    save_payload_bars(cases, keys, ours, paper, files["payloads_png"])
    if rep.optimisation is not None:
        b = rep.optimisation.best
        files["paths_png"] = str(folder / REPORT_FILES["paths_png"])
        save_path_comparison(b.initial_path, b.path, files["paths_png"],
                             title=f"case 1, pair at {b.payload:.1f} kg: {b.initial_duration:.3f} s"
                                   f" -> {b.duration:.3f} s (-{b.reduction_percent:.1f}%), like the "
                                   "paper's Fig. 8")
        files["path_toml"] = str(folder / REPORT_FILES["path_toml"])
        write_path_file(b.path, files["path_toml"],
                        comment=f"Case 1 optimised for the pair at {b.payload:.2f} kg by "
                                f"torus-bench reproduce: {b.initial_duration:.6f} s -> "
                                f"{b.duration:.6f} s ({b.planner}, N = {b.gridpoints}).")
    files["results_json"] = str(folder / REPORT_FILES["results_json"])
    files["report_md"] = str(folder / REPORT_FILES["report_md"])

    def write_texts() -> None:
        write_text_atomic(files["results_json"], json.dumps(
            json_safe({**rep.as_dict(), "files": files}), indent=2, allow_nan=False) + "\n")
        write_text_atomic(files["report_md"], report_markdown(rep, files))

    write_texts()  # the numbers first: re-planning for the figures below must not lose them
    if phase_planes:
        files.update(_phase_planes(rep, folder))
        write_texts()
    return files


def _phase_planes(rep: Reproduction, folder: object) -> dict[str, str]:
    """The paper's Figs. 5-7: case 1's maximal motions in the phase plane (left, right, pair)."""
    from pathlib import Path

    from torus_bench.model.system import build_system
    from torus_bench.planning.solve import plan
    from torus_bench.report.figures import save_phase_plane
    from torus_bench.paths.suite import load_suite

    if "case1" not in rep.settings.cases:
        return {}
    path = load_suite("paper").case("case1").load_path()
    out: dict[str, str] = {}
    for key in ("left", "right", "pair"):
        row = rep.row("case1", key)
        if row is None:
            continue
        system = build_system(row.result.system, row.result.max_payload)
        traj = plan(system, path, planner=rep.settings.planner, gridpoints=rep.settings.gridpoints)
        file = str(Path(str(folder)) / f"case1_{key}_phase_plane.png")
        save_phase_plane(traj, file)
        out[f"phase_{key}"] = file
    return out

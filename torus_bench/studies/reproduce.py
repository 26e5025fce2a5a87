"""The paper's results with our planners (Larochelle & McCarthy 1991, Sec. 7): maximum payloads
of each arm alone and of the pair (with and without the +-200 N grip-force bound) on cases 1-3,
the durations at those payloads, the pair/single ratios, and case 1's path optimisation at the
pair's maximum payload; each maximal motion replayed in MuJoCo (torus_bench.studies.validate).

`reproduce()` computes (no files); torus_bench.report.reproduce writes report.md,
results.json and the figures. The paths are the reconstructed ones of the `paper` suite (validation/suites).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import TYPE_CHECKING

from torus_bench.model.system import build_system
from torus_bench.paths.suite import load_suite
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.pipeline import plan
from torus_bench.progress import Progress
from torus_bench.provenance import versions
from torus_bench.studies.optimize import (
    METHODS,
    OptimizeResult,
    Replan,
    compare_methods,
    optimize_path,
    replan,
)
from torus_bench.studies.payload import PayloadResult, SearchSettings, max_payload
from torus_bench.studies.validate import RunSpec, load_profile, validate_case

if TYPE_CHECKING:
    from torus_bench.planning.trajectory import Trajectory

# Rows of the table, in order: (key, system, uses the suite's force limit)
ROWS: tuple[tuple[str, str, bool], ...] = (
    ("left", "left", False), ("right", "right", False),
    ("pair_force_limited", "pair", True), ("pair", "pair", False),
)
PAPER_FORCE_LIMIT_N = 200.0
LB_KG = 0.45359237  # [kg/lb]
# The paper's elapsed times at the maximum payloads (Figs. 5-7, case 1 only) [s]
PAPER_DURATIONS_S: Mapping[tuple[str, str], float] = MappingProxyType(
    {("case1", "left"): 4.90, ("case1", "right"): 2.51, ("case1", "pair"): 1.93})
PAPER_OPTIMISATION_PERCENT = 18.0  # case 1, pair at 218 lb
TYPICAL_FRICTION = 0.5  # a typical dry pad-on-metal coefficient
FRICTION_BRACKET = (0.01, 2.0)  # where the friction that gives the paper's 20 lb is sought
FRICTION_TOL = 1e-3  # [-] width of the final friction bracket


@dataclass(frozen=True)
class Settings:
    planner: str = "ra"
    gridpoints: int = 300
    tol_kg: float = 0.01
    optimise_planner: str | None = None  # default: studies.optimize.DEFAULT_PLANNER (ra)
    optimise_budget: int = 300
    compare_methods: bool = True
    validate: bool = True
    force_limit_n: float = PAPER_FORCE_LIMIT_N
    cases: tuple[str, ...] = ("case1", "case2", "case3")
    grip_readings: bool = True  # case 1's pair under the world, bar and cone grips
    typical_friction: float = TYPICAL_FRICTION
    friction_tol: float = FRICTION_TOL
    # the reading a contact replay holds: the typical mu with this grip reserve (docs/results.md)
    held_grip_reserve: float = 0.1

    @staticmethod
    def quick() -> Settings:
        """Coarse and short, for tests: N = 40, 0.05 kg, 12 optimiser calls, no MuJoCo,
        friction to 0.05."""
        return Settings(gridpoints=40, tol_kg=0.05, optimise_budget=12, compare_methods=False,
                        validate=False, friction_tol=0.05)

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
class GripReading:
    """Case 1's pair maximum under one reading of the paper's +-200 N grip bound."""

    label: str  # world, bar, cone (mu fitted to the paper), cone (typical mu), cone held
    grip: str
    friction: float | None
    result: PayloadResult
    note: str = ""

    def as_dict(self) -> dict[str, object]:
        return {"label": self.label, "grip": self.grip, "friction": self.friction,
                "note": self.note, **self.result.as_dict()}


def friction_for_payload(system: object, path: object, target_kg: float, force_limit: float, *,
                         settings: object, bracket: tuple[float, float] = FRICTION_BRACKET,
                         tol: float = FRICTION_TOL) -> tuple[float, PayloadResult]:
    """The smallest friction coefficient (to `tol`) whose cone grip carries `target_kg` on
    `path` (the maximum payload grows with mu), and the payload search at it."""
    def search(mu: float) -> PayloadResult:
        bounds = Bounds.for_system(system, force_limit, grip="cone", friction=mu)  # type: ignore[arg-type]
        return max_payload(system, path, bounds, settings=settings)  # type: ignore[arg-type]

    lo, hi = bracket
    at_hi = search(hi)
    if at_hi.max_payload < target_kg:
        return hi, at_hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        res = search(mid)
        if res.max_payload >= target_kg:
            hi, at_hi = mid, res
        else:
            lo = mid
    return hi, at_hi


def grip_readings(settings: Settings, system: object, path: object, paper_kg: float | None,
                  say: object = None) -> tuple[GripReading, ...]:
    """Case 1's pair maximum with the paper's +-200 N read as world components, bar-frame
    components and a squeeze limit with friction (the mu that gives the paper's 20 lb, and
    `typical_friction`, also with the grip reserve `held_grip_reserve`)."""
    F = settings.force_limit_n
    common = dict(planner=settings.planner, gridpoints=settings.gridpoints, tol_kg=settings.tol_kg)
    out = []
    for grip in ("world", "bar"):
        res = max_payload(system, path, Bounds.for_system(system, F, grip=grip),  # type: ignore[arg-type]
                          **common)
        out.append(GripReading(grip, grip, None, res))
    if paper_kg is not None:
        mu, res = friction_for_payload(system, path, paper_kg, F, tol=settings.friction_tol,
                                       settings=SearchSettings(**common))  # type: ignore[arg-type]
        out.append(GripReading("cone, paper's payload", "cone", mu, res,
                               note=f"smallest mu (to {settings.friction_tol:g}) carrying "
                                    f"{paper_kg:.3f} kg"))
    mu = settings.typical_friction
    res = max_payload(system, path, Bounds.for_system(system, F, grip="cone", friction=mu),  # type: ignore[arg-type]
                      **common)
    out.append(GripReading("cone, typical mu", "cone", mu, res))
    reserve = settings.held_grip_reserve
    res = max_payload(system, path, Bounds.for_system(system, F, grip="cone", friction=mu,  # type: ignore[arg-type]
                                                      grip_reserve=reserve), **common)
    out.append(GripReading("cone, typical mu, grip reserve", "cone", mu, res,
                           note=f"reserve {reserve:g} of the friction and tipping capacity: "
                                "the plans a contact replay holds without slip"))
    if callable(say):
        for r in out:
            say(f"  grip {r.label}: mu {r.friction}, {r.result.max_payload:.2f} kg "
                f"({r.result.max_payload_lb:.1f} lb)")
    return tuple(out)


@dataclass(frozen=True)
class Reproduction:
    settings: Settings
    rows: tuple[Row, ...]
    optimisation: Optimisation | None
    timings: Mapping[str, float]
    versions: Mapping[str, str | None]
    # case 1's maximal motions (left, right, pair) for the paper's Figs. 5-7; not in as_dict
    phase_planes: Mapping[str, Trajectory] = field(default_factory=dict, repr=False)
    grips: tuple[GripReading, ...] = ()  # case 1's pair under each grip reading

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
                "grip_readings": [g.as_dict() for g in self.grips],
                "timings": dict(self.timings), "versions": dict(self.versions)}


def _validate(case: str, suite_case: object, system: str, payload: float,
              force_limit: float | None, settings: Settings) -> Validation:
    """Replay the maximal motion in MuJoCo with the `paper` validation profile (our grid)."""
    profile = replace(load_profile("paper"), planner=settings.planner,
                      gridpoints=settings.gridpoints)
    res = validate_case(RunSpec(case, system, payload, force_limit), suite_case,  # type: ignore[arg-type]
                        profile)
    summary = res.summary()
    metrics = {k: summary[k] for k in ("joint_error_max_rad", "position_error_max_m",
                                      "torque_excess_max_nm", "grip_force_error_max_n")}
    return Validation(res.verdict, tuple(res.failed_checks()), res.error or "", metrics)


def reproduce(settings: Settings | None = None, *, progress: Progress | None = None,
              phase_planes: bool = False) -> Reproduction:
    """Run every maximum-payload search of the table, the MuJoCo checks and the optimisation;
    with `phase_planes`, also plan case 1's maximal motions again for the phase-plane figures."""
    settings = settings or Settings()
    def say(message: str) -> None:
        if progress is not None:
            progress(0, None, message)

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
            res = max_payload(systems[system], path, Bounds.for_system(systems[system], force),
                              planner=settings.planner,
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

    grips: tuple[GripReading, ...] = ()
    if settings.grip_readings and "case1" in settings.cases:
        case = suite.case("case1")
        paper_lb = case.paper_max_payload_lb.get("pair_force_limited")
        say("case1 pair: the +-200 N grip bound read as world, bar and cone grips")
        t0 = time.perf_counter()
        grips = grip_readings(settings, systems["pair"], case.load_path(),
                              None if paper_lb is None else paper_lb * LB_KG, say)
        timings["grip_readings_s"] = time.perf_counter() - t0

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
            methods = compare_methods(systems["pair"].with_payload(payload), path, progress=progress,
                                      **kwargs)  # type: ignore[arg-type]
        else:
            say(f"case1 pair: path optimisation at {payload:.2f} kg (nelder-mead, "
                f"{settings.optimise_budget} planner calls)")
            methods = {"nelder-mead": optimize_path(systems["pair"].with_payload(payload), path,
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
    trajectories = _phase_planes(settings, rows) if phase_planes else {}
    return Reproduction(settings, tuple(rows), optimisation, MappingProxyType(timings),
                        MappingProxyType(versions()), MappingProxyType(trajectories), grips)


def _phase_planes(settings: Settings, rows: list[Row]) -> dict[str, Trajectory]:
    """The paper's Figs. 5-7: case 1's maximal motions (left, right, pair), planned again."""
    if "case1" not in settings.cases:
        return {}
    path = load_suite("paper").case("case1").load_path()
    out: dict[str, Trajectory] = {}
    for key in ("left", "right", "pair"):
        row = next((r for r in rows if r.case == "case1" and r.key == key), None)
        if row is not None:
            system = build_system(row.result.system, row.result.max_payload)
            out[key] = plan(system, path, planner=settings.planner, gridpoints=settings.gridpoints)
    return out

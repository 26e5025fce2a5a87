"""Boundary speeds with linear (DC) motors are judged against the TRUE torque-speed envelope
|tau_k| <= T_k (1 - |m_k| s' / w_k), not against its tangent cuts (issue 20, item 4).

The reference is written here, independently of planning.limits' cuts. The torques are affine
in z = (u, x, y) (PathDynamics.T, t0 of a PEAK-motor problem: the dynamics, no envelope), so
at a fixed x = s'^2 the true envelope is a set of linear rows in (u, y):

- the maximum velocity curve at an end: "some s'' (and internal forces) meets every row at x"
  is one LP (scipy's HiGHS); a dense scan of x up to the peak motors' MVC (the envelope is
  inside the peak box), then bisection between the last feasible and first infeasible point;
- whether a speed at an end can be planned at all: the controllable sets of the planners'
  discretisation (segments.py) on the same grid, segment by segment, with the far sample's
  sqrt(x') bounded on the segment's x' range by its chord (a relaxation) and by a tangent (a
  restriction): LPs that bracket the true threshold (measured within 2e-3; a 3% margin);
- the duration of a planned motion: TOPP-RA's greedy forward pass through the restriction's
  sets (the planners agree with it within 2.3e-4 on these cases; DURATION_REL).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from torus_bench.errors import InfeasibleError
from torus_bench.model.system import build_system
from torus_bench.paths.random import random_path
from torus_bench.planning.bounds import Bounds
from torus_bench.planning.limits import LimitSpec
from torus_bench.planning.pipeline import plan, solve
from torus_bench.planning.problem import PathDynamics, path_dynamics
from torus_bench.planning.trajectory import CHECK_TOL

N = 40  # grid points of the plans and of the reference (the same grid: the same scheme)
EDGE_TOL = 1e-4  # relative resolution of each controllable set's edge in the reference
INSIDE, OUTSIDE = 0.97, 1.03  # test speeds s' as fractions of the reference's largest s' at an end
# `plan` refines the grid where its fine-grid check needs it, and a grid's threshold moves with
# the grid (measured on these cases: N = 40, 80, 160, 320 move it by up to 6%): its trajectory
# is checked at this fraction of the N-point threshold instead.
FINE_FRACTION = 0.8
# planner vs the reference's duration on the same grid: measured within 2.3e-4 (the cuts'
# fixed point vs the reference's greedy pass on its midpoint tangents)
DURATION_REL = 1e-3
SCAN = 200  # scan points of x per end sample
PAYLOAD = {"left": 2.0, "right": 2.0, "pair": 10.0}  # [kg]


def _rows_at(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, j: int, x: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """A v <= b over v = (u, y) at sample j and s'^2 = x: the true envelope, the other rows."""
    p = pd.T.shape[1]
    motor_cap = torque_limits * (1.0 - np.abs(pd.motor_s[j]) * np.sqrt(x) / w)  # may be < 0
    Tv = np.delete(pd.T[j], 1, axis=1)  # tau = Tv v + (T_x x + t0)
    tc = pd.T[j, :, 1] * x + pd.t0[j]
    Pv = np.delete(pd.P[j, p:], 1, axis=1)  # the non-motor rows (grip, joints) of the problem
    pc = pd.P[j, p:, 1] * x + pd.p0[j, p:]
    A = np.concatenate([Tv, -Tv, Pv, -Pv])
    b = np.concatenate([motor_cap - tc, motor_cap + tc, pd.hi[p:] - pc, pd.hi[p:] + pc])
    return A, b


def _feasible(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, j: int, x: float) -> bool:
    A, b = _rows_at(pd, torque_limits, w, j, x)
    res = linprog(np.zeros(A.shape[1]), A_ub=A, b_ub=b, bounds=[(None, None)] * A.shape[1],
                  method="highs")
    return res.status == 0


def _peak_mvc(pd: PathDynamics, j: int) -> float:
    """max x over the peak problem's rows at sample j (an upper bound of the envelope's)."""
    nz = pd.P.shape[2]
    A = np.concatenate([pd.P[j], -pd.P[j]])
    b = np.concatenate([pd.hi - pd.p0[j], pd.hi + pd.p0[j]])
    c = np.zeros(nz)
    c[1] = -1.0
    res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None), (0.0, 1e6)] + [(None, None)] * (nz - 2),
                  method="highs")
    assert res.status == 0
    return float(res.x[1])


def reference_max_x(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, j: int) -> float:
    """The largest s'^2 at sample j at which some s'' meets the true envelope (and the rest)."""
    top = _peak_mvc(pd, j)
    xs = np.linspace(0.0, top, SCAN + 1)
    ok = np.array([_feasible(pd, torque_limits, w, j, x) for x in xs])
    assert ok[0], "the end pose must be holdable at rest"
    i = int(np.flatnonzero(ok)[-1])
    assert ok[:i + 1].all(), "the envelope's speeds at this sample are one interval"
    lo, hi = xs[i], xs[min(i + 1, SCAN)]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _feasible(pd, torque_limits, w, j, mid) else (lo, mid)
    return lo


def _segment(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, j: int, step: int,
             x: float, nxt: tuple[float, float], outer: bool) -> float | None:
    """The largest s'^2 x' (None: none) at which a segment of the planners' scheme (segments.py:
    one s'' for the segment, every row at both of its samples) that leaves sample j at s'^2 = x
    arrives at sample j + step, x' = x + step 2 d u in [nxt]. At fixed x the near rows are
    linear in (u, y_a); the far envelope |tau'| <= T (1 - |m'| sqrt(x') / w) is not, so
    sqrt(x') is bounded on the x' range [z1, z2] the near rows and [nxt] allow: by its chord
    (below sqrt: a relaxation, `outer`) or its tangent at the midpoint (above sqrt: a
    restriction). Both are LPs in (u, y_a, y_b)."""
    A, b = _rows_at(pd, torque_limits, w, j, x)
    k = A.shape[1] - 1
    if k == 0:  # one arm: the near rows are intervals of u
        a = A[:, 0]
        if np.any(b[a == 0.0] < 0.0):
            return None
        u_rng = [float(np.max(b[a < 0] / a[a < 0], initial=-np.inf)),
                 float(np.min(b[a > 0] / a[a > 0], initial=np.inf))]
        if u_rng[0] > u_rng[1]:
            return None
    else:
        c = np.zeros(A.shape[1])
        u_rng = []
        for sign in (1.0, -1.0):
            c[0] = sign
            res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * A.shape[1], method="highs")
            if res.status != 0:
                return None
            u_rng.append(float(res.x[0]))
    d = abs(pd.s[j + step] - pd.s[j])
    ends = sorted((x + step * 2.0 * d * u_rng[0], x + step * 2.0 * d * u_rng[1]))
    z1, z2 = max(ends[0], nxt[0], 0.0), min(ends[1], nxt[1])
    if z1 > z2:
        return None
    r1, r2 = np.sqrt(z1), np.sqrt(z2)
    if outer:  # sqrt(x') >= chord: alpha + beta x'
        beta = (r2 - r1) / (z2 - z1) if z2 > z1 else 0.0
        alpha = r1 - beta * z1
    elif z2 > z1:  # sqrt(x') <= tangent at the midpoint
        zm = 0.5 * (z1 + z2)
        beta = 0.5 / np.sqrt(zm)
        alpha = 0.5 * np.sqrt(zm)
    else:  # x' pinned: sqrt exactly
        alpha, beta = r1, 0.0
    # far rows at x' = x + e u (e = step 2 d): variables v = (u, y_a, y_b)
    e = step * 2.0 * d
    f = j + step
    p = pd.T.shape[1]
    m = np.abs(pd.motor_s[f]) / w * torque_limits  # T |m| / w per motor
    tau_u = pd.T[f, :, 0] + pd.T[f, :, 1] * e
    tau_c = pd.T[f, :, 1] * x + pd.t0[f]
    cap_c = torque_limits - m * (alpha + beta * x)  # cap = cap_c - m beta e u
    cap_u = -m * beta * e
    Ty = pd.T[f, :, 2:]
    P_u = pd.P[f, p:, 0] + pd.P[f, p:, 1] * e
    P_c = pd.P[f, p:, 1] * x + pd.p0[f, p:]
    Py = pd.P[f, p:, 2:]
    rows_far = np.concatenate([
        np.column_stack([tau_u - cap_u, np.zeros((p, k)), Ty]),
        np.column_stack([-tau_u - cap_u, np.zeros((p, k)), -Ty]),
        np.column_stack([P_u, np.zeros((P_u.size, k)), Py]),
        np.column_stack([-P_u, np.zeros((P_u.size, k)), -Py])])
    b_far = np.concatenate([cap_c - tau_c, cap_c + tau_c, pd.hi[p:] - P_c, pd.hi[p:] + P_c])
    rows_near = np.column_stack([A, np.zeros((A.shape[0], k))])
    # x' in [z1, z2]
    rows_x = np.zeros((2, 1 + 2 * k))
    rows_x[0, 0], rows_x[1, 0] = e, -e
    b_x = np.array([z2 - x, x - z1])
    cost = np.zeros(1 + 2 * k)
    cost[0] = -e  # max x' = x + e u
    res = linprog(cost, A_ub=np.concatenate([rows_near, rows_far, rows_x]),
                  b_ub=np.concatenate([b, b_far, b_x]), bounds=[(None, None)] * (1 + 2 * k),
                  method="highs")
    return float(x + e * res.x[0]) if res.status == 0 else None


def _edge(test, good: float, top: bool, limit: float) -> float:
    """The upper (top) or lower end of the interval of x where test(x) holds, from a point
    `good` inside it: galloping steps outward (x 1.02, 1.02^2, 1.02^4, ...) to a point outside,
    then bisection to EDGE_TOL relative; the search stays in [1e-9, limit]."""
    x, bad, f = good, None, 1.02
    while bad is None:
        x = min(x * f, limit) if top else max(x / f, 1e-9)
        f *= f
        if test(x):
            if x in (limit, 1e-9):
                return limit if top else 0.0
            good = x
        else:
            bad = x
    while abs(good - bad) > EDGE_TOL * good:
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if test(mid) else (good, mid)
    return good


def _inside(test, lo: float, hi: float) -> float | None:
    """A point where test holds, looked for around [lo, hi] (the next sample's set: a
    controllable set moves little from one sample to the next): its middle, then 64 points
    over [lo / 2, 2 hi] and 0; None if none holds."""
    for x in (0.5 * (lo + hi), *np.linspace(0.5 * lo, 2.0 * hi, 64), 0.0):
        if test(x):
            return float(x)
    return None


def controllable_sets(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, which: str,
                      x_other: float, outer: bool) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) per sample: the s'^2 from which (which = "start") the planners' scheme has a
    motion to s'^2 = x_other at the end, or (which = "end") that it reaches from x_other at the
    start, under the true envelope, segment by segment (_segment; the end's pass is the same on
    the time-reversed motion: rigid-body torques are reversible and the envelope symmetric in
    speed). `outer`: with the relaxation (upper bounds of the true sets' tops), else with the
    restriction (lower bounds)."""
    n = pd.n
    order = range(n - 2, -1, -1) if which == "start" else range(1, n)
    step = 1 if which == "start" else -1
    lo, hi = np.full(n, np.nan), np.full(n, np.nan)
    lo[order[0] + step] = hi[order[0] + step] = x_other
    for near in order:
        nxt = (lo[near + step], hi[near + step])

        def ok(x: float, near: int = near, nxt: tuple[float, float] = nxt) -> bool:
            return _segment(pd, torque_limits, w, near, step, x, nxt, outer) is not None

        good = _inside(ok, *nxt)
        if good is None:
            return lo, hi  # nothing from here on: NaN
        hi[near] = _edge(ok, max(good, 1e-9), True, 1e6)
        lo[near] = 0.0 if ok(0.0) else _edge(ok, good, False, hi[near])
    return lo, hi


def reference_threshold(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, which: str,
                        x_other: float, outer: bool) -> float:
    """The largest s'^2 at the `which` end with a motion to or from x_other at the other."""
    _, hi = controllable_sets(pd, torque_limits, w, which, x_other, outer)
    return float(hi[0] if which == "start" else hi[-1])


def reference_duration(pd: PathDynamics, torque_limits: np.ndarray, w: np.ndarray, x_start: float,
                       sets: tuple[np.ndarray, np.ndarray]) -> float:
    """The time-optimal duration of the planners' scheme from x_start into the restriction's
    controllable sets of the end (TOPP-RA's greedy forward pass: the largest s'^2 each segment
    can reach inside the next set), each segment's time 2 d / (s'_i + s'_i+1)."""
    lo, hi = sets
    x, total = x_start, 0.0
    for j in range(pd.n - 1):
        nxt = _segment(pd, torque_limits, w, j, 1, x, (lo[j + 1], hi[j + 1]), False)
        assert nxt is not None, f"the reference's forward pass is stuck at sample {j}"
        total += 2.0 * (pd.s[j + 1] - pd.s[j]) / (np.sqrt(x) + np.sqrt(max(nxt, 0.0)))
        x = max(nxt, 0.0)
    return total


def _case(seed: int, name: str) -> tuple:
    """Path, system, no-load speeds (the defaults x a seeded factor in [0.35, 1]: slower motors
    reach their envelope's curved part, up to ~3/4 of the no-load speed at an end) and the
    peak problem's dynamics at the grid."""
    path = random_path(seed)
    system = build_system(name, payload=PAYLOAD[name])
    default = Bounds.for_system(system, limits=LimitSpec(motor_model="linear")).motion_limits(system.name)
    w = default.no_load_speed * float(np.random.default_rng(seed).uniform(0.35, 1.0))
    peak = Bounds.for_system(system, limits=LimitSpec(motor_model="peak"))
    pd = path_dynamics(system, path, path.grid(N), peak)
    return path, system, w, pd


CASES = [(3, "left"), (11, "left"), (5, "right"), (8, "pair")]


@pytest.mark.parametrize(("seed", "name"), CASES, ids=[f"{n}-{s}" for s, n in CASES])
def test_boundary_speed_verdicts_match_the_true_envelope(seed: int, name: str) -> None:
    """At each end, on the reference's grid: a speed 3% inside the reference's threshold (its
    restriction) plans, no faster than peak motors (and for the start, with the reference's
    duration within DURATION_REL); 3% outside (its relaxation) is refused; 3% above the envelope's MVC at that
    end is refused before planning, naming that MVC (within 1e-4), and 3% below it is not
    refused for being above it. The other end at a random speed (for the start) or at rest
    (for the end). Then `plan` (fine-grid check and grid refinement) at FINE_FRACTION of the
    threshold: its trajectory keeps the true envelope on the fine grid."""
    path, system, w, pd = _case(seed, name)
    T = system.torque_limits
    rng = np.random.default_rng(seed + 1)
    inner, outer = (controllable_sets(pd, T, w, "end", 0.0, o) for o in (False, True))
    end_thr = (inner[1][-1] ** 0.5, outer[1][-1] ** 0.5)
    x_end = (float(rng.uniform(0.1, 0.6)) * end_thr[0]) ** 2
    inner, outer = (controllable_sets(pd, T, w, "start", x_end, o) for o in (False, True))
    start_thr = (inner[1][0] ** 0.5, outer[1][0] ** 0.5)
    start_sets = inner
    for thr in (start_thr, end_thr):  # the reference's bracket is tight (to its bisection's 1e-4)
        assert thr[0] * (1.0 - 2e-4) <= thr[1] <= thr[0] * (1.0 + 2e-3)
    for which, thr, other in (("start", start_thr, x_end ** 0.5), ("end", end_thr, 0.0)):
        speeds = {which: INSIDE * thr[0], "end" if which == "start" else "start": other}
        sol = solve(system, path, Bounds.for_system(system, limits=_spec("linear", w, speeds)),
                    gridpoints=N)
        assert sol.profile.info["motor_refinement"]["converged"]
        boundary = sol.profile.x[0 if which == "start" else -1] ** 0.5
        assert boundary == pytest.approx(speeds[which], rel=1e-6)
        if which == "start":  # both ends moving; the sets of that end speed are at hand
            ref = reference_duration(pd, T, w, speeds["start"] ** 2, start_sets)
            assert sol.duration == pytest.approx(ref, rel=DURATION_REL)
        peak = solve(system, path, Bounds.for_system(system, limits=_spec("peak", w, speeds)),
                     gridpoints=N)
        assert sol.duration >= peak.duration * (1.0 - 1e-6)  # the envelope is inside the peak box

        speeds[which] = FINE_FRACTION * thr[0]
        traj = plan(system, path, Bounds.for_system(system, limits=_spec("linear", w, speeds)),
                    gridpoints=N)
        traj.check()  # every bound within 1 + 1e-3 on the fine grid, motors on their envelope ...
        true = np.abs(traj.tau) / T + np.abs(traj.motor_speed) / w  # ... which is this, here
        assert traj.max_ratio <= 1.0 + CHECK_TOL and np.max(true) <= 1.0 + CHECK_TOL
        assert traj.grid_x[0 if which == "start" else -1] ** 0.5 == pytest.approx(speeds[which], rel=1e-6)

        speeds[which] = OUTSIDE * thr[1]
        with pytest.raises(InfeasibleError):
            solve(system, path, Bounds.for_system(system, limits=_spec("linear", w, speeds)),
                  gridpoints=N)

        j = 0 if which == "start" else pd.n - 1
        mvc = reference_max_x(pd, T, w, j) ** 0.5
        speeds[which] = OUTSIDE * mvc
        above = f"{which} speed .* above the maximum velocity curve"
        with pytest.raises(InfeasibleError, match=above) as exc:
            solve(system, path, Bounds.for_system(system, limits=_spec("linear", w, speeds)),
                  gridpoints=N)
        cap = float(str(exc.value).split("s' <= ")[1].split(" ")[0])
        assert cap == pytest.approx(mvc, rel=1e-4)
        assert exc.value.s_star == pytest.approx(pd.s[j])
        speeds[which] = INSIDE * mvc
        try:
            solve(system, path, Bounds.for_system(system, limits=_spec("linear", w, speeds)),
                  gridpoints=N)
        except InfeasibleError as err:  # not controllable from there is fine; above the MVC is not
            assert "above the maximum velocity curve" not in str(err)


def _spec(model: str, w: np.ndarray, speeds: dict[str, float]) -> LimitSpec:
    return LimitSpec(motor_model=model, no_load_speed=tuple(w), start_speed=speeds["start"],
                     end_speed=speeds["end"])


def test_reference_tells_the_envelope_from_peak_motors() -> None:
    """Negative control of the reference: with the peak box instead of the envelope (no-load
    speeds infinite) the scan finds a larger s' at both ends, so it does judge the envelope."""
    _, system, w, pd = _case(3, "left")
    for j in (0, pd.n - 1):
        linear = reference_max_x(pd, system.torque_limits, w, j)
        peak = reference_max_x(pd, system.torque_limits, np.full(3, np.inf), j)
        assert linear < 0.99 * peak and peak == pytest.approx(_peak_mvc(pd, j), rel=1e-6)


def test_reference_agrees_with_ra_on_peak_motors() -> None:
    """Known answer for the reference's controllable sets and forward pass: with peak motors
    (no-load speeds infinite: no sqrt, the bracket closes) the planners' scheme is all LPs and
    ra solves it exactly, so ra plans 0.1% below the reference's start threshold, refuses 0.1%
    above it, and takes the reference's time (within 2 EDGE_TOL: the sets' edges are found from
    inside to EDGE_TOL, so the reference is slower by up to that; measured 3.2e-5)."""
    path, system, _, pd = _case(3, "left")
    T, w = system.torque_limits, np.full(3, np.inf)
    lo, hi = controllable_sets(pd, T, w, "start", 0.0, False)
    x0 = float(hi[0])
    assert controllable_sets(pd, T, w, "start", 0.0, True)[1][0] == pytest.approx(x0, rel=2e-4)
    speeds = {"start": 0.999 * x0 ** 0.5, "end": 0.0}
    sol = solve(system, path, Bounds.for_system(system, limits=_spec("peak", w, speeds)), gridpoints=N)
    ref = reference_duration(pd, T, w, speeds["start"] ** 2, (lo, hi))
    assert ref * (1.0 - 2.0 * EDGE_TOL) <= sol.duration <= ref
    speeds["start"] = 1.001 * x0 ** 0.5
    with pytest.raises(InfeasibleError):
        solve(system, path, Bounds.for_system(system, limits=_spec("peak", w, speeds)), gridpoints=N)


def test_readme_linear_motor_example_plans() -> None:
    """The README's example: left, 5 kg, joint speeds <= 3 rad/s, DC motors, s'(0) = 0.5 1/s:
    it plans (main refused it at s' <= 0.055 1/s, the floor cuts' MVC), and like peak motors."""
    from torus_bench.paths.files import load_path
    from torus_bench.resources import repo_root

    path = load_path(repo_root() / "validation" / "paths" / "case1.toml")
    system = build_system("left", payload=5.0)
    durations = {}
    for model in ("linear", "peak"):
        spec = LimitSpec(joint_velocity=3.0, motor_model=model, start_speed=0.5)
        traj = plan(system, path, Bounds.for_system(system, limits=spec), gridpoints=200)
        traj.check()
        durations[model] = traj.duration
    assert durations["peak"] * (1.0 - 1e-6) <= durations["linear"] <= durations["peak"] * 1.05

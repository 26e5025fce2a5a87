"""Seeded random curved paths: B-splines of the bar's pose through the workspace both arms share,
reachable by each arm alone and by the pair, away from the elbow singularities.

For tests and studies on inputs nobody hand-picked: `random_path(seed)` draws control points
around a centre in the shared workspace (a smooth random walk in x, z and alpha), and keeps the
first draw that passes `check_path` with a margin (|sin phi| >= MIN_SIN_PHI, reach margin >=
MIN_REACH_MARGIN_M for both arms). Same seed, same path.
"""

from __future__ import annotations

import numpy as np

from torus_bench.errors import PathError
from torus_bench.paths.path import BSplinePath, check_path

# Where the bar's centre starts: above and between the shoulders (x = +-0.25 m, z = 0), where
# both arms reach with the elbows out (paths/path.py DEFAULT_ELBOW).
CENTRE_X = (-0.15, 0.15)  # [m]
CENTRE_Z = (0.45, 0.80)  # [m]
X_RANGE = (-0.6, 0.6)  # [m] every control point's x ...
Z_RANGE = (0.15, 1.0)  # [m] ... and z: above the shoulders' height
STEP_M = 0.12  # [m] typical distance between control points
STEP_ALPHA = 0.25  # [rad] typical change of the bar's angle between control points
ALPHA_MAX = 0.6  # [rad] |alpha| at every control point
MIN_SIN_PHI = 0.15  # a margin above the planners' 0.05
MIN_REACH_MARGIN_M = 0.03  # [m]
MAX_TRIES = 400


def random_path(seed: int, *, n_ctrl: int | None = None, degree: int = 3) -> BSplinePath:
    """A reachable curved path from `seed` (numpy's default generator): n_ctrl control points
    (default 5 to 7, drawn), clamped B-spline of `degree`. Raises PathError if MAX_TRIES draws
    all fail the checks (not seen for the defaults)."""
    rng = np.random.default_rng(seed)
    n = int(n_ctrl) if n_ctrl is not None else int(rng.integers(5, 8))
    for _ in range(MAX_TRIES):
        cp = _draw(rng, n)
        path = BSplinePath(cp, degree, name=f"random-{seed}",
                           description=f"random curved path, seed {seed} (paths/random.py)")
        try:
            report = check_path(path, min_sin_phi=MIN_SIN_PHI)
        except PathError:
            continue
        if all(a.reach_margin_m >= MIN_REACH_MARGIN_M for a in report.arms):
            return path
    raise PathError(f"no reachable random path for seed {seed} in {MAX_TRIES} draws")


def random_paths(count: int, seed: int = 0) -> list[BSplinePath]:
    """`count` paths, seeds seed, seed + 1, ..."""
    return [random_path(seed + i) for i in range(int(count))]


def _draw(rng: np.random.Generator, n: int) -> np.ndarray:
    start = np.array([rng.uniform(*CENTRE_X), rng.uniform(*CENTRE_Z), rng.uniform(-0.3, 0.3)])
    heading = rng.uniform(0.0, 2.0 * np.pi)
    cp = [start]
    for _ in range(n - 1):
        heading += rng.normal(0.0, 0.8)  # a curving walk, not a straight line
        step = STEP_M * rng.uniform(0.6, 1.4)
        nxt = cp[-1] + np.array([step * np.cos(heading), step * np.sin(heading),
                                 rng.normal(0.0, STEP_ALPHA)])
        nxt[0] = float(np.clip(nxt[0], *X_RANGE))
        nxt[1] = float(np.clip(nxt[1], *Z_RANGE))
        nxt[2] = float(np.clip(nxt[2], -ALPHA_MAX, ALPHA_MAX))
        cp.append(nxt)
    return np.array(cp)

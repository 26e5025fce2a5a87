"""Seeded random spatial paths, for tests and benchmarks on inputs nobody hand-picked.

- `random_joint_path(seed)`: COPP's protocol for one arm: random waypoints inside the middle
  RANGE_FRACTION of every joint's range, a cubic spline through them (at s = 0, 1, ..., at
  rest at both ends), written exactly as a clamped uniform cubic B-spline (a JointPath); kept
  when the curve (which may overshoot its waypoints) stays inside the full ranges.
- `random_object_path(seed)`: the box of the panda-pair on a smooth random walk (position and
  rotation vector) around a centre in front of the pair, kept when every arm's IK passes its
  checks with a margin (hand sigma_min >= MIN_SIGMA, joints >= MIN_LIMIT_MARGIN_RAD inside).
Same seed, same path.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import make_interp_spline

from torus_bench.errors import PathError
from torus_bench.model.spatial import build_spatial_system
from torus_bench.paths.ik import arm_path
from torus_bench.paths.joint import JointPath, extremes
from torus_bench.paths.se3 import ObjectPath
from torus_bench.paths.system_joints import check_loop_closure

RANGE_FRACTION = 0.8  # waypoints inside this middle part of each joint's range (COPP)
WAYPOINTS = (4, 7)  # number of waypoints drawn from [low, high)

# The object walk: where the box centre starts (front of the pair, paths/spatial/*.toml
# showed sigma_min ~0.15-0.2 and >= 0.4 rad to the limits around it), step sizes, bounds.
CENTRE = np.array([0.0, 0.36, 0.52])  # [m]
CENTRE_SPREAD = np.array([0.04, 0.04, 0.06])  # [m] start drawn uniformly within +- this
STEP_M = 0.05  # [m] typical distance between control points
STEP_RAD = 0.08  # [rad] typical change of the rotation vector between control points
BOX = (np.array([-0.12, 0.28, 0.38]), np.array([0.12, 0.48, 0.68]))  # [m] control points inside
MAX_ROTATION = 0.3  # [rad] |rotation vector| at every control point
CONTROL_POINTS = (5, 7)
MIN_SIGMA = 0.05
MIN_LIMIT_MARGIN_RAD = 0.1
MAX_TRIES = 30


def random_joint_path(seed: int, system: Any = None, *, n_waypoints: int | None = None
                      ) -> JointPath:
    """A joint path of `system` (a SpatialSystem, default one Panda) from `seed`."""
    if system is None:
        system = build_spatial_system("panda")
    lower, upper = system.position_limits
    mid, half = 0.5 * (lower + upper), 0.5 * RANGE_FRACTION * (upper - lower)
    rng = np.random.default_rng(seed)
    n = int(n_waypoints) if n_waypoints is not None else int(rng.integers(*WAYPOINTS))
    if n < 2:
        raise PathError(f"a joint path needs at least 2 waypoints, got {n}")
    for _ in range(MAX_TRIES):
        wp = rng.uniform(mid - half, mid + half, size=(n, len(lower)))
        zero = [(1, np.zeros(len(lower)))]
        spline = make_interp_spline(np.arange(n, dtype=float), wp, k=3, bc_type=(zero, zero))
        # knots [0]*4, 1..n-2, [n-1]*4: exactly JointPath's clamped knots
        path = JointPath(spline.c, 3, name=f"random-joint-{seed}",
                         description=f"random joint path, seed {seed} (paths/spatial_random.py)")
        q_min, _, q_max, _ = extremes(path)
        if np.all(q_min >= lower) and np.all(q_max <= upper):
            return path
    raise PathError(f"no random joint path inside the ranges for seed {seed} in {MAX_TRIES} draws")


def random_object_path(seed: int, system: Any = None, *, n_ctrl: int | None = None
                       ) -> ObjectPath:
    """A reachable object path of `system` (default: the panda-pair) from `seed`."""
    if system is None:
        system = build_spatial_system("panda-pair")
    rng = np.random.default_rng(seed)
    n = int(n_ctrl) if n_ctrl is not None else int(rng.integers(*CONTROL_POINTS))
    for _ in range(MAX_TRIES):
        p, r = _walk(rng, n)
        path = ObjectPath(p, r, 3, name=f"random-se3-{seed}",
                          description=f"random object path, seed {seed} (paths/spatial_random.py)")
        try:
            arms = [arm_path(path, system, arm) for arm in system.arms]
            check_loop_closure(path, system)
        except PathError:
            continue
        if all(a.min_sigma >= MIN_SIGMA and a.min_limit_margin_rad >= MIN_LIMIT_MARGIN_RAD
               for a in arms):
            return path
    raise PathError(f"no reachable random object path for seed {seed} in {MAX_TRIES} draws")


def _walk(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    p = [CENTRE + rng.uniform(-CENTRE_SPREAD, CENTRE_SPREAD)]
    r = [rng.normal(0.0, 0.1, 3)]
    heading = rng.normal(0.0, 1.0, 3)
    for _ in range(n - 1):
        heading = heading / np.linalg.norm(heading) + rng.normal(0.0, 0.5, 3)  # a curving walk
        step = STEP_M * rng.uniform(0.6, 1.4) * heading / np.linalg.norm(heading)
        p.append(np.clip(p[-1] + step, *BOX))
        nxt = r[-1] + rng.normal(0.0, STEP_RAD, 3)
        norm = np.linalg.norm(nxt)
        r.append(nxt * min(1.0, MAX_ROTATION / norm) if norm > 0 else nxt)
    return np.array(p), np.array(r)

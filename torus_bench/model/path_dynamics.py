"""The dynamics coefficients along a joint path, tau = a u + b x + c, by one compiled pass of
the recursive Newton-Euler algorithm over a tree of revolute joints, for all samples at once.

Along q(s) with u = s'', x = s'^2: a = M(q) q_s, b = M(q) q_ss + C(q, q_s) q_s, c = g(q).
Pinocchio gives each as a separate rnea (problem.rhs_terms: rnea(q, 0, 0), rnea(q, 0, q_s) - g,
rnea(q, q_s, q_ss) - g); the three share the joint placements, and a and b need no gravity:
here one pass per sample computes the placements once and carries three right-hand sides
through them (gravity alone; accelerations q_s at rest; velocities q_s, accelerations q_ss,
no gravity). On one Panda at N = 1000 the three rnea calls were 3.5 ms, 40% of a plan
(issue 23); this pass is a fraction of that (docs/benchmarks.md, bench_panda).

Pinocchio's conventions (src/algorithm/rnea.hxx), in each joint's frame: v_i = liMi^-1 v_parent
+ S qd_i, a_i = liMi^-1 a_parent + S qdd_i + v_i x S qd_i (a_0 = -gravity), f_i = I_i a_i +
v_i x* I_i v_i; backwards tau_i = S^T f_i + armature_i qdd_i, f_parent += liMi f_i. Revolute
joints only (S = (0, axis)): another joint type raises NotImplementedError, and the callers use
Pinocchio (planning.problem.path_coefficients). Checked against Pinocchio in
tests/model/test_path_dynamics.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from torus_bench.jit import inner, kernel
from torus_bench.model.frames import RevoluteTree, joint_rotation


@dataclass(frozen=True)
class RevoluteDynamics:
    """What the compiled pass needs of a revolute-joint Pinocchio model: its tree (placements,
    axes), and per joint the body's mass [kg], centre of mass (3,) [m] and rotational inertia
    about it (3, 3) [kg m^2], in the joint's frame; the armature (nv,) [kg m^2]; gravity (3,)
    [m/s^2]; idx_v of each joint."""

    tree: RevoluteTree
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    v_index: np.ndarray

    @staticmethod
    def of(model: Any) -> RevoluteDynamics:
        """Raises NotImplementedError for a joint that is not revolute (RevoluteTree.of)."""
        tree = RevoluteTree.of(model)
        joints = range(1, model.njoints)
        inertias = [model.inertias[j] for j in joints]
        return RevoluteDynamics(
            tree, np.array([float(i.mass) for i in inertias]),
            np.array([np.array(i.lever) for i in inertias]).reshape(-1, 3),
            np.array([np.array(i.inertia) for i in inertias]).reshape(-1, 3, 3),
            np.array(model.armature, dtype=float), np.array(model.gravity.linear, dtype=float),
            np.array([int(model.joints[j].idx_v) for j in joints], dtype=np.int64))

    def coefficients(self, q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray) -> np.ndarray:
        """(a, b, c) as columns (n, nv, 3) at samples q, q_s, q_ss (n, nv)."""
        return _coefficients(*self.kernel_args(q, q_s, q_ss))

    def kernel_args(self, q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray) -> tuple[Any, ...]:
        """The compiled pass's arguments, as it is called (planning/warmup.py compiles for
        their types)."""
        t = self.tree
        return (np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(q_s, dtype=float),
                np.ascontiguousarray(q_ss, dtype=float), np.array(t.parents, dtype=np.int64),
                t.R0, t.p0, t.axis, np.array(t.q_index, dtype=np.int64), self.v_index,
                self.mass, self.com, self.inertia, self.armature, self.gravity)


def revolute_dynamics(system: Any) -> RevoluteDynamics | None:
    """The system's RevoluteDynamics (None: a joint that is not revolute), made once per system
    and thread (`scratch`, as model.dynamics keeps its ModelPool: a payload is a new system)."""
    scratch = system.scratch
    if not hasattr(scratch, "revolute_dynamics"):
        try:
            scratch.revolute_dynamics = RevoluteDynamics.of(system.pin_model)
        except NotImplementedError:
            scratch.revolute_dynamics = None
    return scratch.revolute_dynamics


@inner
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
           ) -> tuple[float, float, float]:
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def _coefficients(q: np.ndarray, q_s: np.ndarray, q_ss: np.ndarray, parents: np.ndarray,
                  R0: np.ndarray, p0: np.ndarray, axis: np.ndarray, q_index: np.ndarray,
                  v_index: np.ndarray, mass: np.ndarray, com: np.ndarray, inertia: np.ndarray,
                  armature: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    n = q.shape[0]
    nj = parents.size
    nv = armature.size
    out = np.zeros((n, nv, 3))
    R = np.empty((nj, 3, 3))  # liMi rotation (child axes -> parent axes); translation p0[j]
    rot = np.empty((3, 3))
    # per joint and right-hand side h (0: gravity alone -> c, 1: qdd = q_s at rest -> a,
    # 2: qd = q_s, qdd = q_ss without gravity -> b): linear / angular acceleration and force,
    # moment; velocity (linear, angular) of h = 2 only
    al = np.empty((3, nj, 3))
    aw = np.empty((3, nj, 3))
    fl = np.empty((3, nj, 3))
    fn = np.empty((3, nj, 3))
    vl = np.empty((nj, 3))
    vw = np.empty((nj, 3))
    for i in range(n):
        for j in range(nj):
            ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
            joint_rotation(R0, axis, j, q[i, q_index[j]], rot, R[j])
            par = parents[j] - 1
            px, py, pz = p0[j, 0], p0[j, 1], p0[j, 2]
            iv = v_index[j]
            qd, qdd_a, qdd_b = q_s[i, iv], q_s[i, iv], q_ss[i, iv]
            # velocity (h = 2): liMi^-1 v_parent + axis qd
            if par < 0:
                ul0 = ul1 = ul2 = 0.0
                uw0 = uw1 = uw2 = 0.0
            else:  # R^T (v - p x w), R^T w
                w0, w1, w2 = vw[par, 0], vw[par, 1], vw[par, 2]
                c0, c1, c2 = _cross(px, py, pz, w0, w1, w2)
                l0, l1, l2 = vl[par, 0] - c0, vl[par, 1] - c1, vl[par, 2] - c2
                ul0 = R[j, 0, 0] * l0 + R[j, 1, 0] * l1 + R[j, 2, 0] * l2
                ul1 = R[j, 0, 1] * l0 + R[j, 1, 1] * l1 + R[j, 2, 1] * l2
                ul2 = R[j, 0, 2] * l0 + R[j, 1, 2] * l1 + R[j, 2, 2] * l2
                uw0 = R[j, 0, 0] * w0 + R[j, 1, 0] * w1 + R[j, 2, 0] * w2
                uw1 = R[j, 0, 1] * w0 + R[j, 1, 1] * w1 + R[j, 2, 1] * w2
                uw2 = R[j, 0, 2] * w0 + R[j, 1, 2] * w1 + R[j, 2, 2] * w2
            vl[j, 0], vl[j, 1], vl[j, 2] = ul0, ul1, ul2
            vw[j, 0], vw[j, 1], vw[j, 2] = uw0 + ax * qd, uw1 + ay * qd, uw2 + az * qd
            for h in range(3):
                # acceleration: liMi^-1 a_parent (a_0 = -gravity for h = 0, else 0)
                if par < 0:
                    if h == 0:
                        l0, l1, l2 = -gravity[0], -gravity[1], -gravity[2]
                    else:
                        l0 = l1 = l2 = 0.0
                    w0 = w1 = w2 = 0.0
                else:
                    w0, w1, w2 = aw[h, par, 0], aw[h, par, 1], aw[h, par, 2]
                    c0, c1, c2 = _cross(px, py, pz, w0, w1, w2)
                    l0, l1, l2 = al[h, par, 0] - c0, al[h, par, 1] - c1, al[h, par, 2] - c2
                bl0 = R[j, 0, 0] * l0 + R[j, 1, 0] * l1 + R[j, 2, 0] * l2
                bl1 = R[j, 0, 1] * l0 + R[j, 1, 1] * l1 + R[j, 2, 1] * l2
                bl2 = R[j, 0, 2] * l0 + R[j, 1, 2] * l1 + R[j, 2, 2] * l2
                bw0 = R[j, 0, 0] * w0 + R[j, 1, 0] * w1 + R[j, 2, 0] * w2
                bw1 = R[j, 0, 1] * w0 + R[j, 1, 1] * w1 + R[j, 2, 1] * w2
                bw2 = R[j, 0, 2] * w0 + R[j, 1, 2] * w1 + R[j, 2, 2] * w2
                acc = 0.0 if h == 0 else (qdd_a if h == 1 else qdd_b)
                bw0, bw1, bw2 = bw0 + ax * acc, bw1 + ay * acc, bw2 + az * acc
                if h == 2:  # + v x (S qd): (v_lin x axis qd, v_ang x axis qd)
                    c0, c1, c2 = _cross(vl[j, 0], vl[j, 1], vl[j, 2], ax * qd, ay * qd, az * qd)
                    bl0, bl1, bl2 = bl0 + c0, bl1 + c1, bl2 + c2
                    c0, c1, c2 = _cross(vw[j, 0], vw[j, 1], vw[j, 2], ax * qd, ay * qd, az * qd)
                    bw0, bw1, bw2 = bw0 + c0, bw1 + c1, bw2 + c2
                al[h, j, 0], al[h, j, 1], al[h, j, 2] = bl0, bl1, bl2
                aw[h, j, 0], aw[h, j, 1], aw[h, j, 2] = bw0, bw1, bw2
                # f = I a: linear m (a_lin - com x a_ang), moment I_c a_ang + com x f
                m, cx, cy, cz = mass[j], com[j, 0], com[j, 1], com[j, 2]
                c0, c1, c2 = _cross(cx, cy, cz, bw0, bw1, bw2)
                f0, f1, f2 = m * (bl0 - c0), m * (bl1 - c1), m * (bl2 - c2)
                c0, c1, c2 = _cross(cx, cy, cz, f0, f1, f2)
                n0 = inertia[j, 0, 0] * bw0 + inertia[j, 0, 1] * bw1 + inertia[j, 0, 2] * bw2 + c0
                n1 = inertia[j, 1, 0] * bw0 + inertia[j, 1, 1] * bw1 + inertia[j, 1, 2] * bw2 + c1
                n2 = inertia[j, 2, 0] * bw0 + inertia[j, 2, 1] * bw1 + inertia[j, 2, 2] * bw2 + c2
                if h == 2:  # + v x* (I v)
                    w0, w1, w2 = vw[j, 0], vw[j, 1], vw[j, 2]
                    c0, c1, c2 = _cross(cx, cy, cz, w0, w1, w2)
                    g0, g1, g2 = m * (vl[j, 0] - c0), m * (vl[j, 1] - c1), m * (vl[j, 2] - c2)
                    c0, c1, c2 = _cross(cx, cy, cz, g0, g1, g2)
                    k0 = inertia[j, 0, 0] * w0 + inertia[j, 0, 1] * w1 + inertia[j, 0, 2] * w2 + c0
                    k1 = inertia[j, 1, 0] * w0 + inertia[j, 1, 1] * w1 + inertia[j, 1, 2] * w2 + c1
                    k2 = inertia[j, 2, 0] * w0 + inertia[j, 2, 1] * w1 + inertia[j, 2, 2] * w2 + c2
                    # (w x g, w x k + v x g)
                    c0, c1, c2 = _cross(w0, w1, w2, g0, g1, g2)
                    f0, f1, f2 = f0 + c0, f1 + c1, f2 + c2
                    c0, c1, c2 = _cross(w0, w1, w2, k0, k1, k2)
                    n0, n1, n2 = n0 + c0, n1 + c1, n2 + c2
                    c0, c1, c2 = _cross(vl[j, 0], vl[j, 1], vl[j, 2], g0, g1, g2)
                    n0, n1, n2 = n0 + c0, n1 + c1, n2 + c2
                fl[h, j, 0], fl[h, j, 1], fl[h, j, 2] = f0, f1, f2
                fn[h, j, 0], fn[h, j, 1], fn[h, j, 2] = n0, n1, n2
        for j in range(nj - 1, -1, -1):
            par = parents[j] - 1
            iv = v_index[j]
            ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
            px, py, pz = p0[j, 0], p0[j, 1], p0[j, 2]
            for h in range(3):
                tau = ax * fn[h, j, 0] + ay * fn[h, j, 1] + az * fn[h, j, 2]
                col = 2 if h == 0 else h - 1  # columns (a, b, c)
                if h == 1:
                    tau += armature[iv] * q_s[i, iv]
                elif h == 2:
                    tau += armature[iv] * q_ss[i, iv]
                out[i, iv, col] = tau
                if par >= 0:  # f_parent += liMi f: (R f, R n + p x R f)
                    f0, f1, f2 = fl[h, j, 0], fl[h, j, 1], fl[h, j, 2]
                    e0 = R[j, 0, 0] * f0 + R[j, 0, 1] * f1 + R[j, 0, 2] * f2
                    e1 = R[j, 1, 0] * f0 + R[j, 1, 1] * f1 + R[j, 1, 2] * f2
                    e2 = R[j, 2, 0] * f0 + R[j, 2, 1] * f1 + R[j, 2, 2] * f2
                    n0, n1, n2 = fn[h, j, 0], fn[h, j, 1], fn[h, j, 2]
                    c0, c1, c2 = _cross(px, py, pz, e0, e1, e2)
                    fl[h, par, 0] += e0
                    fl[h, par, 1] += e1
                    fl[h, par, 2] += e2
                    fn[h, par, 0] += R[j, 0, 0] * n0 + R[j, 0, 1] * n1 + R[j, 0, 2] * n2 + c0
                    fn[h, par, 1] += R[j, 1, 0] * n0 + R[j, 1, 1] * n1 + R[j, 1, 2] * n2 + c1
                    fn[h, par, 2] += R[j, 2, 0] * n0 + R[j, 2, 1] * n1 + R[j, 2, 2] * n2 + c2
    return out

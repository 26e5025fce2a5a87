"""Frame positions and Jacobians of a Pinocchio model of revolute joints, vectorised over samples.

Pinocchio has batched inverse dynamics (rneaInParallel) but no batched frame Jacobian; the
per-sample Python loop (computeJointJacobians + two getFrameJacobian) cost more than the
dynamics themselves. Forward kinematics of a tree of revolute joints is a product of rigid
transforms, so it vectorises over samples in numpy: oM_i = oM_parent(i) jointPlacement_i
Rot(axis_i, q_i). The linear Jacobian (LOCAL_WORLD_ALIGNED) of a point p on the subtree of
joint k has column  (oR_k axis_k) x (p - o_k)  and zero off its support. Checked against
Pinocchio's getFrameJacobian in tests/model/test_frames.py (1e-12 m).

Any 3-D tree of revolute joints works (no planar assumption); another joint type raises
NotImplementedError so that callers fall back to Pinocchio's per-sample loop. The pass is
compiled (numba, cached like the planning kernels); `RevoluteTree.placements` is the numpy
form of the same recursion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torus_bench.jit import inner, kernel

REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
            "JointModelRZ": (0.0, 0.0, 1.0), "JointModelRevoluteUnaligned": None}


@dataclass(frozen=True)
class RevoluteTree:
    """The kinematic constants of a revolute-joint Pinocchio model (joints 1..njoints-1)."""

    parents: tuple[int, ...]  # parent joint of each joint (0: the universe)
    R0: np.ndarray  # (nj, 3, 3) joint placements in their parent
    p0: np.ndarray  # (nj, 3)
    axis: np.ndarray  # (nj, 3) unit axes in the joint's own frame
    q_index: tuple[int, ...]  # idx_q of each joint

    @staticmethod
    def of(model) -> RevoluteTree:  # noqa: ANN001 (pinocchio.Model)
        parents, R0, p0, axes, idx = [], [], [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            kind = joint.shortname()
            if kind not in REVOLUTE or joint.nq != 1:
                raise NotImplementedError(f"joint {model.names[j]!r} is {kind}: only revolute joints")
            fixed = REVOLUTE[kind]  # None: an unaligned joint carries its own axis
            axis = np.asarray(joint.extract().axis if fixed is None else fixed, dtype=float)
            placement = model.jointPlacements[j]
            parents.append(int(model.parents[j]))
            R0.append(np.array(placement.rotation))
            p0.append(np.array(placement.translation))
            axes.append(axis / np.linalg.norm(axis))
            idx.append(int(joint.idx_q))
        return RevoluteTree(tuple(parents), np.array(R0), np.array(p0), np.array(axes), tuple(idx))

    def placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (n, nj, 3, 3) and origin (n, nj, 3) of every joint at samples q (n, nq)."""
        n = q.shape[0]
        nj = len(self.parents)
        R = np.empty((n, nj, 3, 3))
        p = np.empty((n, nj, 3))
        for j in range(nj):
            rot = _rotations(self.axis[j], q[:, self.q_index[j]])  # (n, 3, 3)
            local = self.R0[j] @ rot
            parent = self.parents[j] - 1
            if parent < 0:
                R[:, j] = local
                p[:, j] = self.p0[j]
            else:
                R[:, j] = R[:, parent] @ local
                p[:, j] = p[:, parent] + np.einsum("nab,b->na", R[:, parent], self.p0[j])
        return R, p

    def support(self, joint: int) -> list[int]:
        """Joints (1-based) from the root to `joint`, inclusive."""
        out = []
        while joint > 0:
            out.append(joint)
            joint = self.parents[joint - 1]
        return out[::-1]


def _rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations by `angle` (n,) about the unit `axis` (3,), (n, 3, 3)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def frame_points_and_jacobians(model, tree: RevoluteTree, q: np.ndarray, frames: tuple[int, ...]  # noqa: ANN001
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, f, 3) and linear Jacobians (n, f, 3, nv), world axes (Pinocchio's
    LOCAL_WORLD_ALIGNED), of the frames with ids `frames` at samples q (n, nq); compiled
    (_frames_kernel), one pass over the tree per sample."""
    nj = len(tree.parents)
    parent_joint = np.array([int(model.frames[f].parentJoint) for f in frames], dtype=np.int64)
    offset = np.array([np.array(model.frames[f].placement.translation) for f in frames], dtype=float)
    support = np.zeros((len(frames), nj), dtype=np.bool_)
    for a, j in enumerate(parent_joint):
        for k in tree.support(int(j)):
            support[a, k - 1] = True
    idx_v = np.array([int(model.joints[k].idx_v) for k in range(1, model.njoints)], dtype=np.int64)
    return _frames_kernel(np.ascontiguousarray(q, dtype=float), np.array(tree.parents, dtype=np.int64),
                          tree.R0, tree.p0, tree.axis, np.array(tree.q_index, dtype=np.int64), idx_v,
                          parent_joint, offset.reshape(-1, 3), support, int(model.nv))


@inner
def joint_rotation(R0: np.ndarray, axis: np.ndarray, j: int, angle: float, rot: np.ndarray,
                   out: np.ndarray) -> None:
    """out = R0[j] @ rotation about axis[j] by angle (3, 3): joint j's placement rotation in
    its parent (child axes -> parent axes); rot is scratch (3, 3). Shared by the compiled
    kinematics here and model/path_dynamics.py's RNEA pass."""
    ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
    s, c = np.sin(angle), np.cos(angle)
    t = 1.0 - c  # Rodrigues: c I + s [a]x + (1 - c) a a^T
    rot[0, 0], rot[0, 1], rot[0, 2] = c + t * ax * ax, t * ax * ay - s * az, t * ax * az + s * ay
    rot[1, 0], rot[1, 1], rot[1, 2] = t * ax * ay + s * az, c + t * ay * ay, t * ay * az - s * ax
    rot[2, 0], rot[2, 1], rot[2, 2] = t * ax * az - s * ay, t * ay * az + s * ax, c + t * az * az
    for a in range(3):
        for b in range(3):
            out[a, b] = R0[j, a, 0] * rot[0, b] + R0[j, a, 1] * rot[1, b] + R0[j, a, 2] * rot[2, b]


@kernel
def _frames_kernel(q: np.ndarray, parents: np.ndarray, R0: np.ndarray, p0: np.ndarray, axis: np.ndarray,
                   q_index: np.ndarray, idx_v: np.ndarray, parent_joint: np.ndarray, offset: np.ndarray,
                   support: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
    n = q.shape[0]
    nj = parents.size
    nf = parent_joint.size
    pos = np.empty((n, nf, 3))  # every entry set below
    jac = np.empty((n, nf, 3, nv))  # zero off the support: np.empty and a loop, not np.zeros
    # (fewer numba allocation overloads to compile: planning/kernels.py's docstring)
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    rot = np.empty((3, 3))
    local = np.empty((3, 3))
    for i in range(n):
        for j in range(nj):
            joint_rotation(R0, axis, j, q[i, q_index[j]], rot, local)
            par = parents[j] - 1
            if par < 0:
                for a in range(3):
                    p[j, a] = p0[j, a]
                    for b in range(3):
                        R[j, a, b] = local[a, b]
            else:
                for a in range(3):
                    p[j, a] = (p[par, a] + R[par, a, 0] * p0[j, 0] + R[par, a, 1] * p0[j, 1]
                               + R[par, a, 2] * p0[j, 2])
                    for b in range(3):
                        R[j, a, b] = (R[par, a, 0] * local[0, b] + R[par, a, 1] * local[1, b]
                                      + R[par, a, 2] * local[2, b])
        for f in range(nf):
            j = parent_joint[f] - 1
            for a in range(3):
                for v in range(nv):
                    jac[i, f, a, v] = 0.0
                if j >= 0:
                    pos[i, f, a] = (p[j, a] + R[j, a, 0] * offset[f, 0] + R[j, a, 1] * offset[f, 1]
                                    + R[j, a, 2] * offset[f, 2])
                else:
                    pos[i, f, a] = offset[f, a]
            for k in range(nj):
                if not support[f, k]:
                    continue
                w0 = R[k, 0, 0] * axis[k, 0] + R[k, 0, 1] * axis[k, 1] + R[k, 0, 2] * axis[k, 2]
                w1 = R[k, 1, 0] * axis[k, 0] + R[k, 1, 1] * axis[k, 1] + R[k, 1, 2] * axis[k, 2]
                w2 = R[k, 2, 0] * axis[k, 0] + R[k, 2, 1] * axis[k, 1] + R[k, 2, 2] * axis[k, 2]
                d0, d1, d2 = pos[i, f, 0] - p[k, 0], pos[i, f, 1] - p[k, 1], pos[i, f, 2] - p[k, 2]
                v = idx_v[k]
                jac[i, f, 0, v] = w1 * d2 - w2 * d1
                jac[i, f, 1, v] = w2 * d0 - w0 * d2
                jac[i, f, 2, v] = w0 * d1 - w1 * d0
    return pos, jac

"""Frame positions and Jacobians of a Pinocchio model of revolute joints, vectorised over samples.

Pinocchio has batched inverse dynamics (rneaInParallel) but no batched frame Jacobian; the
per-sample Python loop (computeJointJacobians + two getFrameJacobian) cost more than the
dynamics themselves. Forward kinematics of a tree of revolute joints is a product of rigid
transforms, so it vectorises over samples in numpy: oM_i = oM_parent(i) jointPlacement_i
Rot(axis_i, q_i). The linear Jacobian (LOCAL_WORLD_ALIGNED) of a point p on the subtree of
joint k has column  (oR_k axis_k) x (p - o_k)  and zero off its support. Checked against
Pinocchio's getFrameJacobian in tests/model/test_frames.py (1e-12 m).

Any 3-D tree of revolute joints works (no planar assumption); another joint type raises
NotImplementedError so that callers fall back to Pinocchio's per-sample loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
            axis = REVOLUTE[kind]
            if axis is None:
                axis = np.asarray(joint.extract().axis, dtype=float)
            placement = model.jointPlacements[j]
            parents.append(int(model.parents[j]))
            R0.append(np.array(placement.rotation))
            p0.append(np.array(placement.translation))
            axes.append(np.asarray(axis, dtype=float) / np.linalg.norm(axis))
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
    LOCAL_WORLD_ALIGNED), of the frames with ids `frames` at samples q (n, nq)."""
    R, p = tree.placements(q)
    n = q.shape[0]
    pos = np.empty((n, len(frames), 3))
    jac = np.zeros((n, len(frames), 3, model.nv))
    for a, fid in enumerate(frames):
        frame = model.frames[fid]
        j = int(frame.parentJoint)
        if j > 0:
            offset = np.array(frame.placement.translation)
            pos[:, a] = p[:, j - 1] + np.einsum("nab,b->na", R[:, j - 1], offset)
        else:
            pos[:, a] = np.array(frame.placement.translation)
        for k in tree.support(j):
            w = np.einsum("nab,b->na", R[:, k - 1], tree.axis[k - 1])
            jac[:, a, :, int(model.joints[k].idx_v)] = np.cross(w, pos[:, a] - p[:, k - 1])
    return pos, jac

"""A glTF mesh posed as a viewer shows it without playing an animation:
morphed by its default weights, then skinned by its joints' rest transforms
(glTF 2.0 specification 3.7.2.2 morph targets, 3.7.3 skins: morphing comes
first, skinning after).

Pure numpy on per-vertex arrays; the reader gives the accessors' values.
"""

from __future__ import annotations

import numpy as np


def morph(base: np.ndarray, deltas: list[np.ndarray | None], weights) -> np.ndarray:
    """spec 3.7.2.2: the attribute plus the weighted sum of the targets'
    displacements (a target without the attribute displaces nothing)."""
    out = np.array(base, dtype=np.float64)
    for delta, w in zip(deltas, weights):
        if delta is not None and w != 0.0:
            out[:, :delta.shape[1]] += w * delta
    return out


def unit(v: np.ndarray) -> np.ndarray:
    """Rows scaled to length 1 (zero rows stay zero)."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def normalized_weights(weights: np.ndarray) -> tuple[np.ndarray, int]:
    """The skin weights of each vertex (all JOINTS_n/WEIGHTS_n sets side by
    side) scaled to sum 1, and how many vertices needed it (sum off by more
    than 1e-3). A vertex without weight follows its first joint, as three.js
    does (SkinnedMesh.normalizeSkinWeights: "do something reasonable")."""
    total = weights.sum(axis=1, keepdims=True)
    off = int(np.count_nonzero(np.abs(total[:, 0] - 1.0) > 1e-3))
    out = np.divide(weights, total, out=np.zeros_like(weights), where=total > 0)
    out[total[:, 0] <= 0, 0] = 1.0
    return out, off


def skin(joint_matrices: np.ndarray, joints: np.ndarray, weights: np.ndarray, positions: np.ndarray,
         normals: np.ndarray | None = None, tangents: np.ndarray | None = None):
    """spec 3.7.3.3: each vertex is moved by the weighted sum of its joints'
    matrices (`joint_matrices[j]` = globalTransform(joint j) *
    inverseBindMatrix j); normals by the inverse transpose of that blended
    matrix, tangents by the matrix itself, both renormalised.

    `joints` (n, k) indices into `joint_matrices`, `weights` (n, k) summing
    to 1. Returns (positions, normals, tangents) in world space."""
    blended = np.zeros((len(positions), 4, 4))
    for k in range(joints.shape[1]):  # one influence at a time: memory stays (n, 4, 4)
        blended += weights[:, k, None, None] * joint_matrices[joints[:, k]]
    p = np.einsum("vij,vj->vi", blended[:, :3, :3], positions) + blended[:, :3, 3]
    out_n = out_t = None
    m = blended[:, :3, :3]
    if normals is not None:
        # inverse transpose = cofactor matrix / det; the cofactor's columns are
        # cross products of the matrix's columns, defined even where det = 0
        c0, c1, c2 = (np.cross(m[:, :, (i + 1) % 3], m[:, :, (i + 2) % 3]) for i in range(3))
        cof = np.stack([c0, c1, c2], axis=2)
        det = np.einsum("vi,vi->v", m[:, :, 0], c0)
        sign = np.where(det < 0, -1.0, 1.0)[:, None]
        out_n = unit(np.einsum("vij,vj->vi", cof, normals) * sign)
    if tangents is not None:
        out_t = unit(np.einsum("vij,vj->vi", m, tangents))
    return p, out_n, out_t

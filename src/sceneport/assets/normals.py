"""Smooth vertex normals, computed as the renderers compute them for a mesh
that has none.

`angle_weighted_normals(positions, indices)` is the scheme of Mitsuba 3
(src/render/mesh.cpp ``Mesh::recompute_vertex_normals``) and Mitsuba 0.6
(src/librender/trimesh.cpp ``TriMesh::computeNormals``), both after
Thuermer and Wuethrich, "Computing Vertex Normals from Polygonal Facets"
(JGT 1998): each triangle adds its unit face normal
``normalize(cross(p1 - p0, p2 - p0))`` to each of its corners, weighted by
the triangle's angle at that corner; degenerate triangles (zero cross
product) add nothing; each sum is normalised, and a vertex whose sum is
zero (unused, or only on degenerate triangles) gets ``(1, 0, 0)``, as both
do ("Choose some bogus value").

Mitsuba computes them on the world-space vertices (its loaders bake
``to_world`` into the positions before ``recompute_vertex_normals``: ply.cpp,
obj.cpp, serialized.cpp), and angles are not kept by a non-uniform scale, so
`to_world` is taken here: the normals are computed on the transformed
positions and brought back to object space by the transpose of its linear
part (the inverse of the normal transform), so that a writer that
transforms them as normals gets Mitsuba's world normals exactly.

Speed and memory: vectorised, triangles in blocks (`block` triangles at a
time, a few hundred bytes each while the block runs), the per-vertex sums
with ``np.bincount`` (three calls per block, one per component) instead of
the much slower ``np.add.at``; components are kept as rows, because numpy
sums and gathers along the short axis of (m, 3) arrays slowly. Measured on
a 10M-triangle, 5M-vertex grid, on 2 shared cores: 6.4-7.8 s (1.3-1.6 M
triangles/s), 0.5 GB above the input; Mitsuba 3.9's own
recompute_vertex_normals (scalar variant, one thread) took about 7 s on the
same mesh, and the two agree within 2e-7.
"""

from __future__ import annotations

import numpy as np


def angle_weighted_normals(positions, indices, to_world=None, block: int = 1 << 20) -> np.ndarray:
    """(n, 3) float64 unit vertex normals, in the object space of `positions`."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(indices).reshape(-1, 3)
    linear = None
    if to_world is not None:
        m = np.asarray(to_world, dtype=np.float64)
        linear = m[:3, :3]
        p = p @ linear.T + m[:3, 3]
    n = len(p)
    sums = np.zeros((3, n))
    pt = np.ascontiguousarray(p.T)  # components as rows: each gather below is one contiguous column
    for start in range(0, len(idx), block):
        tri = idx[start:start + block]
        corners = np.ascontiguousarray(tri.T)  # (3, m)
        v = [pt[:, corners[c]] for c in range(3)]  # (3, m) each
        e01, e02, e12 = v[1] - v[0], v[2] - v[0], v[2] - v[1]
        face = _cross(e01, e02)
        length = np.sqrt(_dot(face, face))
        face /= np.where(length > 0, length, np.inf)  # degenerate triangles add nothing
        u01, u02, u12 = _unit(e01), _unit(e02), _unit(e12)
        # The angle at each corner between its two edges.
        angles = np.concatenate([_unit_angle(u01, u02), _unit_angle(u12, -u01), _unit_angle(u02, u12)])
        flat = corners.ravel()  # corner 0 of every triangle, then 1, then 2: as `angles`
        for axis in range(3):
            sums[axis] += np.bincount(flat, weights=np.tile(face[axis], 3) * angles, minlength=n)
    sums = sums.T
    if linear is not None:
        sums = _normalised(sums)
        sums = sums @ linear  # back to object space: n_object ~ linear^T n_world
    return _normalised(sums)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]  # (summing over axis 0 of (3, m) is slower)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.sqrt(_dot(v, v))
    return v / np.where(length > 0, length, 1.0)


def _unit_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle between unit vectors (3, m), stable near 0 and pi, as
    Mitsuba 3 takes it (drjit's unit_angle: 2 asin(|a - b| / 2), or
    pi - 2 asin(|a + b| / 2) for an obtuse angle)."""
    dot = _dot(a, b)
    d = np.where(dot < 0, a + b, a - b)
    half = np.arcsin(np.minimum(np.sqrt(_dot(d, d)) / 2, 1.0))
    return np.where(dot < 0, np.pi - 2 * half, 2 * half)


def _normalised(v: np.ndarray) -> np.ndarray:
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    ok = length > 0
    out = np.empty_like(v)
    out[ok] = v[ok] / length[ok, None]
    out[~ok] = (1.0, 0.0, 0.0)
    return out


def winding_disagrees(positions, indices, normals, to_world=None) -> np.ndarray:
    """(m,) bool: whether each triangle's face normal ``cross(p1 - p0, p2 - p0)``
    of the world-space vertices points away from its vertex normals (their sum,
    transformed as normals). pbrt turns the face normal toward the vertex
    normals (pbrt-v4 interaction.h SetShadingGeometry, FaceForward); Mitsuba
    keeps the winding's (mitsuba3 mesh.cpp), and picks media by it."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(indices).reshape(-1, 3)
    if to_world is not None:
        m = np.asarray(to_world, dtype=np.float64)
        p = p @ m[:3, :3].T + m[:3, 3]
        n = n @ np.linalg.inv(m[:3, :3])  # normals: the inverse transpose
    face = np.cross(p[idx[:, 1]] - p[idx[:, 0]], p[idx[:, 2]] - p[idx[:, 0]])
    shading = n[idx[:, 0]] + n[idx[:, 1]] + n[idx[:, 2]]
    return np.einsum("ij,ij->i", face, shading) < 0

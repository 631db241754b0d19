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

`max_smooth_angle_mesh` is Mitsuba 0.6's ``maxSmoothAngle``: vertices
split where faces meet at more than the angle, then the normals above.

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
    normals (pbrt-v4 interaction.h SetShadingGeometry, FaceForward); Mitsuba 3
    keeps the winding's (mitsuba3 mesh.cpp), and picks media by it."""
    return winding_sides(positions, indices, normals, to_world)[0]


def winding_sides(positions, indices, normals, to_world=None) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle: whether its world-space face normal points away from the
    sum of its vertex normals (transformed as normals), and whether the vertex normals disagree
    among themselves about that (some on each side of the face). pbrt turns
    the face normal toward the normal interpolated at the hit point
    (pbrt-v4 shapes.h Triangle::InteractionFromIntersection), so on such a
    mixed triangle the side changes inside the triangle, along a line no
    whole-triangle choice follows."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(indices).reshape(-1, 3)
    if to_world is not None:
        m = np.asarray(to_world, dtype=np.float64)
        p = p @ m[:3, :3].T + m[:3, 3]
        n = n @ np.linalg.inv(m[:3, :3])
    face = np.cross(p[idx[:, 1]] - p[idx[:, 0]], p[idx[:, 2]] - p[idx[:, 0]])
    cos = np.stack([np.einsum("ij,ij->i", face, n[idx[:, c]]) for c in range(3)], axis=1)
    away = cos.sum(axis=1) < 0  # the sum of the three normals, as winding_disagrees
    mixed = (cos > 0).any(axis=1) & (cos < 0).any(axis=1)
    return away, mixed


# Mitsuba 0.6 computes in single precision (Float is float): its threshold
# cos(degToRad(angle)) is a float32 cosine of a float32 angle (0.6
# include/mitsuba/core/util.h degToRad), so 90 degrees gives -4.4e-8 and two
# perpendicular faces are smoothed together; RCPOVERFLOW_FLT (0.6
# include/mitsuba/core/constants.h) is the smallest face-normal length kept.
_RCPOVERFLOW_FLT = 2.93873587705571876e-39


def max_smooth_angle_mesh(positions, indices, uvs, max_angle: float, to_world=None,
                          parts=None) -> dict:
    """The mesh Mitsuba 0.6 renders for a shape with ``maxSmoothAngle``
    (0.6 src/librender/trimesh.cpp ``TriMesh::rebuildTopology``, called by
    obj.cpp, ply.cpp and serialized.cpp on the world-space mesh, followed by
    ``computeNormals`` from ``configure``):

    1. Vertices are keyed by (position, uv) values, not by index: corners
       with equal values share a key, so duplicated vertices are welded and
       uv seams stay apart. (0.6 keys vertex colours too; the canonical mesh
       has none, so vertices differing only by colour are welded here.)
       `parts` (a label per triangle, optional) keeps the triangles of
       different labels apart, as 0.6 keeps the separate meshes of one OBJ.
    2. Each triangle gets its unit face normal ``cross(p1 - p0, p2 - p0)`` in
       world space (zero when degenerate).
    3. Per key, the corners in triangle order are clustered greedily: the
       first corner not yet clustered starts a new vertex and takes every
       later unclustered corner whose face normal equals its own or has a
       dot product above ``cos(max_angle)`` with it (with the seed's normal,
       not the cluster's: the test is not transitive).
    4. The file's normals and tangents are dropped, and the new mesh gets
       `angle_weighted_normals` (0.6 computeNormals).

    Returns ``positions``, ``uvs`` (None when `uvs` is), ``indices`` (same
    triangles, same order, same corner order), ``normals`` (object space of
    `positions`, as `angle_weighted_normals`), and ``source`` (n',) the
    original vertex each new one copies. New vertices are in 0.6's order:
    by key (part, x, y, z, u, v), then cluster.

    Vectorised: the clustering runs in rounds, each seeding one cluster in
    every key that still has unclustered corners, so a mesh costs a few
    passes over its corners (as many as the most clusters at one vertex).
    Measured on a 1M-triangle 708x708 grid at 30 degrees, normals included:
    1.9 s of CPU whether smooth (0.5M vertices stay 0.5M) or noisy (0.5M
    become 1.9M, 6 rounds); tests/test_max_smooth_angle.py checks it against
    a plain per-corner loop."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(indices).reshape(-1, 3).astype(np.int64)
    uv = None if uvs is None else np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
    m_tri = len(idx)
    world = p if to_world is None else p @ np.asarray(to_world, np.float64)[:3, :3].T
    # Step 2 first: face normals, components as rows (faster gathers, as in
    # angle_weighted_normals).
    wt = np.ascontiguousarray(world.T)
    corners = np.ascontiguousarray(idx.T)
    v0 = wt[:, corners[0]]
    face = _cross(wt[:, corners[1]] - v0, wt[:, corners[2]] - v0)
    del v0
    length = np.sqrt(_dot(face, face))
    face /= np.where(length > _RCPOVERFLOW_FLT, length, np.inf)  # degenerate: zero
    threshold = float(np.cos(np.float32(np.float32(max_angle) * (np.pi / 180.0))))

    # 1. A key per vertex: equal (x, y, z, u, v) values, in lexicographic order.
    # Keys are per corner: a triangle with two corners at one position but
    # different uvs (degenerate, never hit) may differ from 0.6, which sets
    # every corner at the position (trimesh.cpp: m_positions[...] == v.p).
    columns = [p[:, 0], p[:, 1], p[:, 2]] + ([uv[:, 0], uv[:, 1]] if uv is not None else [])
    by_value = np.lexsort(columns[::-1])
    differs = np.zeros(len(p), bool)
    if len(p):
        differs[0] = True
        for c in columns:
            differs[1:] |= c[by_value[1:]] != c[by_value[:-1]]
    vertex_key = np.empty(len(p), np.int64)
    vertex_key[by_value] = np.cumsum(differs) - 1
    corner_key = vertex_key[idx.ravel()]  # corners triangle-major: 0.6's insertion order
    if parts is not None:
        part = np.unique(np.asarray(parts).reshape(-1), return_inverse=True)[1].reshape(-1)
        corner_key = np.repeat(part.astype(np.int64), 3) * (int(vertex_key.max(initial=-1)) + 1) + corner_key
    # Corners grouped by key, triangle order kept within a key (stable sort).
    order = np.argsort(corner_key, kind="stable")
    group = corner_key[order]
    tri_of = order // 3

    # 3. Greedy clustering in rounds over the sorted corners still unclustered.
    nx, ny, nz = (face[a][tri_of] for a in range(3))  # each sorted corner's face normal
    cluster = np.empty(len(order), np.int64)  # per sorted corner
    cluster_group, cluster_round, cluster_seed = [], [], []
    remaining = np.arange(len(order))
    count, rnd = 0, 0
    while len(remaining):
        full = rnd == 0  # every corner: no gather
        g = group if full else group[remaining]
        first = np.ones(len(remaining), bool)
        first[1:] = g[1:] != g[:-1]
        seeds = remaining[first]
        owner = np.cumsum(first) - 1
        sx, sy, sz = nx[seeds][owner], ny[seeds][owner], nz[seeds][owner]
        rx, ry, rz = (nx, ny, nz) if full else (nx[remaining], ny[remaining], nz[remaining])
        take = (sx * rx + sy * ry + sz * rz > threshold) | ((sx == rx) & (sy == ry) & (sz == rz))
        cluster[remaining[take]] = count + owner[take]
        cluster_group.append(group[seeds])
        cluster_round.append(np.full(len(seeds), rnd))
        cluster_seed.append(seeds)
        count += len(seeds)
        rnd += 1
        remaining = remaining[~take]
    if count:
        cgroup, cround, cseed = (np.concatenate(a) for a in (cluster_group, cluster_round, cluster_seed))
    else:
        cgroup = cround = cseed = np.zeros(0, np.int64)
    # New vertices in 0.6's order: by key, then by cluster within the key.
    new_order = np.lexsort((cround, cgroup))
    new_id = np.empty(count, np.int64)
    new_id[new_order] = np.arange(count)
    corner_vertex = np.empty(3 * m_tri, np.int64)
    corner_vertex[order] = new_id[cluster]
    source = idx.ravel()[order[cseed[new_order]]]

    new_indices = corner_vertex.reshape(-1, 3)
    index_type = np.int32 if count < 2 ** 31 else np.int64
    new_positions = p[source]
    return {"positions": new_positions, "uvs": None if uv is None else uv[source],
            "indices": new_indices.astype(index_type),
            "normals": angle_weighted_normals(new_positions, new_indices, to_world), "source": source}

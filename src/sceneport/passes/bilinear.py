"""pbrt-v4 bilinear patch meshes as triangle meshes.

pbrt-v4 shapes.h BilinearPatch: the four vertices of a patch are p00, p10,
p01, p11 (in that order in `indices`); p(u, v) = lerp(u, lerp(v, p00, p01),
lerp(v, p10, p11)); uv and N, when given per vertex, are interpolated the same
way; without uv, (u, v) is the patch's own parameter. The surface normal is
cross(dp/du, dp/dv), turned toward N when N is given.

A planar patch is exactly two triangles (a planar bilinear patch is the
quadrilateral: the interpolation is affine along every line, and the
triangles (p00 p10 p11), (p00 p11 p01) cover it). A non-planar patch is a
curved surface: tessellated into an n x n grid of its points.
"""

from __future__ import annotations

import numpy as np

from ..scene import shapes as S


def _bilerp(c00, c10, c01, c11, u, v):
    """pbrt's order: lerp over u of (lerp over v) - corners (k, d), u, v (m,)."""
    u, v = u[:, None], v[:, None]
    return (1 - u) * ((1 - v) * c00 + v * c01) + u * ((1 - v) * c10 + v * c11)


def is_planar(p00, p10, p01, p11, rel_tol: float = 1e-6) -> bool:
    n = np.cross(p10 - p00, p01 - p00)
    scale = max(np.linalg.norm(p10 - p00), np.linalg.norm(p01 - p00), np.linalg.norm(p11 - p00), 1e-300)
    nn = np.linalg.norm(n)
    if nn <= 1e-12 * scale * scale:  # degenerate corner: test against the other diagonal's triangle
        n = np.cross(p11 - p10, p01 - p10)
        nn = np.linalg.norm(n)
        if nn <= 1e-12 * scale * scale:
            return True
    return abs(np.dot(p11 - p00, n / nn)) <= rel_tol * scale


def triangulate(positions, indices, uvs=None, normals=None, grid: int = 8) -> tuple[S.MeshData, int]:
    """A triangle mesh for the bilinear patches `indices` (k, 4) over
    `positions`; returns it and the number of non-planar patches (each made
    of grid x grid quads)."""
    P = np.asarray(positions, dtype=np.float64)
    idx = np.asarray(indices, dtype=np.int64).reshape(-1, 4)
    UV = None if uvs is None else np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
    N = None if normals is None else np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    out_p, out_uv, out_n, out_tri = [], [], [], []
    base = 0
    curved = 0
    # uv of the patch's own parameter at its corners, in the order p00 p10 p01 p11
    corner_uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    for quad in idx:
        c = P[quad]
        if is_planar(*c):
            u, v = corner_uv[:, 0], corner_uv[:, 1]
            tris = np.array([[0, 1, 3], [0, 3, 2]])
        else:
            curved += 1
            g = np.linspace(0.0, 1.0, grid + 1)
            vv, uu = np.meshgrid(g, g, indexing="ij")  # row = v, column = u
            u, v = uu.ravel(), vv.ravel()
            w = grid + 1
            i, j = np.meshgrid(np.arange(grid), np.arange(grid), indexing="ij")
            a = (i * w + j).ravel()
            b, cc, d = a + 1, a + w, a + w + 1  # (u+, v), (u, v+), (u+, v+)
            tris = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, cc], -1)])
        out_p.append(_bilerp(*c, u, v))
        if UV is not None:
            out_uv.append(_bilerp(*UV[quad], u, v))
        else:
            out_uv.append(np.stack([u, v], -1))
        if N is not None:
            n = _bilerp(*N[quad], u, v)
            out_n.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300))
        out_tri.append(tris + base)
        base += len(u)
    mesh = S.MeshData(np.concatenate(out_p), np.concatenate(out_tri),
                      np.concatenate(out_n) if N is not None else None, np.concatenate(out_uv))
    return mesh, curved

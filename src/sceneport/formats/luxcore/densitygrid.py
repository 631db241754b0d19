"""LuxCore's and LuxRender v1's `densitygrid` texture placed as a canonical
grid box, and back.

The lookup (LuxCore src/slg/textures/densitygrid.cpp GetSpectrumValue; LuxRender
v1 textures/densitygrid.h Evaluate, the same code): the 3D mapping gives
P = world_to_texture * p; x = P.x * nx, vx = floor(x), and the value is the
trilinear blend of D(vx) and D(vx + 1) with weight x - vx. Sample i therefore
sits at P = i / n, the low corner of its cell, where pbrt's and Mitsuba 3's
grids put sample i at the cell centre (i + 0.5) / n of the box p0-p1
(pbrt-v4 util/containers.h SampledGrid::Lookup, mitsuba3 src/volumes/grid.cpp).
So the LuxCore texture space [0, 1) is the canonical box shifted by half a
cell: canonical p0 = -0.5 / n, p1 = 1 - 0.5 / n in texture space.
"""

from __future__ import annotations

import numpy as np


def box_in_texture_space(shape_zyx) -> tuple[tuple, tuple]:
    """The canonical (p0, p1) of a densitygrid of (nz, ny, nx) samples, in
    its texture space."""
    n = np.array(shape_zyx[::-1], dtype=np.float64)
    return tuple(float(v) for v in -0.5 / n), tuple(float(v) for v in 1.0 - 0.5 / n)


def canonical_grid(density: np.ndarray, wrap: str):
    """(density, p0, p1) in texture space of a densitygrid read with `wrap`.

    With "clamp" the grid is the same n samples, the box shifted by half a
    cell: exact everywhere inside the box, and where LuxCore clamps beyond
    it, so do Mitsuba 3 and the box's interior (what the writer writes).
    With the other modes ("repeat", LuxCore's and LuxRender's default,
    "black", "white") the grid fills texture space [0, 1) only, and its last
    cell holds the last sample (D(n) clamped to D(n - 1)): one more sample,
    a copy of the last, on the high side of each axis makes the canonical
    grid equal to LuxCore's on all of [0, 1]^3 (for a 1-cell grid, the
    constant it is over the whole cube, not over half of it)."""
    if wrap == "clamp":
        p0, p1 = box_in_texture_space(density.shape)
        return density, p0, p1
    n = np.array(density.shape[::-1], dtype=np.float64)
    padded = np.pad(density, ((0, 1), (0, 1), (0, 1)), mode="edge")
    return padded, tuple(float(v) for v in -0.5 / n), tuple(float(v) for v in 1.0 + 0.5 / n)


def world_to_texture(medium_to_world, p0, p1, shape_zyx) -> np.ndarray:
    """The `mapping.transformation` (world to texture space) that places a
    canonical grid (box p0-p1 of medium space, (nz, ny, nx) samples)."""
    n = np.array(shape_zyx[::-1], dtype=np.float64)
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    cell = (p1 - p0) / n
    tex_to_medium = np.diag([*(p1 - p0), 1.0])
    tex_to_medium[:3, 3] = p0 + cell / 2
    return np.linalg.inv(np.asarray(medium_to_world, dtype=np.float64) @ tex_to_medium)


def step_size(medium_to_world, p0, p1, shape_zyx) -> tuple[float, int]:
    """A ray-marching step of half the smallest cell in world units, and the
    step count that crosses the box's diagonal: LuxCore's heterogeneous volume
    (slg/volumes/heterogenous.cpp) defaults to steps of 1 scene unit, at most
    32, which skips whole cells of a small grid."""
    n = np.array(shape_zyx[::-1], dtype=np.float64)
    m = np.asarray(medium_to_world, dtype=np.float64)[:3, :3]
    edges = m * ((np.asarray(p1, dtype=np.float64) - np.asarray(p0, dtype=np.float64)))[None, :]
    lengths = np.linalg.norm(edges, axis=0)
    size = float(np.min(lengths / n)) / 2
    diagonal = float(np.linalg.norm(edges.sum(axis=1)))
    return size, int(np.ceil(diagonal / size)) + 1

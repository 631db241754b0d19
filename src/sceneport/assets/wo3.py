"""Tungsten's binary mesh format, .wo3.

Layout (tunabrain/tungsten src/core/io/MeshIO.cpp loadWo3/saveWo3, with
Vertex.hpp and Triangle.hpp), little-endian, no header:

    uint64 vertex count, then per vertex: float32 pos[3], normal[3], uv[2]
    uint64 triangle count, then per triangle: uint32 v0, v1, v2, int32 material

uvs are Tungsten's, whose v = 0 is the bottom row of an image
(BitmapTexture.cpp looks up ``1 - uv.y``): the canonical convention, kept as
is.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import SceneError

_VERTEX = np.dtype([("pos", "<f4", 3), ("normal", "<f4", 3), ("uv", "<f4", 2)])
_TRIANGLE = np.dtype([("v", "<u4", 3), ("material", "<i4")])


def read_wo3(path: str) -> dict:
    """The arrays of a .wo3 file: positions, normals, uvs, indices, face_ids
    (Tungsten's per-triangle material index, -1 for none)."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise SceneError(f"{path}: not a .wo3 mesh: file too short")
    nv = int(np.frombuffer(data, "<u8", 1, 0)[0])
    end_v = 8 + nv * _VERTEX.itemsize
    if end_v + 8 > len(data):
        raise SceneError(f"{path}: truncated .wo3 mesh: {nv} vertices announced, file is {len(data)} bytes")
    verts = np.frombuffer(data, _VERTEX, nv, 8)
    nt = int(np.frombuffer(data, "<u8", 1, end_v)[0])
    end_t = end_v + 8 + nt * _TRIANGLE.itemsize
    if end_t != len(data):
        raise SceneError(f"{path}: malformed .wo3 mesh: {nt} triangles announced, "
                         f"{len(data) - end_v - 8} bytes of triangle data")
    tris = np.frombuffer(data, _TRIANGLE, nt, end_v + 8)
    indices = tris["v"].astype(np.int64)
    if nt and int(indices.max()) >= nv:
        raise SceneError(f"{path}: .wo3 mesh index {int(indices.max())} out of range for {nv} vertices")
    return {
        "positions": verts["pos"].astype(np.float64),
        "normals": verts["normal"].astype(np.float64),
        "uvs": verts["uv"].astype(np.float64),
        "indices": indices,
        "face_ids": tris["material"].astype(np.int64),
    }


def write_wo3(path: str, positions, indices, normals=None, uvs=None, face_ids=None) -> None:
    """Write a .wo3 file (missing normals and uvs are written as zeros, which
    Tungsten recomputes or ignores: TriangleMesh.cpp `smooth` false)."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    indices = np.asarray(indices).reshape(-1, 3)
    verts = np.zeros(len(positions), _VERTEX)
    verts["pos"] = positions
    if normals is not None:
        verts["normal"] = np.asarray(normals).reshape(-1, 3)
    if uvs is not None:
        verts["uv"] = np.asarray(uvs).reshape(-1, 2)
    tris = np.zeros(len(indices), _TRIANGLE)
    tris["v"] = indices
    tris["material"] = -1 if face_ids is None else np.asarray(face_ids).reshape(-1)
    with open(path, "wb") as f:
        f.write(np.uint64(len(verts)).astype("<u8").tobytes())
        f.write(verts.tobytes())
        f.write(np.uint64(len(tris)).astype("<u8").tobytes())
        f.write(tris.tobytes())

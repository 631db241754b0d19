"""LuxCore's `subdiv` shape as the triangles LuxCore renders, for every target.

LuxCore src/slg/shapes/subdiv.cpp (ApplySubdiv) hands the source mesh to
OpenSubdiv with Sdc::SCHEME_LOOP and VTX_BOUNDARY_EDGE_AND_CORNER, marks every
vertex of a boundary edge as a corner of sharpness 10, refines uniformly
`maxlevel` times and keeps the refined points of the last level (no
projection to the limit surface); normals and uvs, when the mesh has them, go
through the same stencils as the points. So, per level:
- interior old vertices: Loop's own mask, ``(1 - n*beta) p + beta * sum(ring)``
  with ``beta = (5/8 - (3/8 + cos(2 pi/n)/4)^2) / n`` (OpenSubdiv
  sdc/loopScheme.h; the same as pbrt's Warren weights at valence 3 and 6 only);
- boundary vertices: corners, they do not move (for 10 levels: the sharpness
  goes down by one per level, more levels than that are rare and not modelled);
- new edge vertices: ``3/8 (a + b) + 1/8 (c + d)`` inside, the midpoint on
  the boundary (as pbrt).
pbrt's loopsubdiv differs (passes/subdivide.py): Warren's weights, smoothed
boundaries (3/4, 1/8, 1/8), and every vertex pushed to its limit position with
limit normals. The face split and numbering are pbrt's (`subdivide.refine`),
which OpenSubdiv's uniform refinement matches up to the order of vertices.
"""

from __future__ import annotations


import numpy as np

from ..diagnostics import Diagnostics
from ..scene import shapes as S
from ..scene.scene import Scene
from .subdivide import SubdivisionError, Topology, check_manifold, refine


def _loop_beta(valence: np.ndarray) -> np.ndarray:
    n = np.maximum(valence.astype(np.float64), 1.0)
    return (0.625 - (0.375 + 0.25 * np.cos(2.0 * np.pi / n)) ** 2) / n


def _refine_values(values: np.ndarray, faces: np.ndarray, topo: Topology):
    """One uniform level of LuxCore's rules for per-vertex `values` (n, 3)."""
    out, children, twin = refine(values, faces, topo)  # odd vertices and faces as pbrt
    ring, _ = topo.neighbour_sums(values)
    n = topo.valence[:, None].astype(np.float64)
    beta = _loop_beta(topo.valence)[:, None]
    out[:len(values)] = np.where(topo.boundary[:, None], values, (1 - n * beta) * values + beta * ring)
    return out, children, twin


def opensubdiv_loop(mesh: S.MeshData, levels: int) -> S.MeshData:
    """The mesh LuxCore renders for a `subdiv` shape of `mesh` with `maxlevel`
    = `levels`: positions, and normals and uvs when the mesh has them, refined
    alike. Raises SubdivisionError on a mesh that is not manifold."""
    p = np.asarray(mesh.positions, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(mesh.indices, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise SubdivisionError("the control mesh has no faces")
    arrays = {"positions": p}
    if mesh.normals is not None:
        arrays["normals"] = np.asarray(mesh.normals, dtype=np.float64).reshape(-1, 3)
    if mesh.uvs is not None:  # padded to 3 columns for the shared refinement
        uv = np.asarray(mesh.uvs, dtype=np.float64).reshape(-1, 2)
        arrays["uvs"] = np.concatenate([uv, np.zeros((len(uv), 1))], axis=1)
    used = np.zeros(len(p), dtype=bool)
    used[faces.reshape(-1)] = True
    if not used.all():  # unused vertices cannot change the surface
        new_index = np.cumsum(used) - 1
        arrays = {k: v[used] for k, v in arrays.items()}
        faces = new_index[faces]
    check_manifold(faces, len(arrays["positions"]))
    topo = Topology(faces, len(arrays["positions"]))
    for _ in range(max(0, int(levels))):
        refined = {k: _refine_values(v, faces, topo) for k, v in arrays.items()}
        _, faces, twin = refined["positions"]
        arrays = {k: r[0] for k, r in refined.items()}
        topo = Topology(faces, len(arrays["positions"]), twin)
    normals = arrays.get("normals")
    if normals is not None:
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = normals / np.where(length > 0, length, 1.0)
    uvs = arrays["uvs"][:, :2] if "uvs" in arrays else None
    return S.MeshData(positions=arrays["positions"], indices=faces.astype(np.int32), normals=normals, uvs=uvs)


def refine_luxcore_subdivs(scene: Scene, target: str, diagnostics: Diagnostics) -> Scene:
    """The scene (a shallow copy) with every `SubdivisionSurface` of rule
    ``"luxcore"`` replaced by the `TriangleMesh` LuxCore renders for it, so
    that every target (LuxCore too: passes/subdivide.py would refine it with
    pbrt's rule, and pyluxcore 2.11 aborts on its own subdiv of a mesh with
    uvs) gets LuxCore's surface. A control mesh shared by several shapes is
    refined once."""
    if not any(isinstance(s, S.SubdivisionSurface) and s.rule == "luxcore" for s in scene.all_shapes()):
        return scene
    from .meshes import as_triangle_mesh, map_shapes, mesh_key
    done: dict[tuple, S.MeshData | SubdivisionError] = {}

    def convert(shape: S.Shape) -> S.Shape:
        if not (isinstance(shape, S.SubdivisionSurface) and shape.rule == "luxcore"):
            return shape
        key = (mesh_key(shape.mesh), shape.levels)
        what = f"shape '{shape.name}'"
        if key not in done:
            try:
                done[key] = opensubdiv_loop(shape.mesh, shape.levels)
                diagnostics.add("asset", f"{what}: LuxCore subdiv refined {shape.levels} level(s) as LuxCore does "
                                f"(OpenSubdiv Loop, no limit projection): {len(done[key].indices)} triangles",
                                severity="note", formats=(target,))
            except SubdivisionError as e:
                done[key] = e
                diagnostics.add("approximated", f"{what}: written unsubdivided: its mesh cannot be "
                                f"Loop-subdivided ({e})", formats=(target,))
        mesh = done[key]
        if isinstance(mesh, SubdivisionError):
            mesh = shape.mesh
        return as_triangle_mesh(shape, mesh)

    return map_shapes(scene, convert)

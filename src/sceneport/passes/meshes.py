"""Mesh passes: one mesh shared by several shapes is converted once.

Writers key the mesh files they write by the `MeshData` object (the pbrt
writer's ``mesh_files[id(mesh)]``), so two shapes holding two equal
`MeshData` objects get two files. Readers make one `MeshData` per shape that
names a file (a Mitsuba scene that uses ``mesh.serialized`` ten times makes
ten). `share_meshes` makes shapes with the same mesh hold the same object:

- an unloaded PLY mesh is the whole file: the same ``source_file`` is the
  same mesh, and it stays unloaded (a writer may copy the file);
- any other mesh is compared by content: a SHA-256 of its arrays (positions,
  indices, normals, uvs, tangents, face_ids with their dtypes and shapes).
  This loads it; the writer loads it anyway to convert it. An OBJ part or a
  ``.serialized`` shape index is thus told apart from another part of the
  same file by what it holds, without a key in the model.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Diagnostics
from ..scene import shapes as S
from ..scene.scene import Scene


def map_shapes(scene: Scene, convert) -> Scene:
    """A shallow copy of `scene` whose shapes, top-level and in groups, are
    `convert(shape)`; the input is not changed."""
    import copy
    import dataclasses
    out = copy.copy(scene)
    out.shapes = [convert(s) for s in scene.shapes]
    out.groups = {name: dataclasses.replace(g, shapes=[convert(s) for s in g.shapes])
                  for name, g in scene.groups.items()}
    return out


def as_triangle_mesh(shape: S.Shape, mesh: S.MeshData) -> S.TriangleMesh:
    """`mesh` as a TriangleMesh with everything else of `shape` (transform,
    material, emission, media, name, orientation)."""
    import dataclasses
    return S.TriangleMesh(**{f.name: getattr(shape, f.name) for f in dataclasses.fields(S.Shape)}, mesh=mesh)


def triangle_subset(mesh, triangles) -> dict:
    """Some triangles of a mesh with only the vertices they use.

    `mesh` is a `MeshData` or a dict of its arrays (missing keys are None);
    `triangles` picks the triangles, as a bool per triangle or as their
    numbers (in the order wanted). Returns a dict of the `MeshData` arrays:
    the vertices used, in their original order; ``indices`` renumbered, in
    the dtype of the input's; ``face_ids`` of the triangles kept; None for
    an array the mesh does not have. Used where a reader splits one mesh
    into several shapes (by material, by medium side)."""
    get = mesh.get if isinstance(mesh, dict) else (lambda name: getattr(mesh, name))
    indices = np.asarray(get("indices")).reshape(-1, 3)
    kept = indices[triangles]
    used, local = np.unique(kept.ravel(), return_inverse=True)
    out = {"indices": local.reshape(-1, 3).astype(indices.dtype)}
    for name in ("positions", "normals", "uvs", "tangents"):
        a = get(name)
        out[name] = None if a is None else np.asarray(a)[used]
    face_ids = get("face_ids")
    out["face_ids"] = None if face_ids is None else np.asarray(face_ids)[triangles]
    return out


def mesh_key(mesh: S.MeshData) -> tuple:
    if not mesh.loaded and mesh.source_file and mesh.source_format == "ply":
        return ("ply-file", mesh.source_file)
    import hashlib  # only meshes that may be equal are hashed (start-up time)
    h = hashlib.sha256()
    for name in S.MeshData._FIELDS:
        a = getattr(mesh, name)
        if a is None:
            h.update(f"{name}:none;".encode())
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(memoryview(a.reshape(-1).view(np.uint8)))
    return ("content", h.hexdigest())


def _shape_signature(mesh: S.MeshData) -> tuple:
    """What two equal meshes must share, cheap to get: the file of an
    unloaded PLY, else the shapes and types of the arrays."""
    if not mesh.loaded and mesh.source_file and mesh.source_format == "ply":
        return ("ply-file", mesh.source_file)
    return tuple(None if a is None else (a.dtype.str, a.shape)
                 for a in (getattr(mesh, name) for name in S.MeshData._FIELDS))


def share_meshes(scene: Scene, diagnostics: Diagnostics) -> Scene:
    """Shapes with equal meshes hold one `MeshData` object (in place; the
    pipeline runs passes on a copy). A note says how many were merged. Only
    meshes whose array shapes match another's are hashed: a scene's one big
    mesh costs nothing here."""
    meshes: dict[int, S.MeshData] = {}
    for shape in scene.all_shapes():
        if isinstance(shape, S.TriangleMesh):
            meshes.setdefault(id(shape.mesh), shape.mesh)
    by_signature: dict[tuple, list[int]] = {}
    for key, mesh in meshes.items():
        by_signature.setdefault(_shape_signature(mesh), []).append(key)
    keys: dict[int, tuple] = {}
    for signature, ids in by_signature.items():
        for i in ids:
            keys[i] = mesh_key(meshes[i]) if len(ids) > 1 else ("alone", i)
    first: dict[tuple, S.MeshData] = {}
    uses: dict[tuple, int] = {}
    for shape in scene.all_shapes():
        if not isinstance(shape, S.TriangleMesh):
            continue
        key = keys[id(shape.mesh)]
        uses[key] = uses.get(key, 0) + 1
        if key in first:
            shape.mesh = first[key]
        else:
            first[key] = shape.mesh
    merged = sum(1 for k in first if uses[k] > 1)
    if merged:
        diagnostics.add("asset", f"{merged} mesh{'es' if merged > 1 else ''} shared by several shapes "
                        "will be converted once", severity="note")
    return scene

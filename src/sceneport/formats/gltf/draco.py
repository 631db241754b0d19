"""KHR_draco_mesh_compression: a primitive's indices and attributes stored as
one Draco-compressed buffer view, decoded with DracoPy (a binding of Google's
Draco decoder).

Khronos KHR_draco_mesh_compression README: the extension names a
`bufferView` with the compressed mesh and maps each glTF attribute name to the
Draco attribute's unique id; the primitive's accessors keep their count,
type and `normalized` and describe the decoded data. The decoded faces are
the primitive's indices (triangles only: Draco's mesh encoding).
"""

from __future__ import annotations

import numpy as np

from ...diagnostics import SceneError, SourceLoc


def decode_mesh(data: bytes, where: SourceLoc):
    """The decoded Draco mesh of a buffer view's bytes."""
    try:
        import DracoPy
    except ImportError:
        raise SceneError("install DracoPy to read Draco-compressed meshes (KHR_draco_mesh_compression)",
                         where) from None
    try:
        mesh = DracoPy.decode(data)
    except Exception as e:  # DracoPy raises its own and ValueError types for corrupt data
        raise SceneError(f"KHR_draco_mesh_compression: the buffer view is not a Draco mesh ({e})", where) from None
    if not hasattr(mesh, "faces"):
        raise SceneError("KHR_draco_mesh_compression: the buffer view holds a Draco point cloud, not a mesh", where)
    return mesh


def attribute(mesh, unique_id, name: str, where: SourceLoc) -> np.ndarray:
    """The decoded values of the Draco attribute `unique_id`, shape (points, components)."""
    found = mesh.get_attribute_by_unique_id(unique_id) if isinstance(unique_id, int) else None
    if found is None:
        raise SceneError(f"KHR_draco_mesh_compression: {name} names Draco attribute {unique_id}, which the "
                         "compressed mesh does not have", where)
    values = np.asarray(found["data"])
    return values.reshape(len(values), -1)


def indices(mesh) -> np.ndarray:
    return np.asarray(mesh.faces, dtype=np.int64).reshape(-1)

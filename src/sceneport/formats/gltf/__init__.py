"""glTF 2.0 (.gltf, .glb): importer only."""

from __future__ import annotations

import re

from .. import Format, register

_HINT = re.compile(r'"asset"\s*:\s*\{[^}]*"version"\s*:\s*"2\.')

STATUS = {
    "files": ".gltf with external or data-URI buffers, .glb",
    "scene": "default scene, node hierarchy (matrix or TRS), meshes (all primitives, triangles/strips/fans)",
    "materials": "metallic-roughness as principled; KHR_materials_emissive_strength, _ior, _transmission",
    "lights": "KHR_lights_punctual (point, spot, directional); a default environment when none",
    "cameras": "perspective (yfov, vertical), orthographic; a default camera when none",
    "not yet": "sparse accessors, skins, morph targets, animations, KHR_texture_transform, metallicRoughnessTexture",
}


def _read(path, diagnostics):
    from .read import read
    return read(path, diagnostics)


def _sniff(head: str) -> bool:
    return head.startswith("glTF") or bool(_HINT.search(head))


register(Format("gltf", (".gltf", ".glb"), "glTF 2.0 asset (import only)", _read, None, _sniff, STATUS))

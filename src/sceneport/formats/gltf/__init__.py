"""glTF 2.0 (.gltf, .glb): importer only."""

from __future__ import annotations

import re

from .. import Format, register

_HINT = re.compile(r'"asset"\s*:\s*\{[^}]*"version"\s*:\s*"2\.')

STATUS = {
    "files": ".gltf with external or data-URI buffers, .glb",
    "scene": "default scene, node hierarchy (matrix or TRS), meshes (all primitives, triangles/strips/fans)",
    "meshes": "sparse and normalized/integer accessors (KHR_mesh_quantization), the uv set a material names, "
              "KHR_draco_mesh_compression (DracoPy); EXT_meshopt_compression: uncompressed fallback only; "
              "morph targets at their default weights and skins at the rest pose (POSITION, NORMAL, TANGENT xyz)",
    "materials": "metallic-roughness as principled (metallicRoughnessTexture B/G channels, KHR_texture_transform); "
                 "KHR_materials_emissive_strength, _ior, _transmission, _specular, _clearcoat, _sheen, _volume "
                 "(an absorbing medium), _unlit (emission on black), _anisotropy (principled anisotropic), "
                 "_diffuse_transmission (thin principled diff_trans), _variants (the default materials); "
                 "EXT_texture_webp (as PNG); KHR_texture_basisu: its fallback image only",
    "lights": "KHR_lights_punctual (point, spot, directional; cd and lx / 683 as Blender exports watts); "
              "a default environment when none",
    "cameras": "perspective (yfov, vertical), orthographic; a default camera when none",
    "not yet": "animations (the rest pose is read), KHR_materials_iridescence and _dispersion (reported), "
               "KTX2/Basis Universal decoding, EXT_meshopt_compression decoding, emissive/transmission/"
               "extension textures (their factors are used)",
}


def _read(path, diagnostics):
    from .read import read
    return read(path, diagnostics)


def _sniff(head: str) -> bool:
    return head.startswith("glTF") or bool(_HINT.search(head))


register(Format("gltf", (".gltf", ".glb"), "glTF 2.0 asset (import only)", _read, None, _sniff, STATUS))

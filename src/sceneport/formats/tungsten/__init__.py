"""Tungsten JSON scenes (tunabrain/tungsten): reader and writer.

The reader and writer are imported on first use, so that loading the
registry stays cheap."""

from __future__ import annotations

import re

from .. import Format, register

# A Tungsten scene is a JSON object with these top-level arrays/objects.
_HINT = re.compile(r'^\s*\{.*"(primitives|bsdfs)"\s*:', re.S)

STATUS = {
    "camera": "pinhole, thinlens, equirectangular (cubemap read as pinhole)",
    "bsdfs": "lambert, oren_nayar, plastic, rough_plastic, conductor, rough_conductor, dielectric, "
             "rough_dielectric, thinsheet, mirror, mixed, transparency, null, forward, diffuse_transmission; "
             "others kept as unknown",
    "primitives": "mesh (.wo3, .obj), quad, disk, sphere, cube, cylinder, point, infinite_sphere, skydome, "
                  "curves (.fiber, .hair, .obj), instances (inline; binary instance files not read)",
    "textures": "bitmap, checker, constant; disk, blade, ies kept by name",
    "media": "homogeneous; others kept as unknown",
    "not yet": "per-triangle bsdf lists, binary instance files, voxel media",
}


def _read(path, diagnostics):
    from .read import read
    return read(path, diagnostics)


def _write(scene, out, diagnostics, main_name):
    from .write import write
    return write(scene, out, diagnostics, main_name)


register(Format("tungsten", (".json",), "Tungsten JSON scene", _read, _write,
                lambda head: bool(_HINT.search(head)), STATUS))

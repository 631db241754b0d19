"""LuxRender v1: `.lxs` scenes with `.lxm`/`.lxo`/`.lxv` includes."""

from __future__ import annotations

import re

from .. import Format, register

# Directives pbrt does not have, or LuxRender's Film/material vocabulary.
_LUX_HINT = re.compile(r'^\s*(SurfaceIntegrator|VolumeIntegrator|MakeNamedVolume|LightGroup|PortalShape|Renderer|'
                       r'Interior|Exterior)\b|Film\s+"fleximage"|"string type"\s*\[\s*"(matte|glossy|glass2|metal2)"',
                       re.M)

STATUS = {
    "camera": "perspective (thin lens), orthographic, environment; realistic kept",
    "materials": "matte, glossy (substrate, plastic), glass, roughglass, glass2, metal (presets, nk files), metal2 "
                 "(fresnelcolor, fresnelname), mirror, mattetranslucent, mix, doubleside, null; shinymetal, carpaint, "
                 "velvet, cloth, scatter, layered, glossytranslucent, glossycoating kept for LuxRender only",
    "textures": "imagemap, constant, scale, mix, checkerboard, blackbody; procedural ones kept by name",
    "lights": "area (power/efficacy), point, spot, distant, infinite, sun, sky, sky2, sunsky, sunsky2",
    "shapes": "trianglemesh, mesh (tri+quad), plymesh, sphere, disk, cylinder, loopsubdiv; others kept",
    "media": "homogeneous, clear (MakeNamedVolume, Interior/Exterior)",
    "not yet": "region Volume, PortalShape, light groups, MotionInstance, tone mapping for other targets",
}


# The reader and the writer are imported on first use (start-up time).
def _reader(path, diagnostics):
    from . import read as _read
    return _read.read(path, diagnostics)


def _writer(scene, out, diagnostics, main_name):
    from . import write as _write
    return _write.write(scene, out, diagnostics, main_name)


register(Format("luxrender", (".lxs", ".lxm", ".lxo", ".lxv"), "LuxRender v1 scene (Include of .lxm/.lxo/.lxv)",
                _reader, _writer, lambda head: bool(_LUX_HINT.search(head)), STATUS))

"""LuxCoreRender SDL: a .cfg render configuration and its .scn scene."""

from __future__ import annotations

import re

from .. import Format, register

_HINT = re.compile(r"^\s*(scene\.(camera|materials|objects|shapes|textures|lights|volumes|file)\.?|"
                   r"film\.(width|height|imagepipelines?)|renderengine\.type)", re.M)

STATUS = {
    "camera": "perspective (thin lens), orthographic, environment; screen window and the mirror",
    "materials": "matte, roughmatte, mirror, glass, archglass, roughglass, glossy2, metal2 (presets, "
                 "fresnel textures, n/k), mix, null, mattetranslucent, twosided, disney; others kept as unknown",
    "textures": "imagemap, constfloat1/3, scale, mix, checkerboard2d/3d; procedural ones kept by name",
    "lights": "sky2, sun, infinite, constantinfinite, point, spot, distant, sharpdistant, material emission",
    "shapes": "PLY and inline meshes, strands (.hair), scene.shapes + scene.objects with transformation",
    "media": "clear, homogeneous; others kept as unknown",
    "not yet": "heterogeneous volumes, the shape modifiers (subdiv, displacement, ...), legacy 1.x lights",
}


# The reader and the writer are imported on first use (start-up time).
def _reader(path, diagnostics):
    from . import read as _read
    return _read.read(path, diagnostics)


def _writer(scene, out, diagnostics, main_name="scene.cfg"):
    from . import write as _write
    return _write.write(scene, out, diagnostics, main_name)


register(Format("luxcore", (".cfg", ".scn"), "LuxCoreRender SDL (.cfg + .scn)", _reader, _writer,
                lambda head: bool(_HINT.search(head)), STATUS))

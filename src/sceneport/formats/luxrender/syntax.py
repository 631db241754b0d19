"""The LuxRender v1 `.lxs` syntax: pbrt's tokens and parameter lists
(reused from `formats.pbrt.parser`), with LuxRender's own directive set.

Directives and their positional arguments follow LuxRender's lexer and
grammar (LuxRender/Lux core/luxparse.y, core/luxlex.l; LuxCore
src/luxcore/luxparser/luxlex.l lists the same keywords). `Include` is
followed relative to the folder of the top-level file, as LuxRender runs
with the scene's folder as the current folder.
"""

from __future__ import annotations

from ..pbrt.parser import Parser

# pbrt.parser.DIRECTIVES' spec letters: 's' string, 'n' number, 'N' 16
# numbers, 'A' a bracketed list of numbers (MotionBegin), '*' a parameter list.
DIRECTIVES = {
    "AttributeBegin": "", "AttributeEnd": "", "TransformBegin": "", "TransformEnd": "",
    "WorldBegin": "", "WorldEnd": "", "Identity": "", "ReverseOrientation": "", "ObjectEnd": "",
    "MotionEnd": "",
    "Translate": "nnn", "Scale": "nnn", "Rotate": "nnnn", "LookAt": "nnnnnnnnn",
    "Transform": "N", "ConcatTransform": "N",
    "CoordinateSystem": "s", "CoordSysTransform": "s", "NamedMaterial": "s",
    "ObjectBegin": "s", "ObjectInstance": "s", "Include": "s", "SearchPath": "s",
    "Interior": "s", "Exterior": "s", "LightGroup": "s*", "PortalInstance": "s",
    "MotionInstance": "snns",
    "Camera": "s*", "Sampler": "s*", "Film": "s*", "PixelFilter": "s*", "Renderer": "s*",
    "SurfaceIntegrator": "s*", "VolumeIntegrator": "s*", "Accelerator": "s*",
    "Shape": "s*", "PortalShape": "s*", "Material": "s*", "LightSource": "s*",
    "AreaLightSource": "s*", "MakeNamedMaterial": "s*", "MakeNamedVolume": "ss*",
    "Volume": "s*", "Texture": "sss*", "MotionBegin": "A",
}


class LxsParser(Parser):
    """`pbrt.parser.Parser` with the `.lxs` directive table; LuxRender has
    `Include` and no `Import`."""

    def __init__(self, path: str, *, read_text=None):
        super().__init__(path, read_text=read_text, directives=DIRECTIVES, includes=("Include",))

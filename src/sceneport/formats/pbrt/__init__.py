"""pbrt-v3 and pbrt-v4: one parser, one reader and one writer for both."""

from __future__ import annotations

import re

from .. import Format, register

_V4_HINT = re.compile(r'^\s*(ColorSpace|Option|Attribute|Import)\b|"(point3|normal3|vector3)\s|'
                      r'"(diffuse|coateddiffuse|conductor|dielectric)"|Film\s+"rgb"', re.M)
_PBRT_HINT = re.compile(r"^\s*(WorldBegin|LookAt|Camera|Film|Shape|AttributeBegin)\b", re.M)

STATUS = {
    "camera": "perspective (thin lens), orthographic, spherical/environment, realistic (kept)",
    "materials": "every v3 and v4 material; uber with Kr/Kt, translucent with Ks, hair, fourier kept as unknown",
    "textures": "imagemap, checkerboard, scale, mix, constant; procedural ones kept by name",
    "lights": "point, spot, distant, infinite (equirect <-> equal-area), goniometric, projection, area",
    "shapes": "trianglemesh, plymesh, sphere, disk, cylinder, loopsubdiv, curve; others kept as unknown",
    "media": "homogeneous, uniformgrid/heterogeneous; others kept as unknown",
    "instancing": "ObjectBegin/ObjectInstance",
    "not yet": "sun/sky baking, motion for lights, bilinear patches",
}


# The reader and the writer are imported on first use: a conversion from pbrt
# needs only the one, to pbrt only the other (start-up time).
def _reader(version):
    def read(path, diagnostics, version_override=None):
        from . import read as _read
        return _read.read(path, version_override or version, diagnostics)
    return read


def _writer(version):
    def write(scene, out, diagnostics, main_name):
        from . import write as _write
        return _write.write(scene, out, version, diagnostics, main_name)
    return write


register(Format("pbrt-v3", (".pbrt", ".pbrt.gz"), "pbrt-v3 scene (Include)", _reader("pbrt-v3"),
                _writer("pbrt-v3"), lambda head: bool(_PBRT_HINT.search(head)) and not _V4_HINT.search(head),
                STATUS))
register(Format("pbrt-v4", (".pbrt", ".pbrt.gz"), "pbrt-v4 scene (Include, Import)", _reader("pbrt-v4"),
                _writer("pbrt-v4"), lambda head: bool(_V4_HINT.search(head)), STATUS))


def read_detect(path, diagnostics):
    """pbrt of either version, the version decided from the whole content."""
    from . import read as _read
    return _read.read(path, None, diagnostics)

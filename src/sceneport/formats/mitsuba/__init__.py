"""Mitsuba 0.6 and Mitsuba 3 XML: one reader for every version, one writer for both.

The reader (read.py) and the writer (write.py) are imported on first use, so
that loading the registry stays cheap."""

from __future__ import annotations

import re

from .. import Format, register

# <scene version="0.x"> is Mitsuba 0.x, "2.x"/"3.x" is Mitsuba 2/3.
_SCENE_VERSION = re.compile(r"<scene\b[^>]*\bversion\s*=\s*[\"'](\d+)\.", re.S)

STATUS = {
    "status": "reader done; writers in progress",
    "read": "0.x and 2.x/3.x XML: include, default/$name, path, ref/alias (cycle-checked), every transform "
            "element, rgb/srgb/spectrum/blackbody values, every plugin family lowered (see read.py)",
    "read_not_yet": "0.x equally spaced <spectrum> lists; disk/sphere uv orientation (Mitsuba's v = 0 is the "
                    "image top) is not converted (the rectangle's is); textured emission",
    "write_not_yet": "exact 12-triangle boxes are written as meshes, not <cube>; Loop subdivision surfaces "
                     "are written as their control mesh",
}


def _is_version(major_ok):
    def sniff(head: str) -> bool:
        m = _SCENE_VERSION.search(head)
        return bool(m) and major_ok(int(m.group(1)))
    return sniff


def _read(path, diagnostics, defines=None):
    """`defines`: `$name` values overriding the file's <default>s (Mitsuba's -D)."""
    from .read import read
    return read(path, diagnostics, defines)


def _writer(version):
    def write(scene, out, diagnostics, main_name):
        from .write import write as write_mitsuba
        return write_mitsuba(scene, out, version, diagnostics, main_name)
    return write


register(Format("mitsuba-0.6", (".xml",), "Mitsuba 0.5/0.6 scene XML (<scene version=\"0.x\">)",
                _read, _writer("mitsuba-0.6"), _is_version(lambda major: major == 0), STATUS))
register(Format("mitsuba-3", (".xml",), "Mitsuba 2/3 scene XML (<scene version=\"2.x\"/\"3.x\">)",
                _read, _writer("mitsuba-3"), _is_version(lambda major: major >= 2), STATUS))

"""The LuxRender v1 `.lxs` syntax: pbrt's tokens and parameter lists
(reused from `formats.pbrt.parser`), with LuxRender's own directive set.

Directives and their positional arguments follow LuxRender's lexer and
grammar (LuxRender/Lux core/luxparse.y, core/luxlex.l; LuxCore
src/luxcore/luxparser/luxlex.l lists the same keywords). `Include` is
followed relative to the folder of the top-level file, as LuxRender runs
with the scene's folder as the current folder.
"""

from __future__ import annotations

import os
from typing import Iterator

import numpy as np

from ...diagnostics import SceneError, SourceLoc
from ..pbrt.parser import Directive, Parser, ParamSet, Tokenizer, _describe

# Same spec letters as pbrt.parser.DIRECTIVES: 's' string, 'n' number,
# 'N' 16 numbers, '*' a parameter list. 'A' (a bracketed number list) is
# handled here for MotionBegin.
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
    """`pbrt.parser.Parser` with the `.lxs` directive table."""

    def _file(self, path: str, stack: list[str], include_loc: SourceLoc | None) -> Iterator[Directive]:
        if path in stack:
            chain = " -> ".join(os.path.basename(p) for p in stack + [path])
            raise SceneError(f"include cycle: {chain}", include_loc)
        text = self.read_text(path, include_loc)
        self.files.append(path)
        from ...diagnostics import LineIndex
        lines = LineIndex(path, text)
        tok = Tokenizer(text, lines)
        stack = stack + [path]
        while True:
            kind, value, off = tok.next()
            if kind == "eof":
                return
            if kind != "word":
                raise tok.error(f"expected a directive, found {_describe(kind, value)}", off)
            spec = DIRECTIVES.get(value)
            if spec is None:
                raise tok.error(f"unknown directive '{value}'", off)
            if spec == "A":
                d = self._number_list(tok, value, off)
            else:
                d = self._directive(tok, value, spec, off)
            if value == "Include":
                target = d.args[0]
                full = target if os.path.isabs(target) else os.path.join(self.base_dir, target)
                full = os.path.abspath(full)
                if not os.path.exists(full):
                    raise SceneError(f"Include: file not found: '{target}'", lines.loc(d.arg_offsets[0]))
                yield d
                yield from self._file(full, stack, lines.loc(d.arg_offsets[0]))
                continue
            yield d

    def _number_list(self, tok: Tokenizer, name: str, offset: int) -> Directive:
        k, v, off = tok.next()
        if k != "[":
            raise tok.error(f"{name}: expected '[' and a list of numbers, found {_describe(k, v)}", off)
        vals, offs = tok.read_array(off, np.float64)
        if offs is not None:
            out = []
            for (kk, vv), oo in zip(vals, offs):
                try:
                    out.append(float(vv))
                except ValueError:
                    raise tok.error(f"{name}: expected a number, found {_describe(kk, vv)}", oo) from None
            vals = out
        return Directive(name, [list(map(float, vals))], ParamSet(), offset, tok.lines, [off])

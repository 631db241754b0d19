"""Verification: rendering with the installed renderers, image comparison.

`sceneport.verify(scene, targets, outdir, ...)` is this package called as a
function (it runs `run.verify`), so that the API reads as the command does
while the package keeps its modules: `run` (convert, render, compare),
`compare` (metrics), `sheet` (the side-by-side picture) and one harness per
renderer (`rs_pbrt`, `mitsuba`, `luxcore`)."""

from __future__ import annotations

import sys
import types


class _VerifyModule(types.ModuleType):
    def __call__(self, source, targets, outdir, **options):
        from .run import verify
        return verify(source, targets, outdir, **options)


sys.modules[__name__].__class__ = _VerifyModule

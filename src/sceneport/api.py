"""The Python API: read, write, convert. Returns values or raises SceneError;
never prints, never exits."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .diagnostics import Diagnostics, SceneError
from .formats import detect_format, get_format, writable
from .output import Output

if TYPE_CHECKING:  # the model (and numpy) loads with the first reader or writer
    from .scene.scene import Scene


class StrictError(SceneError):
    """Raised by convert(strict=True) when the conversion reported warnings;
    nothing was written."""

    def __init__(self, diagnostics: Diagnostics):
        n = sum(1 for d in diagnostics if d.severity != "note")
        super().__init__(f"{n} warning(s) with --strict; nothing written", None, "strict")
        self.diagnostics = diagnostics


@dataclass
class WriteResult:
    main_file: str  # absolute path of the scene file written
    files: list[str]  # every file written, absolute
    diagnostics: Diagnostics = field(default_factory=Diagnostics)


@dataclass
class ConversionResult:
    scene: Scene
    write: WriteResult
    diagnostics: Diagnostics  # reader's and writer's, in order

    @property
    def main_file(self) -> str:
        return self.write.main_file


def read(path: str, format: str | None = None, *, defines: dict[str, str] | None = None) -> Scene:
    """Read a scene file into the canonical model. `format` names the format
    (e.g. 'pbrt-v3'); None detects it. `defines` gives values to a Mitsuba
    scene's `$name` parameters (Mitsuba's `-D name=value`). The reader's
    diagnostics are in `scene.diagnostics`."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise SceneError(f"no such file: '{path}'")
    if os.path.isdir(path):
        raise SceneError(f"'{path}' is a folder; give the scene file")
    diags = Diagnostics()
    if format is None:
        fmt = detect_format(path)
        if fmt.name in ("pbrt-v3", "pbrt-v4"):
            from .formats.pbrt import read_detect
            return read_detect(path, diags)
    else:
        fmt = get_format(format)
    if fmt.read is None:
        raise SceneError(f"format '{fmt.name}' cannot be read")
    if defines:
        if not fmt.name.startswith("mitsuba"):
            raise SceneError(f"-D values apply to Mitsuba scenes only, not to {fmt.name}")
        return fmt.read(path, diags, defines=defines)
    return fmt.read(path, diags)


def _main_name(scene: Scene, format: str, name: str | None) -> str:
    ext = {"pbrt-v3": ".pbrt", "pbrt-v4": ".pbrt", "mitsuba-0.6": ".xml", "mitsuba-3": ".xml",
           "luxrender": ".lxs", "luxcore": ".cfg", "tungsten": ".json"}.get(format, ".scene")
    if name:
        return name
    stem = "scene"
    if scene.source_files:
        base = os.path.basename(scene.source_files[0])
        if base.lower().endswith(".gz"):
            base = base[:-3]
        # only the extension goes: "p-0.5-60.xml" is the scene "p-0.5-60"
        stem = os.path.splitext(base)[0] or "scene"
    return stem + ext


# Renderers that read a format their own way, for `write(renderer=...)`.
RENDERER_FLAVOURS = {"pbrt-v3": ("rs_pbrt",)}


def write(scene: Scene, outdir: str, format: str, *, force: bool = False, name: str | None = None,
          renderer: str | None = None, _strict: bool = False,
          _protected: list[str] | None = None) -> WriteResult:
    """Write `scene` in `format` into the folder `outdir` (created if needed).
    Nothing is written outside it, nothing existing is overwritten unless
    `force`, and on any error nothing is left behind. `renderer` names the
    renderer the output is for when it reads the format its own way
    ("rs_pbrt": pbrt-v3 with .hdr environment maps)."""
    fmt = get_format(format)
    if fmt.write is None:
        raise SceneError(f"format '{format}' cannot be written (writable: {', '.join(writable())})")
    protected = list(scene.source_files) + list(_protected or [])
    if renderer is not None and renderer not in RENDERER_FLAVOURS.get(format, ()):
        raise SceneError(f"no '{renderer}' flavour of {format} (known: "
                         f"{', '.join(f'{f} for {r}' for f, rs in RENDERER_FLAVOURS.items() for r in rs)})")
    out = Output(os.fspath(outdir), force=force, protected=protected, renderer=renderer)
    diags = Diagnostics()
    main = _main_name(scene, format, name)
    try:
        # The passes are imported only for scenes that need them (start-up time).
        from .scene.shapes import SubdivisionSurface
        if any(getattr(x, "source_format", None) in ("luxcore", "luxrender")
               for x in (*scene.materials.values(), *scene.lights)):
            from .passes.foreign_materials import approximate_foreign  # LuxCore-only materials for other targets
            scene = approximate_foreign(scene, fmt.name, diags)
        if any(isinstance(s, SubdivisionSurface) for s in scene.all_shapes()):
            from .passes.luxcore_subdiv import refine_luxcore_subdivs  # LuxCore's subdiv, as LuxCore refines it
            scene = refine_luxcore_subdivs(scene, fmt.name, diags)
            from .passes.subdivide import subdivide_surfaces  # pbrt's triangles where the target has no loopsubdiv
            scene = subdivide_surfaces(scene, fmt.name, diags)
        if scene.shapes or scene.groups:
            from .passes.meshes import share_meshes  # every writer converts a shared mesh once
            share_meshes(scene, diags)
        fmt.write(scene, out, diags, main)
        if _strict and any(d.severity != "note" for d in list(scene.diagnostics) + list(diags)):
            all_d = Diagnostics()
            all_d.extend(scene.diagnostics)
            all_d.extend(diags)
            raise StrictError(all_d)
        files = out.commit()
    except BaseException:
        out.abort()
        raise
    return WriteResult(out.final_path(main), files, diags)


def convert(input_path: str, outdir: str, to: str, *, from_format: str | None = None, force: bool = False,
            strict: bool = False, name: str | None = None, defines: dict[str, str] | None = None,
            renderer: str | None = None) -> ConversionResult:
    """Read `input_path` and write it as `to` into `outdir`."""
    scene = read(input_path, from_format, defines=defines)
    result = write(scene, outdir, to, force=force, name=name, renderer=renderer, _strict=strict)
    diags = Diagnostics()
    diags.extend(scene.diagnostics)
    diags.extend(result.diagnostics)
    return ConversionResult(scene, result, diags)


def dry_run(scene: Scene, format: str) -> Diagnostics:
    """What writing `scene` as `format` would report, without writing anything."""
    import tempfile
    fmt = get_format(format)
    diags = Diagnostics()
    with tempfile.TemporaryDirectory() as tmp:
        out = Output(os.path.join(tmp, "out"))
        try:
            fmt.write(scene, out, diags, _main_name(scene, format, None))
        finally:
            out.abort()
    return diags


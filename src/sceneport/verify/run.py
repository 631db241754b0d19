"""`sceneport verify`: convert a scene to each target, render the source with
its own renderer and every conversion with its target's, and measure.

Every render uses the same size and samples per pixel, and a linear image
(no tone mapping): the numbers compare radiance, not a display curve. The
conversions are written with the film and sampler set to that size, so the
files under `outdir/<target>/` are the scenes that were rendered.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..diagnostics import SceneError
from . import compare as cmp


@dataclass
class Renderer:
    name: str
    render: Callable  # (scene_file, workdir, width, spp) -> (image, seconds)
    clamps: bool = False  # writes a clamped 8-bit image (rs_pbrt): compare in [0, 1]


# Each takes (scene_file, workdir, width, spp, seed) and returns (image, seconds).
# rs_pbrt has no seed: another seed is another sampler ("random"), which is
# independent of the low-discrepancy ones (see tests/renderers.py noise_floor).

def _rs_pbrt(scene_file, workdir, width, spp, seed):
    from .rs_pbrt import render_rs_pbrt
    return render_rs_pbrt(scene_file, workdir, width, spp, sampler="random" if seed else None)


def _pbrt_v4(scene_file, workdir, width, spp, seed):
    from .rs_pbrt import render_pbrt_v4
    return render_pbrt_v4(scene_file, workdir, width, spp, seed=seed)


def _mitsuba(scene_file, workdir, width, spp, seed):
    from .mitsuba import render_mitsuba
    r = render_mitsuba(str(scene_file), width=width, spp=spp, seed=seed)
    return r.image, r.seconds


# Mitsuba 3 reads 0.x files (it renames their properties) but lacks some 0.6
# plugins and properties; those that change only noise or the output file,
# not the expected image, are swapped or removed in a staged copy of the file.
# Anything else Mitsuba 3 lacks fails the render, and the report says what.
_MITSUBA06_SWAPS = {"sampler": {"halton": "independent", "hammersley": "independent", "sobol": "independent",
                                "ldsampler": "independent"},
                    "film": {"ldrfilm": "hdrfilm"},
                    "integrator": {"bdpt": "path", "mlt": "path", "pssmlt": "path", "erpt": "path",
                                   "photonmapper": "path", "ppm": "path", "sppm": "path", "vpl": "path"}}
_MITSUBA06_ONLY = {"film": {"tonemapMethod", "gamma", "exposure", "key", "burn", "banner", "attachLog",
                            "highQualityEdges", "fileFormat"},
                   "integrator": {"strictNormals", "lightImage", "sampleDirect", "granularity"},
                   "sampler": {"scramble", "dimension"}}


def _mitsuba06(scene_file, workdir, width, spp, seed):
    import xml.etree.ElementTree as ET

    from .rs_pbrt import stage
    root = ET.fromstring(Path(scene_file).read_bytes())
    # 0.6 bitmap.cpp filters "ewa"/"trilinear"; Mitsuba 3 only "bilinear"/"nearest"
    for el in root.iter("string"):
        if el.get("name") in ("filterType", "filter_type") and el.get("value") in ("ewa", "trilinear"):
            el.set("value", "bilinear")
    for el in root.iter("texture"):  # 0.6 bitmap's EWA setting; Mitsuba 3 rejects it
        for child in [c for c in el if c.get("name") == "maxAnisotropy"]:
            el.remove(child)
    for tag, swaps in _MITSUBA06_SWAPS.items():
        for el in root.iter(tag):
            el.set("type", swaps.get(el.get("type", ""), el.get("type", "")))
            for child in list(el):
                if child.get("name") in _MITSUBA06_ONLY.get(tag, ()):
                    el.remove(child)
    staged = stage(Path(scene_file), Path(workdir), ET.tostring(root, encoding="unicode"))
    return _mitsuba(staged, workdir, width, spp, seed)


def _one_row_up(image):
    """LuxCore's image sits one pixel lower than pbrt's and Mitsuba's at every
    resolution (FORMAT-FACTS; a raster offset, not a camera difference).
    Measured on the Bitterli cornell-box at 48 px, 64 spp, against rs_pbrt
    and Mitsuba 3 renders of the same scene: mean abs diff 0.0193 -> 0.0066
    with the row shift (noise 0.0045). The last row is repeated."""
    return np.concatenate([image[1:], image[-1:]])


def _luxcore_root(cfg: str) -> str | None:
    """The folder LuxCore must start in for `cfg`: its names are relative to
    the start folder (LuxCore's convention), which is the .cfg's folder or one
    of its parents (the one where its `scene.file` exists)."""
    import re
    m = re.search(r'^\s*scene\.file\s*=\s*"?([^"\n]+?)"?\s*$', Path(cfg).read_text(errors="replace"), re.M)
    if m is None:
        return None
    folder = Path(cfg).resolve().parent
    for candidate in (folder, *folder.parents):
        if (candidate / m.group(1)).exists():
            return str(candidate)
    return None


def _luxcore(scene_file, workdir, width, spp, seed):
    from .luxcore_process import render  # pyluxcore in a child process: see there
    r = render(str(scene_file), width=width, spp=spp, seed=seed + 1, root=_luxcore_root(str(scene_file)))
    return _one_row_up(r.image), r.seconds


def _luxrender(scene_file, workdir, width, spp, seed):
    from .luxcore_process import render
    r = render(str(scene_file), width=width, spp=spp, seed=seed + 1, lxs=True)
    return _one_row_up(r.image), r.seconds


# The renderer of each format. Mitsuba 3 reads 0.x files itself (it upgrades
# their names); LuxCore reads LuxRender v1 files through ParseLXS.
RENDERERS: dict[str, Renderer] = {
    "pbrt-v3": Renderer("rs_pbrt", _rs_pbrt, clamps=True),
    "pbrt-v4": Renderer("pbrt-v4", _pbrt_v4),
    "mitsuba-3": Renderer("mitsuba 3", _mitsuba),
    "mitsuba-0.6": Renderer("mitsuba 3 (0.6 file)", _mitsuba06),
    "luxcore": Renderer("luxcore", _luxcore),
    "luxrender": Renderer("luxcore ParseLXS", _luxrender),
}


AGREE_NOISE_FACTOR = 2.0
AGREE_MEAN_RATIO = 0.05


@dataclass
class Render:
    """One render: `status` is ok, no-renderer, convert-failed or render-failed."""

    label: str
    format: str
    status: str = "ok"
    message: str = ""
    scene_file: str | None = None
    seconds: float | None = None
    convert_seconds: float | None = None
    image: np.ndarray | None = None
    clamped: bool = False  # the renderer clamps to [0, 1]
    metrics: dict | None = None
    diagnostics: dict = field(default_factory=dict)  # counts by code

    def to_json(self) -> dict:
        d = {k: v for k, v in dataclasses.asdict(self).items() if k != "image"}
        return d


@dataclass
class Verification:
    source: str
    source_format: str
    width: int
    spp: int
    reference: Render
    targets: list[Render]
    sheet: str | None = None
    report: str | None = None

    def to_json(self) -> dict:
        return {"source": self.source, "source_format": self.source_format, "width": self.width,
                "spp": self.spp, "reference": self.reference.to_json(),
                "targets": [t.to_json() for t in self.targets], "sheet": self.sheet}


def _render(fmt: str, scene_file: str, workdir: Path, width: int, spp: int, r: Render,
            seed: int = 0) -> Render:
    renderer = RENDERERS.get(fmt)
    if renderer is None:
        r.status, r.message = "no-renderer", f"no renderer for {fmt} is known"
        return r
    r.label = f"{r.label} [{renderer.name}]"
    r.clamped = renderer.clamps
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        r.image, r.seconds = renderer.render(scene_file, workdir, width, spp, seed)
    except ImportError as e:
        r.status, r.message = "no-renderer", f"{renderer.name} is not installed ({e})"
    except Exception as e:  # a renderer's failure is a result to report, not a crash
        missing = type(e).__name__ in ("RendererMissing", "LuxCoreUnavailable", "MitsubaUnavailable")
        r.status = "no-renderer" if missing else "render-failed"
        r.message = str(e).strip()[-2000:] or type(e).__name__
    return r


def _small(scene, width: int, spp: int):
    """A shallow copy of `scene` whose film is `width` wide (aspect kept, no
    crop) and whose sampler takes `spp` samples."""
    opts = scene.options
    height = max(1, round(width * opts.film.height / opts.film.width))
    small = copy.copy(scene)
    small.options = dataclasses.replace(
        opts, film=dataclasses.replace(opts.film, width=width, height=height, crop=None),
        sampler=dataclasses.replace(opts.sampler, spp=spp))
    return small


def verify(source: str, targets: list[str], outdir: str, *, width: int = 64, spp: int = 16,
           reference_image: str | None = None, source_format: str | None = None,
           force: bool = False, noise: bool = True) -> Verification:
    """Convert `source` to each of `targets` under `outdir`, render everything,
    compare each target's render with the source's. With `noise`, the source
    is rendered a second time with another seed, and the difference of the two
    (`reference.metrics`) is the noise level the targets' numbers compare
    with. Writes
    `outdir/verify.json` and `outdir/verify.png`. A conversion or render that
    fails is reported in its `Render`, never raised; a source that cannot be
    read raises `SceneError`."""
    from .. import api
    from ..assets.images import read_image

    out = Path(outdir)
    if out.exists() and any(out.iterdir()) and not force:
        raise SceneError(f"output folder '{outdir}' is not empty (use --force to replace its contents)")
    scene = api.read(source, source_format)
    fmt = scene.source_format
    work = out / "work"

    ref = Render(label=f"source {fmt}", format=fmt, scene_file=source)
    if reference_image:
        ref.label = f"reference {os.path.basename(reference_image)}"
        ref.image = np.asarray(read_image(reference_image), np.float32)[..., :3]
    else:
        _render(fmt, source, work / "source", width, spp, ref)
        if noise and ref.image is not None:
            again = _render(fmt, source, work / "source-seed1", width, spp, Render("", fmt), seed=1)
            if again.image is not None:
                ref.metrics = cmp.compare(ref.image, again.image)
    ref.diagnostics = scene.diagnostics.counts()

    small = _small(scene, width, spp)
    results = []
    for target in targets:
        r = Render(label=target, format=target)
        start = time.perf_counter()
        try:
            renderer = RENDERERS.get(target)
            flavour = renderer.name if renderer and renderer.name in api.RENDERER_FLAVOURS.get(target, ()) else None
            written = api.write(small, str(out / target), target, force=force, renderer=flavour)
        except SceneError as e:
            r.status, r.message = "convert-failed", str(e)
            results.append(r)
            continue
        r.convert_seconds = time.perf_counter() - start
        r.scene_file = written.main_file
        r.diagnostics = written.diagnostics.counts()
        _render(target, written.main_file, work / target, width, spp, r)
        results.append(r)

    # Without the source's renderer, the first target that rendered stands in
    # as the reference, and the report says so.
    baseline = ref
    if ref.image is None:
        baseline = next((r for r in results if r.image is not None), ref)
        if baseline is not ref:
            ref.message += f" (targets compared with {baseline.label} instead)"
    for r in results:
        if r.image is not None and baseline.image is not None and r is not baseline:
            a, b = baseline.image, r.image
            if baseline.clamped or r.clamped:  # an 8-bit render: compare what both can show
                a, b = np.clip(a, 0, 1), np.clip(b, 0, 1)
            r.metrics = cmp.compare(a, b)
            r.metrics["clamped"] = baseline.clamped or r.clamped
            if baseline is ref and ref.metrics:
                r.metrics["noise_mae"] = ref.metrics["mae"]
                r.metrics["noise_relmse"] = ref.metrics["relmse"]
                # At noise level: within twice the source's own seed-to-seed
                # difference (+ 8-bit rounding), and mean brightness within 5%.
                # A noise level of about 0 means the two seeds gave one image
                # (rs_pbrt ignores the sampler with some integrators): no verdict.
                r.metrics["agrees"] = None if ref.metrics["mae"] < 1e-4 else bool(
                    r.metrics["mae"] <= AGREE_NOISE_FACTOR * ref.metrics["mae"] + 1e-3
                    and all(abs(x - 1) <= AGREE_MEAN_RATIO for x in r.metrics["mean_ratio"]))

    v = Verification(source, fmt, width, spp, ref, results)
    from .sheet import side_by_side
    v.sheet = str(out / "verify.png")
    # With an 8-bit renderer among them, the picture shows every image clamped
    # to [0, 1], so that its error maps show what the numbers measure.
    clip = (lambda im: None if im is None else np.clip(im, 0, 1)) \
        if any(r.clamped for r in [ref, *results]) else (lambda im: im)
    side_by_side(v.sheet, clip(ref.image), ref.label, [(r.label, clip(r.image)) for r in results])
    v.report = str(out / "verify.json")
    with open(v.report, "w", encoding="utf-8") as f:
        json.dump(v.to_json(), f, indent=2)
        f.write("\n")
    return v


def verify_many(paths: list[str], targets: list[str], outdir: str, *, width: int = 64, spp: int = 16,
                force: bool = False, progress=None) -> list[Verification | tuple[str, str]]:
    """`verify` on every main scene found in `paths` (see `batch.find_scenes`),
    one after the other (each render already uses every core); writes
    `outdir/index.md`, a page with every picture and number. A scene that
    cannot be read is listed with its error."""
    from ..batch import _output_folder, common_base, find_scenes
    results: list = []
    scenes = find_scenes(paths)
    base = common_base(scenes)
    for i, scene in enumerate(scenes):
        if progress:
            progress(i, scene)
        folder = os.path.dirname(_output_folder(scene, base, outdir, "x"))
        try:
            results.append(verify(scene, [t for t in targets], folder, width=width, spp=spp, force=force))
        except SceneError as e:
            results.append((scene, str(e)))
    write_page(results, outdir, base)
    return results


def _fmt(x, spec=".4f") -> str:
    return "-" if x is None else format(x, spec)


def write_page(results: list, outdir: str, base: str | None = None) -> str:
    """A Markdown page: per scene, the side-by-side picture and a table of
    targets with status, times and differences."""
    lines = ["# sceneport verify", "",
             "Each row: the scene converted to the target and rendered by the target's renderer, "
             "compared with the source rendered by its own (same size and samples per pixel, linear "
             "images). mae: mean absolute difference; relmse: relative squared error; ratio: mean "
             "brightness over the reference's, per channel; FLIP: mean HDR-FLIP; at noise level: mae within "
             f"{AGREE_NOISE_FACTOR:g}x the source's own seed-to-seed mae (+0.001) and every channel's mean within "
             f"{AGREE_MEAN_RATIO:.0%}.", ""]
    name = (lambda p: os.path.relpath(p, base)) if base else (lambda p: p)
    for v in results:
        if isinstance(v, tuple):
            lines += [f"## {name(v[0])}", "", f"not read: `{v[1]}`", ""]
            continue
        rel = lambda p: os.path.relpath(p, outdir) if p else ""
        lines += [f"## {name(v.source)}", "", f"source format {v.source_format}; reference: {v.reference.label} "
                  f"{v.reference.status} {v.reference.message}".rstrip(), "",
                  f"![{os.path.basename(v.source)}]({rel(v.sheet)})", ""]
        if v.reference.metrics:
            lines += [f"noise (the source rendered with two seeds): mae {v.reference.metrics['mae']:.4f}, "
                      f"relmse {v.reference.metrics['relmse']:.4f}", ""]
        lines += ["| target | status | convert s | render s | mae | relmse | ratio (r,g,b) | FLIP | at noise level | diagnostics |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for t in v.targets:
            m = t.metrics or {}
            ratio = ", ".join(f"{x:.3f}" for x in m["mean_ratio"]) if m else "-"
            diags = ", ".join(f"{n} {c}" for c, n in sorted(t.diagnostics.items())) or "-"
            status = t.status if t.status == "ok" else f"{t.status}: {t.message.splitlines()[0][:80] if t.message else ''}"
            lines.append(f"| {t.label} | {status} | {_fmt(t.convert_seconds, '.2f')} | {_fmt(t.seconds, '.2f')} | "
                         f"{_fmt(m.get('mae'))} | {_fmt(m.get('relmse'))} | {ratio} | {_fmt(m.get('flip'))} | "
                         f"{ {True: 'yes', False: 'no', None: '-'}[m.get('agrees')] } | {diags} |")
        lines.append("")
    path = os.path.join(outdir, "index.md")
    os.makedirs(outdir, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return path

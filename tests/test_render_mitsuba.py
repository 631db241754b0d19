"""Rendering with Mitsuba 3 (variant scalar_rgb): conversions look like their sources.

Every bound is set from the noise of the comparison: Mitsuba 3 takes a seed,
so the noise floor is the mean absolute difference between two renders of
the same file with different seeds (`noise`). For a candidate against a
converged reference, a right conversion differs by about that floor divided
by sqrt(2) (one render's own error) plus the reference's noise; a wrong one
(a mirrored camera, a lost light, a wrong roughness) by many times more.
Renders are tiny (32-64 px, 8-16 spp) so that CI stays fast.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_entries, corpus_params, entry_path
from renderers import (express_reverse_orientation_for_rs_pbrt, mean_abs_diff, mean_rgb, render_rs_pbrt,
                       require_rs_pbrt)

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
from sceneport.verify.mitsuba import render_mitsuba  # noqa: E402

pytestmark = pytest.mark.render

WIDTH, SPP = 48, 16


def small(scene, width=WIDTH, spp=SPP, height=None):
    """A copy of `scene` with a small film and few samples."""
    s = copy.copy(scene)
    s.options = copy.deepcopy(scene.options)
    f = s.options.film
    if height is None:
        height = max(1, round(width * f.height / f.width))
    f.width, f.height, f.crop = width, height, None
    s.options.sampler.spp = spp
    return s


def to_mitsuba(scene, outdir: Path) -> Path:
    return Path(sceneport.write(scene, outdir, "mitsuba-3", force=True).main_file)


def noise(path, width=None, spp=SPP, height=None) -> float:
    """Mean abs difference of two renders that differ only by the seed."""
    a = render_mitsuba(path, width, spp, seed=101, height=height).image
    b = render_mitsuba(path, width, spp, seed=202, height=height).image
    return mean_abs_diff(a, b)


def ratio(a, b) -> np.ndarray:
    return mean_rgb(a) / np.maximum(mean_rgb(b), 1e-6)


def report(what: str, err: float, floor: float, r) -> str:
    line = f"{what}: mean abs diff {err:.4f}, noise {floor:.4f} ({err / max(floor, 1e-9):.2f}x), " \
           f"mean ratio {np.round(r, 3)}"
    print(line)
    return line


def _xfail(params, gaps: dict):
    out = []
    for p in params:
        row = p.values[0]
        key = row["path"] if row is not None else None
        if key in gaps:
            p = pytest.param(row, id=p.id, marks=pytest.mark.xfail(reason=gaps[key], strict=False))
        out.append(p)
    return out


# ---------------------------------------------------------------- pbrt-v4 references

REFERENCED = [r for r in corpus_params("pbrt-v4")
              if r.values[0] is not None and (CORPUS / r.values[0]["path"] / "reference" / "pbrt-v4.exr").exists()]

# Measured at 64 px / 16 spp (ref downsampled 2x), mean abs diff / noise floor and mean ratio.
V4_GAPS: dict[str, str] = {}

# Scenes this whole-image path-traced comparison cannot judge, and the test that does.
JUDGED_ELSEWHERE = {
    "pbrt-v4-scenes/caustic-glass": "a spot light's caustic through glass is 28% of the floor's light, which "
                                    "Mitsuba 3's path tracer cannot find (pbrt-v4 used bdpt); here 5.77x noise, mean "
                                    "0.80x. tests/test_caustic_glass.py judges it per pixel with path and ptracer "
                                    "renders (0.79x / 1.05x noise, means 0.96-0.97)",
}


@pytest.mark.parametrize("row", _xfail(REFERENCED or corpus_params("pbrt-v4"), V4_GAPS))
def test_pbrt_v4_to_mitsuba3_matches_the_reference(row, tmp_path):
    if row is not None and row["path"] in JUDGED_ELSEWHERE:
        pytest.skip(JUDGED_ELSEWHERE[row["path"]])
    from sceneport.assets.images import read_image
    ref = read_image(str(CORPUS / row["path"] / "reference" / "pbrt-v4.exr"))[..., :3].astype(np.float64)
    # Half the reference's resolution: a 2x2 box downsample of a converged
    # image is the converged image at that size (the pixel filters differ
    # by well under a pixel at this scale).
    h, w = ref.shape[0] // 2, ref.shape[1] // 2
    ref = ref[:2 * h, :2 * w].reshape(h, 2, w, 2, 3).mean(axis=(1, 3))
    scene = sceneport.read(entry_path(row))
    path = to_mitsuba(small(scene, w, SPP, h), tmp_path / "m3")
    img = render_mitsuba(path, None, SPP, seed=1).image
    img2 = render_mitsuba(path, None, SPP, seed=2).image
    # Compared in the displayable range [0, 1]: directly visible emitters are
    # 1000x brighter than the rest (killeroo's light: 1945), so in HDR the
    # antialiased edge pixels of the light, where our 2x-downsampled pixel
    # filter differs from the reference's, decide the whole mean (measured:
    # 98% of killeroo-simple's difference sat on the light's outline).
    clip = lambda a: np.clip(a, 0.0, 1.0)  # noqa: E731
    floor = mean_abs_diff(clip(img), clip(img2))
    err = mean_abs_diff(clip(img), clip(ref))
    report(row["path"], err, floor, ratio(img, ref))
    assert img.shape == ref.shape
    # One render's error is about floor/sqrt(2); 1.5x floor leaves room for
    # the reference's own noise and RGB-vs-spectral rendering.
    assert err <= 1.5 * floor + 2e-3


# ---------------------------------------------------------------- pbrt-v3 vs rs_pbrt

def _rs_pbrt(scene, workdir: Path) -> np.ndarray:
    scene = express_reverse_orientation_for_rs_pbrt(scene)
    out = sceneport.write(scene, workdir, "pbrt-v3", force=True, renderer="rs_pbrt")
    return render_rs_pbrt(Path(out.main_file), workdir)


def _as_8bit(img: np.ndarray) -> np.ndarray:
    """What rs_pbrt's PNG holds: clamped to [0, 1], 8-bit sRGB, decoded back."""
    from renderers import srgb_to_linear
    c = np.clip(img, 0.0, 1.0)
    enc = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return srgb_to_linear(np.round(enc * 255.0) / 255.0)


V3_GAPS = {
    # tests/test_render_gaps.py has the measurements behind these two.
    "pbrt-v3-scenes/anim-bluespheres": "2.65x noise, mean 0.95/0.90/0.88: rs_pbrt is no reference here, its two "
                                       "moving spheres are invisible to camera rays (rs_pbrt-notes.md), and Mitsuba "
                                       "3.9 shapes cannot move (written at mid-shutter). Frozen at that time in "
                                       "rs_pbrt too, the conversion matches: tests/test_bluespheres.py (1.09x, "
                                       "means 1.01/1.00/1.00)",
}


V3_JUDGED_ELSEWHERE = {
    "pbrt-v3-scenes/spotfog": "rs_pbrt starts camera rays in vacuum and ends paths that scatter in a medium and "
                              "then hit nothing (rs_pbrt-notes.md), so its render of the plain file is no "
                              "reference (2.5x noise, 2.7x darker); tests/test_spotfog.py renders rs_pbrt with two "
                              "pass-through spheres that undo both and matches (0.91x noise, mean 1.004-1.022)",
}


@pytest.mark.parametrize("row", _xfail(corpus_params("pbrt-v3"), V3_GAPS))
def test_pbrt_v3_to_mitsuba3_matches_rs_pbrt(row, tmp_path):
    if row is not None and row["path"] in V3_JUDGED_ELSEWHERE:
        pytest.skip(V3_JUDGED_ELSEWHERE[row["path"]])
    require_rs_pbrt()
    scene = small(sceneport.read(entry_path(row)))
    scene.options.sampler.kind = "halton"
    if scene.media and scene.options.integrator.kind == "bdpt":
        # rs_pbrt's bdpt is biased in media (R +23%, B -17%, FORMAT-FACTS.md);
        # its volpath is the unbiased reference.
        scene.options.integrator.kind = "volpath"
    ref = _rs_pbrt(scene, tmp_path / "rs")
    if ref.mean() < 0.002:
        pytest.skip(f"{row['path']} renders black in rs_pbrt's 8-bit output at this size: nothing to compare")
    path = to_mitsuba(scene, tmp_path / "m3")
    img = _as_8bit(render_mitsuba(path, None, SPP, seed=1).image)
    floor = mean_abs_diff(img, _as_8bit(render_mitsuba(path, None, SPP, seed=2).image))
    err = mean_abs_diff(img, ref)
    report(row["path"], err, floor, ratio(img, ref))
    # Two 16-spp renders of different renderers: their difference is about
    # the seed-to-seed floor when they agree; 2x allows for rs_pbrt's
    # different sampler and 8-bit rounding (1e-3).
    assert err <= 2 * floor + 2e-3


# ---------------------------------------------------------------- Bitterli scenes across formats

SAME = {}
for _r in corpus_entries("pbrt-v3", "pbrt-v4", "mitsuba-0.6", "mitsuba-3"):
    if _r["same_scene"] in ("bitterli/cornell-box", "bitterli/veach-mis", "bitterli/volumetric-caustic"):
        SAME.setdefault(_r["same_scene"], []).append(_r)

CROSS_GAPS: dict[str, str] = {}


@pytest.mark.parametrize("group", [pytest.param(g, marks=[pytest.mark.xfail(reason=CROSS_GAPS[g], strict=False)]
                                                if g in CROSS_GAPS else []) for g in sorted(SAME)]
                         or [pytest.param(None, marks=pytest.mark.skip(reason=f"corpus not found at {CORPUS}"))])
def test_bitterli_scenes_in_every_format_render_alike(group, tmp_path):
    rows = SAME[group]
    images, floors, mean_noise = {}, {}, {}
    for r in rows:
        # 64 spp: at 16 the small bright lights of veach-mis make the image
        # mean itself vary by 46% from seed to seed (measured); 32 px keeps it fast.
        scene = small(sceneport.read(entry_path(r)), 32, 64)
        path = to_mitsuba(scene, tmp_path / r["format"])
        images[r["format"]] = a = render_mitsuba(path, None, 64, seed=1).image
        b = render_mitsuba(path, None, 64, seed=2).image
        floors[r["format"]] = mean_abs_diff(a, b)
        mean_noise[r["format"]] = float(np.abs(ratio(a, b) - 1).max())
    base = next(f for f in ("pbrt-v4", "pbrt-v3", "mitsuba-3", "mitsuba-0.6") if f in images)
    lines = []
    failures = []
    for fmt_name, img in sorted(images.items()):
        if fmt_name == base:
            continue
        err = mean_abs_diff(img, images[base])
        floor = max(floors[fmt_name], floors[base])
        lines.append(report(f"{group}: {fmt_name} vs {base}", err, floor, ratio(img, images[base])))
        # Both are 64-spp renders: alike means their difference is the
        # seed-to-seed floor; 1.5x leaves room for small authoring differences.
        # The image means are far less noisy than pixels: they must agree
        # within 3x their own seed-to-seed change (plus 2%).
        shift = float(np.abs(ratio(img, images[base]) - 1).max())
        bound = 3 * max(mean_noise[fmt_name], mean_noise[base]) + 0.02
        lines[-1] += f", mean shift {shift:.3f} (bound {bound:.3f})"
        print(f"    {fmt_name}: mean shift {shift:.3f}, bound {bound:.3f}")
        if err > 1.5 * floor + 2e-3 or shift > bound:
            failures.append(lines[-1])
    assert len(images) >= 2
    assert not failures, "\n".join(failures)


# ---------------------------------------------------------------- Mitsuba sources

# Originals whose <path> names a folder outside the scene folder that the
# corpus does not hold (INDEX.tsv): Mitsuba 3 refuses a missing <path> folder
# (parser.cpp), so the original is rendered from a scratch copy of its folder
# beside an empty stand-in; every file it uses is inside its own folder.
OUTSIDE_PATHS = {"mitsuba-data/veach-mis": "../../common"}


def _mitsuba_source(row, tmp_path: Path) -> Path:
    """The Mitsuba 3 file to render for a corpus row: the file itself for
    Mitsuba 3, its conversion for Mitsuba 0.6 (no 0.6 renderer here)."""
    if row["format"] == "mitsuba-3":
        original = entry_path(row)
        if row["path"] in OUTSIDE_PATHS:
            import shutil
            copy_dir = tmp_path / "original" / "a" / "b" / original.parent.name
            shutil.copytree(original.parent, copy_dir)
            (copy_dir / OUTSIDE_PATHS[row["path"]]).resolve().mkdir(parents=True, exist_ok=True)
            return copy_dir / original.name
        return original
    return to_mitsuba(sceneport.read(entry_path(row)), tmp_path / "from-06")


# Scenes Mitsuba 3 itself loads only with -D (no <default> for '$spp'):
# read and rendered with the value the docs render with.
DEFINES = {"mitsuba-data/sensor_thinlens": {"spp": "4"}}


def _render_original(path: Path, defines: dict | None, width: int, spp: int, seed: int) -> np.ndarray:
    return render_mitsuba(path, width, spp, seed=seed, defines=defines).image


MITSUBA_GAPS = {
    "bitterli/veach-mis.mitsuba06": "3.2x noise, mean 1.12-1.18x after the pbrt-v4 round trip: the plates' "
                                    "Beckmann roughness becomes GGX with the same alpha in pbrt-v4 (announced "
                                    "by the pbrt writer: pbrt has only GGX). Everything else survives exactly: "
                                    "test_mitsuba_beckmann_scene_through_pbrt_v4_loses_only_its_distribution",
}


@pytest.mark.parametrize("row", _xfail(corpus_params("mitsuba-3", "mitsuba-0.6"), MITSUBA_GAPS))
def test_mitsuba_scene_through_pbrt_v4_renders_like_the_original(row, tmp_path):
    defines = DEFINES.get(row["path"])
    original = _mitsuba_source(row, tmp_path)
    scene = sceneport.read(entry_path(row), defines=defines)
    v4 = sceneport.write(scene, tmp_path / "v4", "pbrt-v4")
    back = to_mitsuba(sceneport.read(v4.main_file, "pbrt-v4"), tmp_path / "back")
    # 32 px, 64 spp: the image mean must be steady enough to compare (at 16
    # spp the small lights of the veach scenes move it by tens of percent).
    spp = 64
    img_orig = _render_original(original, defines, 32, spp, seed=1)
    img_orig2 = _render_original(original, defines, 32, spp, seed=3)
    img_back = render_mitsuba(back, 32, spp, seed=2).image
    floor = mean_abs_diff(img_orig, img_orig2)
    mean_noise = float(np.abs(ratio(img_orig2, img_orig) - 1).max())
    err = mean_abs_diff(img_back, img_orig)
    shift = float(np.abs(ratio(img_back, img_orig) - 1).max())
    report(row["path"], err, floor, ratio(img_back, img_orig))
    print(f"    mean shift {shift:.3f}, seed-to-seed {mean_noise:.3f}")
    assert img_orig.shape == img_back.shape
    assert img_orig.mean() > 1e-3, "the original renders black"
    # Two renders with different seeds: alike means about the floor per
    # pixel, and image means within 3x their seed-to-seed change (plus 2%).
    assert err <= 1.5 * floor + 2e-3
    assert shift <= 3 * mean_noise + 0.02


def _as_ggx(scene) -> int:
    """Turn every Beckmann roughness of `scene`'s materials into GGX with the
    same alpha (what the pbrt writer does: pbrt has only Trowbridge-Reitz);
    returns how many were turned."""
    import dataclasses
    from sceneport.scene.materials import Roughness
    turned, todo, seen = 0, list(scene.materials.values()), set()
    while todo:
        obj = todo.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if isinstance(obj, Roughness):
            if obj.distribution == "beckmann":
                obj.distribution = "ggx"
                turned += 1
        elif dataclasses.is_dataclass(obj):
            todo.extend(getattr(obj, f.name) for f in dataclasses.fields(obj))
        elif isinstance(obj, (list, tuple)):
            todo.extend(obj)
    return turned


@pytest.mark.parametrize("row", [r for r in corpus_params("mitsuba-0.6")
                                 if r.values[0] is None or r.values[0]["path"] in MITSUBA_GAPS])
def test_mitsuba_beckmann_scene_through_pbrt_v4_loses_only_its_distribution(row, tmp_path):
    """The xfail above, decomposed: pbrt-v4 has only GGX, so the round trip
    cannot keep Beckmann lobes; everything else must survive exactly. The
    original with its Beckmann roughness turned into GGX (same alpha) and
    the round trip, rendered with the same seed, sample the same paths: they
    must agree to float noise, far below the seed-to-seed difference (a
    changed camera, light or roughness moves pixels by that much or more)."""
    if row is None:
        pytest.skip(f"corpus not found at {CORPUS}")
    scene = sceneport.read(entry_path(row))
    v4 = sceneport.write(scene, tmp_path / "v4", "pbrt-v4")
    back = to_mitsuba(sceneport.read(v4.main_file, "pbrt-v4"), tmp_path / "back")
    as_ggx = sceneport.read(entry_path(row))
    assert _as_ggx(as_ggx) > 0, "no Beckmann roughness in this scene: nothing to decompose"
    ggx = to_mitsuba(as_ggx, tmp_path / "ggx")
    spp = 16
    img_ggx = render_mitsuba(ggx, 32, spp, seed=1).image
    img_back = render_mitsuba(back, 32, spp, seed=1).image
    floor = mean_abs_diff(img_ggx, render_mitsuba(ggx, 32, spp, seed=2).image)
    err = mean_abs_diff(img_back, img_ggx)
    report(f"{row['path']} (as GGX, same seed)", err, floor, ratio(img_back, img_ggx))
    assert img_ggx.mean() > 1e-3
    assert err <= 0.02 * floor


@pytest.mark.parametrize("row", corpus_params("mitsuba-0.6"))
def test_mitsuba06_scene_converted_to_mitsuba3_renders(row, tmp_path):
    path = to_mitsuba(sceneport.read(entry_path(row)), tmp_path / "m3")
    r = render_mitsuba(path, 32, 8, seed=1)
    print(f"{row['path']}: {r.seconds:.2f} s, mean {mean_rgb(r.image).round(4)}")
    assert np.isfinite(r.image).all()
    assert r.image.mean() > 1e-3, "renders black"

"""LuxRender v1 scenes rendered with pyluxcore's ParseLXS: the original
against our own .lxs output (read -> model -> write), on tiny images.

The bound comes from measured noise: the same original rendered with two
seeds gives the difference that sampling alone makes; our output may differ
from the original by at most 2.5 times that, measured on 4x4-pixel block
means (so that single fireflies of sun caustics do not decide). Where
ParseLXS itself misreads the original (its faults are named with each case),
the comparison is xfail with the measured numbers. pyluxcore 2.11's ParseLXS
misreads every corpus scene (graphics state not restored at AttributeEnd,
among others), so `box.lxs`, a fixture written in the subset ParseLXS reads
right, carries the positive check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import CORPUS, corpus_entries, corpus_params, entry_path
from test_luxrender_parselxs import ParseLXSError, render, require_pyluxcore
from sceneport import api


@pytest.fixture(autouse=True)
def _pyluxcore():
    require_pyluxcore()

WIDTH, SPP = 32, 32

# Measured here (pyluxcore 2.11.2, 32 px wide, 32 spp): ParseLXS misreads these
# originals, so "alike" cannot hold.
PARSELXS_WRONG = {
    "luxrender-testsuite/mattetranslucenttest":
        "ParseLXS reads mattetranslucent-with-sigma and substrate as roughmatte and leaks AreaLightSource past "
        "AttributeEnd (23 emitting objects for the file's 17); measured mean ratio 1.46, block diff 0.85 vs noise 0.030",
    "luxrender-testsuite/fullcornell-path":
        "ParseLXS makes all 22 materials (rough)matte, mirror, glass, plastic and substrate included (graphics state "
        "not restored at AttributeEnd), and 2 emitters for the file's 1; measured mean ratio 1.20, block diff 0.20 "
        "vs noise 0.067",
    "luxrender-testsuite/uvmaptest":
        "ParseLXS keeps the first block's material type after AttributeEnd: the two glass cubes become roughmatte; "
        "measured mean ratio 0.948, block diff 0.073 vs noise 0.021",
    "luxrender-testsuite/26path": "ParseLXS ignores sphere and disk shapes: the only light is a disk (black image)",
    "luxrender-testsuite/bidirectional-simple":
        "ParseLXS fails on an AttributeBegin after a NamedMaterial ('Undefined property ... type')",
    "luxrender-testsuite/bumpmapping": "ParseLXS fails on a point light's texture L ('Wrong number of values')",
}


def blocks(img: np.ndarray, k: int = 4) -> np.ndarray:
    h, w = img.shape[0] // k * k, img.shape[1] // k * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    ba, bb = blocks(a), blocks(b)
    return float(np.abs(ba - bb).mean() / max(ba.mean(), 1e-12))


@pytest.mark.parametrize("row", corpus_params("luxrender-v1"))
def test_corpus_scene_renders_like_the_original_through_parselxs(row, tmp_path, request):
    if row["path"] in PARSELXS_WRONG:
        request.applymarker(pytest.mark.xfail(reason=PARSELXS_WRONG[row["path"]], strict=False))
    src = entry_path(row)
    out = api.write(api.read(src), tmp_path / "out", "luxrender").main_file
    try:
        a = render(str(src), str(tmp_path / "a"), WIDTH, SPP, seed=1, default_window=True)
        b = render(str(src), str(tmp_path / "b"), WIDTH, SPP, seed=2, default_window=True)
    except ParseLXSError as e:
        pytest.xfail(f"ParseLXS refuses the original: {e}")
    ours = render(out, str(tmp_path / "c"), WIDTH, SPP, seed=1)
    noise = rel_diff(a, b)
    diff = rel_diff(ours, a)
    ratio = float(ours.mean() / a.mean())
    print(f"{row['path']}: mean ratio {ratio:.3f}, block diff {diff:.3f}, noise {noise:.3f}")
    assert a.mean() > 0, "the original renders black: nothing to compare"
    assert diff <= 2.5 * noise, f"block diff {diff:.3f} > 2.5 x noise {noise:.3f} (mean ratio {ratio:.3f})"


FIXTURES = Path(__file__).parent / "fixtures" / "luxrender"


def test_fixture_renders_like_the_original_through_parselxs(tmp_path):
    """box.lxs: checkerboard matte, gold metal (preset), a mix of glossy and
    glass, an area light with power, a mesh, an Include. Measured: mean ratio
    0.9999, block diff 0.001 against noise 0.028."""
    src = FIXTURES / "box.lxs"
    out = api.write(api.read(src), tmp_path / "out", "luxrender").main_file
    a = render(str(src), str(tmp_path / "a"), 48, SPP, seed=1)
    b = render(str(src), str(tmp_path / "b"), 48, SPP, seed=2)
    ours = render(out, str(tmp_path / "c"), 48, SPP, seed=1)
    noise, diff = rel_diff(a, b), rel_diff(ours, a)
    assert a.mean() > 0
    assert diff <= 2.5 * noise, (diff, noise)
    assert abs(ours.mean() / a.mean() - 1) < 0.05


# A pbrt-v4 scene whose camera looks down +z with +y up: pbrt puts world +x
# on the image's right. An emitting quad sits on that side, a grey floor
# below; nothing else lights the scene.
PBRT_SIDE = """LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [ 60 ]
Film "rgb" "integer xresolution" [ 48 ] "integer yresolution" [ 32 ] "string filename" "side.exr"
Sampler "independent" "integer pixelsamples" [ 16 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 4 4 4 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point3 P" [ 1 -0.5 4   2 -0.5 4   2 0.5 4   1 0.5 4 ]
AttributeEnd
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point3 P" [ -5 -1 0   5 -1 0   5 -1 10   -5 -1 10 ]
"""


def test_pbrt_camera_keeps_its_handedness_in_lxs(tmp_path):
    """The light pbrt shows on the right is on the right of the ParseLXS
    render of our .lxs (LuxRender's LookAt mirrors pbrt's; the writer turns
    the screen window around)."""
    (tmp_path / "side.pbrt").write_text(PBRT_SIDE)
    out = api.convert(str(tmp_path / "side.pbrt"), tmp_path / "out", "luxrender").main_file
    img = render(out, str(tmp_path / "r"), 48, 16)
    lum = img.mean(axis=2)
    left, right = lum[:, :24].sum(), lum[:, 24:].sum()
    assert right > 3 * left, (left, right)


def _via_luxcore(src, tmp_path, width, seed=1):
    """`src` read by our .lxs reader, written by the LuxCore writer, rendered."""
    from sceneport.verify.luxcore_process import render as luxcore_render
    cfg = api.write(api.read(src), tmp_path / "luxcore", "luxcore").main_file
    r = luxcore_render(cfg, width=width, spp=SPP, seed=seed)
    assert not r.warnings(), r.warnings()
    return r.image


def test_fixture_converted_to_luxcore_renders_like_parselxs(tmp_path):
    """Our lowering of box.lxs (through the LuxCore writer) against
    LuxCore's own importer. Measured: mean ratio 1.033, block diff 0.037
    against noise 0.027."""
    src = FIXTURES / "box.lxs"
    a = render(str(src), str(tmp_path / "a"), 48, SPP, seed=1)
    b = render(str(src), str(tmp_path / "b"), 48, SPP, seed=2)
    ours = _via_luxcore(src, tmp_path, 48)
    noise, diff = rel_diff(a, b), rel_diff(ours, a)
    assert diff <= 2.5 * noise, (diff, noise)
    assert abs(ours.mean() / a.mean() - 1) < 0.06


# Measured 2026-12-13 06:58 UTC with the LuxCore writer of that day: the
# three converted .cfg now load and render in LuxCore (16 px, 4 spp, mean
# 0.23, 4.79, 24.9), but do not match ParseLXS of the original, which is
# itself wrong for them (PARSELXS_WRONG); the ratios below (ours / ParseLXS)
# are far beyond its material errors and point at the sun's brightness in
# one of the two (not found yet).
LUXCORE_WRITER_GAPS = {
    "luxrender-testsuite/uvmaptest": "converted scene loads in LuxCore; measured mean ratio to ParseLXS 0.000, "
                                     "block diff 57134 vs noise 0.021 (sun brightness, not found yet)",
    "luxrender-testsuite/fullcornell-path": "converted scene loads in LuxCore; measured mean ratio to ParseLXS "
                                            "0.005, block diff 215 vs noise 0.068 (sun brightness, not found yet)",
    "luxrender-testsuite/mattetranslucenttest": "converted scene loads in LuxCore; measured mean ratio to ParseLXS "
                                                "2.25, block diff 0.77 vs noise 0.030",
}


@pytest.mark.parametrize("name", sorted(LUXCORE_WRITER_GAPS))
def test_corpus_scene_converted_to_luxcore_loads_in_luxcore(name, tmp_path):
    """What LUXCORE_WRITER_GAPS used to say failed (a sun "gain" of the
    wrong length, a texture name LuxCore's syntax refuses): the converted
    scene must load and render in LuxCore to a finite, non-black image."""
    from sceneport.verify import luxcore_process as lux
    from test_luxcore_helpers import small
    require_pyluxcore()
    rows = [r for r in corpus_entries("luxrender-v1") if r["path"] == name]
    if not rows:
        pytest.skip(f"corpus scene {name} not found under {CORPUS}")
    scene = api.read(str(entry_path(rows[0])))
    out = api.write(small(scene, 16, 4), str(tmp_path / "lux"), "luxcore")
    image = lux.render(out.main_file, spp=4).image
    assert np.isfinite(image).all() and image.mean() > 0


@pytest.mark.parametrize("row", corpus_params("luxrender-v1"))
def test_corpus_scene_converted_to_luxcore_renders_like_parselxs(row, tmp_path, request):
    if row["path"] in PARSELXS_WRONG:
        reason = "; ".join(r for r in (LUXCORE_WRITER_GAPS.get(row["path"]), PARSELXS_WRONG[row["path"]]) if r)
        request.applymarker(pytest.mark.xfail(reason=reason, strict=False))
    src = entry_path(row)
    try:
        a = render(str(src), str(tmp_path / "a"), WIDTH, SPP, seed=1, default_window=True)
        b = render(str(src), str(tmp_path / "b"), WIDTH, SPP, seed=2, default_window=True)
    except ParseLXSError as e:
        pytest.xfail(f"ParseLXS refuses the original: {e}")
    ours = _via_luxcore(src, tmp_path, WIDTH)
    noise, diff = rel_diff(a, b), rel_diff(ours, a)
    ratio = float(ours.mean() / a.mean())
    print(f"{row['path']} via LuxCore: mean ratio {ratio:.3f}, block diff {diff:.3f}, noise {noise:.3f}")
    assert diff <= 2.5 * noise, f"block diff {diff:.3f} > 2.5 x noise {noise:.3f} (mean ratio {ratio:.3f})"


# One small scene per source format: our .lxs of it must be something
# ParseLXS accepts (it refuses, rather than ignores, some LuxRender v1 input).
COMPAT = ["bitterli/cornell-box.pbrt-v3", "pbrt-v4-scenes/killeroo-gold", "mitsuba-data/cbox-rgb",
          "luxcore/cornell__cornell", "pbrt-v4-scenes/caustic-glass"]
COMPAT_GAPS = {"pbrt-v4-scenes/caustic-glass": "its spot light is a blackbody, written as a texture \"L\" (exact for "
                                               "LuxRender v1); ParseLXS refuses it: 'Wrong number of values in "
                                               "property: L'"}


@pytest.mark.parametrize("path", COMPAT)
def test_converted_scene_is_accepted_by_parselxs(path, tmp_path, request):
    from conftest import corpus_entries
    rows = [r for r in corpus_entries("pbrt-v3", "pbrt-v4", "mitsuba-3", "luxcore") if r["path"] == path]
    if not rows:
        pytest.skip(f"corpus scene {path} not found")
    if path in COMPAT_GAPS:
        request.applymarker(pytest.mark.xfail(reason=COMPAT_GAPS[path], strict=False))
    from test_luxrender_parselxs import parse
    out = api.write(api.read(entry_path(rows[0])), tmp_path / "out", "luxrender").main_file
    parse(out, str(tmp_path / "parsed"))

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

import math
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
        "measured mean ratio 0.948, block diff 0.076 vs noise 0.021",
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


# Measured 2026-12-13 08:20 UTC (32 px, 32 spp), ours via LuxCore / ParseLXS
# of the original. The sun/sky brightness gap of the earlier measurement
# (uvmaptest 0.000, fullcornell-path 0.005: ours 73000x dimmer) was ours: our
# LuxRender reader took LuxRender's photometric film for a y-bar-mean one
# (assets/sky.py, Units; tests test_lxs_sun_and_sky2_converted_... pass within
# 0.3%). What is left is ParseLXS's: it makes the Preetham `sky` a LuxCore
# `sky` that pyluxcore 2.11 no longer has (our helper substitutes sky2, 0.65-
# 0.76x our Preetham sky on a floor, per channel) and misreads the materials.
LUXCORE_WRITER_GAPS = {
    "luxrender-testsuite/uvmaptest": "sun now as ParseLXS makes it; measured mean ratio 1.277, block diff 0.255 vs "
                                     "noise 0.021, bluer than ParseLXS: its Preetham sky made sky2 (ParseLXS helper); "
                                     "the same file with sunsky2 (the same lights in both): 0.960, diff 0.075 vs noise "
                                     "0.025, ParseLXS's roughmatte glass cubes (PARSELXS_WRONG: 0.948, 0.076)",
    "luxrender-testsuite/fullcornell-path": "measured mean ratio 1.856, block diff 0.477 vs noise 0.070; the sunsky "
                                            "gives 99% of the image; with the sun alone 1.065 (diff 0.31 vs noise "
                                            "0.13), with a sky2 alone (the same light in both) 1.26: ParseLXS's "
                                            "materials (all matte), plus Preetham vs the sky2 stand-in",
    "luxrender-testsuite/mattetranslucenttest": "measured mean ratio 3.10, block diff 0.74 vs noise 0.030: ParseLXS "
                                                "reads mattetranslucent as roughmatte; ours transmits Kt as LuxRender "
                                                "does (test_lxs_mattetranslucent_...; 2.25 before, kt written as Kt "
                                                "under LuxCore's kt (1 - kr)); tralu3 has Kr + Kt 1.10 > 1, clamped",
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


def _direct_light_lxs(look_at: str, fov: int, size: int, world: str) -> str:
    """A small square .lxs, direct light only, box filter, in the subset
    ParseLXS reads as LuxRender does."""
    return (f'LookAt {look_at}\nCamera "perspective" "float fov" [{fov}] "float screenwindow" [-1 1 -1 1]\n'
            f'Film "fleximage" "integer xresolution" [{size}] "integer yresolution" [{size}] "integer haltspp" [16]\n'
            'PixelFilter "box"\nSampler "random" "integer pixelsamples" [16]\n'
            'SurfaceIntegrator "path" "integer maxdepth" [1]\nWorldBegin\n' + world + "WorldEnd\n")


# A grey floor filling the view, lit by one LuxRender v1 sun or sky only.
SUN_FLOOR_LXS = _direct_light_lxs("0 -4 3  0 0 0  0 0 1", 40, 16, """\
LightSource "{light}" "vector sundir" [{sundir}] "float turbidity" [{turbidity}] "float gain" [{gain}]
Material "matte" "color Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-30 -30 0 30 -30 0 30 30 0 -30 30 0]
""")


@pytest.mark.parametrize("light", ["sun", "sky2", "sunsky2"])
def test_lxs_sun_and_sky2_converted_to_luxcore_are_as_bright_as_parselxs_makes_them(light, tmp_path):
    """ParseLXS hands `sun` and `sky2` to LuxCore with LuxRender's gain
    unchanged, which is right: LuxCore's sun is LuxRender's (slg/lights/
    sunlight.cpp, the same spectrum through a film that also multiplies by
    683), and both films are photometric (assets/sky.py, Units). Our
    reading gives the canonical scale gain x 72983 (sun) or gain x 72910
    (sky2), which the LuxCore writer turns back into a gain. Before the
    units were fixed our conversion was 73000x dimmer (LUXCORE_WRITER_GAPS).
    Measured: sun 0.997, sky2 1.002, sunsky2 0.998 (mean ratio per channel).
    The sun's 0.3% is LuxCore's, not the conversion's: its float32 cone
    (1 - cos theta_max = 1.1e-5, in float steps of 0.5%) makes the last digit
    of `dir` move the image by 0.33% (0.76822128 vs 0.76822129, measured)."""
    src = tmp_path / "floor.lxs"
    src.write_text(SUN_FLOOR_LXS.format(light=light, sundir="0.4 -0.3 0.6", turbidity=3, gain=0.01))
    a = render(str(src), str(tmp_path / "a"), 16, 64, seed=1)
    ours = _via_luxcore(src, tmp_path, 16)
    ratio = ours.mean(axis=(0, 1)) / a.mean(axis=(0, 1))
    print(f"{light}: ours / ParseLXS per channel {np.round(ratio, 4)}, ParseLXS mean {a.mean():.2f}")
    assert a.mean() > 1.0  # gain 0.01 of a photometric sun/sky: tens of units on a grey floor
    assert np.all(np.abs(ratio - 1) < 0.015), ratio


def _srgb_to_xyz(rgb):
    m = np.array([[0.412453, 0.357580, 0.180423], [0.212671, 0.715160, 0.072169], [0.019334, 0.119193, 0.950227]])
    return np.asarray(rgb, float) @ m.T


def test_lxs_preetham_sky_lights_a_floor_as_luxrender_defines_it(tmp_path):
    """pyluxcore 2.11 has no Preetham sky (slg/lights/skylight.cpp was
    removed in 2018; ParseLXS's `sky` fails to load, our ParseLXS helper
    makes it a sky2, a different model: this floor under our Preetham sky
    is 1.41, 1.31, 1.55x (R, G, B) the one under that sky2, measured), so
    the reference is LuxRender's own definition: sky.cpp
    luminance Y (cd/m^2) is the film's value (its film is photometric). A
    grey floor (Kd 0.5) under the sky alone has luminance Kd/pi x
    integral(Y cos) x gain; integrated here from the paper's formula
    (tests/test_sky.py `_paper_luminance`). Rendered in LuxCore from our
    conversion (the sky baked into an `infinite` map). Measured:
    luminance ratio 0.996-1.00, chromaticity within 0.002 of the
    Y-weighted mean of the sky's (x, y)."""
    from sceneport.verify.luxcore_process import render as luxcore_render
    from test_sky import _paper_luminance
    from sceneport.assets import sky as SKY
    sun = np.array([0.4, -0.3, 0.6]) / np.linalg.norm([0.4, -0.3, 0.6])
    turbidity, gain = 3.0, 1e-4
    src = tmp_path / "floor.lxs"
    src.write_text(SUN_FLOOR_LXS.format(light="sky", sundir="0.4 -0.3 0.6", turbidity=turbidity, gain=gain))
    cfg = api.write(api.read(src), tmp_path / "luxcore", "luxcore").main_file
    img = luxcore_render(cfg, width=16, spp=256, seed=1).image
    got = _srgb_to_xyz(img.reshape(-1, 3)).mean(axis=0)
    # the hemisphere by a midpoint rule in (cos theta, phi)
    n = 200
    mu = (np.arange(n) + 0.5) / n
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * math.pi
    theta_s = math.acos(sun[2])
    E = 0.0
    for m in mu:
        s = math.sqrt(1 - m * m)
        d = np.stack([s * np.cos(phi), s * np.sin(phi), np.full_like(phi, m)], axis=-1)
        gam = np.arccos(np.clip(d @ sun, -1, 1))
        E += sum(_paper_luminance(math.acos(m), g, theta_s, turbidity) for g in gam) * m
    E *= (1.0 / n) * (2 * math.pi / (2 * n))
    want_Y = 0.5 / math.pi * E * gain
    # chromaticity: the paper's (x, y) weighted by Y cos theta over the hemisphere
    rng = np.random.default_rng(5)
    d = rng.normal(size=(20000, 3))
    d[:, 2] = np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1)[:, None]
    x, y, Y = SKY.preetham_sky_xyY(d, sun, turbidity).T
    w = Y * d[:, 2]
    X, Z = (x / y * w).sum(), ((1 - x - y) / y * w).sum()
    want_xy = np.array([X, w.sum()]) / (X + w.sum() + Z)
    got_xy = got[:2] / got.sum()
    print(f"Preetham sky floor: luminance {got[1]:.4g} vs {want_Y:.4g} (ratio {got[1] / want_Y:.4f}), "
          f"xy {np.round(got_xy, 4)} vs {np.round(want_xy, 4)}")
    assert got[1] / want_Y == pytest.approx(1.0, abs=0.03)
    assert np.abs(got_xy - want_xy).max() < 0.005


TRANSLUCENT_LXS = _direct_light_lxs("0 -3 0  0 0 0  0 0 1", 30, 8, """LightSource "infinite" "color L" [1 1 1]
Material "mattetranslucent" "color Kr" [0.3 0.3 0.3] "color Kt" [{kt}] {extra}
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-5 0 -5 5 0 -5 5 0 5 -5 0 5]
""")


@pytest.mark.parametrize("kt, extra, expected", [
    ("0.5 0.5 0.5", "", 0.8),
    ("0.5 0.5 0.5", '"bool energyconserving" ["true"]', 0.3 + 0.5 * 0.7),
    ("0.1 0.4 0.6", "", None),
])
def test_lxs_mattetranslucent_converted_to_luxcore_reflects_plus_transmits_as_luxrender(kt, extra, expected,
                                                                                       tmp_path):
    """lux materials/mattetranslucent.cpp: a MultiBSDF of Kr/pi reflection
    and Kt/pi transmission, Kt times (1 - Kr) only with `energyconserving`
    (default false); LuxCore's mattetranslucent always transmits
    kt (1 - kr) (slg/materials/mattetranslucent.cpp). Under a uniform sky of
    1 (direct light only) the panel shows Kr + T in every channel: 0.8 for
    LuxRender's default, 0.65 with energyconserving. Before the fix our
    LuxCore conversion gave the first 0.3 + 0.5 x 0.7 = 0.65 (kt written
    as Kt) and ignored energyconserving. ParseLXS reads it as matte
    (PARSELXS_WRONG), so the reference is the definition. Measured: 0.797,
    0.649, (0.402, 0.699, 0.896) against 0.8, 0.65, (0.4, 0.7, 0.9)."""
    from sceneport.verify.luxcore_process import render as luxcore_render
    src = tmp_path / "panel.lxs"
    src.write_text(TRANSLUCENT_LXS.format(kt=kt, extra=extra))
    cfg = api.write(api.read(src), tmp_path / "luxcore", "luxcore").main_file
    img = luxcore_render(cfg, width=8, spp=64, seed=1).image
    want = np.full(3, expected) if expected is not None else 0.3 + np.array([float(x) for x in kt.split()])
    got = img.reshape(-1, 3).mean(axis=0)
    print(f"mattetranslucent Kt {kt} {extra}: {np.round(got, 4)} vs {want}")
    assert np.allclose(got, want, rtol=0.02), (got, want)

"""Spot falloff profiles carried exactly into Mitsuba (passes/spot_profile.py):
a pbrt-v3 quartic or pbrt-v4 smoothstep spot becomes a Mitsuba spot whose
linear ramp is switched off (beam_width = cutoff_angle) and whose `texture`
holds the source profile; the Mitsuba reader recognises it again."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.passes import spot_profile as SP

SPOT_ON_FLOOR = """LookAt 0 0 10  0 0 0  0 1 0
Camera "perspective" "float fov" [40]
Film "{film}" "integer xresolution" [32] "integer yresolution" [32] "string filename" "s.exr"
PixelFilter "box" "float xwidth" [0.5] "float ywidth" [0.5]
Sampler "{sampler}" "integer pixelsamples" [64]
Integrator "path" "integer maxdepth" [1]
WorldBegin
LightSource "spot" "{pt} from" [0 0 3] "{pt} to" [0 0 0] "rgb I" [10 10 10] "float coneangle" [40]
    "float conedeltaangle" [20]
Material "{matte}" "rgb {kd}" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "{pt} P" [-10 -10 0 10 -10 0 10 10 0 -10 10 0]
"""


def _scene_text(version: str) -> str:
    if version == "pbrt-v3":
        return SPOT_ON_FLOOR.format(film="image", sampler="random", pt="point", matte="matte", kd="Kd") + "WorldEnd\n"
    return SPOT_ON_FLOOR.format(film="rgb", sampler="independent", pt="point3", matte="diffuse", kd="reflectance")


def _floor_radiance(profile, n: int = 32, supersample: int = 8) -> np.ndarray:
    """The floor as the camera above sees it (pixel means): albedo/pi x
    I f(theta) cos(theta) / d^2 under the spot 3 above it (cone 40, delta
    20). `profile` names the falloff, or is a function of cos(theta)."""
    half = 10 * math.tan(math.radians(20))
    c = ((np.arange(n * supersample) + 0.5) / (n * supersample) * 2 - 1) * half
    x, y = np.meshgrid(c, c)
    d2 = x * x + y * y + 9.0
    cos = 3.0 / np.sqrt(d2)
    f = profile(cos) if callable(profile) else SP.falloff(profile, cos, 40.0, 20.0)
    radiance = 0.5 / math.pi * 10.0 * f * cos / d2
    return radiance.reshape(n, supersample, n, supersample).mean((1, 3))


def test_profiles_follow_the_renderers_definitions():
    cone, delta = 30.0, 10.0
    cos_total, cos_start = math.cos(math.radians(30)), math.cos(math.radians(20))
    mid_cos = 0.5 * (cos_total + cos_start)
    for profile in SP.PROFILES:
        assert SP.falloff(profile, math.cos(math.radians(19.9)), cone, delta) == 1.0, profile
        assert SP.falloff(profile, math.cos(math.radians(30.1)), cone, delta) == 0.0, profile
    # pbrt-v3 spot.cpp: delta^4 of the cosine's position in the band
    assert SP.falloff("quartic", mid_cos, cone, delta) == pytest.approx(1 / 16)
    # pbrt-v4 SmoothStep: 1/2 half way in cosine
    assert SP.falloff("smoothstep", mid_cos, cone, delta) == pytest.approx(0.5)
    # Mitsuba: linear in the angle, 1/2 half way in angle
    assert SP.falloff("linear", math.cos(math.radians(25)), cone, delta) == pytest.approx(0.5)
    # a band of zero width is a hard edge in every renderer
    assert SP.falloff("smoothstep", [math.cos(math.radians(29.9)), math.cos(math.radians(30.1))], 30, 0).tolist() \
        == [1.0, 0.0]


@pytest.mark.parametrize("profile,max_error", [("quartic", 0.02), ("smoothstep", 0.005)])
def test_the_profile_image_is_close_to_the_exact_profile(profile, max_error):
    """The bilinear lookup of the written image against the exact profile, at
    the size the writer picks; spotfog's cone (16, delta 5)."""
    size = SP.texture_size(profile, 16.0, 5.0)
    worst, power = SP.texture_error(profile, 16.0, 5.0, size)
    print(f"{profile}: {size} texels, largest error {worst:.4f}, power {power:.2e}")
    assert size <= SP.MAX_SIZE
    assert worst < max_error
    assert power < 1e-4


@pytest.mark.parametrize("version,profile", [("pbrt-v3", "quartic"), ("pbrt-v4", "smoothstep")])
@pytest.mark.parametrize("target", ["mitsuba-3", "mitsuba-0.6"])
def test_mitsuba_reads_the_profile_back(version, profile, target, tmp_path):
    (tmp_path / "s.pbrt").write_text(_scene_text(version))
    scene = sceneport.read(str(tmp_path / "s.pbrt"), version)
    out = sceneport.write(scene, tmp_path / "out", target)
    assert not [d for d in out.diagnostics if d.code == "approximated" and "falloff" in d.message]
    back = sceneport.read(out.main_file)
    (spot,) = back.lights
    assert (spot.falloff, spot.cone_angle) == (profile, 40.0)
    assert spot.cone_delta == pytest.approx(20.0, abs=1e-4)
    assert not [str(d) for d in back.diagnostics if d.severity != "note"]


def test_a_mitsuba_spot_with_another_texture_says_it_is_dropped(tmp_path):
    from sceneport.assets.images import write_image
    write_image(tmp_path / "stripes.exr", np.tile([[0.0, 1.0]], (8, 4)).astype(np.float32))
    (tmp_path / "s.xml").write_text(
        '<scene version="3.0.0"><emitter type="spot"><float name="cutoff_angle" value="30"/>'
        '<texture type="bitmap" name="texture"><string name="filename" value="stripes.exr"/></texture>'
        '</emitter></scene>')
    scene = sceneport.read(str(tmp_path / "s.xml"))
    assert scene.lights[0].falloff == "linear"
    assert [d for d in scene.diagnostics if d.code == "dropped" and "texture" in d.message]


@pytest.mark.parametrize("version,profile", [("pbrt-v3", "quartic"), ("pbrt-v4", "smoothstep")])
def test_mitsuba_renders_the_source_profile(version, profile, tmp_path):
    """A spot (cone 40, delta 20) 3 above a matte floor, converted to Mitsuba
    3: the floor matches pbrt's definition computed here; Mitsuba's own linear
    ramp with the same cone does not."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    (tmp_path / "s.pbrt").write_text(_scene_text(version))
    out = sceneport.write(sceneport.read(str(tmp_path / "s.pbrt"), version), tmp_path / "m3", "mitsuba-3")
    img = np.asarray(render_mitsuba(out.main_file, None, 64, seed=1).image, np.float64)[..., 0]
    exact, linear = _floor_radiance(profile), _floor_radiance("linear")
    err = np.abs(img - exact).mean() / exact.mean()
    err_linear = np.abs(linear - exact).mean() / exact.mean()
    print(f"{profile}: mean {img.mean() / exact.mean():.4f}x, per pixel {err:.4f} (linear ramp: {err_linear:.4f})")
    assert abs(img.mean() / exact.mean() - 1) < 0.01
    assert err < 0.02 < err_linear


def test_rs_pbrt_agrees_with_the_quartic_profile(tmp_path):
    """The same floor in rs_pbrt (pbrt-v3's quartic): the reference formula
    above is pbrt's."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    (tmp_path / "s.pbrt").write_text(_scene_text("pbrt-v3"))
    img = render_rs_pbrt(tmp_path / "s.pbrt", tmp_path / "rs")[..., 0].astype(np.float64)
    exact = _floor_radiance("quartic")
    print(f"rs_pbrt: mean {img.mean() / exact.mean():.4f}x, per pixel {np.abs(img - exact).mean() / exact.mean():.4f}")
    assert abs(img.mean() / exact.mean() - 1) < 0.02  # 8-bit sRGB output


# ---------------------------------------------------------------- cone fits where no texture exists

@pytest.mark.parametrize("source,target", [("smoothstep", "quartic"), ("quartic", "smoothstep"),
                                           ("linear", "quartic"), ("linear", "smoothstep"),
                                           ("smoothstep", "luxcore"), ("linear", "luxcore")])
def test_the_fitted_cone_is_closer_than_the_same_cone(source, target):
    """The writers' fit (the same power, then least squares): measured on the
    floor of `_floor_radiance`, it trades 0.3-0.8% of per-pixel error for a
    mean off by 0 instead of 1.4-4.7% (least squares alone)."""
    for cone, delta in ((16.0, 5.0), (40.0, 20.0)):
        fitted_cone, fitted_delta, residual = SP.cone_fit(source, cone, delta, target, keep_power=True)
        theta = np.radians(np.linspace(0, 1.5 * cone + 1, 2000))
        cos, weight = np.cos(theta), np.sin(theta)
        same = SP.luxcore_intensity(cos, cone, delta) if target == "luxcore" else SP.falloff(target, cos, cone, delta)
        exact = SP.falloff(source, cos, cone, delta)
        inside = theta <= math.radians(cone)
        naive = math.sqrt((weight * (same - exact) ** 2).sum() / weight[inside].sum()) \
            / ((weight * exact)[inside].sum() / weight[inside].sum())
        print(f"{source} -> {target} ({cone}, {delta}): ({fitted_cone}, {fitted_delta}) {residual:.3f} "
              f"vs same cone {naive:.3f}")
        assert residual < 0.6 * naive


def test_rs_pbrt_renders_a_pbrt_v4_spot_closer_with_the_fitted_cone(tmp_path):
    """pbrt-v4's smoothstep spot written for pbrt-v3 (quartic): rs_pbrt's
    floor against the smoothstep floor computed here, and the same-cone
    quartic's distance from it."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    (tmp_path / "s.pbrt").write_text(_scene_text("pbrt-v4"))
    out = sceneport.write(sceneport.read(str(tmp_path / "s.pbrt")), tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    assert [d for d in out.diagnostics if "closest cone" in d.message]
    img = render_rs_pbrt(Path(out.main_file), tmp_path / "v3")[..., 0].astype(np.float64)
    exact = _floor_radiance("smoothstep")
    err = np.abs(img - exact).mean() / exact.mean()
    same_cone = np.abs(_floor_radiance("quartic") - exact).mean() / exact.mean()
    print(f"rs_pbrt with the fitted cone: {err:.4f} off per pixel, mean {img.mean() / exact.mean():.4f}x; "
          f"the same cone: {same_cone:.4f}")
    assert err < 0.5 * same_cone
    assert abs(img.mean() / exact.mean() - 1) < 0.02  # the same power (8-bit output)


def test_luxcore_renders_a_mitsuba_spot_closer_with_the_fitted_cone(tmp_path):
    """Mitsuba's linear ramp written for LuxCore (quartic over cos): LuxCore's
    floor against the linear floor computed here."""
    from test_luxcore_helpers import require_pyluxcore
    lux = require_pyluxcore()
    (tmp_path / "s.pbrt").write_text(_scene_text("pbrt-v3"))
    scene = sceneport.read(str(tmp_path / "s.pbrt"))
    scene.lights[0].falloff = "linear"  # the same spot as Mitsuba would define it
    out = sceneport.write(scene, tmp_path / "lux", "luxcore")
    assert [d for d in out.diagnostics if "closest cone" in d.message]
    img = lux.render(out.main_file, spp=16).image[..., 0].astype(np.float64)[1:]  # one pixel lower (FORMAT-FACTS)
    exact = _floor_radiance("linear")[:-1]
    err = np.abs(img - exact).mean() / exact.mean()
    same_cone = _floor_radiance(lambda cos: SP.luxcore_intensity(cos, 40.0, 20.0))[:-1]  # quartic / cos
    err_same = np.abs(same_cone - exact).mean() / exact.mean()
    print(f"LuxCore with the fitted cone: {err:.4f} off per pixel, mean {img.mean() / exact.mean():.4f}x; "
          f"the same cone: {err_same:.4f}")
    assert err < 0.5 * err_same
    assert abs(img.mean() / exact.mean() - 1) < 0.02  # the same power


@pytest.mark.parametrize("profile", ["quartic", "smoothstep"])
def test_a_luxcore_mappoint_carries_the_profile_exactly(profile, tmp_path):
    """The alternative to the cone fit for LuxCore (passes/spot_profile.py
    `luxcore_map`, not written by the writer yet): the floor under a
    mappoint light holding the profile matches pbrt's definition, without
    LuxCore's spot's 1/cos(theta). Measured: mean 1.0003x (quartic), 0.9998x
    (smoothstep), 0.6-0.7% per pixel; the fitted spot: 8% per pixel."""
    from sceneport.assets.images import write_image
    from test_luxcore_helpers import require_pyluxcore
    lux = require_pyluxcore()
    (tmp_path / "s.pbrt").write_text(_scene_text("pbrt-v3"))
    out = sceneport.write(sceneport.read(str(tmp_path / "s.pbrt")), tmp_path / "lux", "luxcore")
    scn = Path(out.main_file).with_suffix(".scn")
    lines = [ln for ln in scn.read_text().splitlines() if not ln.startswith("scene.lights.")]
    image, factor = SP.luxcore_map(profile, 40.0, 20.0)
    write_image(tmp_path / "lux" / "profile.exr", np.repeat(image[..., None], 3, -1))
    colour = 10.0 * factor
    lines += ['scene.lights.l.type = "mappoint"', 'scene.lights.l.mapfile = "profile.exr"', "scene.lights.l.gamma = 1",
              f"scene.lights.l.color = {colour!r} {colour!r} {colour!r}",
              # light-to-world, column by column: at (0, 0, 3), +z pointing down
              "scene.lights.l.transformation = 1 0 0 0  0 -1 0 0  0 0 -1 0  0 0 3 1"]
    scn.write_text("\n".join(lines) + "\n")
    img = lux.render(out.main_file, spp=16).image[..., 0].astype(np.float64)[1:]  # one pixel lower (FORMAT-FACTS)
    exact = _floor_radiance(profile)[:-1]
    err = np.abs(img - exact).mean() / exact.mean()
    print(f"LuxCore mappoint {profile}: mean {img.mean() / exact.mean():.4f}x, per pixel {err:.4f}")
    assert abs(img.mean() / exact.mean() - 1) < 0.01
    assert err < 0.02


def test_a_luxcore_spot_read_says_its_one_over_cos_is_not_kept(tmp_path):
    """LuxCore's spot emits I falloff / cos(theta) (slg/lights/spotlight.cpp,
    measured in tests/test_spotfog.py); the canonical spot has no 1/cos, so
    reading one says what other renderers will show (30 degrees: 13%)."""
    (tmp_path / "s.scn").write_text('scene.camera.lookat.orig = 0 0 5\nscene.camera.lookat.target = 0 0 0\n'
                                    'scene.camera.up = 0 1 0\nscene.lights.l.type = "spot"\n'
                                    'scene.lights.l.coneangle = 30\n')
    (tmp_path / "s.cfg").write_text('scene.file = "s.scn"\n')
    scene = sceneport.read(str(tmp_path / "s.cfg"))
    notes = [d for d in scene.diagnostics if d.code == "approximated" and "cos(angle)" in d.message]
    assert len(notes) == 1 and "13% darker" in notes[0].message and notes[0].loc.line == 4, notes

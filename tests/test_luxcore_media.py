"""LuxCore media. A LuxCore volume's single scattering (multiscattering 0,
LuxCore's default: slg/volumes/homogenous.cpp) reaches the other writers,
whose renderers always scatter multiply: each reports it instead of losing
it. And homogeneous media converted from one canonical scene render alike in
LuxCore, Mitsuba 3 and rs_pbrt, up to LuxCore's phase function, which is
Schlick's approximation of Henyey-Greenstein (measured here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sceneport
from test_luxcore_helpers import require_pyluxcore

_SCN = """scene.camera.lookat.orig = 0 -6 3
scene.camera.lookat.target = 0 0 0
scene.camera.volume = fog
scene.volumes.fog.type = homogeneous
scene.volumes.fog.absorption = 0.01 0.01 0.01
scene.volumes.fog.scattering = 0.05 0.05 0.05
scene.volumes.fog.multiscattering = {multi}
scene.materials.m.type = matte
scene.materials.m.kd = 0.5 0.5 0.5
scene.materials.m.volume.exterior = fog
scene.shapes.p.type = inlinedmesh
scene.shapes.p.vertices = -10 -10 0 10 -10 0 10 10 0 -10 10 0
scene.shapes.p.faces = 0 1 2 0 2 3
scene.objects.p.shape = p
scene.objects.p.material = m
scene.lights.l.type = point
scene.lights.l.position = 0 0 3
scene.lights.l.color = 1 1 1
"""


@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4", "mitsuba-0.6", "mitsuba-3"])
@pytest.mark.parametrize("multi", [0, 1])
def test_single_scattering_is_reported_by_every_writer(target, multi, tmp_path):
    (tmp_path / "v.scn").write_text(_SCN.format(multi=multi))
    (tmp_path / "v.cfg").write_text("scene.file = v.scn\nfilm.width = 8\nfilm.height = 6\n")
    scene = sceneport.read(tmp_path / "v.cfg")
    assert scene.media["fog"].single_scattering == (multi == 0)
    res = sceneport.write(scene, tmp_path / "out", target)
    said = [d for d in res.diagnostics if d.code == "approximated" and "single scattering" in d.message]
    assert len(said) == (1 if multi == 0 else 0), [str(d) for d in res.diagnostics]


# ------------------------------------------------------------------ renders
# A box of homogeneous medium (an `interface` cube, pbrt-v4 syntax) on a grey
# floor, converted from one canonical scene to LuxCore, Mitsuba 3 and pbrt-v3
# (rs_pbrt): the coefficients' units, `scale`, the sign of g, LuxCore's
# multiscattering and its volume interfaces, checked by rendering. The means
# are unclamped and no emitter is seen, so that noise does not bias them.
_CUBE = ('"point3 P" [-0.6 -0.6 0.01  0.6 -0.6 0.01  0.6 0.6 0.01  -0.6 0.6 0.01  '
         '-0.6 -0.6 1.2  0.6 -0.6 1.2  0.6 0.6 1.2  -0.6 0.6 1.2] '
         '"integer indices" [0 2 1 0 3 2  4 5 6 4 6 7  0 1 5 0 5 4  1 2 6 1 6 5  2 3 7 2 7 6  3 0 4 3 4 7]')


def _medium_scene(sigma_a, sigma_s, g, lights: str, camera="0 -4 3  0 0 0.5", floor=True,
                  scale=1.0) -> str:
    return f'''LookAt {camera}  0 0 1
Camera "perspective" "float fov" 40
Sampler "independent" "integer pixelsamples" 16
Integrator "volpath" "integer maxdepth" 20
Film "rgb" "integer xresolution" 32 "integer yresolution" 24 "string filename" "m.exr"
WorldBegin
{lights}
Material "diffuse" "rgb reflectance" [0.5 0.5 0.5]
{'Shape "trianglemesh" "point3 P" [-5 -5 0  5 -5 0  5 5 0  -5 5 0] "integer indices" [0 1 2 0 2 3]' if floor else ''}
MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [{sigma_a} {sigma_a} {sigma_a}]
  "rgb sigma_s" [{sigma_s} {sigma_s} {sigma_s}] "float g" {g} "float scale" {scale}
AttributeBegin
  MediumInterface "fog" ""
  Material "interface"
  Shape "trianglemesh" {_CUBE}
AttributeEnd
'''


_AREA = ('AttributeBegin AreaLightSource "diffuse" "rgb L" [3 3 3] Shape "trianglemesh" '
         '"point3 P" [-1 -1 3  -1 1 3  1 1 3  1 -1 3] "integer indices" [0 1 2 0 2 3] AttributeEnd')
_ENV = 'LightSource "infinite" "rgb L" [0.5 0.5 0.5]'


def _render(text: str, tmp_path, spp: int, targets=("luxcore", "mitsuba-3", "pbrt-v3")):
    """{target: image}, rows aligned (LuxCore's image sits a row lower)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "s.pbrt").write_text(text)
    scene = sceneport.read(tmp_path / "s.pbrt")
    scene.options.sampler.spp = spp
    images, diags = {}, {}
    for target in targets:
        out = sceneport.write(scene, tmp_path / target, target)
        diags[target] = [d.message for d in out.diagnostics]
        if target == "luxcore":
            images[target] = require_pyluxcore().render(out.main_file, spp=spp, seed=1).image[1:]
        elif target == "mitsuba-3":
            from sceneport.verify.mitsuba import render_mitsuba
            images[target] = render_mitsuba(out.main_file, None, spp).image[:-1]
        else:
            from renderers import require_rs_pbrt
            from sceneport.verify.rs_pbrt import render_rs_pbrt
            require_rs_pbrt()
            images[target] = render_rs_pbrt(out.main_file, tmp_path / "rs", 32, spp)[0][:-1]
    return images, diags


def _require_mitsuba():
    pytest.importorskip("mitsuba")


# Measured at 64 spp (mean, LuxCore / Mitsuba 3 / rs_pbrt) in the pixels the
# medium changes: absorbing 0.0604 / 0.0609 / 0.0601; g 0.7 0.1083-0.1092 /
# 0.1141 / 0.1103 (LuxCore varies from run to run: its threads). LuxCore's
# phase function is Schlick's, not Henyey-Greenstein (docs/format-notes.md), which
# with g != 0 leaves LuxCore 4.3-5.1% below Mitsuba: 7% there, 5% elsewhere.
@pytest.mark.render
@pytest.mark.parametrize("sigma_a, sigma_s, g, scale", [(1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 2.0),
                                                        (0.0, 2.0, 0.7, 1.0), (0.0, 2.0, -0.7, 1.0)],
                         ids=["absorbing", "scattering-scaled", "forward", "backward"])
def test_medium_box_under_an_area_light_renders_alike_in_luxcore_mitsuba_and_rs_pbrt(sigma_a, sigma_s, g, scale,
                                                                                    tmp_path):
    _require_mitsuba()
    require_pyluxcore()
    images, _ = _render(_medium_scene(sigma_a, sigma_s, g, _AREA, scale=scale), tmp_path, 64)
    clear = _render(_medium_scene(0.0, 0.0, 0.0, _AREA), tmp_path / "clear", 64, ("mitsuba-3",))[0]["mitsuba-3"]
    # the pixels the medium changes (the box and its shadow), and the rest
    changed = np.abs(images["mitsuba-3"] - clear).mean(-1) > 0.15 * clear.mean(-1)
    assert changed.sum() > 0.1 * changed.size
    for where in (changed, ~changed):
        mean = {k: float(v[where].mean()) for k, v in images.items()}
        print(mean, "without the medium", float(clear[where].mean()))
        assert abs(mean["luxcore"] / mean["mitsuba-3"] - 1) <= (0.07 if g else 0.05)
        assert abs(mean["pbrt-v3"] / mean["mitsuba-3"] - 1) <= 0.05


# rs_pbrt's volpath lights a diffuse floor by a constant infinite light at
# 0.2x of its own path integrator (0.050 vs 0.250 for L 0.5 on reflectance
# 0.5, measured): rs_pbrt is left out. Measured at 64 spp (LuxCore /
# Mitsuba 3): absorbing 0.2640 / 0.2643, scattering 0.3112 / 0.3040.
@pytest.mark.render
@pytest.mark.parametrize("sigma_a, sigma_s", [(1.0, 0.0), (0.0, 2.0)], ids=["absorbing", "scattering"])
def test_medium_box_under_an_environment_renders_alike_in_luxcore_and_mitsuba(sigma_a, sigma_s, tmp_path):
    _require_mitsuba()
    require_pyluxcore()
    images, _ = _render(_medium_scene(sigma_a, sigma_s, 0.0, _ENV), tmp_path, 64, ("luxcore", "mitsuba-3"))
    mean = {k: float(v.mean()) for k, v in images.items()}
    print(mean)
    assert abs(mean["luxcore"] / mean["mitsuba-3"] - 1) <= 0.05


def _hg(g, c):
    return (1 - g * g) / (1 + g * g - 2 * g * c) ** 1.5 / (4 * math.pi)


def _schlick(g, c):
    k = 1.55 * g - 0.55 * g ** 3  # slg/volumes/volume.cpp SchlickScatter
    return (1 - k * k) / (1 - k * c) ** 2 / (4 * math.pi)


# A thin medium (optical depth 0.06: single scattering) lit by a small far
# light whose light reaches the camera after turning by the angle whose
# cosine is `cos`: the LuxCore/Mitsuba ratio is the ratio of the phase
# functions there. Measured at 64 spp: g 0.7, cos 0.5: 0.915 (Schlick/HG
# 0.889); g 0.7, cos -0.5: 0.598 (0.596); g 0: 1.004; rs_pbrt/Mitsuba 0.93
# in all three.
@pytest.mark.render
@pytest.mark.parametrize("g, cos", [(0.7, 0.5), (0.7, -0.5), (0.0, 0.5)])
def test_luxcore_phase_function_is_schlicks_with_the_sign_of_g(g, cos, tmp_path):
    _require_mitsuba()
    require_pyluxcore()
    sin, dist = math.sqrt(1 - cos * cos), 6.0
    light = (f'AttributeBegin Translate 0 {dist * cos} {0.6 + dist * sin} Rotate {-math.degrees(math.asin(cos))} 1 0 0 '
             'AreaLightSource "diffuse" "rgb L" [2000 2000 2000] Shape "trianglemesh" '
             '"point3 P" [-0.2 -0.2 0  -0.2 0.2 0  0.2 0.2 0  0.2 -0.2 0] "integer indices" [0 1 2 0 2 3] AttributeEnd')
    text = _medium_scene(0.0, 0.05, g, light, camera="0 -4 0.6  0 0 0.6", floor=False)
    # 256 spp: at 64 the ratio for g 0.7, cos 0.5 moves by 5% with the
    # sampler (0.915 and 0.961 measured), at 256 it is 0.904
    images, diags = _render(text, tmp_path, 256, ("luxcore", "mitsuba-3"))
    ratio = images["luxcore"].mean() / images["mitsuba-3"].mean()
    expected = _schlick(g, cos) / _hg(g, cos)
    print(f"LuxCore / Mitsuba {ratio:.3f}, Schlick / Henyey-Greenstein {expected:.3f}")
    assert abs(ratio / expected - 1) <= 0.08
    said = [m for m in diags["luxcore"] if "Schlick" in m]
    assert len(said) == (1 if g else 0), diags["luxcore"]

"""pbrt semantics the reader and writer must get right, on scenes written here."""

from __future__ import annotations

import math
import re

import pytest

import sceneport
from sceneport.scene import materials as M
from sceneport.scene.spectra import RGB

HEAD = 'LookAt 0 0 5  0 0 0  0 1 0\nCamera "perspective" "float fov" [ 45 ]\nWorldBegin\n'


def scene_of(tmp_path, body: str, name="s.pbrt"):
    p = tmp_path / name
    p.write_text(HEAD + body)
    return sceneport.read(p)


def written(scene, tmp_path, fmt):
    out = sceneport.write(scene, tmp_path / fmt, fmt)
    return open(out.main_file).read(), out


def test_roughness_remaps_of_each_version(tmp_path):
    v3 = scene_of(tmp_path, 'WorldEnd\n'.join(['Material "plastic" "float roughness" [ 0.1 ]\nShape "sphere"\n', '']))
    v4 = scene_of(tmp_path, 'Material "coateddiffuse" "float roughness" [ 0.1 ]\nShape "sphere"\n', "v4.pbrt")
    a3 = next(iter(v3.materials.values())).roughness.alpha_u
    a4 = next(iter(v4.materials.values())).roughness.alpha_u
    assert a3 == pytest.approx(0.462, abs=1e-3)  # pbrt-v3 polynomial
    assert a4 == pytest.approx(math.sqrt(0.1))  # pbrt-v4 sqrt


def test_v3_mix_amount_weights_namedmaterial1_and_is_a_spectrum(tmp_path):
    s = scene_of(tmp_path, 'MakeNamedMaterial "a" "string type" "matte"\nMakeNamedMaterial "b" "string type" "matte"\n'
                           'MakeNamedMaterial "m" "string type" "mix" "string namedmaterial1" "a" '
                           '"string namedmaterial2" "b" "rgb amount" [ 0.2 0.2 0.2 ]\nWorldEnd\n')
    m = s.materials["m"]
    assert m.materials == ("b", "a") and m.amount == RGB(0.2, 0.2, 0.2)
    text, _ = written(s, tmp_path, "pbrt-v4")
    assert '"string materials" [ "b" "a" ]' in text and '"float amount" [ 0.2 ]' in text
    text3, _ = written(s, tmp_path, "pbrt-v3")
    assert '"rgb amount" [ 0.2 0.2 0.2 ]' in text3 and '"string namedmaterial1" "a"' in text3


def test_plastic_ks_becomes_a_v4_mix(tmp_path):
    s = scene_of(tmp_path, 'Material "plastic" "rgb Kd" [ .5 .5 .5 ] "rgb Ks" [ .25 .25 .25 ]\nShape "sphere"\nWorldEnd\n')
    text, out = written(s, tmp_path, "pbrt-v4")
    assert '"string type" "mix"' in text and '"float amount" [ 0.25 ]' in text
    assert any("mix of diffuse and coateddiffuse" in d.message for d in out.diagnostics)
    zero = scene_of(tmp_path, 'Material "plastic" "rgb Ks" [ 0 0 0 ]\nShape "sphere"\nWorldEnd\n', "z.pbrt")
    text0, _ = written(zero, tmp_path / "z", "pbrt-v4")
    assert '"string type" "diffuse"' in text0 and '"mix"' not in text0


def test_ks_above_one_is_reported(tmp_path):
    s = scene_of(tmp_path, 'Material "plastic" "rgb Ks" [ 2 2 2 ]\nShape "sphere"\nWorldEnd\n')
    _, out = written(s, tmp_path, "pbrt-v4")
    assert any("above 1" in d.message for d in out.diagnostics)


def test_v4_film_exposure_is_iso_times_shutter(tmp_path):
    p = tmp_path / "e.pbrt"
    p.write_text('Camera "perspective" "float shutteropen" 0 "float shutterclose" 0.5\n'
                 'Film "rgb" "float iso" 400\nWorldBegin\nShape "sphere"\n')
    s = sceneport.read(p)
    assert s.options.film.exposure == pytest.approx(2.0)
    text, _ = written(s, tmp_path, "pbrt-v3")
    assert '"float scale" [ 2 ]' in text
    text4, _ = written(s, tmp_path, "pbrt-v4")
    assert '"float iso" [ 400 ]' in text4


def test_coated_conductor_texture_roughness_keeps_its_prefix(tmp_path):
    p = tmp_path / "c.pbrt"
    p.write_text(HEAD.replace("WorldBegin\n", "") + 'WorldBegin\nTexture "r" "float" "constant" "float value" 0.2\n'
                 'Material "coatedconductor" "texture conductor.roughness" "r" "float interface.roughness" 0\n'
                 'Shape "sphere"\n')
    s = sceneport.read(p)
    text, _ = written(s, tmp_path, "pbrt-v4")
    assert '"texture conductor.uroughness" "r"' in text and '"texture uroughness"' not in text
    again = sceneport.read(tmp_path / "pbrt-v4" / "c.pbrt")
    assert not [d for d in again.diagnostics if d.code == "unused-parameter"]


def test_v3_output_quotes_bools(tmp_path):
    s = scene_of(tmp_path, 'AttributeBegin\nAreaLightSource "diffuse" "bool twosided" "true"\nShape "sphere"\n'
                           'AttributeEnd\nWorldEnd\n')
    text, _ = written(s, tmp_path, "pbrt-v3")
    assert '"bool twosided" "true"' in text
    text4, _ = written(s, tmp_path, "pbrt-v4")
    assert '"bool twosided" true' in text4


def test_translucent_with_textured_kd_reports_the_lost_product(tmp_path):
    s = scene_of(tmp_path, 'Texture "t" "color" "constant" "rgb value" [ .5 .5 .5 ]\n'
                           'Material "translucent" "texture Kd" "t" "rgb Ks" [ 0 0 0 ] "rgb reflect" [ .3 .3 .3 ]\n'
                           'Shape "sphere"\nWorldEnd\n')
    assert any(d.code == "approximated" and "translucent" in d.message for d in s.diagnostics)
    m = next(iter(s.materials.values()))
    assert isinstance(m, M.DiffuseTransmission)


def test_v3_blackbody_light_is_luminance_normalised(tmp_path):
    s = scene_of(tmp_path, 'LightSource "point" "blackbody I" [ 6500 2 ]\nShape "sphere"\nWorldEnd\n')
    light = s.lights[0]
    assert light.intensity.normalization == "luminance"
    assert 0.5 < light.scale / 2 < 1.0  # a peak-1 blackbody at 6500 K has a luminance below 1
    text, _ = written(s, tmp_path, "pbrt-v3")
    temp, factor = re.search(r'"blackbody I" \[ ([\d.e+-]+) ([\d.e+-]+) \]', text).groups()
    scale = re.search(r'"rgb scale" \[ ([\d.e+-]+)', text).group(1)
    assert float(temp) == 6500
    assert float(factor) * float(scale) == pytest.approx(2.0, rel=1e-6)  # the source's [6500 2]


def test_v3_sampling_hints_are_reported_not_silently_dropped(tmp_path):
    s = scene_of(tmp_path, 'LightSource "infinite" "integer samples" [ 4 ]\n'
                           'Texture "c" "color" "checkerboard" "string aamode" "closedform"\n'
                           'AttributeBegin\nAreaLightSource "diffuse" "integer nsamples" [ 8 ]\nShape "sphere"\n'
                           'AttributeEnd\nWorldEnd\n')
    dropped = [d.message for d in s.diagnostics if d.code == "dropped"]
    assert any('"integer samples"' in m for m in dropped)
    assert any('"integer nsamples"' in m for m in dropped)
    assert any("aamode" in m for m in dropped)
    assert not s.diagnostics.by_code("unused-parameter")


def _v3_material_params(text: str, mtype: str) -> dict[str, list[float]]:
    block = re.search(rf'"string type" "{mtype}"\n((?:    "[^\n]*\n)*)', text)
    assert block, f"no {mtype} material in:\n{text}"
    return {m.group(1): [float(x) for x in m.group(2).split()]
            for m in re.finditer(r'"(?:rgb|float) (\w+)" \[ ([^\]]*) \]', block.group(1))}


def test_v4_coateddiffuse_goes_to_v3_uber_with_the_coat_losses(tmp_path):
    # pbrt-v3 plastic's Fresnel is that of light leaving the glass (total
    # reflection past 41.8 degrees); uber has the coat's own interface and eta.
    s = scene_of(tmp_path, 'Material "coateddiffuse" "rgb reflectance" [ 1 0.5 0 ] "float eta" [ 1.33 ]\n'
                           '"float thickness" [ 0 ]\nShape "sphere"\n')
    text, out = written(s, tmp_path, "pbrt-v3")
    ps = _v3_material_params(text, "uber")
    assert ps["eta"] == [pytest.approx(1.33)]
    f0 = ((1.33 - 1) / (1.33 + 1)) ** 2
    kd = ps["Kd"]
    # A white base under a lossless coat sends out all that the coat does not
    # reflect at normal incidence; a black base stays black; a grey one loses
    # more than the coat's reflection (light trapped by internal reflection).
    assert kd[0] == pytest.approx(1 - f0, rel=1e-6)
    assert kd[2] == 0
    assert kd[1] < 0.5 * (1 - f0)
    assert any(d.code == "approximated" and "uber" in d.message for d in out.diagnostics)


def test_v3_uber_stays_uber_not_plastic(tmp_path):
    # uber's coat has the right Fresnel and its own eta; plastic's does not:
    # a v3 -> v3 conversion must not swap one for the other.
    s = scene_of(tmp_path, 'Material "uber" "rgb Kd" [ .4 .4 .4 ] "rgb Ks" [ 1 1 1 ] "float eta" [ 1.7 ]\n'
                           'Shape "sphere"\nWorldEnd\n')
    text, out = written(s, tmp_path, "pbrt-v3")
    ps = _v3_material_params(text, "uber")
    assert ps["Kd"] == [0.4] * 3 and ps["eta"] == [pytest.approx(1.7)]
    assert '"plastic"' not in text


def test_v3_mix_amount_from_a_float_texture_gets_a_colour_twin(tmp_path):
    """pbrt-v3's mix amount is a spectrum texture (materials/mixmat.cpp); a
    float texture there (e.g. LuxCore's alpha channel) is written twice."""
    from sceneport.scene import Scene
    from sceneport.scene import materials as M
    from sceneport.scene import textures as T
    scene = Scene()
    scene.textures["mask"] = T.CheckerboardTexture(name="mask", kind="float", tex1=1.0, tex2=0.0)
    scene.materials["a"] = M.Diffuse(reflectance=0.8)
    scene.materials["b"] = M.Diffuse(reflectance=0.2)
    scene.materials["m"] = M.Mix(materials=("a", "b"), amount=T.TextureRef("mask"))
    text = open(sceneport.write(scene, tmp_path / "v3", "pbrt-v3").main_file).read()
    assert 'Texture "mask" "float" "checkerboard"' in text
    assert 'Texture "mask-color" "color" "checkerboard"' in text
    assert '"texture amount" "mask-color"' in text
    text4 = open(sceneport.write(scene, tmp_path / "v4", "pbrt-v4").main_file).read()
    assert '"texture amount" "mask"' in text4 and "mask-color" not in text4

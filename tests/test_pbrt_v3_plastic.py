"""pbrt-v3 plastic and uber in Mitsuba: the exact blend of a diffuse and a k-0 conductor.

pbrt-v3 plastic is Kd / pi plus Ks F D G / (4 cos cos), uncoupled, with
FresnelDielectric(1.5, 1) (total internal reflection beyond 41.8 degrees
from the half vector) and GGX alpha from RoughnessToAlpha (pbrt-v3
src/materials/plastic.cpp); uber the same with FresnelDielectric(1, eta)
(uber.cpp). The Mitsuba writers write a blendbsdf whose sum is that
(passes/coated.py pbrt_v3_blend), and the Mitsuba reader reads it back.

Measured here, a sphere under a uniform sky or an area light, 40 px, 64
spp, rs_pbrt against the conversion (mean abs diff / Mitsuba's two-seed
noise, mean ratio of the sphere's inner part and its rim):
- the blend: 1.1-2.7x noise, inner 0.997-1.003, rim 0.955-1.002 (the rim of
  the roughest coats, alpha 0.86, is darker: Mitsuba's uncorrelated
  shadowing), for plastic and uber, constant and textured Kd, Kd + Ks
  above 1;
- Mitsuba roughplastic with the calibrated albedo (what was written
  before for textured Kd and Kd + Ks > 1, and for uber): 3.6-420x noise,
  inner 0.33-1.09, rim 0.22-0.99.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import sceneport
from renderers import mean_abs_diff, render_rs_pbrt, require_rs_pbrt
from sceneport.scene import materials as M
from sceneport.scene import textures as T

W, SPP = 40, 64
SKY = 'LightSource "infinite" "rgb L" [0.6 0.6 0.6]'
AREA = """AttributeBegin
AreaLightSource "diffuse" "rgb L" [20 20 20] "bool twosided" "true"
Translate 0 2.5 -2.5
Rotate 45 1 0 0
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-0.5 -0.5 0 0.5 -0.5 0 0.5 0.5 0 -0.5 0.5 0]
AttributeEnd"""
TEXTURE = ('Texture "stripes" "color" "imagemap" "string filename" "stripes.png" "float uscale" [4]\n'
           'Texture "dim-stripes" "color" "scale" "texture tex1" "stripes" "rgb tex2" [0.8 0.6 0.4]')


def plastic_scene(tmp_path: Path, material: str, light: str = SKY, texture: bool = False) -> Path:
    """A unit sphere seen from 4 units, filling most of a square image."""
    d = tmp_path / "src"
    d.mkdir(parents=True, exist_ok=True)
    if texture:
        img = np.zeros((16, 16, 3), np.uint8)
        img[:, :8], img[:, 8:] = (200, 120, 60), (30, 90, 250)
        Image.fromarray(img).save(d / "stripes.png")
    (d / "plastic.pbrt").write_text(f"""LookAt 0 0 -4  0 0 0  0 1 0
Camera "perspective" "float fov" [32]
Film "image" "integer xresolution" [{W}] "integer yresolution" [{W}] "string filename" "x.exr"
Sampler "halton" "integer pixelsamples" [{SPP}]
Integrator "path" "integer maxdepth" [5]
WorldBegin
{light}
{TEXTURE if texture else ''}
Material {material}
Shape "sphere" "float radius" [1]
WorldEnd
""")
    return d / "plastic.pbrt"


def sphere_masks():
    """The sphere's inner part (view within ~50 degrees of the normal) and its rim."""
    y, x = (np.mgrid[0:W, 0:W] + 0.5 - W / 2) / (W / 2)
    r = np.hypot(x, y) * math.tan(math.radians(16)) / math.tan(math.asin(0.25))
    return r < 0.75, (r > 0.8) & (r < 0.97)


def compare(tmp_path: Path, src: Path) -> tuple[float, float, float, float]:
    """(mean abs diff, noise floor, inner ratio, rim ratio) of the Mitsuba 3
    conversion against rs_pbrt, both as rs_pbrt's 8-bit PNG holds them."""
    from sceneport.verify.mitsuba import render_mitsuba
    from test_render_mitsuba import _as_8bit
    ref = render_rs_pbrt(src, tmp_path / "rs")
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3", force=True)
    a = _as_8bit(render_mitsuba(out.main_file, None, SPP, seed=1).image)
    b = _as_8bit(render_mitsuba(out.main_file, None, SPP, seed=2).image)
    inner, rim = sphere_masks()
    return (mean_abs_diff(a, ref), mean_abs_diff(a, b), a[inner].mean() / ref[inner].mean(),
            a[rim].mean() / ref[rim].mean())


CASES = {
    "plastic-sky": ('"plastic" "rgb Kd" [0.5 0.3 0.15] "rgb Ks" [0.25 0.25 0.25] "float roughness" [0.05]', SKY, False),
    "plastic-area-rough": ('"plastic" "rgb Kd" [0.5 0.3 0.15] "rgb Ks" [0.25 0.25 0.25] "float roughness" [0.3]',
                           AREA, False),
    "plastic-kd-plus-ks-above-1": ('"plastic" "rgb Kd" [0.7 0.42 0.21] "rgb Ks" [0.5 0.5 0.5] '
                                   '"float roughness" [0.05]', SKY, False),
    "plastic-textured-kd": ('"plastic" "texture Kd" "stripes" "rgb Ks" [0.6 0.6 0.6]', SKY, True),
    "plastic-alpha-no-remap": ('"plastic" "rgb Kd" [0.2 0.12 0.06] "rgb Ks" [0.6 0.6 0.6] "float roughness" [0.2] '
                               '"bool remaproughness" "false"', AREA, False),
    "plastic-scaled-texture-kd": ('"plastic" "texture Kd" "dim-stripes" "rgb Ks" [0.4 0.4 0.4] '
                                  '"float roughness" [0.02]', AREA, True),
    "uber-sky": ('"uber" "rgb Kd" [0.5 0.3 0.15] "rgb Ks" [0.25 0.25 0.25] "float roughness" [0.3] '
                 '"float index" [1.8]', SKY, False),
    "uber-area-textured-kd": ('"uber" "texture Kd" "stripes" "rgb Ks" [0.25 0.25 0.25] "float roughness" [0.05]',
                              AREA, True),
}


@pytest.mark.render
@pytest.mark.parametrize("case", sorted(CASES))
def test_pbrt_v3_plastic_in_mitsuba3_renders_as_in_rs_pbrt(case, tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    require_rs_pbrt()
    material, light, texture = CASES[case]
    err, floor, inner, rim = compare(tmp_path, plastic_scene(tmp_path, material, light, texture))
    print(f"{case}: mean abs diff {err:.4f}, noise {floor:.4f} ({err / floor:.2f}x), inner {inner:.3f}, rim {rim:.3f}")
    # the bound of tests/test_render_mitsuba.py (two renderers, 8-bit
    # rounding); roughplastic misses it by 3.6-420x (module docstring)
    assert err <= 2 * floor + 2e-3
    assert abs(inner - 1) < 0.015
    assert abs(rim - 1) < 0.06  # Mitsuba's uncorrelated shadowing darkens the roughest rims (0.955)


# ---------------------------------------------------------------- what is written, and read back

def _blend(xml_file: str) -> ET.Element:
    """The file's one blendbsdf, checked to be the inside of a twosided
    (pbrt shades both sides)."""
    root = ET.parse(xml_file).getroot()
    (outer,) = [e for e in root.iter("bsdf") if e.get("type") == "twosided" and e.find("bsdf") is not None
                and e.find("bsdf").get("type") == "blendbsdf"]
    return outer.find("bsdf")


def _rgb(v) -> np.ndarray:
    return np.array(v.as_tuple() if hasattr(v, "as_tuple") else (v, v, v), dtype=np.float64)


def _value(el: ET.Element, name: str) -> np.ndarray:
    (p,) = [c for c in el if c.get("name") == name]
    if p.tag == "spectrum":
        p = p.find("rgb")
    return np.array([float(x) for x in p.get("value").split(",")]) * np.ones(3)


def test_the_blend_sums_to_kd_and_ks_with_pbrt_v3s_fresnel(tmp_path):
    src = plastic_scene(tmp_path, '"plastic" "rgb Kd" [0.7 0.42 0.21] "rgb Ks" [0.5 0.5 0.5] "float roughness" [0.1]')
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3", force=True)
    blend = _blend(out.main_file)
    w = float(blend.find("float[@name='weight']").get("value"))
    diffuse, conductor = blend.findall("bsdf")
    assert diffuse.get("type") == "diffuse" and conductor.get("type") == "roughconductor"
    np.testing.assert_allclose((1 - w) * _value(diffuse, "reflectance"), [0.7, 0.42, 0.21], rtol=1e-6)
    np.testing.assert_allclose(w * _value(conductor, "specular_reflectance"), [0.5, 0.5, 0.5], rtol=1e-6)
    # FresnelDielectric(1.5, 1) as a k-0 conductor; GGX alpha of roughness 0.1 (pbrt-v3 RoughnessToAlpha)
    assert float(conductor.find("float[@name='eta']").get("value")) == pytest.approx(1 / 1.5)
    assert float(conductor.find("float[@name='k']").get("value")) == 0.0
    assert conductor.find("string[@name='distribution']").get("value") == "ggx"
    assert float(conductor.find("float[@name='alpha']").get("value")) == pytest.approx(0.46176, abs=1e-4)


@pytest.mark.parametrize("target", ["mitsuba-3", "mitsuba-0.6"])
def test_the_blend_reads_back_as_the_same_plastic(target, tmp_path):
    src = plastic_scene(tmp_path, '"uber" "rgb Kd" [0.7 0.42 0.21] "rgb Ks" [0.5 0.5 0.5] "float roughness" [0.1] '
                                  '"float index" [1.7]')
    scene = sceneport.read(src)
    out = sceneport.write(scene, tmp_path / target, target, force=True)
    back = sceneport.read(out.main_file)
    assert not [d for d in back.diagnostics if d.code == "unused-parameter"]
    (m,) = [x for x in back.materials.values() if isinstance(x, M.CoatedDiffuse)]
    (orig,) = scene.materials.values()
    assert (m.model, m.one_sided) == ("pbrt-v3-uber", False)
    assert m.eta == pytest.approx(1.7)
    for part in ("diffuse", "specular"):  # a grey colour may come back as a float
        np.testing.assert_allclose(_rgb(getattr(m, part)), _rgb(getattr(orig, part)), rtol=1e-6)
    assert m.roughness.alpha_u == pytest.approx(orig.roughness.alpha_u, rel=1e-6)
    # and pbrt-v3 again: the same material
    again = sceneport.read(sceneport.write(back, tmp_path / "v3", "pbrt-v3", force=True).main_file)
    (m3,) = again.materials.values()
    assert m3.model == "pbrt-v3-uber" and m3.eta == pytest.approx(1.7)


def test_a_textured_kd_is_baked_scaled_and_reads_back_as_kd(tmp_path):
    from sceneport.assets.images import read_image
    src = plastic_scene(tmp_path, '"plastic" "texture Kd" "stripes" "rgb Ks" [0.3 0.3 0.3]', texture=True)
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3", force=True)
    back = sceneport.read(out.main_file)
    (m,) = [x for x in back.materials.values() if isinstance(x, M.CoatedDiffuse)]
    assert m.model == "pbrt-v3-plastic"
    outer = back.textures[m.diffuse.name]
    assert isinstance(outer, T.ScaleTexture)
    image = back.textures[outer.tex.name]
    baked = read_image(image.filename)[..., :3] * outer.scale
    kd = np.array([200, 120, 60]) / 255.0
    kd = np.where(kd <= 0.04045, kd / 12.92, ((kd + 0.055) / 1.055) ** 2.4)  # the PNG is sRGB
    np.testing.assert_allclose(baked[0, 0], kd, rtol=1e-5)


def test_a_texture_mitsuba_cannot_scale_falls_back_to_roughplastic_and_says_so(tmp_path):
    src = plastic_scene(tmp_path, '"plastic" "texture Kd" "checks" "rgb Ks" [0.3 0.3 0.3]')
    src.write_text(src.read_text().replace(
        "Material", 'Texture "checks" "color" "checkerboard" "float uscale" [4] "float vscale" [4]\nMaterial', 1))
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3", force=True)
    text = Path(out.main_file).read_text()
    assert 'type="roughplastic"' in text and 'type="blendbsdf"' not in text
    assert any("roughplastic" in d.message for d in out.diagnostics)


def test_a_smooth_coat_is_written_with_pbrt_v3s_smallest_alpha(tmp_path):
    # pbrt-v3 core/microfacet.h: TrowbridgeReitzDistribution takes max(0.001, alpha)
    src = plastic_scene(tmp_path, '"plastic" "rgb Kd" [0.5 0.3 0.15] "rgb Ks" [0.25 0.25 0.25] "float roughness" [0] '
                                  '"bool remaproughness" "false"')
    scene = sceneport.read(src)
    (m,) = scene.materials.values()
    m.roughness = M.Roughness(0.0, 0.0)
    out = sceneport.write(scene, tmp_path / "m3", "mitsuba-3", force=True)
    _, conductor = _blend(out.main_file).findall("bsdf")
    assert float(conductor.find("float[@name='alpha']").get("value")) == pytest.approx(0.001)


def test_mitsuba_06_keeps_reflectances_above_1(tmp_path):
    # 0.6 librender/bsdf.cpp: ensureEnergyConservation would scale them down
    src = plastic_scene(tmp_path, '"plastic" "rgb Kd" [0.7 0.42 0.21] "rgb Ks" [0.5 0.5 0.5] "float roughness" [0.1]')
    out = sceneport.write(sceneport.read(src), tmp_path / "m06", "mitsuba-0.6", force=True)
    diffuse, conductor = _blend(out.main_file).findall("bsdf")
    for el in (diffuse, conductor):
        assert el.find("boolean[@name='ensureEnergyConservation']").get("value") == "false"
    w = float(_blend(out.main_file).find("float[@name='weight']").get("value"))
    np.testing.assert_allclose((1 - w) * _value(diffuse, "reflectance"), [0.7, 0.42, 0.21], rtol=1e-6)
    np.testing.assert_allclose(w * _value(conductor, "specularReflectance"), [0.5, 0.5, 0.5], rtol=1e-6)

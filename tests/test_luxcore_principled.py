"""The principled BSDF in LuxCore renders like Mitsuba 3's principled.

LuxCore's own `disney` is not used for it: pyluxcore 2.11 multiplies its
light-sampled value by cos(theta_light) once too often
(slg/materials/disney.cpp Evaluate), which these tests measured at 0.50x of
Mitsuba 3 at 60 degrees. The writer uses glossy2 and metal2 mixed by
`metallic` instead; a LuxCore scene's own disney is kept as it is."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sceneport
from test_luxcore_helpers import require_pyluxcore

SPP = 64


def plane_scene(tmp_path, bsdf: str, light_deg: float, camera_deg: float) -> str:
    a, c = math.radians(light_deg), math.radians(camera_deg)
    xml = f"""<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective"><float name="fov" value="20"/>
    <transform name="to_world"><lookat origin="{-4 * math.sin(c)},0,{4 * math.cos(c)}" target="0,0,0" up="0,1,0"/>
    </transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
    <sampler type="independent"><integer name="sample_count" value="{SPP}"/></sampler>
  </sensor>
  <emitter type="point"><point name="position" value="{3 * math.sin(a)},0,{3 * math.cos(a)}"/>
    <rgb name="intensity" value="10"/></emitter>
  <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>{bsdf}</shape>
</scene>"""
    path = tmp_path / f"plane-{light_deg:g}-{camera_deg:g}.xml"
    path.write_text(xml)
    return str(path)


def both(path, tmp_path):
    from sceneport.verify.mitsuba import render_mitsuba
    lux = require_pyluxcore()
    mitsuba = render_mitsuba(path, None, SPP, seed=1).image[..., :3]
    out = sceneport.write(sceneport.read(path), tmp_path / "lux", "luxcore")
    return mitsuba, lux.render(out.main_file, spp=SPP).image[..., :3], out


ROUGH = '<bsdf type="principled"><rgb name="base_color" value="0.5"/><float name="roughness" value="1"/>' \
        '<float name="specular" value="0"/></bsdf>'


@pytest.mark.parametrize("light_deg", [30, 60])
def test_rough_principled_is_as_bright_as_in_mitsuba(light_deg, tmp_path):
    # measured: 1.00x and 0.97x (LuxCore disney: 0.87x and 0.50x, its cos^2)
    mitsuba, luxcore, out = both(plane_scene(tmp_path, ROUGH, light_deg, 0), tmp_path)
    assert "disney" not in open(out.main_file.replace(".cfg", ".scn")).read()
    ratio = float(luxcore.mean() / mitsuba.mean())
    assert 0.93 < ratio < 1.05, ratio


def test_glossy_principled_highlight_is_kept(tmp_path):
    # the mirror direction of a roughness-0.4 plane: measured 0.91x
    # (Schlick's distribution in glossy2 vs GGX; LuxCore disney: 0.61x)
    bsdf = '<bsdf type="principled"><rgb name="base_color" value="0.5"/><float name="roughness" value="0.4"/></bsdf>'
    mitsuba, luxcore, _ = both(plane_scene(tmp_path, bsdf, 60, 60), tmp_path)
    ratio = float(luxcore.mean() / mitsuba.mean())
    assert 0.85 < ratio < 1.1, ratio


def test_metallic_principled_takes_the_base_colour(tmp_path):
    bsdf = '<bsdf type="principled"><rgb name="base_color" value="0.9, 0.6, 0.2"/><float name="metallic" value="1"/>' \
           '<float name="roughness" value="0.5"/></bsdf>'
    mitsuba, luxcore, _ = both(plane_scene(tmp_path, bsdf, 45, 45), tmp_path)
    m, lc = mitsuba.reshape(-1, 3).mean(0), luxcore.reshape(-1, 3).mean(0)
    np.testing.assert_allclose(lc / lc.sum(), m / m.sum(), atol=0.03)  # the colour
    assert 0.8 < lc.sum() / m.sum() < 1.2, (lc, m)


def test_half_metallic_principled_is_a_mix(tmp_path):
    bsdf = '<bsdf type="principled"><rgb name="base_color" value="0.9, 0.6, 0.2"/><float name="metallic" value="0.5"/>' \
           '<float name="roughness" value="0.5"/></bsdf>'
    mitsuba, luxcore, out = both(plane_scene(tmp_path, bsdf, 45, 45), tmp_path)
    assert '.type = "mix"' in open(out.main_file.replace(".cfg", ".scn")).read()
    m, lc = mitsuba.reshape(-1, 3).mean(0), luxcore.reshape(-1, 3).mean(0)
    np.testing.assert_allclose(lc / lc.sum(), m / m.sum(), atol=0.03)
    assert 0.8 < lc.sum() / m.sum() < 1.2, (lc, m)


def test_textured_metallic_and_roughness_load_in_luxcore(tmp_path):
    from PIL import Image
    Image.fromarray((np.indices((8, 8)).sum(0) % 2 * 255).astype(np.uint8)).save(tmp_path / "mask.png")
    tex = '<texture type="bitmap" name="{0}"><string name="filename" value="mask.png"/>' \
          '<boolean name="raw" value="true"/></texture>'
    bsdf = f'<bsdf type="principled"><rgb name="base_color" value="0.9, 0.6, 0.2"/>{tex.format("metallic")}' \
           f'{tex.format("roughness")}</bsdf>'
    mitsuba, luxcore, out = both(plane_scene(tmp_path, bsdf, 45, 45), tmp_path)
    scn = open(out.main_file.replace(".cfg", ".scn")).read()
    assert '.type = "mix"' in scn and '.type = "scale"' in scn  # amount = metallic, alpha = roughness^2
    assert np.isfinite(luxcore).all() and luxcore.mean() > 0
    m, lc = mitsuba.reshape(-1, 3).mean(0), luxcore.reshape(-1, 3).mean(0)
    assert 0.7 < lc.sum() / m.sum() < 1.3, (lc, m)

"""Image textures carried exactly into every target, checked by rendering.

A quad with a diffuse material textured by a constant 8-bit image faces the
camera under a uniform white environment of radiance 1: a lone plane sees
the whole hemisphere of that light, so the radiance it shows is its albedo,
i.e. the texel value decoded with the texture's colour encoding. The stored
value 30/255 decodes to 0.0089 with gamma 2.2 and 0.0123 with sRGB (38 %
apart), so a wrong or dropped encoding fails the 3 % bound used here; that
bound covers the path tracer's noise at these sample counts (measured
errors: 0.03 % to 0.7 %) and rs_pbrt's 8-bit sRGB output.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

import sceneport
from renderers import render_rs_pbrt, require_rs_pbrt
from sceneport.passes.textures import decode
from test_luxcore_helpers import require_pyluxcore

STORED = np.array([30, 90, 200], dtype=np.uint8)
BOUND = 0.03  # relative, per channel (see the module doc)


def _texture(path: Path) -> None:
    Image.fromarray(np.tile(STORED, (4, 4, 1)), "RGB").save(path)


def _expected(encoding: str, eight_bit: bool = False) -> np.ndarray:
    """The texel decoded; `eight_bit`: rounded to 1/255 after decoding, as
    LuxCore does for an 8-bit file (it keeps the decoded image 8-bit:
    measured, 30/255 at gamma 2.2 renders 2/255, not 0.0090) and rs_pbrt
    for an EXR texture (passes/textures.py READS)."""
    linear = decode(STORED / 255.0, encoding)
    return np.round(linear * 255) / 255 if eight_bit else linear


def _centre(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    return img[h // 4: 3 * h // 4, w // 4: 3 * w // 4].reshape(-1, 3).mean(0)


def _check(got: np.ndarray, encoding: str, what: str, eight_bit: bool = False) -> None:
    want = _expected(encoding, eight_bit)
    rel = np.abs(got - want) / want
    print(f"{what}: rendered {np.round(got, 5)}, {encoding} decode {np.round(want, 5)}, "
          f"relative error {np.round(rel, 4)}")
    assert np.all(rel < BOUND), f"{what}: {got} is not the {encoding} decode {want}"


def _luxcore_source(tmp_path: Path) -> Path:
    """LuxCore scene: imagemap with LuxCore's default gamma 2.2."""
    _texture(tmp_path / "tex.png")
    (tmp_path / "q.scn").write_text(
        "scene.camera.lookat.orig = 0 0 5\nscene.camera.lookat.target = 0 0 0\nscene.camera.up = 0 1 0\n"
        "scene.camera.fieldofview = 20\n"
        "scene.textures.tex.type = imagemap\nscene.textures.tex.file = tex.png\nscene.textures.tex.gamma = 2.2\n"
        "scene.materials.m.type = matte\nscene.materials.m.kd = tex\n"
        "scene.shapes.quad.type = inlinedmesh\n"
        "scene.shapes.quad.vertices = -5 -5 0 5 -5 0 5 5 0 -5 5 0\nscene.shapes.quad.faces = 0 1 2 0 2 3\n"
        "scene.shapes.quad.uvs = 0 0 1 0 1 1 0 1\n"
        "scene.objects.quad.shape = quad\nscene.objects.quad.material = m\n"
        "scene.lights.env.type = constantinfinite\nscene.lights.env.color = 1 1 1\n")
    (tmp_path / "q.cfg").write_text("film.width = 16\nfilm.height = 16\nscene.file = q.scn\n"
                                    "path.pathdepth.total = 2\n")
    return tmp_path / "q.cfg"


_MITSUBA_SOURCE = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="20"/>
    <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="5"/></transform>
    <bsdf type="diffuse">
      <texture type="bitmap" name="reflectance"><string name="filename" value="tex.png"/></texture>
    </bsdf>
  </shape>
  <emitter type="constant"><rgb name="radiance" value="1, 1, 1"/></emitter>
</scene>
"""


def test_luxcore_gamma_texture_renders_in_luxcore_as_its_gamma_decode(tmp_path):
    """The expected value is what LuxCore itself shows for the source."""
    lux = require_pyluxcore()
    r = lux.render(str(_luxcore_source(tmp_path)), spp=16)
    _check(_centre(r.image), "gamma 2.2", "LuxCore source", eight_bit=True)


def test_luxcore_gamma_texture_converted_to_mitsuba3(tmp_path):
    from sceneport.verify.mitsuba import render_mitsuba
    (tmp_path / "src").mkdir()
    src = _luxcore_source(tmp_path / "src")
    res = sceneport.convert(str(src), str(tmp_path / "mi"), "mitsuba-3")
    img = render_mitsuba(res.write.main_file, spp=64).image
    _check(_centre(np.asarray(img)[..., :3]), "gamma 2.2", "LuxCore -> Mitsuba 3")


def test_luxcore_gamma_texture_converted_to_pbrt_v3_for_rs_pbrt(tmp_path):
    require_rs_pbrt()
    (tmp_path / "src").mkdir()
    src = _luxcore_source(tmp_path / "src")
    res = sceneport.convert(str(src), str(tmp_path / "pbrt"), "pbrt-v3", renderer="rs_pbrt")
    work = tmp_path / "work"
    work.mkdir()
    # -i path: rs_pbrt's volpath with the converted "maxdepth" 1 renders
    # this scene at 0.18 of path's radiance (measured; not a texture matter)
    img = render_rs_pbrt(Path(res.write.main_file), work, integrator="path")
    _check(_centre(img), "gamma 2.2", "LuxCore -> pbrt-v3 (rs_pbrt)", eight_bit=True)


def test_mitsuba3_srgb_texture_converted_to_luxcore(tmp_path):
    """Mitsuba 3 bitmaps are sRGB; LuxCore has only a power curve, so the
    texture must arrive decoded (linear float, gamma 1)."""
    from sceneport.verify.mitsuba import render_mitsuba
    _texture(tmp_path / "tex.png")
    (tmp_path / "q.xml").write_text(_MITSUBA_SOURCE)
    _check(_centre(np.asarray(render_mitsuba(tmp_path / "q.xml", spp=64).image)[..., :3]), "srgb",
           "Mitsuba 3 source")
    lux = require_pyluxcore()
    res = sceneport.convert(str(tmp_path / "q.xml"), str(tmp_path / "lux"), "luxcore")
    r = lux.render(res.write.main_file, spp=16)
    _check(_centre(r.image), "srgb", "Mitsuba 3 -> LuxCore")

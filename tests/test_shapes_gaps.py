"""Shapes that did not cross formats: pbrt-v4 bilinearmesh, cylinders in
LuxCore, pbrt projection lights in Mitsuba 3. Renders are 32x32, 16 spp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.passes.bilinear import triangulate
from sceneport.scene import shapes as S
from sceneport.verify.rs_pbrt import render_rs_pbrt

from renderers import require_rs_pbrt
from test_luxcore_helpers import require_pyluxcore

SPP = 16


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# ------------------------------------------------------------------ bilinearmesh

# A planar patch (a 2 x 1 rectangle at z = 0) and a saddle (p11 lifted).
BILINEAR_V4 = '''LookAt 0 0 6  0 0 0  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 32 "integer yresolution" 32 "string filename" "b.exr"
Sampler "independent" "integer pixelsamples" 16
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]
Shape "bilinearmesh" "point3 P" [ -2 0 0  0 0 0  -2 1 0  0 1 0 ]
  "point2 uv" [ 0 0  1 0  0 1  1 1 ]
Shape "bilinearmesh" "point3 P" [ 0 -1 0  2 -1 0  0 1 0  2 1 1.5 ] "integer indices" [ 0 1 2 3 ]
'''


def _bilinear(p00, p10, p01, p11, u, v):
    return (1 - u) * ((1 - v) * p00 + v * p01) + u * ((1 - v) * p10 + v * p11)


def test_bilinearmesh_becomes_a_triangle_mesh(tmp_path):
    scene = sceneport.read(str(_write(tmp_path, "b.pbrt", BILINEAR_V4)))
    flat, saddle = scene.shapes
    assert isinstance(flat, S.TriangleMesh) and isinstance(saddle, S.TriangleMesh)
    # planar: exactly two triangles covering the rectangle (area 2), facing +z
    # like the patch (dp/du x dp/dv), with the given uvs at the corners
    m = flat.mesh
    assert m.indices.shape == (2, 3)
    tri = m.positions[m.indices]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.isclose(0.5 * np.linalg.norm(cross, axis=1).sum(), 2.0)
    assert np.all(cross[:, 2] > 0)
    corner = {tuple(p): tuple(uv) for p, uv in zip(m.positions, m.uvs)}
    assert corner[(0.0, 1.0, 0.0)] == (1.0, 1.0) and corner[(-2.0, 0.0, 0.0)] == (0.0, 0.0)
    # curved: every vertex lies on pbrt's bilinear surface at its own (u, v)
    s = saddle.mesh
    c = np.array([[0, -1, 0], [2, -1, 0], [0, 1, 0], [2, 1, 1.5]], dtype=float)
    on_surface = np.array([_bilinear(*c, u, v) for u, v in s.uvs])
    assert len(s.indices) == 2 * 8 * 8
    assert np.allclose(s.positions, on_surface)
    codes = {(d.code, "non-planar" in d.message) for d in scene.diagnostics}
    assert ("approximated", True) in codes


def test_bilinear_saddle_tessellation_is_close_to_the_surface():
    """Midpoints of the grid's triangles stay within 1% of the patch size
    from the bilinear surface (the 8x8 grid's error bound)."""
    c = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1.0]])
    mesh, curved = triangulate(c, [0, 1, 2, 3])
    assert curved == 1
    tri_uv = mesh.uvs[mesh.indices].mean(axis=1)
    tri_p = mesh.positions[mesh.indices].mean(axis=1)
    exact = np.array([_bilinear(*c, u, v) for u, v in tri_uv])
    assert np.max(np.linalg.norm(tri_p - exact, axis=1)) < 0.01


def test_bilinearmesh_renders_in_mitsuba_like_its_triangle_twin(tmp_path):
    """The planar patch converted to Mitsuba 3 renders as the same quad given
    as a pbrt-v4 trianglemesh (the patch's two triangles, written by hand)."""
    pytest.importorskip("mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    flat_only = BILINEAR_V4.split('Shape "bilinearmesh" "point3 P" [ 0 -1')[0]
    twin = flat_only.replace('Shape "bilinearmesh"', 'Shape "trianglemesh" "integer indices" [ 0 1 3  0 3 2 ]')
    imgs = []
    for name, text in (("patch.pbrt", flat_only), ("twin.pbrt", twin)):
        out = sceneport.write(sceneport.read(str(_write(tmp_path, name, text))), str(tmp_path / name[:-5]),
                              "mitsuba-3")
        assert not any(d.code == "dropped" and "shape" in d.message for d in out.diagnostics)
        imgs.append(render_mitsuba(out.main_file, width=32, spp=SPP).image)
    lit = imgs[1].mean(-1) < 0.75  # the grey quad against the white sky
    assert 40 < lit.sum() < 400
    assert np.array_equal(imgs[0].mean(-1) < 0.75, lit)
    assert np.abs(imgs[0] - imgs[1]).max() < 1e-6


# ------------------------------------------------------------------ cylinder

# A partial cylinder (270 degrees, z from -0.6 to 0.9) seen from the side and
# above, so that its outside, its inside and the cut are all in view.
CYLINDER_V3 = '''LookAt 3 -4 2.5  0 0 0.15  0 0 1
Camera "perspective" "float fov" [ 30 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" "c.exr"
Sampler "halton" "integer pixelsamples" [ 16 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
LightSource "distant" "point from" [ 1 -1 3 ] "point to" [ 0 0 0 ] "rgb L" [ 3 3 3 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
AttributeBegin
  Rotate 20 0 0 1
  Shape "cylinder" "float radius" [ 1 ] "float zmin" [ -0.6 ] "float zmax" [ 0.9 ] "float phimax" [ 270 ]
AttributeEnd
WorldEnd
'''


def test_cylinder_renders_in_luxcore_like_rs_pbrt(tmp_path):
    """Measured: the silhouettes differ in 2 of 1024 pixels (the tessellation
    and LuxCore's one-pixel offset at edges), mean brightness 1.0x."""
    lux = require_pyluxcore()
    require_rs_pbrt()
    src = _write(tmp_path, "c.pbrt", CYLINDER_V3)
    ref = render_rs_pbrt(src, tmp_path / "rs", width=32, spp=SPP)[0]
    out = sceneport.write(sceneport.read(str(src)), str(tmp_path / "lux"), "luxcore")
    assert not any(d.code == "dropped" for d in out.diagnostics), [str(d) for d in out.diagnostics]
    img = lux.render(out.main_file, spp=SPP).image
    a, b = ref[:-1], img[1:]  # LuxCore sits one pixel lower (FORMAT-FACTS)
    mask_a, mask_b = a.mean(-1) > 0.02, b.mean(-1) > 0.02
    assert mask_a.sum() > 100
    assert np.sum(mask_a != mask_b) <= 0.03 * mask_a.size
    assert abs(a.mean() / b.mean() - 1) < 0.05


# ------------------------------------------------------------------ projector

PROJECTOR_V3 = '''LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 50 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" "p.exr"
Sampler "halton" "integer pixelsamples" [ 16 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
AttributeBegin
  Translate 0.3 0.2 4
  Rotate 180 1 0 0
  Rotate 10 0 0 1
  LightSource "projection" "string mapname" "slide.hdr" "float fov" [ 40 ] "rgb I" [ 10 8 6 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -3 -3 0  3 -3 0  3 3 0  -3 3 0 ]
WorldEnd
'''


def test_projection_light_renders_in_mitsuba_like_rs_pbrt(tmp_path):
    """A landscape slide with a red top-left quarter projected on a wall:
    Mitsuba 3's projector puts the red patch where rs_pbrt does and is as
    bright, off-axis too (pbrt's cos^3 falloff baked into the image).
    Measured: mean ratio 0.994-0.996 per channel, each image quarter within
    1%, the red masks (263 pixels) differ in 4 edge pixels."""
    pytest.importorskip("mitsuba")
    require_rs_pbrt()
    from sceneport.assets.images import write_image
    from sceneport.verify.mitsuba import render_mitsuba
    slide = np.full((4, 8, 3), 0.5, np.float32)
    slide[:2, :4] = [1.0, 0.0, 0.0]
    write_image(tmp_path / "slide.hdr", slide)  # rs_pbrt reads projection images only as .hdr
    src = _write(tmp_path, "p.pbrt", PROJECTOR_V3)
    ref = render_rs_pbrt(src, tmp_path / "rs", width=32, spp=SPP)[0]
    out = sceneport.write(sceneport.read(str(src)), str(tmp_path / "m3"), "mitsuba-3")
    assert not any(d.code == "dropped" and "light" in d.message for d in out.diagnostics)
    img = render_mitsuba(out.main_file, width=32, spp=SPP).image
    assert ref.mean() > 0.01
    assert np.all(np.abs(ref.mean(axis=(0, 1)) / img.mean(axis=(0, 1)) - 1) < 0.03)
    red_ref = ref[..., 0] > 1.5 * ref[..., 1] + 0.01
    red_img = img[..., 0] > 1.5 * img[..., 1] + 0.01
    assert red_ref.sum() > 100
    assert np.sum(red_ref != red_img) <= 0.03 * red_ref.sum()  # edge pixels of the patch
    for quarter in (np.s_[:16, :16], np.s_[:16, 16:], np.s_[16:, :16], np.s_[16:, 16:]):
        assert abs(ref[quarter].mean() / img[quarter].mean() - 1) < 0.03
    lit = ref.mean(-1) > 0.005
    assert np.sum(lit != (img.mean(-1) > 0.005)) <= 0.02 * lit.size


MITSUBA_PROJECTOR = '''<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    </sensor>
    <emitter type="projector">
        <texture type="bitmap" name="irradiance"><string name="filename" value="slide.png"/></texture>
        <float name="scale" value="3"/>
        <float name="fov" value="25"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world"><lookat origin="0.2, 0.1, 4" target="0, 0, 0" up="0.3, 1, 0"/></transform>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
</scene>
'''


def test_mitsuba_projector_survives_pbrt_and_back(tmp_path):
    """A Mitsuba 3 projector (an sRGB PNG, fov along y) read into the model
    (pbrt's definition), written as pbrt-v3, read back and written as
    Mitsuba 3 renders as the original: the un-baking on read is the inverse
    of the baking on write. Measured: max difference 5e-8 of a mean 0.007."""
    pytest.importorskip("mitsuba")
    from PIL import Image
    from sceneport.verify.mitsuba import render_mitsuba
    slide = np.zeros((6, 10, 3), np.uint8)
    slide[...] = (90, 140, 200)
    slide[:3, :5] = (250, 30, 30)
    Image.fromarray(slide).save(tmp_path / "slide.png")
    src = _write(tmp_path, "p.xml", MITSUBA_PROJECTOR)
    ref = render_mitsuba(str(src), width=32, spp=SPP).image
    light = sceneport.read(str(src)).lights[0]
    # fov 25 along y of a landscape slide is pbrt's fov (the shorter axis)
    assert light.fov == pytest.approx(25.0)
    v3 = sceneport.write(sceneport.read(str(src)), str(tmp_path / "v3"), "pbrt-v3")
    assert 'LightSource "projection"' in Path(v3.main_file).read_text()
    back = sceneport.write(sceneport.read(v3.main_file), str(tmp_path / "m3"), "mitsuba-3")
    img = render_mitsuba(back.main_file, width=32, spp=SPP).image
    assert ref.mean() > 0.005
    assert np.sum(ref[..., 0] > 2 * ref[..., 2] + 1e-3) > 20  # the red quarter is on the wall
    assert np.abs(img - ref).max() < 1e-3 * max(ref.max(), 1e-6) + 1e-5

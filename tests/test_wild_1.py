"""Regressions found by converting public scenes from the wild (pbrt-v4,
pbrt-v3, LuxRender v1) to every target and rendering the results.

Each test has a minimal fixture under tests/fixtures/wild/ (w1_*) that
reproduces what the real scene did, and renders with the real renderer
(tiny: 16 px, a few samples per pixel)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.verify.run import _small

FIXTURES = Path(__file__).parent / "fixtures" / "wild"


def _mitsuba():
    pytest.importorskip("mitsuba", reason="Mitsuba 3 is not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    return render_mitsuba


def _luxcore():
    from test_luxcore_helpers import require_pyluxcore
    return require_pyluxcore()


def _pinhole(scene):
    """`scene` with its thin lens closed: the image the lens must not change
    (focus at infinity, a lens radius far below a pixel's footprint)."""
    s = copy.copy(scene)
    s.options = copy.deepcopy(scene.options)
    s.options.camera.lens_radius = 0.0
    return s


# ----------------------------------------------------------------- thin lens at LuxRender's default focus

def _lens_scene():
    scene = sceneport.read(FIXTURES / "w1_lens_default_focus.lxs")
    assert scene.options.camera.lens_radius > 0 and scene.options.camera.focus_distance >= 1e30
    return scene


@pytest.mark.render
def test_mitsuba3_thin_lens_focused_at_infinity_renders_the_scene(tmp_path):
    """LuxRender's default focaldistance (1e30) with a lens: Mitsuba 3's
    thinlens gave NaN for every ray (black image). Now the floor shows,
    as bright as through a pinhole."""
    render = _mitsuba()
    scene = _lens_scene()
    lens = sceneport.write(_small(scene, 16, 16), tmp_path / "lens", "mitsuba-3")
    pin = sceneport.write(_small(_pinhole(scene), 16, 16), tmp_path / "pin", "mitsuba-3")
    a = render(lens.main_file, spp=16).image
    b = render(pin.main_file, spp=16).image
    assert np.isfinite(a).all()
    assert b.mean() > 0.05
    assert a.mean() == pytest.approx(b.mean(), rel=0.1)


@pytest.mark.render
@pytest.mark.parametrize("target", ["luxcore", "luxrender"])
def test_luxcore_thin_lens_focused_at_infinity_renders_the_scene(tmp_path, target):
    """The same camera in LuxCore (and LuxRender v1 through ParseLXS, which
    hands LuxCore the focus distance): black before, now as bright as the
    pinhole render."""
    lux = _luxcore()
    scene = _lens_scene()
    lens = sceneport.write(_small(scene, 16, 8), tmp_path / "lens", target)
    pin = sceneport.write(_small(_pinhole(scene), 16, 8), tmp_path / "pin", target)
    a = lux.render(lens.main_file, spp=8, lxs=target == "luxrender").image
    b = lux.render(pin.main_file, spp=8, lxs=target == "luxrender").image
    assert np.isfinite(a).all()
    assert b.mean() > 0.05
    assert a.mean() == pytest.approx(b.mean(), rel=0.1)


# ----------------------------------------------------------------- a glass volume named like its material

def _glass_scene():
    scene = sceneport.read(FIXTURES / "w1_glass_volume.lxs")
    assert "glass" in scene.materials and "glass" in scene.media
    return scene


def _slab_and_floor(image):
    """Mean colour under the glass slab (centre) and of the bare floor (corners)."""
    h, w = image.shape[:2]
    centre = image[h // 2 - 2:h // 2 + 2, w // 2 - 2:w // 2 + 2].reshape(-1, 3).mean(axis=0)
    corners = np.concatenate([image[:2, :2], image[:2, -2:], image[-2:, :2], image[-2:, -2:]]).reshape(-1, 3)
    return centre, corners.mean(axis=0)


@pytest.mark.render
def test_luxcore_volume_named_like_a_material_renders(tmp_path):
    """LuxCore keeps volumes and materials in one namespace: a volume written
    under its material's name made LuxCore fail ("std::bad_cast", or "You
    can not replace a material with the volume"). Now it renders, and the
    slab is red (its volume absorbs green and blue)."""
    lux = _luxcore()
    out = sceneport.write(_small(_glass_scene(), 16, 8), tmp_path / "lc", "luxcore")
    image = lux.render(out.main_file, spp=8).image
    slab, floor = _slab_and_floor(image)
    assert floor.min() > 0.05  # lit (the red slab tints the floor around it a little)
    assert slab[0] > 0.05
    # the glass also mirrors the white light above the camera: compare, not bound
    assert slab[0] > 1.5 * slab[1] and slab[0] > 1.5 * slab[2]


@pytest.mark.render
def test_luxrender_volume_named_like_a_material_is_read_by_parselxs(tmp_path):
    """LuxRender v1 keeps volumes and materials apart, but LuxCore's ParseLXS
    (the LuxRender reader here) puts both in one namespace and refused the
    file ("You can not replace a material with the volume: glass"). The
    volume is now written under another name; the file renders. (ParseLXS
    turns homogeneous volumes into clear ones and has no way to colour the
    glass here: only the render is asserted, not the colour.)"""
    lux = _luxcore()
    out = sceneport.write(_small(_glass_scene(), 16, 8), tmp_path / "lxs", "luxrender")
    text = Path(out.main_file).read_text()
    assert 'MakeNamedVolume "glass"' not in text and 'MakeNamedMaterial "glass"' in text
    image = lux.render(out.main_file, spp=8, lxs=True).image
    assert np.isfinite(image).all() and image.mean() > 0.05
    back = sceneport.read(out.main_file)  # and LuxRender reads it as the same scene
    assert len(back.media) == 2 and back.materials.keys() == _glass_scene().materials.keys()


@pytest.mark.render
def test_mitsuba3_medium_with_a_zero_extinction_channel_has_no_nan(tmp_path):
    """A clear volume absorbing only green and blue: Mitsuba 3's volpath gave
    NaN for paths sampled in the red channel (29% of the pixels of
    allmaterials_08). Now every pixel is finite and the slab is red."""
    render = _mitsuba()
    out = sceneport.write(_small(_glass_scene(), 16, 16), tmp_path / "mi", "mitsuba-3")
    image = render(out.main_file, spp=16).image
    assert np.isfinite(image).all()
    slab, floor = _slab_and_floor(image)
    assert floor.min() > 0.05
    assert slab[0] > 0.05
    # the glass also mirrors the white light above the camera: compare, not bound
    assert slab[0] > 1.5 * slab[1] and slab[0] > 1.5 * slab[2]


# ----------------------------------------------------------------- pbrt integrators

AO_V3 = """LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [40]
Film "image" "integer xresolution" [16] "integer yresolution" [16]
Sampler "halton" "integer pixelsamples" [4]
Integrator "ambientocclusion"
WorldBegin
Shape "sphere" "float radius" [1]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-3 -3 -1 3 -3 -1 3 3 -1 -3 3 -1]
WorldEnd
"""


@pytest.mark.render
def test_pbrt_v3_ambient_occlusion_scene_is_read_as_v3_and_written_with_v3s_name(tmp_path):
    """pbrt-v3 has "ambientocclusion" too (core/api.cpp MakeIntegrator), as
    pbrt-v4 does: a v3 file whose only version hint was this integrator was
    taken for pbrt-v4, and the pbrt-v3 writer wrote "ao", which pbrt-v3
    rejects (only rs_pbrt knows it). Now it is read as pbrt-v3, and the
    pbrt-v3 file it writes reads back with no unknown integrator and renders."""
    src = tmp_path / "ao.pbrt"
    src.write_text(AO_V3)
    scene = sceneport.read(src)
    assert scene.source_format == "pbrt-v3"
    assert scene.options.integrator.kind == "ao"
    assert not [d for d in scene.diagnostics if d.code != "note" and d.severity != "note"]
    out = sceneport.write(scene, tmp_path / "v3", "pbrt-v3")
    text = Path(out.main_file).read_text()
    assert 'Integrator "ambientocclusion"' in text
    back = sceneport.read(out.main_file, "pbrt-v3")
    assert back.options.integrator.kind == "ao"
    assert not [d for d in back.diagnostics if d.code == "unknown-type"]
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    image = render_rs_pbrt(Path(out.main_file), tmp_path / "rs")
    # AO of an open sphere over a plane: the sky-facing sphere top is bright,
    # the plane darkens under the sphere
    assert image.mean() > 0.2


def test_pbrt_unknown_integrator_is_reported_where_it_is(tmp_path):
    """A custom integrator (pbrt-v3-scenes' killeroo-simple_depthmap.pbrt has
    "depthmap") was kept without a word; pbrt itself refuses it. Now it is
    reported at its line, and the writers' approximation follows."""
    src = tmp_path / "depth.pbrt"
    src.write_text(AO_V3.replace('"ambientocclusion"', '"depthmap"'))
    scene = sceneport.read(src)
    found = [d for d in scene.diagnostics if d.code == "unknown-type"]
    assert len(found) == 1 and "depthmap" in found[0].message
    assert found[0].loc.line == 5


def test_pbrt_media_with_the_path_integrator_are_reported(tmp_path):
    """pbrt's "path" integrator ignores media, and pbrt warns (pbrt-v4
    cpu/render.cpp); LuxCore and Mitsuba (volpath) render them, so the
    conversions differ from the source render. The reader now says so, at
    the Integrator line (w3ntao/pbrt-minus-scenes cornell-box-volume.pbrt)."""
    src = tmp_path / "fog.pbrt"
    src.write_text('MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_s" [1 1 1]\n'
                   'MediumInterface "" "fog"\n' + AO_V3.replace('"ambientocclusion"', '"path"'))
    scene = sceneport.read(src)
    found = [d for d in scene.diagnostics if "ignores them" in d.message]
    assert len(found) == 1 and found[0].loc.line == 7
    src.write_text(src.read_text().replace('Integrator "path"', 'Integrator "volpath"'))
    assert not [d for d in sceneport.read(src).diagnostics if "ignores them" in d.message]


def test_pbrt_v4_non_square_environment_map_is_an_error_at_its_line(tmp_path):
    """pbrt-v4 refuses an infinite light whose map is not square (lights.cpp:
    it cannot be an equal-area map). It was read, and then every writer but
    pbrt-v4's crashed with a ValueError traceback while resampling it. Now
    the read fails at the light, as pbrt-v4 does."""
    from sceneport.assets.images import write_image
    from sceneport.diagnostics import SceneError
    write_image(tmp_path / "sky.pfm", np.full((4, 8, 3), 0.5, np.float32))
    src = tmp_path / "sky.pbrt"
    src.write_text('Camera "perspective"\nWorldBegin\n'
                   'LightSource "infinite" "string filename" "sky.pfm"\n'
                   'Shape "sphere"\n')
    with pytest.raises(SceneError) as err:
        sceneport.read(src)
    assert err.value.loc.line == 3
    assert "non-square" in str(err.value) and "sky.pfm" in str(err.value)
    write_image(tmp_path / "sky.pfm", np.full((8, 8, 3), 0.5, np.float32))  # square: read and converted
    scene = sceneport.read(src)
    out = sceneport.write(scene, tmp_path / "lc", "luxcore")
    assert Path(out.main_file).exists()


ENV_FLOOR_V4 = """LookAt 0 4 4  0 0 0  0 1 0
Camera "perspective" "float fov" [40]
Film "rgb" "integer xresolution" [16] "integer yresolution" [16] "string filename" "x.exr"
Sampler "independent" "integer pixelsamples" [16]
WorldBegin
LightSource "infinite" "rgb L" [0.5 0.5 0.5]
Material "diffuse" "rgb reflectance" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" [-50 0 -50 50 0 -50 50 0 50 -50 0 50]
Shape "sphere" "float radius" [0.5]
"""


@pytest.mark.render
def test_rs_pbrt_environment_light_is_as_bright_as_in_mitsuba(tmp_path):
    """pbrt-v4's default integrator is volpath; written as volpath for
    rs_pbrt, a floor under an environment light rendered 7x too dark
    (rs_pbrt's volpath: 0.034 against Mitsuba's 0.247; mmp/pbrt-v4-scenes
    bmw-m6, Bitterli teapot). Without media pbrt-v3's volpath is its path
    tracer, which rs_pbrt gets right: now the two renders agree."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    render = _mitsuba()
    src = tmp_path / "env.pbrt"
    src.write_text(ENV_FLOOR_V4)
    scene = sceneport.read(src)
    assert scene.options.integrator.kind == "volpath"
    v3 = sceneport.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    mi = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    a = render_rs_pbrt(Path(v3.main_file), tmp_path / "rs")
    b = render(mi.main_file, spp=16).image
    assert b.mean() > 0.1
    assert a.mean() == pytest.approx(b.mean(), rel=0.1)


def _bright_centroid(image):
    """(row, col) of the mean position of the pixels above half the maximum."""
    lum = np.asarray(image, np.float64)[..., :3].mean(axis=-1)
    rows, cols = np.nonzero(lum > 0.5 * lum.max())
    return rows.mean(), cols.mean()


@pytest.mark.render
def test_mitsuba3_orthographic_screen_window_frames_as_pbrt(tmp_path):
    """An off-centre orthographic screen window was dropped (with a
    warning) by the Mitsuba writer: Mitsuba showed another part of the scene
    (texture-examples.lxs: one ball zoomed in instead of the grid). It is a
    scale and shift of the orthographic frame, now written: the emitting
    square lands on the same pixels in Mitsuba 3 as in rs_pbrt."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    render = _mitsuba()
    scene = sceneport.read(FIXTURES / "w1_ortho_window.lxs")
    mi = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    assert not [d for d in mi.diagnostics if "screen window" in d.message]
    v3 = sceneport.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    a = render(mi.main_file, spp=4).image
    b = render_rs_pbrt(Path(v3.main_file), tmp_path / "rs")
    assert a.shape == b.shape == (24, 16, 3)
    ra, ca = _bright_centroid(a)
    rb, cb = _bright_centroid(b)
    # the square is 4x4 pixels, away from the middle of the film
    assert abs(ra - 12) > 3 or abs(ca - 8) > 3
    assert abs(ra - rb) < 1 and abs(ca - cb) < 1


@pytest.mark.render
def test_luxrender_sphere_carries_a_note_that_parselxs_refuses_it(tmp_path):
    """LuxRender v1 has spheres, disks and cylinders; pyluxcore's ParseLXS
    (the only LuxRender reader here) reads none and refuses the file, which
    most converted pbrt scenes hit (killeroos' light, spheres, cornell-box
    variants). The .lxs keeps the exact sphere, and now says so."""
    lux = _luxcore()
    src = tmp_path / "sphere.pbrt"
    src.write_text(AO_V3.replace('Integrator "ambientocclusion"', 'Integrator "path"')
                   .replace('WorldBegin', 'WorldBegin\nLightSource "infinite" "rgb L" [1 1 1]'))
    out = sceneport.write(sceneport.read(src), tmp_path / "lxs", "luxrender")
    assert 'Shape "sphere"' in Path(out.main_file).read_text()
    notes = [d for d in out.diagnostics if "ParseLXS cannot read" in d.message]
    assert len(notes) == 1 and "sphere" in notes[0].message
    with pytest.raises(RuntimeError, match="Missing shape"):
        lux.render(out.main_file, spp=1, lxs=True)

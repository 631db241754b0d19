"""LuxRender v1: every corpus scene reads; .lxs -> model -> .lxs and
pbrt-v4 -> .lxs -> pbrt-v4 keep the model, except where announced."""

from __future__ import annotations

import pytest

from conftest import corpus_params, entry_path
from modeldiff import diff
from sceneport import api

# Parameters LuxRender v1 reads but that mean nothing to a scene (output files,
# display intervals, colour space of the written image, accelerator tuning):
# reported as unused, and nothing else may be.
OUTPUT_PARAMETERS = {
    "writeinterval", "displayinterval", "premultiplyalpha", "ldr_clamp_method", "write_exr", "write_png",
    "write_png_channels", "write_png_16bit", "write_png_gamutclamp", "write_tga", "write_resume_flm",
    "restart_resume_flm", "reject_warmup", "debug", "colorspace_white", "colorspace_red", "colorspace_green",
    "colorspace_blue", "igi_filename", "igi_writeinterval", "hdr_filename", "hdr_writeinterval", "ldr_filename",
    "ldr_writeinterval", "ldr_displayinterval", "tonemapper", "reinhard_prescale", "reinhard_postscale",
    "reinhard_burn", "dither",
}
# Unused for a reason of LuxRender's own: sunsky takes no "L" (lights/sun.cpp,
# sky.cpp); plastic (= glossy, materials/glossy.cpp) has no "roughness".
SCENE_UNUSED = {("uvmaptest", "L"), ("fullcornell-path", "roughness"), ("26path", "roughness")}  # shinymetal reads u/vroughness only


@pytest.mark.parametrize("row", corpus_params("luxrender-v1"))
def test_corpus_scene_reads_and_names_what_it_does_not_use(row):
    scene = api.read(entry_path(row))
    assert scene.shapes, "the scene has shapes"
    assert any(s.emission is not None for s in scene.shapes) or scene.lights, "the scene has light"
    scene_name = row["path"].split("/")[-1]
    for d in scene.diagnostics.by_code("unused-parameter"):
        assert d.loc is not None and d.loc.line > 0 and d.loc.col > 0, str(d)
        name = d.message.split('"')[1].split()[1]
        assert name in OUTPUT_PARAMETERS or (scene_name, name) in SCENE_UNUSED, str(d)


def _lux_order(scene):
    """The writer's shape order (write.py `shapes`): without emission (those
    without media first), then the emitting ones."""
    plain = sorted((s for s in scene.shapes if s.emission is None), key=lambda s: s.media is not None)
    return plain + [s for s in scene.shapes if s.emission is not None]


@pytest.mark.parametrize("row", corpus_params("luxrender-v1"))
def test_corpus_scene_round_trips_through_lxs(row, tmp_path):
    a = api.read(entry_path(row))
    out = api.write(a, tmp_path / "out", "luxrender")
    b = api.read(out.main_file)
    a.shapes = _lux_order(a)
    differences = [d for d in diff(a, b)
                   # announced: an emission colour given as a blackbody texture is
                   # written as a texture of its own
                   if not d.startswith("textures['light-blackbody-")]
    assert differences == []


PBRT_V4 = """LookAt 1 -4 2  0 0 0.5  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "rgb" "integer xresolution" [ 64 ] "integer yresolution" [ 48 ] "string filename" "x.exr"
Sampler "independent" "integer pixelsamples" [ 8 ]
Integrator "path" "integer maxdepth" [ 4 ]
WorldBegin
Texture "checks" "spectrum" "checkerboard" "float uscale" [ 8 ] "float vscale" [ 8 ]
  "rgb tex1" [ 0.8 0.8 0.8 ] "rgb tex2" [ 0.2 0.2 0.2 ]
MakeNamedMaterial "floor" "string type" "diffuse" "texture reflectance" "checks"
MakeNamedMaterial "gold" "string type" "conductor" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k"
  "float roughness" [ 0.04 ] "bool remaproughness" false
MakeNamedMaterial "glass" "string type" "dielectric" "float eta" [ 1.33 ]
MakeNamedMaterial "mixed" "string type" "mix" "string materials" [ "gold" "glass" ] "float amount" [ 0.25 ]
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 5 5 5 ]
  Translate 0 0 3
  ReverseOrientation
  Shape "disk" "float radius" [ 0.5 ]
AttributeEnd
LightSource "point" "point3 from" [ 1 1 2 ] "rgb I" [ 2 2 2 ]
NamedMaterial "floor"
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ -3 -3 0 3 -3 0 3 3 0 -3 3 0 ]
  "point2 uv" [ 0 0 1 0 1 1 0 1 ]
AttributeBegin
  Translate 0 0 0.5
  NamedMaterial "gold"
  Shape "sphere" "float radius" [ 0.5 ]
AttributeEnd
AttributeBegin
  Translate 1 0 0.3
  NamedMaterial "mixed"
  Shape "sphere" "float radius" [ 0.3 ]
AttributeEnd
"""


def test_pbrt_v4_through_lxs_back_to_pbrt_v4(tmp_path):
    (tmp_path / "s.pbrt").write_text(PBRT_V4)
    a = api.read(tmp_path / "s.pbrt")
    lxs = api.write(a, tmp_path / "lux", "luxrender").main_file
    back = api.write(api.read(lxs), tmp_path / "pbrt", "pbrt-v4").main_file
    b = api.read(back)
    a.shapes = _lux_order(a)
    differences = diff(a, b)
    announced = (
        "options.sampler.kind",  # LuxRender's samplers: random / lowdiscrepancy
        "options.film.filename",  # LuxRender names an output stem, no extension
        "options.film.params",  # LuxRender's tone mapping (linear) is kept for LuxRender
        "options.integrator.kind",  # pbrt-v4 volpath/path -> LuxRender path
        "options.camera.focus_distance",  # LuxRender's "infinite" focus is 1e30, pbrt's 1e6
        "materials['sceneport-default']",  # a shape without material gets pbrt's default, explicit
    )
    left = [d for d in differences if not d.startswith(announced)
            and not d.endswith(".material: NoneType None != str 'sceneport-default'")]
    assert left == []
    # What must hold exactly: the camera, the roughness as alpha, the mix weight.
    assert not [d for d in differences if d.startswith(("options.camera.transform", "options.camera.fov",
                                                         "materials['mixed']", "materials['gold']"))]

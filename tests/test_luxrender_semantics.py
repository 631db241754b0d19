"""LuxRender v1 semantics as the reader lowers them (each fact from
LuxRender's source, cited in formats/luxrender/read.py), and what the
writer must say for LuxRender to read it back the same."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.formats import detect_format
from sceneport.scene import materials as M
from sceneport.scene import shapes as S
from sceneport.scene.spectra import RGB, NamedSpectrum

HEAD = 'LookAt 0 -5 0  0 0 0  0 0 1\nCamera "perspective" "float fov" [45]\n' \
       'Film "fleximage" "integer xresolution" [40] "integer yresolution" [20]\nWorldBegin\n'
TRI = '"integer indices" [0 1 2] "point P" [0 0 0 1 0 0 0 0 1]'
FIXTURES = Path(__file__).parent / "fixtures" / "luxrender"


def read(tmp_path, world: str, head: str = HEAD, files: dict | None = None):
    for name, text in (files or {}).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "s.lxs").write_text(head + world + "\nWorldEnd\n")
    return api.read(tmp_path / "s.lxs")


def test_lookat_is_mirrored_against_pbrt(tmp_path):
    """luxrays LookAt: camera +x = cross(dir, up). Looking along +y with +z
    up, image right is world +x (pbrt's LookAt would put -x there)."""
    cam = read(tmp_path, "").options.camera
    assert np.allclose(cam.transform[:3, 0], [1, 0, 0])
    assert np.allclose(cam.transform[:3, 2], [0, 1, 0])
    assert (cam.fov, cam.fov_axis) == (45.0, "smaller")  # cameras/perspective.cpp default window


def test_mirrored_screen_window_is_a_mirrored_camera(tmp_path):
    head = HEAD.replace('"float fov" [45]', '"float fov" [45] "float screenwindow" [2 -2 -1 1]')
    cam = read(tmp_path, "", head).options.camera
    assert np.allclose(cam.transform[:3, 0], [-1, 0, 0])
    assert cam.screen_window is None  # (-2, 2, -1, 1) is the default window for 40x20


def test_material_defaults(tmp_path):
    s = read(tmp_path, 'MakeNamedMaterial "m" "string type" ["matte"]\n'
                       'MakeNamedMaterial "g" "string type" ["glossy"]\n'
                       'MakeNamedMaterial "rg" "string type" ["roughglass"]\n'
                       'MakeNamedMaterial "al" "string type" ["metal"]\n'
                       'MakeNamedMaterial "i" "string type" ["glossy"] "float index" [1.5]\n')
    m, g, rg, al, i = (s.materials[k] for k in ("m", "g", "rg", "al", "i"))
    assert m.reflectance == RGB(0.9, 0.9, 0.9)
    from sceneport.formats.luxcore.semantics import ks_from_coat
    ks = ks_from_coat(g.eta, g.specular)  # Ks 1, kept exactly through eta and the specular ratio
    assert g.diffuse == RGB(1, 1, 1) and (ks.r, ks.g, ks.b) == pytest.approx((1, 1, 1))
    assert (g.roughness.alpha_u, g.roughness.alpha_v) == (0.1, 0.1)  # u = alpha (FORMAT-FACTS)
    assert (rg.roughness.alpha_u, rg.eta) == (0.001, 1.5)
    assert (al.eta, al.k) == (NamedSpectrum("metal-Al-eta"), NamedSpectrum("metal-Al-k"))
    assert i.specular == 1.0 and i.eta == 1.5  # index replaces Ks by its Fresnel reflectance


def test_mix_amount_weights_the_second_material(tmp_path):
    s = read(tmp_path, 'MakeNamedMaterial "a" "string type" ["matte"]\n'
                       'MakeNamedMaterial "b" "string type" ["mirror"]\n'
                       'MakeNamedMaterial "x" "string type" ["mix"] "string namedmaterial1" ["a"]\n'
                       '  "string namedmaterial2" ["b"] "float amount" [0.2]\n')
    x = s.materials["x"]
    assert isinstance(x, M.Mix) and x.materials == ("a", "b") and x.amount == 0.2  # model: amount weights [1]


def test_area_light_power_defaults(tmp_path):
    """lights/area.cpp: power 100, efficacy 17 unless given; the colour is
    then normalised by its luminance."""
    s = read(tmp_path, 'AreaLightSource "area" "color L" [0.5 0.5 0.5]\nShape "trianglemesh" ' + TRI + "\n"
                       'AreaLightSource "area" "color L" [2 2 2] "float power" [0]\nShape "trianglemesh" ' + TRI)
    e1, e2 = s.shapes[0].emission, s.shapes[1].emission
    assert e1.power == pytest.approx(1700.0)
    assert e1.radiance.r == pytest.approx(1 / 0.99999, rel=1e-4)
    assert e2.power is None and e2.radiance == RGB(2, 2, 2)


def test_image_gamma_and_v_orientation(tmp_path):
    s = read(tmp_path, 'Texture "a" "color" "imagemap" "string filename" ["a.png"]\n'
                       'Texture "b" "color" "imagemap" "string filename" ["a.png"] "float gamma" [2.2]\n'
                       'LightSource "infinite" "string mapname" ["a.png"]\n')
    a, b = s.textures["a"], s.textures["b"]
    assert (a.encoding, b.encoding) == ("linear", "gamma 2.2")  # imagemap.cpp: gamma 1
    assert (a.mapping.sv, a.mapping.dv) == (-1.0, 1.0)  # v = 0 is the top row
    assert s.lights[0].encoding == "linear"  # infinite.cpp: gamma 1
    assert s.diagnostics.by_code("missing-file")


def test_includes_instances_motion_and_quads(tmp_path):
    s = read(tmp_path, 'Include "m.lxm"\nObjectBegin "o"\nNamedMaterial "red"\nShape "mesh" '
                       '"integer quadindices" [0 1 2 3] "point P" [0 0 0 1 0 0 1 1 0 0 1 0]\nObjectEnd\n'
                       'Translate 1 0 0\nObjectInstance "o"\n'
                       'MotionBegin [0 1]\nTransform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]\n'
                       'Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 2 1]\nMotionEnd\nShape "trianglemesh" ' + TRI,
             files={"m.lxm": 'MakeNamedMaterial "red" "string type" ["matte"] "color Kd" [1 0 0]\n'})
    assert s.materials["red"].reflectance == RGB(1, 0, 0)
    assert s.groups["o"].shapes[0].mesh.indices.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert np.allclose(s.instances[0].transform[:3, 3], [1, 0, 0])
    moving = s.shapes[0]
    assert moving.transform_end is not None and np.allclose(moving.transform_end[:3, 3], [1, 0, 2])


def test_glass2_takes_its_index_from_the_volumes(tmp_path):
    s = read(tmp_path, 'MakeNamedVolume "water" "clear" "float fresnel" [1.33]\n'
                       'MakeNamedMaterial "g" "string type" ["glass2"]\nNamedMaterial "g"\nInterior "water"\n'
                       'Shape "trianglemesh" ' + TRI)
    assert s.materials["g"].eta == pytest.approx(1.33)
    assert s.shapes[0].media.inside == "water"


def test_unused_parameter_has_its_location(tmp_path):
    s = read(tmp_path, 'Material "matte" "float roughness" [0.2]\nShape "trianglemesh" ' + TRI)
    (d,) = s.diagnostics.by_code("unused-parameter")
    assert (d.loc.line, d.loc.col) == (5, 18) and '"float roughness"' in d.message


def test_writer_states_power_zero_and_is_deterministic(tmp_path):
    """Without `power` LuxRender would normalise an area light to 100 W x 17;
    the writer says power 0 when the model has none."""
    s = read(tmp_path, 'AreaLightSource "area" "color L" [2 2 2] "float power" [0]\nShape "trianglemesh" ' + TRI)
    one = api.write(s, tmp_path / "one", "luxrender").main_file
    two = api.write(s, tmp_path / "two", "luxrender").main_file
    text = Path(one).read_text()
    assert '"float power" [0]' in text and "AttributeBegin" not in text
    assert text == Path(two).read_text()
    again = api.read(one).shapes[0].emission
    assert again.power is None and again.radiance == RGB(2, 2, 2)


def test_fixture_is_detected_and_reads(tmp_path):
    assert detect_format(str(FIXTURES / "box.lxs")).name == "luxrender"
    s = api.read(FIXTURES / "box.lxs")
    assert str(FIXTURES / "box-mat.lxm") in s.source_files
    assert isinstance(s.materials["gold"], M.Conductor) and isinstance(s.materials["blend"], M.Mix)
    assert sum(isinstance(x, S.TriangleMesh) for x in s.shapes) == 6


def test_linear_tone_map_is_the_film_exposure(tmp_path):
    """tonemaps/lineartonemap.h: exposure / fstop^2 * sensitivity * 0.65 / 10
    * (118/255)^gamma; other kernels leave the model's film linear."""
    head = HEAD.replace('"integer yresolution" [20]', '"integer yresolution" [20] "string tonemapkernel" ["linear"] '
                        '"float linear_sensitivity" [200] "float linear_exposure" [0.5] "float linear_fstop" [2] '
                        '"float gamma" [1]')
    s = read(tmp_path, "", head)
    assert s.options.film.exposure == pytest.approx(0.5 / 4 * 200 * 0.065 * 118 / 255)
    again = api.read(api.write(s, tmp_path / "out", "luxrender").main_file)
    assert again.options.film.exposure == pytest.approx(s.options.film.exposure)
    assert read(tmp_path, "").options.film.exposure == 1.0  # autolinear: kept for LuxRender only


def test_plymesh_is_read_and_copied(tmp_path):
    from sceneport.assets.ply import write_ply
    write_ply(str(tmp_path / "tri.ply"), np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]]))
    s = read(tmp_path, 'Shape "plymesh" "string filename" ["tri.ply"]')
    assert s.shapes[0].mesh.indices.tolist() == [[0, 1, 2]]
    out = api.write(s, tmp_path / "out", "luxrender")
    assert (tmp_path / "out" / "tri.ply").exists()
    assert 'Shape "plymesh" "string filename" ["tri.ply"]' in Path(out.main_file).read_text()


def test_physical_coat_is_written_as_an_index(tmp_path):
    """pbrt-v4 coateddiffuse (a dielectric coat of eta 1.5) must not become
    glossy Ks 1 (a coat reflecting everything): it is glossy "index" 1.5,
    which LuxRender turns into the Fresnel reflectance 0.04."""
    (tmp_path / "c.pbrt").write_text('LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective"\nWorldBegin\n'
                                     'Material "coateddiffuse" "rgb reflectance" [0.2 0.4 0.6]\nShape "sphere"\n')
    out = api.convert(str(tmp_path / "c.pbrt"), tmp_path / "out", "luxrender").main_file
    text = Path(out).read_text()
    assert '"float index" [1.5]' in text and '"color Ks"' not in text
    back = api.read(out)
    m = next(iter(back.materials.values()))
    assert m.specular == 1.0 and m.eta == pytest.approx(1.5)  # a physical coat of index 1.5
    # glossy's Kd is the one that gives pbrt-v4's albedo (passes/coated.py),
    # so going on to pbrt-v4 gives back the source's reflectance
    v4 = api.read(api.write(back, tmp_path / "v4", "pbrt-v4").main_file)
    r = next(iter(v4.materials.values())).diffuse
    assert (r.r, r.g, r.b) == pytest.approx((0.2, 0.4, 0.6), abs=2e-3)


def test_colour_texture_used_as_bump_is_written_as_float(tmp_path):
    """LuxCore lets a colour texture drive a bump map; LuxRender needs a float
    texture there: the writer adds a float twin and the result reads back."""
    from sceneport.scene import textures as T
    from sceneport.scene.scene import Scene
    s = Scene()
    s.textures["h"] = T.ImageTexture("h", "spectrum", filename="h.png", encoding="linear")
    s.materials["m"] = M.Diffuse(name="m", bump=T.TextureRef("h"))
    s.shapes.append(S.Sphere(material="m"))
    out = api.write(s, tmp_path / "out", "luxrender").main_file
    back = api.read(out)
    bump = back.materials["m"].bump
    assert back.textures[bump.name].kind == "float" and back.textures[bump.name].filename == "h.png"

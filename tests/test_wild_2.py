"""Regressions found by converting public scenes (Mitsuba 3 / 0.6, LuxCore
SDL, Tungsten) to every target and loading the results in the renderers.

Each test names the public scene that showed the fault; the fixtures are
small scenes written here, never copies of those files.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from PIL import Image

import sceneport as sp
from sceneport.scene import media as MD
from test_luxcore_read import write_scene  # (tmp_path, scn) -> the .cfg of a .scn


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _texture(path, value: int = 128):
    Image.fromarray(np.full((4, 4, 3), value, np.uint8)).save(path)


# mitsuba-data docs/scenes/bsdf_bumpmap_with.xml names the bumpmap's texture
# (<texture name="floor_tiles_bumpmap" ...>); mitsuba3 src/bsdfs/bumpmap.cpp
# takes its one texture child whatever the name.
BUMP_NAMED = """<scene version="3.0.0">
    <bsdf type="bumpmap" id="bumpy">
        <float name="scale" value="0.5"/>
        <texture name="any_name" type="bitmap">
            <boolean name="raw" value="true"/>
            <string name="filename" value="bump.png"/>
        </texture>
        <bsdf type="diffuse"/>
    </bsdf>
    <shape type="sphere"><ref id="bumpy"/></shape>
</scene>
"""


def test_bumpmap_texture_with_a_name_is_read(tmp_path):
    _texture(tmp_path / "bump.png")
    scene = sp.read(_write(tmp_path, "bump.xml", BUMP_NAMED))
    assert scene.materials["bumpy"].bump is not None
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"]
    out = sp.write(scene, tmp_path / "out", "mitsuba-3")
    back = sp.read(out.main_file)
    assert back.materials["bumpy"].bump is not None


def test_bumpmap_with_two_textures_is_an_error(tmp_path):
    _texture(tmp_path / "bump.png")
    two = BUMP_NAMED.replace('<bsdf type="diffuse"/>', '<texture name="other" type="bitmap">'
                             '<string name="filename" value="bump.png"/></texture><bsdf type="diffuse"/>')
    with pytest.raises(sp.SceneError, match=r"bump\.xml:2:\d+: .*one nested texture, found 2"):
        sp.read(_write(tmp_path, "bump.xml", two))


# tungsten data/example-scenes/non-exponential: boxes filled with a medium
# behind a null front wall, then lights outside the boxes. LuxRender keeps
# Interior/Exterior in the graphics state, and the camera takes the Exterior
# in effect at WorldEnd (lux core/context.cpp ParseEnd): the lights and the
# camera inherited the last box's medium.
MEDIUM_THEN_LIGHT = """<scene version="3.0.0">
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    </sensor>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="2"/><float name="albedo" value="0.5"/>
    </medium>
    <shape type="cube" id="box">
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="rectangle" id="lamp">
        <transform name="to_world"><translate y="2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1, 1, 1"/></emitter>
    </shape>
</scene>
"""


def _is_vacuum(medium) -> bool:
    return isinstance(medium, MD.HomogeneousMedium) and all(
        float(np.max(np.atleast_1d(getattr(c, "as_tuple", lambda: c)()))) == 0.0
        for c in (medium.sigma_a, medium.sigma_s))


def test_luxrender_volumes_do_not_leak_to_later_shapes_and_camera(tmp_path):
    scene = sp.read(_write(tmp_path, "boxes.xml", MEDIUM_THEN_LIGHT))
    assert scene.options.camera.medium is None
    out = sp.write(scene, tmp_path / "lxs", "luxrender")
    back = sp.read(out.main_file)
    cam = back.options.camera.medium
    assert cam is None or _is_vacuum(back.media[cam]), f"camera put in volume {cam!r}"
    box = next(s for s in back.shapes if s.media and s.media.inside
               and not _is_vacuum(back.media[s.media.inside]))
    assert box.emission is None
    lamp = next(s for s in back.shapes if s.emission is not None)
    inside = lamp.media.inside if lamp.media else None
    assert inside is None or _is_vacuum(back.media[inside]), f"light inside volume {inside!r}"


# mitsuba-data docs/scenes/bsdf_roughconductor_textured_carbon.xml: conductor
# preset "a-C" (amorphous carbon) is canonical "metal-a-C-eta"; the pbrt,
# LuxRender and LuxCore writers split the name on every hyphen and crashed,
# and pbrt-v4 was given a spectrum name it does not have.
PRESET_CONDUCTOR = """<scene version="3.0.0">
    <bsdf type="conductor" id="carbon"><string name="material" value="{preset}"/></bsdf>
    <shape type="sphere"><ref id="carbon"/></shape>
    <emitter type="constant"/>
</scene>
"""


@pytest.mark.parametrize("preset", ["a-C", "Cr"])
@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4", "luxrender", "luxcore", "mitsuba-3"])
def test_mitsuba_only_conductor_presets_convert(tmp_path, preset, target):
    scene = sp.read(_write(tmp_path, "metal.xml", PRESET_CONDUCTOR.format(preset=preset)))
    out = sp.write(scene, tmp_path / target, target)
    text = open(out.main_file, encoding="utf-8").read()
    if target == "pbrt-v4":
        from sceneport.formats.pbrt.spectra_data import NAMED_SPECTRA
        named = set(re.findall(r'"spectrum \w+" "([^"]+)"', text))
        assert named <= NAMED_SPECTRA, f"pbrt-v4 does not know {named - NAMED_SPECTRA}"
    if target != "mitsuba-3":  # a target without the preset says what it lost
        assert any(d.code in ("dropped", "approximated") and preset in d.message for d in out.diagnostics)
    sp.read(out.main_file, target)  # and reads back


# LuxCoreTestScenes (Blender exports): LynxSpider, OrangeJuice and
# UnderwaterPaintings quote a colour as one string ("3.9 0 31.9"), OilPuddle
# gives a mix texture an inline colour, Prism gives a volume's ior as the name
# of a constfloat1 texture. slg/scene/parsetextures.cpp Scene::GetTexture
# takes a defined texture name first, else splits the value at blanks into an
# implicit constant.
IMPLICIT_CONSTANTS = """
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.textures.ior_tex.type = "constfloat1"
scene.textures.ior_tex.value = 1.33
scene.textures.tint.type = "mix"
scene.textures.tint.amount = 0.25
scene.textures.tint.texture1 = "0.1 0.2 0.3"
scene.textures.tint.texture2 = "1 1 1"
scene.volumes.juice.type = "homogeneous"
scene.volumes.juice.absorption = "3.5 0 31.5"
scene.volumes.juice.scattering = "1 1 1"
scene.volumes.juice.ior = "ior_tex"
scene.materials.glass.type = "glass"
scene.materials.glass.volume.interior = "juice"
scene.materials.wall.type = "matte"
scene.materials.wall.kd = "tint"
scene.objects.ball.material = "glass"
scene.objects.ball.vertices = 0 0 0 1 0 0 0 0 1
scene.objects.ball.faces = 0 1 2
scene.objects.wall.material = "wall"
scene.objects.wall.vertices = 0 1 0 1 1 0 0 1 1
scene.objects.wall.faces = 0 1 2
"""


def test_luxcore_implicit_constant_textures(tmp_path):
    cfg = write_scene(tmp_path, IMPLICIT_CONSTANTS)
    scene = sp.read(cfg)
    juice = scene.media["juice"]
    assert juice.sigma_a.as_tuple() == (3.5, 0.0, 31.5)
    assert juice.sigma_s.as_tuple() == (1.0, 1.0, 1.0)
    assert scene.materials["glass"].eta == pytest.approx(1.33)  # the volume's ior, LuxCore glass.cpp
    tint = scene.textures["tint"]
    assert tint.tex1.as_tuple() == (0.1, 0.2, 0.3)


def test_luxcore_undefined_texture_name_is_still_an_error(tmp_path):
    cfg = write_scene(tmp_path, IMPLICIT_CONSTANTS.replace('texture1 = "0.1 0.2 0.3"', 'texture1 = "nosuch"'))
    with pytest.raises(sp.SceneError, match=r"s\.scn:8:\d+: .*undefined texture 'nosuch'"):
        sp.read(cfg)


# LuxCoreTestScenes keeps its meshes in Git LFS: a clone without LFS has
# pointer files. The first target's write failed with the PLY error and left
# the lazily loaded mesh empty, so the next target crashed (TypeError in the
# LuxRender writer, ValueError in the Tungsten one).
LFS_POINTER = ("version https://git-lfs.github.com/spec/v1\n"
               "oid sha256:f04225306c4c09802ec6c2c30c0b4cb3de2db9f1fe9b3f91201daea0465b3afb\nsize 53825\n")


def test_a_broken_mesh_fails_every_target_with_its_error(tmp_path):
    (tmp_path / "ball.ply").write_text(LFS_POINTER)
    scene = sp.read(write_scene(tmp_path, 'scene.materials.m.type = "matte"\n'
                                'scene.objects.ball.material = "m"\nscene.objects.ball.ply = "ball.ply"\n'))
    for target in ("pbrt-v3", "luxrender", "tungsten", "mitsuba-3"):
        with pytest.raises(sp.SceneError, match=r"ball\.ply:1:1: .*Git LFS pointer"):
            sp.write(scene, tmp_path / target, target)


# mitsuba-data docs/scenes/bsdf_mask_before.xml: a green leaf with a
# tabulated reflectance came out grey in rs_pbrt, whose parser drops an
# inline spectrum (and every parameter after it) without a word.
SPECTRAL_QUAD = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    </sensor>
    <bsdf type="twosided" id="leaf"><bsdf type="diffuse">
        <spectrum name="reflectance" value="400:0.1, 480:0.12, 520:0.47, 560:0.34, 600:0.16, 700:0.16"/>
    </bsdf></bsdf>
    <shape type="rectangle"><ref id="leaf"/></shape>
    <emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
</scene>
"""


def test_rs_pbrt_gets_spectral_reflectances_as_rgb(tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt, rs_pbrt_unsupported
    scene = sp.read(_write(tmp_path, "leaf.xml", SPECTRAL_QUAD))
    out = sp.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    text = open(out.main_file, encoding="utf-8").read()
    assert rs_pbrt_unsupported(text) == []
    assert any(d.code == "approximated" and "inline spectrum" in d.message for d in out.diagnostics)
    require_rs_pbrt()
    image = render_rs_pbrt(out.main_file, tmp_path / "work")
    r, g, b = image[2:6, 2:6].reshape(-1, 3).mean(axis=0)
    assert g > 1.5 * r and g > 1.5 * b, f"the leaf renders ({r:.3f}, {g:.3f}, {b:.3f}), not green"
    # pbrt-v3 itself reads inline spectra: that output keeps the table
    assert '"spectrum Kd" [' in open(sp.write(scene, tmp_path / "v3plain", "pbrt-v3").main_file).read()


# mitsuba-data docs/scenes/include/matpreview.xml (and Mitsuba 3's default)
# is path tracing with max_depth -1, unlimited. It was written to pbrt as
# "maxdepth -1": pbrt-v3 path/volpath (src/integrators/path.cpp) and pbrt-v4
# volpath stop as soon as depth >= maxdepth, so only what the camera sees
# directly would render.
@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4"])
def test_unlimited_depth_is_not_written_as_minus_one_for_pbrt(tmp_path, target):
    scene = sp.read(_write(tmp_path, "s.xml", SPECTRAL_QUAD.replace('value="2"/></integrator>',
                                                                    'value="-1"/></integrator>')))
    assert scene.options.integrator.max_depth == -1
    out = sp.write(scene, tmp_path / target, target)
    depth = int(re.search(r'"integer maxdepth" \[ (-?\d+) \]', open(out.main_file).read()).group(1))
    assert depth >= 100


# mitsuba-data docs/scenes/integrator_depth_*.xml (the spectral cbox): the
# light's tabulated radiance "400:0, 500:8, 600:15.6, 700:18.4" rendered 10x
# too bright through the LuxRender writer, which took the raw table as RGB and
# then multiplied by the luminance kept in the scale (a light spectrum is
# taken at luminance 1 before its scale: scene/lights.py).
SPECTRAL_LIGHT = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0, 3, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="4"/></transform>
        <bsdf type="diffuse"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/><translate y="1.5"/></transform>
        <emitter type="area"><spectrum name="radiance" value="400:0, 500:8, 600:15.6, 700:18.4"/></emitter>
    </shape>
</scene>
"""


def test_spectral_area_light_keeps_its_brightness_in_luxrender(tmp_path):
    from test_luxcore_helpers import require_pyluxcore
    scene = sp.read(_write(tmp_path, "lamp.xml", SPECTRAL_LIGHT))
    lux = require_pyluxcore()
    means = {}
    for target in ("luxcore", "luxrender"):
        out = sp.write(scene, tmp_path / target, target)
        image = lux.render(out.main_file, width=16, spp=8, lxs=target == "luxrender").image
        means[target] = float(np.mean(image[8:]))  # the lit floor
    from sceneport.verify.mitsuba import render_mitsuba
    means["mitsuba-3"] = float(np.mean(render_mitsuba(tmp_path / "lamp.xml", width=16, spp=8).image[8:]))
    assert means["luxrender"] == pytest.approx(means["mitsuba-3"], rel=0.15), means
    assert means["luxcore"] == pytest.approx(means["mitsuba-3"], rel=0.15), means


# mitsuba-data docs/scenes/integrator_depth_1.xml: Mitsuba max_depth 1 shows
# the emitters only (canonical depth 0); the LuxCore writer took 0 for
# unlimited and wrote 64, full global illumination, without a word.
def test_depth_zero_is_not_unlimited_in_luxcore(tmp_path):
    scene = sp.read(_write(tmp_path, "lamp.xml", SPECTRAL_LIGHT.replace('value="3"/></integrator>',
                                                                        'value="1"/></integrator>')))
    assert scene.options.integrator.max_depth == 0
    out = sp.write(scene, tmp_path / "lc", "luxcore")
    assert "path.pathdepth.total = 1\n" in open(out.main_file).read()
    assert any(d.code == "approximated" and "depth 0" in d.message for d in out.diagnostics)


# LuxCore scenes/bigmonkey/bigmonkey.scn and scenes/bevel/*.scn:
# `scene.objects.X.ply = monkey` names a scene.shapes entry; LuxCore looks the
# name up among the defined meshes before it opens a file
# (slg/scene/parseobjects.cpp). The reader looked for a file 'monkey'.
# scenes/bake/scene-caustic.scn: an emission given as the name of a constfloat3
# texture was written to pbrt as `"texture L"`, which pbrt refuses.
SHAPE_BY_PLY_NAME = """
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.shapes.tri.type = "inlinedmesh"
scene.shapes.tri.vertices = 0 0 0 1 0 0 0 0 1
scene.shapes.tri.faces = 0 1 2
scene.textures.white.type = "constfloat3"
scene.textures.white.value = 1 0.5 0.25
scene.materials.lamp.type = "matte"
scene.materials.lamp.emission = "white"
scene.objects.monkey.material = "lamp"
scene.objects.monkey.ply = tri
"""


def test_luxcore_ply_naming_a_shape_and_constant_emission_texture(tmp_path):
    cfg = write_scene(tmp_path, SHAPE_BY_PLY_NAME)
    scene = sp.read(cfg)
    shape, = scene.shapes
    assert len(shape.mesh.positions) == 3
    assert shape.emission.radiance.as_tuple() == pytest.approx((1, 0.5, 0.25))
    for target in ("pbrt-v3", "pbrt-v4"):
        out = sp.write(scene, tmp_path / target, target)
        text = open(out.main_file).read()
        assert '"texture L"' not in text
        assert sp.read(out.main_file, target).shapes[0].emission is not None


# A medium written for Mitsuba 0.6 used sigmaA/sigmaS, which Mitsuba 3 does
# not take when it loads a 0.6 file (every media scene of LuxCore's scenes/
# failed there). 0.6 takes sigmaT/albedo too (src/medium/materials.h).
def test_mitsuba06_medium_loads_in_mitsuba3(tmp_path):
    from sceneport.verify.run import RENDERERS  # Mitsuba 3 on a 0.6 file, samplers swapped
    scene = sp.read(_write(tmp_path, "boxes.xml", MEDIUM_THEN_LIGHT))
    out = sp.write(scene, tmp_path / "m06", "mitsuba-0.6")
    text = open(out.main_file).read()
    assert 'name="sigmaT"' in text and 'name="albedo"' in text
    back = sp.read(out.main_file)
    fog = next(m for m in back.media.values())
    total = np.add(fog.sigma_a.as_tuple() if hasattr(fog.sigma_a, "as_tuple") else (fog.sigma_a,) * 3,
                   fog.sigma_s.as_tuple() if hasattr(fog.sigma_s, "as_tuple") else (fog.sigma_s,) * 3)
    assert np.allclose(total * fog.scale, 2.0)
    image, _ = RENDERERS["mitsuba-0.6"].render(out.main_file, tmp_path / "work", 8, 1, 0)
    assert np.isfinite(image).all()


# LuxCore scenes/bombingtex/bombing-multi-chain.scn: a bombing texture (kept
# by name) refers to its bullet texture by name; the LuxCore writer wrote it
# first, and LuxCore refused "Syntax error in texture name: bullettex"
# (textures must be defined before use, slg/scene/parsetextures.cpp).
# scenes/bake/scene-sc-bake.scn: a colour `dots` texture as transparency was
# written to pbrt-v4 as a float texture reference to a spectrum texture.
KEPT_AND_ALPHA = """
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.textures.zbullet.type = "constfloat3"
scene.textures.zbullet.value = 1 0 0
scene.textures.abomb.type = "bombing"
scene.textures.abomb.background = 0.5
scene.textures.abomb.bullet = zbullet
scene.textures.abomb.bullet.mask = 1
scene.textures.holes.type = "dots"
scene.textures.holes.inside = "0 0 0"
scene.textures.holes.outside = "1 1 1"
scene.materials.m.type = "matte"
scene.materials.m.kd = "abomb"
scene.materials.m.transparency = "holes"
scene.objects.o.material = "m"
scene.objects.o.vertices = 0 0 0 1 0 0 0 0 1
scene.objects.o.faces = 0 1 2
"""


def test_luxcore_kept_texture_after_what_it_names_and_colour_alpha_for_pbrt(tmp_path):
    cfg = write_scene(tmp_path, KEPT_AND_ALPHA)
    scene = sp.read(cfg)
    out = sp.write(scene, tmp_path / "lc", "luxcore")
    scn = open(next(f for f in out.files if f.endswith(".scn"))).read()
    assert scn.index("scene.textures.zbullet.type") < scn.index("scene.textures.abomb.type")
    v4 = sp.write(scene, tmp_path / "v4", "pbrt-v4")
    back = sp.read(v4.main_file, "pbrt-v4")  # pbrt-v4's types: a float texture for "alpha"
    assert back.shapes[0].alpha is not None


# LuxCore scenes/bigmonkey/bigmonkey-mappointlight*.scn: a mappoint light with
# an IES profile and no map was refused ("needs a 'mapfile'"); a mapsphere
# light (kept as unknown) lost its IES file, which LuxCore then could not open.
IES_LIGHTS = """
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.materials.m.type = "matte"
scene.objects.o.material = "m"
scene.objects.o.vertices = 0 0 0 1 0 0 0 0 1
scene.objects.o.faces = 0 1 2
scene.lights.p.type = mappoint
scene.lights.p.position = 0 0 4
scene.lights.p.gain = 10 10 10
scene.lights.p.iesfile = lamp.ies
scene.lights.s.type = mapsphere
scene.lights.s.position = 1 0 4
scene.lights.s.radius = 0.5
scene.lights.s.iesfile = lamp.ies
"""


def test_luxcore_ies_lights(tmp_path):
    from sceneport.scene import lights as L
    cfg = write_scene(tmp_path, IES_LIGHTS)
    (tmp_path / "lamp.ies").write_text("IESNA:LM-63-2002\nTILT=NONE\n")
    scene = sp.read(cfg)
    point = next(x for x in scene.lights if x.name == "p")
    assert isinstance(point, L.PointLight)
    assert point.intensity.as_tuple() == pytest.approx((10 / (4 * np.pi),) * 3)
    assert any(d.code == "approximated" and "IES" in d.message for d in scene.diagnostics)
    out = sp.write(scene, tmp_path / "lc", "luxcore")
    scn = open(next(f for f in out.files if f.endswith(".scn"))).read()
    ies = re.search(r'scene\.lights\.s\.iesfile = "([^"]+)"', scn).group(1)
    assert (tmp_path / "lc" / ies).read_text().startswith("IESNA")


# Bitterli classroom (Mitsuba 0.6 and Tungsten, gonsolo/bitterli): a sun and
# sky about Mitsuba's +y rendered 20x too dark in LuxCore and ParseLXS. Their
# sun takes its elevation from world +z (LuxCore slg/lights/sunlight.cpp, lux
# lights/sun.cpp: SphericalTheta of the world direction), so a sun above a
# +y horizon is below theirs: black. The writers now bake such a sun and sky;
# LuxRender's writer also dropped the baked image (a constant white sky).
SUNSKY_Y_UP = """<scene version="0.5.0">
    <integrator type="path"><integer name="maxDepth" value="3"/></integrator>
    <sensor type="perspective"><float name="fov" value="60"/>
        <transform name="toWorld"><lookat origin="0, 3, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
        <sampler type="independent"><integer name="sampleCount" value="8"/></sampler></sensor>
    <shape type="rectangle">
        <transform name="toWorld"><rotate x="1" angle="-90"/><scale value="10"/></transform>
        <bsdf type="diffuse"/>
    </shape>
    <emitter type="sunsky"><float name="turbidity" value="3"/><vector name="sunDirection" x="-0.5" y="0.7" z="-0.3"/>
        <float name="skyScale" value="{sky}"/><float name="sunScale" value="{sun}"/></emitter>
</scene>
"""


@pytest.mark.parametrize("sun, sky", [(1, 0), (0, 1)], ids=["sun", "sky"])
def test_sun_and_sky_about_y_keep_their_brightness_in_luxcore_and_luxrender(tmp_path, sun, sky):
    from test_luxcore_helpers import require_pyluxcore
    from sceneport.verify.mitsuba import render_mitsuba
    scene = sp.read(_write(tmp_path, "sunsky.xml", SUNSKY_Y_UP.format(sun=sun, sky=sky)))
    m3 = sp.write(scene, tmp_path / "m3", "mitsuba-3")
    reference = float(np.mean(render_mitsuba(m3.main_file, width=16, spp=8).image))
    lux = require_pyluxcore()
    for target in ("luxcore", "luxrender"):
        out = sp.write(scene, tmp_path / target, target)
        assert any("baked" in d.message for d in out.diagnostics)
        mean = float(np.mean(lux.render(out.main_file, width=16, spp=8, lxs=target == "luxrender").image))
        assert mean == pytest.approx(reference, rel=0.1), f"{target}: {mean:.4f} against Mitsuba 3's {reference:.4f}"


# LuxCore scenes/bump/bump-proc.scn (and bump-add, glossycoating, cat-bump):
# a bump texture that is a colour scale of a colour fbm. pbrt takes floats
# for a bump, for v4's scale factor and (bump-proc-mix.scn) for v4's mix
# amount: the writer referred to the colour textures there ("undefined float
# texture" in pbrt-v4).
COLOUR_BUMP = """
scene.camera.lookat.orig = 0 -5 0
scene.camera.lookat.target = 0 0 0
scene.textures.noise.type = fbm
scene.textures.noise.octaves = 8
scene.textures.noise.omega = 0.5
scene.textures.bumps.type = scale
scene.textures.bumps.texture1 = 0.05
scene.textures.bumps.texture2 = noise
scene.materials.m.type = "matte"
scene.materials.m.kd = "bumps"
scene.materials.m.bumptex = "bumps"
scene.textures.checks.type = checkerboard2d
scene.textures.checks.texture1 = 1.0
scene.textures.checks.texture2 = 0.0
scene.materials.white.type = "matte"
scene.materials.mixed.type = "mix"
scene.materials.mixed.material1 = "m"
scene.materials.mixed.material2 = "white"
scene.materials.mixed.amount = checks
scene.objects.o.material = "mixed"
scene.objects.o.vertices = 0 0 0 1 0 0 0 0 1
scene.objects.o.faces = 0 1 2
"""


@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4"])
def test_colour_textures_used_as_floats_get_float_twins_in_pbrt(tmp_path, target):
    cfg = write_scene(tmp_path, COLOUR_BUMP)
    scene = sp.read(cfg)
    out = sp.write(scene, tmp_path / target, target)
    text = open(out.main_file).read()
    float_names = set(re.findall(r'Texture "([^"]+)" "float"', text))
    floats_used = "displacement|bumpmap|scale|amount" if target == "pbrt-v4" else "displacement|bumpmap"
    for used in re.findall(rf'"texture (?:{floats_used})" "([^"]+)"', text):
        assert used in float_names, f"{used} is used as a float but is not a float texture"
    back = sp.read(out.main_file, target)  # types checked by the pbrt reader
    assert back.materials["m"].bump is not None


# LuxCore scenes/bigmonkey/bigmonkey-pointlight.scn lights the scene with a
# `sphere` light (slg/lights/spherelight.cpp: a point light with a radius):
# it was kept as an unknown light, and every other target rendered black.
def test_luxcore_sphere_light_is_a_point_light_with_a_radius(tmp_path):
    from sceneport.scene import lights as L
    scene = sp.read(write_scene(tmp_path, IES_LIGHTS.split("scene.lights.p.")[0]
                                + "scene.lights.b.type = sphere\nscene.lights.b.position = 0 0 4\n"
                                  "scene.lights.b.radius = 0.5\nscene.lights.b.gain = 10 10 10\n"))
    bulb, = scene.lights
    assert isinstance(bulb, L.PointLight) and bulb.radius == 0.5
    assert bulb.intensity.as_tuple() == pytest.approx((10 / (4 * np.pi),) * 3)
    out = sp.write(scene, tmp_path / "lc", "luxcore")
    again, = sp.read(out.main_file).lights
    assert again.radius == 0.5 and again.intensity.as_tuple() == pytest.approx(bulb.intensity.as_tuple())


# mitsuba-data tests/scenes/participating_media/*.xml include
# include/test-scene-base.xml, which includes "include/preamble.xml": found
# from the main scene's folder (mitsuba3 src/core/parser.cpp TagType::Include
# prepends the including file's folder to a resolver that keeps the outer
# ones). The reader looked only next to the including file.
def test_nested_include_resolves_from_the_outer_folders(tmp_path):
    (tmp_path / "include").mkdir()
    _write(tmp_path / "include", "base.xml", '<scene version="3.0.0"><include filename="include/shapes.xml"/></scene>')
    _write(tmp_path / "include", "shapes.xml", '<scene version="3.0.0"><shape type="sphere"/></scene>')
    scene = sp.read(_write(tmp_path, "main.xml", '<scene version="3.0.0"><include filename="include/base.xml"/>'
                                                  "</scene>"))
    assert len(scene.shapes) == 1
    import mitsuba as mi  # Mitsuba 3 itself loads it
    mi.set_variant("scalar_rgb")
    assert len(mi.load_file(str(tmp_path / "main.xml")).shapes()) == 1


# mitsuba-data tests/scenes/various_emitters/test_various_emitters_ptracer.xml:
# an area emitter whose radiance is a bitmap (mitsuba3 src/emitters/area.cpp
# takes a texture) was refused as "must be a colour or spectrum".
def test_textured_area_emitter_is_read(tmp_path):
    _texture(tmp_path / "glow.png", 200)
    scene = sp.read(_write(tmp_path, "glow.xml", """<scene version="3.0.0">
    <shape type="rectangle"><emitter type="area">
        <texture name="radiance" type="bitmap"><string name="filename" value="glow.png"/></texture>
    </emitter></shape>
</scene>"""))
    emission = scene.shapes[0].emission
    assert emission.filename and emission.filename.endswith("glow.png")
    assert any(d.code == "approximated" and "textured area emitter" in d.message for d in scene.diagnostics)
    out = sp.write(scene, tmp_path / "v4", "pbrt-v4")  # pbrt-v4's area light takes the image
    assert '"string filename"' in open(out.main_file).read()


# mitsuba-data tests/scenes/participating_media/test_hetero_*.xml: the
# Tungsten writer drops a heterogeneous medium (with a diagnostic) but the
# shapes still named it, and Tungsten refuses an unknown medium.
def test_tungsten_does_not_name_a_medium_it_did_not_write(tmp_path):
    scene = sp.read(_write(tmp_path, "boxes.xml", MEDIUM_THEN_LIGHT))
    scene.media["fog"] = MD.UnknownMedium(name="fog", type="heterogeneous", source_format="mitsuba-3")
    out = sp.write(scene, tmp_path / "t", "tungsten")
    text = open(out.main_file).read()
    if '"name": "fog"' not in text:
        assert '"fog"' not in text
    sp.read(out.main_file, "tungsten")

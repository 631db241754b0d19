"""Every LuxCore corpus scene reads; what is not read is named; the
semantic rules of the reader on small fixtures of our own."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import sceneport
from conftest import corpus_params, entry_path
from sceneport.scene import textures as T
from sceneport.scene.spectra import RGB, NamedSpectrum

# Render settings that have no place in the scene model (devices, display,
# photon-GI caches, AOV outputs, extra pipelines): they may stay unused.
# Anything under scene.* must be consumed.
NOT_SCENE = re.compile(r"'(opencl\.|screen\.|path\.photongi\.|path\.hybridbackforward\.|film\.outputs\.|"
                       r"film\.imagepipelines\.[1-9]|film\.gamma)")


@pytest.mark.parametrize("row", corpus_params("luxcore"))
def test_corpus_scene_reads_and_consumes_every_scene_property(row):
    scene = sceneport.read(entry_path(row))
    assert scene.source_format == "luxcore"
    assert scene.shapes, "meshes were read"
    for s in scene.shapes:
        assert len(s.mesh.positions) > 0 and len(s.mesh.indices) > 0
    unused = [d.message for d in scene.diagnostics if d.code == "unused-parameter"]
    assert [u for u in unused if not NOT_SCENE.search(u)] == []


def write_scene(tmp_path, scn: str, cfg: str = "film.width = 40\nfilm.height = 20\n"):
    (tmp_path / "s.scn").write_text(scn)
    (tmp_path / "s.cfg").write_text(cfg + "scene.file = s.scn\n")
    return tmp_path / "s.cfg"


TRI = ("scene.shapes.tri.type = inlinedmesh\nscene.shapes.tri.vertices = 0 0 0 1 0 0 0 1 0\n"
       "scene.shapes.tri.faces = 0 1 2\nscene.shapes.tri.uvs = 0 0 1 0 0 1\n")


def test_material_semantics(tmp_path):
    scn = TRI + """
scene.materials.rough.type = metal2
scene.materials.rough.preset = gold
scene.materials.rough.uroughness = 0.2
scene.materials.nk.type = metal2
scene.materials.nk.n = 0.2 0.9 1.1
scene.materials.nk.k = 3.9 2.4 2.1
scene.materials.m.type = mix
scene.materials.m.material1 = rough
scene.materials.m.material2 = nk
scene.materials.m.amount = 0.25
scene.materials.g.type = glossy2
scene.materials.g.kd = 0.5 0.5 0.5
scene.materials.g.ks = 0.04 0.04 0.04
scene.materials.light.type = matte
scene.materials.light.kd = 0
scene.materials.light.emission = 1 1 1
scene.materials.light.emission.power = 100
scene.materials.light.emission.efficiency = 2
scene.objects.o.shape = tri
scene.objects.o.material = light
"""
    s = sceneport.read(write_scene(tmp_path, scn))
    gold = s.materials["rough"]
    assert (gold.eta, gold.k) == (NamedSpectrum("metal-Au-eta"), NamedSpectrum("metal-Au-k"))
    # u*v Schlick = GGX alpha^2: isotropic u is alpha (FORMAT-FACTS)
    assert (gold.roughness.alpha_u, gold.roughness.alpha_v) == (0.2, 0.2)
    assert s.materials["nk"].eta == RGB(0.2, 0.9, 1.1)
    mix = s.materials["m"]
    assert mix.materials == ("rough", "nk") and mix.amount == 0.25  # amount weights material2
    g = s.materials["g"]
    assert abs(g.eta - 1.5) < 1e-9 and g.specular == 1.0  # F0 0.04 is a physical coat of eta 1.5
    em = s.shapes[0].emission
    assert em.power == 200.0 and em.radiance == RGB(1, 1, 1)
    assert not [d for d in s.diagnostics if d.code == "unused-parameter"]


def test_image_texture_gamma_and_v_orientation(tmp_path):
    from PIL import Image
    Image.new("RGB", (2, 2), (255, 0, 0)).save(tmp_path / "red.png")
    scn = TRI + """
scene.textures.t.file = red.png
scene.textures.t.mapping.uvscale = 2 3
scene.textures.t.mapping.uvdelta = 0.1 0.2
scene.materials.m.type = matte
scene.materials.m.kd = t
scene.objects.o.shape = tri
scene.objects.o.material = m
scene.lights.sky.type = constantinfinite
"""
    s = sceneport.read(write_scene(tmp_path, scn))
    t = s.textures["t"]
    assert isinstance(t, T.ImageTexture) and t.encoding == "gamma 2.2"  # LuxCore's default for every file
    # LuxCore v = 0 is the top row: v flips, and so does the mapping's v offset
    m = t.mapping
    assert (m.su, m.sv, m.du) == (2, 3, 0.1) and math.isclose(m.dv, 1 - 3 - 0.2)
    assert np.allclose(s.shapes[0].mesh.uvs, [[0, 1], [1, 1], [0, 0]])


def test_camera_is_mirrored_into_the_canonical_frame(tmp_path):
    scn = TRI + ("scene.camera.lookat.orig = 0 -10 0\nscene.camera.lookat.target = 0 0 0\n"
                 "scene.camera.fieldofview = 40\nscene.materials.m.type = matte\n"
                 "scene.objects.o.shape = tri\nscene.objects.o.material = m\n")
    s = sceneport.read(write_scene(tmp_path, scn))
    cam = s.options.camera
    # LuxCore's image right is cross(dir, up) = (0,1,0)x(0,0,1) = +x world
    assert np.allclose(cam.transform[:3, 0], [1, 0, 0]) and np.allclose(cam.transform[:3, 2], [0, 1, 0])
    assert (cam.fov, cam.fov_axis) == (40, "larger")  # LuxCore's fov is along the longer axis


def _read_scn(tmp_path, scn: str):
    (tmp_path / "t.scn").write_text(scn)
    (tmp_path / "t.cfg").write_text("film.width = 8\nfilm.height = 8\nscene.file = t.scn\n")
    return sceneport.read(tmp_path / "t.cfg")


@pytest.mark.parametrize("ground", [False, True])
def test_sky2_and_sun_read_in_canonical_units(ground, tmp_path):
    """sky2 radiance is Mitsuba 3 sunsky's times LUXCORE_SKY2_SCALE
    (measured, assets/sky.py): a grey gain g reads as scale g x that; sky2
    without its ground continues the horizon below it; the sun is the
    Preetham sun, scale g x PREETHAM_NITS_PER_UNIT (measured, tests/test_sky.py).
    Written back, the gains are g again."""
    from sceneport.assets.sky import LUXCORE_SKY2_SCALE, PREETHAM_NITS_PER_UNIT
    from sceneport.scene import lights as L
    scn = ("scene.lights.sky.type = sky2\nscene.lights.sky.dir = 0 0.6 0.8\nscene.lights.sky.gain = 2 2 2\n"
           "scene.lights.sun.type = sun\nscene.lights.sun.dir = 0 0.6 0.8\nscene.lights.sun.gain = 2 2 2\n")
    if ground:
        scn += "scene.lights.sky.ground.enable = 1\nscene.lights.sky.ground.color = 0.5 0.4 0.3\n"
    scene = _read_scn(tmp_path, scn)
    sky = next(x for x in scene.lights if isinstance(x, L.SkyLight))
    sun = next(x for x in scene.lights if isinstance(x, L.SunLight))
    assert math.isclose(sky.scale, 2 * LUXCORE_SKY2_SCALE) and math.isclose(sun.scale, 2 * PREETHAM_NITS_PER_UNIT)
    assert sun.model == "preetham" and sky.model == "hosek-wilkie"
    assert sky.below_horizon == ("black" if ground else "horizon")
    assert "luxcore:gain" not in sky.params and not sun.params
    assert scene.options.film.exposure == 1.0
    out = sceneport.write(scene, tmp_path / "out", "luxcore")
    text = open(out.main_file[:-4] + ".scn").read()
    for name in ("sky", "sun"):
        line = next(ln for ln in text.splitlines() if ln.startswith(f"scene.lights.{name}.gain"))
        assert [float(x) for x in line.split("=")[1].split()] == pytest.approx([2, 2, 2])


def test_single_scattering_volume_is_announced_and_kept(tmp_path):
    """LuxCore's homogeneous volume scatters once only unless multiscattering
    is on (slg/volumes/homogenous.cpp): read as `single_scattering` with a
    warning (other renderers scatter multiply), written back as it was."""
    base = ("scene.volumes.v.type = homogeneous\nscene.volumes.v.scattering = 0.5 0.5 0.5\n"
            "scene.materials.m.type = null\nscene.materials.m.volume.interior = v\n"
            "scene.shapes.s.type = inlinedmesh\nscene.shapes.s.vertices = 0 0 0 1 0 0 0 1 0\n"
            "scene.shapes.s.faces = 0 1 2\nscene.objects.s.shape = s\nscene.objects.s.material = m\n")
    for ms, single in (("", True), ("scene.volumes.v.multiscattering = 1\n", False)):
        d = tmp_path / ("single" if single else "multi")
        d.mkdir()
        scene = _read_scn(d, base + ms)
        assert scene.media["v"].single_scattering is single
        warned = [x for x in scene.diagnostics if x.code == "approximated" and "scatters only once" in x.message]
        assert bool(warned) is single
        out = sceneport.write(scene, d / "out", "luxcore")
        text = open(out.main_file[:-4] + ".scn").read()
        assert f"scene.volumes.v.multiscattering = {0 if single else 1}" in text

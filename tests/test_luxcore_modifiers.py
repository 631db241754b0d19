"""LuxCore shape modifiers (scene.shapes.NAME.type = subdiv, pointiness,
displacement, ..., group): read onto their source mesh instead of dropping
the objects, LuxCore's subdiv refined as LuxCore refines it
(passes/luxcore_subdiv.py), checked against LuxCore's own subdiv by
rendering (in a child process: pyluxcore is never imported here)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import sceneport
from sceneport.diagnostics import Diagnostics, SceneError
from sceneport.formats import get_format
from sceneport.output import Output
from sceneport.passes.luxcore_subdiv import opensubdiv_loop
from sceneport.passes.subdivide import loop_subdivide
from sceneport.scene import shapes as S
from test_luxcore_helpers import require_pyluxcore

# A closed octahedron (every vertex of valence 4, where Loop's and Warren's
# weights differ) and an open square of two triangles (all vertices on the boundary).
OCTAHEDRON = """scene.shapes.src.type = inlinedmesh
scene.shapes.src.vertices = 1 0 0  -1 0 0  0 1 0  0 -1 0  0 0 1  0 0 -1
scene.shapes.src.faces = 0 2 4  2 1 4  1 3 4  3 0 4  2 0 5  1 2 5  3 1 5  0 3 5
"""
CAMERA_AND_SKY = """scene.camera.lookat.orig = 0 -6 2
scene.camera.lookat.target = 0 0 0
scene.camera.up = 0 0 1
scene.camera.fieldofview = 30
scene.lights.env.type = constantinfinite
scene.lights.env.color = 1 1 1
scene.materials.black.type = matte
scene.materials.black.kd = 0 0 0
"""


def _scene(tmp_path, text: str, name: str = "t", width: int = 32):
    (tmp_path / f"{name}.scn").write_text(text)
    cfg = tmp_path / f"{name}.cfg"
    cfg.write_text(f"scene.file = {name}.scn\nfilm.width = {width}\nfilm.height = {width}\n")
    return cfg


def _octahedron_mesh() -> S.MeshData:
    p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return S.MeshData(positions=p, indices=f)


# ------------------------------------------------------------------ reading

def test_subdiv_is_read_as_luxcores_subdivision_of_its_source(tmp_path):
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.shapes.sub.type = subdiv
scene.shapes.sub.source = src
scene.shapes.sub.maxlevel = 2
scene.shapes.sub2.type = subdiv
scene.shapes.sub2.source = sub
scene.shapes.sub2.maxlevel = 1
scene.objects.o.shape = sub
scene.objects.o.material = black
scene.objects.o2.shape = sub2
scene.objects.o2.material = black
"""
    scene = sceneport.read(_scene(tmp_path, text))
    one, two = scene.shapes
    assert isinstance(one, S.SubdivisionSurface) and one.rule == "luxcore" and one.levels == 2
    assert len(one.mesh.indices) == 8  # the control mesh
    assert two.levels == 3  # a subdiv of a subdiv: uniform refinement levels add
    assert not [d for d in scene.diagnostics if d.code in ("unsupported", "unused-parameter")]


@pytest.mark.parametrize("modifier, extra, code", [
    ("pointiness", "", "dropped"),
    ("harlequin", "", "dropped"),
    ("islandaov", "scene.shapes.m.dataindex = 1\n", "dropped"),
    ("randomtriangleaov", "", "dropped"),
    ("edgedetectoraov", "scene.shapes.m.aovindex0 = 1\n", "dropped"),
    ("displacement", "scene.textures.c.type = checkerboard2d\nscene.shapes.m.map = c\n", "approximated"),
    ("displacement", "scene.shapes.m.map.type = vector\nscene.shapes.m.map = 0.5\n", "approximated"),
    ("simplify", "scene.shapes.m.target = 0.5\n", "approximated"),
    ("bevel", "scene.shapes.m.bevel.radius = 0.01\n", "approximated"),
])
def test_other_modifiers_keep_their_source_mesh_and_say_what_is_lost(modifier, extra, code, tmp_path):
    text = CAMERA_AND_SKY + OCTAHEDRON + f"scene.shapes.m.type = {modifier}\nscene.shapes.m.source = src\n" + extra + \
        "scene.objects.o.shape = m\nscene.objects.o.material = black\n"
    scene = sceneport.read(_scene(tmp_path, text))
    (shape,) = scene.shapes
    assert isinstance(shape, S.TriangleMesh) and len(shape.mesh.indices) == 8
    said = [d for d in scene.diagnostics if d.code == code and "shape 'm'" in d.message]
    assert said, [str(d) for d in scene.diagnostics]
    assert said[0].loc is not None and said[0].loc.line > 0
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"]


def test_group_shape_becomes_one_shape_per_member_with_its_transform(tmp_path):
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.shapes.g.type = group
scene.shapes.g.0.shape = src
scene.shapes.g.1.shape = src
scene.shapes.g.1.transformation = 1 0 0 0  0 1 0 0  0 0 1 0  3 0 0 1
scene.objects.o.shape = g
scene.objects.o.material = black
scene.objects.o.transformation = 1 0 0 0  0 1 0 0  0 0 1 0  0 0 2 1
"""
    scene = sceneport.read(_scene(tmp_path, text))
    a, b = scene.shapes
    assert np.allclose(a.transform[:3, 3], [0, 0, 2]) and np.allclose(b.transform[:3, 3], [3, 0, 2])


def test_a_modifier_of_an_undefined_source_is_an_error_with_its_location(tmp_path):
    text = CAMERA_AND_SKY + "scene.shapes.sub.type = subdiv\nscene.shapes.sub.source = nothing\n"
    with pytest.raises(SceneError) as e:
        sceneport.read(_scene(tmp_path, text))
    assert "undefined source shape 'nothing'" in str(e.value)
    assert e.value.loc.line == 10 and e.value.loc.col == 27  # the value of its source property


# ------------------------------------------------------------------ the refinement

def test_opensubdiv_rules_keep_boundaries_and_differ_from_pbrt_at_valence_4():
    square = S.MeshData(positions=np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float),
                        indices=np.array([[0, 1, 2], [0, 2, 3]]), uvs=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    out = opensubdiv_loop(square, 2)
    assert len(out.indices) == 2 * 16
    assert np.allclose(out.positions[:4], square.positions)  # boundary vertices are corners: they stay
    assert np.allclose(out.positions[:, 2], 0)  # a flat mesh stays flat
    assert np.allclose(out.uvs, out.positions[:, :2])  # uvs go through the same (affine-exact) stencils
    octa = opensubdiv_loop(_octahedron_mesh(), 1)
    # Loop's vertex mask at valence 4: beta = (5/8 - (3/8 + cos(pi/2)/4)^2)/4 = 31/256;
    # the old vertex (1, 0, 0) has neighbours (0, +-1, 0), (0, 0, +-1): it moves to (1 - 4 beta, 0, 0)
    assert np.allclose(octa.positions[0], [1 - 4 * 31 / 256, 0, 0])
    pbrt = loop_subdivide(_octahedron_mesh(), 1)
    assert not np.allclose(np.linalg.norm(pbrt.positions[0]), np.linalg.norm(octa.positions[0]), atol=0.01)


# ------------------------------------------------------------------ conversion and rendering

def test_subdiv_converts_to_refined_triangles_for_pbrt_and_mitsuba(tmp_path):
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.shapes.sub.type = subdiv
scene.shapes.sub.source = src
scene.shapes.sub.maxlevel = 2
scene.objects.o.shape = sub
scene.objects.o.material = black
"""
    scene = sceneport.read(_scene(tmp_path, text))
    for target in ("pbrt-v4", "mitsuba-3"):
        out = sceneport.write(scene, tmp_path / target, target)
        assert any(d.code == "asset" and "128 triangles" in d.message for d in out.diagnostics), target
        text_out = open(out.main_file).read()
        assert "loopsubdiv" not in text_out  # pbrt's own rule would give another surface


def _silhouette_render(tmp_path, scene_or_cfg, name, lux):
    return lux.render(str(scene_or_cfg), spp=16, seed=1).image.mean(-1)


@pytest.mark.render
def test_converted_subdiv_has_luxcores_silhouette(tmp_path):
    """A black subdivided octahedron against a white sky: LuxCore's own
    subdiv shape, the triangles sceneport refines for it (what every target
    gets), and the same control mesh subdivided with pbrt's rule. Ours
    matches LuxCore to noise; pbrt's is measurably different (its limit
    surface is larger). Measured (32 px, 16 spp) in the output."""
    lux = require_pyluxcore()
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.shapes.sub.type = subdiv
scene.shapes.sub.source = src
scene.shapes.sub.maxlevel = 3
scene.objects.o.shape = sub
scene.objects.o.material = black
"""
    cfg = _scene(tmp_path, text)
    native = lux.render(str(cfg), spp=16, seed=1).image.mean(-1)
    scene = sceneport.read(cfg)
    ours = lux.render(sceneport.write(scene, tmp_path / "ours", "luxcore").main_file, spp=16, seed=1).image.mean(-1)
    # the writer's native branch: a SubdivisionSurface of rule "luxcore" as LuxCore's subdiv shape
    out = Output(str(tmp_path / "native"))
    get_format("luxcore").write(scene, out, Diagnostics(), "t.cfg")
    out.commit()
    assert 'type = "subdiv"' in (tmp_path / "native" / "t.scn").read_text()
    rewritten = lux.render(str(tmp_path / "native" / "t.cfg"), spp=16, seed=1).image.mean(-1)
    pbrt_rule = sceneport.read(cfg)
    pbrt_rule.shapes[0].rule = "pbrt"
    theirs = lux.render(sceneport.write(pbrt_rule, tmp_path / "pbrt", "luxcore").main_file, spp=16,
                        seed=1).image.mean(-1)
    d_ours, d_native, d_pbrt = (float(np.abs(x - native).mean()) for x in (ours, rewritten, theirs))
    print(f"silhouette difference to LuxCore's subdiv: ours {d_ours:.5f}, rewritten subdiv {d_native:.5f}, "
          f"pbrt's rule {d_pbrt:.5f}; covered {float((native < 0.5).mean()):.3f} / {float((theirs < 0.5).mean()):.3f}")
    assert d_ours < 0.004 and d_native < 0.004
    assert d_pbrt > 4 * max(d_ours, 0.001)


def test_autofocus_focuses_at_the_surface_the_centre_ray_hits(tmp_path):
    """projective.cpp UpdateAuto: the focal distance becomes the distance to
    the first hit of the film-centre ray. From (0, -6, 2) toward the origin
    the ray meets the octahedron |x| + |y| + |z| = 1 at (0, -0.75, 0.25):
    t = 7/8 of sqrt(40)."""
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.camera.lensradius = 0.05
scene.camera.focaldistance = 2
scene.camera.autofocus.enable = 1
scene.objects.o.shape = src
scene.objects.o.material = black
"""
    scene = sceneport.read(_scene(tmp_path, text))
    expected = 7 / 8 * np.sqrt(40)
    assert np.isclose(scene.options.camera.focus_distance, expected)
    v4 = open(sceneport.write(scene, tmp_path / "v4", "pbrt-v4").main_file).read()
    written = re.search(r'"float focaldistance" \[ ([\d.e+-]+) \]', v4)
    assert written and np.isclose(float(written.group(1)), expected, rtol=1e-6), v4[:400]
    # nothing hit: the given distance stays, and the user is told
    miss = sceneport.read(_scene(tmp_path, text.replace("0 -6 2", "0 -6 9").replace(
        "scene.camera.lookat.target = 0 0 0", "scene.camera.lookat.target = 0 0 9"), "miss"))
    assert miss.options.camera.focus_distance == 2
    assert any("hits nothing" in d.message for d in miss.diagnostics)


def test_height_displacement_moves_vertices_along_luxcores_normals(tmp_path):
    """displacement.cpp: p + (map * scale + offset) * N, N from luxrays
    ComputeNormals (the normalised sum of unit face normals): on the
    octahedron every vertex normal is its own direction, so a constant map
    scales it radially."""
    text = CAMERA_AND_SKY + OCTAHEDRON + """scene.shapes.m.type = displacement
scene.shapes.m.source = src
scene.shapes.m.map = 0.5
scene.shapes.m.scale = 0.4
scene.shapes.m.offset = 0.1
scene.objects.o.shape = m
scene.objects.o.material = black
"""
    scene = sceneport.read(_scene(tmp_path, text))
    (shape,) = scene.shapes
    assert np.allclose(np.linalg.norm(shape.mesh.positions, axis=1), 1 + 0.5 * 0.4 + 0.1)
    assert shape.mesh.normals is not None  # normalsmooth: recomputed
    assert not [d for d in scene.diagnostics if d.code in ("approximated", "unused-parameter") and "shape" in d.message]


@pytest.mark.render
def test_image_displacement_of_a_subdivided_mesh_has_luxcores_silhouette(tmp_path):
    """An image height map (bright in its top-left quadrant only) on a finely
    refined octahedron: LuxCore's own displacement shape against the
    displaced triangles sceneport computes (what every target gets), both
    rendered in LuxCore, and the undisplaced surface as the size of the
    effect. Measured (32 px, 16 spp) in the output."""
    from PIL import Image
    lux = require_pyluxcore()
    img = np.zeros((16, 16, 3), np.uint8)
    img[:8, :8] = 255  # top-left quadrant: a flip of u or v moves the bulge
    Image.fromarray(img).save(tmp_path / "h.png")
    # LuxCore's subdiv of a mesh with uvs aborts pyluxcore 2.11 ("malloc(): invalid
    # size"), so the fine source mesh is given inline, refined here (uvs along)
    octa = _octahedron_mesh().replace(uvs=np.array([[0, .5], [.5, .5], [.25, .5], [.75, .5], [.5, 1], [.5, 0]]))
    fine = opensubdiv_loop(octa, 3)
    uv_lux = np.array(fine.uvs) * [1, -1] + [0, 1]  # LuxCore v = 0 is the top row
    src = ("scene.shapes.src.type = inlinedmesh\n"
           f"scene.shapes.src.vertices = {' '.join(f'{x:.9g}' for x in np.ravel(fine.positions))}\n"
           f"scene.shapes.src.faces = {' '.join(str(i) for i in np.ravel(fine.indices))}\n"
           f"scene.shapes.src.uvs = {' '.join(f'{x:.9g}' for x in np.ravel(uv_lux))}\n")
    base = CAMERA_AND_SKY + src + """scene.textures.h.type = imagemap
scene.textures.h.file = "h.png"
"""
    disp = base + """scene.shapes.m.type = displacement
scene.shapes.m.source = src
scene.shapes.m.map = h
scene.shapes.m.scale = 0.4
scene.objects.o.shape = m
scene.objects.o.material = black
"""
    plain = base + "scene.objects.o.shape = src\nscene.objects.o.material = black\n"
    cfg = _scene(tmp_path, disp)
    native = lux.render(str(cfg), spp=16, seed=1).image.mean(-1)
    ours = lux.render(sceneport.write(sceneport.read(cfg), tmp_path / "ours", "luxcore").main_file, spp=16,
                      seed=1).image.mean(-1)
    undisplaced = lux.render(str(_scene(tmp_path, plain, "plain")), spp=16, seed=1).image.mean(-1)
    d_ours, d_plain = (float(np.abs(x - native).mean()) for x in (ours, undisplaced))
    print(f"displacement silhouette difference to LuxCore's: ours {d_ours:.5f}, undisplaced {d_plain:.5f}")
    assert d_plain > 0.02  # the displacement is large in the image
    assert d_ours < 0.1 * d_plain

"""Tungsten JSON: corpus scenes read and round-trip, semantics, .wo3 meshes, renders."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from conftest import CORPUS, corpus_params, entry_path
from modeldiff import diff
from sceneport import api
from sceneport.assets.wo3 import read_wo3, write_wo3
from sceneport.scene import materials as M
from sceneport.scene import shapes as S
from sceneport.scene.spectra import RGB


def write_scene(folder: Path, doc, name: str = "scene.json") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc, indent=4))
    return path


def minimal(**extra) -> dict:
    doc = {"bsdfs": [{"name": "white", "type": "lambert", "albedo": 0.5}],
           "primitives": [{"type": "quad", "bsdf": "white"}],
           "camera": {"type": "pinhole", "fov": 40, "resolution": [32, 24],
                      "transform": {"position": [0, 1, 5], "look_at": [0, 0, 0], "up": [0, 1, 0]}},
           "integrator": {"type": "path_tracer", "max_bounces": 8},
           "renderer": {"spp": 4}}
    doc.update(extra)
    return doc


# ---------------------------------------------------------------- corpus


@pytest.mark.parametrize("row", corpus_params("tungsten"))
def test_corpus_scene_reads_every_key(row):
    """Each corpus Tungsten scene reads, with every JSON key consumed."""
    scene = api.read(entry_path(row))
    assert scene.source_format == "tungsten"
    assert list(scene.all_shapes()), "no shapes"
    assert any(s.emission is not None for s in scene.all_shapes()), "the emitter was lost"
    doc = json.loads(entry_path(row).read_text())
    assert [scene.options.film.width, scene.options.film.height] == doc["camera"]["resolution"]
    assert scene.options.sampler.spp == doc["renderer"]["spp"]
    assert scene.diagnostics.by_code("unused-parameter") == []
    assert len(list(scene.all_shapes())) == len(doc["primitives"])


@pytest.mark.parametrize("row", corpus_params("tungsten"))
def test_corpus_round_trip_and_determinism(row, tmp_path):
    """tungsten -> model -> tungsten -> model gives the same model; writing twice gives the same bytes."""
    a = api.read(entry_path(row))
    w1 = api.write(a, tmp_path / "one", "tungsten")
    w2 = api.write(a, tmp_path / "two", "tungsten")
    assert Path(w1.main_file).read_bytes() == Path(w2.main_file).read_bytes()
    b = api.read(w1.main_file)
    assert diff(a, b) == []
    assert b.diagnostics.by_code("unused-parameter") == []


# ---------------------------------------------------------------- semantics


def test_unused_key_reported_at_its_line_and_column(tmp_path):
    text = ('{\n  "bsdfs": [\n    {"name": "w", "type": "lambert", "albdo": 0.3}\n  ],\n'
            '  "primitives": [{"type": "sphere", "bsdf": "w", "radius": 2}]\n}\n')
    scene = api.read(write_scene(tmp_path, text))
    unused = [(d.loc.line, d.loc.col, d.message) for d in scene.diagnostics.by_code("unused-parameter")]
    assert unused == [(3, 38, '"albdo" is not used'), (5, 50, '"radius" is not used')]


def _world(shape, p):
    return (shape.transform @ np.array([*p, 1.0]))[:3]


def test_quad_transform_order_and_power(tmp_path):
    """JsonPtr.cpp: M = T * rotYXZ(rotation) * S; Quad.cpp: unit square in y = 0 facing +y;
    Primitive.cpp: power / (pi * area) is the radiance."""
    doc = minimal(primitives=[{"type": "quad", "bsdf": "white", "power": [10, 20, 30],
                               "transform": {"position": [1, 2, 3], "scale": [2, 1, 4], "rotation": [90, 0, 0]}}])
    scene = api.read(write_scene(tmp_path, doc))
    (quad,) = scene.shapes
    assert isinstance(quad, S.Rectangle)
    # By hand: a 2 (x) by 4 (z) square, then a quarter turn about +x
    # (y -> z, z -> -y), then moved to (1, 2, 3). Its normal +y turns to +z.
    normal = quad.transform[:3, :3] @ np.array([0.0, 0.0, 1.0])
    assert np.allclose(normal / np.linalg.norm(normal), [0, 0, 1])
    corners = sorted(tuple(np.round(_world(quad, (x, y, 0)), 9)) for x in (-1, 1) for y in (-1, 1))
    assert corners == sorted((1 + dx, 2 + dy, 3.0) for dx in (-1, 1) for dy in (-2, 2))
    area = 2 * 4
    assert quad.emission.radiance == RGB(10 / (math.pi * area), 20 / (math.pi * area), 30 / (math.pi * area))


def test_camera_frame_fov_and_look_at(tmp_path):
    """Camera.cpp negates the right axis: image right is forward x up (right-handed
    world: looking down -z, +x is on the right). PinholeCamera.cpp: fov is horizontal."""
    doc = minimal(camera={"fov": 40, "resolution": [64, 32],
                          "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0]}})
    c = api.read(write_scene(tmp_path, doc)).options.camera
    assert np.allclose(c.transform[:3, 3], [0, 0, 5])
    assert np.allclose(c.transform[:3, 2], [0, 0, -1])  # canonical +z = forward
    assert np.allclose(c.transform[:3, 1], [0, 1, 0])
    assert np.allclose(c.transform[:3, 0], [1, 0, 0])  # canonical +x = image right
    assert c.fov_axis == "x" and c.fov == 40
    # the smaller (vertical) axis of a 2:1 image
    assert math.isclose(c.fov_along("y", 64, 32), math.degrees(2 * math.atan(math.tan(math.radians(20)) / 2)))


def test_bsdf_families(tmp_path):
    doc = minimal(bsdfs=[
        {"name": "on", "type": "oren_nayar", "albedo": [0.2, 0.3, 0.4], "roughness": 0.5},
        {"name": "rc", "type": "rough_conductor", "material": "Au", "roughness": 0.3, "distribution": "beckmann"},
        {"name": "rd", "type": "rough_dielectric", "ior": 1.33, "roughness": 0.2},
        {"name": "rp", "type": "rough_plastic", "albedo": 0.6, "ior": 1.4, "roughness": 0.05},
        {"name": "mx", "type": "mixed", "bsdf0": "rc", "bsdf1": "on", "ratio": 0.25},
        {"name": "ts", "type": "thinsheet", "ior": 1.6},
        {"name": "nl", "type": "null"},
        {"name": "mr", "type": "mirror", "albedo": 0.9},
        {"name": "ph", "type": "phong", "exponent": 20},
    ], primitives=[{"type": "sphere", "bsdf": n} for n in ("on", "rc", "rd", "rp", "mx", "ts", "nl", "mr", "ph")])
    scene = api.read(write_scene(tmp_path, doc))
    m = scene.materials
    assert isinstance(m["on"], M.Diffuse) and math.isclose(m["on"].sigma, math.degrees(0.5 / math.sqrt(2)))
    assert m["rc"].eta.name == "metal-Au-eta" and m["rc"].roughness.alpha_u == 0.3
    assert m["rc"].roughness.distribution == "beckmann"
    assert m["rd"].eta == 1.33 and m["rd"].roughness.alpha_u == 0.2 and m["rd"].roughness.distribution == "ggx"
    assert isinstance(m["rp"], M.CoatedDiffuse) and m["rp"].diffuse == 0.6 and m["rp"].eta == 1.4
    # MixedBsdf.cpp: ratio weights bsdf0; canonical amount weights materials[1]
    assert m["mx"].materials == ("on", "rc") and m["mx"].amount == 0.25
    assert m["ts"].thin and m["ts"].eta == 1.6
    assert isinstance(m["nl"], M.Diffuse) and m["nl"].reflectance == 0.0  # NullBsdf ends paths
    assert isinstance(m["mr"], M.Conductor) and m["mr"].reflectance == 0.9
    assert isinstance(m["ph"], M.Unknown)
    assert scene.diagnostics.by_code("unknown-type")


def test_wo3_round_trip_and_mesh_primitive(tmp_path):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    idx = np.array([[0, 1, 2], [2, 1, 3]])
    uvs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)
    nrm = np.tile([0.0, 0.0, 1.0], (4, 1))
    write_wo3(tmp_path / "m.wo3", pos, idx, nrm, uvs)
    got = read_wo3(str(tmp_path / "m.wo3"))
    assert (tmp_path / "m.wo3").stat().st_size == 8 + 4 * 32 + 8 + 2 * 16  # MeshIO.cpp layout
    assert np.array_equal(got["positions"], pos) and np.array_equal(got["indices"], idx)
    assert np.array_equal(got["uvs"], uvs) and np.array_equal(got["normals"], nrm)
    doc = minimal(primitives=[{"type": "mesh", "file": "m.wo3", "smooth": True, "bsdf": "white",
                               "transform": {"position": [0, 0, 2]}}])
    scene = api.read(write_scene(tmp_path, doc))
    (mesh,) = scene.shapes
    assert np.allclose(_world(mesh, mesh.mesh.positions[3]), [1, 1, 2])
    assert mesh.mesh.normals is not None
    out = api.write(scene, tmp_path / "out", "tungsten")
    again = api.read(out.main_file)
    assert diff(scene, again) == []


def test_truncated_wo3_is_a_located_error(tmp_path):
    (tmp_path / "m.wo3").write_bytes(np.uint64(5).tobytes() + b"\0" * 40)
    doc = minimal(primitives=[{"type": "mesh", "file": "m.wo3"}])
    with pytest.raises(api.SceneError) as e:
        api.read(write_scene(tmp_path, doc))
    assert "truncated .wo3 mesh" in str(e.value)


# ---------------------------------------------------------------- renders


def _pbrt_render(scene_dir: Path, entry: str, work: Path, width: int, spp: int, sampler: str | None = None):
    from renderers import render_rs_pbrt, shrink_pbrt_scene
    return render_rs_pbrt(shrink_pbrt_scene(scene_dir, entry, work, width, spp, sampler), work / "run")


@pytest.mark.parametrize("row", [r for r in corpus_params("tungsten")
                                 if r.values[0] is None or r.values[0]["path"] == "bitterli/cornell-box.tungsten"])
def test_cornell_box_renders_like_the_corpus_pbrt_version(row, tmp_path):
    """Tungsten cornell-box -> pbrt-v3 -> rs_pbrt against the corpus's own pbrt-v3
    version, within twice the noise between two independent renders."""
    from renderers import mean_abs_diff, mean_rgb, require_rs_pbrt
    require_rs_pbrt()
    ref_dir = CORPUS / "bitterli" / "cornell-box.pbrt-v3"
    if not ref_dir.exists():
        pytest.skip("corpus pbrt-v3 cornell-box not found")
    conv = api.convert(entry_path(row), tmp_path / "conv", "pbrt-v3")
    entry = os.path.basename(conv.main_file)
    ours = _pbrt_render(tmp_path / "conv", entry, tmp_path / "ours", 32, 16)
    ref = _pbrt_render(ref_dir, "cornell-box.pbrt", tmp_path / "ref", 32, 16)
    ref2 = _pbrt_render(ref_dir, "cornell-box.pbrt", tmp_path / "ref2", 32, 16, sampler="random")
    noise = mean_abs_diff(ref, ref2)
    err = mean_abs_diff(ours, ref)
    assert err <= 2 * noise, (err, noise)
    assert np.allclose(mean_rgb(ours), mean_rgb(ref), rtol=0.05)
    # the red wall is on the left, the green one on the right
    left, right = ours[8:24, :4].mean((0, 1)), ours[8:24, -4:].mean((0, 1))
    assert left[0] > 2 * left[1] and right[1] > 2 * right[0]


def test_cornell_box_renders_like_the_corpus_mitsuba3_version(tmp_path):
    """Tungsten cornell-box -> Mitsuba 3 against the corpus's Mitsuba 3 version, both rendered
    by Mitsuba 3 (32x32, 64 spp), within twice the noise of two seeds."""
    src = CORPUS / "bitterli" / "cornell-box.tungsten" / "scene.json"
    ref_xml = CORPUS / "bitterli" / "cornell-box.mitsuba3" / "scene_v3.xml"
    if not src.exists() or not ref_xml.exists():
        pytest.skip(f"corpus cornell-box (tungsten, mitsuba3) not found under {CORPUS}")
    mi = pytest.importorskip("mitsuba")
    from sceneport.formats import get_format
    if get_format("mitsuba-3").write is None:
        pytest.skip("the Mitsuba 3 writer is not there yet")
    mi.set_variant("scalar_rgb")
    scene = api.read(src)
    scene.options.film.width = scene.options.film.height = 32
    scene.options.sampler.spp = 64
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    ours = np.array(mi.render(mi.load_file(out.main_file), spp=64, seed=1))[..., :3]
    ref = np.array(mi.render(mi.load_file(str(ref_xml), resx=32, resy=32, spp=64), spp=64, seed=1))[..., :3]
    ref2 = np.array(mi.render(mi.load_file(str(ref_xml), resx=32, resy=32, spp=64), spp=64, seed=2))[..., :3]
    noise = float(np.mean(np.abs(ref - ref2)))
    err = float(np.mean(np.abs(ours - ref)))
    assert err <= 2 * noise, (err, noise)


def test_textures_media_and_environment(tmp_path):
    from PIL import Image
    Image.fromarray(np.full((4, 8, 3), 128, np.uint8)).save(tmp_path / "wood.png")
    Image.fromarray(np.full((4, 8, 3), 128, np.uint8)).save(tmp_path / "sky.png")
    doc = minimal(
        media=[{"name": "fog", "type": "homogeneous", "sigma_a": [0.1, 0.2, 0.3], "sigma_s": 0.5, "density": 2,
                "phase_function": {"type": "henyey_greenstein", "g": 0.3}}],
        bsdfs=[{"name": "wood", "type": "lambert", "albedo": "wood.png"},
               {"name": "check", "type": "lambert",
                "albedo": {"type": "checker", "on_color": [1, 0, 0], "off_color": 0.2, "res_u": 4, "res_v": 8}},
               {"name": "raw", "type": "lambert",
                "albedo": {"type": "bitmap", "file": "wood.png", "gamma_correct": False, "interpolate": False}}],
        primitives=[{"type": "sphere", "bsdf": "wood", "int_medium": "fog"},
                    {"type": "quad", "bsdf": "check"}, {"type": "disk", "bsdf": "raw"},
                    {"type": "infinite_sphere", "emission": "sky.png", "transform": {"rotation": [0, 90, 0]}}])
    scene = api.read(write_scene(tmp_path, doc))
    assert scene.diagnostics.by_code("unused-parameter") == []
    fog = scene.media["fog"]
    assert fog.sigma_a == RGB(0.1, 0.2, 0.3) and fog.sigma_s == 0.5 and fog.scale == 2 and fog.g == 0.3
    sphere, quad, disk = scene.shapes
    assert sphere.media.inside == "fog" and sphere.media.outside is None
    wood = scene.textures[scene.materials["wood"].reflectance.name]
    assert wood.filename == "wood.png" and wood.encoding == "srgb"
    raw = scene.textures[scene.materials["raw"].reflectance.name]
    assert raw.encoding == "linear" and raw.filter == "point"
    check = scene.textures[scene.materials["check"].reflectance.name]
    # CheckerTexture.cpp: even cells (u, v sums) take off_color
    assert check.tex1 == 0.2 and check.tex2 == RGB(1, 0, 0) and (check.mapping.su, check.mapping.sv) == (4, 8)
    (env,) = scene.lights
    assert env.filename == "sky.png"
    # InfiniteSphere.cpp: the image centre (u = 0.5, v = 0.5) looks along local +x;
    # the canonical equirect's centre looks along (cos pi, sin pi, 0) = -x in light
    # space. Mat4f.cpp rotYXZ(0, 90, 0) has first column (c1, 0, s1) = (0, 0, 1):
    # it takes Tungsten's +x to world +z.
    centre = env.transform[:3, :3] @ np.array([-1.0, 0.0, 0.0])
    assert np.allclose(centre, [0, 0, 1], atol=1e-12)
    # and the top row (canonical +z) is Tungsten's up, +y
    assert np.allclose(env.transform[:3, :3] @ np.array([0.0, 0.0, 1.0]), [0, 1, 0], atol=1e-12)
    out = api.write(scene, tmp_path / "out", "tungsten")
    assert (tmp_path / "out" / "wood.png").exists() and (tmp_path / "out" / "sky.png").exists()
    assert diff(scene, api.read(out.main_file)) == []


def test_writer_reports_what_tungsten_cannot_hold(tmp_path):
    from sceneport.scene import lights as Lt
    scene = api.read(write_scene(tmp_path, minimal()))
    scene.lights.append(Lt.DistantLight(name="sun"))
    scene.shapes.append(S.UnknownShape(type="hyperboloid", source_format="pbrt-v4"))
    out = api.write(scene, tmp_path / "out", "tungsten")
    dropped = [d.message for d in out.diagnostics.by_code("dropped")]
    assert any("DistantLight" in m for m in dropped) and any("UnknownShape" in m or "hyperboloid" in m
                                                              for m in dropped), dropped


def test_pbrt_corpus_through_tungsten_renders_alike(tmp_path):
    """pbrt-v3 cornell-box -> tungsten -> pbrt-v3 renders like the original (the writer's
    camera, meshes (.wo3) and materials): within twice the noise of two renders."""
    from renderers import mean_abs_diff, require_rs_pbrt
    require_rs_pbrt()
    src = CORPUS / "bitterli" / "cornell-box.pbrt-v3"
    if not src.exists():
        pytest.skip(f"corpus not found at {CORPUS}")
    t = api.convert(src / "cornell-box.pbrt", tmp_path / "t", "tungsten")
    assert sorted(p.name for p in (tmp_path / "t" / "meshes").iterdir())[0].endswith(".wo3")
    back = api.convert(t.main_file, tmp_path / "p", "pbrt-v3")
    ours = _pbrt_render(tmp_path / "p", Path(back.main_file).name, tmp_path / "ours", 32, 16)
    ref = _pbrt_render(src, "cornell-box.pbrt", tmp_path / "ref", 32, 16)
    ref2 = _pbrt_render(src, "cornell-box.pbrt", tmp_path / "ref2", 32, 16, sampler="random")
    assert mean_abs_diff(ours, ref) <= 2 * mean_abs_diff(ref, ref2)


def test_obj_mesh_power_bsdf_list_and_transparency(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 2 0 0\nv 0 2 0\nf 1 2 3\n")
    doc = minimal(bsdfs=[{"name": "white", "type": "lambert"},
                         {"name": "leaf", "type": "transparency", "alpha": 0.25,
                          "base": {"type": "lambert", "albedo": [0.1, 0.6, 0.1]}}],
                  primitives=[{"type": "mesh", "file": "tri.obj", "bsdf": ["white", "leaf"], "power": 6,
                               "transform": {"scale": [1, 1, 1]}},
                              {"type": "quad", "bsdf": "leaf"}])
    scene = api.read(write_scene(tmp_path, doc))
    mesh, quad = scene.shapes
    assert mesh.material == "white" and np.allclose(mesh.mesh.positions[1], [2, 0, 0])
    assert math.isclose(mesh.emission.radiance, 6 / (math.pi * 2.0))  # the triangle's area is 2
    assert any("first of 2" in d.message for d in scene.diagnostics.by_code("approximated"))
    leaf = scene.materials[quad.material]
    assert isinstance(leaf, M.Diffuse) and leaf.reflectance == RGB(0.1, 0.6, 0.1) and quad.alpha == 0.25
    out = api.write(scene, tmp_path / "out", "tungsten")
    again = api.read(out.main_file)
    assert again.shapes[1].alpha == 0.25
    assert again.materials[again.shapes[1].material].reflectance == RGB(0.1, 0.6, 0.1)


def test_integrator_depth_sampler_and_filter(tmp_path):
    """PathTracer.cpp: max_bounces counts path segments (1: only emitters seen directly,
    2: direct light), one more than pbrt's maxdepth; RendererSettings.hpp:
    stratified_sampler selects Sobol; ReconstructionFilter.hpp: tent of radius 1."""
    scene = api.read(write_scene(tmp_path, minimal(renderer={"spp": 4, "stratified_sampler": False})))
    o = scene.options
    assert o.integrator.kind == "volpath" and o.integrator.max_depth == 7
    assert o.sampler.spp == 4 and o.sampler.kind == "independent"
    assert o.filter.kind == "triangle" and o.filter.radius == (1.0, 1.0)
    pbrt = api.write(scene, tmp_path / "pbrt", "pbrt-v3")
    assert '"integer maxdepth" [ 7 ]' in Path(pbrt.main_file).read_text()
    back = json.loads(Path(api.write(scene, tmp_path / "t", "tungsten").main_file).read_text())
    assert back["integrator"]["max_bounces"] == 8 and back["renderer"]["stratified_sampler"] is False


def test_volumetric_caustic_power_matches_the_corpus_pbrt_radiance():
    """Bitterli's pbrt version of volumetric-caustic was made from the Tungsten file: its light's
    radiance is Tungsten's power / (pi * area) (Primitive.cpp powerToRadianceFactor)."""
    src = CORPUS / "bitterli" / "volumetric-caustic.tungsten" / "scene.json"
    ref = CORPUS / "bitterli" / "volumetric-caustic.pbrt-v3" / "volumetric-caustic.pbrt"
    if not src.exists() or not ref.exists():
        pytest.skip(f"corpus volumetric-caustic not found under {CORPUS}")
    ours = [s.emission.radiance for s in api.read(src).shapes if s.emission]
    theirs = [s.emission.radiance for s in api.read(ref).shapes if s.emission]
    assert len(ours) == len(theirs) == 1
    assert ours[0].as_tuple() == pytest.approx(theirs[0].as_tuple(), rel=1e-5)
    media = [s.media for s in api.read(src).shapes if s.media]
    assert {m.inside for m in media} | {m.outside for m in media} == {"gas", None}

"""Round trips through the LuxCore writer: LuxCore -> model -> LuxCore, and
pbrt-v4 -> LuxCore -> pbrt-v4, differing only where a diagnostic says so."""

from __future__ import annotations

import re

import pytest

import sceneport
from conftest import corpus_params, entry_path
from modeldiff import diff


@pytest.mark.parametrize("row", corpus_params("luxcore"))
def test_luxcore_round_trip_is_exact(row, tmp_path):
    scene = sceneport.read(entry_path(row))
    result = sceneport.write(scene, tmp_path / "out", "luxcore")
    again = sceneport.read(result.main_file, "luxcore")
    assert diff(scene, again) == []
    assert [str(d) for d in again.diagnostics if d.code == "unused-parameter"] == []


# (a difference after pbrt-v4 -> LuxCore -> pbrt-v4, the diagnostic of the
# LuxCore write that must announce it)
EXPLAINED = [
    (r"materials\['[^']+'\]\.(model|thickness)|materials\['[^']+'\]\.(specular|eta)",
     r"written as LuxCore glossy2"),
    (r"shapes\[\d+\]: (Sphere|Disk) [\s\S]* != TriangleMesh", r"written as a triangle mesh"),
    (r"materials\['[^']+'\]\.(eta|k)", r"written as RGB|sampled spectrum written as its mean"),
    (r"materials\['[^']+__\w+'\]: only in second|shapes\[\d+\]\.material: '[^']+' != '[^']+__\w+'",
     r"copied as"),
    (r"shapes\[\d+\]: SubdivisionSurface [\s\S]* != TriangleMesh", r"subdivided \d+ levels? as pbrt does"),
    (r"lights\[\d+\]\.(scale|irradiance|intensity|radiance)", r"folded into its colour"),
    (r"lights\[\d+\]\.falloff", r"spot falloff written"),
    (r"lights\[\d+\]\.(cone_angle|cone_delta)", r"of the closest cone"),
    (r"options\.filter\.kind", r"pixel filter"),
    (r"options\.integrator\.kind", r"integrator"),
    (r"options\.sampler\.kind", r"sampler '\w+' written as"),
    (r"options\.camera\.transform", r"camera transform with scale"),
    (r"lights\[\d+\]\.transform", r"rotation about"),
    (r"materials\['[^']+'\]\.one_sided", r"one-sided material"),
    (r"\.encoding", r"gamma 2.2"),
    # an 8-bit sRGB image, which LuxCore cannot declare, is decoded to a linear float file
    (r"textures\['[^']+'\]\.(filename|encoding)", r"converted to linear float"),
]


@pytest.mark.parametrize("row", corpus_params("pbrt-v4"))
def test_pbrt_v4_through_luxcore_loses_only_what_it_reports(row, tmp_path):
    scene = sceneport.read(entry_path(row))
    middle = sceneport.write(scene, tmp_path / "mid", "luxcore")
    converted = sceneport.read(middle.main_file, "luxcore")
    assert [str(d) for d in converted.diagnostics if d.code == "unused-parameter"] == []
    back = sceneport.write(converted, tmp_path / "back", "pbrt-v4")
    final = sceneport.read(back.main_file, "pbrt-v4")
    messages = [d.message for d in middle.diagnostics]
    for difference in diff(scene, final):
        reasons = [why for field, why in EXPLAINED if re.search(field, difference)]
        assert reasons, f"unexplained difference: {difference}"
        assert any(re.search(r, m) for r in reasons for m in messages), \
            f"{difference} is not announced by a diagnostic: {messages}"


def test_output_is_deterministic(tmp_path):
    rows = [r for r in corpus_params("luxcore") if r.values[0] is not None]
    if not rows:
        pytest.skip("corpus not found")
    scene = sceneport.read(entry_path(rows[-1].values[0]))  # simple-mat: textures, mix, glass
    a = sceneport.write(scene, tmp_path / "a", "luxcore")
    b = sceneport.write(sceneport.read(entry_path(rows[-1].values[0])), tmp_path / "b", "luxcore")
    names = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    for n in names:
        assert (tmp_path / "a" / n).read_bytes() == (tmp_path / "b" / n).read_bytes(), n
    assert len(a.files) == len(b.files) > 2


def test_scn_alone_reads_like_its_cfg(tmp_path):
    (tmp_path / "m.scn").write_text(
        "scene.camera.lookat.orig = 0 -5 1\nscene.camera.lookat.target = 0 0 1\n"
        "scene.materials.w.type = matte\nscene.materials.w.kd = 0.5\n"
        "scene.shapes.q.type = inlinedmesh\nscene.shapes.q.vertices = 0 0 0 1 0 0 1 0 1\n"
        "scene.shapes.q.faces = 0 1 2\nscene.objects.o.shape = q\nscene.objects.o.material = w\n")
    (tmp_path / "m.cfg").write_text("scene.file = m.scn\n")
    alone = sceneport.read(tmp_path / "m.scn")
    via = sceneport.read(tmp_path / "m.cfg")
    assert alone.source_format == via.source_format == "luxcore"
    assert diff(alone, via) == []

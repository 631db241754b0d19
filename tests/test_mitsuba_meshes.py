"""Mitsuba reader, mesh files: a `.serialized` file's own face-normals flag,
and vertex colours the canonical mesh cannot hold (reported, not lost
silently). Oracle for the flag: Mitsuba 3 loading the same file."""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from sceneport.assets.serialized import write_serialized

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
mi.set_variant("scalar_rgb")

POS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
IDX = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
NRM = np.array([[0, 0, 1], [0, 0.6, 0.8], [0, 0, 1], [0.6, 0, 0.8]], np.float32)
COL = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.float32)


def scene_xml(tmp_path, shape: str):
    p = tmp_path / "scene.xml"
    p.write_text('<scene version="3.0.0"><integrator type="path"/><sensor type="perspective">'
                 '<film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/>'
                 f'</film></sensor>{shape}</scene>\n')
    return p


def serialized(tmp_path, **extra):
    path = tmp_path / "quad.serialized"
    write_serialized(path, [dict(positions=POS, indices=IDX, normals=NRM, **extra)])
    return path


@pytest.mark.parametrize("xml_param", [None, "true", "false"])
def test_serialized_face_normals_flag_is_honoured_like_mitsuba3(tmp_path, xml_param):
    serialized(tmp_path, face_normals=True)
    param = "" if xml_param is None else f'<boolean name="face_normals" value="{xml_param}"/>'
    src = scene_xml(tmp_path, f'<shape type="serialized"><string name="filename" value="quad.serialized"/>'
                    f'{param}</shape>')
    # mitsuba3 master src/shapes/serialized.cpp: "The stored FaceNormals flag
    # applies when the scene description leaves the property unset". The
    # installed 3.9.1 ignores the flag (measured), so the expectation is the
    # source's rule, and the converted scene must say it explicitly.
    mitsuba_smooth = xml_param == "false"
    if xml_param is not None:  # where both versions agree, Mitsuba 3.9.1 is the oracle
        assert mi.load_file(str(src)).shapes()[0].has_vertex_normals() == mitsuba_smooth
    scene = sceneport.read(src)
    ours_smooth = scene.shapes[0].mesh.normals is not None
    assert ours_smooth == mitsuba_smooth
    if mitsuba_smooth:  # the flat case: test_flat_mesh_stays_flat_in_mitsuba3 (xfail)
        out = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
        assert mi.load_file(str(out.main_file)).shapes()[0].has_vertex_normals()


@pytest.mark.xfail(strict=True, reason="measured: the Mitsuba 3 writer writes a mesh without normals as a PLY "
                   "without face_normals, and Mitsuba 3.9.1 then computes smooth vertex normals; writing "
                   "face_normals=true needs the reader to compute the smooth normals Mitsuba computes for its "
                   "own normal-less meshes first (not done)")
def test_flat_mesh_stays_flat_in_mitsuba3(tmp_path):
    serialized(tmp_path, face_normals=True)
    src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/></shape>')
    out = sceneport.write(sceneport.read(src), tmp_path / "out", "mitsuba-3")
    assert not mi.load_file(str(out.main_file)).shapes()[0].has_vertex_normals()


def _dropped(result):
    return [d for d in result.diagnostics if d.code == "dropped" and "colour" in d.message]


def test_serialized_vertex_colours_are_reported(tmp_path):
    serialized(tmp_path, colors=COL)
    src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")  # pbrt: the mesh is converted
    lost = _dropped(result)
    assert len(lost) == 1 and "quad.serialized" in lost[0].message and lost[0].loc is not None


def test_ply_vertex_colours_are_reported(tmp_path):
    rows = "\n".join(f"{x} {y} {z} {int(r * 255)} {int(g * 255)} {int(b * 255)}"
                     for (x, y, z), (r, g, b) in zip(POS, COL))
    (tmp_path / "quad.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 2\n"
        f"property list uchar int vertex_indices\nend_header\n{rows}\n3 0 1 2\n3 0 2 3\n")
    src = scene_xml(tmp_path, '<shape type="ply"><string name="filename" value="quad.ply"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")
    lost = _dropped(result)
    assert len(lost) == 1 and "vertex.red" in lost[0].message, [str(d) for d in result.diagnostics]


def test_obj_vertex_colours_are_reported(tmp_path):
    rows = "\n".join(f"v {x} {y} {z} {r} {g} {b}" for (x, y, z), (r, g, b) in zip(POS, COL))
    (tmp_path / "quad.obj").write_text(f"{rows}\nf 1 2 3\nf 1 3 4\n")
    src = scene_xml(tmp_path, '<shape type="obj"><string name="filename" value="quad.obj"/></shape>')
    result = sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")
    assert len(_dropped(result)) == 1, [str(d) for d in result.diagnostics]


def test_a_mesh_without_colours_reports_nothing(tmp_path):
    serialized(tmp_path)
    src = scene_xml(tmp_path, '<shape type="serialized"><string name="filename" value="quad.serialized"/></shape>')
    assert _dropped(sceneport.convert(str(src), str(tmp_path / "out"), "pbrt-v4")) == []

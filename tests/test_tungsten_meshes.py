"""The Tungsten writer writes each distinct mesh once, and writes instances
with Tungsten's `instances` primitive (tunabrain/tungsten
src/core/primitives/Instance.cpp) where it can hold them: rotation and
translation only; others become primitives sharing the same .wo3 files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.assets.ply import write_ply
from sceneport.assets.wo3 import read_wo3

from conftest import corpus_entries, entry_path

HEAD = """LookAt 0 0 10  0 0 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "rgb" "integer xresolution" [ 16 ] "integer yresolution" [ 16 ] "string filename" "out.exr"
WorldBegin
LightSource "distant" "point3 from" [ 0 0 1 ] "point3 to" [ 0 0 0 ]
"""
TRIANGLE = 'Shape "trianglemesh" "point3 P" [ 0 0 0  1 0 0  0 1 0 ] "integer indices" [ 0 1 2 ]'


def _write(tmp_path: Path, text: str) -> tuple[dict, Path]:
    src = tmp_path / "src" / "scene.pbrt"
    src.parent.mkdir(parents=True, exist_ok=True)
    src.write_text(HEAD + text + "\n")
    out = api.write(api.read(str(src)), tmp_path / "out", "tungsten")
    main = Path(out.main_file)
    return json.loads(main.read_text()), main.parent


def _matrix(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(4, 4)  # row-major (JsonPtr.cpp)


def _apply(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def test_a_mesh_file_used_twice_is_written_once(tmp_path):
    """Two shapes naming the same PLY file, and two inline meshes with the
    same content: one .wo3 each, referred to by both primitives."""
    (tmp_path / "src").mkdir()
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    write_ply(str(tmp_path / "src" / "quad.ply"), pts, np.array([[0, 1, 2], [0, 2, 3]]))
    doc, folder = _write(tmp_path, "\n".join([
        'AttributeBegin Translate -2 0 0 Shape "plymesh" "string filename" "quad.ply" AttributeEnd',
        'AttributeBegin Translate 2 0 0 Shape "plymesh" "string filename" "quad.ply" AttributeEnd',
        f"AttributeBegin Translate 0 2 0 {TRIANGLE} AttributeEnd",
        f"AttributeBegin Translate 0 -2 0 {TRIANGLE} AttributeEnd"]))
    files = [p["file"] for p in doc["primitives"] if p["type"] == "mesh"]
    assert len(files) == 4 and len(set(files)) == 2
    assert files[0] == files[1] and files[2] == files[3]
    assert sorted(p.name for p in (folder / "meshes").iterdir()) == sorted(Path(f).name for f in set(files))
    quad = read_wo3(str(folder / files[0]))
    assert np.allclose(quad["positions"], pts)
    # each primitive keeps its own placement
    shifts = [_matrix(p["transform"])[:3, 3] for p in doc["primitives"] if p["type"] == "mesh"]
    assert np.allclose(shifts, [[-2, 0, 0], [2, 0, 0], [0, 2, 0], [0, -2, 0]])


def test_rigid_instances_become_tungsten_instances(tmp_path):
    """ObjectInstance with rotations and translations: one `instances`
    primitive whose master is the group's mesh (one .wo3); each instance's
    transform applied to the master puts the triangle where pbrt does. A
    scaled instance (Tungsten keeps only rotation and translation) is a
    separate primitive on the same .wo3, with a note."""
    doc, folder = _write(tmp_path, "\n".join([
        f'ObjectBegin "tri" {TRIANGLE} ObjectEnd',
        'AttributeBegin Translate 2 0 0 Rotate 90 0 0 1 ObjectInstance "tri" AttributeEnd',
        'AttributeBegin Translate -2 0 0 ObjectInstance "tri" AttributeEnd',
        'AttributeBegin Scale 2 2 2 ObjectInstance "tri" AttributeEnd']))
    inst = [p for p in doc["primitives"] if p["type"] == "instances"]
    assert len(inst) == 1
    (master,) = inst[0]["masters"]
    assert master["type"] == "mesh"
    tri = read_wo3(str(folder / master["file"]))["positions"]
    world = [_apply(_matrix(i["transform"]) @ _matrix(master["transform"]), tri) for i in inst[0]["instances"]]
    assert [i["id"] for i in inst[0]["instances"]] == [0, 0]
    # by hand: Translate(2,0,0) Rotate(90 about z), and Translate(-2,0,0)
    assert np.allclose(world[0], [[2, 0, 0], [2, 1, 0], [1, 0, 0]], atol=1e-6)
    assert np.allclose(world[1], [[-2, 0, 0], [-1, 0, 0], [-2, 1, 0]], atol=1e-6)
    scaled = [p for p in doc["primitives"] if p["type"] == "mesh"]
    assert len(scaled) == 1 and scaled[0]["file"] == master["file"]
    assert np.allclose(_apply(_matrix(scaled[0]["transform"]), tri), [[0, 0, 0], [2, 0, 0], [0, 2, 0]])
    assert len(list((folder / "meshes").iterdir())) == 1


def test_mirrored_instance_is_expanded_and_says_so(tmp_path):
    """A mirror (negative determinant) cannot be a quaternion: the instance
    is written as a plain primitive, and the conversion says so."""
    src = tmp_path / "src" / "scene.pbrt"
    src.parent.mkdir(parents=True)
    src.write_text(HEAD + f'ObjectBegin "tri" {TRIANGLE} ObjectEnd\n'
                   'AttributeBegin Scale -1 1 1 ObjectInstance "tri" AttributeEnd\n')
    out = api.write(api.read(str(src)), tmp_path / "out", "tungsten")
    doc = json.loads(Path(out.main_file).read_text())
    assert [p["type"] for p in doc["primitives"] if p["type"] != "distant"] == ["mesh"]
    assert any("separate primitives" in d.message for d in out.diagnostics)


KILLEROO = [r for r in corpus_entries("pbrt-v3", "pbrt-v4") if r["path"].endswith("killeroo-simple")]


@pytest.mark.parametrize("row", KILLEROO or [pytest.param(None, marks=pytest.mark.skip(
    reason="corpus killeroo-simple scenes not found"))], ids=lambda r: r["path"] if r else "none")
def test_killeroo_simple_writes_its_killeroo_mesh_once(row, tmp_path):
    """killeroo-simple places the same killeroo twice: one .wo3 for it (it
    was two identical 1 MB files), used by both primitives."""
    out = api.write(api.read(str(entry_path(row))), tmp_path / "out", "tungsten")
    main = Path(out.main_file)
    doc = json.loads(main.read_text())
    files = [p["file"] for p in doc["primitives"] if p["type"] == "mesh"]
    big = [f for f in set(files) if (main.parent / f).stat().st_size > 500_000]
    assert len(big) == 1 and files.count(big[0]) == 2
    on_disk = list((main.parent / "meshes").iterdir())
    assert len(on_disk) == len(set(files))


def test_emitting_instanced_shape_is_expanded(tmp_path):
    """Tungsten's instances do not emit (Instance.cpp powerToRadianceFactor
    is 0): a group with an emitting sphere and a mesh, instanced twice
    rigidly, gives the mesh as an instance master and the sphere as two
    emitting primitives."""
    from sceneport.scene import Scene
    from sceneport.scene import materials as M
    from sceneport.scene import shapes as S
    from sceneport.scene.lights import AreaEmission
    scene = Scene()
    scene.materials["grey"] = M.Diffuse(reflectance=0.5)
    mesh = S.MeshData(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]]))
    scene.groups["g"] = S.ObjectGroup("g", [S.TriangleMesh(material="grey", mesh=mesh),
                                            S.Sphere(material="grey", radius=0.5, emission=AreaEmission(radiance=2.0))])
    for x in (-3.0, 3.0):
        m = np.eye(4)
        m[0, 3] = x
        scene.instances.append(S.Instance("g", m))
    out = api.write(scene, tmp_path / "out", "tungsten")
    doc = json.loads(Path(out.main_file).read_text())
    (inst,) = [p for p in doc["primitives"] if p["type"] == "instances"]
    assert [m["type"] for m in inst["masters"]] == ["mesh"] and len(inst["instances"]) == 2
    spheres = [p for p in doc["primitives"] if p["type"] == "sphere"]
    assert len(spheres) == 2 and all(p.get("emission") == 2.0 for p in spheres)
    assert sorted(_matrix(p["transform"])[0, 3] for p in spheres) == [-3.0, 3.0]


def test_tungsten_instances_read_back_where_pbrt_put_them(tmp_path):
    """The reader places Tungsten's `instances` as Instance.cpp does (the
    master's rotation and translation, then the primitive's transform), so
    pbrt -> Tungsten -> model keeps each instanced triangle in world space."""
    text = "\n".join([f'ObjectBegin "tri" {TRIANGLE} ObjectEnd',
                      'AttributeBegin Translate 2 0 0 Rotate 90 0 0 1 ObjectInstance "tri" AttributeEnd',
                      'AttributeBegin Translate -2 1 0 Rotate 30 1 0 0 ObjectInstance "tri" AttributeEnd'])
    doc, folder = _write(tmp_path, text)
    source = api.read(str(tmp_path / "src" / "scene.pbrt"))
    back = api.read(str(folder / "scene.json"))
    assert not [d for d in back.diagnostics if d.code == "unused-parameter"]
    assert len(back.instances) == 2 and len(back.groups) == 1

    def world_triangles(scene):
        out = []
        for inst in scene.instances:
            (shape,) = scene.groups[inst.group].shapes
            m = np.asarray(inst.transform) @ np.asarray(shape.transform)
            out.append(_apply(m, np.asarray(shape.mesh.positions, dtype=np.float64)))
        return out
    for got, want in zip(world_triangles(back), world_triangles(source)):
        assert np.allclose(got, want, atol=1e-5)


def test_per_triangle_bsdfs_split_the_mesh(tmp_path):
    """TriangleMesh.cpp: triangle t takes bsdf[clamp(material, 0, n - 1)]:
    a mesh with a bsdf list becomes one mesh per bsdf used."""
    from sceneport.assets.wo3 import write_wo3
    from test_tungsten import minimal, write_scene
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    tmp_path.mkdir(exist_ok=True)
    write_wo3(str(tmp_path / "m.wo3"), pts, tris, face_ids=np.array([0, 1, 1, 7]))
    doc = minimal(bsdfs=[{"name": "red", "type": "lambert", "albedo": [1, 0, 0]},
                         {"name": "blue", "type": "lambert", "albedo": [0, 0, 1]}],
                  primitives=[{"type": "mesh", "file": "m.wo3", "bsdf": ["red", "blue"], "name": "panel"}])
    scene = api.read(str(write_scene(tmp_path, doc)))
    parts = {s.material: s for s in scene.shapes}
    assert sorted(parts) == ["blue", "red"]
    red, blue = parts["red"].mesh, parts["blue"].mesh
    assert len(red.indices) == 1 and len(blue.indices) == 3  # index 7 is clamped to the last bsdf
    world = lambda m: {tuple(map(tuple, np.asarray(m.positions)[t])) for t in np.asarray(m.indices)}  # noqa: E731
    assert world(red) == {tuple(map(tuple, pts[t])) for t in tris[:1]}
    assert world(blue) == {tuple(map(tuple, pts[t])) for t in tris[1:]}

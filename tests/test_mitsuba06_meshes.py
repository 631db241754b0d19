"""Mitsuba 0.6 meshes without maxSmoothAngle, loaded as 0.6 loads them.

- A `.serialized` mesh under a mirroring toWorld: 0.6 serialized.cpp swaps
  two indices of every triangle (det3x3 < 0) before it computes normals, so
  an outward-wound box keeps outward normals in world space; 0.6 ply.cpp
  and Mitsuba 3 do not turn, and their computed normals point inward.
- An OBJ without `vn`: 0.6 obj.cpp makes one TriMesh per run of faces
  between `g` and `usemtl` lines (unless `collapse`), with its vertices
  keyed by value, and trimesh.cpp computeNormals smooths each on its own:
  a crease along the border of two groups, and coincident vertices welded.

Expected normals are computed here independently: by hand for the box
(corner directions), by a plain loop written from the 0.6 sources for the
OBJ, by Mitsuba 3's own vertex_normals_buffer where Mitsuba 3 is the
reference. The renders compare the converted scene in Mitsuba 3 with a
hand-built equivalent (a world-space PLY with the expected normals).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.assets.ply import write_ply
from sceneport.assets.serialized import write_serialized
from test_max_smooth_angle import cube, scene06

# toWorld of the box tests: a mirror in x, not uniform, moved off the origin
MIRROR = np.array([[-1.0, 0, 0, 0.1], [0, 0.8, 0, 0], [0, 0, 0.6, -0.2], [0, 0, 0, 1]])
MIRROR_XML = '<transform name="toWorld"><scale x="-1" y="0.8" z="0.6"/><translate x="0.1" z="-0.2"/></transform>'


def world_corner_normals(shape) -> tuple[np.ndarray, np.ndarray]:
    """World positions and unit world normals at each corner (m, 3, 3) of a
    mesh shape: positions by the transform, normals by its inverse transpose."""
    m = shape.transform
    mesh = shape.mesh
    p = np.asarray(mesh.positions) @ m[:3, :3].T + m[:3, 3]
    n = np.asarray(mesh.normals) @ np.linalg.inv(m[:3, :3])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return p[mesh.indices], n[mesh.indices]


def box_centre() -> np.ndarray:
    return MIRROR[:3, 3]


def mitsuba3():
    mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    mi.set_variant("scalar_rgb")
    return mi


# ---------------------------------------------------------------- serialized under a mirror

def box_scene(tmp_path: Path, kind: str, extra: str = "") -> Path:
    """The [-1, 1]^3 cube (8 shared vertices, wound outward) as a 0.6 `kind`
    shape under MIRROR."""
    pos, idx = cube()
    if kind == "serialized":
        write_serialized(tmp_path / "box.serialized", [{"positions": pos, "indices": idx}])
    else:
        write_ply(tmp_path / "box.ply", pos, idx)
    return scene06(tmp_path, f'<shape type="{kind}"><string name="filename" value="box.{kind}"/>{MIRROR_XML}'
                             f'{extra}<bsdf type="diffuse"/></shape>')


@pytest.mark.parametrize("kind,outward", [("serialized", True), ("ply", False)])
def test_a_mirrored_06_mesh_gets_the_normals_06_computes(tmp_path, kind, outward):
    """The angle-weighted normal at a box corner is the corner's direction
    from the centre (each of its three faces adds a right angle), in world
    space: outward for 0.6 serialized (it turns the winding back), inward
    for 0.6 ply (it does not). 8 vertices stay 8."""
    shape = sceneport.read(box_scene(tmp_path, kind)).shapes[0]
    p, n = world_corner_normals(shape)
    corner_direction = np.sign(p - box_centre()) / math.sqrt(3)
    assert len(shape.mesh.positions) == 8
    np.testing.assert_allclose(n, corner_direction if outward else -corner_direction, atol=1e-6)


def test_mitsuba3_does_not_turn_a_mirrored_serialized_mesh(tmp_path):
    """The same file and transform in a Mitsuba 3 scene: Mitsuba 3.9 keeps the
    winding, its normals point inward, and the reader agrees with its own
    vertex_normals_buffer."""
    mi = mitsuba3()
    pos, idx = cube()
    write_serialized(tmp_path / "box.serialized", [{"positions": pos, "indices": idx}])
    src = tmp_path / "s3.xml"
    src.write_text('<scene version="3.0.0"><shape type="serialized"><string name="filename" value="box.serialized"/>'
                   + MIRROR_XML.replace("toWorld", "to_world") + '</shape></scene>')
    oracle = mi.load_file(str(src)).shapes()[0]
    ref_p = np.array(oracle.vertex_positions_buffer()).reshape(-1, 3)
    ref_n = np.array(oracle.vertex_normals_buffer()).reshape(-1, 3)
    np.testing.assert_allclose(ref_n, -np.sign(ref_p - box_centre()) / math.sqrt(3), atol=1e-6)
    p, n = world_corner_normals(sceneport.read(src).shapes[0])
    np.testing.assert_allclose(n, -np.sign(p - box_centre()) / math.sqrt(3), atol=1e-6)


def test_a_mirrored_06_serialized_mesh_with_face_normals_faces_outward(tmp_path):
    """faceNormals: no vertex normals, the winding decides. pbrt's rule on the
    model (world cross product of the winding, turned by a mirroring
    transform and by reverse_orientation) must give 0.6's face normal,
    which points out of the box after 0.6's turn."""
    shape = sceneport.read(box_scene(tmp_path, "serialized",
                                     '<boolean name="faceNormals" value="true"/>')).shapes[0]
    assert shape.mesh.normals is None
    m = shape.transform
    p = (np.asarray(shape.mesh.positions) @ m[:3, :3].T + m[:3, 3])[shape.mesh.indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if (np.linalg.det(m[:3, :3]) < 0) != shape.reverse_orientation:
        face = -face
    assert (np.einsum("ij,ij->i", face, p.mean(axis=1) - box_centre()) > 0).all()


def replace_mesh(converted: str, ply: Path, name: str) -> Path:
    """The converted Mitsuba 3 scene with its one mesh replaced by the
    world-space PLY `ply` (no transform; everything else the same)."""
    tree = ET.parse(converted)
    shape = tree.getroot().find("shape")
    shape.find("string[@name='filename']").set("value", str(ply))
    for t in shape.findall("transform"):
        shape.remove(t)
    out = Path(converted).with_name(name)
    tree.write(out)
    return out


def mean_difference(a, b) -> float:
    return float(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).mean())


def test_a_mirrored_06_serialized_box_renders_in_mitsuba3_like_a_hand_built_one(tmp_path):
    """Converted to Mitsuba 3, the mirrored 0.6 serialized box renders like a
    hand-built world-space box with outward corner normals, within the
    seed-to-seed noise; with inward normals (what the default path made of
    it before) Mitsuba 3's one-sided diffuse is black where the camera sees it."""
    mitsuba3()
    from sceneport.verify.mitsuba import render_mitsuba
    src = box_scene(tmp_path, "serialized")
    out = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    converted = render_mitsuba(out.main_file, None, 32, seed=1).image
    pos, idx = cube()
    world = pos @ MIRROR[:3, :3].T + box_centre()
    idx = idx[:, [1, 0, 2]]  # the mirror turned the winding: turn it back (PLY keeps it as written)
    outward = np.sign(world - box_centre()) / math.sqrt(3)
    write_ply(tmp_path / "outward.ply", world, idx, normals=outward)
    write_ply(tmp_path / "inward.ply", world, idx, normals=-outward)
    hand = replace_mesh(out.main_file, tmp_path / "outward.ply", "hand.xml")
    reference, reference2 = (render_mitsuba(hand, None, 32, seed=s).image for s in (1, 2))
    inward = render_mitsuba(replace_mesh(out.main_file, tmp_path / "inward.ply", "inward.xml"), None, 32, seed=1).image
    noise, got, off = (mean_difference(reference, reference2), mean_difference(converted, reference),
                       mean_difference(inward, reference))
    print(f"mean |difference| to the hand-built box: converted {got:.5f}, other seed {noise:.5f}, "
          f"inward normals {off:.5f}; image mean {float(np.mean(reference)):.4f}")
    assert float(np.mean(reference)) > 0.05  # the box is seen and lit
    assert got <= 1.5 * noise + 1e-6
    assert off > 5 * max(noise, 1e-4)


# ---------------------------------------------------------------- OBJ runs

# A strip of 4 x 1 cells along x, folded at x = 0 and with a ridge at x = +-1:
# 10 vertices, 8 triangles; the left half (x <= 0) and the right half share
# the two vertices at x = 0.
STRIP_Z = {-2: 0.0, -1: 0.35, 0: 0.0, 1: 0.9, 2: 1.2}


def strip_obj(split: str = "g", soup: bool = False) -> str:
    """The strip as OBJ text, its halves separated by `split` ("g": two
    groups, "usemtl": two materials, "": none). `soup`: every triangle has
    its own three `v` lines (coincident vertices, no shared index)."""
    verts = [(x, y, STRIP_Z[x]) for x in range(-2, 3) for y in (0, 1)]
    number = {(x, y): 2 * (x + 2) + y + 1 for x in range(-2, 3) for y in (0, 1)}
    tris = []
    for x in range(-2, 2):
        a, b, c, d = number[(x, 0)], number[(x + 1, 0)], number[(x + 1, 1)], number[(x, 1)]
        tris += [(a, b, c), (a, c, d)]
    lines = []
    if soup:
        for t in tris:
            lines += ["v %g %g %g" % verts[i - 1] for i in t]
        tris = [(3 * k + 1, 3 * k + 2, 3 * k + 3) for k in range(len(tris))]
    else:
        lines += ["v %g %g %g" % v for v in verts]
    heads = {"g": ("g left", "g right"), "usemtl": ("usemtl a", "usemtl b"), "": ("", "")}[split]
    for k, t in enumerate(tris):
        if k in (0, 4) and heads[k // 4]:
            lines.append(heads[k // 4])
        lines.append("f %d %d %d" % t)
    return "\n".join(lines) + "\n"


def reference_06_obj_normals(text: str, collapse: bool = False) -> np.ndarray:
    """(m, 3, 3) normals at the corners of the file's triangles as 0.6 makes
    them, one corner at a time: obj.cpp starts a mesh at each `g`/`usemtl`
    line after faces (unless collapse) and keys its vertices by position
    value; trimesh.cpp computeNormals adds each triangle's unit normal times
    its angle at the corner to the corner's vertex, then normalises."""
    v, runs = [], [[]]
    for line in text.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            v.append(tuple(float(w) for w in words[1:4]))
        elif words[0] in ("g", "usemtl") and runs[-1] and not collapse:
            runs.append([])
        elif words[0] == "f":
            runs[-1].append([v[int(w) - 1] for w in words[1:4]])
    out = []
    for run in runs:
        sums: dict = {}
        for tri in run:
            p = [np.array(c) for c in tri]
            face = np.cross(p[1] - p[0], p[2] - p[0])
            face /= np.linalg.norm(face)
            for j in range(3):
                e1, e2 = p[(j + 1) % 3] - p[j], p[(j + 2) % 3] - p[j]
                angle = math.acos(e1 @ e2 / (np.linalg.norm(e1) * np.linalg.norm(e2)))
                sums[tri[j]] = sums.get(tri[j], 0) + face * angle
        for tri in run:
            out.append([sums[c] / np.linalg.norm(sums[c]) for c in tri])
    return np.array(out)


def obj_scene(tmp_path: Path, text: str, extra: str = "") -> Path:
    (tmp_path / "strip.obj").write_text(text)
    return scene06(tmp_path, f'<shape type="obj"><string name="filename" value="strip.obj"/>{extra}'
                             '<bsdf type="diffuse"/></shape>')


def corner_normals(shape) -> np.ndarray:
    mesh = shape.mesh
    return np.asarray(mesh.normals)[mesh.indices]


@pytest.mark.parametrize("split,extra,vertices", [
    ("g", "", 12), ("usemtl", "", 12),
    ("g", '<boolean name="collapse" value="true"/>', 10), ("", "", 10)])
def test_06_obj_normals_are_smoothed_per_run(tmp_path, split, extra, vertices):
    """Two g groups (or two usemtl runs) sharing an edge: each half is
    smoothed on its own (its ridge still smooth), the two shared vertices
    become two each; with collapse, or without a split, one smooth strip.
    The triangles keep their order and their positions."""
    text = strip_obj(split)
    scene = sceneport.read(obj_scene(tmp_path, text, extra))
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"], [str(d) for d in scene.diagnostics]
    shape = scene.shapes[0]
    expected = reference_06_obj_normals(text, collapse=bool(extra))
    assert len(shape.mesh.positions) == vertices
    np.testing.assert_allclose(corner_normals(shape), expected, atol=1e-9)
    np.testing.assert_array_equal(np.asarray(shape.mesh.positions)[shape.mesh.indices],
                                  reference_positions(text))


def reference_positions(text: str) -> np.ndarray:
    v = [[float(w) for w in line.split()[1:4]] for line in text.splitlines() if line.startswith("v ")]
    return np.array([[v[int(w) - 1] for w in line.split()[1:4]] for line in text.splitlines()
                     if line.startswith("f ")])


def test_the_crease_between_runs_is_what_changes(tmp_path):
    """The renderer-visible difference: at the shared edge, per-run normals
    are each half's own (the left and right normals there differ by the
    fold), where one smooth mesh gives both sides one blended normal."""
    per_run = corner_normals(sceneport.read(obj_scene(tmp_path, strip_obj("g"))).shapes[0])
    one_mesh = corner_normals(sceneport.read(obj_scene(tmp_path, strip_obj(""))).shapes[0])
    p = reference_positions(strip_obj("g"))
    at_edge = np.isclose(p[..., 0], 0)
    left, right = at_edge[:4], at_edge[4:]
    assert np.degrees(np.arccos(np.clip(per_run[:4][left][0] @ per_run[4:][right][0], -1, 1))) > 20
    np.testing.assert_allclose(one_mesh[:4][left][0], one_mesh[4:][right][0], atol=1e-12)


def test_06_obj_welds_coincident_vertices_mitsuba3_does_not(tmp_path):
    """The strip as a triangle soup (every triangle its own `v` lines): 0.6
    keys vertices by value, so it smooths the soup as the indexed strip;
    Mitsuba 3 keys them by index and the soup stays faceted (its own
    vertex_normals_buffer), and so does the reader of a Mitsuba 3 file."""
    soup = strip_obj("g", soup=True)
    shape = sceneport.read(obj_scene(tmp_path, soup)).shapes[0]
    np.testing.assert_allclose(corner_normals(shape), reference_06_obj_normals(strip_obj("g")), atol=1e-9)
    assert len(shape.mesh.positions) == 24  # the file's vertices are kept; only the normals are welded
    mi = mitsuba3()
    src = tmp_path / "s3.xml"
    src.write_text('<scene version="3.0.0"><shape type="obj"><string name="filename" value="strip.obj"/></shape>'
                   '</scene>')
    oracle = mi.load_file(str(src)).shapes()[0]
    ref_n = np.array(oracle.vertex_normals_buffer()).reshape(-1, 3)[np.array(oracle.faces_buffer()).reshape(-1, 3)]
    p = reference_positions(soup)
    faceted = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    faceted = np.repeat((faceted / np.linalg.norm(faceted, axis=1, keepdims=True))[:, None], 3, axis=1)
    np.testing.assert_allclose(ref_n, faceted, atol=1e-6)
    np.testing.assert_allclose(corner_normals(sceneport.read(src).shapes[0]), faceted, atol=1e-6)


def test_06_obj_with_normals_on_some_faces_says_what_06_does(tmp_path):
    (tmp_path / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nvn 0 0 1\n"
                                       "f 1//1 2//1 3//1\nf 1 3 4\n")
    src = scene06(tmp_path, '<shape type="obj"><string name="filename" value="part.obj"/></shape>')
    scene = sceneport.read(src)
    scene.shapes[0].mesh.load()
    said = [d.message for d in scene.diagnostics if d.code == "approximated" and "only some faces" in d.message]
    assert len(said) == 1 and "Mitsuba 0.6" in said[0] and "zero normal" in said[0], said


# ---------------------------------------------------------------- rendered

def fold_obj(split: str) -> str:
    """Two 2 x 2 quads sharing the edge x = 0, y in [-1, 1]: the left one in
    z = 0, the right one bent toward the camera of scene06 (z = -0.8 x),
    both wound to face it."""
    head = {"g": ("g left", "g right"), "": ("", "")}[split]
    return "\n".join(["v -2 -1 0", "v 0 -1 0", "v 0 1 0", "v -2 1 0", "v 2 -1 -1.6", "v 2 1 -1.6",
                      head[0], "f 1 3 2", "f 1 4 3", head[1], "f 2 6 5", "f 2 3 6"]) + "\n"


def test_06_obj_groups_render_in_mitsuba3_with_their_crease(tmp_path):
    """A 0.6 fold of two g groups, converted to Mitsuba 3, renders like a
    hand-built pair of flat quads (each with its own face normal), within
    the seed-to-seed noise; the same fold as one run (smooth across the
    edge, what the reader made of it before) renders visibly differently."""
    mitsuba3()
    from sceneport.verify.mitsuba import render_mitsuba
    src = obj_scene(tmp_path, fold_obj("g"))
    out = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    converted = render_mitsuba(out.main_file, None, 32, seed=1).image
    p = reference_positions(fold_obj("g")).reshape(-1, 3)
    face = np.cross(p[1::3] - p[0::3], p[2::3] - p[0::3])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    camera = np.array([3.2, 2.4, -4.0])
    assert (np.einsum("ij,ij->i", face, camera - p[0::3]) > 0).all()  # both quads face the camera
    write_ply(tmp_path / "hand.ply", p, np.arange(len(p)).reshape(-1, 3), normals=np.repeat(face, 3, axis=0))
    hand = replace_mesh(out.main_file, tmp_path / "hand.ply", "hand.xml")
    reference, reference2 = (render_mitsuba(hand, None, 32, seed=s).image for s in (1, 2))
    (tmp_path / "one").mkdir()
    one_run = sceneport.convert(str(obj_scene(tmp_path / "one", fold_obj(""))), str(tmp_path / "one" / "m3"),
                                "mitsuba-3")
    smooth = render_mitsuba(one_run.main_file, None, 32, seed=1).image
    noise, got, off = (mean_difference(reference, reference2), mean_difference(converted, reference),
                       mean_difference(smooth, reference))
    print(f"mean |difference| to the hand-built quads: converted {got:.5f}, other seed {noise:.5f}, "
          f"one smooth run {off:.5f}; image mean {float(np.mean(reference)):.4f}")
    assert float(np.mean(reference)) > 0.05
    assert got <= 1.5 * noise + 1e-6
    assert off > 5 * max(noise, 1e-4)

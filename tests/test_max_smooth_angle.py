"""Mitsuba 0.6 ``maxSmoothAngle``: the mesh 0.6 renders (vertices split at
creases, normals computed), from assets/normals.max_smooth_angle_mesh.

The expected meshes are computed here independently: by hand for a cube, a
closed cylinder and a roof with one crease, and by a plain per-vertex loop
written from the 0.6 source (src/librender/trimesh.cpp rebuildTopology,
computeNormals) for an irregular mesh.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.assets.normals import max_smooth_angle_mesh
from sceneport.assets.ply import read_ply, write_ply
from sceneport.diagnostics import SceneError


def cube() -> tuple[np.ndarray, np.ndarray]:
    """[-1, 1]^3 with 8 shared vertices, 12 triangles wound outward."""
    pos = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return pos, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])


def face_normals(pos, idx) -> np.ndarray:
    f = np.cross(pos[idx[:, 1]] - pos[idx[:, 0]], pos[idx[:, 2]] - pos[idx[:, 0]])
    return f / np.linalg.norm(f, axis=1, keepdims=True)


def corner_normals(mesh: dict) -> np.ndarray:
    """(m, 3, 3): the normal at each corner of each triangle."""
    return np.asarray(mesh["normals"])[np.asarray(mesh["indices"])]


# ---------------------------------------------------------------- by hand

def test_cube_splits_at_30_degrees_into_24_vertices_with_face_normals():
    pos, idx = cube()
    out = max_smooth_angle_mesh(pos, idx, None, 30)
    assert len(out["positions"]) == 24
    expected = np.repeat(face_normals(pos, idx)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(corner_normals(out), expected, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(out["positions"])[out["indices"]], pos[idx])  # same triangles


def test_cube_stays_at_8_vertices_at_100_degrees_with_diagonal_normals():
    """Each corner gets 90 degrees of each of its three faces (one right
    angle, or two 45-degree angles on the diagonal): the normal is the
    corner's direction."""
    pos, idx = cube()
    out = max_smooth_angle_mesh(pos, idx, None, 100)
    assert len(out["positions"]) == 8
    np.testing.assert_allclose(out["normals"], np.sign(out["positions"]) / math.sqrt(3), atol=1e-12)


def test_perpendicular_faces_merge_at_exactly_90_degrees_as_in_single_precision():
    """0.6 computes cos(degToRad(90)) in float: -4.4e-8, below the dot 0 of
    two perpendicular faces, so they are smoothed together (89.9 splits)."""
    pos, idx = cube()
    assert len(max_smooth_angle_mesh(pos, idx, None, 90)["positions"]) == 8
    assert len(max_smooth_angle_mesh(pos, idx, None, 89.9)["positions"]) == 24


def cylinder(n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed unit cylinder, z in [0, 1]: n side quads (two triangles
    each), fan caps around a centre vertex; shared vertices, wound outward."""
    a = 2 * np.pi * np.arange(n) / n
    ring = np.column_stack([np.cos(a), np.sin(a)])
    pos = np.vstack([np.column_stack([ring, np.zeros(n)]), np.column_stack([ring, np.ones(n)]),
                     [[0, 0, 0], [0, 0, 1]]])
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [(i, j, n + j), (i, n + j, n + i)]  # side
        tris += [(2 * n, j, i), (2 * n + 1, n + i, n + j)]  # bottom (-z), top (+z)
    return pos, np.array(tris)


def test_cylinder_splits_its_rims_at_30_degrees():
    """Adjacent side faces are 22.5 degrees apart (smoothed: radial normals,
    by symmetry), the caps 90 degrees from the side (split): 2n side
    vertices, n + 1 per cap."""
    n = 16
    pos, idx = cylinder(n)
    out = max_smooth_angle_mesh(pos, idx, None, 30)
    assert len(out["positions"]) == 4 * n + 2
    p, nrm = np.asarray(out["positions"]), np.asarray(out["normals"])
    side_corners = np.asarray(out["indices"]).reshape(n, 4, 3)[:, :2].ravel()
    radial = np.column_stack([p[side_corners, :2], np.zeros(len(side_corners))])
    np.testing.assert_allclose(nrm[side_corners], radial / np.linalg.norm(radial, axis=1, keepdims=True), atol=1e-12)
    caps = np.asarray(out["indices"]).reshape(n, 4, 3)[:, 2:]
    np.testing.assert_allclose(nrm[caps[:, 0].ravel()], np.tile([0, 0, -1.0], (3 * n, 1)), atol=1e-12)
    np.testing.assert_allclose(nrm[caps[:, 1].ravel()], np.tile([0, 0, 1.0], (3 * n, 1)), atol=1e-12)


def test_cylinder_rims_merge_at_100_degrees_with_angle_weighted_normals():
    """A rim vertex then sums 90 degrees of each adjacent side face (their
    normals add to 2 cos(pi/n) radially) and pi - 2 pi/n of its cap's two
    fan triangles: normal ~ pi cos(pi/n) r + (pi - 2 pi/n) z."""
    n = 16
    pos, idx = cylinder(n)
    out = max_smooth_angle_mesh(pos, idx, None, 100)
    assert len(out["positions"]) == 2 * n + 2
    p, nrm = np.asarray(out["positions"]), np.asarray(out["normals"])
    rim = np.flatnonzero(np.hypot(p[:, 0], p[:, 1]) > 0.5)
    up = np.where(p[rim, 2] > 0.5, 1.0, -1.0)
    expected = np.column_stack([np.pi * math.cos(np.pi / n) * p[rim, :2], (np.pi - 2 * np.pi / n) * up])
    np.testing.assert_allclose(nrm[rim], expected / np.linalg.norm(expected, axis=1, keepdims=True), atol=1e-12)


def roof(tilt_degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """Two unit quads meeting at a ridge along y (x = 0, z = 0), each face
    tilted by `tilt` from +z: the crease between their normals is 2 tilt."""
    s = math.tan(math.radians(tilt_degrees))
    pos = np.array([[-1, 0, -s], [0, 0, 0], [0, 1, 0], [-1, 1, -s], [1, 0, -s], [1, 1, -s]], float)
    return pos, np.array([(0, 1, 2), (0, 2, 3), (1, 4, 5), (1, 5, 2)])


def test_roof_crease_is_split_above_the_angle_and_smoothed_below():
    pos, idx = roof(20)  # a 40-degree crease
    split = max_smooth_angle_mesh(pos, idx, None, 30)
    assert len(split["positions"]) == 8
    expected = np.repeat(face_normals(pos, idx)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(corner_normals(split), expected, atol=1e-12)
    smooth = max_smooth_angle_mesh(pos, idx, None, 50)
    assert len(smooth["positions"]) == 6
    ridge = np.flatnonzero(np.abs(np.asarray(smooth["positions"])[:, 0]) < 1e-12)
    np.testing.assert_allclose(np.asarray(smooth["normals"])[ridge], np.tile([0, 0, 1.0], (2, 1)), atol=1e-12)


def test_the_crease_angle_is_measured_in_world_space():
    """0.6 rebuilds the world-space mesh: a z scale of 2 turns the 40-degree
    crease into 2 atan(2 tan 20) = 72 degrees, split at 50. The normals
    come back in object space: a split ridge vertex has its face's normal."""
    pos, idx = roof(20)
    to_world = np.diag([1.0, 1.0, 2.0, 1.0])
    assert len(max_smooth_angle_mesh(pos, idx, None, 50)["positions"]) == 6
    out = max_smooth_angle_mesh(pos, idx, None, 50, to_world=to_world)
    assert len(out["positions"]) == 8
    expected = np.repeat(face_normals(pos, idx)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(corner_normals(out), expected, atol=1e-12)


def test_uv_seams_stay_apart_and_duplicated_vertices_are_welded():
    """Vertices are keyed by (position, uv) values: a triangle soup of a
    smooth grid is welded back (its normals are those of the indexed grid),
    and a seam where uvs differ stays split even at 179 degrees."""
    from sceneport.assets.normals import angle_weighted_normals
    x, y = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 1, 4))
    grid = np.column_stack([x.ravel(), y.ravel(), 0.2 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())])
    cells = [(4 * i + j, 4 * i + j + 1, 4 * i + j + 5, 4 * i + j + 4) for i in range(3) for j in range(3)]
    idx = np.array([t for a, b, c, d in cells for t in ((a, b, c), (a, c, d))])
    soup = grid[idx].reshape(-1, 3)
    out = max_smooth_angle_mesh(soup, np.arange(len(soup)).reshape(-1, 3), None, 179)
    assert len(out["positions"]) == 16
    expected = angle_weighted_normals(grid, idx)[idx]
    np.testing.assert_allclose(corner_normals(out), expected, atol=1e-12)
    uv = grid[:, :2].copy()
    seam_uvs = uv[idx].reshape(-1, 2).copy()
    right = (grid[idx].reshape(-1, 3)[:, 0] > 0.5).reshape(-1, 3).all(axis=1)  # triangles right of x = 1/3..
    seam_uvs.reshape(-1, 3, 2)[right] += 10.0  # their own uv island
    out = max_smooth_angle_mesh(soup, np.arange(len(soup)).reshape(-1, 3), seam_uvs, 179)
    shared_x = {round(v, 9) for v in grid[idx[right]].reshape(-1, 3)[:, 0]} & \
        {round(v, 9) for v in grid[idx[~right]].reshape(-1, 3)[:, 0]}
    assert len(out["positions"]) == 16 + 4 * len(shared_x)  # a column of 4 vertices per shared x
    np.testing.assert_allclose(np.asarray(out["uvs"])[out["indices"]].reshape(-1, 2), seam_uvs)


# ---------------------------------------------------------------- against a plain loop

def reference(pos, idx, uvs, angle):
    """rebuildTopology + computeNormals, written as 0.6 writes them, one
    vertex key and one corner at a time."""
    face = np.cross(pos[idx[:, 1]] - pos[idx[:, 0]], pos[idx[:, 2]] - pos[idx[:, 0]])
    length = np.linalg.norm(face, axis=1)
    face = np.where(length[:, None] > 0, face / np.where(length > 0, length, 1)[:, None], 0)
    thresh = math.cos(math.radians(angle))
    keys: dict = {}
    for t in range(len(idx)):
        for j in range(3):
            v = idx[t, j]
            keys.setdefault((tuple(pos[v]), tuple(uvs[v]) if uvs is not None else ()), []).append((t, j))
    new_pos, new_idx = [], np.full(idx.shape, -1)
    for key in sorted(keys):
        corners = keys[key]
        done = [False] * len(corners)
        for a, (ta, _) in enumerate(corners):
            if done[a]:
                continue
            vid = len(new_pos)
            new_pos.append(key[0])
            for b in range(a, len(corners)):
                tb, jb = corners[b]
                if not done[b] and ((face[ta] == face[tb]).all() or face[ta] @ face[tb] > thresh):
                    new_idx[tb, jb] = vid
                    done[b] = True
    new_pos = np.array(new_pos)
    sums = np.zeros_like(new_pos)
    for t, tri in enumerate(new_idx):
        for j in range(3):
            e1 = new_pos[tri[(j + 1) % 3]] - new_pos[tri[j]]
            e2 = new_pos[tri[(j + 2) % 3]] - new_pos[tri[j]]
            cos = e1 @ e2 / (np.linalg.norm(e1) * np.linalg.norm(e2))
            sums[tri[j]] += face[t] * math.acos(max(-1.0, min(1.0, cos)))
    return new_pos, new_idx, sums / np.linalg.norm(sums, axis=1, keepdims=True)


@pytest.mark.parametrize("angle", [5, 25, 60, 120])
def test_an_irregular_mesh_matches_a_plain_loop(angle):
    """A bumpy sphere with duplicated vertices (a seam of coincident
    vertices and some triangles with their own corners): the same vertices,
    triangles and normals as the loop."""
    from test_mitsuba_meshes import low_poly_sphere
    rng = np.random.default_rng(3)
    pos, idx = low_poly_sphere(7, 9)
    pos = pos * rng.uniform(0.8, 1.2, (len(pos), 1))
    n0 = len(pos)
    pos = np.vstack([pos, pos[1:10]])  # copies of the first ring, used by the triangles at two of its vertices
    column = np.isin(idx, [1, 2]).any(axis=1)
    idx[column] = np.where((idx[column] >= 1) & (idx[column] < 10), idx[column] + n0 - 1, idx[column])
    own = np.arange(0, len(idx), 5)  # every fifth triangle gets its own copies of its corners
    first_own = len(pos)
    pos = np.vstack([pos, pos[idx[own]].reshape(-1, 3)])
    idx[own] = first_own + np.arange(3 * len(own)).reshape(-1, 3)
    uvs = np.zeros((len(pos), 2))
    uvs[n0:n0 + 9, 0] = 1.0  # the seam copies: another uv, kept apart; the other copies welded
    out = max_smooth_angle_mesh(pos, idx, uvs, angle)
    ref_pos, ref_idx, ref_nrm = reference(pos, idx, uvs, angle)
    np.testing.assert_array_equal(out["indices"], ref_idx)
    np.testing.assert_array_equal(out["positions"], ref_pos)
    np.testing.assert_allclose(out["normals"], ref_nrm, atol=1e-9)


def test_a_million_triangles_take_seconds():
    """Speed: a 1M-triangle noisy grid at 30 degrees (about 4 vertices made
    of each: many clusters). Measured: about 3 s of CPU on this machine."""
    import time
    n = 708
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    z = np.random.default_rng(1).normal(0, 0.002, x.shape)
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    idx = np.concatenate([np.stack([i, i + 1, i + n + 1], 1), np.stack([i, i + n + 1, i + n], 1)])
    t0 = time.process_time()
    out = max_smooth_angle_mesh(pos, idx, pos[:, :2], 30)
    seconds = time.process_time() - t0
    print(f"{len(idx)} triangles, {len(pos)} -> {len(out['positions'])} vertices: {seconds:.2f} s CPU")
    assert len(out["indices"]) == len(idx) and len(out["positions"]) > len(pos)
    assert seconds < 10


# ---------------------------------------------------------------- the Mitsuba 0.6 reader and writers

def scene06(tmp_path: Path, shape_xml: str) -> Path:
    src = tmp_path / "scene.xml"
    src.write_text(
        '<?xml version="1.0"?>\n<scene version="0.6.0">\n'
        '<integrator type="direct"/>\n'
        '<sensor type="perspective"><float name="fov" value="35"/><transform name="toWorld">'
        '<lookat origin="3.2, 2.4, -4" target="0, 0, 0" up="0, 1, 0"/></transform>'
        '<sampler type="independent"><integer name="sampleCount" value="32"/></sampler>'
        '<film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/>'
        '<rfilter type="box"/></film></sensor>\n'
        '<emitter type="directional"><vector name="direction" x="-0.4" y="-1" z="0.7"/>'
        '<spectrum name="irradiance" value="3"/></emitter>\n'
        f'{shape_xml}\n</scene>\n')
    return src


CUBE_SHAPE = ('<shape type="ply"><string name="filename" value="cube.ply"/>'
              '<float name="maxSmoothAngle" value="{angle}"/><bsdf type="diffuse"/></shape>')


def test_a_06_mesh_with_max_smooth_angle_is_read_split_and_written_with_its_normals(tmp_path):
    pos, idx = cube()
    write_ply(tmp_path / "cube.ply", pos, idx)
    src = scene06(tmp_path, CUBE_SHAPE.format(angle=30))
    scene = sceneport.read(src)
    mesh = scene.shapes[0].mesh
    assert len(mesh.positions) == 24
    assert not [d for d in scene.diagnostics if "smooth" in d.message], [str(d) for d in scene.diagnostics]
    out = sceneport.write(scene, tmp_path / "m3", "mitsuba-3")
    xml = Path(out.main_file).read_text()
    assert "smooth" not in xml
    ply = Path(out.main_file).parent / ET.parse(out.main_file).getroot().find(
        ".//shape/string[@name='filename']").get("value")
    written = read_ply(ply)
    assert len(written["positions"]) == 24 and written["normals"] is not None  # not the copied source file
    expected = np.repeat(face_normals(pos, idx)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(np.asarray(written["normals"])[written["indices"]], expected, atol=1e-6)


def test_the_06_writer_writes_the_computed_normals_not_the_option(tmp_path):
    """0.6 -> 0.6: the mesh is written with its normals (0.6 uses a file's
    normals as they are when maxSmoothAngle is absent), and reads back the
    same."""
    pos, idx = cube()
    write_ply(tmp_path / "cube.ply", pos, idx)
    scene = sceneport.read(scene06(tmp_path, CUBE_SHAPE.format(angle=30)))
    out = sceneport.write(scene, tmp_path / "m06", "mitsuba-0.6")
    assert "maxSmoothAngle" not in Path(out.main_file).read_text()
    back = sceneport.read(out.main_file).shapes[0].mesh
    a, b = scene.shapes[0].mesh, back
    np.testing.assert_allclose(np.asarray(b.normals)[b.indices], np.asarray(a.normals)[a.indices], atol=1e-6)


def test_max_smooth_angle_with_face_normals_is_an_error_at_its_location(tmp_path):
    pos, idx = cube()
    write_ply(tmp_path / "cube.ply", pos, idx)
    src = scene06(tmp_path, '<shape type="ply"><string name="filename" value="cube.ply"/>\n'
                            '<boolean name="faceNormals" value="true"/>\n'
                            '<float name="maxSmoothAngle" value="30"/></shape>')
    with pytest.raises(SceneError) as e:
        sceneport.read(src)
    line = next(i for i, t in enumerate(src.read_text().splitlines(), 1) if "maxSmoothAngle" in t)
    assert e.value.loc is not None and e.value.loc.line == line, str(e.value)
    assert "faceNormals" in e.value.message


def test_max_smooth_angle_in_a_mitsuba3_file_is_reported(tmp_path):
    """Mitsuba 3 has no max_smooth_angle (it rejects the file): ignored, with a warning."""
    pos, idx = cube()
    write_ply(tmp_path / "cube.ply", pos, idx)
    src = tmp_path / "s3.xml"
    src.write_text('<scene version="3.0.0"><shape type="ply"><string name="filename" value="cube.ply"/>'
                   '<float name="max_smooth_angle" value="30"/></shape></scene>')
    scene = sceneport.read(src)
    assert [d for d in scene.diagnostics if d.code == "unsupported" and "max_smooth_angle" in d.message]
    assert len(scene.shapes[0].mesh.positions) == 8


def test_06_obj_runs_of_materials_are_rebuilt_apart(tmp_path):
    """0.6 obj.cpp makes one mesh per usemtl run: a flat 2x1 quad strip
    whose halves have two materials keeps its middle column apart even at
    179 degrees (two vertices more)."""
    (tmp_path / "strip.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
        "usemtl a\nf 1 2 5\nf 1 5 4\nusemtl b\nf 2 3 6\nf 2 6 5\n")
    src = scene06(tmp_path, '<shape type="obj"><string name="filename" value="strip.obj"/>'
                            '<float name="maxSmoothAngle" value="179"/></shape>')
    mesh = sceneport.read(src).shapes[0].mesh
    assert len(mesh.positions) == 8


# ---------------------------------------------------------------- rendered

def test_max_smooth_angle_renders_in_mitsuba3_like_hand_built_normals(tmp_path):
    """A 0.6 cube (8 shared vertices) with maxSmoothAngle 30, converted to
    Mitsuba 3, renders like the same scene with a hand-built 24-vertex cube
    with face normals, within the seed-to-seed noise; the plain 0.6 cube
    (smooth over its edges) renders visibly differently."""
    from sceneport.verify.mitsuba import render_mitsuba
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    pos, idx = cube()
    write_ply(tmp_path / "cube.ply", pos, idx)
    flat_pos = pos[idx].reshape(-1, 3)
    write_ply(tmp_path / "flat.ply", flat_pos, np.arange(len(flat_pos)).reshape(-1, 3),
              normals=np.repeat(face_normals(pos, idx), 3, axis=0))
    src = scene06(tmp_path, CUBE_SHAPE.format(angle=30))
    out = sceneport.convert(str(src), str(tmp_path / "m3"), "mitsuba-3")
    converted = render_mitsuba(out.main_file, None, 32, seed=1).image
    # The hand-built mesh in the converted file's place: everything else the same.
    tree = ET.parse(out.main_file)
    tree.getroot().find(".//shape/string[@name='filename']").set("value", str(tmp_path / "flat.ply"))
    hand = Path(out.main_file).with_name("hand.xml")
    tree.write(hand)
    reference = render_mitsuba(hand, None, 32, seed=1).image
    reference2 = render_mitsuba(hand, None, 32, seed=2).image
    smooth_src = scene06(tmp_path, '<shape type="ply"><string name="filename" value="cube.ply"/>'
                                   '<bsdf type="diffuse"/></shape>')
    smooth = render_mitsuba(sceneport.convert(str(smooth_src), str(tmp_path / "smooth"), "mitsuba-3").main_file,
                            None, 32, seed=1).image
    diff = lambda a, b: float(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).mean())  # noqa: E731
    noise, got, off = diff(reference, reference2), diff(converted, reference), diff(smooth, reference)
    print(f"mean |difference| to the hand-built normals: converted {got:.5f}, other seed {noise:.5f}, "
          f"smooth cube {off:.5f}")
    assert got <= 1.5 * noise + 1e-6
    assert off > 5 * max(noise, 1e-4)


def test_a_mirrored_06_serialized_mesh_gets_outward_normals(tmp_path):
    """0.6 serialized.cpp turns the winding under a mirroring toWorld
    before rebuildTopology, so the normals it computes for an outward cube
    stay outward in world space (ply.cpp does not turn, and its normals
    turn inward with the winding)."""
    from sceneport.assets.serialized import write_serialized
    pos, idx = cube()
    write_serialized(tmp_path / "cube.serialized", [{"positions": pos, "indices": idx}])
    write_ply(tmp_path / "cube.ply", pos, idx)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    for kind, outward in (("serialized", True), ("ply", False)):
        src = tmp_path / f"{kind}.xml"
        src.write_text(f'<scene version="0.6.0"><shape type="{kind}"><string name="filename" value="cube.{kind}"/>'
                       '<transform name="toWorld"><scale x="-1"/></transform>'
                       '<float name="maxSmoothAngle" value="100"/></shape></scene>')
        shape = sceneport.read(src).shapes[0]
        mesh = shape.mesh
        world_normals = np.asarray(mesh.normals) @ np.linalg.inv(mirror[:3, :3])
        world_pos = np.asarray(mesh.positions) @ mirror[:3, :3].T
        assert ((np.einsum("ij,ij->i", world_normals, world_pos) > 0).all() == outward), kind

"""Loop subdivision as pbrt does it (passes/subdivide.py), and the pass that
gives targets without `loopsubdiv` pbrt's triangles.

The meshes are built here: an octahedron (closed, valence 4), a triangulated
cube (closed, valences 4 and 5), a half-annulus (open: boundary vertices of
valence 2, 3, 4 and 5, interior ones of valence 5). The cross-check against
pbrt itself renders `loopsubdiv` in rs_pbrt (a pbrt-v3 port) beside the
triangles `loop_subdivide` makes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import sceneport
from conftest import corpus_entries, entry_path
from sceneport.diagnostics import Diagnostics
from sceneport.passes.subdivide import SubdivisionError, loop_subdivide, subdivide_surfaces
from sceneport.scene import shapes as S
from sceneport.scene.lights import AreaEmission
from sceneport.scene.scene import Scene


# ---------------------------------------------------------------- control meshes

def octahedron():
    p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return p, f


def cube():
    p = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = []
    for a, b, c, d in quads:
        for tri in ((a, b, c), (a, c, d)):
            n = np.cross(p[tri[1]] - p[tri[0]], p[tri[2]] - p[tri[0]])
            f.append(tri if n @ p[list(tri)].mean(0) > 0 else tri[::-1])  # wound outward
    return p, np.array(f)


def half_annulus(k=4):
    """A fan of k triangles about the origin inside a ring of 2k, in z = 0,
    wound counter-clockwise seen from +z."""
    t = np.pi * np.arange(k + 1) / k
    ring1 = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    p = np.concatenate([[[0.0, 0, 0]], ring1, 2 * ring1])
    r1 = lambda i: 1 + i  # noqa: E731
    r2 = lambda i: 2 + k + i  # noqa: E731
    f = [(0, r1(i), r1(i + 1)) for i in range(k)]
    for i in range(k):
        f += [(r1(i), r2(i), r2(i + 1)), (r1(i), r2(i + 1), r1(i + 1))]
    return p, np.array(f)


def winding_normals(p, f):
    return np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def sub(mesh, levels):
    return loop_subdivide(S.MeshData(*mesh), levels)


# ---------------------------------------------------------------- a plain reference

def reference_loop(p, faces, levels):
    """pbrt's loopsubdiv written vertex by vertex, walking faces as pbrt's
    SDVertex/SDFace pointers do, in absolute positions (no numpy tricks): the
    vectorised version must give the same arrays."""
    p = [np.array(x, float) for x in p]
    faces = [tuple(int(i) for i in x) for x in faces]

    def build(faces):
        face_of = {}
        for fi, f in enumerate(faces):
            for k in range(3):
                face_of[(f[k], f[(k + 1) % 3])] = fi
        return face_of

    def nxt(f, v):
        return f[(f.index(v) + 1) % 3]

    def prv(f, v):
        return f[(f.index(v) + 2) % 3]

    def ring(v, faces, face_of, incident):
        f = faces[incident[v]]
        boundary = False
        start = f
        while True:  # forward (nextFace) to the end of the fan, or around it
            a = nxt(f, v)
            if (a, v) not in face_of:
                boundary = True
                break
            f = faces[face_of[(a, v)]]
            if f == start:
                break
        if not boundary:
            out, f = [], start
            while True:
                a = nxt(f, v)
                out.append(a)
                f = faces[face_of[(a, v)]]
                if f == start:
                    return out, False
        out = [nxt(f, v)]
        while True:  # back through prevFace
            b = prv(f, v)
            out.append(b)
            if (v, b) not in face_of:
                return out, True
            f = faces[face_of[(v, b)]]

    def beta(n):
        return 3 / 16 if n == 3 else 3 / (8 * n)

    def weigh(p, v, r, boundary, boundary_weight, ring_weight):
        """pbrt's weightBoundary / weightOneRing."""
        if boundary:
            return (1 - 2 * boundary_weight) * p[v] + boundary_weight * (p[r[0]] + p[r[-1]])
        return (1 - len(r) * ring_weight) * p[v] + ring_weight * sum(p[x] for x in r)

    def rings_of(p, faces):
        face_of = build(faces)
        incident = {}
        for fi, f in enumerate(faces):
            for v in f:
                incident[v] = fi
        return face_of, [ring(v, faces, face_of, incident) for v in range(len(p))]

    for _ in range(levels):
        face_of, rings = rings_of(p, faces)
        even = [weigh(p, v, r, bnd, 1 / 8, beta(len(r))) for v, (r, bnd) in enumerate(rings)]
        edge_vertex, odd = {}, []
        for f in faces:
            for k in range(3):
                a, b = f[k], f[(k + 1) % 3]
                key = (min(a, b), max(a, b))
                if key in edge_vertex:
                    continue
                edge_vertex[key] = len(p) + len(odd)
                if (b, a) in face_of:
                    c = [x for x in f if x not in (a, b)][0]
                    d = [x for x in faces[face_of[(b, a)]] if x not in (a, b)][0]
                    odd.append(3 / 8 * (p[a] + p[b]) + 1 / 8 * (p[c] + p[d]))
                else:
                    odd.append(0.5 * (p[a] + p[b]))
        new_faces = []
        for f in faces:
            e = [edge_vertex[(min(f[k], f[(k + 1) % 3]), max(f[k], f[(k + 1) % 3]))] for k in range(3)]
            new_faces += [(f[0], e[0], e[2]), (e[0], f[1], e[1]), (e[2], e[1], f[2]), (e[0], e[1], e[2])]
        p, faces = even + odd, new_faces
    face_of, rings = rings_of(p, faces)
    limit = [weigh(p, v, r, bnd, 1 / 5, 1 / (len(r) + 3 / (8 * beta(len(r))))) for v, (r, bnd) in enumerate(rings)]
    normals = []
    for v, (r, bnd) in enumerate(rings):
        n, q = len(r), [limit[x] for x in r]
        if not bnd:
            s = sum(np.cos(2 * np.pi * j / n) * q[j] for j in range(n))
            t = sum(np.sin(2 * np.pi * j / n) * q[j] for j in range(n))
        else:
            s = q[-1] - q[0]
            if n == 2:
                t = q[0] + q[1] - 2 * limit[v]
            elif n == 3:
                t = q[1] - limit[v]
            elif n == 4:
                t = -q[0] + 2 * q[1] + 2 * q[2] - q[3] - 2 * limit[v]
            else:
                th = np.pi / (n - 1)
                t = np.sin(th) * (q[0] + q[-1])
                for k in range(1, n - 1):
                    t = t + (2 * np.cos(th) - 2) * np.sin(k * th) * q[k]
                t = -t
        normals.append(np.cross(s, t))
    return np.array(limit), np.array(faces), np.array(normals)


@pytest.mark.parametrize("mesh", [octahedron(), cube(), half_annulus(4), half_annulus(6)],
                         ids=["octahedron", "cube", "half-annulus-4", "half-annulus-6"])
@pytest.mark.parametrize("levels", [0, 1, 2])
def test_matches_a_vertex_by_vertex_reference(mesh, levels):
    out = sub(mesh, levels)
    p, f, n = reference_loop(*mesh, levels)
    assert np.array_equal(out.indices, f)  # pbrt's numbering of vertices and faces
    assert np.allclose(out.positions, p, rtol=0, atol=1e-12)
    scale = np.abs(n).max()
    assert np.allclose(out.normals, n, rtol=0, atol=1e-12 * scale)


# ---------------------------------------------------------------- counts

@pytest.mark.parametrize("mesh,euler", [(octahedron(), 2), (cube(), 2), (half_annulus(), 1)],
                         ids=["octahedron", "cube", "half-annulus"])
def test_face_and_vertex_counts(mesh, euler):
    p, f = mesh
    boundary_edges = 2 * len(p) - 2 - len(f) if euler == 1 else 0  # V - E + F = 1, 3F = 2E - B
    for levels in range(4):
        out = sub(mesh, levels)
        faces = 4 ** levels * len(f)
        b = 2 ** levels * boundary_edges
        edges = (3 * faces + b) // 2
        assert len(out.indices) == faces
        assert len(out.positions) == euler + edges - faces  # V = chi + E - F
        assert len(out.normals) == len(out.positions)
        assert len(np.unique(out.indices)) == len(out.positions)


# ---------------------------------------------------------------- the limit surface

def test_closed_convex_mesh_converges_to_a_smooth_surface():
    p, f = octahedron()
    four, five = sub((p, f), 4), sub((p, f), 5)
    # Limit positions are points of the limit surface: a vertex of level 4 is
    # the same point at level 5 (five keeps four's vertices first).
    n4 = len(four.positions)
    assert np.abs(five.positions[:n4] - four.positions).max() < 1e-12
    # The new points of level 5 lie within 2e-3 (0.2% of the size) of level
    # 4's flat triangles: measured 1.2e-3 at level 4 against 5e-3 at level 3.
    def gap(coarse, fine):
        c = coarse.positions[coarse.indices]  # (m, 3, 3)
        centroids = c.mean(1)
        normals = unit(winding_normals(coarse.positions, coarse.indices))
        # each fine point against the plane of its nearest coarse face
        d2 = ((fine.positions[:, None, :] - centroids[None]) ** 2).sum(-1)
        near = d2.argmin(1)
        return np.abs(((fine.positions - centroids[near]) * normals[near]).sum(-1)).max()
    assert gap(four, five) < 2e-3
    assert gap(four, five) < 0.5 * gap(sub((p, f), 3), four)
    # smooth: the angle between adjacent faces halves with each level
    # (median 6.5, 3.2, 1.6 degrees at levels 3, 4, 5); next to the six
    # valence-4 vertices it falls more slowly, as Loop's subdominant
    # eigenvalue there says (max 31.9, 22.3, 15.2 degrees).
    turns = [_face_turns(sub((p, f), levels)) for levels in (3, 4, 5)]
    for coarse, fine in zip(turns, turns[1:]):
        assert np.median(fine) < 0.55 * np.median(coarse)
        assert fine.max() < 0.75 * coarse.max()
    assert np.median(turns[1]) < 3.5
    # convex hull of the control points: |x| + |y| + |z| <= 1
    assert np.abs(five.positions).sum(1).max() <= 1 + 1e-12


def _face_turns(mesh):
    """Degrees between the planes of every two faces that share an edge."""
    n = unit(winding_normals(mesh.positions, mesh.indices))
    edge_faces = {}
    for fi, tri in enumerate(mesh.indices):
        for k in range(3):
            edge_faces.setdefault(tuple(sorted((tri[k], tri[(k + 1) % 3]))), []).append(fi)
    a, b = np.array(list(edge_faces.values())).T
    return np.degrees(np.arccos(np.clip((n[a] * n[b]).sum(-1), -1, 1)))


def test_planar_mesh_stays_planar_and_its_boundary_follows_pbrts_curve_rule():
    p, f = half_annulus(4)
    levels = 3
    out = sub((p, f), levels)
    assert np.abs(out.positions[:, 2]).max() == 0.0
    n = unit(out.normals)
    assert np.allclose(np.abs(n[:, 2]), 1.0)
    assert len(set(np.sign(n[:, 2]))) == 1  # one side for the whole patch
    # The boundary follows its own 1D rules only (pbrt: even 1/8 3/4 1/8, odd
    # midpoints, limit 1/5 3/5 1/5 of the boundary neighbours): compute it
    # from the boundary polygon alone.
    k = 4
    loop = [0] + [1, 2 + k] + list(range(3 + k, 3 + 2 * k)) + [1 + k]  # c, r1_0, r2_0 .. r2_k, r1_k
    curve = p[loop]
    for _ in range(levels):
        prev, nxt = np.roll(curve, 1, 0), np.roll(curve, -1, 0)
        even = 0.75 * curve + 0.125 * (prev + nxt)
        odd = 0.5 * (curve + nxt)
        curve = np.stack([even, odd], 1).reshape(-1, 3)
    expected = 0.6 * curve + 0.2 * (np.roll(curve, 1, 0) + np.roll(curve, -1, 0))
    boundary = _boundary_vertices(out)
    assert len(boundary) == len(expected)
    d = np.sqrt(((out.positions[boundary][:, None] - expected[None]) ** 2).sum(-1))
    assert d.min(1).max() < 1e-12
    # straight parts of the boundary stay on their line: the base y = 0 from
    # x = -2 to 2 is all of the control boundary at y = 0
    on_base = np.abs(expected[:, 1]) < 1e-12
    assert on_base.sum() > 2 ** levels * 2


def _boundary_vertices(mesh):
    f = mesh.indices
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), 1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    return np.unique(uniq[count == 1])


def test_limit_normals_agree_with_the_faces_around_each_vertex():
    for mesh in (octahedron(), cube()):
        out = sub(mesh, 4)
        fn = unit(winding_normals(out.positions, out.indices))
        around = np.zeros_like(out.positions)
        for k in range(3):
            np.add.at(around, out.indices[:, k], fn)
        around = unit(around)
        n = unit(out.normals)
        cos = (n * around).sum(-1)
        # pbrt's normals point away from the side the faces wind
        # counter-clockwise about (loopsubdiv.cpp: its ring runs clockwise);
        # pbrt turns each triangle to the side of N.
        assert cos.max() < 0
        assert np.degrees(np.arccos(np.clip(-cos, -1, 1))).max() < 2.0


# ---------------------------------------------------------------- input pbrt cannot take

def test_refuses_what_pbrt_cannot_subdivide():
    p, f = octahedron()
    with pytest.raises(SubdivisionError, match="same direction"):
        sub((p, np.concatenate([f, f[:1]])), 1)  # an edge with three faces
    flipped = f.copy()
    flipped[0] = flipped[0][::-1]
    with pytest.raises(SubdivisionError, match="same direction"):
        sub((p, flipped), 1)  # one face wound against its neighbours
    bowtie_p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    with pytest.raises(SubdivisionError, match="not one fan"):
        sub((bowtie_p, np.array([[0, 1, 2], [0, 3, 4]])), 1)
    with pytest.raises(SubdivisionError, match="uses a vertex twice"):
        sub((p, np.concatenate([f, [[0, 0, 1]]])), 1)


def test_unused_control_vertices_are_left_out():
    p, f = octahedron()
    extra = np.concatenate([p, [[5.0, 5, 5]]])
    a, b = sub((p, f), 2), sub((extra, f), 2)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.indices, b.indices)


# ---------------------------------------------------------------- the pass

def _scene(levels=2):
    p, f = cube()
    control = S.MeshData(p, f, uvs=np.zeros((len(p), 2)))
    t = np.diag([2.0, 2.0, 2.0, 1.0])
    a = S.SubdivisionSurface(transform=t, material="red", emission=AreaEmission(), reverse_orientation=True,
                             media=S.MediumInterface("fog", None), name="blob", mesh=control, levels=levels)
    b = S.SubdivisionSurface(material="red", mesh=control, levels=levels)
    same = S.MeshData(p.copy(), f.copy(), uvs=np.zeros((len(p), 2)))  # another object, equal content
    g = S.ObjectGroup("grp", [S.SubdivisionSurface(mesh=same, levels=levels)])
    return Scene(shapes=[a, b, S.Sphere()], groups={"grp": g}, instances=[S.Instance("grp"), S.Instance("grp")])


def test_pass_gives_pbrts_triangles_to_targets_without_loopsubdiv():
    scene = _scene()
    for target in ("mitsuba-0.6", "mitsuba-3", "luxcore", "tungsten"):
        d = Diagnostics()
        out = subdivide_surfaces(scene, target, d)
        a, b, sphere = out.shapes
        (g,) = out.groups["grp"].shapes
        assert all(isinstance(s, S.TriangleMesh) for s in (a, b, g))
        assert sphere is scene.shapes[2]
        assert np.array_equal(a.transform, scene.shapes[0].transform)
        assert (a.material, a.emission, a.reverse_orientation, a.name, a.media) == \
            ("red", scene.shapes[0].emission, True, "blob", S.MediumInterface("fog", None))
        assert len(a.mesh.indices) == 12 * 4 ** 2 and a.mesh.normals is not None and a.mesh.uvs is None
        # one control mesh (here three objects of equal content) is subdivided once
        assert a.mesh is b.mesh is g.mesh
        notes = [x for x in d if "subdivided 2 levels" in x.message]
        assert len(notes) == 1 and "192 triangles" in notes[0].message and notes[0].severity == "note"
        assert any(x.code == "dropped" and "uvs" in x.message for x in d)
        # the input scene is unchanged
        assert isinstance(scene.shapes[0], S.SubdivisionSurface)
        assert isinstance(scene.groups["grp"].shapes[0], S.SubdivisionSurface)


def test_pass_keeps_loopsubdiv_for_pbrt_and_luxrender():
    scene = _scene()
    for target in ("pbrt-v3", "pbrt-v4", "luxrender"):
        d = Diagnostics()
        assert subdivide_surfaces(scene, target, d) is scene and not len(d)


def test_pass_writes_the_control_mesh_with_a_warning_when_pbrt_cannot_subdivide():
    p, f = octahedron()
    scene = Scene(shapes=[S.SubdivisionSurface(mesh=S.MeshData(p, np.concatenate([f, f[:1]])), levels=2)])
    d = Diagnostics()
    (shape,) = subdivide_surfaces(scene, "mitsuba-3", d).shapes
    assert isinstance(shape, S.TriangleMesh) and len(shape.mesh.indices) == 9
    (w,) = [x for x in d if x.code == "approximated"]
    assert "unsubdivided" in w.message and "same direction" in w.message and w.severity == "warning"


def test_write_runs_the_pass_and_no_writer_writes_a_control_mesh(tmp_path):
    p, f = cube()
    text = ("LookAt 0 -6 2  0 0 0  0 0 1\nCamera \"perspective\" \"float fov\" [40]\nWorldBegin\n"
            "Shape \"loopsubdiv\" \"integer levels\" [2] \"integer indices\" [" + " ".join(map(str, f.ravel()))
            + "] \"point P\" [" + " ".join(map(str, p.ravel())) + "]\nWorldEnd\n")
    src = tmp_path / "cube.pbrt"
    src.write_text(text)
    scene = sceneport.read(src)
    for target in ("mitsuba-3", "mitsuba-0.6", "luxcore", "tungsten"):
        r = sceneport.write(scene, tmp_path / target, target)
        msgs = [x.message for x in r.diagnostics]
        assert any("subdivided 2 levels as pbrt does: 192 triangles" in m for m in msgs), (target, msgs)
        assert not any("control mesh" in m for m in msgs), (target, msgs)
    r = sceneport.write(scene, tmp_path / "v4", "pbrt-v4")
    assert "loopsubdiv" in Path(r.main_file).read_text()


def test_killeroo_sized_mesh_takes_well_under_a_second():
    """pbrt-v4-scenes' killeroo has 8316 control faces; 3 levels make 532224
    triangles (measured on it: 0.4 s CPU here, with 8 engineers on 2 cores).
    An octahedron subdivided to 8192 faces stands in for it."""
    p, f = octahedron()
    control = sub((p, f), 5)
    big = S.MeshData(control.positions, control.indices)
    t0 = time.process_time()
    out = loop_subdivide(big, 3)
    cpu = time.process_time() - t0
    print(f"{len(big.indices)} faces, 3 levels -> {len(out.indices)} triangles: {cpu:.3f} s CPU")
    assert len(out.indices) == 8192 * 64
    assert cpu < 1.0


def _loopsubdiv_rows():
    rows = [r for r in corpus_entries("pbrt-v3", "pbrt-v4") if "shape:loopsubdiv" in r["features"].split(",")]
    if not rows:
        return [pytest.param(None, marks=pytest.mark.skip(reason="no corpus scene with loopsubdiv (corpus absent?)"))]
    return [pytest.param(r, id=r["path"]) for r in rows]


@pytest.mark.parametrize("row", _loopsubdiv_rows())
def test_corpus_loopsubdiv_scenes_reach_each_target_subdivided(row):
    scene = sceneport.read(entry_path(row))
    controls = [s for s in scene.all_shapes() if isinstance(s, S.SubdivisionSurface)]
    d = Diagnostics()
    t0 = time.process_time()
    out = subdivide_surfaces(scene, "mitsuba-3", d)
    cpu = time.process_time() - t0
    meshes = [s for s in out.all_shapes() if isinstance(s, S.TriangleMesh)]
    for c in controls:
        n = 4 ** c.levels * len(c.mesh.indices)
        assert any(len(m.mesh.indices) == n and m.mesh.normals is not None for m in meshes)
    notes = [x.message for x in d if "as pbrt does" in x.message]
    print(f"{row['path']}: {len(controls)} loopsubdiv shapes, {len(notes)} subdivided, {cpu:.3f} s CPU: {notes}")
    assert 1 <= len(notes) <= len(controls)
    assert not [x for x in d if x.severity != "note"]


# ---------------------------------------------------------------- against pbrt itself (rs_pbrt)

def _bent_patch():
    p, f = half_annulus(4)
    p = p * 0.5
    p[:, 2] = 0.4 * p[:, 0] ** 2  # a cylinder-like bend: not planar
    return p, f


def _nums(a) -> str:
    return " ".join(f"{x:.9g}" for x in np.asarray(a).ravel())


def _loopsubdiv_scene(sampler: str, spp: int = 16) -> str:
    """A cube (closed, valences 4 and 5) lit from above and a bent open
    patch (boundary valences 2 to 5) that emits from the side pbrt's limit
    normals point to, both pbrt-v3 `loopsubdiv` with 3 levels."""
    cp, cf = cube()
    pp, pf = _bent_patch()
    return f"""LookAt 0 -5 2.5  0 0 0.6  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 30 ] "string filename" "out.png"
Sampler "{sampler}" "integer pixelsamples" [ {spp} ]
Integrator "path" "integer maxdepth" [ 3 ] "string lightsamplestrategy" "power"
WorldBegin
AttributeBegin
AreaLightSource "diffuse" "rgb L" [ 3 3 3 ]
Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2 ] "point P" [ -1 -1 4 1 -1 4 1 1 4 -1 1 4 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -5 -5 0 5 -5 0 5 5 0 -5 5 0 ]
AttributeBegin
Translate -0.9 0 0.7
Scale 0.6 0.6 0.6
Material "matte" "rgb Kd" [ 0.7 0.2 0.2 ]
Shape "loopsubdiv" "integer nlevels" [ 3 ] "integer indices" [ {_nums(cf)} ] "point P" [ {_nums(cp)} ]
AttributeEnd
AttributeBegin
Translate 0.9 0 0.6
Rotate -70 1 0 0
AreaLightSource "diffuse" "rgb L" [ 0.8 0.6 0.2 ]
Material "matte" "rgb Kd" [ 0.3 0.3 0.3 ]
Shape "loopsubdiv" "integer nlevels" [ 3 ] "integer indices" [ {_nums(pf)} ] "point P" [ {_nums(pp)} ]
AttributeEnd
WorldEnd
"""


@pytest.mark.render
def test_rs_pbrt_renders_our_triangles_like_its_own_loopsubdiv(tmp_path):
    """rs_pbrt 0.9.12's loopsubdiv gives every vertex a zero normal (its
    shapes/loopsubdiv.rs fills a copy of `p_ring` for the tangents, so S and
    T are 0), and its triangles then shade and emit with their faceted
    winding normals. Its positions and faces are pbrt's. So this compares
    our triangles WITHOUT normals against it; pbrt's normals are checked
    against the vertex-by-vertex reference and the limit-surface tests."""
    from renderers import mean_abs_diff, render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()

    def direct(sampler):
        d = tmp_path / f"direct-{sampler}"
        d.mkdir()
        (d / "scene.pbrt").write_text(_loopsubdiv_scene(sampler))
        return render_rs_pbrt(d / "scene.pbrt", d / "work")

    def converted(name, change):
        d = tmp_path / name
        d.mkdir()
        (d / "source.pbrt").write_text(_loopsubdiv_scene("halton"))
        source = sceneport.read(d / "source.pbrt")
        scene = subdivide_surfaces(source, "mitsuba-3", Diagnostics())
        for shape, orig in zip(scene.shapes, source.shapes):
            if isinstance(orig, S.SubdivisionSurface):
                shape.mesh = change(shape.mesh, orig.mesh)
        out = sceneport.write(scene, d / "out", "pbrt-v3", renderer="rs_pbrt")
        assert "loopsubdiv" not in Path(out.main_file).read_text()
        return render_rs_pbrt(Path(out.main_file), d / "work")

    reference = direct("halton")
    floor = mean_abs_diff(reference, direct("random"))  # rs_pbrt has no seed: two samplers
    err = mean_abs_diff(reference, converted("ours", lambda m, control: m.replace(normals=None)))
    # what the comparison can see: the control mesh instead of the limit surface
    err_control = mean_abs_diff(reference, converted("control", lambda m, control: control))
    err_normals = mean_abs_diff(reference, converted("normals", lambda m, control: m))
    print(f"rs_pbrt loopsubdiv vs loop_subdivide triangles: {err:.5f}, noise floor (halton vs random) "
          f"{floor:.5f}; control mesh {err_control:.5f}; with pbrt's normals {err_normals:.5f}")
    # Same sampler, same surface: only float rounding of the vertices differs
    # (pbrt subdivides in float32), far below the noise. rs_pbrt is
    # deterministic; measured: 0.00059 against a floor of 0.00411, the
    # control mesh 0.00789 (1.9x the floor, 13x our error), our triangles
    # with pbrt's normals 0.0215 (rs_pbrt's own have none, see above).
    assert err < 0.25 * floor
    assert err_control > 1.5 * floor and err_control > 5 * err


@pytest.mark.render
def test_mitsuba3_renders_a_subdivided_emitter_like_pbrt(tmp_path):
    """The same scene converted to Mitsuba 3 against pbrt's rendering of
    pbrt's triangles with pbrt's normals (rs_pbrt renders a trianglemesh
    with N as pbrt does: the patch emits toward N, i.e. toward the camera).
    A wrong normal side shows: the patch then emits away from the camera."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from renderers import mean_abs_diff, mean_rgb, render_rs_pbrt, require_rs_pbrt
    from sceneport.verify.mitsuba import render_mitsuba
    require_rs_pbrt()
    spp = 64

    def pbrt(sampler):
        d = tmp_path / f"pbrt-{sampler}"
        d.mkdir()
        (d / "source.pbrt").write_text(_loopsubdiv_scene(sampler, spp))
        scene = subdivide_surfaces(sceneport.read(d / "source.pbrt"), "mitsuba-3", Diagnostics())
        out = sceneport.write(scene, d / "out", "pbrt-v3", renderer="rs_pbrt")
        return render_rs_pbrt(Path(out.main_file), d / "work")

    def mitsuba(name, flip=False):
        d = tmp_path / name
        d.mkdir()
        (d / "source.pbrt").write_text(_loopsubdiv_scene("halton", spp))
        scene = sceneport.read(d / "source.pbrt")
        if flip:
            scene = subdivide_surfaces(scene, "mitsuba-3", Diagnostics())
            for s in scene.shapes:
                if isinstance(s, S.TriangleMesh) and s.mesh.normals is not None:
                    s.mesh = s.mesh.replace(normals=-s.mesh.normals)
        out = sceneport.write(scene, d / "out", "mitsuba-3")
        return render_mitsuba(out.main_file, None, spp, seed=1).image

    reference = pbrt("halton")
    floor = mean_abs_diff(reference, pbrt("random"))
    ours = mitsuba("mitsuba")
    err = mean_abs_diff(reference, ours)
    err_flipped = mean_abs_diff(reference, mitsuba("flipped", flip=True))
    ratio = mean_rgb(ours) / mean_rgb(reference)
    print(f"Mitsuba 3 vs rs_pbrt (pbrt's triangles and normals): {err:.5f}, rs_pbrt floor {floor:.5f}, "
          f"mean ratio {np.round(ratio, 3)}; normals flipped {err_flipped:.5f}")
    # measured: 0.0036 against a floor of 0.0048 (halton vs random at 64
    # spp; a Mitsuba render is less noisy than either), ratio 1.01-1.012;
    # flipped normals 0.022
    assert err < floor
    assert np.all(np.abs(ratio - 1) < 0.03)
    assert err_flipped > 3 * floor

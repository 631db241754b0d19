"""Tests of sceneport.assets.obj: OBJ files written here, then the corpus.

Expected meshes are built in the tests from the corner triples written into
each file; Mitsuba 3's own OBJ loader and meshio are independent
cross-checks.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from conftest import CORPUS
from sceneport.assets import obj as objmod
from sceneport.assets.obj import read_obj, read_obj_parts
from sceneport.assets.ply import read_ply, write_ply
from sceneport.diagnostics import SceneError


def digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def corners(m, key):
    """Per triangle corner values of array `key`, (m, 3, width)."""
    return m[key][m["indices"]]


def write(tmp_path, name, text, newline="\n"):
    f = tmp_path / name
    f.write_bytes(text.replace("\n", newline).encode())
    return f


QUAD = """\
# a unit square, two forms of faces
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1 4/4/1
"""


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_quad_with_uvs_normals_fan(tmp_path, newline):
    m = read_obj(write(tmp_path, "q.obj", QUAD, newline))
    # fan (v0 v1 v2) (v0 v2 v3) and vertices split by (p, t, n): 4 vertices
    np.testing.assert_array_equal(corners(m, "positions"),
                                  [[[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [0, 1, 0]]])
    # uvs as stored: OBJ's v is up, the canonical convention
    np.testing.assert_array_equal(corners(m, "uvs"), [[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]])
    np.testing.assert_array_equal(m["normals"], np.tile([0, 0, 1], (4, 1)))
    assert m["indices"].dtype == np.int32 and m["face_ids"] is None


def test_every_corner_form_negative_indices_and_splitting(tmp_path):
    text = """\
v 0 0 0
v 1 0 0
v 1 1 0
  v 0 1 0
vt 0.25 0.5
vt 0.75
vn 0 0 1
vn 0 0 -1
f 1 2 3
f\t1/1 2/2 3/1
f 1//1 3//2 4//1
f -4/-2/-1 -3/-1/-2 -2/-2/-1 -1/-1/-1
# a pentagon
f 1 2 3 4 1
"""
    m = read_obj(write(tmp_path, "forms.obj", text))
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    T = np.array([[0.25, 0.5], [0.75, 0]])  # 'vt u' alone: v = 0
    # the corner triples written above (0-based; -1 absent), face by face
    faces = [[(0, -1, -1), (1, -1, -1), (2, -1, -1)],
             [(0, 0, -1), (1, 1, -1), (2, 0, -1)],
             [(0, -1, 0), (2, -1, 1), (3, -1, 0)],
             [(0, 0, 1), (1, 1, 0), (2, 0, 1), (3, 1, 1)],
             [(0, -1, -1), (1, -1, -1), (2, -1, -1), (3, -1, -1), (0, -1, -1)]]
    tri = [(f[0], f[j + 1], f[j + 2]) for f in faces for j in range(len(f) - 2)]
    assert len(m["indices"]) == len(tri) == 1 + 1 + 1 + 2 + 3
    np.testing.assert_array_equal(corners(m, "positions"), [[P[c[0]] for c in t] for t in tri])
    # some faces have no uvs or no normals: those arrays are dropped, not zero-filled
    info = {}
    read_obj(tmp_path / "forms.obj", info)
    assert sorted(info["dropped"]) == ["normals", "uvs"]
    # the faces that have all three: a mesh of only those keeps and splits them
    text2 = text.split("f 1 2 3\n")[0] + "f -4/-2/-1 -3/-1/-2 -2/-2/-1 -1/-1/-1\nf 1/2/2 2/2/2 3/1/1\n"
    m2 = read_obj(write(tmp_path, "forms2.obj", text2))
    faces2 = [[(0, 0, 1), (1, 1, 0), (2, 0, 1), (3, 1, 1)], [(0, 1, 1), (1, 1, 1), (2, 0, 0)]]
    tri2 = [(f[0], f[j + 1], f[j + 2]) for f in faces2 for j in range(len(f) - 2)]
    N = np.array([[0, 0, 1], [0, 0, -1]], float)
    np.testing.assert_array_equal(corners(m2, "positions"), [[P[c[0]] for c in t] for t in tri2])
    np.testing.assert_array_equal(corners(m2, "uvs"), [[T[c[1]] for c in t] for t in tri2])
    np.testing.assert_array_equal(corners(m2, "normals"), [[N[c[2]] for c in t] for t in tri2])
    # one vertex per distinct triple, in order of first use
    used = list(dict.fromkeys(c for t in tri2 for c in t))
    assert len(m2["positions"]) == len(used) == 7
    np.testing.assert_array_equal(m2["positions"], P[[u[0] for u in used]])


def test_cube_with_face_normals_splits_to_24_vertices(tmp_path):
    lines = [f"v {x} {y} {z}" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    lines += ["vn -1 0 0", "vn 1 0 0", "vn 0 -1 0", "vn 0 1 0", "vn 0 0 -1", "vn 0 0 1"]
    quads = [(1, 2, 4, 3, 1), (5, 7, 8, 6, 2), (1, 5, 6, 2, 3), (3, 4, 8, 7, 4), (1, 3, 7, 5, 5), (2, 6, 8, 4, 6)]
    lines += ["f " + " ".join(f"{i}//{q[4]}" for i in q[:4]) for q in quads]
    m = read_obj(write(tmp_path, "cube.obj", "\n".join(lines) + "\n"))
    assert len(m["positions"]) == 24 and len(m["indices"]) == 12
    # every triangle's normal is its face's, and agrees with its winding
    n = corners(m, "normals")
    assert (n == n[:, :1]).all()
    p = corners(m, "positions")
    geo = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.einsum("ij,ij->i", geo, n[:, 0]) > 0).all()


def test_split_with_large_counts(tmp_path):
    """65535 positions, uvs and normals, indexed differently: a (p, t, n) key
    is about 2^48 and must be computed without 32-bit overflow (with 65535 uvs
    and normals, an int32 key (p * 65536 + t + 1) * 65536 + n + 1 loses p)."""
    n = 65535
    tix, nix = np.arange(n) % 97, np.arange(n) % 89  # many positions share a uv and a normal index
    lines = [f"v {i} 0 0" for i in range(n)] + [f"vt {i} 0.5" for i in range(n)]
    lines += [f"vn 0 {i} 1" for i in range(n)]
    lines += ["f " + " ".join(f"{v + 1}/{tix[v] + 1}/{nix[v] + 1}" for v in (a, a + 1, a + 2))
              for a in range(n - 2)]
    m = read_obj(write(tmp_path, "big.obj", "\n".join(lines) + "\n"))
    assert len(m["positions"]) == n
    # each vertex keeps its own position, uv and normal
    own = m["positions"][:, 0].astype(int)
    assert sorted(own) == list(range(n))
    np.testing.assert_array_equal(m["uvs"][:, 0], tix[own])
    np.testing.assert_array_equal(m["normals"][:, 1], nix[own])


def test_materials_groups_and_parts(tmp_path):
    text = """\
mtllib scene.mtl other.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3
o box
usemtl red
f 1 2 3 4
g side top
usemtl blue
f 2 3 4
usemtl red
f 1 3 4
"""
    m = read_obj(write(tmp_path, "g.obj", text))
    assert m["mtllibs"] == ["scene.mtl", "other.mtl"]
    assert m["materials"] == ["red", "blue"] and m["groups"] == ["box", "side"]
    np.testing.assert_array_equal(m["face_materials"], [-1, 0, 0, 1, 0])
    np.testing.assert_array_equal(m["face_groups"], [-1, 0, 0, 1, 1])
    parts = read_obj_parts(tmp_path / "g.obj")
    assert [(a, b, len(d["indices"])) for a, b, d in parts] == [
        (None, None, 1), ("red", "box", 2), ("blue", "side", 1), ("red", "side", 1)]
    # each part holds only the vertices it uses, and the same triangles
    mat, grp, d = parts[2]
    np.testing.assert_array_equal(d["positions"][d["indices"]], [[[1, 0, 0], [1, 1, 0], [0, 1, 0]]])
    assert len(d["positions"]) == 3


def test_unused_statements_are_reported(tmp_path):
    text = """\
v 0 0 0 1
v 1 0 0 1 0.5 0.5 0.5
v 1 1 0
vp 0.5
vt 0 0 0
vt 1 0 0
vt 1 1 0
s 1
l 1 2
p 3
f 1/1 2/2 3/3
f 1 2
s off
"""
    info = {}
    m = read_obj(write(tmp_path, "u.obj", text), info)
    assert len(m["indices"]) == 1
    assert info["unused"] == {"v w / vertex colours": 2, "vp": 1, "vt w": 3, "s": 2, "l": 1, "p": 1}
    assert info["skipped_faces"] == 1 and info["dropped"] == []


def test_small_blocks_give_the_same_mesh(tmp_path, monkeypatch):
    """Blocks are cut at newlines; relative indices, groups and materials
    carry over from block to block."""
    rng = np.random.default_rng(1)
    k = 30
    pos = rng.random((k * 4, 3))
    lines = []
    for q in range(k):
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in pos[4 * q:4 * q + 4]]
        lines += [f"vt {q / k:.4f} 0.5", "vn 0 0 1"]
        if q % 7 == 0:
            lines += [f"usemtl m{q % 3}", f"g grp{q}"]
        lines.append("f -4/-1/-1 -3/-1/-1 -2/-1/-1 -1/-1/-1")
    f = write(tmp_path, "blocks.obj", "\n".join(lines) + "\n")
    whole = read_obj(f)
    monkeypatch.setattr(objmod, "_BLOCK", 64)
    small = read_obj(f)
    for key in ("positions", "indices", "normals", "uvs", "face_materials", "face_groups"):
        np.testing.assert_array_equal(small[key], whole[key], err_msg=key)
    assert small["groups"] == whole["groups"] and small["materials"] == whole["materials"]
    np.testing.assert_allclose(corners(whole, "positions")[0::2, 0], pos[0::4], atol=1e-6)


def reference_read(lines):
    """A plain Python reader of the OBJ subset written by `random_obj`: fan
    triangulation, relative indices resolved against the elements defined
    so far, uvs or normals left out when some face lacks them, and one
    vertex per distinct (p, t, n) triple in order of first use."""
    P, T, N, faces = [], [], [], []
    for line in lines:
        kw, *rest = line.split()
        if kw in ("v", "vt", "vn"):
            {"v": P, "vt": T, "vn": N}[kw].append([float(x) for x in rest])
        elif kw == "f":
            face = []
            for c in rest:
                parts = (c.split("/") + ["", ""])[:3]
                idx = []
                for s, defined in zip(parts, (len(P), len(T), len(N))):
                    i = int(s) if s else None
                    idx.append(-1 if i is None else (i - 1 if i > 0 else defined + i))
                face.append(tuple(idx))
            faces.append(face)
    tri = [(f[0], f[j + 1], f[j + 2]) for f in faces for j in range(len(f) - 2)]
    flat = [c for t in tri for c in t]
    keep_t = all(c[1] >= 0 for c in flat)
    keep_n = all(c[2] >= 0 for c in flat)
    triples = [(c[0], c[1] if keep_t else -1, c[2] if keep_n else -1) for c in flat]
    number = {}
    for c in triples:
        number.setdefault(c, len(number))
    order = list(number)
    return {"positions": np.array([P[c[0]] for c in order]).reshape(-1, 3),
            "uvs": np.array([T[c[1]] for c in order]) if keep_t else None,
            "normals": np.array([N[c[2]] for c in order]) if keep_n else None,
            "indices": np.array([number[c] for c in triples]).reshape(-1, 3)}


def random_obj(rng, n_faces=400, aligned_head=0, some_without_uvs=False):
    """Lines of a random OBJ file: vertex data interleaved with faces of 3 to
    6 corners in the form p/t/n, a quarter of them with relative indices.
    The first `aligned_head` faces use the same index for p, t and n (a file
    that starts like an aligned one and turns out to need splitting)."""
    lines = []
    nv = nt = nn = 0
    for k in range(n_faces):
        while nv < 8 or rng.random() < 0.4:
            lines.append("v %.5f %.5f %.5f" % tuple(rng.random(3)))
            lines.append("vt %.5f %.5f" % tuple(rng.random(2)))
            lines.append("vn %.5f %.5f %.5f" % tuple(rng.normal(size=3)))
            nv, nt, nn = nv + 1, nt + 1, nn + 1
            if rng.random() < 0.3:  # extra uvs and normals: the counts differ
                lines.append("vt %.5f %.5f" % tuple(rng.random(2)))
                nt += 1
        c = int(rng.integers(3, 7))
        p = rng.integers(0, nv, c)
        if k < aligned_head:
            t = n = p
        else:
            t, n = rng.integers(0, min(nt, 12), c), rng.integers(0, nn, c)
        rel = rng.random() < 0.25

        def ix(i, count):
            return str(i - count if rel else i + 1)

        if some_without_uvs and k % 500 == 499:  # after some blocks with uvs
            corners = [f"{ix(a, nv)}//{ix(d, nn)}" for a, d in zip(p, n)]
        else:
            corners = [f"{ix(a, nv)}/{ix(b, nt)}/{ix(d, nn)}" for a, b, d in zip(p, t, n)]
        lines.append("f " + " ".join(corners))
    return lines


@pytest.mark.parametrize("block", [None, 2000])
@pytest.mark.parametrize("case", ["split", "aligned_head", "some_without_uvs"])
def test_reindexing_matches_a_reference_reader(tmp_path, monkeypatch, case, block):
    """The block-by-block re-indexing gives the vertex order (first use) and
    the indices of a plain reference reader, also when blocks are small (the
    hash table then grows several times and an aligned start is re-indexed
    when a later block splits) and when some faces lack uvs (they are then
    dropped after being used as keys)."""
    rng = np.random.default_rng({"split": 1, "aligned_head": 2, "some_without_uvs": 3}[case])
    lines = random_obj(rng, n_faces=3000, aligned_head=1500 if case == "aligned_head" else 0,
                       some_without_uvs=case == "some_without_uvs")
    f = write(tmp_path, "random.obj", "\n".join(lines) + "\n")
    if block:
        monkeypatch.setattr(objmod, "_BLOCK", block)
    info = {}
    m = read_obj(f, info)
    ref = reference_read(lines)
    assert info["dropped"] == (["uvs"] if case == "some_without_uvs" else [])
    assert m["indices"].dtype == np.int32
    np.testing.assert_array_equal(m["indices"], ref["indices"])
    for key in ("positions", "uvs", "normals"):
        if ref[key] is None:
            assert m[key] is None, key
        else:
            np.testing.assert_array_equal(m[key], ref[key], err_msg=key)


@pytest.mark.parametrize("spread", [50, 2**20, 2**31 - 2])
def test_first_use_of_triples_spread_over_the_int32_range(spread):
    """A block's triples are numbered in order of first use whatever range
    their indices span (a file of millions of uvs and normals, used in a
    scattered order: the three columns then do not fit one int64 key as
    they are, and are ranked first)."""
    rng = np.random.default_rng(spread % 1000)
    pool = rng.integers(-1, spread, (300, 3)).astype(np.int32)
    keys = pool[rng.integers(0, len(pool), 5000)]
    first, rank = objmod._first_use(keys)
    number = {}
    for row in map(tuple, keys.tolist()):
        number.setdefault(row, len(number))
    np.testing.assert_array_equal(keys[first], np.array(list(number), np.int32).reshape(-1, 3))
    np.testing.assert_array_equal(rank, [number[r] for r in map(tuple, keys.tolist())])


def test_split_mesh_peak_memory_is_bounded(tmp_path, monkeypatch):
    """A mesh whose corners need re-indexing is read with a heap peak of at
    most twice its result arrays plus a per-block allowance (8 blocks of
    text): the corner triples of the whole file are never held, nor sorted
    with their int64 temporaries (the reader before this bound peaked at
    about 200 bytes a triangle above its result, 4 GB for 10M triangles).
    numpy reports its buffers to tracemalloc."""
    import tracemalloc

    rng = np.random.default_rng(7)
    k = 390  # k x k grid: about 300 000 triangles
    g = np.arange(k * k).reshape(k, k)
    quads = np.stack([g[:-1, :-1], g[:-1, 1:], g[1:, 1:], g[1:, :-1]], -1).reshape(-1, 4)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], 1).reshape(-1, 3)
    normal_of = rng.permutation(k * k)  # normals listed in another order: every corner differs
    pos = rng.random((k * k, 3))
    corners_ = np.stack([tri, tri, normal_of[tri]], 2).reshape(-1, 9) + 1
    with open(tmp_path / "split.obj", "w") as f:
        f.write("".join("v %.5f %.5f %.5f\n" % tuple(r) for r in pos.tolist()))
        f.write("".join("vt %.5f %.5f\n" % tuple(r) for r in pos[:, :2].tolist()))
        f.write("".join("vn %.5f %.5f %.5f\n" % tuple(r) for r in pos[np.argsort(normal_of)].tolist()))
        f.write("".join("f %d/%d/%d %d/%d/%d %d/%d/%d\n" % tuple(r) for r in corners_.tolist()))
    block = 1 << 20
    monkeypatch.setattr(objmod, "_BLOCK", block)
    tracemalloc.start()
    try:
        m = read_obj(tmp_path / "split.obj")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    result = sum(a.nbytes for a in m.values() if isinstance(a, np.ndarray))
    assert len(m["positions"]) == k * k and len(m["indices"]) == len(tri)
    np.testing.assert_allclose(corners(m, "normals")[:, 0], pos[np.argsort(normal_of)][normal_of[tri[:, 0]]],
                               atol=1e-5)
    assert peak <= 2 * result + 8 * block, (peak / 1e6, result / 1e6)


def _ply_round_trip(m, path):
    """read -> write_ply -> read_ply keeps the counts and the exact values."""
    write_ply(path, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], double=True)
    p = read_ply(path)
    for k in ("positions", "indices", "normals", "uvs"):
        if m[k] is None:
            assert p[k] is None, k
        else:
            assert p[k].shape == m[k].shape, k
            assert digest(p[k].astype(m[k].dtype)) == digest(m[k]), k
    # and as float32, what pbrt and Mitsuba are given by default
    write_ply(path.with_suffix(".f32.ply"), m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"])
    q = read_ply(path.with_suffix(".f32.ply"))
    assert digest(q["positions"]) == digest(m["positions"].astype(np.float32))


def test_to_ply_counts_and_checksums(tmp_path):
    _ply_round_trip(read_obj(write(tmp_path, "q.obj", QUAD)), tmp_path / "q.ply")


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize("text, message, line, col", [
    ("v 0 0 0\nv 1 0 x\n", "bad vertex: 'x' is not a number", 2, 7),
    ("v 0 0 0\nv 1 0\n", "bad vertex: 2 values, expected 3", 2, 1),
    ("v 0 0 0\nvn 0 0 1 1\n", "bad normal: more than 3 values", 2, 1),
    ("v 0 0 0\nf 1 1 a\n", "bad face index: 'a' is not a number", 2, 7),
    ("v 0 0 0\nf 1 1 1.5\n", "bad face index: '1.5' is not a number", 2, 7),
    ("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 0\n", "bad vertex index 0", 4, 1),
    ("v 0 0 0\nv 0 0 0\nf 1 2 3\n", "bad vertex index 3: the file defines 2 vertices", 3, 1),
    ("v 0 0 0\nf 1 -1 -2\nv 0 0 0\n", "bad vertex index -2: refers before the first vertex", 2, 1),
    ("v 0 0 0\nvt 0 0\nf 1/1 1/2 1/1\n", "bad texture coordinate index 2: the file defines 1 texture", 3, 1),
    ("v 0 0 0\nvn 0 0 1\nf 1//1 1/1/1 1//1\n", "corners have different forms", 3, 1),
])
def test_errors_name_file_line_and_column(tmp_path, text, message, line, col):
    f = write(tmp_path, "bad.obj", text)
    with pytest.raises(SceneError) as e:
        read_obj(f)
    assert message in e.value.message
    assert (e.value.loc.file, e.value.loc.line, e.value.loc.col) == (str(f), line, col)
    assert str(e.value).startswith(f"{f}:{line}:{col}: error: ")


@pytest.mark.parametrize("text", ["v 0 0 0\nf\n", "v 0 0 0\nf\nf 1 1\n", "v 0 0 0\nvt 0 0\nf 1/1\n"])
def test_faces_of_fewer_than_three_corners_are_skipped(tmp_path, text):
    info = {}
    m = read_obj(write(tmp_path, "short.obj", text), info)
    assert m["indices"].shape == (0, 3) and len(m["positions"]) == 1
    assert info["skipped_faces"] == text.count("f")


def test_index_out_of_range_in_a_later_block(tmp_path, monkeypatch):
    """Indices are checked once the whole file is read (a face may use a
    vertex defined after it); the error names the first bad corner's line
    even when its block was read long before."""
    lines = [f"v {i} 0 0" for i in range(200)] + ["vn 0 0 1"]
    lines += [f"f {i + 1}//1 {i + 2}//1 {i + 3}//1" for i in range(150)]
    lines += ["f 1//1 2//1 202//1", "f 1//1 2//1 3//2", "f 1//1 2//1 201//1", "v 0 0 0"]
    f = write(tmp_path, "late.obj", "\n".join(lines) + "\n")
    monkeypatch.setattr(objmod, "_BLOCK", 256)
    with pytest.raises(SceneError) as e:
        read_obj(f)
    # vertices are checked before normals; 201 is defined by the last line
    assert "bad vertex index 202: the file defines 201 vertices" in e.value.message
    assert e.value.loc.line == 352
    lines[351] = "f 1//1 2//1 3//1"
    f = write(tmp_path, "late.obj", "\n".join(lines) + "\n")
    with pytest.raises(SceneError) as e:
        read_obj(f)
    assert "bad normal index 2: the file defines 1 normal " in e.value.message
    assert e.value.loc.line == 353


def test_missing_and_empty_file(tmp_path):
    with pytest.raises(SceneError, match="OBJ file not found") as e:
        read_obj(tmp_path / "nope.obj")
    assert e.value.code == "missing-file"
    m = read_obj(write(tmp_path, "empty.obj", ""))
    assert m["positions"].shape == (0, 3) and m["indices"].shape == (0, 3)


# -------------------------------------------------------- cross-checks


def mitsuba_obj(path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    p = mi.traverse(mi.load_dict({"type": "obj", "filename": str(path)}))
    keys = set(p.keys())
    out = {"positions": np.array(p["vertex_positions"]).reshape(-1, 3),
           "indices": np.array(p["faces"]).reshape(-1, 3)}
    tc = np.array(p["vertex_texcoords"]) if "vertex_texcoords" in keys else np.zeros(0)
    out["uvs"] = tc.reshape(-1, 2) if tc.size else None
    out["normals"] = np.array(p["vertex_normals"]).reshape(-1, 3) if "vertex_normals" in keys else None
    return out


def check_against_mitsuba(f, m):
    """Mitsuba 3 sees the same triangles: corner positions, uvs (it flips v on
    load: flip_tex_coords) and normals (it normalises them), triangle by triangle."""
    ref = mitsuba_obj(f)
    assert len(ref["indices"]) == len(m["indices"]), f
    np.testing.assert_allclose(corners(ref, "positions"), corners(m, "positions"), atol=1e-6, err_msg=str(f))
    if m["uvs"] is not None:
        u = corners(m, "uvs")
        r = corners(ref, "uvs")
        np.testing.assert_allclose(r[..., 0], u[..., 0], atol=1e-6, err_msg=str(f))
        np.testing.assert_allclose(r[..., 1], 1 - u[..., 1], atol=1e-6, err_msg=str(f))
    if m["normals"] is not None:
        n = corners(m, "normals")
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        np.testing.assert_allclose(corners(ref, "normals"), n, atol=1e-5, err_msg=str(f))


def test_against_mitsuba_on_generated_files(tmp_path):
    check_against_mitsuba(tmp_path / "q.obj", read_obj(write(tmp_path, "q.obj", QUAD)))
    rng = np.random.default_rng(4)
    lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in rng.random((40, 3))]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in rng.random((25, 2))]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in rng.normal(size=(10, 3))]
    for _ in range(60):
        c = rng.integers(3, 6)
        p, t, n = rng.integers(1, 41, c), rng.integers(1, 26, c), rng.integers(1, 11, c)
        lines.append("f " + " ".join(f"{a}/{b}/{d}" for a, b, d in zip(p, t, n)))
    f = write(tmp_path, "r.obj", "\n".join(lines) + "\n")
    check_against_mitsuba(f, read_obj(f))


def _corpus_objs():
    return sorted(CORPUS.rglob("*.obj")) if CORPUS.is_dir() else []


def test_corpus_against_mitsuba_and_to_ply(tmp_path):
    files = _corpus_objs()
    if not files:
        pytest.skip(f"no OBJ files: the corpus folder {CORPUS} is absent or has none")
    for i, f in enumerate(files):
        m = read_obj(f)
        check_against_mitsuba(f, m)
        _ply_round_trip(m, tmp_path / f"{i}.ply")


def test_corpus_against_meshio():
    meshio = pytest.importorskip("meshio", reason="meshio is not installed")
    files = _corpus_objs()
    if not files:
        pytest.skip(f"no OBJ files: the corpus folder {CORPUS} is absent or has none")
    checked = 0
    for f in files:
        m = read_obj(f)
        if m["uvs"] is not None or m["normals"] is not None:
            continue  # meshio does not split vertices by uv/normal: compare position-only meshes
        ref = meshio.read(f)
        if any(c.type != "triangle" for c in ref.cells) or not ref.cells:
            continue  # meshio keeps quads as quads
        tris = np.concatenate([c.data for c in ref.cells])
        np.testing.assert_array_equal(m["positions"], ref.points, err_msg=str(f))
        np.testing.assert_array_equal(m["indices"], tris, err_msg=str(f))
        checked += 1
    assert checked > 0

"""Tests of sceneport.assets.ply: every file is generated here, byte by byte."""

from __future__ import annotations

import gzip
import os
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from sceneport.assets.ply import read_ply, read_ply_header, write_ply
from sceneport.diagnostics import SceneError

# as in conftest.py: ../shared/corpus next to the checkout, or $SCENEPORT_CORPUS
CORPUS = Path(os.environ.get("SCENEPORT_CORPUS", Path(__file__).resolve().parents[2] / "shared" / "corpus"))

_STRUCT = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
           "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
           "float": "f", "float32": "f", "double": "d", "float64": "d"}
_FMT = {"ascii": "ascii", "le": "binary_little_endian", "be": "binary_big_endian"}


# ------------------------------------------------------------------ writers


def ply_bytes(fmt: str, elements, comments=(), obj_info=(), nl="\n") -> bytes:
    """A PLY file. `elements`: [(name, props, rows)], props [(name, type)] or
    [(name, (count type, item type))] for lists, rows [tuple of values]."""
    head = ["ply", f"format {_FMT[fmt]} 1.0"]
    head += [f"comment {c}" for c in comments] + [f"obj_info {c}" for c in obj_info]
    for name, props, rows in elements:
        head.append(f"element {name} {len(rows)}")
        for pname, t in props:
            head.append(f"property list {t[0]} {t[1]} {pname}" if isinstance(t, tuple)
                        else f"property {t} {pname}")
    head.append("end_header")
    out = bytearray((nl.join(head) + nl).encode())
    for _, props, rows in elements:
        for row in rows:
            if fmt == "ascii":
                toks = []
                for (pname, t), v in zip(props, row):
                    vals = [len(v), *v] if isinstance(t, tuple) else [v]
                    toks += [repr(float(x)) if isinstance(x, (float, np.floating)) else str(int(x))
                             for x in vals]
                out += (" ".join(toks) + nl).encode()
            else:
                e = "<" if fmt == "le" else ">"
                for (pname, t), v in zip(props, row):
                    if isinstance(t, tuple):
                        out += struct.pack(e + _STRUCT[t[0]], len(v))
                        out += struct.pack(e + _STRUCT[t[1]] * len(v), *v)
                    else:
                        out += struct.pack(e + _STRUCT[t], v)
    return bytes(out)


def write(path: Path, data: bytes, gz: bool = False) -> str:
    path.write_bytes(gzip.compress(data, mtime=0) if gz else data)
    return str(path)


def fan(polys):
    return [(p[0], p[k + 1], p[k + 2]) for p in polys for k in range(len(p) - 2)]


def f32(a):
    return np.asarray(a, np.float32)


def mixed_binary(counts, flat, endian="<", count_type="u1", index_type="i4", fid=None):
    """Face records [count][indices...][fid] built with numpy (for big files)."""
    counts = np.asarray(counts, np.int64)
    cs, isz = np.dtype(count_type).itemsize, np.dtype(index_type).itemsize
    fs = 4 if fid is not None else 0
    rec = cs + isz * counts + fs
    starts = np.cumsum(rec) - rec
    buf = np.zeros(int(rec.sum()), np.uint8)
    cb = counts.astype(np.dtype(count_type).newbyteorder(endian)).view(np.uint8).reshape(-1, cs)
    buf[starts[:, None] + np.arange(cs)] = cb
    first = np.cumsum(counts) - counts
    item_off = np.repeat(starts + cs, counts) + (np.arange(len(flat)) - np.repeat(first, counts)) * isz
    ib = np.asarray(flat).astype(np.dtype(index_type).newbyteorder(endian)).view(np.uint8).reshape(-1, isz)
    buf[item_off[:, None] + np.arange(isz)] = ib
    if fid is not None:
        fb = np.asarray(fid).astype(np.dtype("i4").newbyteorder(endian)).view(np.uint8).reshape(-1, 4)
        buf[(starts + rec - 4)[:, None] + np.arange(4)] = fb
    return buf.tobytes()


def expected_fan(counts, flat):
    counts = np.asarray(counts)
    ntri = np.maximum(counts - 2, 0)
    face = np.repeat(np.arange(len(counts)), ntri)
    first = (np.cumsum(counts) - counts)[face]
    k = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    return np.stack([flat[first], flat[first + k + 1], flat[first + k + 2]], axis=1), face


# -------------------------------------------------------------- small files

POS = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0), (0.5, 0.5, 1.0),
       (0.1, 0.2, 0.3)]
NRM = [(0.0, 0.0, 1.0)] * 5 + [(0.6, 0.0, 0.8)]
UV = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5), (0.25, 0.75)]


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
def test_triangles_with_normals_uvs_face_ids(tmp_path, fmt):
    tris = [(0, 1, 2), (0, 2, 3), (1, 4, 2), (5, 4, 3)]
    vprops = [("x", "float"), ("y", "float"), ("z", "float"), ("nx", "float"), ("ny", "float"),
              ("nz", "float"), ("u", "float"), ("v", "float")]
    vrows = [(*p, *n, *t) for p, n, t in zip(POS, NRM, UV)]
    frows = [(t, i * 10) for i, t in enumerate(tris)]
    f = write(tmp_path / f"t_{fmt}.ply", ply_bytes(fmt, [
        ("vertex", vprops, vrows),
        ("face", [("vertex_indices", ("uchar", "int")), ("face_indices", "int")], frows)]))
    info = {}
    m = read_ply(f, info)
    assert m["positions"].dtype == np.float32 and m["positions"].shape == (6, 3)
    np.testing.assert_array_equal(m["positions"], f32(POS))
    np.testing.assert_array_equal(m["normals"], f32(NRM))
    np.testing.assert_array_equal(m["uvs"], f32(UV))
    assert m["indices"].dtype == np.int32
    np.testing.assert_array_equal(m["indices"], tris)
    np.testing.assert_array_equal(m["face_ids"], [0, 10, 20, 30])
    assert info["unused"] == [] and info["skipped_faces"] == 0
    assert info["format"] == _FMT[fmt]


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
def test_quads_fan_triangulated(tmp_path, fmt):
    quads = [(0, 1, 2, 3), (3, 2, 4, 5)]
    f = write(tmp_path / "q.ply", ply_bytes(fmt, [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
        ("face", [("vertex_indices", ("uchar", "uint")), ("face_indices", "int")],
         [(q, 7 + i) for i, q in enumerate(quads)])]))
    m = read_ply(f)
    np.testing.assert_array_equal(m["indices"], [(0, 1, 2), (0, 2, 3), (3, 2, 4), (3, 4, 5)])
    np.testing.assert_array_equal(m["face_ids"], [7, 7, 8, 8])
    assert m["normals"] is None and m["uvs"] is None


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
def test_mixed_polygons_and_degenerate_faces(tmp_path, fmt):
    polys = [(0, 1, 2), (0, 1, 2, 3), (1, 2), (4, 3, 2, 1, 0), (5, 4, 3), (), (2, 3, 4, 5)]
    f = write(tmp_path / "m.ply", ply_bytes(fmt, [
        ("vertex", [("x", "double"), ("y", "double"), ("z", "double")], POS),
        ("face", [("vertex_indices", ("uchar", "int")), ("face_indices", "int")],
         [(p, 100 + i) for i, p in enumerate(polys)])]))
    info = {}
    m = read_ply(f, info)
    assert m["positions"].dtype == np.float64
    np.testing.assert_array_equal(m["positions"], POS)
    np.testing.assert_array_equal(m["indices"], fan(polys))
    np.testing.assert_array_equal(m["face_ids"], [100 + i for i, p in enumerate(polys)
                                                  for _ in range(len(p) - 2)])
    assert info["skipped_faces"] == 2


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
@pytest.mark.parametrize("ctype,itype", [("uchar", "int"), ("char", "uint"), ("ushort", "ushort"),
                                         ("int", "short"), ("uint8", "int32"), ("uint", "uchar"),
                                         ("int16", "uint16")])
def test_count_and_index_types(tmp_path, fmt, ctype, itype):
    polys = [(0, 1, 2), (2, 3, 4, 5), (5, 4, 3)]
    f = write(tmp_path / "c.ply", ply_bytes(fmt, [
        ("vertex", [("x", "float32"), ("y", "float32"), ("z", "float32")], POS),
        ("face", [("vertex_indices", (ctype, itype))], [(p,) for p in polys])]))
    m = read_ply(f)
    np.testing.assert_array_equal(m["indices"], fan(polys))
    assert m["indices"].dtype == np.int32 and m["face_ids"] is None


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
def test_extra_elements_and_properties_are_skipped(tmp_path, fmt):
    polys = [(0, 1, 2), (0, 2, 3, 4), (4, 5, 0)]
    vprops = [("red", "uchar"), ("x", "float"), ("tags", ("uchar", "short")), ("y", "float"),
              ("confidence", "double"), ("z", "float"), ("s", "float"), ("t", "float")]
    vrows = [(10 * i, p[0], list(range(i % 3)), p[1], 0.5, p[2], t[0], t[1])
             for i, (p, t) in enumerate(zip(POS, UV))]
    frows = [(i % 2, p, [0.5] * (2 * len(p)), 3 + i) for i, p in enumerate(polys)]
    f = write(tmp_path / "e.ply", ply_bytes(fmt, [
        ("material", [("name", ("uchar", "uchar")), ("ior", "float")], [([65, 66], 1.5), ([], 1.0)]),
        ("vertex", vprops, vrows),
        ("edge", [("vertex1", "int"), ("vertex2", "int")], [(0, 1), (1, 2), (2, 3)]),
        ("face", [("flags", "uchar"), ("vertex_indices", ("uchar", "int")),
                  ("texcoord", ("uchar", "float")), ("face_indices", "int")], frows),
        ("trailer", [("data", ("uint", "double"))], [([1.0, 2.0, 3.0],)]),
    ], comments=["made by test_ply", "end_header is not here"], obj_info=["x 1"]))
    info = {}
    m = read_ply(f, info)
    np.testing.assert_array_equal(m["positions"], f32(POS))
    np.testing.assert_array_equal(m["uvs"], f32(UV))
    np.testing.assert_array_equal(m["indices"], fan(polys))
    np.testing.assert_array_equal(m["face_ids"], [3, 4, 4, 5])
    assert info["unused"] == ["vertex.red", "vertex.tags", "vertex.confidence", "face.flags",
                              "face.texcoord", "material", "edge", "trailer"]
    assert info["comments"] == ["made by test_ply", "end_header is not here"]
    assert info["obj_info"] == ["x 1"]


@pytest.mark.parametrize("names", [("u", "v"), ("s", "t"), ("texture_u", "texture_v"),
                                   ("texture_s", "texture_t")])
def test_uv_names(tmp_path, names):
    props = [("x", "float"), ("y", "float"), ("z", "float"), (names[0], "float"), (names[1], "float")]
    f = write(tmp_path / "uv.ply", ply_bytes("le", [
        ("vertex", props, [(*p, *t) for p, t in zip(POS, UV)]),
        ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),)])]))
    np.testing.assert_array_equal(read_ply(f)["uvs"], f32(UV))


@pytest.mark.parametrize("fmt", ["ascii", "le", "be"])
def test_gzip(tmp_path, fmt):
    polys = [(0, 1, 2, 3), (1, 4, 2)]
    data = ply_bytes(fmt, [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                           ("face", [("vertex_indices", ("uchar", "int"))], [(p,) for p in polys])])
    f = write(tmp_path / "g.ply.gz", data, gz=True)
    m = read_ply(f)
    np.testing.assert_array_equal(m["positions"], f32(POS))
    np.testing.assert_array_equal(m["indices"], fan(polys))
    assert read_ply_header(f)["elements"][1]["count"] == 2


def test_gzip_members_and_padding(tmp_path):
    """A .ply.gz made of several gzip members with zero padding after them
    (what `cat a.gz b.gz` and some tools write) reads as the whole file: the
    size in the last trailer is only that member's, so the buffer grows."""
    polys = [(0, 1, 2, 3), (1, 4, 2)] * 3000
    data = ply_bytes("le", [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                            ("face", [("vertex_indices", ("uchar", "int"))], [(p,) for p in polys])])
    cut = [0, 100, len(data) - 50, len(data)]
    gz = b"".join(gzip.compress(data[a:b], mtime=0) for a, b in zip(cut, cut[1:])) + bytes(7)
    f = tmp_path / "members.ply.gz"
    f.write_bytes(gz)
    m = read_ply(f)
    np.testing.assert_array_equal(m["positions"], f32(POS))
    np.testing.assert_array_equal(m["indices"], fan(polys))
    assert "corrupt gzip data" in _error(tmp_path, gz[:-7] + b"garbage", "junk.ply", gz=False)


def test_crlf_ascii_and_header(tmp_path):
    data = ply_bytes("ascii", [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                               ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2, 3),)])],
                     nl="\r\n")
    m = read_ply(write(tmp_path / "crlf.ply", data))
    np.testing.assert_array_equal(m["indices"], [(0, 1, 2), (0, 2, 3)])


def test_ascii_records_not_one_per_line(tmp_path):
    # legal PLY: ASCII values are separated by any white space
    body = "0 0 0 1 0 0\n1 1 0\n0 1\n0\n4 0 1 2 3 3\n3 0 2 3 1\n2 3\n"
    head = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n")
    m = read_ply(write(tmp_path / "lines.ply", (head + body).encode()))
    np.testing.assert_array_equal(m["indices"], [(0, 1, 2), (0, 2, 3), (3, 0, 2), (1, 2, 3)])


def test_face_element_first_and_vertex_index_name(tmp_path):
    f = write(tmp_path / "fv.ply", ply_bytes("le", [
        ("face", [("vertex_index", ("uchar", "int"))], [((0, 1, 2, 3),), ((1, 2, 3),)]),
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS)]))
    m = read_ply(Path(f))
    np.testing.assert_array_equal(m["positions"], f32(POS))
    np.testing.assert_array_equal(m["indices"], [(0, 1, 2), (0, 2, 3), (1, 2, 3)])


def test_results_do_not_alias_the_file(tmp_path):
    # plain files are memory-mapped: what read_ply returns must be copies
    rng = np.random.default_rng(0)
    pos = rng.random((50, 3)).astype(np.float32)
    idx = rng.integers(0, 50, (40, 3))
    f = str(tmp_path / "alias.ply")
    write_ply(f, pos, idx, normals=pos, uvs=pos[:, :2], face_ids=np.arange(40))
    m = read_ply(f)
    with open(f, "r+b") as fh:
        fh.write(bytes(os.path.getsize(f)))
    np.testing.assert_array_equal(m["positions"], pos)
    np.testing.assert_array_equal(m["normals"], pos)
    np.testing.assert_array_equal(m["uvs"], pos[:, :2])
    np.testing.assert_array_equal(m["indices"], idx)
    np.testing.assert_array_equal(m["face_ids"], np.arange(40))
    assert all(a.flags.writeable and a.flags.c_contiguous for a in m.values())


def test_empty_and_point_cloud(tmp_path):
    f = write(tmp_path / "empty.ply", ply_bytes("le", [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], []),
        ("face", [("vertex_indices", ("uchar", "int"))], [])]))
    m = read_ply(f)
    assert m["positions"].shape == (0, 3) and m["indices"].shape == (0, 3)
    f = write(tmp_path / "points.ply", ply_bytes("ascii", [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS)]))
    m = read_ply(f)
    assert m["positions"].shape == (6, 3) and m["indices"].shape == (0, 3)


def test_header(tmp_path):
    f = write(tmp_path / "h.ply", ply_bytes("be", [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
        ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),)])], comments=["hello"]))
    h = read_ply_header(f)
    assert h["format"] == "binary_big_endian" and h["version"] == "1.0"
    assert h["comments"] == ["hello"]
    assert [(e["name"], e["count"]) for e in h["elements"]] == [("vertex", 6), ("face", 1)]
    assert h["elements"][1]["properties"] == [
        {"name": "vertex_indices", "type": "int", "list": True, "count_type": "uchar"}]


# ------------------------------------------------------------- random files


@pytest.mark.parametrize("seed", range(12))
def test_random_layouts(tmp_path, seed):
    rng = np.random.default_rng(seed)
    fmt = ["ascii", "le", "be"][seed % 3]
    nv, nf = int(rng.integers(1, 60)), int(rng.integers(0, 80))
    ftype = str(rng.choice(["float", "double"]))
    pos = rng.normal(size=(nv, 3)).astype(np.float32 if ftype == "float" else np.float64)
    sizes = rng.integers(0, 8, nf) if seed % 2 else np.full(nf, int(rng.integers(3, 6)))
    polys = [tuple(int(v) for v in rng.integers(0, nv, s)) for s in sizes]
    junk = lambda: [int(v) for v in rng.integers(0, 100, int(rng.integers(0, 4)))]  # noqa: E731
    vprops = [("a", "short"), ("x", ftype), ("l", ("uchar", "uint")), ("y", ftype), ("z", ftype)]
    vrows = [(-i, *p[:1], junk(), *p[1:]) for i, p in enumerate(pos.tolist())]
    fprops = [("l1", ("ushort", "uchar")), ("vertex_indices", (str(rng.choice(["uchar", "int", "uint"])),
                                                               str(rng.choice(["int", "uint"])))),
              ("face_indices", "int"), ("w", "double")]
    frows = [(junk(), p, i * 3 - 7, 0.25) for i, p in enumerate(polys)]
    elements = [("vertex", vprops, vrows), ("face", fprops, frows)]
    if seed % 4 == 1:
        elements.insert(0, ("pre", [("q", ("uchar", "int")), ("r", "char")], [(junk(), -1)] * 5))
    f = write(tmp_path / "r.ply", ply_bytes(fmt, elements), gz=seed % 5 == 0)
    m = read_ply(f)
    np.testing.assert_array_equal(m["positions"], pos)
    assert m["positions"].dtype == pos.dtype
    np.testing.assert_array_equal(m["indices"].reshape(-1, 3), np.array(fan(polys), int).reshape(-1, 3))
    np.testing.assert_array_equal(m["face_ids"], [i * 3 - 7 for i, p in enumerate(polys)
                                                  for _ in range(len(p) - 2)])


@pytest.mark.parametrize("endian", ["<", ">"])
@pytest.mark.parametrize("sizes", [(3, 4), (3, 4, 5, 6, 7, 8), (3, 3, 3, 3, 3, 3, 3, 4)])
def test_large_mixed_binary(tmp_path, endian, sizes):
    rng = np.random.default_rng(len(sizes))
    nv, nf = 100_000, 150_000
    counts = rng.choice(sizes, nf)
    flat = rng.integers(0, nv, int(counts.sum()))
    fid = rng.integers(-1000, 1000, nf)
    pos = rng.random((nv, 3)).astype(np.float32)
    e = "binary_little_endian" if endian == "<" else "binary_big_endian"
    head = (f"ply\nformat {e} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
            "property int face_indices\nend_header\n").encode()
    data = head + pos.astype(endian + "f4").tobytes() + mixed_binary(counts, flat, endian, fid=fid)
    m = read_ply(write(tmp_path / "big.ply", data))
    tri, face = expected_fan(counts, flat)
    np.testing.assert_array_equal(m["positions"], pos)
    np.testing.assert_array_equal(m["indices"], tri)
    np.testing.assert_array_equal(m["face_ids"], fid[face])


def test_mixed_faces_followed_by_zeros(tmp_path):
    # speculative record chains cannot sync in a zero-filled tail: still exact
    rng = np.random.default_rng(5)
    nv, nf = 1000, 20_000
    counts = rng.choice([3, 4], nf)
    flat = rng.integers(0, nv, int(counts.sum()))
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {nv}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {nf}\n"
            "property list uchar int vertex_indices\nelement pad 2000000\nproperty uchar zero\n"
            "end_header\n").encode()
    data = head + np.zeros(nv * 3, "<f4").tobytes() + mixed_binary(counts, flat) + bytes(2_000_000)
    t = time.perf_counter()
    m = read_ply(write(tmp_path / "pad.ply", data))
    assert time.perf_counter() - t < 5
    np.testing.assert_array_equal(m["indices"], expected_fan(counts, flat)[0])


def test_large_mixed_ascii(tmp_path):
    rng = np.random.default_rng(9)
    nv, nf = 2000, 30_000
    counts = rng.choice([3, 4, 5], nf)
    flat = rng.integers(0, nv, int(counts.sum()))
    lines = [" ".join(map(str, [c, *flat[s:s + c]])) for c, s in zip(counts, np.cumsum(counts) - counts)]
    head = (f"ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n")
    body = "0 0 0\n" * nv + "\n".join(lines) + "\n"
    m = read_ply(write(tmp_path / "a.ply", (head + body).encode()))
    np.testing.assert_array_equal(m["indices"], expected_fan(counts, flat)[0])
    # the same values, several records per line
    body = "0 0 0 " * nv + "\n" + " ".join(lines) + "\n"
    m = read_ply(write(tmp_path / "a2.ply", (head + body).encode()))
    np.testing.assert_array_equal(m["indices"], expected_fan(counts, flat)[0])


# -------------------------------------------------------------------- write


def random_mesh(seed: int, n: int, m: int):
    """float32 positions, normals and uvs of n vertices; m triangles, face ids."""
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(n, 3)).astype(np.float32)
    nrm = rng.normal(size=(n, 3)).astype(np.float32)
    uv = rng.random((n, 2)).astype(np.float32)
    return pos, nrm, uv, rng.integers(0, n, (m, 3)), rng.integers(0, 50, m)


def test_write_read_round_trip(tmp_path):
    pos, nrm, uv, idx, fid = random_mesh(3, 500, 900)
    f = str(tmp_path / "w.ply")
    write_ply(f, pos, idx, normals=nrm, uvs=uv, face_ids=fid, comment="one\ntwo")
    m = read_ply(f)
    np.testing.assert_array_equal(m["positions"], pos)
    np.testing.assert_array_equal(m["normals"], nrm)
    np.testing.assert_array_equal(m["uvs"], uv)
    np.testing.assert_array_equal(m["indices"], idx)
    np.testing.assert_array_equal(m["face_ids"], fid)
    h = read_ply_header(f)
    assert h["format"] == "binary_little_endian" and h["comments"] == ["one", "two"]
    assert [p["name"] for p in h["elements"][0]["properties"]] == ["x", "y", "z", "nx", "ny", "nz", "u", "v"]
    assert h["elements"][1]["properties"] == [
        {"name": "vertex_indices", "type": "int", "list": True, "count_type": "uchar"},
        {"name": "face_indices", "type": "int", "list": False, "count_type": None}]
    # exact bytes: header then packed records
    data = Path(f).read_bytes()
    header = data[:data.index(b"end_header\n") + 11]
    assert header.startswith(b"ply\nformat binary_little_endian 1.0\ncomment one\ncomment two\n")
    assert len(data) == len(header) + 500 * 32 + 900 * 17
    # deterministic
    g = str(tmp_path / "w2.ply")
    write_ply(g, pos, idx, normals=nrm, uvs=uv, face_ids=fid, comment="one\ntwo")
    assert Path(g).read_bytes() == data


def test_write_in_blocks(tmp_path, monkeypatch):
    """Records are made and written a block at a time: with blocks of 7 rows
    the file has the same bytes as in one block, and reads back exactly
    (normals, flipped uvs, face ids, plain and gzip)."""
    from sceneport.assets import ply as plymod

    pos, nrm, uv, idx, fid = random_mesh(5, 100, 61)
    for name in ("b.ply", "b.ply.gz"):
        args = (pos, idx)
        kw = dict(normals=nrm, uvs=uv, face_ids=fid, flip_v=True)
        monkeypatch.setattr(plymod, "_WRITE_ROWS", 1 << 30)
        write_ply(str(tmp_path / ("one-" + name)), *args, **kw)
        monkeypatch.setattr(plymod, "_WRITE_ROWS", 7)
        write_ply(str(tmp_path / name), *args, **kw)
        assert (tmp_path / name).read_bytes() == (tmp_path / ("one-" + name)).read_bytes()
        m = read_ply(tmp_path / name)
        np.testing.assert_array_equal(m["positions"], pos)
        np.testing.assert_array_equal(m["normals"], nrm)
        np.testing.assert_array_equal(m["uvs"], np.stack([uv[:, 0], 1 - uv[:, 1]], 1))
        np.testing.assert_array_equal(m["indices"], idx)
        np.testing.assert_array_equal(m["face_ids"], fid)


def test_write_and_gzip_read_peak_memory(tmp_path, monkeypatch):
    """Writing a mesh allocates a block of records, not a second copy of the
    mesh (blocks of 16384 rows here: about 0.5 MB); reading a .ply.gz holds
    the inflated bytes and the arrays, never the compressed bytes too (numpy
    reports its buffers to tracemalloc)."""
    import tracemalloc

    from sceneport.assets import ply as plymod

    monkeypatch.setattr(plymod, "_WRITE_ROWS", 1 << 14)
    rng = np.random.default_rng(6)
    n, m = 400_000, 800_000
    pos = rng.random((n, 3), np.float32)  # random bits: they compress badly
    nrm = rng.random((n, 3), np.float32)
    uv = rng.random((n, 2), np.float32)
    idx = rng.integers(0, n, (m, 3)).astype(np.int32)
    plain, f = tmp_path / "big.ply", tmp_path / "big.ply.gz"
    tracemalloc.start()
    try:
        write_ply(str(plain), pos, idx, normals=nrm, uvs=uv, flip_v=True)
        write_peak = tracemalloc.get_traced_memory()[1]
        del pos, nrm, uv, idx
        f.write_bytes(gzip.compress(plain.read_bytes(), 1, mtime=0))  # level 1: faster than write_ply's 9
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        got = read_ply(f)
        read_peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    mesh_bytes = n * 32 + m * 12
    assert write_peak < 0.25 * mesh_bytes, write_peak / 1e6  # the records of the whole mesh: 1.0
    inflated = n * 32 + m * 13
    arrays = sum(a.nbytes for a in got.values() if isinstance(a, np.ndarray))
    assert arrays == mesh_bytes
    compressed = f.stat().st_size
    assert compressed > 0.5 * inflated  # so that holding it too would break the bound below
    assert read_peak <= inflated + arrays + 0.2 * compressed, (read_peak / 1e6, inflated / 1e6, compressed / 1e6)


def test_write_options(tmp_path):
    pos = np.array(POS, np.float64) * (1 + 1e-12)
    idx = np.array([(0, 1, 2), (2, 3, 4)])
    f = str(tmp_path / "d.ply")
    write_ply(f, pos, idx, uvs=np.array(UV), uv_names=("s", "t"), double=True)
    m = read_ply(f)
    assert m["positions"].dtype == np.float64
    np.testing.assert_array_equal(m["positions"], pos)
    np.testing.assert_array_equal(m["uvs"], UV)
    assert [p["type"] for p in read_ply_header(f)["elements"][0]["properties"]] == ["double"] * 5
    write_ply(f, pos, idx)  # float64 without double=True: float32
    assert read_ply(f)["positions"].dtype == np.float32
    gz = str(tmp_path / "d.ply.gz")
    write_ply(gz, pos, idx)
    assert Path(gz).read_bytes()[:2] == b"\x1f\x8b"
    np.testing.assert_array_equal(read_ply(gz)["indices"], idx)
    write_ply(str(tmp_path / "d2.ply.gz"), pos, idx)
    assert (tmp_path / "d2.ply.gz").read_bytes() == Path(gz).read_bytes()


def test_write_errors(tmp_path):
    f = str(tmp_path / "bad.ply")
    with pytest.raises(SceneError, match="out of range"):
        write_ply(f, np.zeros((3, 3)), [(0, 1, 3)])
    with pytest.raises(SceneError, match="normals"):
        write_ply(f, np.zeros((3, 3)), [(0, 1, 2)], normals=np.zeros((2, 3)))
    with pytest.raises(SceneError, match="face_ids"):
        write_ply(f, np.zeros((3, 3)), [(0, 1, 2)], face_ids=[1, 2])
    with pytest.raises(SceneError, match="cannot write"):
        write_ply(str(tmp_path / "no" / "such" / "dir.ply"), np.zeros((3, 3)), [(0, 1, 2)])


# ------------------------------------------------------------------- errors


def _mesh(fmt, polys=((0, 1, 2), (2, 3, 4))):
    return ply_bytes(fmt, [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                           ("face", [("vertex_indices", ("uchar", "int"))], [(p,) for p in polys])])


def _error(tmp_path, data, name="bad.ply", gz=False) -> str:
    f = write(tmp_path / name, data, gz=gz)
    with pytest.raises(SceneError) as e:
        read_ply(f)
    msg = str(e.value)
    assert name in msg, msg
    return msg


@pytest.mark.parametrize("fmt", ["le", "be", "ascii"])
def test_truncated(tmp_path, fmt):
    data = ply_bytes(fmt, [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                           ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),)] * 1200)])
    cut = len(data) - (400 * 13 if fmt != "ascii" else len(b"3 0 1 2\n") * 400)
    assert "truncated PLY: expected 1200 faces, found 800" in _error(tmp_path, data[:cut])
    assert "found 799" in _error(tmp_path, data[:cut - 2])
    # mixed sizes go through the general path
    data = ply_bytes(fmt, [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                           ("face", [("vertex_indices", ("uchar", "int"))],
                            [((0, 1, 2),), ((0, 1, 2, 3),)] * 600)])
    cut = len(data) - (200 * (13 + 17) if fmt != "ascii" else len(b"3 0 1 2\n4 0 1 2 3\n") * 200)
    assert "truncated PLY: expected 1200 faces, found 800" in _error(tmp_path, data[:cut])
    hdr = data[:data.index(b"end_header") + 11]
    assert "expected 6 vertices, found 0" in _error(tmp_path, hdr)
    assert "expected 6 vertices, found 2" in _error(tmp_path, hdr + data[len(hdr):len(hdr) + (29 if fmt != "ascii" else 24)])


def test_truncated_gzip(tmp_path):
    data = gzip.compress(_mesh("le"), mtime=0)
    msg = _error(tmp_path, data[:len(data) // 2], "cut.ply.gz")
    assert "truncated" in msg


def test_bad_headers(tmp_path):
    good = _mesh("le")
    assert "not a PLY file" in _error(tmp_path, b"OFF\n3 1 0\n")
    assert "not a PLY file" in _error(tmp_path, b"")
    assert "end_header" in _error(tmp_path, good.replace(b"end_header", b"end_hdr"))
    msg = _error(tmp_path, good.replace(b"property float y", b"property real y"))
    assert "unknown PLY property type 'real'" in msg and "bad.ply:5:" in msg
    assert "unsupported PLY format" in _error(tmp_path, good.replace(b"binary_little_endian", b"binary_middle"))
    assert "unknown keyword" in _error(tmp_path, good.replace(b"element face", b"elephant face"))
    assert "count type" in _error(tmp_path, good.replace(b"list uchar int", b"list float int"))
    assert "no 'vertex' element" in _error(tmp_path, good.replace(b"element vertex", b"element vertx"))
    assert "no scalar y" in _error(tmp_path, good.replace(b"float y", b"float w"))
    assert "no 'format' line" in _error(tmp_path, good.replace(b"format binary_little_endian 1.0\n", b""))


@pytest.mark.parametrize("fmt", ["le", "be", "ascii"])
def test_index_out_of_range(tmp_path, fmt):
    msg = _error(tmp_path, _mesh(fmt, [(0, 1, 2), (0, 1, 2, 3), (2, 6, 1)]))
    assert "vertex index 6 out of range in face 2" in msg
    msg = _error(tmp_path, ply_bytes(fmt, [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
        ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),), ((0, -1, 2),)])]))
    assert "vertex index -1 out of range in face 1" in msg
    msg = _error(tmp_path, ply_bytes(fmt, [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
        ("face", [("vertex_indices", ("uchar", "uint"))], [((0, 1, 2),), ((0, 3_000_000_000, 2),)])]))
    assert "vertex index 3000000000 out of range in face 1" in msg


def test_bad_values(tmp_path):
    msg = _error(tmp_path, _mesh("ascii").replace(b"\n3 0 1 2", b"\n3 0 1.5 2"))
    assert "vertex index" in msg
    msg = _error(tmp_path, _mesh("ascii").replace(b"0.5 0.5 1.0", b"0.5 zero 1.0"))
    assert "invalid number 'zero'" in msg and "bad.ply:" in msg
    data = ply_bytes("le", [("vertex", [("x", "float"), ("y", "float"), ("z", "float")], POS),
                            ("face", [("vertex_indices", ("char", "int"))],
                             [((0, 1, 2),), ((1, 2, 3, 4),)])])
    i = data.index(b"end_header\n") + 11 + 6 * 12 + 13
    data = data[:i] + b"\xff" + data[i + 1:]
    assert "negative list count -1 in face 1" in _error(tmp_path, data)


def test_missing_file(tmp_path):
    with pytest.raises(SceneError) as e:
        read_ply(str(tmp_path / "nope.ply"))
    assert "nope.ply" in str(e.value) and e.value.code == "missing-file"


# ------------------------------------------------------------------- corpus


def _corpus_files():
    if not CORPUS.is_dir():
        return []
    return sorted(str(p) for p in CORPUS.rglob("*") if p.is_file() and (p.name.endswith(".ply")
                                                                          or p.name.endswith(".ply.gz")))


def test_corpus():
    files = _corpus_files()
    if not files:
        pytest.skip(f"no PLY files: the corpus folder {CORPUS} is absent or has none")
    for f in files:
        info = {}
        m = read_ply(f, info)
        n = len(m["positions"])
        assert m["positions"].shape == (n, 3), f
        assert np.isfinite(m["positions"]).all(), f
        assert m["indices"].ndim == 2 and m["indices"].shape[1] == 3, f
        if m["indices"].size:
            assert 0 <= m["indices"].min() and m["indices"].max() < n, f
        for k, w in (("normals", 3), ("uvs", 2)):
            assert m[k] is None or m[k].shape == (n, w), f
        if m["face_ids"] is not None:
            assert m["face_ids"].shape == (len(m["indices"]),), f


def test_corpus_against_plyfile():
    plyfile = pytest.importorskip("plyfile", reason="plyfile is not installed")
    files = _corpus_files()
    if not files:
        pytest.skip(f"no PLY files: the corpus folder {CORPUS} is absent or has none")
    for f in files:
        with (gzip.open(f, "rb") if f.endswith(".gz") else open(f, "rb")) as fh:
            d = plyfile.PlyData.read(fh)
        m = read_ply(f)
        v = d["vertex"]
        np.testing.assert_array_equal(m["positions"], np.stack([v["x"], v["y"], v["z"]], 1), err_msg=f)
        if "nx" in v.data.dtype.names:
            np.testing.assert_array_equal(m["normals"], np.stack([v["nx"], v["ny"], v["nz"]], 1), err_msg=f)
        names = [e.name for e in d.elements]
        if "face" in names:
            fe = d["face"]
            key = "vertex_indices" if "vertex_indices" in fe.data.dtype.names else "vertex_index"
            polys = [tuple(int(i) for i in p) for p in fe[key]]
            exp = np.array(fan(polys), np.int64).reshape(-1, 3)
            np.testing.assert_array_equal(m["indices"], exp, err_msg=f)


# ------------------------------------------------- target conventions, round trips


def test_write_flip_v_and_uv_names_read_by_plyfile(tmp_path):
    """flip_v writes 1 - v (Mitsuba and LuxCore read v down), leaves the
    caller's array alone, and an independent reader sees the same file."""
    plyfile = pytest.importorskip("plyfile", reason="plyfile is not installed")
    uv = np.array(UV, np.float32)
    before = uv.copy()
    f = str(tmp_path / "flip.ply")
    write_ply(f, np.array(POS, np.float32), [(0, 1, 2), (2, 3, 4)], uvs=uv, uv_names=("s", "t"), flip_v=True)
    np.testing.assert_array_equal(uv, before)
    v = plyfile.PlyData.read(f)["vertex"]
    np.testing.assert_array_equal(v["s"], uv[:, 0])
    np.testing.assert_allclose(v["t"], 1 - uv[:, 1].astype(np.float64), rtol=0, atol=2**-25)
    np.testing.assert_allclose(read_ply(f)["uvs"][:, 1], 1 - uv[:, 1], atol=2**-25)


def test_flip_of_a_flipped_float32_v_is_exact(tmp_path):
    """A float32 v flipped on read in float64 (read_serialized does) is written
    back bit for bit: Mitsuba -> PLY for Mitsuba keeps the stored uvs."""
    rng = np.random.default_rng(5)
    stored = rng.random((1000, 2)).astype(np.float32)
    canonical = np.stack([stored[:, 0], 1 - stored[:, 1].astype(np.float64)], 1)
    f = str(tmp_path / "exact.ply")
    write_ply(f, rng.random((1000, 3)), [(0, 1, 2)], uvs=canonical, flip_v=True)
    np.testing.assert_array_equal(read_ply(f)["uvs"], stored)


def test_corpus_round_trip_counts_and_checksums(tmp_path):
    """read_ply -> write_ply -> read_ply keeps every count and value exactly."""
    import hashlib
    files = _corpus_files()
    if not files:
        pytest.skip(f"no PLY files: the corpus folder {CORPUS} is absent or has none")
    for i, f in enumerate(files):
        m = read_ply(f)
        g = str(tmp_path / f"{i}.ply")
        write_ply(g, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], face_ids=m["face_ids"],
                  double=m["positions"].dtype == np.float64)
        r = read_ply(g)
        for k in ("positions", "indices", "normals", "uvs", "face_ids"):
            if m[k] is None:
                assert r[k] is None, (f, k)
                continue
            assert r[k].shape == m[k].shape, (f, k)
            a, b = (hashlib.sha256(np.ascontiguousarray(x.astype(m[k].dtype)).tobytes()).hexdigest()
                    for x in (r[k], m[k]))
            assert a == b, (f, k)

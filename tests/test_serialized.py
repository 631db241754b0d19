"""Tests of sceneport.assets.serialized (Mitsuba's compressed mesh format).

Files are written here (by `write_serialized`, or byte by byte for broken
ones) and checked against Mitsuba 3's own loader, which is the reference for
what the format means; the corpus meshes are read, checked against Mitsuba 3
and converted to PLY with counts and checksums compared.
"""

from __future__ import annotations

import hashlib
import struct
import zlib

import numpy as np
import pytest

from conftest import CORPUS
from sceneport.assets.ply import read_ply, write_ply
from sceneport.assets.serialized import read_serialized, serialized_shape_count, write_serialized
from sceneport.diagnostics import SceneError


def digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def shape(seed: int, n: int = 50, m: int = 80, dtype=np.float32, normals=True, uvs=True, colors=False, name=""):
    rng = np.random.default_rng(seed)
    s = {"positions": rng.normal(size=(n, 3)).astype(dtype), "indices": rng.integers(0, n, (m, 3)), "name": name}
    if normals:
        nrm = rng.normal(size=(n, 3))
        s["normals"] = (nrm / np.linalg.norm(nrm, axis=1, keepdims=True)).astype(dtype)
    if uvs:
        s["uvs"] = rng.random((n, 2)).astype(dtype)
    if colors:
        s["colors"] = rng.random((n, 3)).astype(dtype)
    return s


def mitsuba_mesh(path, index):
    """The arrays Mitsuba 3 loads from a .serialized file (scalar_rgb)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    p = mi.traverse(mi.load_dict({"type": "serialized", "filename": str(path), "shape_index": index}))
    keys = set(p.keys())
    out = {"positions": np.array(p["vertex_positions"]).reshape(-1, 3),
           "indices": np.array(p["faces"]).reshape(-1, 3)}
    out["normals"] = np.array(p["vertex_normals"]).reshape(-1, 3) if "vertex_normals" in keys else None
    tc = np.array(p["vertex_texcoords"]) if "vertex_texcoords" in keys else np.zeros(0)
    out["uvs"] = tc.reshape(-1, 2) if tc.size else None
    return out


@pytest.mark.parametrize("version", [3, 4])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_write_read_round_trip(tmp_path, version, dtype):
    shapes = [shape(1, dtype=dtype, name="first"), shape(2, 7, 3, dtype, normals=False, colors=True, name="second"),
              shape(3, 4, 2, dtype, uvs=False)]
    f = tmp_path / "m.serialized"
    write_serialized(f, shapes, version=version)
    assert serialized_shape_count(f) == 3
    for i, s in enumerate(shapes):
        info = {}
        m = read_serialized(f, i, info=info)
        assert m["version"] == version
        assert m["name"] == (s["name"] if version == 4 else "")
        assert m["positions"].dtype == dtype
        np.testing.assert_array_equal(m["positions"], s["positions"])
        np.testing.assert_array_equal(m["indices"], s["indices"])
        for k in ("normals", "uvs", "colors"):
            if k == "uvs" and k in s:
                # written as 1 - v in the file's precision: exact in float64, within
                # half a float32 ulp of 1 - v in float32 (v < 0.5 loses bits there)
                np.testing.assert_allclose(m[k], s[k], rtol=0, atol=0 if dtype == np.float64 else 2**-25)
            elif k in s:
                np.testing.assert_array_equal(m[k], s[k])
            else:
                assert m[k] is None
        assert info["shape_count"] == 3
        assert info["unused"] == (["colors"] if "colors" in s else [])
    # deterministic bytes
    g = tmp_path / "m2.serialized"
    write_serialized(g, shapes, version=version)
    assert g.read_bytes() == f.read_bytes()


@pytest.mark.parametrize("version", [3, 4])
def test_written_file_reads_in_mitsuba_alike(tmp_path, version):
    """Mitsuba 3 loads what write_serialized writes as read_serialized does,
    uvs included (Mitsuba's stored v is 1 - canonical v: flip_v=False gives
    the stored values)."""
    shapes = [shape(5, 30, 40, name="a"), shape(6, 9, 5, normals=False, name="b")]
    f = tmp_path / "m.serialized"
    write_serialized(f, shapes, version=version)
    for i in range(2):
        ref = mitsuba_mesh(f, i)
        m = read_serialized(f, i, flip_v=False)
        np.testing.assert_array_equal(m["positions"], ref["positions"])
        np.testing.assert_array_equal(m["indices"], ref["indices"])
        np.testing.assert_allclose(m["uvs"], ref["uvs"], atol=0)
        if m["normals"] is not None:
            np.testing.assert_allclose(m["normals"], ref["normals"], atol=1e-6)
        np.testing.assert_allclose(read_serialized(f, i)["uvs"][:, 1], 1 - ref["uvs"][:, 1], atol=1e-7)


def test_write_in_blocks(tmp_path, monkeypatch):
    """Arrays are converted and compressed a block of rows at a time: blocks
    of 5 rows give the bytes of one block, and the file reads back."""
    from sceneport.assets import serialized as sermod

    shapes = [shape(11, 60, 90, np.float64, colors=True, name="a"), shape(12, 33, 17)]
    monkeypatch.setattr(sermod, "_WRITE_ROWS", 1 << 30)
    write_serialized(tmp_path / "one.serialized", shapes)
    monkeypatch.setattr(sermod, "_WRITE_ROWS", 5)
    write_serialized(tmp_path / "blocks.serialized", shapes)
    assert (tmp_path / "blocks.serialized").read_bytes() == (tmp_path / "one.serialized").read_bytes()
    for i, s in enumerate(shapes):
        m = read_serialized(tmp_path / "blocks.serialized", i, flip_v=False)
        for key in ("positions", "normals"):
            np.testing.assert_array_equal(m[key], s[key], err_msg=key)
        stored_v = (1 - s["uvs"][:, 1].astype(np.float64)).astype(s["uvs"].dtype)  # Mitsuba's v, written
        np.testing.assert_array_equal(m["uvs"], np.stack([s["uvs"][:, 0], stored_v], 1))
        np.testing.assert_array_equal(m["indices"], s["indices"])


def test_no_dictionary_walks_the_streams(tmp_path):
    shapes = [shape(7), shape(8, 10, 4)]
    f = tmp_path / "m.serialized"
    write_serialized(f, shapes)
    data = f.read_bytes()
    g = tmp_path / "nodict.serialized"
    g.write_bytes(data[:-(8 * 2 + 4)])  # the end-of-file dictionary cut off
    assert serialized_shape_count(g) == 2
    np.testing.assert_array_equal(read_serialized(g, 1)["positions"], shapes[1]["positions"])


def test_shape_without_faces_and_empty(tmp_path):
    f = tmp_path / "e.serialized"
    write_serialized(f, [{"positions": np.zeros((0, 3), np.float32), "indices": np.zeros((0, 3), int)}])
    m = read_serialized(f)
    assert m["positions"].shape == (0, 3) and m["indices"].shape == (0, 3)


def test_to_ply_counts_and_checksums(tmp_path):
    s = shape(9, 200, 300)
    f = tmp_path / "m.serialized"
    write_serialized(f, [s])
    _check_ply_round_trip(read_serialized(f), tmp_path / "m.ply")


def _check_ply_round_trip(m, ply_path):
    """read -> write_ply -> read_ply keeps counts and the exact values."""
    write_ply(ply_path, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"],
              double=m["positions"].dtype == np.float64)
    p = read_ply(ply_path)
    assert len(p["positions"]) == len(m["positions"]) and len(p["indices"]) == len(m["indices"])
    for k in ("positions", "indices", "normals", "uvs"):
        if m[k] is None:
            assert p[k] is None, k
        else:
            assert p[k].shape == m[k].shape, k
            assert digest(p[k].astype(m[k].dtype)) == digest(m[k]), k


# ------------------------------------------------------------------ errors


def _raw_shape(flags: int, body: bytes, version: int = 4) -> bytes:
    return struct.pack("<HH", 0x041C, version) + zlib.compress(struct.pack("<I", flags) + body)


def test_errors(tmp_path):
    f = tmp_path / "m.serialized"
    write_serialized(f, [shape(10), shape(11)])
    data = f.read_bytes()

    def bad(name, content, match, index=0):
        g = tmp_path / name
        g.write_bytes(content)
        with pytest.raises(SceneError, match=match) as e:
            read_serialized(g, index)
        assert str(g) in str(e.value)

    bad("magic.serialized", b"PK\x03\x04" + data[4:], "not a Mitsuba serialized mesh")
    bad("old.serialized", struct.pack("<H", 0x1C04) + data[2:], "old Mitsuba version")
    bad("version.serialized", data[:2] + struct.pack("<H", 5) + data[4:], "unsupported serialized mesh version 5")
    bad("short.serialized", data[:3], "file too short")
    bad("truncated.serialized", data[:len(data) // 3], "truncated")
    bad("corrupt.serialized", data[:10] + bytes(40) + data[50:], "corrupt compressed data")
    bad("range.serialized", data, r"shape index 2 out of range \(the file has 2 shapes\)", index=2)
    # a triangle referring to vertex 5 of 3
    body = struct.pack("<QQ", 3, 1) + np.zeros(9, "<f4").tobytes() + np.array([0, 1, 5], "<u4").tobytes()
    bad("index.serialized", _raw_shape(0x1000, b"\0" + body) + struct.pack("<QI", 0, 1),
        "bad index: triangle 0 refers to vertex 5 of 3")
    bad("flags.serialized", _raw_shape(0x1000 | 0x400, b"\0" + body), "unknown flags 0x400")
    bad("counts.serialized", _raw_shape(0x1000, b"\0" + struct.pack("<QQ", 10**12, 10**12)), "bad counts")
    with pytest.raises(SceneError, match="not found") as e:
        read_serialized(tmp_path / "nope.serialized")
    assert e.value.code == "missing-file"


# ------------------------------------------------------------------ corpus


def _corpus_files():
    return sorted(CORPUS.rglob("*.serialized")) if CORPUS.is_dir() else []


def test_corpus_against_mitsuba_and_to_ply(tmp_path):
    files = _corpus_files()
    if not files:
        pytest.skip(f"no .serialized files: the corpus folder {CORPUS} is absent or has none")
    seen = set()
    for f in files:
        key = hashlib.sha256(f.read_bytes()).hexdigest()
        if key in seen:  # the corpus holds copies of the same file
            continue
        seen.add(key)
        for i in range(serialized_shape_count(f)):
            m = read_serialized(f, i, flip_v=False)
            ref = mitsuba_mesh(f, i)
            np.testing.assert_array_equal(m["positions"], ref["positions"], err_msg=f"{f}@{i}")
            np.testing.assert_array_equal(m["indices"], ref["indices"], err_msg=f"{f}@{i}")
            if m["uvs"] is not None:
                np.testing.assert_array_equal(m["uvs"], ref["uvs"], err_msg=f"{f}@{i}")
            if m["normals"] is not None:
                # stored normals are not exactly unit length; Mitsuba normalises them
                # (serialized.cpp: normalize(to_world.transform_affine(n)))
                unit = m["normals"] / np.linalg.norm(m["normals"], axis=1, keepdims=True)
                np.testing.assert_allclose(unit, ref["normals"], atol=1e-6, err_msg=f"{f}@{i}")
            _check_ply_round_trip(read_serialized(f, i), tmp_path / f"{len(seen)}-{i}.ply")


# ------------------------------------------------- shared meshes, converted once


def test_shared_mesh_converted_once(tmp_path):
    """Three shapes use two shapes of one .serialized file: after share_meshes
    the pbrt-v4 writer writes two PLY files, not three, and both shapes that
    use shape 0 refer to the same file."""
    from sceneport import api
    from sceneport.diagnostics import Diagnostics
    from sceneport.passes.meshes import share_meshes
    from sceneport.scene import shapes as S
    from sceneport.scene.scene import Scene

    big = [shape(20, 5000, 6000), shape(21, 4500, 5000)]  # above the writer's inline limit
    f = tmp_path / "two.serialized"
    write_serialized(f, big)

    def mesh(i):
        return S.MeshData(loader=lambda: read_serialized(f, i), source_file=str(f), source_format="serialized")

    sc = Scene(shapes=[S.TriangleMesh(mesh=mesh(0)), S.TriangleMesh(mesh=mesh(0)), S.TriangleMesh(mesh=mesh(1))])
    diags = Diagnostics()
    share_meshes(sc, diags)
    assert sc.shapes[0].mesh is sc.shapes[1].mesh and sc.shapes[2].mesh is not sc.shapes[0].mesh
    assert [d.code for d in diags] == ["asset"]
    out = tmp_path / "out"
    api.write(sc, out, "pbrt-v4")
    plys = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.ply"))
    assert len(plys) == 2, plys
    text = next(out.glob("*.pbrt")).read_text()
    names = [line.split('"')[-2] for line in text.splitlines() if '"string filename"' in line]
    assert len(names) == 3 and names[0] == names[1] != names[2]
    # and the files hold the meshes
    for name, s in zip((names[0], names[2]), big):
        np.testing.assert_array_equal(read_ply(out / name)["indices"], s["indices"])

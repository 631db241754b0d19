"""Benchmark of sceneport.assets.ply against plyfile and meshio.

    PYTHONPATH=src python bench/bench_ply.py [--triangles 3000000] [--repeat 3]

Builds a grid mesh of about 3 million triangles with normals and uvs, writes
it with `write_ply` into a temporary folder and times reading and writing it
(the files are in the page cache: this measures the parsers, not the disk).
A second file has the same vertices with a mix of triangles and quads, read
through the general (non-uniform) path. Times are the best of --repeat runs
(one run for the slow ones); MB/s is the file size over the time. plyfile is
timed on its fast path (known_list_len, memory map, arrays copied out);
--all adds its default path and the mixed file for plyfile and meshio, which
take 15 to 30 s each and push the run past a minute.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from sceneport.assets.ply import read_ply, write_ply  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from timing import best_of  # noqa: E402


def grid(n_tri: int):
    k = int(np.sqrt(n_tri / 2)) + 1  # k x k vertices, 2 (k-1)^2 triangles
    u, v = np.meshgrid(np.linspace(0, 1, k, dtype=np.float32), np.linspace(0, 1, k, dtype=np.float32))
    pos = np.stack([u.ravel(), v.ravel(), (0.1 * np.sin(6 * u) * np.cos(5 * v)).ravel()], 1)
    nrm = np.zeros_like(pos)
    nrm[:, 2] = 1
    uv = np.stack([u.ravel(), v.ravel()], 1)
    i = np.arange(k - 1)
    a = (i[:, None] * k + i[None, :]).ravel()
    quads = np.stack([a, a + 1, a + k + 1, a + k], 1)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], 1).reshape(-1, 3)
    return pos, nrm, uv, tri.astype(np.int32), quads.astype(np.int32)


def mixed_file(path, pos, nrm, uv, quads):
    """Half the quads split into two triangles: faces of 3 and 4 vertices."""
    split = np.arange(len(quads)) % 2 == 0
    polys3 = np.concatenate([quads[split][:, [0, 1, 2]], quads[split][:, [0, 2, 3]]], 1).reshape(-1, 3)
    q4 = quads[~split]
    # interleave: each split quad's two triangles, then the next quad kept whole
    counts = np.empty(len(polys3) + len(q4), np.int64)
    order = np.repeat(np.arange(len(quads)), np.where(split, 2, 1))
    counts[:] = np.where(split[order], 3, 4)
    flat = np.empty(int(counts.sum()), np.int32)
    starts = np.cumsum(counts) - counts
    is3 = counts == 3
    s3 = starts[is3]
    s4 = starts[~is3]
    for j in range(3):
        flat[s3 + j] = polys3[:, j]
    for j in range(4):
        flat[s4 + j] = q4[:, j]
    rec = 1 + 4 * counts
    rs = np.cumsum(rec) - rec
    body = np.zeros(int(rec.sum()), np.uint8)
    body[rs] = counts
    item = np.repeat(rs + 1, counts) + (np.arange(len(flat)) - np.repeat(starts, counts)) * 4
    body[item[:, None] + np.arange(4)] = flat.astype("<i4").view(np.uint8).reshape(-1, 4)
    v = np.concatenate([pos, nrm, uv], 1).astype("<f4")
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pos)}\n"
            + "".join(f"property float {a}\n" for a in ("x", "y", "z", "nx", "ny", "nz", "u", "v"))
            + f"element face {len(counts)}\nproperty list uchar int vertex_indices\nend_header\n")
    with open(path, "wb") as f:
        f.write(head.encode())
        f.write(v.tobytes())
        f.write(body.tobytes())
    return int(np.sum(counts - 2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=3_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-others", action="store_true", help="skip plyfile and meshio")
    ap.add_argument("--all", action="store_true",
                    help="also the slow runs of the others: plyfile without known_list_len, plyfile "
                         "and meshio on the mixed file (each 15 to 30 s for 3M triangles)")
    args = ap.parse_args()

    pos, nrm, uv, tri, quads = grid(args.triangles)
    tmp = tempfile.mkdtemp(prefix="bench_ply_")
    rows = []
    try:
        f = os.path.join(tmp, "mesh.ply")
        t_w = best_of(lambda: write_ply(f, pos, tri, normals=nrm, uvs=uv), args.repeat)
        size = os.path.getsize(f) / 1e6
        m = read_ply(f)
        assert np.array_equal(m["indices"], tri) and np.array_equal(m["positions"], pos)
        t_r = best_of(lambda: read_ply(f), args.repeat)
        rows += [("sceneport", "read", "uniform", t_r, size), ("sceneport", "write", "uniform", t_w, size)]

        g = os.path.join(tmp, "mixed.ply")
        n_mixed = mixed_file(g, pos, nrm, uv, quads)
        gsize = os.path.getsize(g) / 1e6
        assert len(read_ply(g)["indices"]) == n_mixed
        rows.append(("sceneport", "read", "mixed 3/4", best_of(lambda: read_ply(g), args.repeat), gsize))

        if not args.no_others:
            try:
                import plyfile

                def plyfile_fast():
                    # plyfile's documented fast path: the list length is given, the file is
                    # memory-mapped; copy the arrays out as read_ply returns them
                    d = plyfile.PlyData.read(f, known_list_len={"face": {"vertex_indices": 3}})
                    v = d["vertex"]
                    out = [np.stack([v[a] for a in names], 1) for names in
                           (("x", "y", "z"), ("nx", "ny", "nz"), ("u", "v"))]
                    return out, np.array(d["face"]["vertex_indices"], np.int32)

                rows.append(("plyfile", "read", "uniform, known_list_len=3",
                             best_of(plyfile_fast, args.repeat), size))
                if args.all:
                    rows.append(("plyfile", "read", "uniform", best_of(lambda: plyfile.PlyData.read(f), 1), size))
                d = plyfile.PlyData.read(f, known_list_len={"face": {"vertex_indices": 3}})
                h = os.path.join(tmp, "plyfile.ply")
                rows.append(("plyfile", "write", "uniform", best_of(lambda: d.write(h), 1), size))
                if args.all:
                    rows.append(("plyfile", "read", "mixed 3/4", best_of(lambda: plyfile.PlyData.read(g), 1), gsize))
            except ImportError:
                print("plyfile is not installed: skipped")
            try:
                import meshio

                rows.append(("meshio", "read", "uniform", best_of(lambda: meshio.read(f), 1), size))
                mm = meshio.Mesh(pos, [("triangle", tri)], point_data={"nx": nrm[:, 0], "ny": nrm[:, 1],
                                                                      "nz": nrm[:, 2], "u": uv[:, 0],
                                                                      "v": uv[:, 1]})
                h = os.path.join(tmp, "meshio.ply")
                rows.append(("meshio", "write", "uniform",
                             best_of(lambda: meshio.write(h, mm, binary=True), 1), size))
                if args.all:
                    rows.append(("meshio", "read", "mixed 3/4", best_of(lambda: meshio.read(g), 1), gsize))
            except ImportError:
                print("meshio is not installed: skipped")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    print(f"mesh: {len(pos)} vertices (x y z nx ny nz u v float32), {len(tri)} triangles; "
          f"mixed file: {n_mixed} triangles from faces of 3 and 4 vertices")
    print(f"{'library':<10} {'op':<6} {'file':<26} {'MB':>6} {'seconds':>8} {'MB/s':>6}")
    for lib, op, kind, t, mb in rows:
        print(f"{lib:<10} {op:<6} {kind:<26} {mb:6.1f} {t:8.3f} {mb / t:6.0f}")


if __name__ == "__main__":
    main()

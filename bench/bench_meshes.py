"""Benchmark: mesh conversions to PLY, speed and peak memory, beside other libraries.

    python bench/bench_meshes.py [--triangles 300000] [--repeat 1] [--tools ...] [--heap]

(the default size runs in about 30 s; the figures of the issue are for
--triangles 3000000 and 10000000, several minutes each)

Generates a grid mesh of about --triangles triangles with normals and uvs and
writes it as
- ``aligned.obj``: ``f p/t/n`` with the same index for all three (the
  vertex arrays are kept as they are),
- ``split.obj``: the normals listed in another order, so the corner triples
  differ from the position indices and the reader must re-index by unique
  (position, uv, normal) triple (Mitsuba's and assimp's rule),
- ``mesh.serialized``: Mitsuba's format, version 4, float32,
- ``mesh.ply``: binary little-endian PLY, float32, and ``mesh.ply.gz``,
  the same gzip-compressed.

Each conversion (read the file, write binary little-endian PLY with normals
and uvs) runs in a fresh child process, so that cases do not pollute each
other's memory figures. "peak MB" is the child's resident high-water mark
(VmHWM) above its baseline after imports; it includes the pages of a
memory-mapped input (sceneport and Mitsuba map the file: page cache, not
copies). "heap MB" is the peak that tracemalloc sees in a further untimed run
(Python and numpy allocations, without the mapped file): always for
sceneport, for meshio and trimesh with --heap, never for Mitsuba's C++. Compare
both with the size of the mesh arrays (float32 positions, normals, uvs and
int32 indices, printed first). Times are the best of --repeat runs; MB/s is
the input file's size (compressed, for .ply.gz) over the time. The files are
in the page cache: this measures the converters, not the disk.

Compared with, where installed (a missing one is skipped with a message; they
are not dependencies of sceneport: ``pip install meshio trimesh``): meshio
(``meshio.read`` + ``meshio.write``), trimesh (``trimesh.load(process=False)``
+ ``export``), and Mitsuba 3's own C++ loaders with ``Mesh.write_ply`` (not a
Python library, shown as the native reference). No Python mesh library other
than Mitsuba reads ``.serialized``; Mitsuba does not read ``.ply.gz``, meshio
and trimesh read it from a ``gzip.open`` stream.
"""

from __future__ import annotations

import argparse
import gzip
import importlib
import importlib.util
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "src")
TOOLS = ("sceneport", "meshio", "trimesh", "mitsuba3")
MODULE = {"sceneport": "sceneport", "meshio": "meshio", "trimesh": "trimesh", "mitsuba3": "mitsuba"}
# what each tool cannot read
CANNOT = {("meshio", "serialized"), ("trimesh", "serialized"), ("mitsuba3", "plygz")}


# ----------------------------------------------------------------- inputs


def grid(n_tri: int):
    k = int(np.sqrt(n_tri / 2)) + 1  # k x k vertices, 2 (k-1)^2 triangles
    u, v = np.meshgrid(np.linspace(0, 1, k), np.linspace(0, 1, k))
    pos = np.stack([u.ravel(), v.ravel(), (0.1 * np.sin(6 * u) * np.cos(5 * v)).ravel()], 1)
    nrm = np.zeros_like(pos)
    nrm[:, 2] = 1
    nrm[:, 0] = -0.6 * np.cos(6 * u).ravel() * np.cos(5 * v).ravel()
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = np.stack([u.ravel(), v.ravel()], 1)
    i = np.arange(k - 1)
    a = (i[:, None] * k + i[None, :]).ravel()
    quads = np.stack([a, a + 1, a + k + 1, a + k], 1)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], 1).reshape(-1, 3)
    return pos, nrm, uv, tri


def write_obj(path, pos, nrm, uv, tri, normal_order=None):
    """OBJ text with 6 decimals; `normal_order` permutes the normal list."""
    def lines(fmt, rows):
        return "".join(fmt % r for r in map(tuple, rows.tolist()))

    if normal_order is None:
        ni = tri
    else:
        nrm = nrm[normal_order]
        inverse = np.empty_like(normal_order)
        inverse[normal_order] = np.arange(len(normal_order))
        ni = inverse[tri]
    with open(path, "w") as f:
        for name, fmt, rows in (("v", "v %.6f %.6f %.6f\n", pos), ("vt", "vt %.6f %.6f\n", uv),
                                ("vn", "vn %.6f %.6f %.6f\n", nrm)):
            for k in range(0, len(rows), 1 << 20):
                f.write(lines(fmt, rows[k:k + (1 << 20)]))
        for k in range(0, len(tri), 1 << 20):
            corners = np.stack([tri[k:k + (1 << 20)], tri[k:k + (1 << 20)], ni[k:k + (1 << 20)]], 2)
            f.write(lines("f %d/%d/%d %d/%d/%d %d/%d/%d\n", corners.reshape(-1, 9) + 1))


# ------------------------------------------------------------ conversions


def convert(tool: str, kind: str, src: str, dst: str):
    """Read `src` (kind: obj, serialized, ply, plygz) with `tool`, write
    binary PLY `dst`; the vertex and triangle counts it read."""
    if tool == "sceneport":
        from sceneport.assets.ply import read_ply, write_ply
        if kind == "obj":
            from sceneport.assets.obj import read_obj
            m = read_obj(src)
        elif kind == "serialized":
            from sceneport.assets.serialized import read_serialized
            m = read_serialized(src)
            # for Mitsuba: its v convention back (the reader flipped v to the canonical one)
            write_ply(dst, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], flip_v=True)
            return len(m["positions"]), len(m["indices"])
        else:
            m = read_ply(src)
        # float32 (write_ply's default), uvs as read
        write_ply(dst, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"])
        return len(m["positions"]), len(m["indices"])
    if tool == "meshio":
        import gzip
        import meshio
        if kind == "plygz":
            with gzip.open(src, "rb") as f:
                m = meshio.read(f, file_format="ply")
        else:
            m = meshio.read(src)
        meshio.write(dst, m, binary=True)
        return len(m.points), sum(len(c.data) for c in m.cells)
    if tool == "trimesh":
        import gzip
        import trimesh
        if kind == "plygz":
            with gzip.open(src, "rb") as f:
                m = trimesh.load(f, file_type="ply", process=False, maintain_order=True)
        else:
            m = trimesh.load(src, process=False, maintain_order=True)
        m.export(dst)
        return len(m.vertices), len(m.faces)
    if tool == "mitsuba3":
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        m = mi.load_dict({"type": {"plygz": "ply"}.get(kind, kind), "filename": src})
        m.write_ply(dst)
        return m.vertex_count(), m.face_count()
    raise ValueError(tool)


def _vm_hwm_kb() -> int:
    """Peak resident memory of this process, in kB. /proc's VmHWM, not
    ru_maxrss: Linux keeps ru_maxrss across exec, so a child started by a
    large parent would report the parent's peak."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def child(tool, kind, src, dst, repeat, heap):
    sys.path.insert(0, SRC)
    # imports first, so that the baseline includes them
    if tool == "sceneport":
        for module in ("sceneport.assets.obj", "sceneport.assets.ply", "sceneport.assets.serialized"):
            importlib.import_module(module)
    elif tool == "mitsuba3":
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
    else:
        importlib.import_module(tool)
    base = _vm_hwm_kb()
    best = float("inf")
    for r in range(repeat):
        out = f"{dst}.{r}.ply"
        t = time.perf_counter()
        counts = convert(tool, kind, src, out)
        best = min(best, time.perf_counter() - t)
        os.remove(out)
    peak = _vm_hwm_kb()
    traced = None
    if heap and tool != "mitsuba3":
        # one more, untimed run under tracemalloc (numpy reports its buffers to
        # it): the memory the converter allocates, without the mapped file
        import tracemalloc
        tracemalloc.start()
        convert(tool, kind, src, f"{dst}.traced.ply")
        traced = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        os.remove(f"{dst}.traced.ply")
    print(json.dumps({"seconds": best, "base_kb": base, "peak_kb": peak, "heap": traced, "counts": counts}))


def run_child(tool, kind, src, dst, repeat, heap):
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", tool, kind, src, dst, str(repeat),
                        str(int(heap))], capture_output=True, text=True)
    if p.returncode:
        return {"error": (p.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _, _, tool, kind, src, dst, repeat, heap = sys.argv
        child(tool, kind, src, dst, int(repeat), heap == "1")
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--triangles", type=int, default=300_000, help="mesh size (default 300000: about 30 s)")
    ap.add_argument("--repeat", type=int, default=1, help="timed runs per case (the best is shown)")
    ap.add_argument("--tools", default=",".join(TOOLS))
    ap.add_argument("--heap", action="store_true", help="tracemalloc peak for meshio and trimesh too")
    args = ap.parse_args()
    sys.path.insert(0, SRC)
    from sceneport.assets.ply import write_ply
    from sceneport.assets.serialized import write_serialized

    tools = []
    for tool in args.tools.split(","):
        if tool not in MODULE:
            ap.error(f"unknown tool {tool!r} (known: {', '.join(TOOLS)})")
        if importlib.util.find_spec(MODULE[tool]) is None:
            print(f"{tool}: not installed, skipped (pip install {MODULE[tool]} to compare with it)")
        else:
            tools.append(tool)
    pos, nrm, uv, tri = grid(args.triangles)
    arrays_mb = (len(pos) * 8 * 4 + len(tri) * 12) / 1e6
    tmp = tempfile.mkdtemp(prefix="bench_meshes_")
    rows = []
    try:
        t = time.perf_counter()
        inputs = {name: (kind, os.path.join(tmp, name)) for name, kind in (
            ("aligned.obj", "obj"), ("split.obj", "obj"), ("mesh.serialized", "serialized"),
            ("mesh.ply", "ply"), ("mesh.ply.gz", "plygz"))}
        write_obj(inputs["aligned.obj"][1], pos, nrm, uv, tri)
        order = np.random.default_rng(0).permutation(len(nrm))
        write_obj(inputs["split.obj"][1], pos, nrm, uv, tri, normal_order=order)
        f32 = {"positions": pos.astype(np.float32), "indices": tri, "normals": nrm.astype(np.float32),
               "uvs": uv.astype(np.float32)}
        write_serialized(inputs["mesh.serialized"][1], [f32])
        write_ply(inputs["mesh.ply"][1], f32["positions"], tri, normals=f32["normals"], uvs=f32["uvs"])
        del f32
        # level 6 (write_ply's .gz uses gzip's default 9, minutes for 10M triangles)
        with open(inputs["mesh.ply"][1], "rb") as f, gzip.open(inputs["mesh.ply.gz"][1], "wb", 6) as g:
            shutil.copyfileobj(f, g, 1 << 22)
        print(f"inputs written in {time.perf_counter() - t:.1f} s", flush=True)
        for name, (kind, path) in inputs.items():
            mb = os.path.getsize(path) / 1e6
            for tool in tools:
                if (tool, kind) in CANNOT:
                    continue
                heap = tool == "sceneport" or args.heap
                r = run_child(tool, kind, path, os.path.join(tmp, f"out-{tool}"), args.repeat, heap)
                rows.append((name, mb, tool, r))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    print(f"mesh: {len(pos)} vertices with normals and uvs, {len(tri)} triangles; "
          f"its float32/int32 arrays: {arrays_mb:.0f} MB")
    print(f"{'input':<16} {'MB':>6} {'converter':<10} {'seconds':>8} {'MB/s':>6} {'peak MB':>8} {'heap MB':>8}"
          "  counts (v, f)")
    for name, mb, tool, r in rows:
        if "error" in r:
            print(f"{name:<16} {mb:6.0f} {tool:<10} failed: {r['error']}")
            continue
        peak = (r["peak_kb"] - r["base_kb"]) / 1024
        heap = f"{r['heap'] / 1e6:8.0f}" if r.get("heap") is not None else f"{'-':>8}"
        print(f"{name:<16} {mb:6.0f} {tool:<10} {r['seconds']:8.2f} {mb / r['seconds']:6.1f} {peak:8.0f} {heap}  "
              f"{tuple(r['counts'])}")


if __name__ == "__main__":
    main()

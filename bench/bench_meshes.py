"""Benchmark: OBJ -> PLY and Mitsuba serialized -> PLY, beside other libraries.

    PYTHONPATH=src python bench/bench_meshes.py [--triangles 3000000] [--repeat 2]

Generates a grid mesh of about --triangles triangles with normals and uvs and
writes it as
- ``aligned.obj``: ``f p/t/n`` with the same index for all three (the
  vertex arrays are kept as they are),
- ``split.obj``: the normals listed in another order, so the corner triples
  differ from the position indices and the reader must re-index by unique
  (position, uv, normal) triple (Mitsuba's and assimp's rule),
- ``mesh.serialized``: Mitsuba's format, version 4, float32.

Each conversion (read the file, write binary little-endian PLY with normals
and uvs) runs in a fresh child process, so that its peak memory is its own:
"peak MB" is the resident peak (VmHWM) above the child's baseline after
imports; it includes the pages of a memory-mapped input (sceneport and
Mitsuba map the file: page cache, not copies). "heap MB" is the peak that
tracemalloc sees in a further untimed run (Python and numpy allocations, not
the mapped file; not available for Mitsuba's C++). Compare both with the
size of the mesh arrays themselves (float32 positions, normals, uvs and
int32 indices). Times are the best of
--repeat runs; MB/s is the input file size over the time. Files are in the
page cache: this measures the converters, not the disk.

Compared with, where installed: meshio (``meshio.read`` + ``meshio.write``),
trimesh (``trimesh.load(process=False)`` + ``export``), and Mitsuba 3's own
C++ loaders with ``Mesh.write_ply`` (not a Python library, shown as the
native reference). No Python mesh library other than Mitsuba reads
``.serialized``.
"""

from __future__ import annotations

import argparse
import importlib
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
    corners = np.stack([tri, tri, ni], 2).reshape(-1, 9) + 1
    with open(path, "w") as f:
        f.write(lines("v %.6f %.6f %.6f\n", pos))
        f.write(lines("vt %.6f %.6f\n", uv))
        f.write(lines("vn %.6f %.6f %.6f\n", nrm))
        for k in range(0, len(corners), 1 << 20):
            f.write(lines("f %d/%d/%d %d/%d/%d %d/%d/%d\n", corners[k:k + (1 << 20)]))


# ------------------------------------------------------------ conversions


def convert(tool: str, kind: str, src: str, dst: str):
    if tool == "sceneport":
        from sceneport.assets.ply import write_ply
        if kind == "obj":
            from sceneport.assets.obj import read_obj
            m = read_obj(src)
            # float32 (write_ply's default); uvs as OBJ stores them (v up, what pbrt reads)
            write_ply(dst, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"])
        else:
            from sceneport.assets.serialized import read_serialized
            m = read_serialized(src)
            write_ply(dst, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], flip_v=True)
        return len(m["positions"]), len(m["indices"])
    if tool == "meshio":
        import meshio
        m = meshio.read(src)
        meshio.write(dst, m, binary=True)
        return len(m.points), sum(len(c.data) for c in m.cells)
    if tool == "trimesh":
        import trimesh
        m = trimesh.load(src, process=False, maintain_order=True)
        m.export(dst)
        return len(m.vertices), len(m.faces)
    if tool == "mitsuba3":
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        m = mi.load_dict({"type": "obj" if kind == "obj" else "serialized", "filename": src})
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


def child(tool, kind, src, dst, repeat):
    sys.path.insert(0, SRC)
    # imports first, so that the baseline includes them
    if tool == "sceneport":
        for module in ("sceneport.assets.obj", "sceneport.assets.ply", "sceneport.assets.serialized"):
            importlib.import_module(module)
    elif tool == "mitsuba3":
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
    else:
        __import__(tool)
    base = _vm_hwm_kb()
    best = float("inf")
    for r in range(repeat):
        out = f"{dst}.{r}.ply"
        t = time.perf_counter()
        counts = convert(tool, kind, src, out)
        best = min(best, time.perf_counter() - t)
        os.remove(out)
    peak = _vm_hwm_kb()
    heap = None
    if tool in ("sceneport", "meshio", "trimesh"):
        # one more, untimed run under tracemalloc (numpy reports its buffers to
        # it): the memory the converter allocates, without the mapped file
        import tracemalloc
        tracemalloc.start()
        convert(tool, kind, src, f"{dst}.traced.ply")
        heap = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        os.remove(f"{dst}.traced.ply")
    print(json.dumps({"seconds": best, "base_kb": base, "peak_kb": peak, "heap": heap, "counts": counts}))


def run_child(tool, kind, src, dst, repeat):
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", tool, kind, src, dst, str(repeat)],
                       capture_output=True, text=True)
    if p.returncode:
        return {"error": (p.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _, _, tool, kind, src, dst, repeat = sys.argv
        child(tool, kind, src, dst, int(repeat))
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=3_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--tools", default="sceneport,meshio,trimesh,mitsuba3")
    args = ap.parse_args()
    sys.path.insert(0, SRC)
    from sceneport.assets.serialized import write_serialized

    pos, nrm, uv, tri = grid(args.triangles)
    arrays_mb = (len(pos) * 8 * 4 + len(tri) * 12) / 1e6
    tmp = tempfile.mkdtemp(prefix="bench_meshes_")
    rows = []
    try:
        t = time.perf_counter()
        inputs = {"aligned.obj": ("obj", os.path.join(tmp, "aligned.obj")),
                  "split.obj": ("obj", os.path.join(tmp, "split.obj")),
                  "mesh.serialized": ("serialized", os.path.join(tmp, "mesh.serialized"))}
        write_obj(inputs["aligned.obj"][1], pos, nrm, uv, tri)
        order = np.random.default_rng(0).permutation(len(nrm))
        write_obj(inputs["split.obj"][1], pos, nrm, uv, tri, normal_order=order)
        write_serialized(inputs["mesh.serialized"][1],
                         [{"positions": pos.astype(np.float32), "indices": tri, "normals": nrm.astype(np.float32),
                           "uvs": uv.astype(np.float32)}])
        print(f"inputs written in {time.perf_counter() - t:.1f} s")
        for name, (kind, path) in inputs.items():
            mb = os.path.getsize(path) / 1e6
            for tool in args.tools.split(","):
                if kind == "serialized" and tool in ("meshio", "trimesh"):
                    continue  # they cannot read it
                r = run_child(tool, kind, path, os.path.join(tmp, f"out-{tool}"), args.repeat)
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

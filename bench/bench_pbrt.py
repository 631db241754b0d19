"""Benchmark: read and write a pbrt file with a one-million-triangle inline
mesh, and a typical small scene (API and command line). Prints MB/s and s.

    python bench/bench_pbrt.py [--triangles N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import sceneport

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from timing import best_of  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "cornell", "cornell.pbrt")


def make_mesh_file(path: str, triangles: int) -> None:
    """A grid mesh with positions, normals and uvs, written inline as pbrt-v4."""
    n = int(np.sqrt(triangles / 2)) + 1
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    p = np.stack([u * 10, v * 10, np.sin(u * 20) * np.cos(v * 20)], -1).reshape(-1, 3)
    nrm = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    uv = np.stack([u, v], -1).reshape(-1, 2)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]
    idx = np.stack([a, b, c, a, c, d], -1).reshape(-1, 3)[:triangles]
    with open(path, "w") as f:
        f.write('LookAt 5 5 20  5 5 0  0 1 0\nCamera "perspective"\nWorldBegin\n')
        f.write('LightSource "distant" "rgb L" [ 1 1 1 ]\nMaterial "diffuse"\n')
        f.write('Shape "trianglemesh"\n  "integer indices" [ ')
        f.write(" ".join(map(str, idx.reshape(-1).tolist())))
        f.write(' ]\n  "point3 P" [ ')
        f.write(" ".join("%.6g" % x for x in p.reshape(-1).tolist()))
        f.write(' ]\n  "normal N" [ ')
        f.write(" ".join("%.6g" % x for x in nrm.reshape(-1).tolist()))
        f.write(' ]\n  "point2 uv" [ ')
        f.write(" ".join("%.6g" % x for x in uv.reshape(-1).tolist()))
        f.write(" ]\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=1_000_000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        big = os.path.join(tmp, "big.pbrt")
        make_mesh_file(big, args.triangles)
        mb = os.path.getsize(big) / 1e6

        def read_big():
            return sceneport.read(big)

        t_read = best_of(read_big, 2)
        scene = read_big()
        counter = [0]

        def write(fmt):
            counter[0] += 1
            return sceneport.write(scene, os.path.join(tmp, f"o{counter[0]}"), fmt)

        t_w4 = best_of(lambda: write("pbrt-v4"), 2)
        t_w3 = best_of(lambda: write("pbrt-v3"), 2)
        print(f"inline mesh: {args.triangles} triangles, {mb:.1f} MB of pbrt text")
        print(f"  read                    {t_read:7.3f} s   {mb / t_read:7.1f} MB/s")
        print(f"  write pbrt-v4 (+ PLY)   {t_w4:7.3f} s   {mb / t_w4:7.1f} MB/s of source text")
        print(f"  write pbrt-v3 (+ PLY)   {t_w3:7.3f} s   {mb / t_w3:7.1f} MB/s of source text")
        print(f"  read + write pbrt-v4    {t_read + t_w4:7.3f} s   {mb / (t_read + t_w4):7.1f} MB/s")

        t_api = best_of(lambda: sceneport.convert(EXAMPLE, os.path.join(tmp, f"api{time.perf_counter_ns()}"),
                                                  "pbrt-v4"), 5)
        cli = [sys.executable, "-m", "sceneport", "convert", EXAMPLE, "-t", "pbrt-v4", "-q"]
        t_cli = best_of(lambda: subprocess.run(cli + ["-o", os.path.join(tmp, f"cli{time.perf_counter_ns()}")],
                                               check=True, capture_output=True), 5)
        # The floors the command line cannot go below: the interpreter's own
        # start (with this machine's site hooks) and numpy's import, which the
        # scene model needs.
        t_python = best_of(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), 5)
        t_numpy = best_of(lambda: subprocess.run([sys.executable, "-c", "import numpy"], check=True), 5)
        print(f"small scene ({os.path.relpath(EXAMPLE, ROOT)}):")
        print(f"  convert through the API {t_api * 1000:7.1f} ms")
        print(f"  convert from the CLI    {t_cli * 1000:7.1f} ms (whole process)")
        print(f"    floor: python -c pass {t_python * 1000:7.1f} ms, python -c 'import numpy' {t_numpy * 1000:7.1f} ms")
        if sys.dont_write_bytecode:
            print("    (PYTHONDONTWRITEBYTECODE is set: every module is compiled at each start)")


if __name__ == "__main__":
    main()

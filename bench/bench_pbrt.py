"""Benchmark: read and write a pbrt file with a one-million-triangle inline
mesh, a typical small scene (API and command line), and generated
statement-heavy files (many small directives, as pbrt-v4-scenes "hair",
"landscape", "bistro" are). Prints MB/s, statements/s and s.

    python bench/bench_pbrt.py [--triangles N] [--statements N] [--only statements|mesh]

pbrt-v4's own parser (`pbrt --upgrade`/`--format`) is not measured: no pbrt-v4
binary is installed here; cmake and g++ are, but a build of pbrt-v4 and its
git submodules on two shared cores did not fit the session, so it was not
attempted.

Not reached yet: the target of 15 MB/s read on the statement-heavy files.
Measured (2 shared cores, load ~2): 3.5 MB/s on each, from 1.4-2.0 MB/s; the
time left is CPython's per-statement cost (a few pattern matches, one small
numpy array per numeric parameter, one Directive/Param object each) and the
per-shape lowering in read.py.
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


_HEADER = 'LookAt 0 0 -5  0 0 0  0 1 0\nCamera "perspective" "float fov" [ 45 ]\nWorldBegin\n'


def make_curves_file(path: str, count: int) -> int:
    """`count` `Shape "curve"` statements (a hair file); returns the number of
    directives."""
    rng = np.random.default_rng(1)
    pts = rng.random((count, 12)) * 2 - 1
    with open(path, "w") as f:
        f.write(_HEADER + 'Material "diffuse"\n')
        for row in pts.tolist():
            f.write('Shape "curve" "point3 P" [ ' + " ".join("%.5f" % x for x in row)
                    + ' ] "string type" [ "cylinder" ] "float width0" [ 0.01 ] "float width1" [ 0.005 ]\n')
    return 4 + count


def make_instances_file(path: str, count: int) -> int:
    """One object and `count` `AttributeBegin Transform [16] ObjectInstance
    AttributeEnd` blocks (pbrt-v4-scenes "landscape")."""
    rng = np.random.default_rng(2)
    offsets = rng.random((count, 3)) * 100
    with open(path, "w") as f:
        f.write(_HEADER + 'ObjectBegin "x"\nShape "sphere" "float radius" 0.5\nObjectEnd\n')
        for x, y, z in offsets.tolist():
            f.write("AttributeBegin\n  Transform [ 0.8 0 0 0  0 0.8 0 0  0 0 0.8 0  %.6f %.6f %.6f 1 ]\n"
                    '  ObjectInstance "x"\nAttributeEnd\n' % (x, y, z))
    return 6 + 4 * count


def make_materials_file(path: str, count: int) -> int:
    """`count` named materials, each used by one small mesh in its own
    attribute block (pbrt-v4-scenes "bistro", "zero-day")."""
    rng = np.random.default_rng(3)
    colours = rng.random((count, 3))
    with open(path, "w") as f:
        f.write(_HEADER)
        for i, (r, g, b) in enumerate(colours.tolist()):
            f.write(f'MakeNamedMaterial "m{i}" "string type" [ "coateddiffuse" ] '
                    f'"rgb reflectance" [ {r:.4f} {g:.4f} {b:.4f} ] "float roughness" [ 0.1 ]\n')
        for i in range(count):
            x = float(i % 100)
            f.write(f'AttributeBegin\n  NamedMaterial "m{i}"\n  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]\n'
                    f'    "point3 P" [ {x} 0 0  {x + 1} 0 0  {x + 1} 1 0  {x} 1 0 ]\n'
                    '    "point2 uv" [ 0 0 1 0 1 1 0 1 ]\nAttributeEnd\n')
    return 3 + 5 * count


def bench_statements(tmp: str, statements: int) -> None:
    from sceneport.formats.pbrt.parser import Parser
    from sceneport.formats.pbrt.scene_api import paused_gc

    def parse(path):
        with paused_gc():  # as read() parses
            return list(Parser(path).directives())

    cases = [("curves", make_curves_file, statements), ("instances", make_instances_file, statements),
             ("named materials", make_materials_file, statements // 5)]
    print("statement-heavy files (parser alone, and read = parse + model):")
    for label, make, count in cases:
        path = os.path.join(tmp, label.replace(" ", "_") + ".pbrt")
        n_directives = make(path, count)
        mb = os.path.getsize(path) / 1e6
        t_parse = best_of(lambda: parse(path), 2)
        t_read = best_of(lambda: sceneport.read(path), 2)
        print(f"  {label:16s} {count:7d} blocks, {n_directives:7d} directives, {mb:5.1f} MB")
        print(f"    parse {t_parse:7.3f} s  {mb / t_parse:6.1f} MB/s  {n_directives / t_parse:9.0f} directives/s")
        print(f"    read  {t_read:7.3f} s  {mb / t_read:6.1f} MB/s  {n_directives / t_read:9.0f} directives/s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--statements", type=int, default=100_000)
    ap.add_argument("--only", choices=("statements", "mesh"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.only != "mesh":
            bench_statements(tmp, args.statements)
        if args.only == "statements":
            return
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

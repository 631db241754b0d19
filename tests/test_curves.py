"""Hair and curves in every format: basis conversions, curve files, the pbrt,
Mitsuba, LuxCore and Tungsten readers and writers, and renders that compare
the curves' silhouettes across rs_pbrt, Mitsuba 3 and LuxCore."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.assets import curves as C
from sceneport.diagnostics import SceneError
from sceneport.scene import shapes as S

from cli_errors import convert_bad
from renderers import require_rs_pbrt
from test_luxcore_helpers import require_pyluxcore


# ------------------------------------------------------------ independent evaluation

def bezier_at(cp: np.ndarray, t: np.ndarray) -> np.ndarray:
    """De Casteljau on (4, c) control points at parameters t."""
    out = []
    for u in t:
        p = cp.copy()
        while len(p) > 1:
            p = (1 - u) * p[:-1] + u * p[1:]
        out.append(p[0])
    return np.array(out)


def bspline3_at(cp: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A uniform cubic b-spline of n points (n - 3 segments) at curve
    parameters t in [0, 1], from its basis functions."""
    nseg = len(cp) - 3
    out = []
    for u in t:
        s = min(int(u * nseg), nseg - 1)
        x = u * nseg - s
        b = np.array([(1 - x) ** 3, 3 * x ** 3 - 6 * x ** 2 + 4, -3 * x ** 3 + 3 * x ** 2 + 3 * x + 1, x ** 3]) / 6
        out.append(b @ cp[s:s + 4])
    return np.array(out)


def bspline2_at(cp: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Tungsten's quadratic b-spline (BSpline::quadratic) along n nodes."""
    nseg = len(cp) - 2
    out = []
    for u in t:
        s = min(int(u * nseg), nseg - 1)
        x = u * nseg - s
        p0, p1, p2 = cp[s:s + 3]
        out.append((0.5 * p0 - p1 + 0.5 * p2) * x * x + (p1 - p0) * x + 0.5 * (p0 + p1))
    return np.array(out)


def bezier_curve_at(cp: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A multi-segment cubic Bezier curve (3k + 1 points) at parameters t."""
    nseg = (len(cp) - 1) // 3
    out = []
    for u in t:
        s = min(int(u * nseg), nseg - 1)
        out.append(bezier_at(cp[3 * s:3 * s + 4], [u * nseg - s])[0])
    return np.array(out)


T100 = np.linspace(0.0, 1.0, 100)


def test_bezier_to_bspline_is_exact():
    """Each cubic Bezier segment changed to uniform cubic b-spline points
    (Mitsuba's bsplinecurve) traces the same points at 100 parameters."""
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(7, 3))  # one curve of two Bezier segments
    widths = rng.uniform(0.1, 0.3, 7)
    sp, sw, off = C.to_cubic_bspline(pts, widths, np.array([0, 7]), "bezier", 3)
    assert list(off) == [0, 4, 8]
    for seg in range(2):
        want = bezier_at(np.column_stack([pts, widths])[3 * seg:3 * seg + 4], T100)
        got = bspline3_at(np.column_stack([sp, sw])[off[seg]:off[seg + 1]], T100)
        assert np.abs(got - want).max() < 1e-12


def test_bspline_to_bezier_is_exact():
    """pbrt's b-spline curves (degree 3 and 2) and Tungsten's quadratic
    b-splines, as cubic Bezier segments, give the same points."""
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(6, 3))
    segs, curve, nseg = C.bezier_segments(pts, np.array([0, 6]), "bspline", 3)
    assert list(nseg) == [3]
    joined = np.concatenate([segs[0]] + [s[1:] for s in segs[1:]])
    assert np.abs(bezier_curve_at(joined, T100) - bspline3_at(pts, T100)).max() < 1e-12
    segs2, _, nseg2 = C.bezier_segments(pts, np.array([0, 6]), "bspline", 2)
    joined2 = np.concatenate([segs2[0]] + [s[1:] for s in segs2[1:]])
    assert np.abs(bezier_curve_at(joined2, T100) - bspline2_at(pts, T100)).max() < 1e-12


@pytest.mark.parametrize("basis,degree,n", [("bezier", 3, 7), ("bezier", 2, 5), ("bspline", 3, 6), ("bspline", 2, 5)])
def test_per_point_widths_give_pbrt_linear_width(basis, degree, n):
    """pbrt's width goes linearly from width0 to width1 across the segments
    (pbrt-v4 shapes.cpp Curve::Create); the per-point widths the model keeps
    give that width everywhere along the curve."""
    c = S.Curves(points=np.zeros((n, 3)), basis=basis, degree=degree, width0=0.4, width1=0.1)
    w = C.point_widths(c)
    segs, _, nseg = C.bezier_segments(w.reshape(-1, 1), np.array([0, n]), basis, degree)
    k = int(nseg[0])
    for seg in range(k):
        u = (seg + T100) / k
        got = bezier_at(segs[seg], T100)[:, 0]
        assert np.abs(got - (0.4 + (0.1 - 0.4) * u)).max() < 1e-12


# ------------------------------------------------------------ curve files

def _curves_sample(seed=5):
    rng = np.random.default_rng(seed)
    offsets = np.array([0, 4, 9, 13])
    return rng.normal(size=(13, 3)), rng.uniform(0.01, 0.1, 13), offsets


def test_mitsuba_curve_file_round_trip(tmp_path):
    pts, radii, off = _curves_sample()
    path = tmp_path / "c.txt"
    C.write_mitsuba_curves(str(path), pts, radii, off)
    p2, r2, o2 = C.read_mitsuba_curves(str(path), 4, "c.txt")
    assert np.array_equal(o2, off)
    assert np.allclose(p2, pts, rtol=1e-8, atol=1e-12) and np.allclose(r2, radii, rtol=1e-8)


def test_mitsuba06_hair_files_ascii_and_binary(tmp_path):
    pts, _, off = _curves_sample()
    path = tmp_path / "h.txt"
    C.write_mitsuba_hair(str(path), pts, off)
    p2, o2 = C.read_mitsuba_hair(str(path), "h.txt")
    assert np.array_equal(o2, off) and np.allclose(p2, pts, rtol=1e-8)
    # BINARY_HAIR as hair.cpp documents it: count, then xyz with +inf between hairs
    floats = []
    for i in range(len(off) - 1):
        if i:
            floats.append(np.inf)
        floats.extend(pts[off[i]:off[i + 1]].ravel())
    binary = tmp_path / "h.bin"
    binary.write_bytes(b"BINARY_HAIR" + struct.pack("<I", len(pts)) + np.asarray(floats, "<f4").tobytes())
    p3, o3 = C.read_mitsuba_hair(str(binary), "h.bin")
    assert np.array_equal(o3, off) and np.allclose(p3, pts.astype(np.float32), rtol=0, atol=0)
    # Tungsten's saveMitsubaHair (CurveIO.cpp, its .mitshair files) puts the +inf after every hair
    binary.write_bytes(binary.read_bytes() + np.asarray([np.inf], "<f4").tobytes())
    p4, o4 = C.read_mitsuba_hair(str(binary), "h.bin")
    assert np.array_equal(o4, off) and np.array_equal(p4, p3)


def test_cyhair_and_fiber_round_trip(tmp_path):
    pts, widths, off = _curves_sample()
    C.write_cyhair(str(tmp_path / "a.hair"), pts, widths, off)
    d = C.read_cyhair(str(tmp_path / "a.hair"), "a.hair")
    assert np.array_equal(d["offsets"], off)
    assert np.array_equal(d["points"], pts.astype(np.float32))
    assert np.array_equal(d["thickness"], widths.astype(np.float32))
    C.write_fiber(str(tmp_path / "a.fiber"), pts, widths, off)
    f = C.read_fiber(str(tmp_path / "a.fiber"), "a.fiber")
    assert np.array_equal(f["offsets"], off)
    assert np.array_equal(f["points"], pts.astype(np.float32))
    assert np.array_equal(f["widths"], widths.astype(np.float32))


# ------------------------------------------------------------ readers and writers

PBRT_HEAD = """LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" "out.exr"
Sampler "halton" "integer pixelsamples" [ 16 ]
Integrator "path" "integer maxdepth" [ 2 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 1 1 1 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -4 -4 -1  4 -4 -1  4 4 -1  -4 4 -1 ]
AttributeEnd
"""

# Five thick C-shaped curves (rs_pbrt 0.9.12 panics on S-shaped ones: a zero
# dpdu in Bsdf::new, measured), two of them tapering.
CURVES = [(-1.2, 0.35, 0.25, 0.25), (-0.6, -0.35, 0.25, 0.15), (0.0, 0.35, 0.25, 0.25),
          (0.6, -0.35, 0.3, 0.2), (1.2, 0.35, 0.25, 0.25)]


def five_curves_pbrt(folder: Path, scale: float = 1.0) -> Path:
    """The five curves, given `scale` times larger under a Scale 1/scale."""
    lines = [PBRT_HEAD, "AttributeBegin", '  Material "matte" "rgb Kd" [ 0 0 0 ]']
    if scale != 1.0:
        lines.append(f"  Scale {1 / scale} {1 / scale} {1 / scale}")
    k = scale
    for x, b, w0, w1 in CURVES:
        lines.append(f'  Shape "curve" "point P" [ {k * x:.6g} {-1.5 * k} 0  {k * (x + b):.6g} {-0.5 * k} 0  '
                     f'{k * (x + b):.6g} {0.5 * k} 0  {k * x:.6g} {1.5 * k} 0 ] '
                     f'"float width0" [ {k * w0} ] "float width1" [ {k * w1} ]')
    lines += ["AttributeEnd", "WorldEnd", ""]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "scene.pbrt"
    path.write_text("\n".join(lines))
    return path


def only_curves(scene) -> S.Curves:
    cs = [s for s in scene.shapes if isinstance(s, S.Curves)]
    assert len(cs) == 1
    return cs[0]


def sample_curves(c: S.Curves, per_segment: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """World-space points and widths along every curve, in order."""
    off = C.offsets_of(c.points, c.curve_offsets)
    p, w, _ = C.to_polylines(c.points, C.point_widths(c), off, c.basis, c.degree, per_segment)
    m = np.asarray(c.transform)
    return p @ m[:3, :3].T + m[:3, 3], w


def test_pbrt_reader_gathers_curves_into_one_shape(tmp_path):
    """Thousands of `curve` statements with the same attributes are one
    Curves with offsets (not one object per curve); a shape in between, or a
    new material, starts another."""
    n = 2000
    rng = np.random.default_rng(6)
    pts = rng.normal(size=(n, 4, 3))
    body = ['AttributeBegin', 'Material "matte"']
    for i in range(n):
        body.append(f'Shape "curve" "point P" [ {" ".join(map(str, pts[i].ravel()))} ] '
                    f'"float width" [ {0.01 + i * 1e-5} ]')
        if i == 1000:
            body.append('Shape "sphere" "float radius" [ 0.1 ]')
    body += ['AttributeEnd', 'Material "plastic"', 'Shape "curve" "point P" [ 0 0 0 1 0 0 2 0 0 3 0 0 ]', "WorldEnd"]
    (tmp_path / "h.pbrt").write_text(PBRT_HEAD + "\n".join(body) + "\n")
    scene = api.read(str(tmp_path / "h.pbrt"))
    curves = [s for s in scene.shapes if isinstance(s, S.Curves)]
    assert [len(c.curve_offsets) - 1 if c.curve_offsets is not None else 1 for c in curves] == [1001, 999, 1]
    assert np.allclose(curves[0].points, pts[:1001].reshape(-1, 3), atol=1e-6)
    # per-curve widths (width0 = width1 = 0.01 + i 1e-5) kept exactly per point
    w = C.point_widths(curves[1]).reshape(-1, 4)
    assert np.allclose(w, (0.01 + np.arange(1001, 2000) * 1e-5)[:, None], atol=1e-9)


def test_pbrt_ribbons_and_bsplines_round_trip(tmp_path):
    """Ribbon curves keep their normals (segments + 1 per curve) and
    b-spline curves their basis through the pbrt reader and writer; for
    rs_pbrt (4 Bezier points per curve only) every segment is a curve."""
    body = ('Shape "curve" "string type" "ribbon" "point3 P" [ 0 0 0 1 0 0 2 1 0 3 1 0 4 0 0 5 0 0 6 0 0 ] '
            '"normal N" [ 0 0 1 0 1 0 1 0 0 ] "float width0" [ 0.2 ] "float width1" [ 0.1 ]\n'
            'Shape "curve" "string type" "ribbon" "point3 P" [ 0 1 0 1 1 0 2 2 0 3 2 0 ] '
            '"normal N" [ 0 0 1 0 0 1 ] "float width" [ 0.3 ]\n'
            'Shape "curve" "string basis" "bspline" "point3 P" [ 0 0 1 1 0 1 2 1 1 3 1 1 4 0 1 ] '
            '"float width" [ 0.1 ]\n')
    (tmp_path / "s.pbrt").write_text(PBRT_HEAD.replace("point P", "point3 P") + body + "WorldEnd\n")
    src = api.read(str(tmp_path / "s.pbrt"), "pbrt-v4")
    ribbons, spline = [s for s in src.shapes if isinstance(s, S.Curves)]
    assert list(ribbons.curve_offsets) == [0, 7, 11] and ribbons.normals.shape == (5, 3)
    back = api.read(api.write(src, tmp_path / "v4", "pbrt-v4").main_file, "pbrt-v4")
    r2, s2 = [s for s in back.shapes if isinstance(s, S.Curves)]
    assert np.allclose(r2.points, ribbons.points) and np.allclose(r2.normals, ribbons.normals)
    assert np.allclose(C.point_widths(r2), C.point_widths(ribbons))
    assert (s2.basis, s2.degree) == ("bspline", 3) and np.allclose(s2.points, spline.points)
    text = Path(api.write(src, tmp_path / "rs", "pbrt-v3", renderer="rs_pbrt").main_file).read_text()
    statements = [ln for ln in text.splitlines() if 'Shape "curve"' in ln]
    assert len(statements) == 2 + 1 + 2  # segments: 2 + 1 ribbons, 2 of the b-spline
    assert all(ln.count('"point P" [') == 1 and len(ln.split("[")[1].split("]")[0].split()) == 12
               for ln in statements)


@pytest.mark.parametrize("fmt", ["pbrt-v4", "pbrt-v3", "mitsuba-3", "tungsten", "luxcore", "mitsuba-0.6"])
def test_curves_survive_each_format(fmt, tmp_path):
    """pbrt curves written in each format and read back lie where they were:
    exactly (pbrt, Mitsuba 3's b-splines), or within a sampling error of the
    polylines and quadratic b-splines (Tungsten, LuxCore strands, Mitsuba
    0.6 hair: 8 straight pieces per segment)."""
    src = api.read(str(five_curves_pbrt(tmp_path / "src")))
    out = api.write(src, tmp_path / fmt, fmt)
    back = only_curves(api.read(out.main_file))
    a, aw = sample_curves(only_curves(src), 64)
    b, bw = sample_curves(back, 64 if fmt in ("pbrt-v4", "pbrt-v3", "mitsuba-3") else 8)
    # distance of each sample of the original to the read-back curves
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)).min(axis=1)
    exact = fmt in ("pbrt-v4", "pbrt-v3", "mitsuba-3")
    # inexact: within a tenth of the thinnest width (measured: Tungsten 0.012,
    # the polylines less, for widths of 0.15 to 0.3)
    assert d.max() < (1e-6 if exact else 0.1 * aw.min()), d.max()
    if exact:
        assert np.allclose(aw, bw, atol=1e-6)
    elif fmt == "mitsuba-0.6":  # one radius for the whole hair shape: the mean width
        assert np.ptp(bw) < 1e-6 and abs(bw[0] - aw.mean()) < 0.01
    else:
        assert abs(aw.min() - bw.min()) < 0.01 and abs(aw.max() - bw.max()) < 0.01


def test_mitsuba3_bsplinecurve_read(tmp_path):
    """A hand-written Mitsuba 3 scene: radii are not scaled by to_world
    (bsplinecurve.cpp), so the canonical object-space width is 2 r / scale."""
    (tmp_path / "c.txt").write_text("0 0 0 0.5\n1 0 0 0.5\n2 1 0 0.5\n3 1 0 0.5\n\n0 2 0 1\n1 2 0 2\n2 2 0 3\n"
                                    "3 2 0 4\n4 2 0 5\n")
    (tmp_path / "s.xml").write_text('<scene version="3.0.0"><shape type="bsplinecurve">'
                                    '<string name="filename" value="c.txt"/><transform name="to_world">'
                                    '<scale value="2"/></transform></shape></scene>')
    c = only_curves(api.read(str(tmp_path / "s.xml")))
    assert list(c.curve_offsets) == [0, 4, 9] and (c.basis, c.degree) == ("bspline", 3)
    assert np.allclose(c.widths, [0.5] * 4 + [1, 2, 3, 4, 5])  # 2 r / 2
    # and written back: the same radii in the file
    out = api.write(api.read(str(tmp_path / "s.xml")), tmp_path / "o", "mitsuba-3")
    f = next(p for p in out.files if p.endswith(".txt"))
    _, r, _ = C.read_mitsuba_curves(f, 4, "back")
    assert np.allclose(r, [0.5] * 4 + [1, 2, 3, 4, 5])


def test_mitsuba_radii_to_pbrt(tmp_path):
    """Mitsuba 3 b-splines to pbrt: linear radii stay one b-spline curve
    with width0/width1; other radii make one Bezier curve per segment with
    the segment's end widths (pbrt's widths are linear), said in a
    diagnostic; the curve's points are the same either way."""
    (tmp_path / "c.txt").write_text("0 0 0 1\n1 0 0 2\n2 1 0 3\n3 1 0 4\n4 0 0 5\n\n"
                                    "0 2 0 1\n1 2 0 1\n2 2 0 3\n3 2 0 1\n4 2 0 1\n")
    (tmp_path / "s.xml").write_text('<scene version="3.0.0"><shape type="bsplinecurve">'
                                    '<string name="filename" value="c.txt"/></shape></scene>')
    src = only_curves(api.read(str(tmp_path / "s.xml")))
    out = api.write(api.read(str(tmp_path / "s.xml")), tmp_path / "p", "pbrt-v4")
    text = Path(out.main_file).read_text()
    assert text.count('Shape "curve"') == 1 + 2  # the first curve stays one, the second is split in its 2 segments
    assert any("per segment" in d.message for d in out.diagnostics.by_code("approximated"))
    spline, segments = [c for c in api.read(out.main_file).shapes if isinstance(c, S.Curves)]
    assert (spline.basis, spline.degree, segments.basis) == ("bspline", 3, "bezier")
    a, aw = sample_curves(src, 32)
    b = np.concatenate([sample_curves(spline, 32)[0], sample_curves(segments, 32)[0]])
    assert np.abs(a[:65] - b[:65]).max() < 1e-6  # the first curve: 2 segments x 32 + 1 samples
    d = np.sqrt(((a[65:, None] - b[None, 65:]) ** 2).sum(-1)).min(axis=1)
    assert d.max() < 1e-6
    assert np.allclose(aw[:65], sample_curves(spline, 32)[1], atol=1e-6)  # linear widths: exact


def test_tungsten_curves_read_write(tmp_path):
    """A .fiber written here is read as Tungsten defines it: quadratic
    b-splines whose node width is a radius (canonical width 2 w), tapered by
    curve_taper (Curves.cpp loadCurves), and written back as the same nodes."""
    pts, radii, off = _curves_sample(7)
    C.write_fiber(str(tmp_path / "h.fiber"), pts, radii, off)
    doc = {"bsdfs": [{"name": "b", "type": "lambert", "albedo": 0.2}],
           "primitives": [{"type": "curves", "file": "h.fiber", "bsdf": "b", "curve_taper": True,
                           "mode": "cylinder"}],
           "camera": {"type": "pinhole", "fov": 40, "resolution": [32, 32],
                      "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0]}}}
    (tmp_path / "s.json").write_text(json.dumps(doc))
    scene = api.read(str(tmp_path / "s.json"))
    c = only_curves(scene)
    assert (c.basis, c.degree, c.curve_type) == ("bspline", 2, "cylinder")
    k = np.arange(13) - np.repeat(off[:-1], np.diff(off))
    taper = 1 - (k - 0.5) / np.repeat(np.diff(off) - 1, np.diff(off))
    assert np.allclose(c.widths, 2 * radii.astype(np.float32) * taper, rtol=1e-6)
    out = api.write(scene, tmp_path / "o", "tungsten")
    back = json.loads(Path(out.main_file).read_text())
    prim = next(p for p in back["primitives"] if p["type"] == "curves")
    f = C.read_fiber(str(Path(out.main_file).parent / prim["file"]), "back")
    assert np.array_equal(f["offsets"], off)
    assert np.allclose(f["points"], pts, atol=1e-6) and np.allclose(f["widths"], c.widths / 2, rtol=1e-6)


def test_mitsuba06_hair_read(tmp_path):
    """Mitsuba 0.6 hair (hair.cpp): polylines, one world-space radius, '#'
    lines and blank lines start a new hair; read as exact cubic Bezier
    lines whose object-space width is 2 radius / scale."""
    (tmp_path / "h.txt").write_text("# a comment\n0 0 0\n1 0 0\n1 1 0\n\n5 5 5\n6 5 5\n")
    (tmp_path / "s.xml").write_text('<scene version="0.6.0"><shape type="hair"><string name="filename" value="h.txt"/>'
                                    '<float name="radius" value="0.1"/><transform name="toWorld"><scale value="2"/>'
                                    '</transform></shape></scene>')
    c = only_curves(api.read(str(tmp_path / "s.xml")))
    assert (c.basis, c.degree, c.curve_type) == ("bezier", 3, "cylinder")
    assert list(c.curve_offsets) == [0, 7, 11]
    assert np.allclose(c.points[[0, 3, 6, 7, 10]], [[0, 0, 0], [1, 0, 0], [1, 1, 0], [5, 5, 5], [6, 5, 5]])
    assert np.allclose(c.points[1], [1 / 3, 0, 0]) and np.allclose(c.widths, 0.1)


def test_straight_hair_stays_straight_hair(tmp_path):
    """Polylines read (Mitsuba 0.6 hair) are written back point for point:
    Mitsuba 3 `linearcurve` (which Mitsuba 3 loads and renders) and LuxCore
    strands, not resampled."""
    from sceneport.verify.mitsuba import render_mitsuba
    (tmp_path / "h.txt").write_text("0 -1 0\n0.2 0 0\n0 1 0\n\n0.5 -1 0\n0.5 1 0\n")
    (tmp_path / "s.xml").write_text('<scene version="0.6.0"><shape type="hair"><string name="filename" value="h.txt"/>'
                                    '<float name="radius" value="0.1"/></shape><sensor type="perspective">'
                                    '<transform name="toWorld"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>'
                                    '</transform><film type="hdrfilm"><integer name="width" value="8"/>'
                                    '<integer name="height" value="8"/></film></sensor></scene>')
    out = api.write(api.read(str(tmp_path / "s.xml")), tmp_path / "m3", "mitsuba-3")
    assert 'type="linearcurve"' in Path(out.main_file).read_text()
    p, r, off = C.read_mitsuba_curves(next(f for f in out.files if f.endswith(".txt")), 2, "back")
    assert list(off) == [0, 3, 5] and np.allclose(p[1], [0.2, 0, 0]) and np.allclose(r, 0.1)
    assert render_mitsuba(out.main_file, width=8, spp=1).image.shape[:2] == (8, 8)
    lc = api.write(api.read(str(tmp_path / "s.xml")), tmp_path / "lc", "luxcore")
    d = C.read_cyhair(next(f for f in lc.files if f.endswith(".hair")), "back")
    assert list(d["offsets"]) == [0, 3, 5] and np.allclose(d["thickness"], 0.2)


def test_tungsten_hair_file_thickness_is_a_radius(tmp_path):
    """Tungsten reads a Cem Yuksel .hair file's thickness as the node radius
    (CurveIO.cpp loadHair), where LuxCore takes half of it (strands.cpp)."""
    pts, widths, off = _curves_sample(9)
    C.write_cyhair(str(tmp_path / "h.hair"), pts, widths, off)
    doc = {"primitives": [{"type": "curves", "file": "h.hair", "curve_thickness": 0.05}],
           "camera": {"type": "pinhole", "resolution": [8, 8]}}
    (tmp_path / "a.json").write_text(json.dumps(doc))
    assert np.allclose(only_curves(api.read(str(tmp_path / "a.json"))).widths, 0.1)  # override: 2 x 0.05
    del doc["primitives"][0]["curve_thickness"]
    (tmp_path / "b.json").write_text(json.dumps(doc))
    scene = api.read(str(tmp_path / "b.json"))
    c = only_curves(scene)
    assert np.allclose(c.widths, 2 * widths.astype(np.float32), rtol=1e-6)
    assert any("hair BCSDF" in d.message for d in scene.diagnostics.by_code("approximated"))


def test_tungsten_curve_modes_and_subsample(tmp_path):
    """Curves.cpp modes: bcsdf_cylinder faces the ray (pbrt's flat),
    ribbon's random normals are not kept (approximated); subsample drops
    that fraction of the curves at random (approximated: other curves)."""
    n = 200
    pts = np.random.default_rng(10).normal(size=(3 * n, 3))
    C.write_fiber(str(tmp_path / "h.fiber"), pts, np.full(3 * n, 0.01), np.arange(0, 3 * n + 1, 3))
    for mode, ctype in (("bcsdf_cylinder", "flat"), ("ribbon", "flat"), ("half_cylinder", "cylinder")):
        doc = {"primitives": [{"type": "curves", "file": "h.fiber", "mode": mode, "subsample": 0.25}],
               "camera": {"type": "pinhole", "resolution": [8, 8]}}
        (tmp_path / f"{mode}.json").write_text(json.dumps(doc))
        scene = api.read(str(tmp_path / f"{mode}.json"))
        c = only_curves(scene)
        kept = len(c.curve_offsets) - 1
        assert c.curve_type == ctype and 0.6 * n < kept < 0.9 * n
        notes = " ".join(d.message for d in scene.diagnostics.by_code("approximated"))
        assert "subsample" in notes and (("ribbon" in notes) == (mode == "ribbon"))


def test_tungsten_obj_curves(tmp_path):
    """Tungsten's OBJ curves (ObjLoader.cpp): `l` segments that share a
    vertex are one curve, with a mirrored node 2 p0 - p1 added at each end,
    radius 0.01; negative indices count back from the last vertex."""
    (tmp_path / "c.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 1 0\nl 1 2\nl 2 3 4\n"
                                    "v 5 5 5\nv 6 5 5\nv 7 6 5\nl -3 -2 -1\n")
    doc = {"primitives": [{"type": "curves", "file": "c.obj"}], "camera": {"type": "pinhole", "resolution": [8, 8]}}
    (tmp_path / "s.json").write_text(json.dumps(doc))
    c = only_curves(api.read(str(tmp_path / "s.json")))
    assert list(c.curve_offsets) == [0, 6, 11]
    assert np.allclose(c.points[:6], [[-1, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0], [4, 2, 0]])
    assert np.allclose(c.points[6:], [[4, 5, 5], [5, 5, 5], [6, 5, 5], [7, 6, 5], [8, 7, 5]])
    assert np.allclose(c.widths, 0.02)


def test_luxcore_strands_read(tmp_path):
    """LuxCore strands (strands.cpp): radius = thickness / 2; solid
    tessellation joins the points straight, the adaptive ones follow a
    Catmull-Rom spline through them: both pass through every point."""
    pts, widths, off = _curves_sample(8)
    C.write_cyhair(str(tmp_path / "h.hair"), pts, widths, off)
    for tess in ("solid", "solidadaptive"):
        (tmp_path / f"{tess}.scn").write_text(
            "scene.camera.lookat.orig = 0 0 5\nscene.camera.lookat.target = 0 0 0\nscene.camera.up = 0 1 0\n"
            "scene.materials.m.type = matte\nscene.materials.m.kd = 0.5\n"
            f'scene.shapes.h.type = strands\nscene.shapes.h.file = "h.hair"\n'
            f"scene.shapes.h.tessellation.type = {tess}\n"
            "scene.objects.h.shape = h\nscene.objects.h.material = m\n")
        c = only_curves(api.read(str(tmp_path / f"{tess}.scn")))
        assert c.curve_type == "cylinder"
        # the Bezier end points of each piece are the file's points
        o = c.curve_offsets
        ends = np.concatenate([np.arange(o[i], o[i + 1], 3) for i in range(len(o) - 1)])
        assert np.allclose(c.points[ends], pts.astype(np.float32), atol=1e-6)
        assert np.allclose(c.widths[ends], widths.astype(np.float32), atol=1e-6)


# ------------------------------------------------------------ renders

def coverage(img: np.ndarray) -> np.ndarray:
    """Pixels where a black curve hides the white emitting wall."""
    return img[..., :3].mean(-1) < 0.5


def centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([ys.mean(), xs.mean()])


def test_five_curves_render_alike_in_rs_pbrt_mitsuba3_and_luxcore(tmp_path):
    """pbrt-v3 curves rendered by rs_pbrt, and converted to Mitsuba 3
    (bsplinecurve) and LuxCore (strands): the same pixels are covered.
    Bounds: coverage within 10% and silhouettes differing on < 5% of the
    pixels (measured: 0.239 rs_pbrt, 0.243 Mitsuba, 0.245 LuxCore; 1.4% of
    the pixels differ Mitsuba vs rs_pbrt); for LuxCore after the best shift
    of at most one pixel, since its image sits about a pixel lower than the
    others' (a triangle shows the same: a camera matter, not the curves)."""
    require_rs_pbrt()
    lux = require_pyluxcore()
    from sceneport.verify.mitsuba import render_mitsuba
    from sceneport.verify.rs_pbrt import render_rs_pbrt
    src = five_curves_pbrt(tmp_path / "src")
    scene = api.read(str(src))
    v3 = api.write(scene, tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt")
    ref, _ = render_rs_pbrt(v3.main_file, tmp_path / "rs", width=32, spp=16)
    m3 = api.write(api.read(str(src)), tmp_path / "m3", "mitsuba-3")
    mi = render_mitsuba(m3.main_file, width=32, spp=16).image
    lc = api.write(api.read(str(src)), tmp_path / "lc", "luxcore")
    lx = lux.render(lc.main_file, width=32, height=32, spp=16).image
    r, m, lmask = coverage(ref), coverage(mi), coverage(lx)
    assert 0.15 < r.mean() < 0.35  # the curves are there, a few % of the image wide
    assert abs(m.mean() - r.mean()) < 0.1 * r.mean()
    assert abs(lmask.mean() - r.mean()) < 0.1 * r.mean()
    assert (m ^ r).mean() < 0.05
    assert np.abs(centroid(m) - centroid(r)).max() < 0.5
    best = min((np.roll(lmask, dy, axis=0) ^ r).mean() for dy in (-1, 0, 1))
    assert best < 0.05
    assert np.abs(centroid(lmask) - centroid(r)).max() < 1.5


def test_curve_widths_follow_the_transform_in_mitsuba3(tmp_path):
    """pbrt widths are scaled by the shape's transform; Mitsuba 3's radii are
    not (bsplinecurve.cpp): the same curves given twice larger under a Scale
    0.5 cover exactly the same pixels in Mitsuba 3."""
    from sceneport.verify.mitsuba import render_mitsuba
    masks = []
    for k in (1.0, 2.0):
        src = five_curves_pbrt(tmp_path / f"s{k}", scale=k)
        out = api.write(api.read(str(src)), tmp_path / f"m{k}", "mitsuba-3")
        masks.append(coverage(render_mitsuba(out.main_file, width=32, spp=16).image))
    assert masks[0].mean() > 0.15 and (masks[0] ^ masks[1]).mean() < 0.01


def test_tungsten_fiber_renders_in_mitsuba3_where_the_curves_are(tmp_path):
    """Tungsten quadratic b-spline hair from a .fiber file, converted to
    Mitsuba 3 (exact cubic b-splines): the covered pixels are those whose
    centre lies within the radius of the curves evaluated here with
    Tungsten's own basis (the curves lie in a plane facing the camera, so
    the projection is a uniform scale). Bound: < 5% of the pixels differ
    (mirror-free check: the layout is not symmetric). rs_pbrt 0.9.12 panics
    on some of these segments (Bsdf::new, a zero dpdu), so it is not used."""
    from sceneport.verify.mitsuba import render_mitsuba
    nodes, counts = [], []
    for i, x in enumerate(np.linspace(-1.2, 1.2, 5)):
        b = 0.3 if i % 2 else -0.3
        nodes += [[x, -1.8, 0], [x + b, -0.6, 0], [x - b, 0.6, 0], [x, 1.8, 0]]
        counts.append(4)
    nodes = np.array(nodes)
    radius = 0.12
    C.write_fiber(str(tmp_path / "hair.fiber"), nodes, np.full(len(nodes), radius),
                  np.concatenate([[0], np.cumsum(counts)]))
    doc = {"bsdfs": [{"name": "black", "type": "lambert", "albedo": 0.0}],
           # Quad.cpp: the quad's normal is its +y, turned here to face the camera on +z
           "primitives": [{"type": "quad", "bsdf": "black", "emission": 1.0,
                           "transform": [8, 0, 0, 0, 0, 0, -8, 0, 0, 1, 0, -1, 0, 0, 0, 1]},
                          {"type": "curves", "file": "hair.fiber", "bsdf": "black"}],
           "camera": {"type": "pinhole", "fov": 40, "resolution": [32, 32],
                      "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0]}},
           "integrator": {"type": "path_tracer", "max_bounces": 2}, "renderer": {"spp": 16}}
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    m3 = api.write(api.read(str(tmp_path / "scene.json")), tmp_path / "m3", "mitsuba-3")
    m = coverage(render_mitsuba(m3.main_file, width=32, spp=16).image)
    # expected: pixel centres on the plane z = 0 (seen from z = 5, 40 degrees)
    half = 5 * np.tan(np.radians(20))
    c = (np.arange(32) + 0.5) / 32 * 2 - 1
    px, py = np.meshgrid(c * half, -c * half)  # image right = +x, top = +y
    axis = np.concatenate([bspline2_at(nodes[4 * k:4 * k + 4, :2], np.linspace(0, 1, 400)) for k in range(5)])
    d = np.sqrt((px[..., None] - axis[:, 0]) ** 2 + (py[..., None] - axis[:, 1]) ** 2).min(-1)
    want = d < radius
    assert 0.1 < want.mean() < 0.4
    assert abs(m.mean() - want.mean()) < 0.1 * want.mean()
    assert (m ^ want).mean() < 0.05


# ------------------------------------------------------------ bad input

def test_curve_with_too_few_points_is_located(tmp_path):
    line = convert_bad(tmp_path, {"s.pbrt": PBRT_HEAD + 'Shape "curve" "point P" [ 0 0 0 1 0 0 2 0 0 ]\nWorldEnd\n'},
                       "s.pbrt")
    assert line == "s.pbrt:12:1: error: curve: it has 3 control points: a degree 3 Bezier curve needs 4 + n * 3"


def test_truncated_fiber_is_located(tmp_path):
    pts, radii, off = _curves_sample()
    C.write_fiber(str(tmp_path / "h.fiber"), pts, radii, off)
    data = (tmp_path / "h.fiber").read_bytes()
    doc = {"primitives": [{"type": "curves", "file": "h.fiber"}],
           "camera": {"type": "pinhole", "resolution": [8, 8]}}
    line = convert_bad(tmp_path, {"h.fiber": data[:150], "s.json": json.dumps(doc)}, "s.json")
    # a binary file has no lines: the file and the byte offset
    assert line.startswith("h.fiber: error:") and "truncated" in line and "at byte 108" in line, line


def test_bad_mitsuba_curve_file_is_located(tmp_path):
    xml = ('<scene version="3.0.0"><shape type="bsplinecurve"><string name="filename" value="c.txt"/></shape>'
           '</scene>')
    line = convert_bad(tmp_path, {"c.txt": "0 0 0 1\n1 0 0 1\n2 0 1\n3 0 0 1\n", "s.xml": xml}, "s.xml")
    assert "c.txt:3:1" in line and "3 numbers" in line, line
    line = convert_bad(tmp_path / "b", {"c.txt": "0 0 0 1\n1 0 0 1\n2 0 0 1\n3 0 0 1\n\n0 0 0 1\n1 1 1 1\n2 2 2 1\n",
                                        "s.xml": xml}, "s.xml")
    assert "c.txt:6:1" in line and "at least 4" in line, line


def test_truncated_hair_is_located(tmp_path):
    pts, widths, off = _curves_sample()
    C.write_cyhair(str(tmp_path / "h.hair"), pts, widths, off)
    (tmp_path / "t.hair").write_bytes((tmp_path / "h.hair").read_bytes()[:200])
    with pytest.raises(SceneError) as e:
        C.read_cyhair(str(tmp_path / "t.hair"), "t.hair")
    assert "truncated in the points array" in str(e.value) and "t.hair" in str(e.value)

"""Curves: basis conversions and the curve files of each renderer.

Canonical curves (scene/shapes.py `Curves`) keep the authored basis (pbrt's
"bezier" or "bspline", degree 2 or 3), the control points of many curves in one
array with `curve_offsets`, and full widths per control point or per curve end.

Bases, from the renderers' sources:
- pbrt-v3 src/shapes/curve.cpp / pbrt-v4 src/pbrt/shapes.cpp `Curve::Create`:
  a Bezier curve of degree d has d + 1 + k d points (segments share their end
  points); a uniform b-spline has at least d + 1 (n - d segments). Both are
  turned into cubic Bezier segments (degree 2 elevated), and the width goes
  linearly from width0 to width1 across the segments.
- mitsuba3 src/shapes/bsplinecurve.cpp: uniform cubic b-splines (Embree's
  ROUND_BSPLINE), a radius per control point in the same basis; linearcurve.cpp:
  polylines.
- tungsten src/core/math/BSpline.hpp `quadratic`: uniform quadratic b-splines,
  a radius (`w`) per node (src/core/primitives/Curves.cpp compares the ray's
  distance to the axis with `w`).

Cubic Bezier and uniform cubic b-spline segments span the same cubic
polynomials, so one changes into the other exactly by a 4x4 matrix; a linear
width along a pbrt curve is given exactly by per-point widths at the Greville
abscissae (the average of each point's knots).

Files (each reader raises SceneError with the file and the line, or the byte
offset for binary files):
- Mitsuba 3 `bsplinecurve`/`linearcurve`: text, ``x y z radius`` a line, an
  empty line starts a new curve.
- Mitsuba 0.6 `hair` (src/shapes/hair.cpp): text, ``x y z`` a line, a line that
  is not three numbers (empty, or starting with '#') starts a new hair; or
  ``BINARY_HAIR``, uint32 vertex count, float32 xyz with a +inf before each
  new hair. One radius for the whole shape (the plugin's `radius`).
- Cem Yuksel's `.hair` (cyHair; read by LuxCore `strands`, LuxRender v1
  `hairfile` and Tungsten): a 128-byte header, then uint16 segments per strand,
  float32 points, thickness, transparency, colours, as its flags say.
- Tungsten `.fiber` (src/core/io/CurveIO.cpp `Fiber`): a 40-byte header, then
  attributes (`num_vertices` uint16 per curve, `position` float3, `width`
  float per vertex), each with its own descriptor, ended by a zero length.
"""

from __future__ import annotations

import io
import struct

import numpy as np

from ..diagnostics import SceneError, SourceLoc

# ------------------------------------------------------------------ bases

# Rows: Bezier points of one segment from its 4 uniform cubic b-spline points
# (pbrt-v4 util/math.h CubicBSplineToBezier: (p0 + 4 p1 + p2)/6, (2 p1 + p2)/3, ...).
BEZIER_FROM_BSPLINE3 = np.array([[1, 4, 1, 0], [0, 4, 2, 0], [0, 2, 4, 0], [0, 1, 4, 1]], dtype=np.float64) / 6.0
BSPLINE3_FROM_BEZIER = np.linalg.inv(BEZIER_FROM_BSPLINE3)
# Quadratic uniform b-spline -> quadratic Bezier (pbrt-v4 QuadraticBSplineToBezier),
# quadratic -> cubic Bezier (degree elevation, ElevateQuadraticBezierToCubic).
BEZIER2_FROM_BSPLINE2 = np.array([[0.5, 0.5, 0], [0, 1, 0], [0, 0.5, 0.5]], dtype=np.float64)
CUBIC_FROM_QUADRATIC = np.array([[1, 0, 0], [1 / 3, 2 / 3, 0], [0, 2 / 3, 1 / 3], [0, 0, 1]], dtype=np.float64)


def offsets_of(points, curve_offsets) -> np.ndarray:
    """The curve starts of canonical curves (one curve when None)."""
    if points is None or len(points) == 0:
        raise SceneError("curves without control points cannot be written")
    n = len(points)
    if curve_offsets is None:
        return np.array([0, n], dtype=np.int64)
    return np.asarray(curve_offsets, dtype=np.int64)


def segment_counts(counts: np.ndarray, basis: str, degree: int) -> np.ndarray:
    """Segments of each curve from its number of control points; ValueError
    with the rule pbrt states when a count is wrong."""
    if basis not in ("bezier", "bspline"):
        raise ValueError(f"basis \"{basis}\": only \"bezier\" and \"bspline\" are known")
    if degree not in (2, 3):
        raise ValueError(f"degree {degree}: only degree 2 and 3 curves exist in pbrt")
    counts = np.asarray(counts, dtype=np.int64)
    if basis == "bezier":
        bad = (counts < degree + 1) | ((counts - 1 - degree) % degree != 0)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"curve {i} has {int(counts[i])} control points: a degree {degree} Bezier curve needs "
                             f"{degree + 1} + n * {degree}")
        return (counts - 1) // degree
    bad = counts < degree + 1
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"curve {i} has {int(counts[i])} control points: a degree {degree} b-spline needs at "
                         f"least {degree + 1}")
    return counts - degree


def segment_count(n: int, basis: str, degree: int) -> int:
    """segment_counts for one curve (no numpy: a pbrt file has one statement
    per curve)."""
    if basis not in ("bezier", "bspline") or degree not in (2, 3):
        return int(segment_counts([n], basis, degree)[0])  # raises the message
    if basis == "bezier":
        if n < degree + 1 or (n - 1 - degree) % degree:
            raise ValueError(f"it has {n} control points: a degree {degree} Bezier curve needs "
                             f"{degree + 1} + n * {degree}")
        return (n - 1) // degree
    if n < degree + 1:
        raise ValueError(f"it has {n} control points: a degree {degree} b-spline needs at least {degree + 1}")
    return n - degree


def _segment_index(offsets: np.ndarray, basis: str, degree: int):
    """(S, degree + 1) control point indices of every segment, the curve of
    each segment, and the segments per curve."""
    counts = np.diff(offsets)
    nseg = segment_counts(counts, basis, degree)
    curve = np.repeat(np.arange(len(nseg)), nseg)
    first = np.concatenate([[0], np.cumsum(nseg)[:-1]]) if len(nseg) else np.zeros(0, np.int64)
    local = np.arange(len(curve)) - np.repeat(first, nseg)  # segment number within its curve
    step = degree if basis == "bezier" else 1
    start = offsets[:-1][curve] + step * local
    return start[:, None] + np.arange(degree + 1)[None, :], curve, nseg


def bezier_segments(values, offsets, basis: str, degree: int):
    """Every segment as cubic Bezier control values: (S, 4, c) for (n, c)
    values (positions, or widths as (n, 1)); plus the curve of each segment and
    the segments per curve."""
    v = np.asarray(values, dtype=np.float64)
    idx, curve, nseg = _segment_index(offsets, basis, degree)
    seg = v[idx]  # (S, d + 1, c)
    if basis == "bspline":
        m = BEZIER_FROM_BSPLINE3 if degree == 3 else BEZIER2_FROM_BSPLINE2
        seg = np.einsum("ij,sjc->sic", m, seg)
    if degree == 2:
        seg = np.einsum("ij,sjc->sic", CUBIC_FROM_QUADRATIC, seg)
    return seg, curve, nseg


def point_widths(c) -> np.ndarray:
    """Full width per control point of canonical Curves `c`: its `widths`, or
    pbrt's width0 -> width1 put exactly on the control points."""
    if c.widths is not None:
        return np.asarray(c.widths, dtype=np.float64).reshape(-1)
    return greville_widths(offsets_of(c.points, c.curve_offsets), c.basis, c.degree, c.width0, c.width1)


def greville_widths(offsets, basis: str, degree: int, w0, w1) -> np.ndarray:
    """Per control point widths that give, in the curve's own basis, the
    width going linearly from w0 to w1 (scalars or one per curve) along each
    curve: the linear function's values at the Greville abscissae (the
    average of each point's knots)."""
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    nseg = segment_counts(counts, basis, degree)
    k = np.arange(offsets[-1]) - np.repeat(offsets[:-1], counts)  # index within the curve
    ns = np.repeat(nseg, counts).astype(np.float64)
    if basis == "bezier":
        g = k / (degree * ns)
    else:  # uniform knots: point k's Greville abscissa is k - (d - 1)/2 segments
        g = (k - (degree - 1) / 2.0) / ns
    w0 = np.broadcast_to(np.asarray(w0, np.float64), counts.shape)
    w1 = np.broadcast_to(np.asarray(w1, np.float64), counts.shape)
    return np.repeat(w0, counts) + np.repeat(w1 - w0, counts) * g


def end_widths(points, widths, offsets, basis: str, degree: int):
    """Per curve (width at its start, width at its end, whether the widths
    are linear along the curve, i.e. pbrt's width0/width1 say them exactly)."""
    segs, curve, nseg = bezier_segments(np.asarray(widths, np.float64).reshape(-1, 1), offsets, basis, degree)
    last = np.cumsum(nseg) - 1
    first = last - nseg + 1
    w0, w1 = segs[first, 0, 0], segs[last, 3, 0]
    # linear in the curve parameter: each segment's Bezier widths at the thirds
    local = np.arange(len(curve)) - np.repeat(first, nseg)
    u = (local[:, None] + np.arange(4)[None, :] / 3.0) / nseg[curve][:, None]
    expect = w0[curve][:, None] + (w1 - w0)[curve][:, None] * u
    err = np.abs(segs[:, :, 0] - expect)
    scale = np.maximum(np.abs(expect), 1e-12)
    bad = np.zeros(len(nseg), dtype=bool)
    np.logical_or.at(bad, curve, (err > 1e-6 * scale).any(axis=1))
    return w0, w1, ~bad


def to_cubic_bspline(points, widths, offsets, basis: str, degree: int):
    """Uniform cubic b-spline curves that are the same curves: unchanged when
    they are cubic b-splines, else one 4-point curve per segment (exact).
    Returns (points (m, 3), widths (m,), offsets)."""
    if basis == "bspline" and degree == 3:
        return np.asarray(points, np.float64), np.asarray(widths, np.float64), np.asarray(offsets, np.int64)
    values = np.column_stack([np.asarray(points, np.float64), np.asarray(widths, np.float64)])
    segs, _, _ = bezier_segments(values, offsets, basis, degree)
    spl = np.einsum("ij,sjc->sic", BSPLINE3_FROM_BEZIER, segs).reshape(-1, 4)
    return spl[:, :3], spl[:, 3], np.arange(0, len(spl) + 1, 4, dtype=np.int64)


def polyline_to_bezier(points, widths, offsets):
    """Polylines (Mitsuba's linearcurve and 0.6 hair) as the cubic Bezier
    curves that are the same lines: each straight piece p -> q gets the inner
    points at 1/3 and 2/3 (exact, widths too). Returns (points, widths, offsets)."""
    v = np.column_stack([np.asarray(points, np.float64), np.asarray(widths, np.float64)])
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    last = np.zeros(len(v), dtype=bool)
    last[offsets[1:] - 1] = True
    a = v[~last]  # every point that starts a piece
    b = v[np.flatnonzero(~last) + 1]
    inner = np.stack([a, a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0], axis=1).reshape(-1, 4)
    pieces = counts - 1
    ends = v[offsets[1:] - 1]
    out = np.insert(inner, np.cumsum(pieces) * 3, ends, axis=0)
    new_offsets = np.concatenate([[0], np.cumsum(3 * pieces + 1)]).astype(np.int64)
    return out[:, :3], out[:, 3], new_offsets


def as_polylines(points, widths, offsets, basis: str, degree: int):
    """(points, widths, offsets) of the polylines the curves are, when every
    segment is a straight piece with evenly spaced inner points (what
    polyline_to_bezier makes of Mitsuba's and LuxCore's straight hair); None
    otherwise. Lets a writer give such curves back as they were read."""
    values = np.column_stack([np.asarray(points, np.float64), np.asarray(widths, np.float64)])
    segs, curve, nseg = bezier_segments(values, offsets, basis, degree)
    a, d = segs[:, 0], segs[:, 3]
    tol = 1e-9 * max(1.0, float(np.abs(values).max()))
    if (np.abs(segs[:, 1] - (a + (d - a) / 3.0)).max(initial=0) > tol
            or np.abs(segs[:, 2] - (a + 2.0 * (d - a) / 3.0)).max(initial=0) > tol):
        return None
    ends = segs[np.cumsum(nseg) - 1, 3]
    out = np.insert(a, np.cumsum(nseg), ends, axis=0)
    return out[:, :3], out[:, 3], np.concatenate([[0], np.cumsum(nseg + 1)]).astype(np.int64)


def catmull_rom_to_bezier(points, widths, offsets):
    """LuxCore's adaptive strands (slg/shapes/strands.cpp CatmullRomCurve):
    a uniform Catmull-Rom spline through the points, its end points doubled,
    a straight line for two points; as the cubic Bezier curves that are the
    same: piece p1 -> p2 has inner points p1 + (p2 - p0)/6 and p2 - (p3 - p1)/6.
    Returns (points, widths, offsets)."""
    v = np.column_stack([np.asarray(points, np.float64), np.asarray(widths, np.float64)])
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    last = np.zeros(len(v), dtype=bool)
    last[offsets[1:] - 1] = True
    i1 = np.flatnonzero(~last)  # start of each piece
    first = np.zeros(len(v), dtype=bool)
    first[offsets[:-1]] = True
    i0 = np.where(first[i1], i1, i1 - 1)  # EvaluatePoint: segment 0 uses points[0] twice
    i2 = i1 + 1
    i3 = np.where(last[i2], i2, i2 + 1)  # and the last segment the last point twice
    p0, p1, p2, p3 = v[i0], v[i1], v[i2], v[i3]
    two = np.repeat(counts == 2, counts)[i1][:, None]  # count == 2: (1 - t) p0 + t p1
    b1 = np.where(two, p1 + (p2 - p1) / 3.0, p1 + (p2 - p0) / 6.0)
    b2 = np.where(two, p1 + 2.0 * (p2 - p1) / 3.0, p2 - (p3 - p1) / 6.0)
    inner = np.stack([p1, b1, b2], axis=1).reshape(-1, 4)
    pieces = counts - 1
    out = np.insert(inner, np.cumsum(pieces) * 3, v[offsets[1:] - 1], axis=0)
    new_offsets = np.concatenate([[0], np.cumsum(3 * pieces + 1)]).astype(np.int64)
    return out[:, :3], out[:, 3], new_offsets


def evaluate_bezier(segs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cubic Bezier segments (S, 4, c) at parameters t (m,): (S, m, c)."""
    t = np.asarray(t, np.float64)[None, :, None]
    s = 1.0 - t
    return (s ** 3 * segs[:, None, 0] + 3 * s * s * t * segs[:, None, 1] + 3 * s * t * t * segs[:, None, 2]
            + t ** 3 * segs[:, None, 3])


def to_polylines(points, widths, offsets, basis: str, degree: int, per_segment: int = 8):
    """Polylines through points of the curves: `per_segment` straight pieces
    per cubic segment (an approximation, for renderers with linear segments
    only). Returns (points, widths, offsets)."""
    values = np.column_stack([np.asarray(points, np.float64), np.asarray(widths, np.float64)])
    segs, curve, nseg = bezier_segments(values, offsets, basis, degree)
    body = evaluate_bezier(segs, np.arange(per_segment) / per_segment).reshape(-1, 4)
    last = np.cumsum(nseg) - 1
    ends = segs[last, 3]  # t = 1 of each curve's last segment
    where = np.cumsum(nseg) * per_segment  # after each curve's rows
    out = np.insert(body, where, ends, axis=0)
    new_offsets = np.concatenate([[0], np.cumsum(nseg * per_segment + 1)]).astype(np.int64)
    return out[:, :3], out[:, 3], new_offsets


def to_quadratic_bspline(points, widths, offsets, basis: str, degree: int, per_segment: int = 8):
    """Uniform quadratic b-spline curves (Tungsten's) for the curves:
    unchanged when they are such curves (exact), else with nodes at points
    sampled on the curve (an approximation: the b-spline passes through the
    midpoints of the samples, tangent to their polyline) and each end node
    doubled, so that it starts and ends where the curve does (a quadratic
    b-spline segment starts at the mean of its first two nodes). Returns
    (points, widths, offsets, exact)."""
    if basis == "bspline" and degree == 2:
        return (np.asarray(points, np.float64), np.asarray(widths, np.float64), np.asarray(offsets, np.int64),
                True)
    p, w, off = to_polylines(points, widths, offsets, basis, degree, per_segment)
    v = np.column_stack([p, w])
    heads, tails = v[off[:-1]], v[off[1:] - 1]
    v = np.insert(v, off[1:], tails, axis=0)  # after each curve (original positions)
    v = np.insert(v, off[:-1] + np.arange(len(off) - 1), heads, axis=0)  # before each, shifted by the tails
    new_off = off + 2 * np.arange(len(off))
    return v[:, :3], v[:, 3], new_off.astype(np.int64), False


# ------------------------------------------------------------------ text files

def _fmt_rows(rows: np.ndarray) -> list[str]:
    buf = io.StringIO()
    np.savetxt(buf, rows, fmt="%.9g")
    return buf.getvalue().splitlines()


def write_point_lines(path: str, values: np.ndarray, offsets: np.ndarray) -> None:
    """Rows of numbers a line, an empty line between curves (Mitsuba 3 curve
    files with radius, Mitsuba 0.6 hair files without)."""
    lines = np.array(_fmt_rows(np.asarray(values, np.float64)), dtype=object)
    lines = np.insert(lines, np.asarray(offsets[1:-1], np.int64), "")
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write("\n".join(lines.tolist()))
        f.write("\n")


def read_point_lines(path: str, ncols: int, what: str, comments: bool = False):
    """(values (n, ncols), offsets) of a file of `ncols` numbers a line where
    an empty line (or, with `comments`, a '#' line) starts a new curve."""
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        raise SceneError(f"{what}: cannot read the file: {e.strerror}", SourceLoc(path)) from None
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    tokens = [ln.split() for ln in lines]
    is_break = [not t or (comments and t[0].startswith("#")) for t in tokens]
    data_rows = [t for t, b in zip(tokens, is_break) if not b]
    if not data_rows:
        raise SceneError(f"{what}: no control points in the file", SourceLoc(path, 1, 1))
    bad = [i for i, (t, b) in enumerate(zip(tokens, is_break)) if not b and len(t) != ncols]
    if bad:
        i = bad[0]
        raise SceneError(f"{what}: line has {len(tokens[i])} numbers, {ncols} expected", SourceLoc(path, i + 1, 1))
    try:
        values = np.array(data_rows, dtype=np.float64)
    except ValueError:
        for i, (t, b) in enumerate(zip(tokens, is_break)):
            if b:
                continue
            try:
                [float(x) for x in t]
            except ValueError:
                raise SceneError(f"{what}: not a number in '{lines[i].strip()[:40]}'",
                                 SourceLoc(path, i + 1, 1)) from None
        raise
    # a new curve starts at each data line that follows a break (or the file start)
    flags = np.array(is_break, dtype=bool)
    prev_break = np.concatenate([[True], flags[:-1]])
    starts_line = ~flags & prev_break
    row_of_line = np.cumsum(~flags) - 1
    starts = row_of_line[starts_line]
    offsets = np.concatenate([starts, [len(values)]]).astype(np.int64)
    if not np.isfinite(values).all():
        row = int(np.argmax(~np.isfinite(values).all(axis=1)))
        line = int(np.flatnonzero(~flags)[row])
        raise SceneError(f"{what}: a control point is not finite", SourceLoc(path, line + 1, 1))
    return values, offsets


def first_line_of_curve(path: str, curve: int) -> int:
    """1-based line of the first point of curve `curve` in a point-lines file
    (for error messages only)."""
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        lines = f.read().split("\n")
    seen, prev_blank = -1, True
    for i, ln in enumerate(lines):
        blank = not ln.split()
        if not blank and prev_blank:
            seen += 1
            if seen == curve:
                return i + 1
        prev_blank = blank
    return 1


def write_mitsuba_curves(path: str, points, radii, offsets) -> None:
    write_point_lines(path, np.column_stack([np.asarray(points, np.float64), np.asarray(radii, np.float64)]),
                      np.asarray(offsets, np.int64))


def read_mitsuba_curves(path: str, min_points: int, what: str):
    """(points, radii, offsets) of a Mitsuba 3 bsplinecurve/linearcurve file;
    each curve needs `min_points` (4 for bsplinecurve, 2 for linearcurve:
    mitsuba3 src/shapes/bsplinecurve.cpp, linearcurve.cpp)."""
    values, offsets = read_point_lines(path, 4, what)
    counts = np.diff(offsets)
    short = np.flatnonzero(counts < min_points)
    if len(short):
        i = int(short[0])
        raise SceneError(f"{what}: curve {i} has {int(counts[i])} control points, at least {min_points} needed",
                         SourceLoc(path, first_line_of_curve(path, i), 1))
    return values[:, :3], values[:, 3], offsets


_BINARY_HAIR = b"BINARY_HAIR"


def read_mitsuba_hair(path: str, what: str):
    """(points, offsets) of a Mitsuba 0.6 hair file (ASCII or BINARY_HAIR)."""
    with open(path, "rb") as f:
        head = f.read(len(_BINARY_HAIR))
        if head != _BINARY_HAIR:
            values, offsets = read_point_lines(path, 3, what, comments=True)
            return values, offsets
        raw = f.read()
    if len(raw) < 4:
        raise SceneError(f"{what}: truncated BINARY_HAIR header (byte {len(head) + len(raw)})", SourceLoc(path))
    (count,) = struct.unpack_from("<I", raw)
    data = np.frombuffer(raw, dtype="<f4", offset=4)
    inf = np.isinf(data) & (data > 0)
    pos = data[~inf]
    if len(pos) < 3 * count:
        raise SceneError(f"{what}: truncated: {count} vertices announced, {len(pos) // 3} present "
                         f"(file ends at byte {11 + len(raw)})", SourceLoc(path))
    # hair.cpp: a +inf before a vertex starts a new hair; the first vertex always does
    before = np.cumsum(~inf) - 1  # value index of each float
    starts = np.unique(np.concatenate([[0], (before[inf] + 1) // 3]))
    starts = starts[starts < count]
    pts = pos[:3 * count].reshape(-1, 3).astype(np.float64)
    return pts, np.concatenate([starts, [count]]).astype(np.int64)


def write_mitsuba_hair(path: str, points, offsets) -> None:
    write_point_lines(path, np.asarray(points, np.float64), np.asarray(offsets, np.int64))


# ------------------------------------------------------------------ cyHair .hair

_HAIR_HEADER = struct.Struct("<4sIII I f f 3f 88s")  # 128 bytes (cyHairFile.h)
_HAS_SEGMENTS, _HAS_POINTS, _HAS_THICKNESS, _HAS_TRANSPARENCY, _HAS_COLOR = 0x1, 0x2, 0x4, 0x8, 0x10


def read_cyhair(path: str, what: str) -> dict:
    """Cem Yuksel's .hair file: {points (n, 3), offsets, thickness (n,) or a
    default float, colors or None}. Thickness is returned as stored; what it
    means is the reader's (LuxCore strands.cpp: radius = thickness / 2;
    Tungsten CurveIO.cpp loadHair: the node radius = thickness)."""
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < _HAIR_HEADER.size:
        raise SceneError(f"{what}: truncated header ({len(raw)} of {_HAIR_HEADER.size} bytes)", SourceLoc(path))
    (magic, nstrands, npoints, flags, dseg, dthick, _dtransp, _r, _g, _b, _info) = _HAIR_HEADER.unpack_from(raw)
    if magic != b"HAIR":
        raise SceneError(f"{what}: not a .hair file (no 'HAIR' signature)", SourceLoc(path))
    if not flags & _HAS_POINTS:
        raise SceneError(f"{what}: the file has no point array", SourceLoc(path))
    pos = _HAIR_HEADER.size

    def take(dtype, count, label):
        nonlocal pos
        size = np.dtype(dtype).itemsize * count
        if pos + size > len(raw):
            raise SceneError(f"{what}: truncated in the {label} array (needs bytes {pos}..{pos + size}, "
                             f"file has {len(raw)})", SourceLoc(path))
        a = np.frombuffer(raw, dtype=dtype, count=count, offset=pos)
        pos += size
        return a

    if flags & _HAS_SEGMENTS:
        segs = take("<u2", nstrands, "segments").astype(np.int64)
    else:
        segs = np.full(nstrands, dseg, dtype=np.int64)
    counts = segs + 1
    if int(counts.sum()) != npoints:
        raise SceneError(f"{what}: the strands have {int(counts.sum())} points, the header says {npoints}",
                         SourceLoc(path))
    pts = take("<f4", 3 * npoints, "points").reshape(-1, 3).astype(np.float64)
    thick = take("<f4", npoints, "thickness").astype(np.float64) if flags & _HAS_THICKNESS else float(dthick)
    if flags & _HAS_TRANSPARENCY:
        take("<f4", npoints, "transparency")
    colors = take("<f4", 3 * npoints, "colours").reshape(-1, 3).astype(np.float64) if flags & _HAS_COLOR else None
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return {"points": pts, "offsets": offsets, "thickness": thick, "colors": colors,
            "transparency": bool(flags & _HAS_TRANSPARENCY)}


def write_cyhair(path: str, points, thickness, offsets, info: str = "written by sceneport") -> None:
    """Segments, points and thickness arrays (as Tungsten's saveHair writes)."""
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    if (counts - 1 > 0xFFFF).any():
        raise SceneError(f"a strand of {int(counts.max())} points does not fit a .hair file (65536 at most)")
    pts = np.asarray(points, np.float64)
    header = _HAIR_HEADER.pack(b"HAIR", len(counts), len(pts), _HAS_SEGMENTS | _HAS_POINTS | _HAS_THICKNESS,
                               0, 1.0, 0.0, 1.0, 1.0, 1.0, info.encode("ascii")[:87])
    with open(path, "wb") as f:
        f.write(header)
        f.write((counts - 1).astype("<u2").tobytes())
        f.write(pts.astype("<f4").tobytes())
        f.write(np.asarray(thickness, np.float64).astype("<f4").tobytes())


# ------------------------------------------------------------------ Tungsten OBJ curves

def read_obj_curves(path: str, what: str) -> dict:
    """The curves Tungsten makes of an OBJ file's `l` elements
    (ObjLoader.cpp loadCurve, finalizeCurveData): segments joined where
    they share a vertex (the last segment naming a vertex wins), a curve
    started at each segment whose first vertex ends no segment, a mirrored
    node added at each end (2 p0 - p1), every node of radius 0.01.
    Returns {points, offsets, widths (radii)}."""
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as f:
            lines = f.read().split("\n")
    except OSError as e:
        raise SceneError(f"{what}: cannot read the file: {e.strerror}", SourceLoc(path)) from None
    pos, seg_a, seg_b = [], [], []
    for n, line in enumerate(lines):
        t = line.split()
        if not t:
            continue
        try:
            if t[0] == "v":
                pos.append([float(x) for x in t[1:4]])
            elif t[0] == "l":
                idx = [int(x.split("/")[0]) for x in t[1:]]
                idx = [i - 1 if i > 0 else i + len(pos) for i in idx]  # fetchVertex: negative is relative
                if any(i < 0 or i >= len(pos) for i in idx):
                    raise SceneError(f"{what}: a line element names a vertex that is not defined",
                                     SourceLoc(path, n + 1, 1))
                seg_a += idx[:-1]
                seg_b += idx[1:]
        except ValueError:
            raise SceneError(f"{what}: not a number in '{line.strip()[:40]}'", SourceLoc(path, n + 1, 1)) from None
    if not seg_a:
        raise SceneError(f"{what}: no line elements ('l') in the file", SourceLoc(path))
    p = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
    a, b = np.asarray(seg_a, np.int64), np.asarray(seg_b, np.int64)
    pred = np.zeros(len(p), np.int64)
    succ = np.zeros(len(p), np.int64)
    # sequential assignment, the last one wins: take each vertex's last segment
    for target, index, value in ((pred, b, a), (succ, a, b)):
        rev_unique, rev_first = np.unique(index[::-1], return_index=True)
        target[rev_unique] = value[::-1][rev_first] + 1
    starts = a[pred[a] == 0]
    chains = [starts]
    active = np.ones(len(starts), dtype=bool)
    for _ in range(len(p)):  # walk every chain one vertex a step
        nxt = succ[chains[-1]] - 1
        active = active & (nxt >= 0)
        if not active.any():
            break
        chains.append(np.where(active, nxt, -1))
    grid = np.stack(chains)  # (steps, curves), -1 past each chain's end
    valid = grid >= 0
    order = grid.T[valid.T]  # curve after curve
    counts = valid.sum(axis=0)
    chain_pts = p[order]
    off = np.concatenate([[0], np.cumsum(counts)])
    head = 2 * chain_pts[off[:-1]] - chain_pts[off[:-1] + 1]
    tail = 2 * chain_pts[off[1:] - 1] - chain_pts[off[1:] - 2]
    nodes = np.insert(chain_pts, off[1:], tail, axis=0)
    nodes = np.insert(nodes, off[:-1] + np.arange(len(counts)), head, axis=0)
    offsets = (off + 2 * np.arange(len(off))).astype(np.int64)
    return {"points": nodes, "offsets": offsets, "widths": np.full(len(nodes), 0.01)}


# ------------------------------------------------------------------ Tungsten .fiber

_FIBER_MAGIC = bytes([0x80, 0xBF, 0x80, 0x46, 0x49, 0x42, 0x45, 0x52])
_FIBER_HEADER = struct.Struct("<8sHHIQQQ")  # magic, major, minor, content, header length, vertices, curves
_FIBER_TYPES = {0: "<i1", 1: "<u1", 2: "<i2", 3: "<u2", 4: "<i4", 5: "<u4", 6: "<i8", 7: "<u8", 8: "<f4", 9: "<f8"}


def read_fiber(path: str, what: str) -> dict:
    """Tungsten .fiber: {points (n, 3), offsets, widths (n,) or None}, as
    CurveIO.cpp loadFiber reads it: an attribute with fewer elements than
    needed is extended with its last element; unknown attributes are skipped."""
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < _FIBER_HEADER.size:
        raise SceneError(f"{what}: truncated header ({len(raw)} of {_FIBER_HEADER.size} bytes)", SourceLoc(path))
    magic, major, _minor, content, header_len, nverts, ncurves = _FIBER_HEADER.unpack_from(raw)
    if magic != _FIBER_MAGIC:
        raise SceneError(f"{what}: not a .fiber file (bad signature)", SourceLoc(path))
    if major != 1 or content != 0:
        raise SceneError(f"{what}: .fiber version {major} content {content} (Tungsten reads version 1, content 0)",
                         SourceLoc(path))
    counts = points = widths = None
    ignored = []  # attributes Tungsten does not read either
    offset = header_len
    while True:
        if offset + 8 > len(raw):
            raise SceneError(f"{what}: truncated at byte {offset} (an attribute descriptor, or the zero that "
                             "ends the file, is missing)", SourceLoc(path))
        (desc_len,) = struct.unpack_from("<Q", raw, offset)
        if desc_len == 0:
            break
        if desc_len < 21 or offset + desc_len > len(raw):
            raise SceneError(f"{what}: bad attribute descriptor at byte {offset}", SourceLoc(path))
        data_len, flags, vtype, per = struct.unpack_from("<QHBB", raw, offset + 8)
        name = raw[offset + 20:offset + desc_len].split(b"\0", 1)[0].decode("ascii", "replace")
        data_at = offset + desc_len
        if data_at + data_len > len(raw):
            raise SceneError(f"{what}: attribute '{name}' truncated: {data_len} bytes announced at byte {data_at}, "
                             f"the file has {len(raw) - data_at}", SourceLoc(path))
        dtype = _FIBER_TYPES.get(vtype)
        per_curve = bool(flags & 1)
        if dtype is not None and per > 0:
            present = data_len // (np.dtype(dtype).itemsize * per)
            want = ncurves if per_curve else nverts
            sig = (name, per_curve, vtype, per)
            if present > 0 and sig in (("num_vertices", True, 3, 1), ("position", False, 8, 3),
                                       ("width", False, 8, 1)):
                a = np.frombuffer(raw, dtype=dtype, count=present * per, offset=data_at).reshape(present, per)
                if present < want:  # copy-extend (FiberAttribute::load)
                    a = np.concatenate([a, np.repeat(a[-1:], want - present, axis=0)])
                a = a[:want]
                if name == "num_vertices":
                    counts = a[:, 0].astype(np.int64)
                elif name == "position":
                    points = a.astype(np.float64)
                else:
                    widths = a[:, 0].astype(np.float64)
            else:
                ignored.append(name)
        else:
            ignored.append(name)
        offset = data_at + data_len
    if counts is None or points is None:
        raise SceneError(f"{what}: the file has no {'num_vertices' if counts is None else 'position'} attribute",
                         SourceLoc(path))
    if int(counts.sum()) != nverts:
        raise SceneError(f"{what}: the curves have {int(counts.sum())} vertices, the header says {nverts}",
                         SourceLoc(path))
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return {"points": points, "offsets": offsets, "widths": widths, "ignored": ignored}


def _fiber_attribute(name: str, data: bytes, per_curve: bool, vtype: int, per: int) -> bytes:
    n = name.encode("ascii") + b"\0"
    return struct.pack("<QQHBB", 20 + len(n), len(data), 1 if per_curve else 0, vtype, per) + n + data


def write_fiber(path: str, points, widths, offsets) -> None:
    """As CurveIO.cpp saveFiber: num_vertices, position, width, then 0."""
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    if (counts > 0xFFFF).any():
        raise SceneError(f"a curve of {int(counts.max())} points does not fit a .fiber file (65535 at most)")
    pts = np.asarray(points, np.float64)
    with open(path, "wb") as f:
        f.write(_FIBER_HEADER.pack(_FIBER_MAGIC, 1, 0, 0, _FIBER_HEADER.size, len(pts), len(counts)))
        f.write(_fiber_attribute("num_vertices", counts.astype("<u2").tobytes(), True, 3, 1))
        f.write(_fiber_attribute("position", pts.astype("<f4").tobytes(), False, 8, 3))
        f.write(_fiber_attribute("width", np.asarray(widths, np.float64).astype("<f4").tobytes(), False, 8, 1))
        f.write(struct.pack("<Q", 0))

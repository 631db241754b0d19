"""LuxRender v1 `hairfile` shapes (lux src/shapes/hairfile.cpp).

A Cem Yuksel .hair file (assets/curves.py read_cyhair/write_cyhair); each
strand is meshed at render time, with a radius of thickness / 2
(`hairSizes.push_back(thickness * .5f)`):

- `tesseltype` "ribbon" (default): a flat strip through the points, joined
  straight, turned once towards `camerapos` (else an arbitrary frame) and
  then carried along the strand; "solid": a tube of `solid_sidecount` (3)
  sides, capped by `solid_capbottom`/`solid_captop`; "ribbonadaptive" and
  "solidadaptive": the same along a Catmull-Rom spline through the points
  (CatmullRomCurve, end points doubled), subdivided up to
  `adaptive_maxdepth` (8) times to `adaptive_error` (0.1). An unknown type
  is a warning there and "ribbon".
- `gamma` decodes the file's vertex colours (not kept here), `acceltype`
  names the acceleration structure, `name` the shape.

Strands of 0 segments are skipped (Refine), as LuxCore strands do.
"""

from __future__ import annotations

import numpy as np

from ...assets import curves as curves_io
from ...scene import shapes as S

TESSELLATIONS = ("ribbon", "ribbonadaptive", "solid", "solidadaptive")
# Parameters that only say how finely or how fast the same curves are meshed.
MESHING = {"adaptive_maxdepth": "integer", "adaptive_error": "float", "solid_sidecount": "integer",
           "solid_capbottom": "bool", "solid_captop": "bool", "acceltype": "string"}


def curves_from_hair(data: dict, tessellation: str, common: dict) -> tuple[S.Curves, bool]:
    """Canonical curves of a read .hair file (read_cyhair's dict) meshed with
    `tessellation`: cubic Bezier curves exactly through the same points
    (straight pieces, or the Catmull-Rom spline of the adaptive types), full
    widths = the file's thickness. Also whether the file had colours or
    transparency (which are not kept)."""
    pts, offsets = data["points"], data["offsets"]
    counts = np.diff(offsets)
    keep = counts >= 2
    widths = np.broadcast_to(np.asarray(data["thickness"], np.float64), (len(pts),))
    if not keep.all():
        idx = np.repeat(keep, counts)
        pts, widths = pts[idx], widths[idx]
        offsets = np.concatenate([[0], np.cumsum(counts[keep])])
    convert = curves_io.catmull_rom_to_bezier if tessellation.endswith("adaptive") else curves_io.polyline_to_bezier
    bp, bw, boff = convert(pts, np.asarray(widths, np.float64), offsets)
    ctype = "cylinder" if tessellation.startswith("solid") else "flat"
    curves = S.Curves(**common, points=bp, basis="bezier", degree=3, curve_type=ctype, curve_offsets=boff,
                      widths=bw, width0=float(bw[0]), width1=float(bw[0]))
    return curves, data["colors"] is not None or bool(data["transparency"])


def hair_of_curves(c: S.Curves) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, bool]:
    """(points, thickness, offsets, tesseltype, exact) to write canonical
    curves as a hairfile: polylines as they are ("solid"/"ribbon" types are
    exact for them), other curves through 8 points per segment; tubes for
    cylinder curves, ribbons for flat and ribbon curves."""
    offsets = curves_io.offsets_of(c.points, c.curve_offsets)
    widths = curves_io.point_widths(c)
    straight = curves_io.as_polylines(c.points, widths, offsets, c.basis, c.degree)
    if straight is not None:
        pts, widths, off = straight
        exact = True
    else:
        pts, widths, off = curves_io.to_polylines(c.points, widths, offsets, c.basis, c.degree)
        exact = False
    tess = "solid" if c.curve_type == "cylinder" else "ribbon"
    return pts, widths, off, tess, exact

"""pbrt's `realistic` camera as the perspective thin lens other renderers
have: field of view, lens radius and focus distance from its lens file.

A lens file lists the interfaces from the scene side to the film, one per
row: curvature radius, thickness (axial distance to the next interface, the
last one's to the film), index of refraction of the medium after the
interface (0: air) and aperture diameter, all in millimetres; a radius of 0
is the aperture stop (pbrt-v3 src/cameras/realistic.cpp, which scales them
by 0.001: scene units are metres). A positive radius has its centre on the
film side (realistic.cpp: the sphere centre is at elementZ + radius).

The equivalent is paraxial: the effective focal length f from a ray parallel
to the axis traced through the interfaces, the film placed where an object
at `focusdistance` is in focus (the thin-lens image distance v), and the
field of view 2 atan(half film size / v) over the physical film of
`diagonal` mm (pbrt Film::GetPhysicalExtent). The lens radius is the
aperture stop's (the entrance pupil is its image through the front
elements, near it in size for the usual lens designs)."""

from __future__ import annotations

import math
import re


def read_lens_file(path: str) -> list[tuple[float, float, float, float]]:
    """The interface rows of a pbrt lens file ('#' starts a comment).
    Raises ValueError when the numbers are not rows of four."""
    with open(path, encoding="utf-8", errors="replace") as f:
        text = re.sub(r"#[^\n]*", " ", f.read())
    values = [float(v) for v in text.split()]
    if not values or len(values) % 4:
        raise ValueError(f"{len(values)} numbers, not rows of four (radius, thickness, eta, aperture)")
    return [tuple(values[i:i + 4]) for i in range(0, len(values), 4)]


def effective_focal_length(rows) -> float:
    """Paraxial effective focal length in mm (positive for a converging
    lens); inf for an afocal system."""
    y, u, n = 1.0, 0.0, 1.0  # ray height, angle, index of the medium it is in
    for i, (radius, thickness, eta, _) in enumerate(rows):
        n2 = eta if eta != 0 else 1.0
        if radius != 0:
            u = (n * u - y * (n2 - n) / radius) / n2
        n = n2
        if i < len(rows) - 1:
            y += u * thickness
    return math.inf if u == 0 else -1.0 / u


def thin_lens_equivalent(rows, diagonal_mm: float, width: int, height: int, focus_distance_m: float,
                         aperture_diameter_mm: float) -> dict:
    """fov (degrees, along the smaller image axis), lens_radius and
    focus_distance (scene units, metres) of the equivalent thin lens."""
    f = effective_focal_length(rows)
    if not (0 < f < math.inf):
        raise ValueError(f"the lens does not converge light (effective focal length {f:g} mm)")
    d = focus_distance_m * 1000.0
    v = f * d / (d - f) if d > f else f  # image distance of the focused plane
    small_side = diagonal_mm * min(width, height) / math.hypot(width, height)
    return {"fov": math.degrees(2 * math.atan(small_side / 2 / v)), "focal_length_mm": f,
            "lens_radius": aperture_diameter_mm / 2 * 0.001, "focus_distance": focus_distance_m}

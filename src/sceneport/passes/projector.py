"""pbrt projection lights as Mitsuba 3 projectors.

pbrt-v3 src/lights/projection.cpp (and rs_pbrt, pbrt-v4 lights.cpp): the
light looks down light-space +z; the image spans the screen window, +-1 on
the SHORTER image axis at tan(fov/2); texel (s, t) = offset of the projected
point in that window, t = 0 the image's top row at light-space y = -1; the
intensity toward a direction is ``I * image(s, t)`` (plain inverse square).

mitsuba3 src/emitters/projector.cpp: the same pinhole projection as its
perspective camera (x mirrored: +x is image left, +y image top; fov along
`fov_axis`), and toward a point at local depth z and angle theta from the axis
``irradiance(uv) * pi * scale / (z^2 * cos(theta))``, i.e. an intensity of
``pi * scale * irradiance / cos^3(theta)`` (constant irradiance on the plane
z = 1).

So a pbrt projection light is exactly a Mitsuba projector with
``to_world = light-to-world . mirror(x)``, ``fov_axis = smaller``, the image
flipped top to bottom and multiplied by cos^3(theta) of each texel, and
``scale = I / pi``.
"""

from __future__ import annotations

import math

import numpy as np


def cos3_weights(width: int, height: int, fov_deg: float) -> np.ndarray:
    """cos^3 of the angle from the axis at each texel centre (h, w), pbrt's
    screen window: +-1 on the shorter axis."""
    aspect = width / height
    ax, ay = (aspect, 1.0) if aspect > 1 else (1.0, 1.0 / aspect)
    tan_half = math.tan(math.radians(fov_deg) / 2)
    x = (-ax + 2 * ax * (np.arange(width) + 0.5) / width) * tan_half
    y = (-ay + 2 * ay * (np.arange(height) + 0.5) / height) * tan_half
    r2 = x[None, :] ** 2 + y[:, None] ** 2
    return (1.0 + r2) ** -1.5


def mitsuba_irradiance(image: np.ndarray, fov_deg: float) -> np.ndarray:
    """The Mitsuba `irradiance` image for pbrt's projection `image` (h, w, 3),
    linear, row 0 at the top."""
    h, w = image.shape[:2]
    return (image * cos3_weights(w, h, fov_deg)[..., None])[::-1].astype(np.float32)


def pbrt_image(irradiance: np.ndarray, fov_deg: float) -> np.ndarray:
    """The inverse of `mitsuba_irradiance`: pbrt's projection image (times pi,
    Mitsuba's factor, so that the light's intensity is its `scale`)."""
    h, w = irradiance.shape[:2]
    return (math.pi * irradiance[::-1] / cos3_weights(w, h, fov_deg)[..., None]).astype(np.float32)

"""Environment-map parameterisations and resampling between them.

Two mappings, both exactly as pbrt defines them, both in the canonical light
space of `sceneport.scene.lights` (pbrt's: +z up):

``"equirect"`` -- pbrt-v3's latitude-longitude map (src/lights/infinite.cpp,
    ``InfiniteAreaLight::Le``): a light-space direction d has
    ``u = phi / 2pi`` with ``phi = atan2(d.y, d.x)`` taken in [0, 2pi), and
    ``v = theta / pi`` with ``theta = acos(d.z)``.  So u = 0 looks along +x,
    u = 0.25 along +y, v = 0 (the top row) along +z and v = 1 (the bottom
    row) along -z.

``"equal-area"`` -- pbrt-v4's square equal-area octahedral map (Clarberg's
    mapping; src/pbrt/util/math.cpp ``EqualAreaSquareToSphere`` /
    ``EqualAreaSphereToSquare``), used by ``ImageInfiniteLight``
    (src/pbrt/lights.h, ``Le``: ``uv = EqualAreaSphereToSquare(wLight)`` with
    ``wLight = renderFromLight^-1(ray.d)``, no extra frame change).  The
    centre of the square looks along +z, its four corners along -z, the
    middle of the right edge along +x, the middle of the bottom edge along
    +y.  Every pixel covers the same solid angle, 4pi/N.

Pixels.  Images are numpy arrays ``img[row, column, channel]`` with row 0 the
top row of the file (what `sceneport.assets.images.read_image` returns; PFM
is flipped on read).  As in pbrt (src/pbrt/util/image.h: ``LookupNearest``
takes pixel ``(int(u*width), int(v*height))``, ``Bilerp`` puts pixel centres
at ``(i + 0.5) / width``; pbrt-v3's ``MIPMap`` likewise), ``u`` runs along the
columns, to the right, and ``v`` along the rows, *downward*; pixel
``(row j, column i)`` covers ``[i/w, (i+1)/w] x [j/h, (j+1)/h]`` and its
centre is ``((i + 0.5)/w, (j + 0.5)/h)``.  For the equal-area square that
means ``p = (u, v) = (column, row)`` coordinates.

Orientation.  pbrt-v3's ``InfiniteAreaLight`` and pbrt-v4's
``ImageInfiniteLight`` both look the direction up in light space with no
further rotation, and pbrt-v4's ``imgtool makeequiarea``
(src/pbrt/cmd/imgtool.cpp) fills equal-area pixel (u, v) from the lat-long
map at ``(SphericalPhi(dir)/2pi, SphericalTheta(dir)/pi)`` with
``dir = EqualAreaSquareToSphere((u + 0.5)/N, (v + 0.5)/N)``.  The resampling
here follows the same correspondence, so a pbrt-v3 ``infinite`` light with an
equirect map and a pbrt-v4 ``infinite`` light with the converted map and the
*same* light transform light the scene from the same directions.  The other
formats' light spaces are exact rotations or reflections of this one
(`FRAMES`, `light_to_world_for`, `light_to_world_from`), except that Mitsuba
3 also places an equirect map's rows differently, which takes a resampling of
the rows (`equirect_to_mitsuba3`, `mitsuba3_to_equirect`; measured by
rendering in tests/test_render_envmap.py).

Power.  ``env_power`` integrates radiance over the sphere, solid-angle
weighted: an equirect row j covers the band ``theta in [j pi/h, (j+1) pi/h]``
whose exact solid angle per pixel is ``(2pi/w) (cos theta_j - cos
theta_{j+1})`` (proportional to ``sin theta`` at the row centre; the rows sum
to exactly 4pi, so a constant map c has power 4pi c); an equal-area pixel
weighs 4pi/N.

Resampling.  Each output pixel is the mean of ``samples x samples``
stratified, jittered sub-samples spread uniformly *in solid angle* over the
pixel (uniform in the square for the equal-area map, which is uniform on the
sphere; uniform in ``(phi, cos theta)`` for an equirect pixel), each a
bilinear lookup of the source (pixel centres as above; equirect: wrap-around
in u, clamped in v; equal-area: pbrt-v4's octahedral wrap across the square's
edges).  That is a box filter over each pixel's footprint on the sphere, so
the power is preserved up to the Monte-Carlo error of the sub-samples and the
bilinear reconstruction (measured: below 1e-5 on smooth maps; for a lone hot
texel 0.2% going to equal-area, and up to ~7% going back to an equirect map
of the default width, whose pixels each cover ~3 equal-area texels at the
equator, so 16 sub-samples weigh a lone texel unevenly); ``renormalize=True`` (the
default) then scales each channel by
``power(source) / power(result)`` so that the powers agree exactly (to float
precision).  A constant map stays exactly constant: every bilinear lookup and
every mean of a constant is that constant, and the renormalisation factor is
1 to ~1e-15.  The jitter comes from seeded generators (one per chunk of
rows, so the result does not depend on threading): results are reproducible.

Compared with ``imgtool makeequiarea``: the same direction correspondence and
lat-long lookup (bilinear, repeat in u, clamp in v); imgtool filters with a
Gaussian of radius 1.5 pixels (6x6 stratified samples) and clamps negative
results to 0,
which blurs a little more; its default resolution is the lat-long width,
which `default_equal_area_size` also gives for 2:1 power-of-two maps.

Round trip equirect -> equal-area -> equirect at the default sizes, smooth
map: mean relative error 1.8e-4 at 256x128 and 3.4e-5 at 1024x512 (max 0.5%,
in the south-pole row, which the square spreads over its four corners).
Speed (2 cores, 4x4 sub-samples): 2048x1024 -> 2048^2 in ~3.9 s (sub-sample
positions in float32), and back in ~5 s.
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = [
    "direction_to_equirect_uv",
    "equirect_uv_to_direction",
    "equal_area_square_to_sphere",
    "equal_area_sphere_to_square",
    "wrap_equal_area_square",
    "equirect_to_equal_area",
    "equal_area_to_equirect",
    "env_power",
    "default_equal_area_size",
    "default_equirect_width",
    "MAPPINGS",
    "FRAMES",
    "MITSUBA_FRAME",
    "light_to_world_for",
    "light_to_world_from",
    "mitsuba_uv_to_direction",
    "direction_to_mitsuba_uv",
    "equirect_to_mitsuba3",
    "mitsuba3_to_equirect",
]

MAPPINGS = ("equirect", "equal-area")

_TWO_PI = 2.0 * math.pi
# Sub-samples evaluated at once per thread while resampling (bounds the
# temporaries to some tens of megabytes).
_CHUNK = 1 << 19


# ---------------------------------------------------------------------------
# Mappings
# ---------------------------------------------------------------------------


def _normalize(d: np.ndarray) -> np.ndarray:
    d = np.asarray(d, dtype=np.float64)
    n = np.sqrt(np.sum(d * d, axis=-1, keepdims=True))
    return d / np.where(n > 0, n, 1.0)


def direction_to_equirect_uv(d) -> tuple[np.ndarray, np.ndarray]:
    """Light-space direction(s) ``d[..., 3]`` (need not be unit) to pbrt-v3
    equirect ``(u, v)``: ``u = phi/2pi`` in [0, 1) with ``phi = atan2(y, x)``
    (pbrt's ``SphericalPhi``, moved into [0, 2pi)), ``v = theta/pi`` with
    ``theta = acos(z)`` (``SphericalTheta``).  Returns two arrays of shape
    ``d.shape[:-1]``."""
    d = _normalize(d)
    phi = np.arctan2(d[..., 1], d[..., 0])
    phi = np.where(phi < 0, phi + _TWO_PI, phi)
    u = phi / _TWO_PI
    u = np.where(u >= 1.0, 0.0, u)  # phi = 2pi - tiny rounds up to 1
    v = np.arccos(np.clip(d[..., 2], -1.0, 1.0)) / math.pi
    return u, v


def equirect_uv_to_direction(u, v) -> np.ndarray:
    """Inverse of `direction_to_equirect_uv`: ``phi = 2pi u``,
    ``theta = pi v``, ``d = (sin theta cos phi, sin theta sin phi,
    cos theta)``.  Broadcasts ``u`` and ``v``; returns ``[..., 3]``."""
    u, v = np.broadcast_arrays(np.asarray(u, np.float64), np.asarray(v, np.float64))
    phi = _TWO_PI * u
    theta = math.pi * v
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


def equal_area_square_to_sphere(p) -> np.ndarray:
    """pbrt-v4 ``EqualAreaSquareToSphere``: points ``p[..., 2]`` of the unit
    square (``p[..., 0]`` along the columns, ``p[..., 1]`` down the rows) to
    unit directions ``[..., 3]``.  Points outside [0, 1]^2 are first folded
    back with `wrap_equal_area_square` (pbrt requires them inside)."""
    p = np.asarray(p, dtype=np.float64)
    if np.any((p < 0) | (p > 1)):
        p = wrap_equal_area_square(p)
    u = 2.0 * p[..., 0] - 1.0
    v = 2.0 * p[..., 1] - 1.0
    up, vp = np.abs(u), np.abs(v)
    signed_distance = 1.0 - (up + vp)  # signed distance from the diagonal
    r = 1.0 - np.abs(signed_distance)
    safe_r = np.where(r == 0, 1.0, r)
    phi = np.where(r == 0, 1.0, (vp - up) / safe_r + 1.0) * (math.pi / 4.0)
    z = np.copysign(1.0 - r * r, signed_distance)
    cos_phi = np.copysign(np.cos(phi), u)
    sin_phi = np.copysign(np.sin(phi), v)
    s = r * np.sqrt(np.maximum(0.0, 2.0 - r * r))
    return np.stack([cos_phi * s, sin_phi * s, z], axis=-1)


def equal_area_sphere_to_square(d) -> np.ndarray:
    """pbrt-v4 ``EqualAreaSphereToSquare``: directions ``d[..., 3]`` (need
    not be unit) to points ``[..., 2]`` of the unit square, the exact inverse
    of `equal_area_square_to_sphere`.  pbrt evaluates ``atan(b)*2/pi`` with a
    6th-degree minimax polynomial (error 4e-6 in the square); this uses
    ``arctan`` itself, the function that polynomial approximates."""
    d = _normalize(d)
    x, y, z = np.abs(d[..., 0]), np.abs(d[..., 1]), np.abs(d[..., 2])
    r = np.sqrt(np.maximum(0.0, 1.0 - z))
    a = np.maximum(x, y)
    b = np.minimum(x, y)
    b = np.where(a == 0, 0.0, b / np.where(a == 0, 1.0, a))
    phi = np.arctan(b) * (2.0 / math.pi)
    phi = np.where(x < y, 1.0 - phi, phi)  # 45..90 degrees
    v = phi * r
    u = r - v
    south = d[..., 2] < 0  # southern hemisphere: mirror across the diagonal
    u, v = np.where(south, 1.0 - v, u), np.where(south, 1.0 - u, v)
    u = np.copysign(u, d[..., 0])
    v = np.copysign(v, d[..., 1])
    return np.stack([0.5 * (u + 1.0), 0.5 * (v + 1.0)], axis=-1)


def wrap_equal_area_square(p) -> np.ndarray:
    """pbrt-v4 ``WrapEqualAreaSquare``: fold points up to one square outside
    [0, 1]^2 back inside, so that the map is continuous across its edges
    (crossing u = 0 or u = 1 mirrors v about 0.5, crossing v = 0 or v = 1
    mirrors u about 0.5)."""
    p = np.array(p, dtype=np.float64, copy=True)
    u, v = p[..., 0], p[..., 1]
    lo, hi = u < 0, u > 1
    u = np.where(lo, -u, np.where(hi, 2.0 - u, u))
    v = np.where(lo | hi, 1.0 - v, v)
    lo, hi = v < 0, v > 1
    u = np.where(lo | hi, 1.0 - u, u)
    v = np.where(lo, -v, np.where(hi, 2.0 - v, v))
    return np.stack([u, v], axis=-1)


def _square_to_equirect_uv(px: np.ndarray, py: np.ndarray):
    """``direction_to_equirect_uv(equal_area_square_to_sphere(p))`` for points
    inside the square, without the trigonometry: in each quadrant of the
    square the octahedral angle is linear in phi, and theta follows from z."""
    u = 2.0 * px - 1.0
    v = 2.0 * py - 1.0
    up, vp = np.abs(u), np.abs(v)
    signed_distance = 1.0 - (up + vp)
    r = 1.0 - np.abs(signed_distance)
    safe_r = np.where(r == 0, 1.0, r)
    # phi within the quadrant, as a fraction of a quarter turn
    q = np.where(r == 0, 0.5, 0.5 * ((vp - up) / safe_r + 1.0))
    q = np.where(u < 0, np.where(v < 0, 2.0 + q, 2.0 - q), np.where(v < 0, 4.0 - q, q))
    eu = 0.25 * q
    eu = np.where(eu >= 1.0, 0.0, eu)
    z = np.copysign(1.0 - r * r, signed_distance)
    ev = np.arccos(np.clip(z, -1.0, 1.0)) / math.pi
    return eu, ev


def _equirect_to_square(eu: np.ndarray, z: np.ndarray):
    """``equal_area_sphere_to_square`` of the direction with equirect
    ``u = eu`` (in [0, 1)) and ``cos theta = z``, without the trigonometry."""
    q = 4.0 * eu  # phi in quarter turns, [0, 4)
    k = np.floor(q)
    f = q - k
    # angle of (|x|, |y|) in quarter turns: f in quadrants 0 and 2, 1 - f in 1 and 3
    odd = (k == 1) | (k == 3)
    phi = np.where(odd, 1.0 - f, f)
    r = np.sqrt(np.maximum(0.0, 1.0 - np.abs(z)))
    v = phi * r
    u = r - v
    south = z < 0
    u, v = np.where(south, 1.0 - v, u), np.where(south, 1.0 - u, v)
    u = np.where((k == 1) | (k == 2), -u, u)  # x < 0
    v = np.where(k >= 2, -v, v)  # y < 0
    return 0.5 * (u + 1.0), 0.5 * (v + 1.0)


# ---------------------------------------------------------------------------
# Orientations of the formats' light spaces
# ---------------------------------------------------------------------------

# Each format looks an equirect map up in its own light space.  FRAMES[f] is
# the exact matrix F with ``canonical direction = F @ (format's direction)``,
# so a canonical light-to-world T is the format's ``T @ F`` and a format's
# light-to-world M is the canonical ``M @ F.T`` (F is orthogonal).  No image
# is resampled: every difference is a rotation or a reflection.
#
# - pbrt-v3 (src/lights/infinite.cpp), pbrt-v4 (src/pbrt/lights.cpp, on its
#   equal-area map), LuxCore (slg/lights/infinitelight.cpp, GetRadiance:
#   ToLatLongMapping of ``Inverse(lightToWorld) * -dir``) and LuxRender v1:
#   the canonical frame itself (FORMAT-FACTS "Environment maps"; pbrt-v3,
#   LuxCore and Mitsuba 3 verified by rendering in tests/test_render_envmap.py,
#   LuxRender v1 not).
# - Mitsuba 3 and 0.6 (mitsuba3 src/emitters/envmap.cpp, mitsuba
#   src/emitters/envmap.cpp): ``u = atan2(m.x, -m.z) / 2pi``,
#   ``v = acos(m.y) / pi``, +y up.  The canonical direction with the same
#   (u, v) is ``(-m.z, m.x, m.y)``: a reflection, determinant -1 (Mitsuba
#   accepts a mirroring to_world for an envmap).
MITSUBA_FRAME = np.array([[0.0, 0.0, -1.0, 0.0],
                          [1.0, 0.0, 0.0, 0.0],
                          [0.0, 1.0, 0.0, 0.0],
                          [0.0, 0.0, 0.0, 1.0]])
FRAMES = {
    "pbrt-v3": np.eye(4), "pbrt-v4": np.eye(4), "luxcore": np.eye(4), "luxrender": np.eye(4),
    "mitsuba-3": MITSUBA_FRAME, "mitsuba-0.6": MITSUBA_FRAME,
}


def light_to_world_for(fmt: str, canonical) -> np.ndarray:
    """The light-to-world matrix `fmt` needs for the canonical one."""
    return np.asarray(canonical, np.float64) @ FRAMES[fmt]


def light_to_world_from(fmt: str, matrix) -> np.ndarray:
    """The canonical light-to-world matrix of `fmt`'s `matrix`."""
    return np.asarray(matrix, np.float64) @ FRAMES[fmt].T


def mitsuba_uv_to_direction(u, v) -> np.ndarray:
    """Mitsuba light-space direction of equirect ``(u, v)`` (u right, v down):
    ``phi = 2pi u``, ``theta = pi v``, ``m = (sin theta sin phi, cos theta,
    -sin theta cos phi)``, the inverse of `direction_to_mitsuba_uv`."""
    d = equirect_uv_to_direction(u, v)  # canonical p; m = F^T p
    return d @ MITSUBA_FRAME[:3, :3]


def direction_to_mitsuba_uv(m) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's ``(u, v)`` of light-space directions ``m[..., 3]``."""
    return direction_to_equirect_uv(np.asarray(m, np.float64) @ MITSUBA_FRAME[:3, :3].T)


# Mitsuba 3 also places the rows differently (mitsuba3 src/emitters/envmap.cpp,
# ``eval_spectrum``: ``uv.y * (res.y - 1)``, and the sampling weights
# ``sin(y * pi / (res.y - 1))``): its row j is read at theta = pi j/(h-1), the
# first and last rows *on* the poles, where pbrt reads row j at
# theta = pi (j + 0.5)/h.  The columns agree (``uv.x - 0.5/w``, then times w:
# pixel centres at (i + 0.5)/w, as pbrt).  The same image is therefore
# stretched toward the poles in Mitsuba 3 (measured with Mitsuba 3.9: at
# theta = 30 degrees a 16-row map is read at row 2.50, pbrt reads row 2.17),
# and a patch 23 degrees from the pole of a 64-row map renders 4.5% darker.
# That is no rotation: the rows are resampled (`equirect_to_mitsuba3`,
# `mitsuba3_to_equirect`).  Mitsuba 0.6 is not checked here.


def _resample_rows(src: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``src`` at fractional row coordinates `rows`
    (clamped to the first and last rows); the columns are untouched."""
    h = src.shape[0]
    y = np.clip(rows, 0.0, h - 1.0)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    f = (y - y0)[:, None, None]
    out = src[y0].astype(np.float64) * (1.0 - f) + src[y1].astype(np.float64) * f
    return out.astype(src.dtype)


def _mitsuba3_row_weights(h: int) -> np.ndarray:
    """Solid angle per unit column of each row of a Mitsuba 3 map: radiance
    varies linearly in theta between rows at theta_j = j d, d = pi/(h-1), so
    row j weighs the integral of its hat function times sin theta."""
    d = math.pi / (h - 1)
    a = np.arange(h - 1) * d  # intervals [a, a + d]: row j falls, row j + 1 rises
    b = a + d
    w = np.zeros(h)
    w[:-1] += np.cos(a) + (np.sin(a) - np.sin(b)) / d
    w[1:] += -np.cos(b) + (np.sin(b) - np.sin(a)) / d
    return w


def equirect_to_mitsuba3(img, *, renormalize: bool = True) -> np.ndarray:
    """The image to give Mitsuba 3's ``envmap`` so that it shows the radiance
    of the canonical (pbrt) equirect map `img`, same size (its orientation is
    `MITSUBA_FRAME`, in the to_world): row j holds the canonical radiance at
    theta = pi j/(h-1), a linear lookup between rows.  A constant map stays
    the same constant; with `renormalize` each channel's power as Mitsuba 3
    reads it (``env_power(.., "mitsuba3")``) equals the source's."""
    src = _as_hwc(img)
    h = src.shape[0]
    if h < 3:
        raise ValueError(f"Mitsuba 3 needs an environment map of at least 3 rows, got {h}")
    out = _resample_rows(src, np.arange(h) / (h - 1) * h - 0.5)
    if renormalize:
        _renormalize(out, env_power(src, "equirect"), "mitsuba3")
    return out


def mitsuba3_to_equirect(img, *, renormalize: bool = True) -> np.ndarray:
    """The inverse of `equirect_to_mitsuba3`: a map as Mitsuba 3 reads it to
    the canonical one (row j at theta = pi (j + 0.5)/h)."""
    src = _as_hwc(img)
    h = src.shape[0]
    if h < 3:
        raise ValueError(f"Mitsuba 3 needs an environment map of at least 3 rows, got {h}")
    out = _resample_rows(src, (np.arange(h) + 0.5) / h * (h - 1))
    if renormalize:
        _renormalize(out, env_power(src, "mitsuba3"), "equirect")
    return out


# ---------------------------------------------------------------------------
# Power
# ---------------------------------------------------------------------------


def _as_hwc(img) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[0] < 1 or a.shape[1] < 1 or a.shape[2] < 1:
        raise ValueError(f"expected an image of shape (h, w) or (h, w, c), got {a.shape}")
    if not np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float32)
    return a


def _equirect_row_solid_angles(h: int, w: int) -> np.ndarray:
    """Exact solid angle of one pixel of each equirect row."""
    cos_edges = np.cos(np.arange(h + 1) * (math.pi / h))
    return (_TWO_PI / w) * (cos_edges[:-1] - cos_edges[1:])


def env_power(img, mapping: str) -> np.ndarray:
    """Per-channel integral of the map's radiance over the sphere (solid-angle
    weighted): ``sum_pixels L * solid_angle(pixel)``, float64, shape (c,).
    `mapping` is ``"equirect"`` or ``"equal-area"``, or ``"mitsuba3"`` for a
    map as Mitsuba 3 reads it (see `equirect_to_mitsuba3`)."""
    a = _as_hwc(img)
    h, w, _ = a.shape
    if mapping == "equirect":
        rows = a.sum(axis=1, dtype=np.float64)  # (h, c)
        return (_equirect_row_solid_angles(h, w)[:, None] * rows).sum(axis=0)
    if mapping == "mitsuba3":  # a Mitsuba 3 equirect map, as Mitsuba 3 reads it
        rows = a.sum(axis=1, dtype=np.float64)
        return ((_TWO_PI / w) * _mitsuba3_row_weights(h)[:, None] * rows).sum(axis=0)
    if mapping == "equal-area":
        if h != w:
            raise ValueError(f"an equal-area map must be square, got {w}x{h}")
        return a.sum(axis=(0, 1), dtype=np.float64) * (4.0 * math.pi / (h * w))
    raise ValueError(f"unknown environment mapping {mapping!r} (expected one of {MAPPINGS})")


# ---------------------------------------------------------------------------
# Lookups
# ---------------------------------------------------------------------------


def _planes(src: np.ndarray) -> list[np.ndarray]:
    """The channels of ``src[h, w, c]`` as flat contiguous arrays (``take`` on
    those is about twice as fast as fancy indexing of the 3-D array)."""
    return [np.ascontiguousarray(src[:, :, k]).ravel() for k in range(src.shape[2])]


def _gather(planes: list[np.ndarray], idx: list[np.ndarray], wgt: list[np.ndarray]) -> list[np.ndarray]:
    """Per channel, the sum of ``plane[idx[i]] * wgt[i]`` (float64)."""
    out = []
    for plane in planes:
        acc = plane.take(idx[0]) * wgt[0]
        for i, wt in zip(idx[1:], wgt[1:]):
            acc += plane.take(i) * wt
        out.append(acc)
    return out


def _bilerp_weights(fx: np.ndarray, fy: np.ndarray) -> list[np.ndarray]:
    gx, gy = 1.0 - fx, 1.0 - fy
    return [gx * gy, fx * gy, gx * fy, fx * fy]


def _bilerp_equirect(planes, h: int, w: int, u: np.ndarray, v: np.ndarray):
    """Bilinear lookup, pixel centres at (i+0.5)/w; wraps in u, clamps in v
    (as imgtool's ``WrapMode2D(Repeat, Clamp)``)."""
    x = u * w - 0.5
    y = v * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = x - x0
    fy = y - y0
    x0 = x0.astype(np.int64) % w
    x1 = x0 + 1
    x1[x1 == w] = 0
    y0 = y0.astype(np.int64)
    y1 = np.minimum(y0 + 1, h - 1) * w
    y0 = np.maximum(y0, 0) * w
    idx = [y0 + x0, y0 + x1, y1 + x0, y1 + x1]
    return _gather(planes, idx, _bilerp_weights(fx, fy))


def _octahedral_remap(xi: np.ndarray, yi: np.ndarray, n: int):
    """Pixel indices up to one pixel outside an n x n equal-area image to the
    pixel that holds the same direction.  The mirror of pbrt-v4's
    ``RemapPixelCoords(WrapMode::OctahedralSphere)``, except that index -1
    goes to 0 (pbrt-v4 sends -1 to 1 there, one pixel off; its environment
    light never looks outside the square, so that does not show in pbrt)."""
    lo, hi = xi < 0, xi >= n
    xi = np.where(lo, -1 - xi, np.where(hi, 2 * n - 1 - xi, xi))
    yi = np.where(lo | hi, n - 1 - yi, yi)
    lo, hi = yi < 0, yi >= n
    xi = np.where(lo | hi, n - 1 - xi, xi)
    yi = np.where(lo, -1 - yi, np.where(hi, 2 * n - 1 - yi, yi))
    return xi, yi


def _bilerp_equal_area(planes, n: int, px: np.ndarray, py: np.ndarray):
    x = px * n - 0.5
    y = py * n - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = x - x0
    fy = y - y0
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    idx = []
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        xi, yi = _octahedral_remap(x0 + dx, y0 + dy, n)
        idx.append(yi * n + xi)
    return _gather(planes, idx, _bilerp_weights(fx, fy))


# ---------------------------------------------------------------------------
# Resampling
# ---------------------------------------------------------------------------


def default_equal_area_size(width: int, height: int) -> int:
    """Default side of the equal-area square for a ``width x height`` equirect
    map: the smallest power of two >= sqrt(width*height), so at least as many
    pixels as the source (each then spans less solid angle than an equirect
    pixel at the equator).  For the usual 2:1 maps with a power-of-two width
    this is the width, which is also pbrt-v4 ``imgtool makeequiarea``'s
    default resolution."""
    return 1 << max(0, math.ceil(math.log2(math.sqrt(width * height)) - 1e-12))


def default_equirect_width(size: int) -> int:
    """Default width of the equirect map made from an equal-area square of
    side `size`: `size` itself (height size/2), the inverse of
    `default_equal_area_size` for 2:1 power-of-two maps, so a round trip comes
    back at the original resolution."""
    return max(2, int(size))


def _strata(samples: int, rng: np.random.Generator, shape: tuple[int, ...], dtype=np.float64):
    """Jittered stratified offsets in [0, 1)^2, shape ``shape + (samples**2,)``."""
    k = np.arange(samples * samples)
    sx = (k % samples).astype(dtype)
    sy = (k // samples).astype(dtype)
    jx = rng.random(shape + (samples * samples,), dtype=dtype)
    jy = rng.random(shape + (samples * samples,), dtype=dtype)
    return (sx + jx) / dtype(samples), (sy + jy) / dtype(samples)


def _renormalize(out: np.ndarray, target: np.ndarray, mapping: str) -> None:
    got = env_power(out, mapping)
    for c in range(out.shape[2]):
        if got[c] != 0 and np.isfinite(got[c]) and np.isfinite(target[c]) and target[c] != 0:
            f = target[c] / got[c]
            if f != 1.0:
                out[:, :, c] *= f


def _run_rows(nrows: int, ncols: int, samples: int, seed: int, fill) -> None:
    """Call ``fill(j0, j1, rng)`` over chunks of output rows, on a few threads
    (numpy releases the GIL in the heavy loops).  Each chunk has its own
    generator seeded from ``(seed, j0)``, so the result does not depend on the
    number of threads or their order."""
    rows = max(1, _CHUNK // (ncols * samples * samples))
    starts = range(0, nrows, rows)
    jobs = [(j0, min(nrows, j0 + rows)) for j0 in starts]
    workers = min(len(jobs), os.cpu_count() or 1, 4)

    def one(job):
        j0, j1 = job
        fill(j0, j1, np.random.default_rng([seed, j0]))

    if workers <= 1:
        for job in jobs:
            one(job)
    else:
        from concurrent.futures import ThreadPoolExecutor  # large maps only (start-up time)
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(one, jobs))


def equirect_to_equal_area(img, size: int | None = None, *, samples: int = 4,
                           seed: int = 0, renormalize: bool = True) -> np.ndarray:
    """Resample a pbrt-v3 equirect map ``img[h, w, c]`` to pbrt-v4's square
    equal-area map ``[size, size, c]`` (what ``imgtool makeequiarea`` does,
    with a box filter instead of its Gaussian).  `size` defaults to
    `default_equal_area_size`.  Each output pixel averages ``samples**2``
    jittered sub-samples (see the module docstring); with `renormalize` the
    per-channel power is then made equal to the source's exactly.  The result
    has the source's float dtype (float32 for integer input)."""
    src = _as_hwc(img)
    h, w, c = src.shape
    n = int(size) if size is not None else default_equal_area_size(w, h)
    if n < 1:
        raise ValueError(f"equal-area size must be positive, got {n}")
    samples = max(1, int(samples))
    out = np.empty((n, n, c), dtype=src.dtype)
    planes = _planes(src)
    # float32 sub-sample positions: 1.6x faster than float64 (the square's
    # coordinates need 1/(n * samples), far above float32's 6e-8)
    f32 = np.float32
    cols = np.arange(n, dtype=f32)[None, :, None]

    def fill(j0: int, j1: int, rng: np.random.Generator) -> None:
        ox, oy = _strata(samples, rng, (j1 - j0, n), f32)
        px = (cols + ox) / f32(n)
        py = (np.arange(j0, j1, dtype=f32)[:, None, None] + oy) / f32(n)
        u, v = _square_to_equirect_uv(px, py)
        for k, acc in enumerate(_bilerp_equirect(planes, h, w, u, v)):
            out[j0:j1, :, k] = acc.mean(axis=-1)

    _run_rows(n, n, samples, seed, fill)
    if renormalize:
        _renormalize(out, env_power(src, "equirect"), "equal-area")
    return out


def equal_area_to_equirect(img, width: int | None = None, *, samples: int = 4,
                           seed: int = 0, renormalize: bool = True) -> np.ndarray:
    """Resample pbrt-v4's square equal-area map ``img[n, n, c]`` to a pbrt-v3
    equirect map ``[width // 2, width, c]`` (height at least 1).  `width`
    defaults to `default_equirect_width` (= n).  Sub-samples are uniform in
    solid angle over each equirect pixel (uniform in phi and cos theta);
    lookups use the octahedral wrap across the square's edges.  With
    `renormalize` the per-channel power is made equal to the source's."""
    src = _as_hwc(img)
    n, n2, c = src.shape
    if n != n2:
        raise ValueError(f"an equal-area map must be square, got {n2}x{n}")
    w = int(width) if width is not None else default_equirect_width(n)
    if w < 1:
        raise ValueError(f"equirect width must be positive, got {w}")
    h = max(1, w // 2)
    samples = max(1, int(samples))
    out = np.empty((h, w, c), dtype=src.dtype)
    planes = _planes(src)
    cos_edges = np.cos(np.arange(h + 1) * (math.pi / h))
    cols = np.arange(w, dtype=np.float64)[None, :, None]

    def fill(j0: int, j1: int, rng: np.random.Generator) -> None:
        ox, oy = _strata(samples, rng, (j1 - j0, w))
        eu = (cols + ox) / w
        c0 = cos_edges[j0:j1, None, None]
        c1 = cos_edges[j0 + 1:j1 + 1, None, None]
        z = c0 + (c1 - c0) * oy
        px, py = _equirect_to_square(eu, z)
        for k, acc in enumerate(_bilerp_equal_area(planes, n, px, py)):
            out[j0:j1, :, k] = acc.mean(axis=-1)

    _run_rows(h, w, samples, seed, fill)
    if renormalize:
        _renormalize(out, env_power(src, "equal-area"), "equirect")
    return out


# resample_equirect: sub-samples per output pixel and axis, spread uniformly in
# solid angle; rows per chunk
_RESAMPLE_SAMPLES = 2
_RESAMPLE_ROWS = 64


def resample_equirect(img: np.ndarray, src_to_world: np.ndarray, dst_to_world: np.ndarray,
                      height: int, width: int) -> np.ndarray:
    """`img` (a canonical equirect map seen through `src_to_world`) as a
    ``height x width`` canonical equirect map seen through `dst_to_world`:
    each output pixel is the mean of a fixed stratified grid of bilinear
    lookups, uniform in (phi, cos theta) over the pixel; the result is then
    scaled to `img`'s power (a rotation or reflection of the sphere keeps
    solid angle, so the power must not change)."""
    planes = _planes(np.ascontiguousarray(img, dtype=np.float32))
    h_src, w_src = img.shape[:2]
    # light space of dst -> light space of src (directions: the 3x3 parts)
    a = np.linalg.inv(np.asarray(src_to_world, np.float64)[:3, :3]) @ np.asarray(dst_to_world, np.float64)[:3, :3]
    out = np.zeros((height, width, 3), dtype=np.float64)
    offs = (np.arange(_RESAMPLE_SAMPLES) + 0.5) / _RESAMPLE_SAMPLES
    cols = (np.arange(width)[:, None] + offs[None, :]).ravel() / width  # u of every sub-column
    for j0 in range(0, height, _RESAMPLE_ROWS):
        j1 = min(height, j0 + _RESAMPLE_ROWS)
        # sub-rows uniform in cos(theta) inside each pixel row
        c_top = np.cos(np.arange(j0, j1) * math.pi / height)
        c_bot = np.cos(np.arange(j0 + 1, j1 + 1) * math.pi / height)
        cos_t = (c_top[:, None] + (c_bot - c_top)[:, None] * offs[None, :]).ravel()
        v = np.arccos(np.clip(cos_t, -1.0, 1.0)) / math.pi
        d = equirect_uv_to_direction(cols[None, :], v[:, None]) @ a.T
        u_src, v_src = direction_to_equirect_uv(d)
        vals = _bilerp_equirect(planes, h_src, w_src, u_src.ravel(), v_src.ravel())
        n = j1 - j0
        for c in range(3):
            sub = vals[c].reshape(n, _RESAMPLE_SAMPLES, width, _RESAMPLE_SAMPLES)
            out[j0:j1, :, c] = sub.mean(axis=(1, 3))
    _renormalize(out, env_power(img, "equirect"), "equirect")
    return out.astype(np.float32)

"""Spot light falloff profiles, and the radial images that carry a foreign
profile into a renderer whose own profile differs.

The canonical spot (scene/lights.py SpotLight) is full intensity inside
``cone_angle - cone_delta`` and black outside ``cone_angle``; `falloff` names
the band between:

- ``"quartic"``: ``((cos - cos_total) / (cos_start - cos_total))^4``
  (pbrt-v3 src/lights/spot.cpp Falloff; LuxCore slg/lights/spotlight.cpp
  LocalFalloff, LuxRender v1 the same);
- ``"smoothstep"``: ``SmoothStep(cos, cos_total, cos_start)``, i.e.
  ``t^2 (3 - 2t)`` of the same t (pbrt-v4 src/pbrt/lights.cpp SpotLight::I,
  util/math.h SmoothStep; a zero-width band is a hard edge);
- ``"linear"``: linear in the *angle*, ``(cutoff - theta) / (cutoff - beam)``
  (mitsuba3 src/emitters/spot.cpp falloff_curve, 0.6 spot.cpp falloffCurve).

Mitsuba's spot multiplies its intensity by an optional `texture` looked up at
``uv = 0.5 + 0.5 * d.xy / (d.z * tan(cutoff))`` (d the light-space direction,
mitsuba3 spot.cpp direction_to_uv, 0.6 the same). With ``beam_width =
cutoff_angle`` its own ramp is gone (spot.cpp: inside the cutoff cos_theta >=
cos_beam gives 1; the division by a zero transition width is never selected)
and a texture holding the source profile as a function of the angle makes the
spot exact up to the texture's bilinear interpolation (`texture_error`).
"""

from __future__ import annotations

import math

import numpy as np

PROFILES = ("quartic", "smoothstep", "linear")

# Texels per side of the profile image written for Mitsuba: the smallest
# power of two from 64 to 512 whose bilinear lookup is within MAX_ERROR of
# the exact profile everywhere (`texture_size`). The beam's power is then
# within 0.01%; the largest error sits on the thin ring where the quartic's
# band starts (a kink: the error halves as the size doubles; smoothstep is
# smooth there and needs far fewer texels). Measured (texture_error): a
# quartic never reaches MAX_ERROR below 512 (cone 16, delta 5, as in spotfog:
# 0.9% on the ring, power within 1e-6; cone 45, delta 2: 5%, 3e-8);
# smoothstep 64 to 128 texels (0.2-0.5%, power 1e-4 to 4e-4 at 64). The
# render noise of a test is about 1%.
MIN_SIZE, MAX_SIZE, MAX_ERROR = 64, 512, 5e-3
TEXTURE_SIZE = 256  # the default of the functions below


def falloff(profile: str, cos_theta, cone_angle: float, cone_delta: float) -> np.ndarray:
    """The factor in [0, 1] of `profile` at light-space cos(theta)."""
    c = np.asarray(cos_theta, dtype=np.float64)
    cos_total = math.cos(math.radians(cone_angle))
    cos_start = math.cos(math.radians(cone_angle - cone_delta))
    if profile == "linear":
        cutoff, beam = math.radians(cone_angle), math.radians(cone_angle - cone_delta)
        if cutoff <= beam:
            return np.where(c > cos_total, 1.0, 0.0)
        ramp = (cutoff - np.arccos(np.clip(c, -1.0, 1.0))) / (cutoff - beam)
        return np.where(c > cos_total, np.where(c >= math.cos(beam), 1.0, ramp), 0.0)
    if profile not in ("quartic", "smoothstep"):
        raise ValueError(f"unknown spot falloff '{profile}'")
    if cos_start <= cos_total:  # no band: a hard edge (util/math.h SmoothStep with a == b)
        return np.where(c >= cos_total, 1.0, 0.0)
    t = np.clip((c - cos_total) / (cos_start - cos_total), 0.0, 1.0)
    if profile == "quartic":  # pbrt-v3: 0 below cos_total, 1 from cos_start
        return np.where(c < cos_total, 0.0, t ** 4)
    return t * t * (3.0 - 2.0 * t)


def luxcore_intensity(cos_theta, cone_angle: float, cone_delta: float) -> np.ndarray:
    """LuxCore's spot relative to its colour: the quartic falloff over
    cos(theta) (slg/lights/spotlight.cpp Illuminate and Emit return
    emittedFactor * LocalFalloff / |CosTheta|; measured, tests/test_spotfog.py)."""
    c = np.asarray(cos_theta, dtype=np.float64)
    return falloff("quartic", c, cone_angle, cone_delta) / np.maximum(np.abs(c), 1e-9)


def cone_fit(profile: str, cone_angle: float, cone_delta: float, target: str,
             keep_power: bool = False) -> tuple[float, float, float]:
    """(cone_angle, cone_delta, residual) of the `target` spot closest to the
    `profile` spot: least squares on the intensity over solid angle, the
    intensity on the axis kept; with `keep_power`, among the cones of the
    same total power only. `target` is a profile name or ``"luxcore"``
    (`luxcore_intensity`). `residual` is the root-mean-square difference over
    the source cone's solid angle relative to the source's mean intensity
    there, i.e. about the relative error of the light it casts."""
    theta = np.radians(np.linspace(0.0, min(90.0, 1.5 * cone_angle + 1.0), 800))
    weight = np.sin(theta)  # d(omega) = sin(theta) d(theta) d(phi)
    cos = np.cos(theta)
    source = falloff(profile, cos, cone_angle, cone_delta)

    def model(cone: float, delta: float) -> np.ndarray:
        if target == "luxcore":
            return luxcore_intensity(cos, cone, delta)
        return falloff(target, cos, cone, delta)

    def cost(cone: float, delta: float) -> float:
        return float((weight * (model(cone, delta) - source) ** 2).sum())

    def power_delta(cone: float) -> float | None:
        """The band width giving `cone` the source's power (it falls as the
        band widens), or None."""
        want = float((weight * source).sum())
        lo, hi = 0.0, cone
        if (weight * model(cone, lo)).sum() < want or (weight * model(cone, hi)).sum() > want:
            return None
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if (weight * model(cone, mid)).sum() > want else (lo, mid)
        return 0.5 * (lo + hi)

    # coarse to fine over the cone (and the band width, unless the power fixes it)
    best, span = (cone_angle, cone_delta), (cone_angle / 2, cone_angle / 2)
    for _ in range(7):
        cones = np.clip(best[0] + np.linspace(-span[0], span[0], 13), 0.01, 90.0)
        if keep_power:
            pairs = [(c, power_delta(c)) for c in cones]
            trials = [(cost(c, d), c, d) for c, d in pairs if d is not None]
        else:
            deltas = np.clip(best[1] + np.linspace(-span[1], span[1], 13), 0.0, None)
            trials = [(cost(c, min(d, c)), c, min(d, c)) for c in cones for d in deltas]
        if not trials:
            break
        _, c, d = min(trials)
        best, span = (float(c), float(d)), (span[0] / 4, span[1] / 4)
    inside = theta <= math.radians(cone_angle)
    mean = (weight * source)[inside].sum() / weight[inside].sum()
    rms = math.sqrt(cost(*best) / weight[inside].sum()) / mean
    return round(best[0], 4), round(best[1], 4), rms


def luxcore_map(profile: str, cone_angle: float, cone_delta: float, height: int = 2048,
                width: int = 8) -> tuple[np.ndarray, float]:
    """The profile as the image of a LuxCore `mappoint` light, and the colour
    factor that makes it the spot's intensity: (image (height, width)
    float32, factor). Not used by the writer yet (the LuxCore reader would
    read the mappoint back as a goniometric light); measured exact
    (tests/test_spot_profile.py).

    slg/lights/mappointlight.cpp: I(w) = colour * map(w) / (4 pi Average),
    the map looked up at (phi / 2 pi, theta / pi) about light-space +z
    (sphericalfunction.cpp ImageMapSphericalFunction; bilinear, the
    ImageMap default), Average = 4 pi times the sin-weighted mean of the map
    sampled at the centres of 512 x 256 cells (SampleableSphericalFunction).
    So colour = I * 16 pi^2 * that mean."""
    theta = math.pi * (np.arange(height) + 0.5) / height
    rows = falloff(profile, np.cos(theta), cone_angle, cone_delta)
    cells = math.pi * (np.arange(256) + 0.5) / 256
    looked_up = np.interp(cells / math.pi * height - 0.5, np.arange(height), rows)  # bilinear in v
    weight = np.sin(cells)
    mean = float((looked_up * weight).sum() / weight.sum())
    return np.repeat(rows[:, None], width, axis=1).astype(np.float32), 16.0 * math.pi ** 2 * mean


def texture_cosines(size: int, cone_angle: float) -> np.ndarray:
    """cos(theta) of the direction looked up at each texel centre (size,
    size) of a Mitsuba spot texture for a cutoff of `cone_angle` degrees."""
    tan_cut = math.tan(math.radians(cone_angle))
    s = (2.0 * (np.arange(size) + 0.5) / size - 1.0) * tan_cut  # d.x / d.z at the texel centre
    return 1.0 / np.sqrt(1.0 + s[None, :] ** 2 + s[:, None] ** 2)


def mitsuba_texture(profile: str, cone_angle: float, cone_delta: float,
                    size: int = TEXTURE_SIZE) -> np.ndarray:
    """The profile as a Mitsuba spot texture: (size, size) float32, linear,
    radially symmetric (so Mitsuba's mirrored x and top-row-first v do not
    matter). Texels outside the cone hold 0, which the bilinear lookup just
    inside the edge blends with values that are 0 there too (every profile
    reaches 0 at the cutoff, continuously for quartic and smoothstep)."""
    return falloff(profile, texture_cosines(size, cone_angle), cone_angle, cone_delta).astype(np.float32)


def bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A bilinear lookup with clamped edges, texel centres at (i + 0.5)/n
    (mitsuba3 src/textures/bitmap.cpp eval_bilinear, wrap_mode clamp)."""
    h, w = image.shape[:2]
    x, y = u * w - 0.5, v * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    def at(i, j):
        return image[np.clip(j, 0, h - 1), np.clip(i, 0, w - 1)]
    return ((1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0))
            + fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1)))


def texture_error(profile: str, cone_angle: float, cone_delta: float,
                  size: int = TEXTURE_SIZE, samples: int = 801) -> tuple[float, float]:
    """(largest absolute error, relative error of the power) of the bilinear
    lookup of `mitsuba_texture` against the exact profile, over a dense grid
    of directions inside the cone."""
    image = mitsuba_texture(profile, cone_angle, cone_delta, size).astype(np.float64)
    uv = (np.arange(samples) + 0.5) / samples
    u, v = np.meshgrid(uv, uv)
    tan_cut = math.tan(math.radians(cone_angle))
    sx, sy = (2 * u - 1) * tan_cut, (2 * v - 1) * tan_cut
    cos = 1.0 / np.sqrt(1.0 + sx * sx + sy * sy)
    exact = falloff(profile, cos, cone_angle, cone_delta)
    looked_up = np.where(cos > math.cos(math.radians(cone_angle)), bilinear(image, u, v), 0.0)
    solid_angle = cos ** 3  # d(omega) per unit of the uv plane, up to a constant
    power = float((exact * solid_angle).sum())
    return float(np.abs(looked_up - exact).max()), float(abs(((looked_up - exact) * solid_angle).sum()) / power)


def texture_size(profile: str, cone_angle: float, cone_delta: float) -> int:
    """The texture size for `profile` (see MAX_ERROR), the error measured
    along the two lines where the bilinear lookup is worst and best aligned
    (an axis and a diagonal of the image; the profile is radial)."""
    r = (np.arange(2001) + 0.5) / 2001 - 0.5
    lines = (0.5 + r, np.full_like(r, 0.5)), (0.5 + r / math.sqrt(2), 0.5 + r / math.sqrt(2))
    tan_cut = math.tan(math.radians(cone_angle))
    size = MIN_SIZE
    while size < MAX_SIZE:
        image = mitsuba_texture(profile, cone_angle, cone_delta, size).astype(np.float64)
        worst = 0.0
        for u, v in lines:
            cos = 1.0 / np.sqrt(1.0 + ((2 * u - 1) ** 2 + (2 * v - 1) ** 2) * tan_cut ** 2)
            err = np.abs(bilinear(image, u, v) - falloff(profile, cos, cone_angle, cone_delta))
            worst = max(worst, float(err[cos > math.cos(math.radians(cone_angle))].max()))
        if worst <= MAX_ERROR:
            break
        size *= 2
    return size


def _band_start(profile: str, values: np.ndarray, cos: np.ndarray, cos_total: float) -> float | None:
    """The cos(theta) where the band of `profile` starts, from the texels in
    the band (t recovered by inverting the profile)."""
    band = (values > 0.02) & (values < 0.98)
    if band.sum() < 4:
        return None
    f = values[band]
    if profile == "quartic":
        t = f ** 0.25
    else:  # the inverse of t^2 (3 - 2t) on [0, 1]
        t = 0.5 - np.sin(np.arcsin(np.clip(1.0 - 2.0 * f, -1.0, 1.0)) / 3.0)
    return float(np.median(cos_total + (cos[band] - cos_total) / t))


def _refine(profile: str, values: np.ndarray, cos: np.ndarray, cone_angle: float, delta: float) -> float:
    """The delta within 0.002 degrees of `delta` (in 1e-4 steps) whose
    profile fits the band's texels best (least squares): the per-texel
    estimates of `_band_start` carry the file's float rounding."""
    band = (values > 0.02) & (values < 0.98)
    f, c = values[band], cos[band]
    candidates = delta + np.arange(-20, 21) * 1e-4
    errors = [float(((falloff(profile, c, cone_angle, d) - f) ** 2).sum()) for d in candidates]
    return float(candidates[int(np.argmin(errors))])


def recognise(image: np.ndarray, cone_angle: float, tolerance: float = 2e-3) -> tuple[str, float] | None:
    """(profile, cone_delta) when `image` (h, w[, c]) is a Mitsuba spot
    texture that `mitsuba_texture` would write for a cutoff of `cone_angle`
    (within `tolerance`), else None."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        if np.ptp(img[..., :3], axis=-1).max() > tolerance:
            return None  # tinted: not a profile
        img = img[..., 0]
    h, w = img.shape
    if h != w or h < 8:
        return None
    cos = texture_cosines(h, cone_angle)
    cos_total = math.cos(math.radians(cone_angle))
    if img.max() > 1 + tolerance:
        return None
    for profile in ("quartic", "smoothstep"):
        start = _band_start(profile, img, cos, cos_total)
        if start is None:
            delta = 0.0 if np.abs(img - (cos >= cos_total)).max() <= tolerance else None
        elif start >= 1.0 or start <= cos_total:
            delta = None
        else:
            delta = _refine(profile, img, cos, cone_angle, cone_angle - math.degrees(math.acos(start)))
        if delta is not None and np.abs(mitsuba_texture(profile, cone_angle, delta, h) - img).max() <= tolerance:
            # to 1e-4 degrees, far below a visible change
            return profile, round(delta, 4)
    return None

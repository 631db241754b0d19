"""Analytic sky and sun models, evaluated to bake them for targets with no sky.

Hosek-Wilkie (Mitsuba 3 ``sunsky``; LuxCore ``sky2``): the sky radiance of one
colour channel is (Hosek and Wilkie, "An Analytic Model for Full Spectral
Sky-Dome Radiance", SIGGRAPH 2012, eq. 9; mitsuba3 include/mitsuba/render/
sunsky.h ``eval_sky``)

    L(theta, gamma) = (1 + A exp(B / (cos theta + 0.01)))
                      * (C + D exp(E gamma) + F cos^2 gamma + G chi(H, gamma)
                         + I sqrt(cos theta)) * L_M
    chi(g, a) = (1 + cos^2 a) / (1 + g^2 - 2 g cos a)^1.5

with theta the zenith angle of the view, gamma its angle to the sun. The nine
coefficients are stored in the order A B C D E F G I H (``params[7]``
multiplies ``sqrt(cos theta)``, ``params[8]`` is chi's g, as in the paper's
reference code and Mitsuba). Coefficients and mean radiance L_M come from the
published data set as the `mitsuba` wheel ships it (see `assets.data`),
``sky_params_rgb[turbidity 1..10][albedo 0, 1][6 control points][R, G, B][9]``
and ``sky_rad_rgb[...][R, G, B]``: linear in turbidity (``turbidity - 1``
indexes the table) and in ground albedo, then a quintic Bezier over
``x = (2 eta / pi)^(1/3)``, eta the sun's elevation (mitsuba3 src/emitters/
sunsky.cpp ``bezier_interp``, sunsky.h ``bilinear_interp``). Mitsuba 3's RGB
variants multiply the result by ``MI_CIE_Y_NORMALIZATION`` = 1/106.75026
(sunsky.h ``eval``). Below the horizon the sky is black.

Measured here against Mitsuba 3.9.1's own ``sunsky`` (``scalar_rgb``,
``emitter.eval``) over random directions, turbidities and albedos: relative
difference below 1e-5 (tests/test_sky.py).

The sun of Mitsuba 3's ``sunsky`` (``complex_sun`` false): a disk of half
aperture 0.5358/2 degrees around the sun direction, of uniform radiance chosen
so that its irradiance is constant whatever the aperture
(sunsky.h ``get_area_ratio``). Its irradiance, with E(lambda) the tabulated
spectral sun irradiance (``sampling_data.bin`` ``sun_irradiance[turbidity]
[elevation (deg - 2) / 3][320..720 nm step 40]``, linear in both), is
``mean_i(rgb_bar(lambda_i) E(lambda_i)) * 467.069 * MI_CIE_Y_NORMALIZATION``
(sunsky.cpp ``update_irradiance_data``: ``spectrum_to_srgb`` averages the 11
bands with the linear sRGB colour matching functions, zero outside
360-830 nm; sunsky.h ``SPEC_TO_RGB_SUN_CONV``).

Units. The canonical `SunLight` and `SkyLight` radiance is Mitsuba 3's RGB
``sunsky`` radiance, times the light's `scale`: a reader of another renderer's
sky folds that renderer's ratio into `scale`.

LuxCore ``sky2`` is the same model in other units: rendered with pyluxcore
2.11 (a grey plane lit by ``sky2`` only, ``groundalbedo`` 0, ``ground.enable``
0, linear pipeline), its radiance is this module's times `LUXCORE_SKY2_SCALE`
= 683 x 106.75026 = 72910.4 (the HW RGB data in photometric units, without
Mitsuba's CIE normalisation), within 0.1% in every channel at two sun
positions and turbidities (tests/test_sky.py). So a LuxCore reader gives a
``sky2`` the canonical ``scale = gain * LUXCORE_SKY2_SCALE``, and a LuxCore
writer writes ``gain = scale / LUXCORE_SKY2_SCALE``. Below the horizon,
without ``ground.enable``, LuxCore's sky2 is not black (see
`hosek_wilkie_sky`'s ``below_horizon``; `SkyLight.below_horizon`).

Preetham (LuxRender v1 ``sky``/``sun``/``sunsky``; Mitsuba 0.6 ``sun``) is
at the end of this module, with its units.

LuxCore's ``sun`` is not the Hosek-Wilkie sun (measured: the same luminance
as Mitsuba's sun for a high sun, 2.2 turbidity, but 0.57x for a 20-degree sun
at turbidity 4.5, and bluer): it is LuxRender v1's Preetham sun
(slg/lights/sunlight.cpp: the same spectrum, its colour the spectrum's XYZ
times 683, ``luxrays/core/color/spd.cpp`` ``SPD::ToXYZ``), so its radiance is
`preetham_sun_irradiance`'s times PREETHAM_NITS_PER_UNIT times gain (measured
with pyluxcore 2.11 within 1.6% per channel, tests/test_sky.py).

LuxRender v1 (lux lights/sun.cpp, sky.cpp, sky2.cpp) makes the same
sun, a Preetham sky and a spectral Hosek-Wilkie sky2 in a photometric film:
its gain 1 is canonical scale PREETHAM_NITS_PER_UNIT for ``sun`` and
``sky`` and LUXCORE_SKY2_SCALE for ``sky2`` (see Units below).
Mitsuba 0.6's units: formats/mitsuba/sky.py.

Not done yet: the
``sky2`` ``ground`` colour; Mitsuba 3's ``complex_sun`` limb darkening (the
sun is baked as a delta light, so its profile does not matter to a distant
light).
"""

from __future__ import annotations

import math

import numpy as np

from .data import mitsuba_data_file, read_tensor_file

# mitsuba3 include/mitsuba/core/spectrum.h
MI_CIE_Y_NORMALIZATION = 1.0 / 106.7502593994140625
# mitsuba3 include/mitsuba/render/sunsky.h
SUN_HALF_APERTURE = math.radians(0.5 * 0.5358)
SPEC_TO_RGB_SUN_CONV = 467.069280386
SUN_WAVELENGTHS = np.arange(320.0, 721.0, 40.0)  # the 11 bands of the data set
# LuxCore sky2 radiance / this module's (measured, see the module doc)
LUXCORE_SKY2_SCALE = 683.0 * 106.7502593994140625

__all__ = ["hosek_wilkie_sky", "hosek_wilkie_coefficients", "hosek_wilkie_sun_irradiance",
           "sun_solid_angle", "sky_frame", "MI_CIE_Y_NORMALIZATION", "SUN_HALF_APERTURE",
           "LUXCORE_SKY2_SCALE", "preetham_zenith", "preetham_perez", "preetham_sky_xyY", "preetham_sky",
           "preetham_sun_spectrum", "preetham_sun_irradiance", "PREETHAM_NITS_PER_UNIT", "PREETHAM_MULTIPLIERS",
           "luxrender_sky_xyz"]


def _datasets() -> dict[str, np.ndarray]:
    return read_tensor_file(mitsuba_data_file("sunsky/sunsky_datasets.bin", "the Hosek-Wilkie sky model"))


def _sampling() -> dict[str, np.ndarray]:
    return read_tensor_file(mitsuba_data_file("sunsky/sampling_data.bin", "the Hosek-Wilkie sun model"))


def _lerp_axis0(table: np.ndarray, t: float) -> np.ndarray:
    """Linear interpolation along the first axis at fractional index `t`
    (clamped), drjit ``take_interp``."""
    t = min(max(float(t), 0.0), table.shape[0] - 1.0)
    i = min(int(math.floor(t)), table.shape[0] - 2)
    f = t - i
    return (1.0 - f) * table[i] + f * table[i + 1]


def _albedo_rgb(albedo) -> np.ndarray:
    a = np.broadcast_to(np.asarray(albedo, dtype=np.float64), (3,))
    return np.clip(a, 0.0, 1.0)


def hosek_wilkie_coefficients(turbidity: float, albedo, sun_elevation: float):
    """(params (3, 9), mean radiance (3,)) for R, G, B at this turbidity
    (1..10), ground albedo (float or RGB) and sun elevation (radians)."""
    ds = _datasets()
    alb = _albedo_rgb(albedo)
    eta = min(max(sun_elevation, 0.0), math.pi / 2)
    x = min((2.0 * eta / math.pi) ** (1.0 / 3.0), 1.0 - 1e-7)
    bern = np.array([math.comb(5, i) * x ** i * (1 - x) ** (5 - i) for i in range(6)])
    out = []
    for name in ("sky_params_rgb", "sky_rad_rgb"):
        t = _lerp_axis0(ds[name], turbidity - 1.0)  # (albedo, ctrl, channel, ...)
        a = alb.reshape((1, 3) + (1,) * (t.ndim - 3))
        t = (1.0 - a) * t[0] + a * t[1]  # (ctrl, channel, ...)
        out.append(np.tensordot(bern, t, axes=(0, 0)))
    return out[0], out[1]


def hosek_wilkie_sky(directions: np.ndarray, sun_direction, turbidity: float, albedo=0.3,
                     below_horizon: str = "black") -> np.ndarray:
    """Sky radiance, linear sRGB in Mitsuba 3's units, for unit `directions`
    (..., 3) in a frame with +z up; `sun_direction` toward the sun, same frame.
    Black when the sun is below the horizon (as Mitsuba). Below the horizon:
    ``"black"`` (Mitsuba 3) or ``"horizon"``, LuxCore sky2's rule without
    ground: the formula with cos(theta) clamped to 0 and gamma from the true
    direction (measured with pyluxcore 2.11: a plane lit from below matches it
    within 0.05%; mirroring the direction or taking the horizon point of the
    same azimuth are 10-70% off)."""
    if below_horizon not in ("black", "horizon"):
        raise ValueError(f"below_horizon must be 'black' or 'horizon', not {below_horizon!r}")
    d = np.asarray(directions, dtype=np.float64)
    s = np.asarray(sun_direction, dtype=np.float64)
    s = s / np.linalg.norm(s)
    shape = d.shape[:-1]
    d = d.reshape(-1, 3)
    if s[2] < 0:
        return np.zeros(shape + (3,))
    params, rad = hosek_wilkie_coefficients(turbidity, albedo, math.asin(min(s[2], 1.0)))
    cos_theta = d[:, 2]
    cos_gamma = np.clip(d @ s, -1.0, 1.0)
    gamma = np.arccos(cos_gamma)
    above = cos_theta >= 0
    ct = np.maximum(cos_theta, 0.0)
    out = np.empty((d.shape[0], 3))
    for c in range(3):
        A, B, C, D, E, F, G, I, H = params[c]
        chi = (1 + cos_gamma ** 2) / (1 + H * H - 2 * H * cos_gamma) ** 1.5
        val = (1 + A * np.exp(B / (ct + 0.01))) * (C + D * np.exp(E * gamma) + F * cos_gamma ** 2
                                                   + G * chi + I * np.sqrt(ct))
        out[:, c] = val * rad[c]
    out *= MI_CIE_Y_NORMALIZATION
    if below_horizon == "black":
        out[~above] = 0.0
    return out.reshape(shape + (3,))


def hosek_wilkie_sun_irradiance(sun_elevation: float, turbidity: float) -> np.ndarray:
    """Irradiance (linear sRGB, Mitsuba 3 units) of the sun disk of Mitsuba 3's
    ``sunsky`` on a surface facing it, sun elevation in radians. Zero below
    the horizon."""
    if sun_elevation < 0:
        return np.zeros(3)
    from .spectra import rgb_matching  # the linear sRGB colour matching functions
    table = _sampling()["sun_irradiance"]  # (turbidity, elevation, band)
    t = _lerp_axis0(table, turbidity - 1.0)
    idx = min(max((math.degrees(sun_elevation) - 2.0) / 3.0, 0.0), t.shape[0] - 1.0 - 1e-7)
    spec = _lerp_axis0(t, idx)
    rgb_bar = rgb_matching(SUN_WAVELENGTHS)  # (11, 3), zero outside 360-830 nm
    rgb = (rgb_bar * spec[:, None]).mean(axis=0)
    return rgb * SPEC_TO_RGB_SUN_CONV * MI_CIE_Y_NORMALIZATION


def sun_solid_angle(half_aperture: float = SUN_HALF_APERTURE) -> float:
    return 2.0 * math.pi * (1.0 - math.cos(half_aperture))


def sky_frame(up) -> np.ndarray:
    """A 4x4 light-to-world rotation whose light-space +z is `up` (the frame
    the models are evaluated in): x and y complete a right-handed basis,
    x chosen from the world axis least aligned with up."""
    z = np.asarray(up, dtype=np.float64)
    z = z / np.linalg.norm(z)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


# ---------------------------------------------------------------- Preetham
#
# Preetham, Shirley, Smits, "A Practical Analytic Model for Daylight",
# SIGGRAPH 1999 (below: "the paper"), as LuxRender v1 evaluates it (LuxRender/
# lux lights/sky.cpp, lights/sun.cpp). Mitsuba 0.6's `sun` is this sun too
# (mitsuba src/emitters/sun.cpp: "Preetham et al."); its `sky` is Hosek-Wilkie
# (src/emitters/sky.cpp).
#
# Sky: each of Y, x, y is its zenith value times the Perez distribution
# F(theta, gamma) / F(0, theta_s), with
#     F(theta, gamma) = (1 + A exp(B / cos theta)) (1 + C exp(D gamma) + E cos^2 gamma)
# The five coefficients are linear in turbidity T (the paper's appendix A.2),
# LuxRender multiplies them by `aconst`..`econst` (alias `horizonbrightness`,
# `horizonsize`, `sunhalobrightness`, `sunhalosize`, `backscattering`, all 1
# by default). Zenith luminance (kcd/m^2, the paper eq. in A.2):
#     chi = (4/9 - T/120)(pi - 2 theta_s)
#     Y_z = (4.0453 T - 4.9710) tan(chi) - 0.2155 T + 2.4192
# and the zenith chromaticity is the paper's cubic in theta_s, quadratic in T.
# Below the horizon LuxRender clamps theta to pi/2 - 0.001 (sky.cpp
# GetSkySpectralRadiance): the horizon colour continues downward.

# (A, B, C, D, E) = slope * T + offset, the paper's appendix A.2
_PEREZ = {
    "Y": ((0.1787, -1.4630), (-0.3554, 0.4275), (-0.0227, 5.3251), (0.1206, -2.5771), (-0.0670, 0.3703)),
    "x": ((-0.0193, -0.2592), (-0.0665, 0.0008), (-0.0004, 0.2125), (-0.0641, -0.8989), (-0.0033, 0.0452)),
    "y": ((-0.0167, -0.2608), (-0.0950, 0.0092), (-0.0079, 0.2102), (-0.0441, -1.6537), (-0.0109, 0.0529)),
}
# zenith chromaticity: rows multiply T^2, T, 1; columns theta_s^3, ^2, ^1, ^0
_ZENITH_X = ((0.00166, -0.00375, 0.00209, 0.0), (-0.02903, 0.06377, -0.03202, 0.00394),
             (0.11693, -0.21196, 0.06052, 0.25886))
_ZENITH_Y = ((0.00275, -0.00610, 0.00317, 0.0), (-0.04214, 0.08970, -0.04153, 0.00516),
             (0.15346, -0.26756, 0.06670, 0.26688))
PREETHAM_MULTIPLIERS = ("horizonbrightness", "horizonsize", "sunhalobrightness", "sunhalosize", "backscattering")

# Units. The canonical unit of a physical (spectral) sky or sun is Mitsuba's:
# the y-bar weighted mean of the spectral radiance in W m^-2 sr^-1 nm^-1,
# sum(s ybar) / sum(ybar) (Mitsuba 0.6 Spectrum::fromContinuousSpectrum; the
# HW data through Mitsuba 3's MI_CIE_Y_NORMALIZATION), so that an RGB light
# of 1 and a flat spectrum of 1 W m^-2 sr^-1 nm^-1 light a scene alike.
# LuxRender v1's film is photometric instead: it adds XYZ = 683 integral(s
# xbar, ybar, zbar) (luxrays core/color/spectrumwavelengths.cpp: spd_ciex..z
# carry the factor 683 (720 - 380) / 4 per wavelength sample; color.cpp
# XYZColor(sw, SWCSpectrum)), while an RGB light of 1 has Y = 1.0000 there
# (spds/rgbillum.cpp, its basis scaled by 1/77722.484: computed here, XYZ
# 0.9517 1.0000 1.0857). Its sky's spectrum is normalised to SPD::Y() = Y
# cd/m^2 (sky.cpp, 683 sum(s ybar), spd.cpp), its sun is the spectrum in
# W m^-2 sr^-1 nm^-1 (sun.cpp). So a LuxRender v1 sun or sky of gain 1 is
# the canonical one of scale PREETHAM_NITS_PER_UNIT = 683 x 106.856895 (the
# sum of the 1 nm CIE 1931 y-bar table, 360-830 nm) = 72983: LuxRender's
# readers and writers put that factor into `scale` (as LuxCore's do, whose
# sun is the same, measured: tests/test_sky.py). LuxRender's tone mapping
# (fleximage `linear` sensitivity/exposure/fstop, `reinhard`, the default
# `autolinear`) scales the whole image and is not part of a light.
CIE_Y_SUM_1NM = 106.856895
PREETHAM_NITS_PER_UNIT = 683.0 * CIE_Y_SUM_1NM


def preetham_zenith(theta_s: float, turbidity: float) -> tuple[float, float, float]:
    """(Y in kcd/m^2, x, y) at the zenith for a sun at zenith angle
    `theta_s` (radians), the paper's appendix A.2."""
    T = turbidity
    chi = (4.0 / 9.0 - T / 120.0) * (math.pi - 2.0 * theta_s)
    Y = (4.0453 * T - 4.9710) * math.tan(chi) - 0.2155 * T + 2.4192
    th = np.array([theta_s ** 3, theta_s ** 2, theta_s, 1.0])
    tt = np.array([T * T, T, 1.0])
    return float(Y), float(tt @ np.array(_ZENITH_X) @ th), float(tt @ np.array(_ZENITH_Y) @ th)


def preetham_perez(turbidity: float, multipliers=(1.0,) * 5) -> dict[str, np.ndarray]:
    """The Perez coefficients A..E for Y, x and y at this turbidity, each
    times LuxRender's multiplier (aconst..econst)."""
    m = np.asarray(multipliers, dtype=np.float64)
    return {k: np.array([a * turbidity + b for a, b in v]) * m for k, v in _PEREZ.items()}


def _perez(c: np.ndarray, cos_theta, gamma):
    A, B, C, D, E = c
    return (1.0 + A * np.exp(B / cos_theta)) * (1.0 + C * np.exp(D * gamma) + E * np.cos(gamma) ** 2)


def preetham_sky_xyY(directions, sun_direction, turbidity: float, multipliers=(1.0,) * 5) -> np.ndarray:
    """(x, y, Y in cd/m^2) of the sky along unit `directions` (..., 3), +z up,
    LuxRender's rule below the horizon (theta clamped to pi/2 - 0.001)."""
    d = np.asarray(directions, dtype=np.float64)
    s = np.asarray(sun_direction, dtype=np.float64)
    s = s / np.linalg.norm(s)
    theta_s = math.acos(min(max(s[2], -1.0), 1.0))
    theta = np.minimum(np.arccos(np.clip(d[..., 2], -1.0, 1.0)), math.pi / 2 - 0.001)
    gamma = np.arccos(np.clip(d @ s, -1.0, 1.0))
    zY, zx, zy = preetham_zenith(theta_s, turbidity)
    coef = preetham_perez(turbidity, multipliers)
    out = np.empty(d.shape[:-1] + (3,))
    for i, (key, zenith) in enumerate((("x", zx), ("y", zy), ("Y", zY * 1000.0))):
        out[..., i] = zenith * _perez(coef[key], np.cos(theta), gamma) / _perez(coef[key], 1.0, theta_s)
    return out


def xyY_to_rgb(xyY: np.ndarray) -> np.ndarray:
    from .spectra import XYZ_TO_SRGB
    x, y, Y = xyY[..., 0], xyY[..., 1], xyY[..., 2]
    xyz = np.stack([x * Y / y, Y, (1.0 - x - y) * Y / y], axis=-1)
    return xyz @ XYZ_TO_SRGB.T


# The CIE daylight components S0, S1, S2 (CIE 15, 300..830 nm every 10 nm),
# which LuxRender v1's sky.cpp ChromaticityToSpectrum mixes (its
# lights/data/skychroma_spect.h lists them).
_DAYLIGHT_S = np.array([
    (0.04, 6.0, 29.6, 55.3, 57.3, 61.8, 61.5, 68.8, 63.4, 65.8, 94.8, 104.8, 105.9, 96.8, 113.9, 125.6, 125.5, 121.3,
     121.3, 113.5, 113.1, 110.8, 106.5, 108.8, 105.3, 104.4, 100.0, 96.0, 95.1, 89.1, 90.5, 90.3, 88.4, 84.0, 85.1,
     81.9, 82.6, 84.9, 81.3, 71.9, 74.3, 76.4, 63.3, 71.7, 77.0, 65.2, 47.7, 68.6, 65.0, 66.0, 61.0, 53.3, 58.9, 61.9),
    (0.02, 4.5, 22.4, 42.0, 40.6, 41.6, 38.0, 42.4, 38.5, 35.0, 43.4, 46.3, 43.9, 37.1, 36.7, 35.9, 32.6, 27.9, 24.3,
     20.1, 16.2, 13.2, 8.6, 6.1, 4.2, 1.9, 0.0, -1.6, -3.5, -3.5, -5.8, -7.2, -8.6, -9.5, -10.9, -10.7, -12.0, -14.0,
     -13.6, -12.0, -13.3, -12.9, -10.6, -11.6, -12.2, -10.2, -7.8, -11.2, -10.4, -10.6, -9.7, -8.3, -9.3, -9.8),
    (0.0, 2.0, 4.0, 8.5, 7.8, 6.7, 5.3, 6.1, 3.0, 1.2, -1.1, -0.5, -0.7, -1.2, -2.6, -2.9, -2.8, -2.6, -2.6, -1.8,
     -1.5, -1.3, -1.2, -1.0, -0.5, -0.3, 0.0, 0.2, 0.5, 2.1, 3.2, 4.1, 4.7, 5.1, 6.7, 7.3, 8.6, 9.8, 10.2, 8.3, 9.6,
     8.5, 7.0, 7.6, 8.0, 6.7, 5.2, 7.4, 6.8, 7.0, 6.4, 5.5, 6.1, 6.5)])


def _daylight_basis_xyz() -> tuple[np.ndarray, np.ndarray]:
    """(film XYZ (3 components, 3), SPD::Y() (3,)) of S0, S1, S2, both
    without the factor 683 (it cancels): the film integrates 380..720 nm
    (luxrays spectrumwavelengths.h WAVELENGTH_START/END), SPD::Y() sums the
    1 nm y-bar table over 360..830 (spd.cpp); the SPDs are linear between
    their 10 nm samples (RegularSPD)."""
    from .spectra import cie_xyz
    grid = np.arange(360.0, 830.5, 1.0)
    lam = np.arange(300.0, 831.0, 10.0)
    spd = np.stack([np.interp(grid, lam, comp) for comp in _DAYLIGHT_S])  # (3, n)
    cmf = cie_xyz(grid)
    film = (grid >= 380.0) & (grid <= 720.0)
    return spd[:, film] @ cmf[film], spd @ cmf[:, 1]


def luxrender_sky_xyz(xyY: np.ndarray) -> np.ndarray:
    """The film XYZ of LuxRender v1's sky spectrum for chromaticity (x, y)
    and luminance Y (sky.cpp ChromaticityToSpectrum: S0 + M1 S1 + M2 S2 with
    the CIE daylight weights of (x, y), divided by its own SPD::Y(), times
    Y). Its chromaticity is near (x, y) but not (x, y) itself."""
    x, y, Y = xyY[..., 0], xyY[..., 1], xyY[..., 2]
    den = 1.0 / (0.0241 + 0.2562 * x - 0.7341 * y)
    w = np.stack([np.ones_like(x), (-1.3515 - 1.7703 * x + 5.9114 * y) * den,
                  (0.03 - 31.4424 * x + 30.0717 * y) * den], axis=-1)  # (..., 3): 1, M1, M2
    film, spd_y = _daylight_basis_xyz()
    return (w @ film) * (Y / (w @ spd_y))[..., None]


def preetham_sky(directions, sun_direction, turbidity: float, multipliers=(1.0,) * 5,
                 below_horizon: str = "horizon") -> np.ndarray:
    """Sky radiance, linear sRGB in canonical units (LuxRender's film value
    / PREETHAM_NITS_PER_UNIT, see Units), for unit `directions` (..., 3),
    +z up, with LuxRender v1's colour: its daylight-basis spectrum through
    its film (`luxrender_sky_xyz`), then XYZ to linear sRGB (an RGB light
    of LuxRender goes through the same film, so the film's colour space,
    fleximage `colorspace_*`, tints both alike and is not folded in).
    `below_horizon`: ``"horizon"`` (LuxRender) or ``"black"``."""
    if below_horizon not in ("black", "horizon"):
        raise ValueError(f"below_horizon must be 'black' or 'horizon', not {below_horizon!r}")
    from .spectra import XYZ_TO_SRGB
    d = np.asarray(directions, dtype=np.float64)
    xyz = luxrender_sky_xyz(preetham_sky_xyY(d, sun_direction, turbidity, multipliers))
    rgb = xyz @ XYZ_TO_SRGB.T / PREETHAM_NITS_PER_UNIT
    if below_horizon == "black":
        rgb[d[..., 2] < 0] = 0.0
    return rgb


# Sun: the extraterrestrial solar spectral radiance (W m^-2 sr^-1 nm^-1,
# 380..750 nm every 10 nm) and the absorption coefficients of ozone, mixed
# gases and water vapour, the paper's appendix A.1 tables (from Iqbal, "An
# Introduction to Solar Radiation", 1983, pp. 127-130), as LuxRender v1 lists
# them (lights/data/sun_spect.h).
_SOL_RADIANCE = (16559.0, 16233.7, 21127.5, 25888.2, 25829.1, 24232.3, 26760.5, 29658.3, 30545.4, 30057.5,
                 30663.7, 28830.4, 28712.1, 27825.0, 27100.6, 27233.6, 26361.3, 25503.8, 25060.2, 25311.6,
                 25355.9, 25134.2, 24631.5, 24173.2, 23685.3, 23212.1, 22827.7, 22339.8, 21970.2, 21526.7,
                 21097.9, 20728.3, 20240.4, 19870.8, 19427.2, 19072.4, 18628.9, 18259.2)
_K_O_NM = (300, 305, 310, 315, 320, 325, 330, 335, 340, 345, 350, 355, 445, 450, 455, 460, 465, 470, 475, 480,
           485, 490, 495, 500, 505, 510, 515, 520, 525, 530, 535, 540, 545, 550, 555, 560, 565, 570, 575, 580,
           585, 590, 595, 600, 605, 610, 620, 630, 640, 650, 660, 670, 680, 690, 700, 710, 720, 730, 740, 750,
           760, 770, 780, 790)
_K_O = (10.0, 4.8, 2.7, 1.35, 0.8, 0.380, 0.160, 0.075, 0.04, 0.019, 0.007, 0.0, 0.003, 0.003, 0.004, 0.006,
        0.008, 0.009, 0.012, 0.014, 0.017, 0.021, 0.025, 0.03, 0.035, 0.04, 0.045, 0.048, 0.057, 0.063, 0.07,
        0.075, 0.08, 0.085, 0.095, 0.103, 0.110, 0.12, 0.122, 0.12, 0.118, 0.115, 0.12, 0.125, 0.130, 0.12,
        0.105, 0.09, 0.079, 0.067, 0.057, 0.048, 0.036, 0.028, 0.023, 0.018, 0.014, 0.011, 0.010, 0.009,
        0.007, 0.004, 0.0, 0.0)
_K_G_NM, _K_G = (759, 760, 770, 771), (0.0, 3.0, 0.210, 0.0)
_K_WA_NM = (689, 690, 700, 710, 720, 730, 740, 750, 760, 770, 780, 790, 800)
_K_WA = (0.0, 0.016, 0.024, 0.0125, 1.0, 0.87, 0.061, 0.001, 1e-5, 1e-5, 6e-4, 0.0175, 0.036)
# lights/sun.cpp: the sun's disk (NASA radius and mean distance); LuxRender
# scales the radiance by 1 / relsize^2, so the irradiance keeps this disk's.
LUXRENDER_SUN_SIN_HALF_ANGLE = 695500.0 / 149600000.0


def preetham_sun_spectrum(theta_s: float, turbidity: float) -> tuple[np.ndarray, np.ndarray]:
    """(wavelengths nm, spectral radiance W m^-2 sr^-1 nm^-1) of the sun seen
    through the atmosphere at zenith angle `theta_s` (radians, below pi/2):
    the extraterrestrial radiance times the transmittances of Rayleigh
    scattering, aerosols (Angstrom: alpha 1.3, beta = 0.04608 T - 0.04586),
    ozone (0.35 cm), mixed gases and water vapour (2 cm), with Kasten's
    relative optical mass (the paper's appendix A.1; lights/sun.cpp samples
    it every 5 nm over 350..800)."""
    lam = np.arange(350.0, 800.5, 5.0)
    um = lam / 1000.0
    beta = 0.04608365822050 * turbidity - 0.04586025928522
    m = 1.0 / (math.cos(theta_s) + 0.00094 * (1.6386 - theta_s) ** -1.253)
    sol = np.interp(lam, np.arange(380.0, 751.0, 10.0), _SOL_RADIANCE, left=0.0, right=0.0)
    k_o = np.interp(lam, _K_O_NM, _K_O, left=0.0, right=0.0)
    k_g = np.interp(lam, _K_G_NM, _K_G, left=0.0, right=0.0)
    k_wa = np.interp(lam, _K_WA_NM, _K_WA, left=0.0, right=0.0)
    w = 2.0
    tau = (np.exp(-m * 0.008735 * um ** -4.08) * np.exp(-m * beta * um ** -1.3) * np.exp(-m * k_o * 0.35)
           * np.exp(-1.41 * k_g * m / (1.0 + 118.93 * k_g * m) ** 0.45)
           * np.exp(-0.2385 * k_wa * w * m / (1.0 + 20.07 * k_wa * w * m) ** 0.45))
    return lam, sol * tau


def preetham_sun_irradiance(sun_elevation: float, turbidity: float) -> np.ndarray:
    """Irradiance (linear sRGB, canonical units: the y-bar weighted mean of
    the spectrum, see Units) of LuxRender's `sun` (any relsize) on a surface
    facing it; LuxRender v1's and LuxCore's films show it times
    PREETHAM_NITS_PER_UNIT times gain. Zero below the horizon (where the
    model's optical mass is not defined)."""
    if sun_elevation <= 0:
        return np.zeros(3)
    from .spectra import XYZ_TO_SRGB, cie_xyz
    lam, rad = preetham_sun_spectrum(math.pi / 2 - sun_elevation, turbidity)
    grid = np.arange(360.0, 830.5, 1.0)
    cmf = cie_xyz(grid)
    spec = np.interp(grid, lam, rad, left=0.0, right=0.0)
    xyz = (cmf * spec[:, None]).sum(axis=0) / cmf[:, 1].sum()  # the film's y-bar weighted mean
    solid = math.pi * LUXRENDER_SUN_SIN_HALF_ANGLE ** 2  # sun.cpp: Le * pi sin^2(theta_max)
    return XYZ_TO_SRGB @ xyz * solid

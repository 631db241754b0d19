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

Not done yet: Preetham (Mitsuba 0.6 ``sky``/``sun``, LuxCore and LuxRender
``sky``/``sunsky``); LuxCore's ``sun``, which is not the Hosek-Wilkie sun
(measured: the same luminance as Mitsuba's sun for a high sun, 2.2
turbidity, but 0.57x for a 20-degree sun at turbidity 4.5, and bluer); the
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
           "LUXCORE_SKY2_SCALE"]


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

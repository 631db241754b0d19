"""LuxCore / LuxRender semantics shared by the LuxCore reader and writer and
usable by the LuxRender v1 (.lxs) package: both renderers share material
names, roughness, metal presets, emission and uv conventions.

Each function states the fact it encodes and where it comes from.
"""

from __future__ import annotations

import math

from ...scene.spectra import RGB, NamedSpectrum
from ..pbrt.spectra_data import METAL_RGB

# LuxCore fresnelpreset names (src/slg/textures/fresnel/fresnelpreset.cpp; the
# default is "aluminium") and LuxRender v1 metal names, to pbrt-v4 metals.
METAL_PRESETS = {"gold": "Au", "silver": "Ag", "copper": "Cu", "aluminium": "Al", "aluminum": "Al"}
PRESET_OF_METAL = {"Au": "gold", "Ag": "silver", "Cu": "copper", "Al": "aluminium"}


def metal_preset_spectra(preset: str) -> tuple[NamedSpectrum, NamedSpectrum] | None:
    """(eta, k) named spectra of a LuxCore/LuxRender metal preset, or None
    (``amorphous carbon`` has no pbrt-v4 counterpart)."""
    m = METAL_PRESETS.get(preset.lower())
    if m is None:
        return None
    return NamedSpectrum(f"metal-{m}-eta"), NamedSpectrum(f"metal-{m}-k")


def preset_of(eta, k) -> str | None:
    """The LuxCore preset for a conductor given by pbrt-v4 named spectra."""
    if isinstance(eta, NamedSpectrum) and isinstance(k, NamedSpectrum):
        pe, pk = eta.name.split("-"), k.name.split("-")
        if len(pe) == 3 and len(pk) == 3 and pe[1] == pk[1] and pe[2] == "eta" and pk[2] == "k":
            return PRESET_OF_METAL.get(pe[1])
    return None


def spectrum_rgb(value):
    """An RGB for a named metal spectrum (the Mitsuba-3 conversion of
    pbrt/spectra_data.py), a float or an RGB; None when there is none."""
    if isinstance(value, (int, float)):
        return RGB(float(value), float(value), float(value))
    if isinstance(value, RGB):
        return value
    if isinstance(value, NamedSpectrum) and value.name.startswith("metal-"):
        _, metal, part = value.name.split("-")
        if metal in METAL_RGB:
            return RGB(*METAL_RGB[metal][0 if part == "eta" else 1])
    return None


# Roughness. LuxCore's and LuxRender's microfacet distribution is Schlick's
# with r = u*v, which equals GGX with alpha^2 = r (LuxCore
# src/slg/materials/metal2.cpp, material.cpp); so isotropic u = alpha
# (checked by rendering against pbrt-v4, FORMAT-FACTS "Roughness").
def alpha_from_lux_roughness(r: float) -> float:
    return r


def lux_roughness_from_alpha(alpha: float) -> float:
    return alpha


# glossy2 (and LuxRender glossy): `ks` is the coat's reflectance at normal
# incidence (Schlick's F0, src/slg/materials/glossy2.cpp uses
# FresnelSlick_Evaluate(ks, ...)) unless `index` > 0. The canonical
# CoatedDiffuse holds a coat eta and a specular scale instead: a grey F0
# gives eta = (1 + sqrt F0)/(1 - sqrt F0), a coloured one is that eta for its
# largest channel with the colour ratio (<= 1) kept in `specular`, so both
# ways are exact.
def f0_of_eta(eta: float) -> float:
    return ((eta - 1.0) / (eta + 1.0)) ** 2


def coat_from_ks(ks) -> tuple[float, object]:
    """(eta, specular) for a numeric glossy ks (float or RGB)."""
    if isinstance(ks, RGB):
        f = max(ks.r, ks.g, ks.b)
    else:
        f = float(ks)
    f = min(max(f, 1e-6), 0.999)
    eta = (1 + math.sqrt(f)) / (1 - math.sqrt(f))
    specular = RGB(ks.r / f, ks.g / f, ks.b / f) if isinstance(ks, RGB) else 1.0
    if isinstance(specular, RGB) and specular == RGB(1.0, 1.0, 1.0):
        specular = 1.0
    return eta, specular


def ks_from_coat(eta: float, specular) -> object:
    f = f0_of_eta(eta)
    if isinstance(specular, RGB):
        return RGB(specular.r * f, specular.g * f, specular.b * f)
    return float(specular) * f


# Emission. A LuxCore material's emission is `emission` (colour or texture)
# times `emission.gain`; with power*efficiency > 0 it is rescaled to
# L = colour*gain*P*eff / (Y(colour)*pi*A) (src/slg/materials/material.cpp
# UpdateEmittedFactor, with `emission.normalizebycolor` true, the default).
# pbrt-v4's area light `power` has the same definition (power / (pi*A*Y)),
# so the canonical AreaEmission keeps power = P*eff.
def emission_power(power: float, efficiency: float) -> float | None:
    """The canonical power of a LuxCore emission (None: given by radiance)."""
    p = max(power, 0.0) * max(efficiency, 0.0)
    return p if p > 0 and math.isfinite(p) else None


# Texture coordinates. LuxCore and LuxRender look images up with v = 0 at
# the top row and meshes store uvs in that convention (FORMAT-FACTS "Image
# textures", checked by rendering); the canonical model has v = 0 at the
# bottom. So mesh v' = 1 - v, and a uv mapping (s, t) = (su*u + du, sv*v + dv)
# becomes, in the canonical frame, the same su, sv, du and dv' = 1 - sv - dv.
def flip_v_offset(sv: float, dv: float) -> float:
    """The v offset of a uv mapping, from one v convention to the other (its
    own inverse)."""
    return 1.0 - sv - dv


# Image gamma. LuxCore `imagemap` gamma defaults to 2.2 for every file (a
# power curve; src/slg/scene/parsetextures.cpp, FORMAT-FACTS); LuxRender v1's
# to 1.0. LuxCore `infinite` gamma defaults to 2.2 too (parselights.cpp).
LUXCORE_IMAGE_GAMMA = 2.2


def encoding_of_gamma(gamma: float) -> str:
    return "linear" if gamma == 1.0 else f"gamma {gamma:g}"


def gamma_of_encoding(encoding: str) -> tuple[float, bool]:
    """(gamma, exact) for a canonical image encoding; sRGB becomes 2.2, an
    approximation."""
    if encoding == "linear":
        return 1.0, True
    if encoding.startswith("gamma "):
        return float(encoding.split()[1]), True
    return 2.2, False


def sampled_to_rgb(wavelengths, values) -> RGB:
    """Linear sRGB of a tabulated reflectance-like spectrum (eta, k, albedo):
    equal-energy weighting by the CIE 1931 curves (the multi-lobe fits of
    Wyman, Sloan and Shirley, JCGT 2013), normalised so that a constant 1 is
    RGB 1 up to the fit's accuracy (about 1%) — the conversion Mitsuba 3's RGB
    variants apply to spectral data (see pbrt/spectra_data.py)."""
    import numpy as np

    lam = np.arange(360.0, 831.0, 1.0)
    v = np.interp(lam, np.asarray(wavelengths, float), np.asarray(values, float))
    from ...scene.spectra import wyman_xyz
    xb, yb, zb = wyman_xyz(lam).T
    norm = float(np.sum(yb))
    X, Y, Z = (float(np.sum(v * c)) / norm for c in (xb, yb, zb))
    # XYZ (equal-energy white at X = Y = Z = 1) to linear sRGB, then keep the
    # equal-energy white at RGB 1 (no chromatic adaptation, as Mitsuba does)
    m = np.array([[3.2404542, -1.5371385, -0.4985314], [-0.9692660, 1.8760108, 0.0415560],
                  [0.0556434, -0.2040259, 1.0572252]])
    white = m @ np.array([float(np.sum(xb)) / norm, 1.0, float(np.sum(zb)) / norm])
    rgb = (m @ np.array([X, Y, Z])) / white
    return RGB(*(max(float(c), 0.0) for c in rgb))

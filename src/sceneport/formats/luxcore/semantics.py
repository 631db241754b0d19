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
        metal, _, part = value.name[len("metal-"):].rpartition("-")  # "metal-a-C-eta" too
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
    if isinstance(specular, RGB) and all(abs(c - 1.0) < 1e-12 for c in (specular.r, specular.g, specular.b)):
        specular = 1.0  # a grey Ks (division rounding aside)
    return eta, specular


def ks_from_coat(eta: float, specular) -> object:
    f = f0_of_eta(eta)
    if isinstance(specular, RGB):
        return RGB(specular.r * f, specular.g * f, specular.b * f)
    return float(specular) * f


# Emission. A LuxCore material's emission is `emission` (colour or texture)
# times `emission.gain`. With power*efficiency > 0 a LuxCore emitter emits
# colour*gain*P*eff / (Y(colour)*k), k = pi*A for a surface (emission.theta
# 90), 4 pi for a point light, 2 pi (1 - (cos start + cos end)/2) for a spot;
# without the 1/Y(colour) when `normalizebycolor` is false
# (src/slg/materials/material.cpp UpdateEmittedFactor, slg/lights/
# pointlight.cpp and spotlight.cpp Preprocess; Y is luxrays Spectrum::Y()).
# pbrt-v4's power, the canonical one, does not divide an RGB by its
# luminance: colour*scale*P/k (src/pbrt/lights.cpp with
# util/spectrum.cpp SpectrumToPhotometric, which looks at the RGB's
# illuminant only). So the canonical colour is colour*gain/Y(colour) and
# its power P*eff, and the writer turns `normalizebycolor` off.
LUX_LUMINANCE = (0.212671, 0.715160, 0.072169)  # luxrays Spectrum::Y()


def lux_luminance(v) -> float | None:
    """LuxCore's Y of a constant colour (None for anything else)."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, RGB):
        return sum(w * c for w, c in zip(LUX_LUMINANCE, v.as_tuple()))
    return None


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


# Spectra to RGB: one conversion for the whole project, by what the spectrum
# stands for (assets/spectra.py `spectrum_to_rgb`); the writer says which.


def _channels(v):
    if isinstance(v, (int, float)):
        return (float(v),) * 3
    if isinstance(v, RGB):
        return v.as_tuple()
    return None


def energy_conserving_transmittance(kr, kt):
    """The transmittance that LuxCore's mattetranslucent renders (slg/
    materials/mattetranslucent.cpp: ``t = Kt (1 - Kr)``, both clamped to
    [0, 1]) and LuxRender v1's with ``energyconserving`` true (lux
    materials/mattetranslucent.cpp; false, its default, keeps Kt as is).
    None when Kr or Kt is a texture (the product is not formed)."""
    r, t = _channels(kr), _channels(kt)
    if r is None or t is None:
        return None
    out = [min(max(b, 0.0), 1.0) * (1.0 - min(max(a, 0.0), 1.0)) for a, b in zip(r, t)]
    return out[0] if isinstance(kr, (int, float)) and isinstance(kt, (int, float)) else RGB(*out)


def luxcore_kt_for(reflectance, transmittance):
    """(kt, exact) for LuxCore's mattetranslucent to render `transmittance`
    beside `reflectance` (the inverse of `energy_conserving_transmittance`):
    kt = T / (1 - R), which LuxCore clamps to 1 (then not exact: R + T > 1
    cannot be rendered). (transmittance, False) for textures."""
    r, t = _channels(reflectance), _channels(transmittance)
    if r is not None and not any(r):
        return transmittance, True  # kr 0: kt is the transmittance
    if r is None or t is None:
        return transmittance, False
    kt, exact = [], True
    for a, b in zip(r, t):
        a = min(max(a, 0.0), 1.0)
        want = b / (1.0 - a) if a < 1.0 else (0.0 if b == 0 else math.inf)
        exact &= want <= 1.0 + 1e-9
        kt.append(min(want, 1.0))
    if isinstance(reflectance, (int, float)) and isinstance(transmittance, (int, float)):
        return kt[0], exact
    return RGB(*kt), exact


def constant_of(value, textures: dict):
    """`value` itself, or the value of the constant texture it names (so
    that products of constants, as above, can be formed)."""
    from ...scene.textures import ConstantTexture, TextureRef
    seen = set()
    while isinstance(value, TextureRef) and value.name not in seen:
        seen.add(value.name)
        tex = textures.get(value.name)
        if not isinstance(tex, ConstantTexture):
            break
        value = tex.value
    return value


def fresnelcolor_eta_k(kr):
    """The complex IOR LuxCore's fresnelcolor texture evaluates for a
    constant kr (a number or RGB): n = (1 + sqrt r) / (1 - sqrt r), k = 2
    sqrt(r / (1 - r)), r clamped to [0, 0.999] (slg/textures/fresnel/
    fresneltexture.cpp ApproxN, ApproxK)."""
    def one(r):
        r = min(max(float(r), 0.0), 0.999)
        return (1 + math.sqrt(r)) / (1 - math.sqrt(r)), 2 * math.sqrt(r / (1 - r))
    if isinstance(kr, (int, float)):
        n, k = one(kr)
        return RGB(n, n, n), RGB(k, k, k)
    pairs = [one(c) for c in kr.as_tuple()]
    return RGB(*(p[0] for p in pairs)), RGB(*(p[1] for p in pairs))

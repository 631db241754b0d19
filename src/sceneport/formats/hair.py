"""Hair fibre parameters shared by the readers and writers (`M.Hair`).

The canonical hair is pbrt's (pbrt-v3 src/materials/hair.cpp, pbrt-v4
src/pbrt/bxdfs.cpp HairBxDF). Here: its absorption formulas, the inverse of
its reflectance fit (the colour a diffuse approximation uses), and the
mapping to Tungsten's d'Eon et al. 2011 roughness (tungsten
src/core/bsdfs/HairBcsdf.cpp).
"""

from __future__ import annotations

import math

from ..scene import materials as M
from ..scene.spectra import RGB

# d'Eon et al. 2011 per unit radius; the same numbers in pbrt-v3 hair.cpp
# SigmaAFromConcentration, mitsuba3 src/bsdfs/hair.cpp, tungsten HairBcsdf.cpp.
EUMELANIN_SIGMA_A = (0.419, 0.697, 1.37)
PHEOMELANIN_SIGMA_A = (0.187, 0.4, 1.05)

# Tungsten's fibre index is a constant (HairBcsdf.hpp `Eta = 1.55f`).
TUNGSTEN_ETA = 1.55


def sigma_a_from_concentration(eumelanin: float, pheomelanin: float) -> RGB:
    e, p = max(0.0, float(eumelanin)), max(0.0, float(pheomelanin))
    return RGB(*(e * a + p * b for a, b in zip(EUMELANIN_SIGMA_A, PHEOMELANIN_SIGMA_A)))


def _reflectance_fit(beta_n: float) -> float:
    # pbrt-v3 hair.cpp SigmaAFromReflectance: sigma_a = (ln c / fit(beta_n))^2
    b = float(beta_n)
    return 5.969 - 0.215 * b + 2.532 * b ** 2 - 10.73 * b ** 3 + 5.574 * b ** 4 + 0.245 * b ** 5


def sigma_a_from_reflectance(colour: RGB, beta_n: float) -> RGB:
    fit = _reflectance_fit(beta_n)
    # pbrt-v4 clamps the colour to [0, 1]; ln 0 would be infinite absorption.
    return RGB(*((math.log(min(max(c, 1e-6), 1.0)) / fit) ** 2 for c in _rgb(colour)))


def reflectance_from_sigma_a(sigma_a: RGB, beta_n: float) -> RGB:
    """The inverse of `sigma_a_from_reflectance`: the multiple-scattering
    colour of a fibre of this absorption (Chiang et al. 2016, section 4.2)."""
    fit = _reflectance_fit(beta_n)
    return RGB(*(math.exp(-math.sqrt(max(s, 0.0)) * fit) for s in _rgb(sigma_a)))


def _rgb(v) -> tuple[float, float, float]:
    if isinstance(v, RGB):
        return (v.r, v.g, v.b)
    return (float(v),) * 3


def _const(v) -> bool:
    return isinstance(v, (int, float, RGB))


def constant_sigma_a(h: M.Hair) -> RGB | None:
    """The fibre's absorption when it is constant (pbrt's precedence:
    sigma_a, then reflectance, then melanin), else None (a texture)."""
    if h.sigma_a is not None:
        return RGB(*_rgb(h.sigma_a)) if _const(h.sigma_a) else None
    if h.reflectance is not None:
        ok = _const(h.reflectance) and _const(h.beta_n)
        return sigma_a_from_reflectance(RGB(*_rgb(h.reflectance)), h.beta_n) if ok else None
    if _const(h.eumelanin) and _const(h.pheomelanin):
        return sigma_a_from_concentration(h.eumelanin, h.pheomelanin)
    return None


def hair_colour(h: M.Hair) -> RGB:
    """The colour a diffuse stand-in for `h` gets: its reflectance, or the
    reflectance its absorption gives (pbrt's fit inverted); a mid brown when
    textured."""
    if h.sigma_a is None and h.reflectance is not None and _const(h.reflectance):
        return RGB(*_rgb(h.reflectance))
    sa = constant_sigma_a(h)
    bn = float(h.beta_n) if _const(h.beta_n) else 0.3
    return reflectance_from_sigma_a(sa if sa is not None else sigma_a_from_concentration(1.3, 0.0), bn)


def as_diffuse(h: M.Hair) -> M.Diffuse:
    """The diffuse stand-in for a target without a hair BSDF."""
    return M.Diffuse(name=h.name, bump=h.bump, normal_map=h.normal_map, one_sided=h.one_sided,
                     reflectance=hair_colour(h))


# Longitudinal variance v = (0.726 b + 0.812 b^2 + 3.7 b^20)^2 (pbrt-v3
# hair.cpp HairBSDF, mitsuba3 hair.cpp update()); Tungsten's is
# beta_R^2 with beta_R = max(pi/2 * roughness, 0.04) (HairBcsdf.cpp
# prepareForRender), with the same /4 (TT) and x4 (TRT) lobe ratios.
def _beta_m_std(beta_m: float) -> float:
    b = float(beta_m)
    return 0.726 * b + 0.812 * b ** 2 + 3.7 * b ** 20


# Azimuthal: pbrt's logistic of scale s = sqrt(pi/8)(0.265 b + 1.194 b^2 +
# 5.372 b^22), whose standard deviation is s pi / sqrt(3); Tungsten's wrapped
# Gaussian has the standard deviation beta_R of the R lobe.
def _beta_n_std(beta_n: float) -> float:
    b = float(beta_n)
    return math.sqrt(math.pi / 8) * (0.265 * b + 1.194 * b ** 2 + 5.372 * b ** 22) * math.pi / math.sqrt(3)


def _invert(f, target: float) -> float:
    lo, hi = 0.0, 1.0
    for _ in range(60):  # f increases on [0, 1]
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def tungsten_roughness(beta_m: float) -> float:
    """Tungsten `roughness` with the longitudinal variance of pbrt's beta_m."""
    return _beta_m_std(beta_m) / (math.pi / 2)


def beta_m_from_tungsten(roughness: float) -> float:
    return _invert(_beta_m_std, max(math.pi / 2 * float(roughness), 0.04))


def beta_n_from_tungsten(roughness: float) -> float:
    """pbrt's beta_n whose logistic has the standard deviation of Tungsten's
    azimuthal Gaussian (an approximation: other shape)."""
    return _invert(_beta_n_std, max(math.pi / 2 * float(roughness), 0.04))


def tungsten_azimuthal_matches(h: M.Hair) -> bool:
    """Whether Tungsten's single roughness reproduces `h`'s beta_n too (its
    azimuthal width follows the longitudinal one)."""
    if not (_const(h.beta_m) and _const(h.beta_n)):
        return False
    implied = beta_n_from_tungsten(tungsten_roughness(h.beta_m))
    return abs(implied - float(h.beta_n)) < 0.01

"""Coated diffuse (plastic) materials: the diffuse reflectance each target
needs so that its plastic shows the source model's albedo.

The renderers' models of a diffuse base under a dielectric coat differ in
how much of the base's light gets out, so the same `CoatedDiffuse.diffuse`
renders at different brightness (pbrt-v4's coateddiffuse with base 0.2 shows
a diffuse albedo of 0.081, Mitsuba 3's plastic 0.18, LuxCore's glossy2
0.19). Each model's *diffuse albedo* (light that went through the base,
averaged over a uniformly lit hemisphere and cosine-weighted view
directions: what a sphere under a white sky shows) is a function of the base
reflectance `rho`, the coat's index `eta` and its microfacet alpha:

- ``"layered"`` (pbrt-v4 src/pbrt/bxdfs.h LayeredBxDF, a DielectricBxDF over
  a DiffuseBxDF, no medium): light refracts in, is attenuated by
  exp(-thickness/|cos|) per crossing, hits the base, leaves with the coat's
  transmittance from inside (total internal reflection included) or is
  reflected back down. The walk stops after `max_depth` steps (one per
  layer crossing: max_depth // 2 base bounces). Summed exactly for a smooth
  coat; for a rough one with the rough interface's directional R and T
  (within 1.3% of a random walk of LayeredBxDF, tests/test_coated.py).
- ``"mitsuba-plastic"`` (mitsuba3 src/bsdfs/plastic.cpp, roughplastic.cpp
  with `nonlinear` false, the default; Tungsten plastic.cpp the same): the
  diffuse part is divided by 1 - R_internal, so the diffuse albedo is
  rho t(mu_view) (t = 1 - F for a smooth coat): `mitsuba_diffuse_factor`.
- ``"pbrt-v3-plastic"``, ``"pbrt-v3-uber"`` (pbrt-v3 materials/plastic.cpp,
  uber.cpp): Kd / pi added to the coat's lobe unattenuated: albedo rho.
- ``"ashikhmin-shirley"`` (LuxCore slg/materials/glossy2.cpp, LuxRender v1
  glossy): kd / pi times (1 - Schlick(ks, l.h)), no internal scattering.

A target with a linear diffuse gets kd = source albedo / its albedo per
unit kd; pbrt-v4 gets the base whose layered albedo is the source's. The
specular lobes (each the coat's Fresnel-weighted microfacet reflection) are
left as written. Mitsuba's `specular_sampling_weight` only steers sampling
(roughplastic.cpp) and changes no expected value.

pbrt-v3 plastic and uber need no albedo matching in Mitsuba: their
uncoupled sum is a blendbsdf of a diffuse and a k-0 conductor
(`pbrt_v3_blend`), exact but for Mitsuba's uncorrelated shadowing
(tests/test_pbrt_v3_plastic.py); roughplastic is the fallback when a
textured part cannot be scaled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..scene import materials as M
from ..scene.spectra import RGB
from ..formats.luxcore.semantics import f0_of_eta  # Schlick's F0 of a coat index

_N = 512
_MU = (np.arange(_N) + 0.5) / _N  # midpoint rule over cos theta


def fresnel_dielectric(cos_i, eta: float):
    """Unpolarised Fresnel reflectance for light arriving at cosine `cos_i`
    on the side of index 1, the other side having index `eta` (eta < 1:
    light inside the coat; total internal reflection gives 1). pbrt-v4
    util/scattering.h FrDielectric."""
    cos_i = np.asarray(cos_i, dtype=np.float64)
    sin2_t = (1 - cos_i ** 2) / eta ** 2
    cos_t = np.sqrt(np.maximum(0.0, 1 - sin2_t))
    r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return np.where(sin2_t >= 1, 1.0, (r_parl ** 2 + r_perp ** 2) / 2)


def outside_reflectance(eta: float) -> float:
    """r_e: the coat's cosine-weighted mean reflectance seen from outside."""
    return float(np.sum(fresnel_dielectric(_MU, eta) * 2 * _MU) / _N)


_NODES = 24  # per axis: the microfacet normals each direction averages over


def _visible_normals(wo, alpha: float):
    """Trowbridge-Reitz normals visible from each `wo` (n, 3), on a fixed
    _NODES x _NODES grid of the unit square (pbrt-v4 util/scattering.h
    Sample_wm, Heitz 2018): (n, k, 3)."""
    u = (np.arange(_NODES) + 0.5) / _NODES
    u1, u2 = (a.ravel() for a in np.meshgrid(u, u))
    wh = np.stack([alpha * wo[:, 0], alpha * wo[:, 1], wo[:, 2]], 1)
    wh /= np.linalg.norm(wh, axis=1, keepdims=True)
    t1 = np.where(wh[:, 2:3] < 0.99999, np.cross([0.0, 0.0, 1.0], wh), [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(wh, t1)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    px, py = r * np.cos(phi), r * np.sin(phi)
    blend = ((1 + wh[:, 2]) / 2)[:, None]
    py = (1 - blend) * np.sqrt(1 - px ** 2) + blend * py
    pz = np.sqrt(np.maximum(0.0, 1 - px ** 2 - py ** 2))
    nh = px[..., None] * t1[:, None] + py[..., None] * t2[:, None] + pz[..., None] * wh[:, None]
    m = np.stack([alpha * nh[..., 0], alpha * nh[..., 1], np.maximum(1e-6, nh[..., 2])], -1)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def _smith_lambda(cos, alpha: float):
    cos2 = np.clip(cos ** 2, 1e-12, 1.0)
    return (np.sqrt(1 + alpha ** 2 * (1 - cos2) / cos2) - 1) / 2


@lru_cache(maxsize=256)
def rough_coat(eta: float, alpha: float, correlated: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(R, T) of a Trowbridge-Reitz dielectric interface of relative index
    `eta` at the view cosines _MU: the fractions of light arriving there that
    it reflects and transmits (single scattering: the rest is lost). Averaged
    over visible normals, each weighted by the Fresnel choice and the masking
    of the outgoing direction: pbrt-v4's G(wo, wi)/G1(wo) (`correlated`,
    util/scattering.h) or Mitsuba's G1(wi, m) (mitsuba3
    include/mitsuba/render/microfacet.h eval_reflectance/eval_transmittance)."""
    if alpha <= 0:
        f = fresnel_dielectric(_MU, eta)
        return f, 1 - f
    mu = _MU[::4]  # 128 view cosines, interpolated back to _MU
    wo = np.stack([np.sqrt(1 - mu ** 2), np.zeros_like(mu), mu], 1)
    m = _visible_normals(wo, alpha)
    c = np.sum(wo[:, None] * m, -1)
    f = fresnel_dielectric(c, eta)
    w_r = 2 * c[..., None] * m - wo[:, None]
    cos_t = np.sqrt(np.maximum(0.0, 1 - (1 - c ** 2) / eta ** 2))
    w_t = -wo[:, None] / eta + (c / eta - cos_t)[..., None] * m

    def masking(wi):
        if correlated:
            return (1 + _smith_lambda(wo[:, None, 2], alpha)) / (
                1 + _smith_lambda(wo[:, None, 2], alpha) + _smith_lambda(wi[..., 2], alpha))
        return 1 / (1 + _smith_lambda(wi[..., 2], alpha))

    reflect = np.where(w_r[..., 2] > 0, f * masking(w_r), 0.0).mean(1)
    transmit = np.where((w_t[..., 2] < 0) & (f < 1), (1 - f) * masking(w_t), 0.0).mean(1)
    return np.interp(_MU, mu, reflect), np.interp(_MU, mu, transmit)


@lru_cache(maxsize=256)
def layered_diffuse_albedo(rho: float, eta: float, thickness: float = 0.01, max_depth: int = 10,
                           alpha: float = 0.0) -> float:
    """pbrt-v4 coateddiffuse: the diffuse part of the albedo, cosine-weighted
    mean over view directions, of base `rho` under a coat of index `eta` and
    Trowbridge-Reitz `alpha` (pbrt-v4 bxdfs.h LayeredBxDF, albedo 0: each
    step crosses the layer with Tr = exp(-thickness/|cos|), then scatters at
    the far side). Exact for a smooth coat; for a rough one the light the
    coat reflects back down is taken as diffuse (it lands on a Lambertian
    base) and its crossing at the smooth coat's angles."""
    eta = max(float(eta), 1.0 + 1e-6)
    w = 2 * _MU / _N  # cosine-weighted directions
    _, t_out = rough_coat(eta, alpha)
    r_in, t_in = rough_coat(1 / eta, alpha)
    escape = float(np.sum(w * t_in * np.exp(-thickness / _MU)))  # up and out
    back = float(np.sum(w * r_in * np.exp(-2 * thickness / _MU)))  # up, reflected, down
    cos_t = np.sqrt(1 - (1 - _MU ** 2) / eta ** 2)
    enter = float(np.sum(w * t_out * np.exp(-thickness / cos_t)))  # in, down
    bounces = max(1, max_depth // 2)  # base bounces inside max_depth steps
    series = sum((rho * back) ** k for k in range(bounces))
    return enter * rho * escape * series


@lru_cache(maxsize=256)
def mitsuba_diffuse_factor(eta: float, alpha: float = 0.0) -> float:
    """Mitsuba (rough)plastic, `nonlinear` false: the diffuse albedo per unit
    diffuse_reflectance, cosine-weighted mean over views. roughplastic.cpp:
    d / (1 - R_int) * t_i * t_o / eta^2 * cos / pi, R_int the internal
    reflectance's mean: mean(t_i) * (mean(t_o) / eta^2) / (1 - R_int), which
    is mean(t_i) = 1 - r_e for a smooth coat."""
    eta = max(float(eta), 1.0 + 1e-6)
    w = 2 * _MU / _N
    _, t_out = rough_coat(eta, alpha, correlated=False)
    r_in, _ = rough_coat(1 / eta, alpha, correlated=False)
    t_mean = float(np.sum(w * t_out))
    return t_mean * (t_mean / eta ** 2) / (1 - float(np.sum(w * r_in)))


@lru_cache(maxsize=64)
def schlick_diffuse_factor(ks: float) -> float:
    """LuxCore glossy2: mean over a uniformly lit hemisphere and cosine
    weighted views of (1 - Schlick(ks, l.h)), the base's weight
    (slg/materials/glossy2.cpp: absorption * (1 - S) * baseF)."""
    n = 48
    mu = np.sqrt((np.arange(n) + 0.5) / n)  # cosine-distributed via sqrt of uniform
    phi = (np.arange(n) + 0.5) / n * 2 * math.pi
    mu_l, ph = np.meshgrid(mu, phi, indexing="ij")
    l = np.stack([np.sqrt(1 - mu_l ** 2) * np.cos(ph), np.sqrt(1 - mu_l ** 2) * np.sin(ph), mu_l], -1).reshape(-1, 3)
    total = 0.0
    for mv in mu:
        v = np.array([math.sqrt(1 - mv * mv), 0.0, mv])
        h = l + v
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        c = np.sum(l * h, axis=1)
        s = ks + (1 - ks) * (1 - c) ** 5
        total += float(np.mean(1 - s))
    return total / n


def diffuse_albedo(model: str, rho: float, eta: float, thickness: float = 0.01, max_depth: int = 10,
                   alpha: float = 0.0) -> float:
    """The diffuse albedo `model` shows for base reflectance `rho` under a
    coat of microfacet `alpha` (LuxCore's and pbrt-v3's bases do not depend
    on the coat's roughness)."""
    if model == "layered":
        return layered_diffuse_albedo(float(rho), float(eta), float(thickness), int(max_depth), float(alpha))
    if model == "mitsuba-plastic":
        return rho * mitsuba_diffuse_factor(float(eta), float(alpha))
    if model == "ashikhmin-shirley":
        return rho * schlick_diffuse_factor(f0_of_eta(eta))
    return float(rho)  # pbrt-v3 plastic/uber: Kd unattenuated


def diffuse_for_target(m: M.CoatedDiffuse, target: str) -> tuple[object, bool] | None:
    """The diffuse reflectance to write for `target` (a model name as in
    `diffuse_albedo`; "layered" with pbrt-v4's default thickness) so that it
    shows the diffuse albedo of `m` in its own model, and whether a channel
    had to be clamped to 1 (the target cannot show that much); None when it
    cannot be computed (a texture, a spectral eta, the same model)."""
    if target == m.model or (target.startswith("pbrt-v3") and m.model.startswith("pbrt-v3")):
        return None
    rho, eta, thickness = m.diffuse, m.eta, m.thickness
    if not isinstance(eta, (int, float)) or not isinstance(thickness, (int, float)):
        return None
    if not isinstance(rho, (int, float, RGB)):
        return None
    alpha = coat_alpha(m.roughness)
    clamped = False

    def one(x: float) -> float:
        nonlocal clamped
        a = diffuse_albedo(m.model, x, eta, thickness, m.max_depth, alpha)
        if target == "layered":  # not linear in rho, but increasing: bisection
            lo, hi = 0.0, 1.0
            for _ in range(40):
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if layered_diffuse_albedo(mid, float(eta), alpha=alpha) < a else (lo, mid)
            x = (lo + hi) / 2
        else:
            x = a / diffuse_albedo(target, 1.0, eta, alpha=alpha)
        clamped = clamped or x > 1 + 1e-6
        return min(max(x, 0.0), 1.0)

    if isinstance(rho, RGB):
        return RGB(one(rho.r), one(rho.g), one(rho.b)), clamped
    return one(float(rho)), clamped


def written_diffuse(m: M.CoatedDiffuse, target: str) -> tuple[object, str | None]:
    """The diffuse reflectance a writer for `target` writes for `m`, and
    what to tell the user about it (None: nothing was approximated)."""
    if m.model == target:
        return m.diffuse, None
    matched = diffuse_for_target(m, target)
    if matched is None:
        return m.diffuse, (f"a {m.model} coated diffuse keeps its diffuse reflectance as is (a texture or a "
                           "spectral eta: its brightness differs from the source model's)")
    value, clamped = matched
    return value, (f"a {m.model} coated diffuse is written with the diffuse reflectance that gives its albedo"
                   + (" (clamped to 1: darker than the source)" if clamped else ""))


def coat_alpha(r: M.Roughness) -> float:
    """One isotropic alpha for the albedo (the mean of u and v); a textured
    roughness counts as smooth."""
    def one(a) -> float:
        if not isinstance(a, (int, float)):
            return 0.0
        if r.remap == "pbrt-v4":  # pbrt-v4 util/scattering.h RoughnessToAlpha
            return math.sqrt(a)
        if r.remap == "pbrt-v3":
            from ..formats.pbrt.read import v3_roughness_to_alpha
            return v3_roughness_to_alpha(a)
        return float(a)
    return (one(r.alpha_u) + one(r.alpha_v)) / 2


# ------------------------------------------------------------- pbrt-v3 plastic/uber as a blend

PLASTIC_FRESNEL_ETA = 1 / 1.5
"""pbrt-v3 plastic.cpp's coat Fresnel is FresnelDielectric(1.5, 1): FrDielectric
with light on the 1.5 side, i.e. relative index 1/1.5, which reflects totally
beyond 41.8 degrees from the half vector (rs_pbrt src/materials/plastic.rs
the same). uber.cpp's is FresnelDielectric(1, eta): relative index eta."""


@dataclass(frozen=True)
class Pbrt3Blend:
    """pbrt-v3 plastic/uber's lobes, Kd / pi + Ks F(wi.h) D G / (4 cos_i cos_o)
    with no coupling (pbrt-v3 materials/plastic.cpp, uber.cpp), as a convex
    blend (1 - weight) diffuse + weight conductor (mitsuba3 and 0.6
    blendbsdf.cpp: weight selects the second bsdf; both sample the second
    with probability weight). The diffuse reflectance is Kd * diffuse_scale,
    the conductor's specular_reflectance Ks * specular_scale, so the blend's
    sum is pbrt's exactly. The conductor's complex index (fresnel_eta, k 0)
    gives the dielectric Fresnel: mitsuba3 include/mitsuba/render/fresnel.h
    fresnel_conductor (0.6 libcore/util.cpp fresnelConductorExact) with k 0
    is FrDielectric of relative index eta, total internal reflection
    included when eta < 1 (a = safe_sqrt of a negative number: 0, R = 1)."""

    weight: float
    diffuse_scale: float
    specular_scale: float
    fresnel_eta: float


def pbrt_v3_blend(m: M.CoatedDiffuse, kd_max: float, ks_max: float) -> Pbrt3Blend | None:
    """The blend of `m` (model "pbrt-v3-plastic" or "pbrt-v3-uber") for a
    Kd and a Ks whose largest channels are `kd_max`, `ks_max` (1 for a
    texture: only the sampling split depends on them). The weight is the
    specular share of Kd + Ks, so both scaled reflectances peak at
    kd_max + ks_max. None for another model, a textured uber eta, or a
    material without both lobes (then a plain diffuse or conductor does)."""
    if m.model == "pbrt-v3-plastic":
        eta = PLASTIC_FRESNEL_ETA
    elif m.model == "pbrt-v3-uber" and isinstance(m.eta, (int, float)) and m.eta > 0:
        eta = float(m.eta)
    else:
        return None
    if kd_max <= 0 or ks_max <= 0:
        return None
    w = ks_max / (kd_max + ks_max)
    return Pbrt3Blend(weight=w, diffuse_scale=1 / (1 - w), specular_scale=1 / w, fresnel_eta=eta)


def pbrt_v3_alpha(r: M.Roughness) -> M.Roughness:
    """pbrt-v3's microfacet lobe is never smooth: TrowbridgeReitzDistribution
    takes max(0.001, alpha) (pbrt-v3 core/microfacet.h; rs_pbrt
    src/core/microfacet.rs the same). Written as such it also keeps a delta
    lobe out of Mitsuba 3's blendbsdf, whose sample() mixes a delta pdf with
    the diffuse one (mitsuba3 src/bsdfs/blendbsdf.cpp; measured 1.13-1.18x
    too bright on a smooth uber)."""
    def one(a):
        return max(float(a), 0.001) if isinstance(a, (int, float)) else a
    return M.Roughness(one(r.alpha_u), one(r.alpha_v), r.distribution, r.remap)


def pbrt_v3_from_blend(weight: float, fresnel_eta: float) -> tuple[str, float, float, float]:
    """The inverse of `pbrt_v3_blend` for a reader: (model, coat eta, factor
    on the diffuse reflectance, factor on the specular reflectance) of the
    pbrt-v3 material that a blend of `weight` with a k-0 conductor of
    `fresnel_eta` is. Plastic's Fresnel is relative index 1/1.5; any other
    index is uber's FresnelDielectric(1, eta)."""
    if abs(fresnel_eta - PLASTIC_FRESNEL_ETA) < 1e-4:
        return "pbrt-v3-plastic", 1.5, 1 - weight, weight
    return "pbrt-v3-uber", fresnel_eta, 1 - weight, weight

"""Coated diffuse (plastic) materials converted between the renderers' models
(passes/coated.py) keep their albedo.

Setup: a unit sphere under a uniform white sky (radiance 1), seen from 5
units, 32 x 32 px, 64 spp; the mean over the pixels that see only the sphere
(a box filter of radius 0.5; one pixel in from the outline, see _pixel_cosines) is the
material's albedo averaged over those view angles. pbrt-v4 is not installed,
so its coateddiffuse is evaluated by `layered_walk` below: a random walk of
pbrt-v4 src/pbrt/bxdfs.h LayeredBxDF::Sample_f written here from that source
(not from passes/coated.py), with its DielectricBxDF (util/scattering.h,
Trowbridge-Reitz visible-normal sampling) and DiffuseBxDF, no medium.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

import sceneport
from renderers import require_rs_pbrt
from sceneport.passes import coated
from sceneport.scene import materials as M
from sceneport.scene.spectra import RGB

W, SPP, DIST, FOV = 32, 64, 5.0, 26.0
BASE = (0.2, 0.5, 0.8)  # the three channels' base reflectances


# ------------------------------------------------------- pbrt-v4, simulated

def _lambda(w, alpha):
    cos2 = np.clip(w[:, 2] ** 2, 1e-12, 1.0)
    return (np.sqrt(1 + alpha ** 2 * (1 - cos2) / cos2) - 1) / 2


def _visible_normal(wo, alpha, rng):
    """TrowbridgeReitzDistribution::Sample_wm (pbrt-v4 util/scattering.h)."""
    n = len(wo)
    wh = np.stack([alpha * wo[:, 0], alpha * wo[:, 1], wo[:, 2]], 1)
    wh /= np.linalg.norm(wh, axis=1, keepdims=True)
    t1 = np.where(wh[:, 2:3] < 0.99999, np.cross([0.0, 0.0, 1.0], wh), [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(wh, t1)
    r, phi = np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    px, py = r * np.cos(phi), r * np.sin(phi)
    s = (1 + wh[:, 2]) / 2
    py = (1 - s) * np.sqrt(1 - px ** 2) + s * py
    pz = np.sqrt(np.maximum(0, 1 - px ** 2 - py ** 2))
    nh = px[:, None] * t1 + py[:, None] * t2 + pz[:, None] * wh
    m = np.stack([alpha * nh[:, 0], alpha * nh[:, 1], np.maximum(1e-6, nh[:, 2])], 1)
    return m / np.linalg.norm(m, axis=1, keepdims=True)


def _dielectric_sample(wo, eta, alpha, rng):
    """DielectricBxDF::Sample_f from the +z side, relative index `eta`:
    reflect with probability F, else refract; returns (wi, weight), weight
    f cos / pdf = G(wo, wi) / G1(wo) (0 for an invalid sample)."""
    m = np.tile([0.0, 0.0, 1.0], (len(wo), 1)) if alpha == 0 else _visible_normal(wo, alpha, rng)
    c = np.sum(wo * m, 1)
    sin2_t = (1 - c ** 2) / eta ** 2
    ct = np.sqrt(np.maximum(0, 1 - sin2_t))
    r_pa, r_pe = (eta * c - ct) / (eta * c + ct), (c - eta * ct) / (c + eta * ct)
    fresnel = np.where(sin2_t >= 1, 1.0, (r_pa ** 2 + r_pe ** 2) / 2)
    reflect = rng.random(len(wo)) < fresnel
    wi = np.where(reflect[:, None], 2 * c[:, None] * m - wo, -wo / eta + (c / eta - ct)[:, None] * m)
    ok = np.where(reflect, wi[:, 2] > 0, wi[:, 2] < 0)
    if alpha == 0:
        return wi, ok.astype(float)
    return wi, np.where(ok, (1 + _lambda(wo, alpha)) / (1 + _lambda(wo, alpha) + _lambda(wi, alpha)), 0.0)


def layered_walk(rho, eta, alpha, mu0, thickness=0.01, max_depth=10, seed=0):
    """pbrt-v4 coateddiffuse albedo for light arriving at cosines `mu0`, one
    path each: (specular mean, diffuse mean). Each step crosses the layer
    (Tr = exp(-thickness/|cos|)) and samples the interface there, as
    LayeredBxDF::Sample_f; a path leaves when the coat transmits it."""
    rng = np.random.default_rng(seed)
    n = len(mu0)
    wi, w = _dielectric_sample(np.stack([np.sqrt(1 - mu0 ** 2), np.zeros(n), mu0], 1), eta, alpha, rng)
    specular = np.where(wi[:, 2] > 0, w, 0.0)
    w, d, diffuse = np.where(wi[:, 2] < 0, w, 0.0), wi, np.zeros(n)
    for depth in range(max_depth):
        w = w * np.exp(-thickness / np.abs(d[:, 2]))
        if depth % 2 == 0:  # the Lambertian base: cosine-weighted, weight rho
            w = w * rho
            r, phi = np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
            d = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - r ** 2)], 1)
        else:  # the coat from inside, in a frame where the path's side is +z
            wi, g = _dielectric_sample(np.stack([-d[:, 0], -d[:, 1], d[:, 2]], 1), 1 / eta, alpha, rng)
            w = w * g
            leaves = wi[:, 2] < 0
            diffuse += np.where(leaves, w, 0.0)
            w = np.where(leaves, 0.0, w)
            d = np.stack([wi[:, 0], wi[:, 1], -wi[:, 2]], 1)
    return specular.mean(), diffuse.mean()


# ------------------------------------------------------------ the furnace

def _pixel_cosines():
    """Per pixel: does it see only the sphere, and the view cosine there."""
    t = math.tan(math.radians(FOV) / 2)
    corner = (np.arange(W + 1) / W * 2 - 1) * t
    cx, cy = np.meshgrid(corner, corner)
    hit = (cx ** 2 + cy ** 2) * DIST ** 2 / (1 + cx ** 2 + cy ** 2) < 1  # ray's distance to the centre < 1
    inside = hit[:-1, :-1] & hit[1:, :-1] & hit[:-1, 1:] & hit[1:, 1:]
    # and one pixel in: LuxCore's image reaches a pixel further than its box
    # filter of radius 0.5 (measured: base 0.2 renders 0.212 without this)
    inside &= np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1) & np.roll(inside, -1, 1)
    centre = ((np.arange(W) + 0.5) / W * 2 - 1) * t
    x, y = np.meshgrid(centre, centre)
    d = np.stack([x, y, -np.ones_like(x)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array([0.0, 0.0, DIST])
    b = d @ o
    p = o + (-b - np.sqrt(np.maximum(b * b - (o @ o - 1), 0)))[..., None] * d
    return inside, np.sum(-d * p, -1)


MASK, COSINES = _pixel_cosines()


@lru_cache(maxsize=None)
def pbrt_v4_furnace(alpha: float) -> np.ndarray:
    """The mean pbrt-v4 shows in the furnace, per channel (BASE)."""
    rng = np.random.default_rng(3)
    mu0 = COSINES[MASK][rng.integers(0, MASK.sum(), 200_000)]
    return np.array([sum(layered_walk(rho, 1.5, alpha, mu0, seed=7)) for rho in BASE])


SKY = 'LightSource "infinite" "rgb L" [ 1 1 1 ]'
# the directional setup: a distant light from 30 degrees above the camera
SUN = 'LightSource "distant" "point3 from" [ 0 2.5 4.33 ] "point3 to" [ 0 0 0 ] "rgb L" [ 3 3 3 ]'


def furnace_scene(tmp_path, material: M.Material, light: str = SKY):
    text = f"""LookAt 0 0 {DIST}  0 0 0  0 1 0
Camera "perspective" "float fov" [ {FOV} ]
Film "rgb" "integer xresolution" [ {W} ] "integer yresolution" [ {W} ] "string filename" "x.exr"
Sampler "independent" "integer pixelsamples" [ {SPP} ]
PixelFilter "box" "float xradius" [ 0.5 ] "float yradius" [ 0.5 ]
Integrator "path" "integer maxdepth" [ 20 ]
WorldBegin
{light}
Material "diffuse"
Shape "sphere" "float radius" [ 1 ]
"""
    (tmp_path / "furnace.pbrt").write_text(text)
    scene = sceneport.read(str(tmp_path / "furnace.pbrt"))
    (name,) = scene.materials
    material.name = name
    scene.materials[name] = material
    return scene


def render_mean(scene, target: str, outdir, seed: int = 1) -> np.ndarray:
    out = sceneport.write(scene, outdir, target, force=True)
    if target == "mitsuba-3":
        pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed")
        from sceneport.verify.mitsuba import render_mitsuba
        image = render_mitsuba(out.main_file, spp=SPP, seed=seed).image
    elif target == "luxcore":
        from test_luxcore_helpers import require_pyluxcore
        image = require_pyluxcore().render(out.main_file, spp=SPP, seed=seed).image
    else:
        require_rs_pbrt()
        from sceneport.verify.rs_pbrt import render_rs_pbrt
        image = render_rs_pbrt(out.main_file, outdir / "rs", width=W, spp=SPP)[0]  # no seed: deterministic
    assert image.shape[:2] == MASK.shape
    return image[MASK].mean(0)


def coat(model: str, alpha: float) -> M.CoatedDiffuse:
    return M.CoatedDiffuse(diffuse=RGB(*BASE), eta=1.5, roughness=M.Roughness(alpha, alpha), model=model)


# ------------------------------------------------------------------ tests

def test_closed_form_is_pbrt_v4s_random_walk_for_a_smooth_coat():
    """passes/coated.py sums pbrt-v4's walk for a smooth coat exactly."""
    mu0 = np.sqrt(np.random.default_rng(1).random(200_000))  # cosine-weighted arrival
    for rho in BASE:
        _, walk = layered_walk(rho, 1.5, 0.0, mu0)
        # sigma of a 200k-path mean of weights below 1: < 0.001
        assert abs(coated.layered_diffuse_albedo(rho, 1.5) - walk) < 0.003, rho


# Measured ratio converted / pbrt-v4 per channel (base 0.2, 0.5, 0.8; before
# this mapping: 1.3-2.0x everywhere). Two-seed noise is below 0.003 (rs_pbrt
# has no seed; its 8-bit output adds up to 0.002):
#   alpha       0                  0.1                0.3
#   Mitsuba 3   1.005 1.002 1.001  0.983 0.981 0.983  0.993 0.992 0.993
#   LuxCore     0.958 0.961 0.962  0.952 0.964 0.972  0.929 0.946 0.953
#   rs_pbrt     0.999 1.003 1.025  1.010 1.018 1.043  1.017 1.024 1.047
# LuxCore is darker in every case: glossy2's Schlick coat reflects 0.043
# where the dielectric reflects 0.048 (both measured with a black base) and
# its base's (1 - Schlick(l.h)) weighting keeps less at the near-normal
# views this mask holds. Bounds: the residual + 2% (noise, and the
# closed form's 1% from the random walk for a rough coat).
LAYERED_BOUND = {"mitsuba-3": 0.04, "luxcore": 0.09, "pbrt-v3": 0.06}


@pytest.mark.render
@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.3])
@pytest.mark.parametrize("target", ["mitsuba-3", "luxcore", "pbrt-v3"])
def test_pbrt_v4_coateddiffuse_keeps_its_albedo(target, alpha, tmp_path):
    expected = pbrt_v4_furnace(alpha)
    got = render_mean(furnace_scene(tmp_path, coat("layered", alpha)), target, tmp_path / target)
    ratio = got / expected
    print(target, alpha, "converted / pbrt-v4:", np.round(ratio, 3))
    assert np.all(np.abs(ratio - 1) < LAYERED_BOUND[target]), ratio


def test_closed_form_follows_pbrt_v4s_random_walk_for_a_rough_coat():
    """The rough coat's closed form (smooth-coat crossings, rough-coat
    Fresnel means) against the walk: measured within 1.3%."""
    mu0 = np.sqrt(np.random.default_rng(2).random(200_000))
    for alpha in (0.1, 0.3):
        for rho in BASE:
            _, walk = layered_walk(rho, 1.5, alpha, mu0)
            assert coated.layered_diffuse_albedo(rho, 1.5, alpha=alpha) == pytest.approx(walk, rel=0.025), (alpha, rho)


# Source models that a renderer here renders, converted to the others; the
# source rendered by its own renderer is the reference. Measured ratio
# converted / source (base 0.2, 0.5, 0.8), before -> after this mapping:
# - Mitsuba roughplastic -> LuxCore glossy2: alpha 0: 1.00 -> 0.96; 0.1:
#   1.07-1.10 -> 0.98-0.99; 0.3: 1.31-1.42 -> 0.94-0.96. (At alpha 0 the mask's
#   near-normal views favour the old value: Mitsuba's diffuse falls as
#   1 - F(view), glossy2's hardly, and the mapping matches the albedo over
#   all views.)
# - LuxCore glossy2 -> Mitsuba: alpha 0: 0.99-1.00 -> 1.04; 0.1: 0.91-0.94 ->
#   1.01-1.02; 0.3: 0.70-0.76 -> 1.04-1.05, and 0.87 where the base 0.8 needs a
#   diffuse_reflectance of 1.21 (clamped to 1; a note says so).
# - pbrt-v3 uber -> Mitsuba: alpha 0: 0.95-0.96 -> 1.04; 0.1: 0.86-0.88 ->
#   1.00; 0.3: 0.66-0.70 -> 1.01, 0.81 clamped (as roughplastic); now its exact
#   blend (diffuse + k-0 conductor, nothing clamped): 0.0: 1.002-1.004, 0.1:
#   1.001, 0.3: 0.999-1.000; -> LuxCore: 0.92-0.96 -> 0.96-1.00.
# Bound 7% on the channels not clamped; a clamped channel must be closer
# than without the mapping (its diffuse is as bright as Mitsuba allows).
def clamped_channels(material: M.CoatedDiffuse, target: str) -> tuple[np.ndarray, tuple]:
    """Which channels of the target's diffuse the albedo mapping clamps to 1,
    and the mapping. pbrt-v3 plastic/uber go to Mitsuba 3 as their exact
    blend (passes/coated.py pbrt_v3_blend): nothing is clamped."""
    mapped = coated.diffuse_for_target(material, "mitsuba-plastic" if target == "mitsuba-3" else "ashikhmin-shirley")
    if material.model.startswith("pbrt-v3") and target == "mitsuba-3":
        return np.zeros(3, bool), mapped
    return np.array(mapped[0].as_tuple()) >= 1.0, mapped


PAIRS = [("mitsuba-plastic", "mitsuba-3", "luxcore"), ("ashikhmin-shirley", "luxcore", "mitsuba-3"),
         ("pbrt-v3-uber", "pbrt-v3", "mitsuba-3"), ("pbrt-v3-uber", "pbrt-v3", "luxcore")]


@pytest.mark.render
@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.3])
@pytest.mark.parametrize("model,source,target", PAIRS)
def test_coated_diffuse_keeps_its_albedo_across_renderers(model, source, target, alpha, tmp_path):
    material = coat(model, alpha)
    reference = render_mean(furnace_scene(tmp_path, material), source, tmp_path / "source")
    got = render_mean(furnace_scene(tmp_path, coat(model, alpha)), target, tmp_path / "target")
    clamped, mapped = clamped_channels(material, target)
    ratio = got / reference
    print(model, source, "->", target, alpha, np.round(ratio, 3))
    assert np.all(np.abs(ratio[~clamped] - 1) < 0.07), ratio
    if clamped.any():  # as bright as the target can be, and said so
        assert mapped[1] and np.all(ratio[clamped] < 1) and np.all(ratio[clamped] > 0.75), ratio


@pytest.mark.render
def test_pbrt_v3_plastic_is_its_exact_blend_in_mitsuba(tmp_path):
    """pbrt-v3 plastic (Kd + Ks at most 1, as its defaults 0.25/0.25) is the
    blend of a diffuse and a Fresnel conductor in Mitsuba: measured 0.99-1.00."""
    material = M.CoatedDiffuse(diffuse=RGB(0.2, 0.45, 0.7), specular=0.25, eta=1.5,
                               roughness=M.Roughness(0.1, 0.1), model="pbrt-v3-plastic")
    reference = render_mean(furnace_scene(tmp_path, material), "pbrt-v3", tmp_path / "source")
    got = render_mean(furnace_scene(tmp_path, material), "mitsuba-3", tmp_path / "target")
    print("pbrt-v3 plastic -> Mitsuba", np.round(got / reference, 3))
    assert np.all(np.abs(got / reference - 1) < 0.03), got / reference


# The directional setup (SUN, no sky): diffuse and, for rough coats, the
# highlight. Measured converted / source, before -> after the mapping:
# - Mitsuba roughplastic -> LuxCore: alpha 0: 1.01 -> 0.96; 0.1: 1.11-1.12 ->
#   1.01; 0.3: 1.44-1.49 -> 1.00.
# - LuxCore glossy2 -> Mitsuba: alpha 0: 0.99 -> 1.04; 0.1: 0.89-0.90 -> 0.99;
#   0.3: 0.67-0.69 -> 1.00 (0.83 where clamped).
# - pbrt-v3 uber -> Mitsuba: 0: 0.97-0.99 -> 1.07-1.08; 0.1: 0.89 -> 1.03-1.04;
#   0.3: 0.67-0.69 -> 1.04 (0.83 clamped); as its exact blend: 0: 0.998-1.002,
#   0.3: 1.000; -> LuxCore: 0.98-1.00 -> 1.03-1.05.
# The mapping matches the albedo over all views; near the normal, where
# this light and camera look, a diffuse that falls as 1 - F(view) (Mitsuba)
# is 4-5% dimmer relative to a flat one (uber, glossy2) than on average:
# that is the residual of the smooth cases. Bound 9% on unclamped channels.
@pytest.mark.render
@pytest.mark.parametrize("alpha", [0.0, 0.3])
@pytest.mark.parametrize("model,source,target", PAIRS)
def test_coated_diffuse_under_a_distant_light_looks_alike(model, source, target, alpha, tmp_path):
    material = coat(model, alpha)
    reference = render_mean(furnace_scene(tmp_path, material, SUN), source, tmp_path / "source")
    got = render_mean(furnace_scene(tmp_path, coat(model, alpha), SUN), target, tmp_path / "target")
    clamped, mapped = clamped_channels(material, target)
    ratio = got / reference
    print(model, source, "->", target, alpha, "distant light:", np.round(ratio, 3))
    assert np.all(np.abs(ratio[~clamped] - 1) < 0.09), ratio

"""Principled / Disney / glTF metallic-roughness: which renderer is right, and
how a glTF (or Burley) material is best written for each target.

The BRDFs are written here in numpy from their definitions, not taken from a
renderer:
- glTF 2.0 Appendix B, as the Khronos glTF-Sample-Viewer shades it
  (source/Renderer/shaders/brdf.glsl): diffuse (1 - F) c_diff / pi,
  specular F D V, GGX D with alpha = roughness^2, height-correlated Smith V,
  Schlick F with F0 = mix(0.04, base, metallic).
- Burley's principled as Mitsuba 3 defines it (src/bsdfs/principled.cpp,
  principledhelpers.h): Fresnel-modified diffuse plus retro-reflection,
  GGX with separable G1 G1, F = (1 - metallic) FrDielectric(eta) +
  metallic Schlick(base colour).
- pbrt-v3's disney (src/materials/disney.cpp): the same lobes, but the
  specular lobe is MicrofacetReflection(c, ...), i.e. times the base colour,
  and the metallic Schlick F0 is Cspec0 = mix(R0(eta), c, metallic).
  rs_pbrt 0.9.12 src/materials/disney.rs is the same line by line (its one
  difference, GTR1's log10 in the clearcoat, is in docs/rs_pbrt-notes.md).
- pbrt-v3 uber (materials/uber.cpp): Lambert Kd + MicrofacetReflection(Ks,
  TrowbridgeReitz, FresnelDielectric(1, eta)) with pbrt's height-correlated
  G = 1 / (1 + Lambda(wo) + Lambda(wi)) (core/microfacet.cpp).

Measured (directional albedo, ratio to glTF's, base (0.5, 0.3, 0.2),
metallic 0, at cos(view) 1 / 0.8 / 0.5 / 0.2):
- Mitsuba 3's principled equals the Burley numpy within 2e-6 relative.
- Burley vs glTF: roughness 0.2: 1.02-1.09, 0.96 at grazing; 0.5: 1.04-1.09;
  0.9: 1.07-1.09, 1.20-1.25 at grazing (Burley's diffuse has more light
  than Lambert times (1 - F)).
- pbrt-v3 disney vs glTF, roughness 0.5: 0.91-1.01 at normal, 0.73-1.05 at
  grazing, blue darkest; base 0.05: 0.33-0.62; metals (0.9, 0.6, 0.3): the
  base colour once more (0.9 / 0.6 / 0.3).
- pbrt-v3 uber (Kd = c, Ks = 1, eta 1.5) vs glTF: 1.02-1.17, mostly
  1.04-1.10, the same in every channel; vs Burley: 0.85-1.08.
- Mitsuba 3 roughplastic (nonlinear false) vs glTF: 0.30-0.97 (its internal
  scattering and 1/eta^2), so no better Mitsuba BSDF than principled.
Hence: glTF or Burley dielectrics go to pbrt-v3 as uber, metals as metal
(constant colour) or uber with a Fresnel of ~1 (textured), the rest stays
disney with a note; Mitsuba keeps principled with a note; LuxCore keeps
glossy2 + metal2, now with n = 1 and k = fresnelapproxk(base).
"""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

import sceneport
from sceneport.scene import lights as L

PI = math.pi

# ------------------------------------------------------------------ the BRDFs


def _schlick_weight(cos):
    return np.clip(1 - cos, 0, 1) ** 5


def _fr_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance from outside (eta = inside / outside),
    pbrt-v3 core/reflection.cpp FrDielectric."""
    cos_i = np.clip(cos_i, 0, 1)
    sin_t2 = (1 - cos_i ** 2) / eta ** 2
    cos_t = np.sqrt(np.maximum(0, 1 - sin_t2))
    r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_per = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return np.where(sin_t2 >= 1, 1.0, (r_par ** 2 + r_per ** 2) / 2)


def _ggx_d(cos_h, alpha):
    return alpha ** 2 / (PI * (cos_h ** 2 * (alpha ** 2 - 1) + 1) ** 2)


def _ggx_lambda(cos, alpha):
    cos2 = np.clip(cos ** 2, 1e-12, 1)
    return (np.sqrt(1 + alpha ** 2 * (1 - cos2) / cos2) - 1) / 2


def _alpha(model, roughness):
    # pbrt-v3 disney.cpp (and Mitsuba principled): alpha = max(0.001, r^2);
    # glTF: alpha = r^2; uber takes alpha itself (remaproughness false)
    return max(1e-3, roughness ** 2)


def brdf_lobes(model, wo, wi, base, metallic, roughness, eta=1.5):
    """(diffuse, specular) BRDF values, without the cosine, of `model`
    ("gltf", "burley", "pbrt-v3-disney", "pbrt-v3-uber") for unit vectors
    wo, wi (..., 3) in the shading frame (z = normal)."""
    base = np.asarray(base, float)
    cos_o, cos_i = wo[..., 2], wi[..., 2]
    h = wo + wi
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    cos_d = np.sum(wi * h, -1)
    a = _alpha(model, roughness)
    d = _ggx_d(h[..., 2], a)
    if model == "gltf":
        f0 = (1 - metallic) * 0.04 + metallic * base
        fresnel = f0 + (1 - f0) * _schlick_weight(np.abs(cos_d))[..., None]
        vis = 0.5 / (cos_i * np.sqrt(cos_o ** 2 * (1 - a * a) + a * a)
                     + cos_o * np.sqrt(cos_i ** 2 * (1 - a * a) + a * a))
        return (1 - fresnel) * (1 - metallic) * base / PI, fresnel * (d * vis)[..., None]
    if model == "pbrt-v3-uber":
        g = 1 / (1 + _ggx_lambda(cos_o, a) + _ggx_lambda(cos_i, a))
        spec = _fr_dielectric(cos_d, eta) * d * g / (4 * cos_o * cos_i)
        return np.broadcast_to(base / PI, spec.shape + (3,)), spec[..., None] * np.ones(3)
    f_o, f_i = _schlick_weight(cos_o), _schlick_weight(cos_i)
    retro = 2 * roughness * cos_d ** 2
    diffuse = ((1 - f_o / 2) * (1 - f_i / 2) + retro * (f_o + f_i + f_o * f_i * (retro - 1)))[..., None] \
        * (1 - metallic) * base / PI
    # pbrt-v3 disney.cpp: Schlick of Cspec0 = mix(R0(eta), c, metallic);
    # mitsuba3 principledhelpers.h principled_fresnel: Schlick of base_color
    cspec0 = (1 - metallic) * ((eta - 1) / (eta + 1)) ** 2 + metallic * base \
        if model == "pbrt-v3-disney" else base
    fresnel = (1 - metallic) * _fr_dielectric(cos_d, eta)[..., None] \
        + metallic * (cspec0 + (1 - cspec0) * _schlick_weight(cos_d)[..., None])
    g = 1 / ((1 + _ggx_lambda(cos_o, a)) * (1 + _ggx_lambda(cos_i, a)))  # Disney: separable
    spec = fresnel * (d * g / (4 * cos_o * cos_i))[..., None]
    if model == "pbrt-v3-disney":
        spec = spec * base  # disney.cpp: MicrofacetReflection(c, distrib, fresnel)
    return diffuse, spec


def albedo(model, cos_o, base, metallic, roughness, n=256):
    """Directional albedo for the view at cos_o: the diffuse lobes on a
    cosine-weighted midpoint grid, the specular lobe on a grid of half vectors
    distributed as D(h) cos(h) (exact for the sharp lobes)."""
    wo = np.array([math.sqrt(1 - cos_o ** 2), 0.0, cos_o])
    u = (np.arange(n) + 0.5) / n
    uu, phi = np.meshgrid(u, 2 * PI * (np.arange(2 * n) + 0.5) / (2 * n), indexing="ij")
    cos_t, sin_t = np.sqrt(uu), np.sqrt(1 - uu)
    wi = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], -1)
    diffuse = brdf_lobes(model, wo, wi, base, metallic, roughness)[0].mean((0, 1)) * PI
    a = _alpha(model, roughness)
    cos_h = 1 / np.sqrt(1 + a * a * uu / (1 - uu))
    sin_h = np.sqrt(1 - cos_h ** 2)
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], -1)
    o_h = np.sum(wo * h, -1)
    wi = 2 * o_h[..., None] * h - wo
    ok = (wi[..., 2] > 1e-6) & (o_h > 0)
    wi = np.where(ok[..., None], wi, np.array([0.0, 0.0, 1.0]))
    spec = brdf_lobes(model, wo, wi, base, metallic, roughness)[1]
    weight = np.where(ok, wi[..., 2] * 4 * o_h / (_ggx_d(cos_h, a) * cos_h), 0)
    return diffuse + (spec * weight[..., None]).mean((0, 1))


def _mitsuba_eval(bsdf, wo, wi):
    import mitsuba as mi
    si = mi.SurfaceInteraction3f()
    si.n = mi.Normal3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    si.wi = mi.Vector3f(*map(float, wo))
    value = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(*map(float, wi)))
    return np.array([value[0], value[1], value[2]]) / wi[2]


CASES = [((0.5, 0.3, 0.2), 0.0, 0.5), ((0.9, 0.9, 0.9), 0.0, 0.2), ((0.05, 0.05, 0.05), 0.0, 0.9),
         ((0.9, 0.6, 0.3), 1.0, 0.5), ((0.2, 0.2, 0.2), 1.0, 0.2), ((0.9, 0.6, 0.3), 0.5, 0.9)]


@pytest.mark.parametrize("base,metallic,roughness", CASES)
def test_mitsuba_principled_is_burleys_brdf(base, metallic, roughness):
    """Mitsuba 3's principled, evaluated through its Python API, equals the
    Burley BRDF written from pbrt-v3's disney.cpp without the base-colour
    factor on the specular lobe. Measured: within 2e-6 relative, 40 random
    direction pairs per case."""
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "principled", "base_color": {"type": "rgb", "value": list(base)},
                         "metallic": metallic, "roughness": roughness})
    rng = np.random.default_rng(7)
    for _ in range(40):
        pair = rng.normal(size=(2, 3))
        pair[:, 2] = np.abs(pair[:, 2]) + 0.05
        wo, wi = pair / np.linalg.norm(pair, axis=1, keepdims=True)
        expected = sum(brdf_lobes("burley", wo, wi, base, metallic, roughness))
        np.testing.assert_allclose(_mitsuba_eval(bsdf, wo, wi), expected, rtol=1e-4, atol=1e-7)


def test_albedo_integration_is_exact_for_known_cases():
    """The integrator the render checks rely on: a white glTF metal of
    roughness ~0 reflects everything; Lambert of 0.5 gives 0.5 (the glTF
    dielectric's diffuse and specular at normal incidence add to less than
    the base colour's 1 - F0 + F0)."""
    np.testing.assert_allclose(albedo("gltf", 0.9, (1, 1, 1), 1.0, 0.03), 1.0, atol=2e-3)
    uber_diffuse_only = albedo("pbrt-v3-uber", 0.7, (0.5, 0.5, 0.5), 0.0, 0.5) \
        - albedo("pbrt-v3-uber", 0.7, (0.0, 0.0, 0.0), 0.0, 0.5)
    np.testing.assert_allclose(uber_diffuse_only, 0.5, atol=1e-6)


COSINES = (1.0, 0.8, 0.5, 0.2)


def _worst_ratio(model, base, metallic, roughness):
    ratios = [albedo(model, c, base, metallic, roughness, 128) / albedo("gltf", c, base, metallic, roughness, 128)
              for c in COSINES]
    return float(np.max(np.abs(np.log(ratios))))


@pytest.mark.parametrize("roughness", [0.2, 0.5, 0.9])
@pytest.mark.parametrize("base", [(0.5, 0.3, 0.2), (0.05, 0.05, 0.05), (0.9, 0.9, 0.9)])
def test_uber_is_closer_to_gltf_than_pbrt_v3_disney(base, roughness):
    """For a glTF dielectric, pbrt-v3 uber (Kd = base, Ks = 1, eta 1.5, the
    alpha) is nearer the glTF albedo than pbrt-v3's disney at every view
    angle, in the worst channel. Measured worst |log ratio|: uber 0.04-0.16
    (0.16: base 0.05, roughness 0.2, Schlick vs exact Fresnel at 60 degrees);
    disney 0.06-1.8 (dark base: its specular, multiplied by 0.05, vanishes)."""
    uber = _worst_ratio("pbrt-v3-uber", base, 0.0, roughness)
    disney = _worst_ratio("pbrt-v3-disney", base, 0.0, roughness)
    assert uber < 0.17, uber
    assert uber < disney, (uber, disney)


# ------------------------------------------------------------ render checks

WIDTH, SPP = 24, 64


def sphere_gltf(folder, base, metallic, roughness, texture: bool = False):
    """A UV sphere of radius 1 (smooth normals) seen by an orthographic glTF
    camera at +z whose window is the sphere's silhouette (xmag = ymag = 1),
    with one metallic-roughness material; `texture` puts the base colour in a
    2x2 PNG of that colour (sRGB-encoded) instead of the factor."""
    rings, segments = 48, 96
    theta = np.linspace(0, PI, rings + 1)
    phi = np.linspace(0, 2 * PI, segments + 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    normals = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], -1).reshape(-1, 3)
    uv = np.stack([ph / (2 * PI), th / PI], -1).reshape(-1, 2)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    pos = normals.astype(np.float32).tobytes()
    nrm = normals.astype(np.float32).tobytes()
    tex = uv.astype(np.float32).tobytes()
    ind = tris.astype(np.uint32).tobytes()
    blob = pos + nrm + tex + ind
    n = len(normals)
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
             {"buffer": 0, "byteOffset": len(pos), "byteLength": len(nrm)},
             {"buffer": 0, "byteOffset": 2 * len(pos), "byteLength": len(tex)},
             {"buffer": 0, "byteOffset": 2 * len(pos) + len(tex), "byteLength": len(ind)}]
    accessors = [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
                  "min": [-1, -1, -1], "max": [1, 1, 1]},
                 {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
                 {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"},
                 {"bufferView": 3, "componentType": 5125, "count": tris.size, "type": "SCALAR"}]
    pbr = {"metallicFactor": metallic, "roughnessFactor": roughness}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
           "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0, 0, 3]}],
           "cameras": [{"type": "orthographic",
                        "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10}}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                       "indices": 3, "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": pbr, "doubleSided": True}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
           "bufferViews": views, "accessors": accessors}
    folder.mkdir(parents=True, exist_ok=True)
    if texture:
        from PIL import Image
        srgb = [round(255 * (12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055)) for c in base]
        Image.new("RGB", (2, 2), tuple(srgb)).save(folder / "base.png")
        doc["images"] = [{"uri": "base.png"}]
        doc["textures"] = [{"source": 0}]
        pbr["baseColorTexture"] = {"index": 0}
    else:
        pbr["baseColorFactor"] = list(base) + [1.0]
    path = folder / "sphere.gltf"
    path.write_text(json.dumps(doc))
    return path


def sky_scene(path):
    """The glTF sphere under a constant white sky (radiance 1), box filter,
    one bounce is all a convex sphere needs."""
    scene = sceneport.read(str(path))
    scene.lights = [L.EnvironmentLight(name="sky", radiance=1.0)]  # the reader's default sky, made sure of
    o = scene.options
    o.film.width = o.film.height = WIDTH
    o.filter.kind, o.filter.radius = "box", (0.5, 0.5)
    o.sampler.spp = SPP
    o.integrator.kind, o.integrator.max_depth = "path", 3
    return scene


def expected_and_mask(base, metallic, roughness, model="gltf"):
    """Per pixel: the directional albedo of `model` at the pixel's view angle
    (orthographic: cos = sqrt(1 - x^2 - y^2)), and the pixels well inside
    the silhouette (r < 0.85, away from the faceted rim)."""
    c = (np.arange(WIDTH) + 0.5) / WIDTH * 2 - 1
    x, y = np.meshgrid(c, -c)
    r = np.hypot(x, y)
    mask = r < 0.85
    cosines = np.linspace(math.sqrt(1 - 0.85 ** 2), 1.0, 12)
    table = np.array([albedo(model, cos, base, metallic, roughness, n=128) for cos in cosines])
    cos_px = np.sqrt(np.clip(1 - r ** 2, 0, 1))
    expected = np.stack([np.interp(cos_px, cosines, table[:, k]) for k in range(3)], -1)
    return expected, mask


def ring_ratios(image, expected, mask):
    """Mean image / expected over the inner disc (r < 0.5) and the outer
    ring (0.5 < r < 0.85), per channel."""
    c = (np.arange(WIDTH) + 0.5) / WIDTH * 2 - 1
    x, y = np.meshgrid(c, -c)
    r = np.hypot(x, y)
    inner, outer = mask & (r < 0.5), mask & (r >= 0.5)
    return (image[inner].mean(0) / expected[inner].mean(0), image[outer].mean(0) / expected[outer].mean(0))


def render_mitsuba(scene, tmp_path):
    from sceneport.verify.mitsuba import render_mitsuba as render
    out = sceneport.write(scene, str(tmp_path / "mi"), "mitsuba-3")
    return render(out.main_file, WIDTH, SPP, seed=1).image[..., :3], out


def render_pbrt_v3(scene, tmp_path):
    from renderers import render_rs_pbrt
    out = sceneport.write(scene, str(tmp_path / "v3"), "pbrt-v3")
    return render_rs_pbrt(out.main_file, tmp_path / "v3-run"), out


def render_luxcore(scene, tmp_path):
    from test_luxcore_helpers import require_pyluxcore
    lux = require_pyluxcore()
    out = sceneport.write(scene, str(tmp_path / "lux"), "luxcore")
    return lux.render(out.main_file, spp=SPP).image[..., :3], out


RENDERERS = {"mitsuba-3": render_mitsuba, "pbrt-v3": render_pbrt_v3, "luxcore": render_luxcore}
MATERIALS = {"plastic": ((0.5, 0.3, 0.2), 0.0, 0.5), "dark": ((0.05, 0.05, 0.05), 0.0, 0.5),
             "gold": ((0.9, 0.6, 0.3), 1.0, 0.5)}
# per target: the BRDF it is written as (for the renderer-vs-its-own-BRDF
# check), and the band its image must keep around glTF's albedo
WRITTEN_AS = {"mitsuba-3": "burley", "pbrt-v3": "pbrt-v3-uber", "luxcore": None}
BAND = {"mitsuba-3": (0.97, 1.12), "pbrt-v3": (0.95, 1.12), "luxcore": (0.88, 1.08)}
CASES_RENDERED = [(t, m, False) for t in RENDERERS for m in MATERIALS] + \
    [(t, m, True) for t in ("pbrt-v3", "luxcore") for m in ("dark", "gold")]


@pytest.mark.parametrize("target,material,textured", CASES_RENDERED)
def test_gltf_sphere_under_a_white_sky(target, material, textured, tmp_path):
    """A glTF sphere (24 px, 64 spp) under a white sky, converted and
    rendered: each pixel is the BRDF's directional albedo at its view angle.
    Measured ratio to glTF's albedo (inner disc / outer ring):
    - Mitsuba 3 principled: plastic 1.05 / 1.06-1.07, dark 1.04 / 1.10,
      gold 1.00 / 1.00 (Burley's diffuse, as the numbers above predict; the
      image is within 1% of the Burley albedo).
    - rs_pbrt (pbrt-v3 uber for dielectrics, metal for a constant metal, uber
      with Fresnel ~1 for a textured one): plastic 1.04 / 1.05-1.07, dark
      1.04 / 1.10, gold 1.00 / 0.99-1.07, textured gold 0.99 / 0.98-0.99.
      Written as disney (before): plastic 0.91-1.02, dark 0.59-0.61, gold
      0.30 / 0.59 / 0.89 (its colour twice).
    - LuxCore (glossy2; metal2 with n 1, k from the base colour): plastic
      0.98 / 0.98, dark 0.98 / 1.00, gold 0.93-0.98 / 0.91-1.06 (metal2's
      microfacet distribution); with fresnelcolor (before) gold's blue was
      1.15 / 1.12."""
    base, metallic, roughness = MATERIALS[material]
    scene = sky_scene(sphere_gltf(tmp_path / "src", base, metallic, roughness, texture=textured))
    image, out = RENDERERS[target](scene, tmp_path)
    expected, mask = expected_and_mask(base, metallic, roughness)
    lo, hi = BAND[target]
    for ratio in ring_ratios(image, expected, mask):
        assert np.all((lo < ratio) & (ratio < hi)), (ratio, lo, hi)
    model = WRITTEN_AS[target]
    if model is not None and metallic == 0:
        own, _ = expected_and_mask(base, metallic, roughness, model)
        for ratio in ring_ratios(image, own, mask):
            np.testing.assert_allclose(ratio, 1.0, atol=0.03)
    if not (target == "mitsuba-3" and metallic == 1):  # principled's metal is glTF's (Schlick of the colour)
        assert any(d.code == "approximated" and "material-0" in d.message for d in out.diagnostics), \
            [str(d) for d in out.diagnostics]


def test_rs_pbrt_disney_multiplies_its_specular_by_the_base_colour(tmp_path):
    """rs_pbrt renders pbrt-v3's disney as pbrt-v3's source defines it (the
    specular lobe times the base colour), not as Mitsuba's principled:
    a disney of base 0.05 is within 0.2% of the pbrt-v3-disney albedo
    (measured 1.000 / 1.002; base (0.5, 0.3, 0.2): 0.998-1.002) and 0.54-0.59x
    Burley's (Mitsuba 3's principled of the same material: 0.999-1.001x of
    Burley's). This is the 0.84 / 0.73 / 0.70 measured on easy-gltf head.glb."""
    base, metallic, roughness = MATERIALS["dark"]
    scene = sky_scene(sphere_gltf(tmp_path / "src", base, metallic, roughness))
    for m in scene.materials.values():
        m.model = "disney"
    scene.source_format = "pbrt-v3"  # a pbrt-v3 scene's own disney is written as disney
    image, out = render_pbrt_v3(scene, tmp_path)
    assert '"disney"' in open(out.main_file).read()
    expected, mask = expected_and_mask(base, metallic, roughness, "pbrt-v3-disney")
    for ratio in ring_ratios(image, expected, mask):
        np.testing.assert_allclose(ratio, 1.0, atol=0.02)
    burley, _ = expected_and_mask(base, metallic, roughness, "burley")
    for ratio in ring_ratios(image, burley, mask):
        assert np.all(ratio < 0.75), ratio


def test_principled_kept_as_disney_says_what_pbrt_v3_changes(tmp_path):
    """What uber cannot hold (here a clearcoat) keeps pbrt-v3's disney, and
    the conversion says that its specular lobe is multiplied by the base
    colour; the same material from a pbrt-v3 scene says nothing (it is that
    scene's own meaning)."""
    scene = sky_scene(sphere_gltf(tmp_path / "src", (0.5, 0.3, 0.2), 0.0, 0.5))
    scene.materials["material-0"].clearcoat = 0.5
    out = sceneport.write(scene, str(tmp_path / "v3"), "pbrt-v3")
    assert '"disney"' in open(out.main_file).read()
    assert any(d.code == "approximated" and "multiplied by the base colour" in d.message for d in out.diagnostics)
    scene.source_format = "pbrt-v3"
    out = sceneport.write(scene, str(tmp_path / "v3-own"), "pbrt-v3")
    assert not any("multiplied by the base colour" in d.message for d in out.diagnostics)


@pytest.mark.parametrize("material", ["plastic", "dark"])
def test_burley_principled_goes_to_pbrt_v3_as_uber(material, tmp_path):
    """A Burley-model principled (Mitsuba's meaning) from a non-pbrt source
    is written to pbrt-v3 as uber, not disney: numerically 0.99-1.02x of
    Burley's albedo at roughness 0.5 where pbrt-v3's disney is 0.3-0.97x.
    Measured with rs_pbrt (ratio to Burley's albedo, inner / outer):
    plastic 0.99 / 0.99-1.00, dark 0.99 / 1.00."""
    base, metallic, roughness = MATERIALS[material]
    scene = sky_scene(sphere_gltf(tmp_path / "src", base, metallic, roughness))
    for m in scene.materials.values():
        m.model = "disney"
    image, out = render_pbrt_v3(scene, tmp_path)
    assert '"uber"' in open(out.main_file).read()
    burley, mask = expected_and_mask(base, metallic, roughness, "burley")
    for ratio in ring_ratios(image, burley, mask):
        np.testing.assert_allclose(ratio, 1.0, atol=0.04)

"""What the Mitsuba writer used to drop or lose, and keeps now (issue 3).

Each test converts a tiny scene written here to Mitsuba 3 (or 0.6), renders
it, and compares what a user sees (where the light comes from, how bright
the image is) with a reference: rs_pbrt (pbrt-v3) for pbrt-v3 sources,
LuxCore (in a child process) for LuxCore sources, Mitsuba itself where light
adds, and the analytic layered stack for the coated conductor.

1. Several environment lights: Mitsuba takes one (mitsuba3
   src/render/scene.cpp, 0.6 src/librender/scene.cpp), so their sum is
   baked into one map (formats/mitsuba/envsum.py); a sky beside another
   environment is baked first.
2. A goniometric light (pbrt goniometric, LuxCore mappoint): Mitsuba has
   none; written as a point light of the map's solid-angle mean intensity.
3. A coated conductor: Mitsuba 3 has no coating plugin; a conductor with the
   stack's normal-incidence reflectance. Mitsuba 0.6: coating.
4. Diffuse transmission: Mitsuba 3 blendbsdf of a two-sided diffuse and
   principledthin's Lambertian transmission lobe; 0.6 the same with difftrans.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.assets.envmap import env_power, equirect_uv_to_direction
from sceneport.assets.images import write_image
from sceneport.formats.mitsuba.envsum import sum_environments
from sceneport.scene import lights as L
from sceneport.scene.spectra import RGB

from renderers import require_rs_pbrt
from test_render_envmap import (_PBRT_HEAD, PBRT_V3_LIGHT, _equirect_map, _pbrt_matrix, _rotation, lighting,
                                render)


def _convert(src: Path, out: Path, to: str = "mitsuba-3"):
    result = api.convert(str(src), str(out), to)
    return result, Path(result.main_file).read_text()


def _codes(result, code: str) -> list[str]:
    return [d.message for d in result.diagnostics if d.code == code]


def _pbrt_v3_32px(camera: str, world: str) -> str:
    """A pbrt-v3 scene of 32x32 px, 16 spp, direct light only, with pbrt's
    camera mirrored as Mitsuba's (FORMAT-FACTS "Camera")."""
    return f"""Scale -1 1 1
{camera}
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ]
PixelFilter "box" "float xwidth" [ 0.5 ] "float ywidth" [ 0.5 ]
Sampler "halton" "integer pixelsamples" [ 16 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
{world}WorldEnd
"""


# ------------------------------------------------ 1. several environments

# The same patch map twice, the second turned -90 degrees about +z (a patch
# from the front left) and tinted, plus a constant: a sphere lit on its right
# and on its left, and a little everywhere.
SECOND_LIGHT = _rotation((0, 0, 1), -90) @ PBRT_V3_LIGHT
SECOND_TINT = (0.5, 0.4, 0.3)
CONSTANT = 0.03


def _two_envs_scene(folder: Path) -> Path:
    write_image(folder / "env.hdr", _equirect_map(PBRT_V3_LIGHT, equirect_uv_to_direction))
    text = _PBRT_HEAD.format(film="image", r="x", r2="y") + f"""AttributeBegin
  Transform [ {_pbrt_matrix(PBRT_V3_LIGHT)} ]
  LightSource "infinite" "string mapname" "env.hdr"
AttributeEnd
AttributeBegin
  Transform [ {_pbrt_matrix(SECOND_LIGHT)} ]
  LightSource "infinite" "string mapname" "env.hdr" "rgb L" [ {SECOND_TINT[0]} {SECOND_TINT[1]} {SECOND_TINT[2]} ]
AttributeEnd
LightSource "infinite" "rgb L" [ {CONSTANT} {CONSTANT} {CONSTANT} ]
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "sphere" "float radius" [ 1 ]
WorldEnd
"""
    (folder / "scene.pbrt").write_text(text)
    return folder / "scene.pbrt"


def test_two_environment_maps_and_a_constant_become_one_envmap_that_lights_alike(tmp_path):
    """rs_pbrt renders the three environment lights; the Mitsuba 3
    conversion has one envmap (no light dropped) and lights the sphere from
    the same two sides with the same brightness: the bounds of
    tests/test_render_envmap.py (0.3 px, 2%; measured 0.03 px and 0.2%).
    Without the second map, rs_pbrt's image is 31% darker and its centroid
    1.6 px further right."""
    require_rs_pbrt()
    src = _two_envs_scene(tmp_path)
    result, xml = _convert(src, tmp_path / "out")
    assert xml.count("<emitter") == 1 and 'type="envmap"' in xml
    assert not _codes(result, "dropped"), _codes(result, "dropped")
    assert any("baked into one equirect map" in m for m in _codes(result, "approximated"))
    want = lighting(render("pbrt-v3", src, tmp_path / "rs"), "pbrt-v3")
    got = lighting(render("mitsuba-3", result.main_file, tmp_path / "mi"), "mitsuba-3")
    assert abs(got[0] / want[0] - 1) < 0.02, (got, want)
    assert abs(got[1] - want[1]) < 0.3 and abs(got[2] - want[2]) < 0.3, (got, want)


def test_two_environment_maps_in_mitsuba_06_are_one_envmap(tmp_path):
    """Mitsuba 0.6 takes one environment emitter too (0.6
    src/librender/scene.cpp: "The scene may only contain one environment
    emitter"; no 0.6 renderer here): one envmap, nothing dropped."""
    result, xml = _convert(_two_envs_scene(tmp_path), tmp_path / "out", "mitsuba-0.6")
    assert xml.count("<emitter") == 1 and 'type="envmap"' in xml
    assert not _codes(result, "dropped"), _codes(result, "dropped")


def test_summed_map_keeps_each_part_s_power_and_direction():
    """The baked map's power is the sum of its parts' powers (tint and scale
    included, the constant as 4 pi L), and its brightest texel looks where the
    second patch is in world space once the map's own frame is applied."""
    h, w = 32, 64
    uu, vv = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    dirs = equirect_uv_to_direction(uu, vv)
    spot = np.array([0.0, 0.6, 0.8])
    img = np.exp(-((dirs - spot) ** 2).sum(-1) * 40.0)[..., None].repeat(3, -1).astype(np.float32)
    first = L.EnvironmentLight(radiance=0.0, filename=None, image=img * 0, scale=1.0)  # a black map: the frame
    turn = _rotation((1, 0, 0), 70)
    second = L.EnvironmentLight(radiance=RGB(1.0, 0.5, 0.25), image=img, scale=2.0, transform=turn)
    const = L.EnvironmentLight(radiance=0.1)
    total, missing = sum_environments([first, second, const], "")
    assert not missing
    want = env_power(img, "equirect") * np.array([1.0, 0.5, 0.25]) * 2.0 + 4 * math.pi * 0.1
    np.testing.assert_allclose(env_power(total.image, "equirect"), want, rtol=1e-4)
    j, i = np.unravel_index(np.argmax(total.image[..., 0]), total.image.shape[:2])
    d = equirect_uv_to_direction((i + 0.5) / total.image.shape[1], (j + 0.5) / total.image.shape[0])
    world = total.transform[:3, :3] @ d
    assert np.degrees(np.arccos(np.clip(world @ (turn[:3, :3] @ spot), -1, 1))) < 6.0


_SKY_XML = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, -6, 2" target="0, 0, 0.5" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
            <rfilter type="box"/></film>
    </sensor>
    {emitters}
    <shape type="sphere"><point name="center" x="0" y="0" z="1"/><float name="radius" value="1"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3"/></bsdf></shape>
</scene>
"""
_SUNSKY = """<emitter type="sunsky"><vector name="sun_direction" x="0.5" y="-0.3" z="0.6"/>
        <float name="sun_scale" value="0"/><float name="sky_scale" value="1"/></emitter>"""
_CONSTANT = """<emitter type="constant"><rgb name="radiance" value="0.02, 0.015, 0.01"/></emitter>"""


def test_sky_beside_a_constant_is_baked_and_summed_like_the_sum_of_both_renders(tmp_path):
    """Mitsuba 3 cannot render a sunsky and a constant together; light adds,
    so the reference is the sum of the two rendered alone. The conversion
    (the sky baked into a map, summed with the constant) renders within 3%
    of that sum (measured 0.04%); dropping the constant, as before, is 13%
    darker here."""
    from sceneport.verify.mitsuba import render_mitsuba
    parts = []
    for name, emitters in (("sky", _SUNSKY), ("constant", _CONSTANT)):
        (tmp_path / f"{name}.xml").write_text(_SKY_XML.format(emitters=emitters))
        parts.append(render_mitsuba(tmp_path / f"{name}.xml", spp=64).image)
    (tmp_path / "both.xml").write_text(_SKY_XML.format(emitters=_SUNSKY + _CONSTANT))
    result, xml = _convert(tmp_path / "both.xml", tmp_path / "out")
    assert not _codes(result, "dropped"), _codes(result, "dropped")
    assert xml.count('<emitter type="envmap"') == 1 and "sunsky" not in xml
    got = render_mitsuba(result.main_file, spp=64).image.mean()
    want = (parts[0] + parts[1]).mean()
    print(f"sky + constant: converted / sum of renders {got / want:.4f} (sky alone {parts[0].mean() / want:.3f})")
    assert abs(got / want - 1) < 0.03, (got, want)


# ------------------------------------------------------ 2. goniometric light

GONIO_I = 1.2  # the brightest floor pixel stays below 1 in rs_pbrt's clamped 8-bit PNG


def _gonio_map(h: int = 64, w: int = 128, rows_vary: bool = False) -> np.ndarray:
    """pbrt-v3's goniometric map (u = phi/2pi, v = theta/pi about light +y):
    2 (1 + 0.8 cos 2pi u), times (1 + 3 cos^2 theta) / 2 when `rows_vary`; the
    sphere mean of either is 2 exactly (the cosine averages out over each row,
    cos^2 has sphere mean 1/3)."""
    uu, vv = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    f = 2.0 * (1.0 + 0.8 * np.cos(2 * math.pi * uu))
    if rows_vary:
        f = f * (1.0 + 3.0 * np.cos(math.pi * vv) ** 2) / 2.0
    return f[..., None].repeat(3, -1).astype(np.float32)


def _gonio_scene(folder: Path, rows_vary: bool = False) -> Path:
    write_image(folder / "gonio.hdr", _gonio_map(rows_vary=rows_vary))  # rs_pbrt reads only .hdr maps
    text = _pbrt_v3_32px('LookAt 0 3 0  0 0 0  0 0 1\nCamera "perspective" "float fov" [ 60 ]', f"""\
LightSource "goniometric" "string mapname" "gonio.hdr" "rgb I" [ {GONIO_I} {GONIO_I} {GONIO_I} ]
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 -1 -5  5 -1 -5  5 -1 5  -5 -1 5 ]
""")
    (folder / "scene.pbrt").write_text(text)
    return folder / "scene.pbrt"


def test_goniometric_light_is_a_point_light_of_the_map_s_mean_intensity(tmp_path):
    """The map's sphere mean is 2 (see `_gonio_map`): the Mitsuba point light
    has intensity I * 2 (within the map's discretisation, 0.5%), and the
    conversion says the angular profile is lost."""
    result, xml = _convert(_gonio_scene(tmp_path, rows_vary=True), tmp_path / "out")
    m = re.search(r'<emitter type="point">\s*<rgb name="intensity" value="([^"]+)"', xml)
    assert m, xml
    values = [float(x) for x in m.group(1).split(",")]
    np.testing.assert_allclose(values, [GONIO_I * 2.0] * 3, rtol=5e-3)
    assert any("angular profile" in msg for msg in _codes(result, "approximated"))


def test_goniometric_light_lights_a_floor_like_rs_pbrt(tmp_path):
    """A floor under the light, seen from straight above: the map varies
    only with phi about the light's pole (the floor's normal), and the view
    is symmetric under quarter turns, so the floor's mean brightness is that
    of the mean intensity: the point light must match rs_pbrt's goniometric
    light within 2% (measured 0.25%; direct light only, 16 spp)."""
    require_rs_pbrt()
    from sceneport.verify.rs_pbrt import render_rs_pbrt
    from sceneport.verify.mitsuba import render_mitsuba
    src = _gonio_scene(tmp_path)
    result, _ = _convert(src, tmp_path / "out")
    want, _ = render_rs_pbrt(src, tmp_path / "rs", width=32, spp=16)
    got = render_mitsuba(result.main_file, width=32, spp=16).image
    ratio = got.mean() / want.mean()
    print("goniometric mean ratio", ratio)
    assert abs(ratio - 1) < 0.02, ratio


# LuxCore's mappoint 1 above the grey plane of the LuxCore light tests
# (tests/test_luxcore_helpers.py), its pole (light-space +z) on the plane's normal.
_LUX_MAPPOINT = """scene.lights.l.type = mappoint
scene.lights.l.position = 0 0 1
scene.lights.l.mapfile = gonio.exr
scene.lights.l.gamma = 1
scene.lights.l.color = 3 3 3
"""


def test_luxcore_mappoint_lights_a_floor_like_luxcore(tmp_path):
    """LuxCore's mappoint (its pole on light-space +z, the floor's normal
    here) with the phi-only map of `_gonio_map`, read and converted to a
    Mitsuba 3 point light: the floor's mean brightness within 3% of
    LuxCore's (measured 0.4%)."""
    from test_luxcore_helpers import GREY_PLANE_SCN, require_pyluxcore
    from sceneport.verify.mitsuba import render_mitsuba
    lux = require_pyluxcore()
    write_image(tmp_path / "gonio.exr", _gonio_map())
    (tmp_path / "t.scn").write_text(GREY_PLANE_SCN + _LUX_MAPPOINT)
    cfg = tmp_path / "t.cfg"
    cfg.write_text("scene.file = t.scn\nfilm.width = 16\nfilm.height = 16\n")
    want = lux.render(str(cfg), spp=64, seed=1).image
    result, xml = _convert(cfg, tmp_path / "out")
    assert '<emitter type="point">' in xml
    got = render_mitsuba(result.main_file, width=16, spp=64).image
    ratio = got.mean() / want.mean()
    print(f"mappoint: Mitsuba / LuxCore mean {ratio:.4f}")
    assert abs(ratio - 1) < 0.03, ratio


# ------------------------------------------------------ 3. coated conductor

COAT_ETA, COAT_THICKNESS = 1.5, 0.01  # pbrt-v4 coatedconductor defaults


def _fresnel_dielectric(mu, eta):
    s2 = (1 - mu ** 2) / eta ** 2
    ct = np.sqrt(np.maximum(0.0, 1 - s2))
    rp, rs = (eta * mu - ct) / (eta * mu + ct), (mu - eta * ct) / (mu + eta * ct)
    return np.where(s2 >= 1, 1.0, (rp ** 2 + rs ** 2) / 2)


def _fresnel_conductor(mu, n, k):
    e = n + 1j * k
    ct = np.sqrt(1 - (1 - mu ** 2) / e ** 2)
    rp, rs = (e * mu - ct) / (e * mu + ct), (mu - e * ct) / (mu + e * ct)
    return (abs(rp) ** 2 + abs(rs) ** 2) / 2


def _coated_stack(mu, n, k):
    """The reflectance, at view cosine `mu`, of a smooth conductor (n, k)
    under a smooth clear coat: the sum over bounces between the two
    interfaces that pbrt-v4's LayeredBxDF samples (src/pbrt/bxdfs.h), with its
    attenuation exp(-thickness/|cos|) per crossing of the layer."""
    r = _fresnel_dielectric(mu, COAT_ETA)
    mu_t = np.sqrt(1 - (1 - mu ** 2) / COAT_ETA ** 2)
    rm = _fresnel_conductor(mu_t, n / COAT_ETA, k / COAT_ETA) * np.exp(-2 * COAT_THICKNESS / mu_t)
    return r + (1 - r) ** 2 * rm / (1 - r * rm)


@pytest.mark.parametrize("metal, params", [
    ("Au", '"spectrum conductor.eta" "metal-Au-eta" "spectrum conductor.k" "metal-Au-k"'),
    ("Cu", ""),  # pbrt-v4's default conductor
])
def test_coated_conductor_sphere_under_a_white_sky_matches_the_layered_stack(tmp_path, metal, params):
    """A smooth coated metal sphere under a constant sky, seen orthographically,
    shows at each pixel the stack's reflectance at that pixel's view angle.
    Mitsuba 3's render of the conversion is within 2.5% of it per pixel
    (mean abs relative; measured 0.6% (Au) and 0.5% (Cu); the bare conductor,
    the old conversion, is 8.7% and 10.9% off at 64 px)."""
    from sceneport.formats.pbrt.spectra_data import METAL_RGB
    from sceneport.verify.mitsuba import render_mitsuba
    n_px = 32
    src = tmp_path / "scene.pbrt"
    src.write_text(f"""LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic"
Film "rgb" "integer xresolution" [ {n_px} ] "integer yresolution" [ {n_px} ]
PixelFilter "box"
Sampler "independent" "integer pixelsamples" [ 64 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material "coatedconductor" {params}
Shape "sphere" "float radius" [ 1 ]
""")
    result, xml = _convert(src, tmp_path / "out")
    assert "<emitter" in xml and "coat" in " ".join(_codes(result, "approximated"))
    got = render_mitsuba(result.main_file, width=n_px, spp=64).image
    c = (np.arange(n_px) + 0.5) / n_px * 2 - 1
    x, y = np.meshgrid(c, c)
    inside = x ** 2 + y ** 2 < 0.9 ** 2
    mu = np.sqrt(1 - (x ** 2 + y ** 2)[inside])
    n, k = (np.array(v) for v in METAL_RGB[metal])
    want = np.stack([_coated_stack(mu, n[i], k[i]) for i in range(3)], -1)
    err = float(np.abs(got[inside] - want).mean() / want.mean())
    print(f"coated {metal}: per-pixel mean abs relative difference {err:.4f}")
    assert err < 0.025, err


def test_coated_conductor_in_mitsuba_06_is_a_coating_with_pbrt_v4_s_attenuation(tmp_path):
    """Mitsuba 0.6 has coating (0.6 src/bsdfs/coating.cpp): the coat's index
    and thickness are written, and sigmaA 1 makes 0.6's attenuation
    exp(-sigmaA thickness / |cos|) per crossing pbrt-v4's exp(-thickness / |cos|)
    (no 0.6 renderer here)."""
    src = tmp_path / "scene.pbrt"
    src.write_text('Camera "orthographic"\nWorldBegin\nLightSource "infinite"\n'
                   'Material "coatedconductor" "float thickness" [ 0.02 ] "float interface.eta" [ 1.4 ]\n'
                   '  "spectrum conductor.eta" "metal-Au-eta" "spectrum conductor.k" "metal-Au-k"\n'
                   'Shape "sphere"\n')
    _, xml = _convert(src, tmp_path / "out", "mitsuba-0.6")
    coat = re.search(r'<bsdf type="coating">(.*?)</bsdf>\s*</bsdf>', xml, re.S)
    assert coat, xml
    body = coat.group(1)
    for name, value in (("intIOR", "1.4"), ("thickness", "0.02"), ("sigmaA", "1")):
        assert f'<float name="{name}" value="{value}"/>' in body, (name, body)
    assert '<string name="material" value="Au"/>' in body


# --------------------------------------------------- 4. diffuse transmission

TRANSLUCENT_KD, REFLECT, TRANSMIT = 0.6, 0.3, 0.7  # R = 0.18, T = 0.42


def _panel_scene(folder: Path, light_at: tuple, intensity: float) -> Path:
    """A translucent panel (pbrt-v3 `translucent`, Ks 0: Lambertian R and T)
    filling the view, seen from +z, a point light `light_at` (behind the
    panel: seen through it; in front: reflected)."""
    text = _pbrt_v3_32px('LookAt 0 0 4  0 0 0  0 1 0\nCamera "perspective" "float fov" [ 20 ]', f"""\
LightSource "point" "point from" [ {light_at[0]} {light_at[1]} {light_at[2]} ] "rgb I" [ {intensity} {intensity} {intensity} ]
Material "translucent" "rgb Kd" [ {TRANSLUCENT_KD} {TRANSLUCENT_KD} {TRANSLUCENT_KD} ] "rgb Ks" [ 0 0 0 ]
  "rgb reflect" [ {REFLECT} {REFLECT} {REFLECT} ] "rgb transmit" [ {TRANSMIT} {TRANSMIT} {TRANSMIT} ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -2 -2 0  2 -2 0  2 2 0  -2 2 0 ]
""")
    (folder / "scene.pbrt").write_text(text)
    return folder / "scene.pbrt"


@pytest.mark.parametrize("side, light_at, intensity", [
    ("behind", (0, 0, -1), 2.0),  # seen through the panel
    ("front", (0, 0, 1), 2.0),  # reflected, light near the normal
    ("grazing", (3, 0, 0.4), 30.0),  # reflected, light near grazing
])
def test_translucent_panel_transmits_and_reflects_like_rs_pbrt(tmp_path, side, light_at, intensity):
    """Mitsuba 3 renders the converted panel with the brightness rs_pbrt
    gives the pbrt-v3 translucent material, seen through it and reflected,
    within 2% (measured: see the report). The old conversion (a diffuse of R
    only) was black from behind; principledthin's own reflection lobe alone
    was 24% too dark at grazing."""
    require_rs_pbrt()
    from sceneport.verify.mitsuba import render_mitsuba
    from sceneport.verify.rs_pbrt import render_rs_pbrt
    src = _panel_scene(tmp_path, light_at, intensity)
    result, xml = _convert(src, tmp_path / "out")
    assert 'type="principledthin"' in xml
    want, _ = render_rs_pbrt(src, tmp_path / "rs", width=32, spp=16)
    assert want.max() < 0.98  # rs_pbrt's PNG clamps at 1
    got = render_mitsuba(result.main_file, width=32, spp=16).image
    ratio = got.mean() / want.mean()
    print(f"translucent {side}: Mitsuba / rs_pbrt mean {ratio:.4f}")
    assert abs(ratio - 1) < 0.02, ratio


def test_translucent_panel_in_mitsuba_06_is_a_blend_of_diffuse_and_difftrans(tmp_path):
    """Mitsuba 0.6 (no renderer here): the blend's weight is T / (R + T) =
    0.7 and both lobes have colour R + T = 0.6 (R = Kd reflect, T = Kd
    transmit)."""
    _, xml = _convert(_panel_scene(tmp_path, (0, 0, -1), 2.0), tmp_path / "out", "mitsuba-0.6")
    blend = re.search(r'<bsdf type="blendbsdf"[^>]*>(.*?)<emitter', xml, re.S)
    assert blend, xml
    body = blend.group(1)
    assert re.search(r'<float name="weight" value="0\.7"', body), body
    assert '<bsdf type="twosided">' in body and '<bsdf type="difftrans">' in body
    colours = re.findall(r'<(?:rgb|float) name="(?:reflectance|transmittance)" value="([^"]+)"', body)
    assert len(colours) == 2 and all(abs(float(c.split(",")[0]) - 0.6) < 1e-9 for c in colours), colours


# The grey plane of the LuxCore light tests made a translucent panel, a point
# light 1 behind it (seen through) or 1 in front (reflected).
_LUX_PANEL = """scene.lights.l.type = point
scene.lights.l.position = 0 0 {z}
scene.lights.l.color = 2 2 2
"""


@pytest.mark.parametrize("side, z", [("behind", -1.0), ("front", 1.0)])
def test_luxcore_mattetranslucent_panel_renders_alike_in_mitsuba3(tmp_path, side, z):
    """The same panel as LuxCore's mattetranslucent (kr 0.3, kt 0.6), read
    and converted to Mitsuba 3: the mean brightness of the LuxCore render
    (in a child process) within 3% (measured 0.4% on both sides)."""
    from test_luxcore_helpers import GREY_PLANE_SCN, require_pyluxcore
    from sceneport.verify.mitsuba import render_mitsuba
    lux = require_pyluxcore()
    matte = "scene.materials.m.type = matte\nscene.materials.m.kd = 0.5 0.5 0.5\n"
    assert matte in GREY_PLANE_SCN
    panel = GREY_PLANE_SCN.replace(matte, "scene.materials.m.type = mattetranslucent\n"
                                   "scene.materials.m.kr = 0.3 0.3 0.3\nscene.materials.m.kt = 0.6 0.6 0.6\n")
    (tmp_path / "t.scn").write_text(panel + _LUX_PANEL.format(z=z))
    cfg = tmp_path / "t.cfg"
    cfg.write_text("scene.file = t.scn\nfilm.width = 16\nfilm.height = 16\n")
    want = lux.render(str(cfg), spp=64, seed=1).image
    result, _ = _convert(cfg, tmp_path / "out")
    got = render_mitsuba(result.main_file, width=16, spp=64).image
    ratio = got.mean() / want.mean()
    print(f"mattetranslucent {side}: Mitsuba / LuxCore mean {ratio:.4f}")
    assert abs(ratio - 1) < 0.03, ratio

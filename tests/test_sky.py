"""Sun and sky: the Hosek-Wilkie model against Mitsuba 3's own ``sunsky``, the
bake pass, the pbrt writers, and a render of the baked sky by rs_pbrt against
Mitsuba 3 rendering its ``sunsky`` on the same scene; the Preetham model
against the paper's formulas and physical scales, LuxRender v1 sunsky scenes
converted to pbrt-v3 (rs_pbrt) and Mitsuba 3, and LuxCore's own sun."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.assets import envmap as EM
from sceneport.assets import sky as SKY
from sceneport.assets.images import read_image
from sceneport.diagnostics import Diagnostics
from sceneport.passes.sky import bake_sky_image, bake_sky_lights
from sceneport.scene import lights as L
from sceneport.scene.scene import Scene
from test_luxcore_helpers import GREY_PLANE_SCN

from conftest import CORPUS

mi = pytest.importorskip("mitsuba", reason="mitsuba 3 (pip install mitsuba) is the reference sky")


def _mitsuba_eval(directions, sun_dir, **props):
    """Mitsuba 3's sunsky radiance (scalar_rgb) along each direction."""
    mi.set_variant("scalar_rgb")
    if isinstance(props.get("albedo"), tuple):
        props["albedo"] = {"type": "rgb", "value": list(props["albedo"])}
    em = mi.load_dict({"type": "sunsky", "sun_direction": list(map(float, sun_dir)), **props})
    si = mi.SurfaceInteraction3f()
    out = []
    for d in directions:
        si.wi = mi.Vector3f(*(-np.asarray(d, float)))
        out.append(np.array(em.eval(si)))
    return np.array(out)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("turbidity, albedo, elevation_deg", [
    (3.0, 0.3, 30.0), (2.2, 0.0, 51.5), (6.5, 0.8, 8.0), (1.0, 1.0, 85.0), (9.7, (0.1, 0.5, 0.9), 20.0)])
def test_hosek_wilkie_sky_equals_mitsuba_sunsky(turbidity, albedo, elevation_deg):
    e = math.radians(elevation_deg)
    sun = np.array([math.cos(e) * 0.6, math.cos(e) * 0.8, math.sin(e)])
    rng = np.random.default_rng(7)
    dirs = rng.normal(size=(64, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    dirs[:, 2] = np.abs(dirs[:, 2]) + 1e-3
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    far = dirs @ sun < math.cos(math.radians(2.0))  # away from the sun disk
    ref = _mitsuba_eval(dirs[far], sun, turbidity=turbidity, albedo=albedo, sun_scale=0.0)
    mine = SKY.hosek_wilkie_sky(dirs[far], sun, turbidity, albedo)
    assert np.all(ref > 0)
    assert np.max(np.abs(mine / ref - 1)) < 1e-4
    # below the horizon both are black
    below = SKY.hosek_wilkie_sky(np.array([[0.3, 0.2, -0.5]]) / np.linalg.norm([0.3, 0.2, -0.5]), sun, turbidity, albedo)
    assert np.all(below == 0)


@pytest.mark.parametrize("turbidity, elevation_deg", [(3.0, 30.0), (2.2, 51.5), (6.0, 10.0), (9.0, 4.0)])
def test_sun_irradiance_equals_mitsuba_sun_disk(turbidity, elevation_deg):
    e = math.radians(elevation_deg)
    sun = [math.cos(e), 0.0, math.sin(e)]
    radiance = _mitsuba_eval([sun], sun, turbidity=turbidity, sky_scale=0.0)[0]
    # Mitsuba hits the disk where dot >= cos(half aperture) in float32: that
    # is the solid angle its uniform disk radiance covers.
    half = np.float32(SKY.SUN_HALF_APERTURE)
    solid = 2 * math.pi * float(1 - np.cos(half, dtype=np.float32))
    mine = SKY.hosek_wilkie_sun_irradiance(e, turbidity)
    assert np.max(np.abs(mine / (radiance * solid) - 1)) < 1e-4
    assert mine[0] > mine[2]  # the sun through the atmosphere is warmer than white


def test_baked_image_puts_the_sky_where_the_model_does():
    sun = _unit([0.3, -0.5, 0.4])
    sky = L.SkyLight(direction=tuple(sun), turbidity=3.0, albedo=0.2, up=(0.0, 0.0, 1.0))
    img, frame = bake_sky_image(sky, width=128)
    h, w, _ = img.shape
    assert (h, w) == (64, 128) and img.dtype == np.float32
    assert np.all(img[h // 2:] == 0), "below the horizon is black"
    assert np.all(img[: h // 2] > 0)
    # each pixel centre evaluates like the model at the world direction the
    # canonical equirect convention gives it (2x2 supersampling: loose bound)
    j, i = 10, 37
    u, v = (i + 0.5) / w, (j + 0.5) / h
    d_light = np.array([math.sin(v * math.pi) * math.cos(2 * math.pi * u),
                        math.sin(v * math.pi) * math.sin(2 * math.pi * u), math.cos(v * math.pi)])
    d_world = frame[:3, :3] @ d_light
    ref = _mitsuba_eval([d_world], sun, turbidity=3.0, albedo=0.2, sun_scale=0.0)[0]
    assert np.max(np.abs(img[j, i] / ref - 1)) < 0.02


def test_baked_sky_follows_a_tilted_up_vector():
    """A y-up sky (Mitsuba-style world): looked up through the light
    transform, the baked map gives the model's radiance for the world
    direction, measured from that up vector."""
    up = np.array([0.0, 1.0, 0.0])
    sun = _unit([0.2, 0.7, 0.3])
    img, frame = bake_sky_image(L.SkyLight(direction=tuple(sun), turbidity=2.0, up=tuple(up)), width=512)
    h, w, _ = img.shape
    to_z_up = lambda d: np.array([d[0], -d[2], d[1]])  # the rotation taking +y to +z
    rng = np.random.default_rng(3)
    checked = 0
    for d in rng.normal(size=(40, 3)):
        d = _unit(d)
        if d @ up < 0.1 or d @ sun > 0.95:
            continue  # near the horizon or the sun the sky changes within a pixel
        dl = frame[:3, :3].T @ d
        j = min(int(math.acos(dl[2]) / math.pi * h), h - 1)
        i = min(int((math.atan2(dl[1], dl[0]) % (2 * math.pi)) / (2 * math.pi) * w), w - 1)
        want = SKY.hosek_wilkie_sky(to_z_up(d)[None], to_z_up(sun), 2.0, 0.0)[0]
        assert np.allclose(img[j, i], want, rtol=0.05), (d, img[j, i], want)
        checked += 1
    assert checked > 10


def test_pass_replaces_sun_and_sky_and_reports():
    sun_dir = tuple(_unit([0.2, -0.6, 0.78]))
    scene = Scene(lights=[L.SkyLight(direction=sun_dir, turbidity=2.2, albedo=0.0),
                          L.SunLight(direction=sun_dir, turbidity=2.2, scale=0.5),
                          L.SkyLight(model="cie-clear"),  # a model the bake does not know
                          L.SunLight(direction=(0.0, 0.6, -0.8)),
                          L.PointLight()])
    diags = Diagnostics()
    out = bake_sky_lights(scene, diags)
    kinds = [type(x).__name__ for x in out.lights]
    assert kinds == ["PointLight", "EnvironmentLight", "DistantLight"] or \
        sorted(kinds) == sorted(["EnvironmentLight", "DistantLight", "PointLight"])
    assert len(scene.lights) == 5, "the input scene is not changed"
    env = next(x for x in out.lights if isinstance(x, L.EnvironmentLight))
    sun = next(x for x in out.lights if isinstance(x, L.DistantLight))
    assert env.image is not None and env.filename is None
    # the distant light travels away from the sun, with the sun's irradiance and scale
    assert np.allclose(sun.transform[:3, 2], -np.array(sun_dir))
    e = SKY.hosek_wilkie_sun_irradiance(math.asin(sun_dir[2]), 2.2)
    assert np.allclose(sun.irradiance.as_tuple(), e) and sun.scale == 0.5
    codes = [d.code for d in diags]
    assert "unsupported" in codes  # an unknown model is not baked, and says so
    assert "dropped" in codes  # the sun below the horizon
    assert "approximated" in codes  # the sun disk became a delta light


@pytest.mark.parametrize("version, renderer, mapping, ext", [
    ("pbrt-v4", None, "equal-area", ".exr"), ("pbrt-v3", None, "equirect", ".exr"),
    ("pbrt-v3", "rs_pbrt", "equirect", ".hdr")])
def test_pbrt_writers_write_the_baked_sky(version, renderer, mapping, ext, tmp_path):
    sun_dir = tuple(_unit([0.1, 0.2, 0.9]))
    scene = Scene(lights=[L.SkyLight(direction=sun_dir, turbidity=3.0, albedo=0.3)])
    res = sceneport.write(scene, tmp_path / "out", version, renderer=renderer)
    text = Path(res.main_file).read_text()
    assert 'LightSource "infinite"' in text
    files = [f for f in res.files if f.endswith(ext)]
    assert len(files) == 1, res.files
    assert Path(files[0]).name in text
    img = read_image(files[0])
    if mapping == "equal-area":
        assert img.shape[0] == img.shape[1]
    else:
        assert img.shape[1] == 2 * img.shape[0]
    baked, _ = bake_sky_image(scene.lights[0])
    # the written map carries the baked sky's power (RGBE: 1% mantissa; resampling)
    assert np.allclose(EM.env_power(img, mapping), EM.env_power(baked, "equirect"), rtol=0.01)
    assert not any(d.code == "dropped" for d in res.diagnostics)


# ---------------------------------------------------------------- rendering

_PLANE_V3 = """LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 10 ]
Film "image" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ] "string filename" "x.png"
Sampler "halton" "integer pixelsamples" [ 64 ]
Integrator "path" "integer maxdepth" [ 1 ]
PixelFilter "box"
WorldBegin
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ -50 -50 0  50 -50 0  50 50 0  -50 50 0 ]
WorldEnd
"""


def _mitsuba_plane(sun_dir, turbidity, albedo, scale):
    mi.set_variant("scalar_rgb")
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 10, "fov_axis": "smaller",
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 5], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 256}},
        "plane": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([50, 50, 1]),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}}},
        "sky": {"type": "sunsky", "sun_direction": list(map(float, sun_dir)), "turbidity": turbidity,
                "albedo": {"type": "rgb", "value": list(albedo)} if isinstance(albedo, tuple) else albedo,
                "sun_scale": scale, "sky_scale": scale},
    })
    return np.array(mi.render(scene, seed=1)).reshape(-1, 3).mean(axis=0)


@pytest.mark.render
def test_baked_sunsky_renders_in_rs_pbrt_like_mitsuba_sunsky(tmp_path):
    """A Mitsuba 3 sunsky (low sun, hazy, grey ground) on a grey plane,
    against the same sun and sky baked by the pbrt-v3 writer and rendered by
    rs_pbrt."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    sun_dir = tuple(_unit([0.7, 0.4, 0.35]))
    turbidity, albedo = 4.5, 0.3
    src = tmp_path / "src"
    src.mkdir()
    (src / "plane.pbrt").write_text(_PLANE_V3)
    scene = sceneport.read(src / "plane.pbrt")
    scene.lights += [L.SkyLight(direction=sun_dir, turbidity=turbidity, albedo=albedo),
                     L.SunLight(direction=sun_dir, turbidity=turbidity)]
    res = sceneport.write(scene, tmp_path / "out", "pbrt-v3", renderer="rs_pbrt")
    assert any(f.endswith(".hdr") for f in res.files)
    got = render_rs_pbrt(Path(res.main_file), tmp_path / "run").reshape(-1, 3).mean(axis=0)
    ref = _mitsuba_plane(sun_dir, turbidity, albedo, 1.0)
    # measured: +0.1% to +0.4% per channel (rs_pbrt's 8-bit output and noise)
    assert np.all(np.abs(got / ref - 1) < 0.02), (got, ref)


def _luxcore_render_in_subprocess(cfg: Path, root: Path, out: Path, **kw) -> np.ndarray:
    """pyluxcore in its own process: pyluxcore and mitsuba loaded together
    abort the interpreter later on (seen with mitsuba 3.9.1, pyluxcore 2.11)."""
    import importlib.util
    import json
    import subprocess
    import sys
    if importlib.util.find_spec("pyluxcore") is None:
        pytest.skip("pyluxcore (pip install pyluxcore) renders LuxCore's own sky")
    code = ("import json, sys, numpy as np; from sceneport.verify import luxcore as LX; "
            "kw = json.loads(sys.argv[4]); r = LX.render(sys.argv[1], root=sys.argv[2], **kw); "
            "np.save(sys.argv[3], r.image)")
    run = subprocess.run([sys.executable, "-c", code, str(cfg), str(root), str(out), json.dumps(kw)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return np.load(out)


@pytest.mark.render
@pytest.mark.parametrize("lights, bound", [("sky", 0.06), ("sky+sun", 0.05)])
def test_corpus_luxcore_sky2_scene_baked_for_rs_pbrt_renders_like_luxcore(lights, bound, tmp_path):
    """The corpus scene luxcore/sky__sky2 (a matte floor, a mirror object,
    sky2 + sun), read by the LuxCore reader, baked by the pbrt-v3 writer and
    rendered by rs_pbrt, against pyluxcore rendering the same LuxCore file:
    the same image mean per channel within `bound`. Measured (32x24, 256
    spp): sky only -3% to -4%; sky and sun +0.4%, -1.0%, -2.3% (R, G, B; it
    was +2.2%, -0.6%, -5.7% with the sun baked as Hosek-Wilkie by hand).

    The reader gives sky2 its canonical units (scale = gain x
    LUXCORE_SKY2_SCALE), its below-horizon rule, and the film the .cfg's
    linear exposure, and LuxCore's sun the model "preetham" with scale = gain x
    PREETHAM_NITS_PER_UNIT. Set here: ``ground.enable`` 0 in the LuxCore file (the
    ground colour is not baked). rs_pbrt runs
    ``path``: its ``volpath`` lights a scene 5.6x too dark from any infinite
    light."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    from sceneport.verify import luxcore_process
    root = CORPUS / "luxcore" / "sky__sky2"
    if not (root / "scenes" / "sky" / "sky2.cfg").exists():
        pytest.skip(f"corpus not found at {CORPUS}")
    require_rs_pbrt()
    if luxcore_process.unavailable():
        pytest.skip(luxcore_process.unavailable())
    width, height, spp = 32, 24, 256
    # the LuxCore file both sides use: the corpus scene without its ground (and sun)
    scn = (root / "scenes" / "sky" / "sky2.scn").read_text()
    assert "scene.lights.skylight.ground.enable = 1" in scn
    scn = scn.replace("scene.lights.skylight.ground.enable = 1", "scene.lights.skylight.ground.enable = 0")
    if "sun" not in lights:
        scn = "\n".join(ln for ln in scn.splitlines() if not ln.startswith("scene.lights.sunlight.")) + "\n"
    (tmp_path / "lux.scn").write_text(scn.replace("scenes/sky/", f"{root / 'scenes' / 'sky'}/"))
    cfg = (root / "scenes" / "sky" / "sky2.cfg").read_text()
    (tmp_path / "lux.cfg").write_text(cfg.replace("scene.file = scenes/sky/sky2.scn", "scene.file = lux.scn"))

    scene = sceneport.read(tmp_path / "lux.cfg")
    # LuxCore's sun is read as the Preetham sun it is (slg/lights/sunlight.cpp), which the bake knows
    assert all(light.model == "preetham" for light in scene.lights if isinstance(light, L.SunLight))
    assert all(not light.params for light in scene.lights)  # nothing left for LuxCore only
    f = scene.options.film
    f.width, f.height, f.crop = width, height, None
    f.exposure /= 4  # rs_pbrt writes a clamped 8-bit PNG: keep the sunlit floor below 1
    scene.options.sampler.kind, scene.options.sampler.spp = "halton", spp
    scene.options.filter.kind, scene.options.filter.radius = "box", (0.5, 0.5)
    scene.options.integrator.kind = "path"
    res = sceneport.write(scene, tmp_path / "pbrt", "pbrt-v3", renderer="rs_pbrt")
    got = 4 * render_rs_pbrt(Path(res.main_file), tmp_path / "run").reshape(-1, 3).mean(axis=0)

    lux = luxcore_process.render(str(tmp_path / "lux.cfg"), width=width, height=height, spp=spp).image
    ref = lux.reshape(-1, 3).mean(axis=0)
    print(f"{lights}: rs_pbrt / LuxCore per channel {got / ref}")
    assert np.all(np.abs(got / ref - 1) < bound), (got, ref, got / ref)


_LUX_PLANE = GREY_PLANE_SCN + """scene.lights.sky.type = sky2
scene.lights.sky.dir = {dir}
scene.lights.sky.turbidity = {turbidity}
scene.lights.sky.groundalbedo = 0 0 0
scene.lights.sky.ground.enable = 0
scene.lights.sky.visibilitymap.enable = 0
"""


def _plane_irradiance_from_baked_sky(img: np.ndarray) -> np.ndarray:
    """Irradiance on a plane facing light-space +z from an equirect map."""
    h, w, _ = img.shape
    theta = (np.arange(h) + 0.5) / h * math.pi
    weight = np.cos(theta) * np.sin(theta) * (math.pi / h) * (2 * math.pi / w)
    return (img * np.maximum(weight, 0)[:, None, None]).sum(axis=(0, 1))


@pytest.mark.render
@pytest.mark.parametrize("sun, turbidity", [((0.166974, -0.59908, 0.783085), 2.2), ((0.7, 0.4, 0.35), 4.5)])
def test_luxcore_sky2_is_the_baked_sky_times_its_scale(sun, turbidity, tmp_path):
    """pyluxcore renders its own sky2 (the corpus luxcore/sky__sky2 direction
    and turbidity, and a low hazy sun) on a grey plane; the baked sky,
    integrated over the hemisphere, predicts the same pixel times
    LUXCORE_SKY2_SCALE, in every channel."""
    (tmp_path / "s.scn").write_text(_LUX_PLANE.format(dir=" ".join(map(str, sun)), turbidity=turbidity))
    (tmp_path / "s.cfg").write_text("scene.file = s.scn\nfilm.width = 8\nfilm.height = 8\npath.maxdepth = 1\n")
    img = _luxcore_render_in_subprocess(tmp_path / "s.cfg", tmp_path, tmp_path / "lux.npy", spp=64, max_depth=1)
    got = img.reshape(-1, 3).mean(axis=0)
    img, _ = bake_sky_image(L.SkyLight(direction=tuple(_unit(sun)), turbidity=turbidity, albedo=0.0), width=512)
    predicted = 0.5 / math.pi * _plane_irradiance_from_baked_sky(img) * SKY.LUXCORE_SKY2_SCALE
    # measured: within 0.1% per channel at 64-256 spp
    assert np.all(np.abs(got / predicted - 1) < 0.01), (got, predicted)


def test_baked_output_is_deterministic(tmp_path):
    sun_dir = tuple(_unit([0.3, 0.1, 0.8]))
    blobs = []
    for n in range(2):
        scene = Scene(lights=[L.SkyLight(direction=sun_dir, turbidity=2.5, albedo=0.1),
                              L.SunLight(direction=sun_dir, turbidity=2.5)])
        res = sceneport.write(scene, tmp_path / f"out{n}", "pbrt-v4")
        blobs.append(sorted((Path(f).name, Path(f).read_bytes()) for f in res.files))
    assert blobs[0] == blobs[1]


def test_equal_area_bake_puts_the_sky_where_the_model_does():
    """pbrt-v4's map is evaluated directly: a texel looks (through pbrt-v4's
    EqualAreaSquareToSphere and the light transform) where the model has
    that radiance."""
    sun = _unit([-0.4, 0.2, 0.6])
    img, frame = bake_sky_image(L.SkyLight(direction=tuple(sun), turbidity=5.0, albedo=0.5),
                                width=128, mapping="equal-area")
    assert img.shape == (128, 128, 3)
    n = img.shape[0]
    rng = np.random.default_rng(5)
    dirs, texels = [], []
    while len(dirs) < 12:
        j, i = rng.integers(0, n, 2)
        d = frame[:3, :3] @ EM.equal_area_square_to_sphere(np.array([(i + 0.5) / n, (j + 0.5) / n]))
        if d[2] > 0.15 and d @ sun < 0.95:
            dirs.append(d)
            texels.append(img[j, i])
    ref = _mitsuba_eval(dirs, sun, turbidity=5.0, albedo=0.5, sun_scale=0.0)
    assert np.allclose(np.array(texels), ref, rtol=0.03)
    assert img[0, 0].sum() == 0 and img[n // 2, n // 2].sum() > 0  # corners look down, the centre up


_WALL_V3 = """LookAt {cx} 0 0  0 0 0  0 0 1
Camera "perspective" "float fov" [ 10 ]
Film "image" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ] "string filename" "x.png"
Sampler "halton" "integer pixelsamples" [ 64 ]
Integrator "path" "integer maxdepth" [ 1 ]
PixelFilter "box"
WorldBegin
Material "matte" "rgb Kd" [ 0.8 0.8 0.8 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ 0 -50 -50  0 50 -50  0 50 50  0 -50 50 ]
WorldEnd
"""


@pytest.mark.render
@pytest.mark.parametrize("facing", [1.0, -1.0])
def test_baked_sky_azimuth_in_rs_pbrt_matches_mitsuba(facing, tmp_path):
    """A vertical wall facing toward the sun's azimuth (+x) or away from it,
    lit by the sky alone: a mirrored or turned sky image would swap the two
    brightnesses (measured: the sunward wall is 1.4x (blue) to 2.3x (red)
    brighter; rs_pbrt within 0.7% of Mitsuba on both sides)."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    sun_dir = tuple(_unit([0.8, 0.2, 0.5]))
    src = tmp_path / "src"
    src.mkdir()
    (src / "wall.pbrt").write_text(_WALL_V3.format(cx=5 * facing))
    scene = sceneport.read(src / "wall.pbrt")
    scene.lights.append(L.SkyLight(direction=sun_dir, turbidity=3.0, albedo=0.0))
    res = sceneport.write(scene, tmp_path / "out", "pbrt-v3", renderer="rs_pbrt")
    got = render_rs_pbrt(Path(res.main_file), tmp_path / "run").reshape(-1, 3).mean(axis=0)
    mi.set_variant("scalar_rgb")
    T = mi.ScalarTransform4f()
    ref = np.array(mi.render(mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 10, "fov_axis": "smaller",
                   "to_world": T.look_at([5 * facing, 0, 0], [0, 0, 0], [0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 256}},
        "wall": {"type": "rectangle", "to_world": T.look_at([0, 0, 0], [facing, 0, 0], [0, 0, 1]) @ T.scale([50, 50, 1]),
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.8, 0.8]}}},
        "sky": {"type": "sunsky", "sun_direction": list(sun_dir), "turbidity": 3.0, "albedo": 0.0, "sun_scale": 0.0},
    }), seed=3)).reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(got / ref - 1) < 0.03), (got, ref)


@pytest.mark.render
def test_luxcore_sky2_below_the_horizon_is_the_clamped_model(tmp_path):
    """Without ground, LuxCore's sky2 lights a plane from below as the model
    with cos(theta) clamped to 0 (SkyLight.below_horizon = "horizon")."""
    sun, turbidity = (0.166974, -0.59908, 0.783085), 2.2
    scn = _LUX_PLANE.format(dir=" ".join(map(str, sun)), turbidity=turbidity)
    (tmp_path / "s.scn").write_text(scn.replace("lookat.orig = 0 0 5", "lookat.orig = 0 0 -5"))
    (tmp_path / "s.cfg").write_text("scene.file = s.scn\nfilm.width = 8\nfilm.height = 8\npath.maxdepth = 1\n")
    got = _luxcore_render_in_subprocess(tmp_path / "s.cfg", tmp_path, tmp_path / "lux.npy",
                                        spp=64, max_depth=1).reshape(-1, 3).mean(axis=0)
    sky = L.SkyLight(direction=tuple(_unit(sun)), turbidity=turbidity, albedo=0.0, below_horizon="horizon")
    img, _ = bake_sky_image(sky, width=512)
    lower = img[::-1]  # seen from below: the lower hemisphere, flipped to face +z
    predicted = 0.5 / math.pi * _plane_irradiance_from_baked_sky(lower) * SKY.LUXCORE_SKY2_SCALE
    assert np.all(np.abs(got / predicted - 1) < 0.01), (got, predicted)  # measured: 0.05%
    black, _ = bake_sky_image(L.SkyLight(direction=tuple(_unit(sun)), turbidity=turbidity), width=64)
    assert np.all(black[32:] == 0)


# ---------------------------------------------------------------- Preetham

def _luminance(rgb):
    """Y of linear sRGB (the middle row of sRGB -> XYZ, D65)."""
    rgb = np.asarray(rgb, float)
    return rgb[..., 0] * 0.212671 + rgb[..., 1] * 0.715160 + rgb[..., 2] * 0.072169


def _paper_zenith_kcd(theta_s, T):
    """Preetham et al. 1999, appendix A.2: zenith luminance in kcd/m^2."""
    chi = (4 / 9 - T / 120) * (math.pi - 2 * theta_s)
    return (4.0453 * T - 4.9710) * math.tan(chi) - 0.2155 * T + 2.4192


def _paper_luminance(theta, gamma, theta_s, T):
    """The paper's sky luminance (cd/m^2): Y_z F(theta, gamma) / F(0, theta_s),
    with its appendix A.2 coefficients for Y."""
    A, B, C, D, E = (0.1787 * T - 1.4630, -0.3554 * T + 0.4275, -0.0227 * T + 5.3251,
                     0.1206 * T - 2.5771, -0.0670 * T + 0.3703)
    F = lambda th, g: (1 + A * math.exp(B / math.cos(th))) * (1 + C * math.exp(D * g) + E * math.cos(g) ** 2)
    return 1000 * _paper_zenith_kcd(theta_s, T) * F(theta, gamma) / F(0.0, theta_s)


@pytest.mark.parametrize("turbidity, elevation_deg", [(2.0, 60.0), (3.0, 20.0), (6.0, 45.0), (2.2, 77.7)])
def test_preetham_baked_map_zenith_luminance_is_the_papers_formula(turbidity, elevation_deg):
    """The zenith row of a baked equirect Preetham sky has the paper's zenith
    luminance (in canonical units: cd/m^2 / PREETHAM_NITS_PER_UNIT; LuxRender
    v1's photometric film shows cd/m^2 itself) within 1%."""
    e = math.radians(elevation_deg)
    sun = (math.cos(e) * 0.8, math.cos(e) * -0.6, math.sin(e))
    sky = L.SkyLight(direction=sun, turbidity=turbidity, model="preetham", below_horizon="horizon")
    img, frame = bake_sky_image(sky, width=1024)
    assert np.allclose(frame[:3, 2], [0, 0, 1])
    zenith = _luminance(img[0].mean(axis=0)) * SKY.PREETHAM_NITS_PER_UNIT
    want = 1000 * _paper_zenith_kcd(math.pi / 2 - e, turbidity)
    assert abs(zenith / want - 1) < 0.01, (zenith, want)
    # clear-sky zenith luminances are a few kcd/m^2 (the paper's figure 5 range)
    assert 1000 < want < 20000


def test_preetham_sky_luminance_follows_the_perez_distribution():
    """Luminance anywhere in the sky is the paper's Y_z F(theta, gamma) /
    F(0, theta_s); below the horizon LuxRender repeats the horizon
    (lights/sky.cpp clamps theta to pi/2 - 0.001)."""
    T, theta_s = 2.5, math.radians(40.0)
    sun = np.array([math.sin(theta_s), 0.0, math.cos(theta_s)])
    rng = np.random.default_rng(11)
    dirs = rng.normal(size=(30, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    got = _luminance(SKY.preetham_sky(dirs, sun, T)) * SKY.PREETHAM_NITS_PER_UNIT
    for d, y in zip(dirs, got):
        theta = min(math.acos(d[2]), math.pi / 2 - 0.001)
        gamma = math.acos(np.clip(d @ sun, -1, 1))  # from the true direction, as sky.cpp
        # rel 5e-4: LuxRender's film integrates 380..720 nm only, 1e-4 below Y (sky.cpp, spectrumwavelengths.h)
        assert y == pytest.approx(_paper_luminance(theta, gamma, theta_s, T), rel=5e-4)
    black = SKY.preetham_sky(np.array([[0.0, 0.6, -0.8]]), sun, T, below_horizon="black")
    assert np.all(black == 0)
    # a clear sky is blue at the zenith and brighter around the sun
    zen = SKY.preetham_sky(np.array([[0.0, 0.0, 1.0]]), sun, T)[0]
    near_sun = SKY.preetham_sky(np.array([[math.sin(theta_s + 0.1), 0, math.cos(theta_s + 0.1)]]), sun, T)[0]
    assert zen[2] > zen[1] > zen[0] and _luminance(near_sun) > 3 * _luminance(zen)


def test_preetham_sun_irradiance_has_the_physical_scale():
    """The solar table outside the atmosphere gives the solar illuminance
    constant (about 128 klx, e.g. Darula et al. 2005: 128 klx), and through
    the atmosphere the direct normal illuminance of a high sun on a clear day
    (T 2) is about 100 klx; lower and hazier suns are dimmer and redder."""
    from sceneport.assets.spectra import cie_xyz
    lam = np.arange(380.0, 751.0, 10.0)
    outside = 683 * np.sum(np.array(SKY._SOL_RADIANCE) * cie_xyz(lam)[:, 1]) * 10 \
        * math.pi * SKY.LUXRENDER_SUN_SIN_HALF_ANGLE ** 2
    assert outside == pytest.approx(128e3, rel=0.02)  # measured 127.8 klx

    def lux(el, T):
        return _luminance(SKY.preetham_sun_irradiance(math.radians(el), T)) * SKY.PREETHAM_NITS_PER_UNIT
    assert 90e3 < lux(80, 2.0) < outside  # measured 101 klx
    assert lux(80, 2.0) > lux(30, 2.0) > lux(10, 2.0) > lux(10, 6.0) > 0
    high, low = SKY.preetham_sun_irradiance(math.radians(80), 3.0), SKY.preetham_sun_irradiance(math.radians(10), 3.0)
    assert high[0] / high[2] < low[0] / low[2]
    assert np.all(SKY.preetham_sun_irradiance(math.radians(-5), 3.0) == 0)


def test_preetham_multipliers_are_used_not_dropped():
    """LuxRender's horizonbrightness (aconst) reaches the baked sky, and is
    not reported as dropped."""
    sun = tuple(_unit([0.3, 0.2, 0.9]))
    plain = L.SkyLight(direction=sun, turbidity=3.0, model="preetham")
    bright = L.SkyLight(direction=sun, turbidity=3.0, model="preetham",
                        params={"luxrender:horizonbrightness": 0.5})
    diags = Diagnostics()
    out = bake_sky_lights(Scene(lights=[bright]), diags)
    assert not [d for d in diags if d.code == "dropped"], list(diags)
    a, _ = bake_sky_image(plain, width=64)
    b = out.lights[0].image
    horizon, zenith = 31, 0
    # A < 0 darkens the horizon relative to the zenith; halving it brightens the horizon
    assert _luminance(b[horizon].mean(0)) / _luminance(b[zenith].mean(0)) > \
        1.05 * _luminance(a[horizon].mean(0)) / _luminance(a[zenith].mean(0))


_LXS_PLANE = """LookAt 0 0 10  0 0 0  0 1 0
Camera "perspective" "float fov" [10]
Film "fleximage" "integer xresolution" [8] "integer yresolution" [8]
PixelFilter "box"
Sampler "random" "integer pixelsamples" [64]
SurfaceIntegrator "path" "integer maxdepth" [1]
WorldBegin
AttributeBegin
LightSource "sunsky" "vector sundir" [{sx} {sy} {sz}] "float gain" [{gain}] "float turbidity" [{turbidity}]
AttributeEnd
Material "matte" "color Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-200 -200 0 200 -200 0 200 200 0 -200 200 0]
WorldEnd
"""


def _preetham_plane_prediction(sun, turbidity, gain, albedo=0.5):
    """Radiance of a horizontal Lambertian plane under LuxRender's sunsky:
    albedo/pi x gain x (sun irradiance x cos(theta_s) + sky irradiance), the
    sky integrated over the upper hemisphere by quadrature of the model (not
    of the baked map)."""
    n = 400
    theta = (np.arange(n) + 0.5) / n * (math.pi / 2)
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * math.pi
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    w = (np.cos(th) * np.sin(th) * (math.pi / 2 / n) * (2 * math.pi / (2 * n)))[..., None]
    e_sky = (SKY.preetham_sky(d, sun, turbidity) * w).sum(axis=(0, 1))
    e_sun = SKY.preetham_sun_irradiance(math.asin(sun[2]), turbidity) * sun[2]
    return albedo / math.pi * gain * (e_sky + e_sun)


@pytest.mark.render
@pytest.mark.parametrize("target", ["pbrt-v3", "mitsuba-3"])
def test_luxrender_sunsky_lights_a_plane_as_luxrender_would(target, tmp_path):
    """A LuxRender v1 .lxs (a grey plane under sunsky, gain 1e-5) converted to
    pbrt-v3 and rendered by rs_pbrt, and to Mitsuba 3 (a baked envmap and a
    directional light: Mitsuba 3's sunsky is Hosek-Wilkie): the plane's
    brightness is LuxRender's, predicted from sun.cpp and sky.cpp's units
    (assets/sky.py: LuxRender's film is photometric, gain 1 is canonical
    scale PREETHAM_NITS_PER_UNIT), within 3% per channel (the bake's 2x2 supersampling, 8-bit
    output of rs_pbrt, noise). Measured: rs_pbrt +0.1% to +0.2%, Mitsuba 3
    -0.05% to -0.24% (256 spp)."""
    sun = _unit([0.5, 0.3, 0.6])
    src = tmp_path / "plane.lxs"
    src.write_text(_LXS_PLANE.format(sx=sun[0], sy=sun[1], sz=sun[2], gain=1e-5, turbidity=3.0))
    scene = sceneport.read(src)
    assert sorted(type(x).__name__ for x in scene.lights) == ["SkyLight", "SunLight"]
    assert all(x.model == "preetham" for x in scene.lights)
    want = _preetham_plane_prediction(sun, 3.0, 1e-5 * SKY.PREETHAM_NITS_PER_UNIT)
    res = sceneport.write(scene, tmp_path / "out", target, renderer="rs_pbrt" if target == "pbrt-v3" else None)
    assert not [d for d in res.diagnostics if d.code == "unsupported"]
    if target == "pbrt-v3":
        from renderers import render_rs_pbrt, require_rs_pbrt
        require_rs_pbrt()
        got = render_rs_pbrt(Path(res.main_file), tmp_path / "run").reshape(-1, 3).mean(axis=0)
    else:
        text = Path(res.main_file).read_text()
        assert 'type="envmap"' in text and 'type="directional"' in text and "sunsky" not in text
        from sceneport.verify.mitsuba import render_mitsuba
        got = np.asarray(render_mitsuba(res.main_file, spp=256).image).reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(got / want - 1) < 0.03), (got, want, got / want)


def test_mitsuba3_writer_keeps_hosek_wilkie_as_sunsky(tmp_path):
    sun = tuple(_unit([0.2, 0.3, 0.9]))
    scene = Scene(lights=[L.SkyLight(direction=sun, turbidity=3.0), L.SunLight(direction=sun, turbidity=3.0)])
    res = sceneport.write(scene, tmp_path / "out", "mitsuba-3")
    text = Path(res.main_file).read_text()
    # one emitter: Mitsuba 3 takes a single environment emitter per scene
    assert text.count('type="sunsky"') == 1 and "envmap" not in text
    assert '"sun_scale" value="1"' in text and '"sky_scale" value="1"' in text


def _grey_scene(scene):
    """Every material a grey diffuse (slightly different values, so that
    Mitsuba 3 does not merge meshes of different layouts: 'Mesh::merge(): the
    two meshes are incompatible'), and the area lights off: what is left is
    the sun and sky."""
    from sceneport.scene import materials as M
    for i, k in enumerate(sorted(scene.materials)):
        scene.materials[k] = M.Diffuse(reflectance=0.5 + 1e-4 * i)
    for s in scene.shapes:
        s.emission = None
    return scene


@pytest.mark.render
@pytest.mark.parametrize("name, grey", [("uvmaptest", False), ("fullcornell-path", True)])
def test_corpus_luxrender_sunsky_scenes_light_alike_in_rs_pbrt_and_mitsuba3(name, grey, tmp_path):
    """The LuxRender testsuite scenes with sunsky, converted to pbrt-v3
    (rs_pbrt) and to Mitsuba 3: the same image mean per channel within 3%
    (measured: uvmaptest +1.1% to +1.3%, fullcornell-path -0.2% to -0.8%),
    daylight colour (blue over red between 0.9 and 1.6: a blue sky and a
    warm sun), and a brightness in the range the model predicts for the
    scene's lights. No LuxRender v1 here: the brightness is LuxRender's by
    construction of the units (see the plane test), not by a render of it.
    fullcornell-path is rendered grey and without its area light: rs_pbrt
    panics on a material of it (a negative radiance, path.rs:138)."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    from sceneport.verify.mitsuba import render_mitsuba
    path = CORPUS / "luxrender-testsuite" / name / f"{name}.lxs"
    if not path.exists():
        pytest.skip(f"corpus not found at {CORPUS}")
    require_rs_pbrt()
    scene = sceneport.read(path)
    if grey:
        _grey_scene(scene)
    sky = next(x for x in scene.lights if isinstance(x, L.SkyLight))
    assert sky.model == "preetham"
    # LuxRender's film is photometric (a sun of gain 1 gives ~1e5 lux): dimmed
    # alike in both targets so that rs_pbrt's 8-bit output does not clip
    for light in scene.lights:
        if isinstance(light, (L.SunLight, L.SkyLight)):
            light.scale /= SKY.PREETHAM_NITS_PER_UNIT
    f = scene.options.film
    f.width, f.height, f.crop = 24, 24, None
    scene.options.sampler.kind, scene.options.sampler.spp = "halton", 64
    scene.options.filter.kind, scene.options.filter.radius = "box", (0.5, 0.5)
    scene.options.integrator.kind = "path"
    res = sceneport.write(scene, tmp_path / "pbrt", "pbrt-v3", renderer="rs_pbrt")
    a = render_rs_pbrt(Path(res.main_file), tmp_path / "run")
    assert a.max() < 1.0, "rs_pbrt clamps at 1"
    res = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    b = np.asarray(render_mitsuba(res.main_file, width=24, spp=64).image)
    ma, mb = a.reshape(-1, 3).mean(axis=0), b.reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(ma / mb - 1) < 0.03), (ma, mb)
    assert 0.9 < mb[2] / mb[0] < 1.6, mb
    # nothing in the scene is brighter than a white plane in the open under the same sun and sky
    sun = _unit(sky.direction)
    assert np.all(mb < _preetham_plane_prediction(sun, sky.turbidity, sky.scale, albedo=1.0)), mb


_LUX_SUN_PLANE = GREY_PLANE_SCN + """scene.lights.sun.type = sun
scene.lights.sun.dir = {dir}
scene.lights.sun.turbidity = {turbidity}
scene.lights.sun.gain = {gain} {gain} {gain}
"""


@pytest.mark.render
@pytest.mark.parametrize("sun, turbidity", [((0.166974, -0.59908, 0.783085), 2.2), ((0.7, 0.4, 0.35), 4.5)])
def test_luxcore_sun_is_the_preetham_sun_times_its_scale(sun, turbidity, tmp_path):
    """LuxCore's `sun` (slg/lights/sunlight.cpp) is LuxRender v1's Preetham
    sun with the spectrum's 683-weighted XYZ as its colour: rendered by
    pyluxcore on a grey plane, its brightness is the canonical Preetham sun
    irradiance times PREETHAM_NITS_PER_UNIT times gain (so a LuxCore reader
    gives `sun` model "preetham", scale = gain x PREETHAM_NITS_PER_UNIT).
    Measured (pyluxcore 2.11, 16 spp): -0.2% to +1.6% per channel, bluest
    channel highest (LuxCore's constrained XYZ -> RGB)."""
    gain = 1e-5
    (tmp_path / "s.scn").write_text(_LUX_SUN_PLANE.format(dir=" ".join(map(str, sun)), turbidity=turbidity, gain=gain))
    (tmp_path / "s.cfg").write_text("scene.file = s.scn\nfilm.width = 8\nfilm.height = 8\npath.maxdepth = 1\n")
    img = _luxcore_render_in_subprocess(tmp_path / "s.cfg", tmp_path, tmp_path / "lux.npy", spp=16, max_depth=1)
    got = img.reshape(-1, 3).mean(axis=0)
    s = _unit(sun)
    e = SKY.preetham_sun_irradiance(math.asin(s[2]), turbidity)
    predicted = 0.5 / math.pi * e * s[2] * gain * SKY.PREETHAM_NITS_PER_UNIT
    assert np.all(np.abs(got / predicted - 1) < 0.03), (got, predicted, got / predicted)


def test_bake_can_be_limited_to_the_sky_of_one_model():
    """What a LuxCore writer needs: its own `sun` is the Preetham sun, it has
    no Preetham sky, so only that sky is baked."""
    sun = tuple(_unit([0.2, 0.3, 0.9]))
    scene = Scene(lights=[L.SkyLight(direction=sun, model="preetham"), L.SunLight(direction=sun, model="preetham"),
                          L.SkyLight(direction=sun)])
    out = bake_sky_lights(scene, Diagnostics(), target="luxcore", models=("preetham",), kinds=(L.SkyLight,))
    assert [type(x).__name__ for x in out.lights] == ["EnvironmentLight", "SunLight", "SkyLight"]
    assert out.lights[2].model == "hosek-wilkie"


def test_pbrt_v4_writes_the_preetham_sky_as_an_equal_area_map(tmp_path):
    """pbrt-v4 (not installed here to render) gets the Preetham sky as a
    square equal-area map with the equirect bake's power, and the sun as a
    distant light of the Preetham sun's irradiance times the gain."""
    sun = tuple(_unit([0.4, -0.2, 0.7]))
    scene = Scene(lights=[L.SkyLight(direction=sun, turbidity=4.0, model="preetham", scale=0.7),
                          L.SunLight(direction=sun, turbidity=4.0, model="preetham", scale=0.7, size=3.0)])
    res = sceneport.write(scene, tmp_path / "out", "pbrt-v4")
    text = Path(res.main_file).read_text()
    exr = [f for f in res.files if f.endswith(".exr")]
    assert len(exr) == 1 and 'LightSource "infinite"' in text and 'LightSource "distant"' in text
    img = read_image(exr[0])
    assert img.shape[0] == img.shape[1]
    baked, _ = bake_sky_image(scene.lights[0])
    assert np.allclose(EM.env_power(img, "equal-area"), EM.env_power(baked, "equirect"), rtol=0.01)
    e = SKY.preetham_sun_irradiance(math.asin(sun[2]), 4.0)
    distant = next(x for x in bake_sky_lights(scene, Diagnostics()).lights if isinstance(x, L.DistantLight))
    assert np.allclose(distant.irradiance.as_tuple(), e) and distant.scale == 0.7


def test_preetham_sky_colour_is_luxrenders_daylight_spectrum_through_its_film():
    """LuxRender v1 (lights/sky.cpp ChromaticityToSpectrum) turns the sky's
    (x, y) into the CIE daylight spectrum S0 + M1 S1 + M2 S2, scales it to
    SPD::Y() = Y (683 x the 1 nm y-bar sum over 360..830) and its film
    integrates 683 x CIE over 380..720 nm (luxrays spectrumwavelengths).
    Integrated here on a 0.5 nm grid against the CIE tables, through
    XYZ -> linear sRGB, for skies of several turbidities: our baked
    radiance has that colour and luminance. Measured: within 3.2e-5
    relative (the tables' 1 nm vs 0.5 nm sampling); the direct xyY -> sRGB
    conversion used before differs by up to 0.14% per channel."""
    from sceneport.assets.spectra import XYZ_TO_SRGB, cie_xyz
    grid = np.arange(360.0, 830.01, 0.5)
    cmf = cie_xyz(grid)
    comps = np.stack([np.interp(grid, np.arange(300.0, 831.0, 10.0), c) for c in SKY._DAYLIGHT_S])
    film = (grid >= 380) & (grid <= 720)
    rng = np.random.default_rng(4)
    for turbidity in (2.0, 4.0, 8.0):
        sun = _unit([0.3, -0.4, 0.5])
        d = rng.normal(size=(50, 3))
        d[:, 2] = np.abs(d[:, 2])
        d /= np.linalg.norm(d, axis=1)[:, None]
        x, y, Y = SKY.preetham_sky_xyY(d, sun, turbidity).T
        den = 0.0241 + 0.2562 * x - 0.7341 * y
        m1, m2 = (-1.3515 - 1.7703 * x + 5.9114 * y) / den, (0.03 - 31.4424 * x + 30.0717 * y) / den
        spd = comps[0] + m1[:, None] * comps[1] + m2[:, None] * comps[2]  # (n, wavelengths)
        spd *= (Y / (683 * (spd @ cmf[:, 1]) * 0.5))[:, None]  # SPD::Y() = Y
        xyz = 683 * spd[:, film] @ cmf[film] * 0.5
        want = xyz @ XYZ_TO_SRGB.T / SKY.PREETHAM_NITS_PER_UNIT
        got = SKY.preetham_sky(d, sun, turbidity)
        assert np.allclose(got, want, rtol=3e-4), np.abs(got / want - 1).max()

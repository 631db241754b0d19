"""Sun and sky: the Hosek-Wilkie model against Mitsuba 3's own ``sunsky``, the
bake pass, the pbrt writers, and a render of the baked sky by rs_pbrt against
Mitsuba 3 rendering its ``sunsky`` on the same scene."""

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
from sceneport.scene.spectra import RGB

from conftest import CORPUS

try:  # OpenEXR before mitsuba: the other order aborts the process when pyluxcore loads later
    import OpenEXR  # noqa: F401
except ImportError:
    pass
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
                          L.SkyLight(model="preetham"),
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
    assert "unsupported" in codes  # preetham is not baked yet, and says so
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
@pytest.mark.parametrize("lights, bound", [("sky", 0.06), ("sky+sun", 0.08)])
def test_corpus_luxcore_sky2_scene_baked_for_rs_pbrt_renders_like_luxcore(lights, bound, tmp_path):
    """The corpus scene luxcore/sky__sky2 (a matte floor, a mirror object,
    sky2 + sun), read by the LuxCore reader, baked by the pbrt-v3 writer and
    rendered by rs_pbrt, against pyluxcore rendering the same LuxCore file:
    the same image mean per channel within `bound`. Measured (32x24, 256
    spp): sky only -3% to -4%; sky and sun +2.2%, -0.6%, -5.7% (R, G, B;
    LuxCore's sun is not the Hosek-Wilkie sun, see assets/sky.py).

    The reader gives sky2 its canonical units (scale = gain x
    LUXCORE_SKY2_SCALE), its below-horizon rule, and the film the .cfg's
    linear exposure. Set here: ``ground.enable`` 0 in the LuxCore file (the
    ground colour is not baked), and the sun baked as Hosek-Wilkie (the
    reader names LuxCore's sun "luxcore", which the bake does not do); the
    difference of the two suns is what `bound` allows. rs_pbrt runs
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
    for light in scene.lights:
        if isinstance(light, L.SunLight):
            assert light.model == "luxcore"
            light.model = "hosek-wilkie"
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
    assert np.all(np.abs(got / ref - 1) < bound), (got, ref, got / ref)


_LUX_PLANE = """scene.camera.lookat.orig = 0 0 5
scene.camera.lookat.target = 0 0 0
scene.camera.up = 0 1 0
scene.camera.fieldofview = 10
scene.materials.m.type = matte
scene.materials.m.kd = 0.5 0.5 0.5
scene.shapes.p.type = inlinedmesh
scene.shapes.p.vertices = -50 -50 0  50 -50 0  50 50 0  -50 50 0
scene.shapes.p.faces = 0 1 2  0 2 3
scene.objects.p.shape = p
scene.objects.p.material = m
scene.lights.sky.type = sky2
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

"""LuxCore writer: suns and skies of every model, in-memory environment maps,
and names from other formats that LuxCore's property syntax refuses.

Renders are tiny (8x8 or 24x18 px, few spp, a linear pipeline) and run in a
child process (`luxcore_process`): pyluxcore is never imported here.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.assets import sky as SKY
from sceneport.scene import lights as L
from sceneport.scene import media as V
from sceneport.scene.spectra import RGB
from test_luxcore_helpers import GREY_PLANE_SCN, require_pyluxcore

SUN = (0.3, 0.2, 0.9)

# a grey plane (kd 0.5) seen from straight above, lit by one light put in by the test
_PLANE_SCN = GREY_PLANE_SCN + """scene.lights.sun.type = sun
scene.lights.sun.dir = {dir}
scene.lights.sun.turbidity = 3
scene.lights.sun.gain = {gain} {gain} {gain}
"""


def _unit(v) -> np.ndarray:
    a = np.asarray(v, float)
    return a / np.linalg.norm(a)


def _plane_scene(tmp_path: Path, gain: float = 2e-5):
    (tmp_path / "p.scn").write_text(_PLANE_SCN.format(dir=" ".join(map(str, SUN)), gain=gain))
    (tmp_path / "p.cfg").write_text("scene.file = p.scn\nfilm.width = 8\nfilm.height = 8\npath.maxdepth = 1\n")
    return sceneport.read(tmp_path / "p.cfg")


def _diag_messages(result, code: str) -> list[str]:
    return [d.message for d in result.diagnostics if d.code == code and d.severity == "warning"]


def test_luxcore_sun_reads_as_the_preetham_sun_and_writes_back_its_gain(tmp_path):
    """LuxCore's sun is the Preetham sun (slg/lights/sunlight.cpp; measured in
    tests/test_sky.py): read as model "preetham" with scale = gain x
    PREETHAM_NITS_PER_UNIT, so that every target bakes it; written back as
    the same gain, with no approximation reported."""
    gain = 2e-5
    scene = _plane_scene(tmp_path, gain)
    (sun,) = [x for x in scene.lights if isinstance(x, L.SunLight)]
    assert sun.model == "preetham"
    assert sun.scale == pytest.approx(gain * SKY.PREETHAM_NITS_PER_UNIT, rel=1e-9)
    res = sceneport.write(scene, tmp_path / "out", "luxcore")
    scn = Path(res.main_file).with_suffix(".scn").read_text()
    (line,) = [ln for ln in scn.splitlines() if re.match(r"scene\.lights\.\w+\.gain =", ln)]
    assert [float(x) for x in line.split("=")[1].split()] == pytest.approx([gain] * 3, rel=1e-7)
    assert not [m for m in _diag_messages(res, "approximated") if "sun" in m]


@pytest.mark.render
@pytest.mark.parametrize("model", ["preetham", "hosek-wilkie"])
def test_sun_of_either_model_lights_luxcore_with_its_own_irradiance(model, tmp_path):
    """A canonical sun of each model written for LuxCore lights a grey plane
    with the model's irradiance x scale: pixel = 0.5/pi x E x cos. The
    Hosek-Wilkie sun (Mitsuba 3) has no LuxCore equivalent: it becomes
    LuxCore's Preetham sun with a per-channel gain of the same irradiance,
    reported `approximated`. Measured (8x8 px, 16 spp): LuxCore / model
    0.999, 1.007, 1.013 (R, G, B) for both models."""
    lux = require_pyluxcore()
    scene = _plane_scene(tmp_path)
    (sun,) = [x for x in scene.lights if isinstance(x, L.SunLight)]
    sun.model, sun.scale = model, (0.02 if model == "hosek-wilkie" else sun.scale)
    res = sceneport.write(scene, tmp_path / "out", "luxcore")
    approximated = [m for m in _diag_messages(res, "approximated") if "sun" in m]
    assert bool(approximated) == (model == "hosek-wilkie"), approximated
    got = lux.render(res.main_file, spp=16, max_depth=1)
    assert got.warnings() == []
    s = _unit(SUN)
    elevation = math.asin(s[2])
    e = (SKY.preetham_sun_irradiance(elevation, 3.0) if model == "preetham"
         else SKY.hosek_wilkie_sun_irradiance(elevation, 3.0)) * sun.scale
    predicted = 0.5 / math.pi * e * s[2]
    mean = got.image.reshape(-1, 3).mean(axis=0)
    print(f"{model} sun: LuxCore / model {mean / predicted}")
    assert np.all(np.abs(mean / predicted - 1) < 0.03), (mean, predicted)


def _hemisphere_irradiance(radiance_of, n: int = 256) -> np.ndarray:
    """Irradiance on an upward plane: the midpoint rule over (theta, phi)."""
    theta = (np.arange(n // 2) + 0.5) / (n // 2) * (math.pi / 2)
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * math.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    w = (np.cos(t) * np.sin(t))[..., None] * (math.pi / 2 / (n // 2)) * (2 * math.pi / (2 * n))
    return (radiance_of(d) * w).sum(axis=(0, 1))


@pytest.mark.render
def test_preetham_sky_is_baked_into_an_infinite_light_luxcore_renders_alike(tmp_path):
    """pyluxcore 2.11 has no Preetham sky (only sky2 and sun): the writer
    bakes it (passes/sky.py) into an `infinite` light of an EXR written in
    the output folder, gamma 1. Rendered on a grey plane, the pixel is 0.5/pi
    times the model's irradiance integrated over the hemisphere. Measured
    (8x8 px, 64 spp, 512-px bake): 1.0004, 1.0009, 1.0011 (R, G, B)."""
    lux = require_pyluxcore()
    scene = _plane_scene(tmp_path)
    s = tuple(_unit(SUN))
    scene.lights = [L.SkyLight(name="sky", direction=s, turbidity=3.0, model="preetham", scale=2.0)]
    res = sceneport.write(scene, tmp_path / "out", "luxcore")
    scn = Path(res.main_file).with_suffix(".scn").read_text()
    assert re.search(r'scene\.lights\.sky\.type = "infinite"', scn), scn
    assert "scene.lights.sky.gamma = 1" in scn
    (exr,) = [f for f in res.files if f.endswith(".exr")]
    assert Path(exr).resolve().is_relative_to(Path(res.main_file).parent.resolve())
    got = lux.render(res.main_file, spp=64, max_depth=1)
    assert got.warnings() == []
    e = _hemisphere_irradiance(lambda d: SKY.preetham_sky(d, np.asarray(s), 3.0)) * 2.0
    predicted = 0.5 / math.pi * e
    mean = got.image.reshape(-1, 3).mean(axis=0)
    print(f"Preetham sky: LuxCore / model {mean / predicted}")
    assert np.all(np.abs(mean / predicted - 1) < 0.03), (mean, predicted)


# Names LuxCore's property syntax refuses ('.' splits a property key: "Syntax
# error in texture name: diffusescreen--Kt.value" from the LuxRender corpus
# scene mattetranslucenttest), one that looks like a number, and two that
# become the same once made safe.
_ODD_NAMES_PBRT = """LookAt 0 0 6  0 0 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "rgb" "integer xresolution" [ 24 ] "integer yresolution" [ 18 ] "string filename" "n.exr"
Sampler "independent" "integer pixelsamples" [ 4 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Texture "diffusescreen--Kt.value" "spectrum" "checkerboard" "float uscale" [ 8 ] "float vscale" [ 8 ]
    "rgb tex1" [ 0.9 0.05 0.05 ] "rgb tex2" [ 0.05 0.05 0.9 ]
Texture "0.25" "spectrum" "constant" "rgb value" [ 0.05 0.9 0.05 ]
MakeNamedMaterial "floor.mat" "string type" "diffuse" "texture reflectance" "diffusescreen--Kt.value"
MakeNamedMaterial "floor_mat" "string type" "diffuse" "texture reflectance" "0.25"
NamedMaterial "floor.mat"
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ -5 -5 0 0 -5 0 0 5 0 -5 5 0 ]
  "point2 uv" [ 0 0 1 0 1 1 0 1 ]
NamedMaterial "floor_mat"
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ 0 -5 0 5 -5 0 5 5 0 0 5 0 ]
"""


def _odd_scene(tmp_path: Path):
    (tmp_path / "n.pbrt").write_text(_ODD_NAMES_PBRT)
    scene = sceneport.read(tmp_path / "n.pbrt")
    scene.lights[0].name = "key.light #1"
    for shape, name in zip(scene.shapes, ("left.half", "left half")):  # the same once made safe
        shape.name = name
    # a clear medium around the camera (it must not change the picture)
    scene.media["air.thin"] = V.HomogeneousMedium(sigma_a=RGB(1e-4, 1e-4, 1e-4), sigma_s=0.0)
    scene.options.camera.medium = "air.thin"
    return scene


def test_odd_names_are_made_safe_unique_and_stable(tmp_path):
    """Every name written (textures, materials, objects, lights, volumes) is letters,
    digits, '_' and '-', distinct names stay distinct,
    every reference points at a defined name, renames are reported, and
    writing twice gives the same files."""
    texts = []
    for n in range(2):
        res = sceneport.write(_odd_scene(tmp_path), tmp_path / f"out{n}", "luxcore")
        texts.append(Path(res.main_file).with_suffix(".scn").read_text())
    assert texts[0] == texts[1]
    scn = texts[0]
    defined: dict[str, set[str]] = {}
    for kind, name in re.findall(r"^scene\.(\w+)\.([^.\s=]+)\.", scn, re.M):
        assert re.fullmatch(r"[A-Za-z0-9_-]+", name), name
        defined.setdefault(kind, set()).add(name)
    assert len(defined["materials"]) == 2 and len(defined["textures"]) == 2 and len(defined["objects"]) == 2
    assert len(defined["volumes"]) == 1 and len(defined["lights"]) == 1
    assert f'scene.camera.volume = "{next(iter(defined["volumes"]))}"' in scn
    for ref in re.findall(r"\.material = \"([^\"]+)\"", scn):
        assert ref in defined["materials"], ref
    for ref in re.findall(r"^scene\.materials\.\w+\.kd = (\S+)$", scn, re.M):
        assert ref in defined["textures"], ref
    assert any("floor.mat" in d.message for d in res.diagnostics if d.code == "approximated")


@pytest.mark.render
def test_odd_names_render_with_the_right_textures(tmp_path):
    """LuxCore loads it without a warning, and each half shows its own
    texture: x < 0 the red/blue checkerboard named "diffusescreen--Kt.value",
    x > 0 the green texture named "0.25" (not a grey 0.25 constant, not the
    other material). pbrt's camera (kept by the conversion) shows +x on the
    image's left when looking down -z with +y up."""
    lux = require_pyluxcore()
    res = sceneport.write(_odd_scene(tmp_path), tmp_path / "out", "luxcore")
    got = lux.render(res.main_file, spp=4)
    assert got.warnings() == []
    img = got.image
    half = img.shape[1] // 2
    green, checks = img[:, : half - 2].reshape(-1, 3).mean(0), img[:, half + 2:].reshape(-1, 3).mean(0)
    print("x > 0", green, "x < 0", checks)
    assert green[1] > 4 * green[0] and green[1] > 4 * green[2]
    assert checks[0] > 4 * checks[1] and checks[2] > 4 * checks[1]


def test_baked_sky_output_is_deterministic(tmp_path):
    """The same scene written twice: the same files, byte for byte (the baked EXR too)."""
    blobs = []
    for n in range(2):
        scene = _plane_scene(tmp_path)
        scene.lights.append(L.SkyLight(name="sky", direction=tuple(_unit(SUN)), turbidity=3.0, model="preetham"))
        res = sceneport.write(scene, tmp_path / f"out{n}", "luxcore")
        blobs.append(sorted((Path(f).name, Path(f).read_bytes()) for f in res.files))
    assert any(name.endswith(".exr") for name, _ in blobs[0])
    assert blobs[0] == blobs[1]

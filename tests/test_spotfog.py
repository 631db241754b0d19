"""A spot light in fog, settled against the single-scattering integral.

The scene: a camera inside a homogeneous medium (pbrt's `MediumInterface ""
"fog"` before `Camera`, as in pbrt-v3's spotfog), a quartic spot light in the
same medium whose beam crosses the view, nothing else. With one scattering
event (pbrt volpath maxdepth 1), each camera ray carries

    L = int_0^inf T(t) sigma_s p I f(theta) / r^2 T(r) dt,  T(s) = exp(-sigma_t s),

p = 1/(4 pi) (isotropic), r the distance from the scattering point to the
light, f the falloff (pbrt-v3 src/lights/spot.cpp), computed here with numpy
and averaged over each pixel (box filter).

Measured (16x16 pixels): Mitsuba 3 volpath 0.998-1.002x (1024 spp), rs_pbrt
volpath 0.999x (4096 spp, made exact by `_for_rs_pbrt`), LuxCore PATHCPU
1.02x (2048 spp), which is its definition: LuxCore's spot emits I f /
cos(theta) (slg/lights/spotlight.cpp), against which it is 1.004x. Before
the LuxCore writer turned `scene.camera.autovolume.enable` off, LuxCore
ignored the camera volume (slg/scene/parsecamera.cpp) and rendered this
scene black.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.passes.spot_profile import falloff

LIGHT_FROM, LIGHT_TO = (0.6, 0.2, -0.5), (0.3, 0.1, 5.0)
I, CONE, DELTA = 200.0, 20.0, 8.0
SIGMA_A, SIGMA_S = 0.05, 0.2
N, FOV = 16, 40.0

SPOT_IN_FOG = f"""MakeNamedMedium "fog" "string type" "homogeneous"
    "rgb sigma_a" [{SIGMA_A} {SIGMA_A} {SIGMA_A}] "rgb sigma_s" [{SIGMA_S} {SIGMA_S} {SIGMA_S}]
MediumInterface "" "fog"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [{FOV}]
Film "image" "integer xresolution" [{N}] "integer yresolution" [{N}] "string filename" "fog.exr"
PixelFilter "box" "float xwidth" [0.5] "float ywidth" [0.5]
Sampler "random" "integer pixelsamples" [{{spp}}]
Integrator "volpath" "integer maxdepth" [1]
WorldBegin
LightSource "spot" "point from" [{' '.join(map(str, LIGHT_FROM))}] "point to" [{' '.join(map(str, LIGHT_TO))}]
    "rgb I" [{I} {I} {I}] "float coneangle" [{CONE}] "float conedeltaangle" [{DELTA}]
WorldEnd
"""


def single_scattering(luxcore_spot: bool = False, supersample: int = 3, t_max: float = 20.0,
                      steps: int = 2000) -> np.ndarray:
    """The integral above at each pixel (N x N, row 0 the top of the image).
    `luxcore_spot`: LuxCore's spot, I f / cos(theta)."""
    sigma_t = SIGMA_A + SIGMA_S
    light = np.asarray(LIGHT_FROM)
    axis = np.asarray(LIGHT_TO) - light
    axis /= np.linalg.norm(axis)
    tan_half = math.tan(math.radians(FOV) / 2)
    c = ((np.arange(N * supersample) + 0.5) / (N * supersample) * 2 - 1) * tan_half
    x, y = np.meshgrid(c, -c)  # pbrt's camera: +x image right, +y image up
    dirs = np.stack([x, y, np.ones_like(x)], -1)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    dt = t_max / steps
    t = (np.arange(steps) + 0.5) * dt
    out = np.empty(x.shape)
    for row in range(x.shape[0]):
        to_point = dirs[row][:, None, :] * t[None, :, None] - light
        r = np.linalg.norm(to_point, axis=-1)
        cos = (to_point @ axis) / r
        f = falloff("quartic", cos, CONE, DELTA)
        if luxcore_spot:
            f = f / np.maximum(cos, 1e-9)
        inscatter = SIGMA_S / (4 * math.pi) * I * f / r ** 2 * np.exp(-sigma_t * r)
        out[row] = (np.exp(-sigma_t * t)[None] * inscatter).sum(-1) * dt
    return out.reshape(N, supersample, N, supersample).mean((1, 3))


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return single_scattering()


def _scene(tmp_path: Path, spp: int):
    (tmp_path / "fog.pbrt").write_text(SPOT_IN_FOG.format(spp=spp))
    return sceneport.read(str(tmp_path / "fog.pbrt"))


def test_mitsuba_single_scattering_matches_the_integral(reference, tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    out = sceneport.write(_scene(tmp_path, 1024), tmp_path / "m3", "mitsuba-3")
    img = np.asarray(render_mitsuba(out.main_file, None, 1024, seed=1).image, np.float64)[..., 0]
    ratio = img.mean() / reference.mean()
    print(f"Mitsuba 3 / integral: {ratio:.4f}, per pixel {np.abs(img - reference).mean() / reference.mean():.3f}")
    assert abs(ratio - 1) < 0.02


def _for_rs_pbrt(text: str, medium: str, at=(0.0, 0.0, 0.0)) -> str:
    """`text` made exact for rs_pbrt 0.9.12 when the camera sits in the
    unbounded `medium` at world point `at`. Two interface spheres (Material
    "", so rays pass through):
    - radius 1e-3 around the camera, inside vacuum, outside `medium`: rs_pbrt
      starts camera rays in vacuum (its make_camera uses
      MediumInterface::default); the sphere moves them into the camera's
      medium 1e-3 from the lens;
    - radius 200, `medium` on both sides: rs_pbrt's volpath ends a path after
      a medium scattering on any ray that hits no surface (src/integrators/
      volpath.rs: the no-intersection branch breaks unconditionally; pbrt-v3
      volpath.cpp continues), so in an open scene it loses most multiple
      scattering (single scattering in fog: depth 8 gave exactly the depth 1
      image). With the sphere every ray hits something; beyond it the fog
      lets through exp(-200 sigma_t) of the light.
    A test-harness adaptation for rs_pbrt, not a conversion."""
    shift = f"Translate {at[0]} {at[1]} {at[2]}\n"
    spheres = (f'AttributeBegin\nMediumInterface "" "{medium}"\nMaterial ""\n{shift}'
               'Shape "sphere" "float radius" [0.001]\nAttributeEnd\n'
               f'AttributeBegin\nMediumInterface "{medium}" "{medium}"\nMaterial ""\n{shift}'
               'Shape "sphere" "float radius" [200]\nAttributeEnd')
    return re.sub(r"^WorldBegin\s*$", "WorldBegin\n" + spheres, text, count=1, flags=re.M)


def test_rs_pbrt_single_scattering_matches_the_integral(reference, tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    (tmp_path / "fog.pbrt").write_text(_for_rs_pbrt(SPOT_IN_FOG.format(spp=4096), "fog"))
    img = render_rs_pbrt(tmp_path / "fog.pbrt", tmp_path / "rs", integrator="volpath")[..., 0].astype(np.float64)
    ratio = img.mean() / reference.mean()
    print(f"rs_pbrt / integral: {ratio:.4f}, per pixel {np.abs(img - reference).mean() / reference.mean():.3f}")
    assert abs(ratio - 1) < 0.02  # 8-bit sRGB output


def test_mitsuba_and_rs_pbrt_agree_on_multiple_scattering(tmp_path):
    """The same fog with pbrt's maxdepth 8: no integral here, the two
    renderers against each other (rs_pbrt through `_for_rs_pbrt`). Measured
    (16x16): Mitsuba 4096 spp / rs_pbrt 4096 spp 0.998, both 1.43x the single
    scattering; rs_pbrt without the enclosing sphere rendered exactly its
    single-scattering image."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    text = SPOT_IN_FOG.format(spp=2048).replace('"integer maxdepth" [1]', '"integer maxdepth" [8]')
    (tmp_path / "fog.pbrt").write_text(text)
    (tmp_path / "rs.pbrt").write_text(_for_rs_pbrt(text, "fog"))
    ref = render_rs_pbrt(tmp_path / "rs.pbrt", tmp_path / "rs", integrator="volpath").astype(np.float64)
    out = sceneport.convert(str(tmp_path / "fog.pbrt"), str(tmp_path / "m3"), "mitsuba-3")
    img = np.clip(render_mitsuba(out.main_file, None, 4096, seed=1).image, 0, 1).astype(np.float64)
    ratio = img.mean() / ref.mean()
    print(f"maxdepth 8: Mitsuba / rs_pbrt {ratio:.4f}; / single scattering {img[..., 0].mean() / single_scattering().mean():.3f}")
    assert abs(ratio - 1) < 0.03


def test_luxcore_single_scattering_matches_its_spot(tmp_path):
    from test_luxcore_helpers import require_pyluxcore
    lux = require_pyluxcore()
    out = sceneport.write(_scene(tmp_path, 2048), tmp_path / "lux", "luxcore")
    assert [d for d in out.diagnostics if "falloff / cos(theta)" in d.message]
    text = Path(out.main_file).with_suffix(".scn").read_text()
    assert 'scene.camera.autovolume.enable = 0' in text and 'scene.camera.volume = "fog"' in text
    img = lux.render(out.main_file, spp=2048).image[..., 0].astype(np.float64)
    # LuxCore's image sits one pixel lower (FORMAT-FACTS): row i + 1 is pbrt's row i
    img = img[1:]
    own, pbrt = single_scattering(luxcore_spot=True)[:-1], single_scattering()[:-1]
    ratio, ratio_pbrt = img.mean() / own.mean(), img.mean() / pbrt.mean()
    print(f"LuxCore / integral of its own spot: {ratio:.4f}; / pbrt's: {ratio_pbrt:.4f}; per pixel "
          f"{np.abs(img - own).mean() / own.mean():.3f}")
    assert abs(ratio - 1) < 0.02


# ---------------------------------------------------------------- pbrt-v3's spotfog

SPOTFOG = "pbrt-v3-scenes/spotfog"


def _spotfog_rows():
    from conftest import corpus_params
    rows = [p for p in corpus_params("pbrt-v3") if p.values[0] is None or p.values[0]["path"] == SPOTFOG]
    return rows or [pytest.param(None, marks=pytest.mark.skip(reason=f"{SPOTFOG} not in the corpus"))]


@pytest.mark.parametrize("maxdepth", [1, 8])
@pytest.mark.parametrize("row", _spotfog_rows())
def test_spotfog_in_mitsuba_matches_rs_pbrt_with_its_camera_in_the_fog(row, maxdepth, tmp_path):
    """spotfog converted to Mitsuba 3 against rs_pbrt's volpath (its bdpt is
    biased in media, FORMAT-FACTS) on the source made exact for rs_pbrt
    (`_for_rs_pbrt`; Rotate 5 before Camera and Translate after WorldBegin
    leave the camera at the world origin): the same scene, 32 px, 64 spp.
    maxdepth 1 is single scattering, which the integral above settles for all
    three renderers; 8 is the scene's own. Measured (35 px, 1024 spp, clamped
    means): maxdepth 1 Mitsuba 1.006x rs_pbrt (mean abs diff 0.008), 8:
    1.007x (0.014). Before: 2.7x (rs_pbrt's camera rays in vacuum), then
    1.04-1.08x (rs_pbrt's volpath dropping multiple scattering on rays that
    hit nothing), and Mitsuba's linear ramp for the quartic spot."""
    from renderers import mean_abs_diff, render_rs_pbrt, require_rs_pbrt
    from sceneport.verify.rs_pbrt import set_film_and_sampler
    require_rs_pbrt()
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    from conftest import entry_path
    spp = 64
    text = set_film_and_sampler(entry_path(row).read_text(), 32, spp, "random")
    text, n = re.subn(r'Integrator "bdpt" "integer maxdepth" \[?\s*8\s*\]?',
                      f'Integrator "volpath" "integer maxdepth" [{maxdepth}]', text)
    assert n == 1
    (tmp_path / "spotfog.pbrt").write_text(text)
    (tmp_path / "rs.pbrt").write_text(_for_rs_pbrt(text, "vol"))
    ref = render_rs_pbrt(tmp_path / "rs.pbrt", tmp_path / "rs").astype(np.float64)
    out = sceneport.convert(str(tmp_path / "spotfog.pbrt"), str(tmp_path / "m3"), "mitsuba-3")
    assert not [d for d in out.diagnostics if "falloff" in d.message and d.code == "approximated"]
    # rs_pbrt's PNG is clamped to 1: so is Mitsuba's image here
    img = np.clip(render_mitsuba(out.main_file, None, spp, seed=1).image, 0, 1).astype(np.float64)
    img2 = np.clip(render_mitsuba(out.main_file, None, spp, seed=2).image, 0, 1).astype(np.float64)
    floor, mean_noise = mean_abs_diff(img, img2), abs(img.mean() / img2.mean() - 1)
    err, ratio = mean_abs_diff(img, ref), img.mean() / ref.mean()
    print(f"spotfog maxdepth {maxdepth}: Mitsuba / rs_pbrt {ratio:.4f} (seed to seed {mean_noise:.4f}), "
          f"mean abs diff {err:.4f}, noise {floor:.4f} ({err / floor:.2f}x)")
    assert err <= 2 * floor + 2e-3
    # the means: within 3x their own seed-to-seed change, plus 2% (rs_pbrt's sampler and 8 bits)
    assert abs(ratio - 1) < 3 * mean_noise + 0.02

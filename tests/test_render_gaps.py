"""Motion blur and the fog of pbrt-v3's spotfog: what each renderer does with them.

A sphere of radius 0.25 moves from x = -1 to x = +1 during the shutter,
seen by an orthographic camera 4 units wide on 64 pixels (16 px per unit)
and lit head-on by a distant light over a black background. Its time
average is a smear from x = -1.25 to +1.25 (40 px), uniform in the middle,
holding the same light as the sphere at rest. LuxCore renders motion blur
(the writer's `scene.objects.NAME.motion.N.*`); Mitsuba 3 has none, so the
writer puts the shape at its mid-shutter transform. rs_pbrt cannot be the
reference here: its moving shapes are invisible to camera rays
(docs/rs_pbrt-notes.md).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.passes.motion import interpolate_transform, mid_shutter_fraction

pytestmark = pytest.mark.render

PX_PER_UNIT = 16
MOVING_SPHERE = """LookAt 0 0 -10  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [-2 2 -1 1]
Film "image" "integer xresolution" [64] "integer yresolution" [32]
Sampler "random" "integer pixelsamples" [64]
PixelFilter "box" "float xwidth" [0.5] "float ywidth" [0.5]
Integrator "path" "integer maxdepth" [1]
WorldBegin
LightSource "distant" "point from" [0 0 -10] "point to" [0 0 0] "rgb L" [3 3 3]
AttributeBegin
ActiveTransform StartTime
Translate -1 0 0
ActiveTransform EndTime
Translate 1 0 0
ActiveTransform All
Material "matte" "rgb Kd" [1 1 1]
Shape "sphere" "float radius" [0.25]
AttributeEnd
WorldEnd
"""


def _rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def _translate(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


# ---------------------------------------------------------------- interpolation

def test_interpolated_rotation_stays_rigid_and_takes_half_the_angle():
    # pbrt-v3's anim-bluespheres: Rotate 20 about z between the keys, after a translation
    start = _translate(1.25, 0, 0) @ _rot_z(0)
    end = _translate(1.25, 0, 0) @ _rot_z(20)
    mid = interpolate_transform(start, end, 0.5)
    np.testing.assert_allclose(mid, _translate(1.25, 0, 0) @ _rot_z(10), atol=1e-12)
    # a linear blend of the matrices would shrink the object (cos 10 deg)
    assert abs(np.linalg.det(mid[:3, :3]) - 1.0) < 1e-12


def test_interpolation_keeps_scale_and_moves_the_centre_linearly():
    start = _translate(-1, 0, 0) @ np.diag([2.0, 2.0, 2.0, 1.0])
    end = _translate(1, 2, 0) @ _rot_z(90) @ np.diag([4.0, 4.0, 4.0, 1.0])
    q = interpolate_transform(start, end, 0.25)
    np.testing.assert_allclose(q[:3, 3], (-0.5, 0.5, 0.0), atol=1e-12)
    np.testing.assert_allclose(q, _translate(-0.5, 0.5, 0) @ _rot_z(22.5) @ np.diag([2.5, 2.5, 2.5, 1.0]),
                               atol=1e-12)


def test_mid_shutter_falls_between_the_transform_times():
    assert mid_shutter_fraction((0.0, 1.0), (0.0, 1.0)) == 0.5
    assert mid_shutter_fraction((0.0, 0.5), (0.0, 1.0)) == 0.25
    assert mid_shutter_fraction((0.0, 4.0), (0.0, 1.0)) == 1.0  # pbrt clamps to the last key


# ---------------------------------------------------------------- renders

def _scene(tmp_path: Path, moving: bool = True):
    src = tmp_path / "moving.pbrt"
    text = MOVING_SPHERE if moving else MOVING_SPHERE.replace("Translate 1 0 0", "Translate -1 0 0")
    src.write_text(text)
    return sceneport.read(src)


def _columns(img: np.ndarray) -> np.ndarray:
    """Light per image column (the sphere's motion is along x)."""
    return np.asarray(img, np.float64)[..., :3].mean(-1).sum(0)


def _extent(cols: np.ndarray, frac: float = 0.05) -> int:
    """Columns holding more than `frac` of the brightest column."""
    return int((cols > frac * cols.max()).sum())


def _luxcore(scene, workdir: Path, spp: int = 64, seed: int = 1) -> np.ndarray:
    from test_luxcore_helpers import require_pyluxcore
    lux = require_pyluxcore()
    out = sceneport.write(scene, workdir, "luxcore", force=True)
    return np.asarray(lux.render(out.main_file, spp=spp, seed=seed).image, np.float64)


def test_luxcore_blurs_a_moving_sphere_over_its_path(tmp_path):
    moving = _luxcore(_scene(tmp_path), tmp_path / "moving")
    still = _luxcore(_scene(tmp_path, moving=False), tmp_path / "still")
    cm, cs = _columns(moving), _columns(still)
    print(f"extent moving {_extent(cm)} px, still {_extent(cs)} px; light moving/still {cm.sum() / cs.sum():.3f}")
    # smear: 2 units of travel plus the diameter; at rest, the diameter only
    assert abs(_extent(cm) - 2.5 * PX_PER_UNIT) <= 2
    assert abs(_extent(cs) - 0.5 * PX_PER_UNIT) <= 2
    # motion spreads the light, it does not add or lose any
    assert abs(cm.sum() / cs.sum() - 1.0) < 0.03
    # uniform in time: every column of the middle (|x| < 0.75) is covered as long
    mid = cm[64 // 2 - 12:64 // 2 + 12]
    print(f"middle columns: std/mean {mid.std() / mid.mean():.3f}")
    assert mid.std() / mid.mean() < 0.1


def test_mitsuba_writes_a_moving_shape_at_mid_shutter(tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    scene = _scene(tmp_path)
    out = sceneport.write(scene, tmp_path / "m3", "mitsuba-3", force=True)
    assert any(d.code == "approximated" and "mid-shutter" in d.message for d in out.diagnostics), \
        "the lost motion must be reported"
    mid = render_mitsuba(out.main_file, None, 16, seed=1).image
    start_scene = copy.deepcopy(scene)
    for s in start_scene.shapes:
        s.transform_end = None
    start = render_mitsuba(sceneport.write(start_scene, tmp_path / "m3start", "mitsuba-3", force=True).main_file,
                           None, 16, seed=1).image
    cols = _columns(mid)
    centre = float((cols * np.arange(cols.size)).sum() / cols.sum()) + 0.5
    print(f"Mitsuba sphere centre at pixel {centre:.2f} (image centre 32)")
    assert abs(centre - 32) < 0.5  # x = 0, half-way along the path, not at the start (pixel 16 or 48)
    try:
        blurred = _luxcore(scene, tmp_path / "lux")
    except pytest.skip.Exception:
        return
    err_mid = float(np.abs(_columns(blurred) - cols).mean())
    err_start = float(np.abs(_columns(blurred) - _columns(start)).mean())
    print(f"column profile vs LuxCore's blur: mid-shutter {err_mid:.3f}, start {err_start:.3f}")
    assert err_mid < err_start


# ---------------------------------------------------------------- a camera inside a medium (spotfog)

# The camera sits in an absorbing medium (sigma_a 0.5, no scattering) and
# sees an emitting quad (L 0.5) 2 units ahead, facing it: every camera ray
# carries L exp(-sigma_a d), d = 2 / cos(angle to the axis). This is what
# pbrt-v3's spotfog does to the spot beam (`MediumInterface "" "vol"` before
# `Camera`), checked here with an analytic answer instead of a renderer.
CAMERA_IN_MEDIUM = """MakeNamedMedium "fog" "string type" "homogeneous"
    "rgb sigma_a" [0.5 0.5 0.5] "rgb sigma_s" [0 0 0]
MediumInterface "" "fog"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [20]
Film "image" "integer xresolution" [16] "integer yresolution" [16]
Sampler "random" "integer pixelsamples" [16]
PixelFilter "box" "float xwidth" [0.5] "float ywidth" [0.5]
Integrator "volpath" "integer maxdepth" [1]
WorldBegin
AttributeBegin
AreaLightSource "diffuse" "rgb L" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 2 1 0 3 2] "point P" [-5 -5 2  5 -5 2  5 5 2  -5 5 2]
AttributeEnd
WorldEnd
"""


def _attenuated(n: int = 16, fov: float = 20.0) -> np.ndarray:
    """L exp(-sigma_a d) at each pixel centre of the n x n image."""
    t = math.tan(math.radians(fov) / 2)
    c = (np.arange(n) + 0.5) / n * 2 - 1
    x, y = np.meshgrid(c * t, c * t)
    return 0.5 * np.exp(-0.5 * 2.0 * np.sqrt(1 + x * x + y * y))


def _camera_in_medium(tmp_path: Path):
    src = tmp_path / "camera_in_medium.pbrt"
    src.write_text(CAMERA_IN_MEDIUM)
    return sceneport.read(src)


def test_mitsuba_attenuates_camera_rays_in_the_camera_medium(tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    out = sceneport.write(_camera_in_medium(tmp_path), tmp_path / "m3", "mitsuba-3", force=True)
    img = np.asarray(render_mitsuba(out.main_file, None, 16, seed=1).image, np.float64)[..., :3].mean(-1)
    ratio = float(img.mean() / _attenuated().mean())
    print(f"Mitsuba 3 / analytic: {ratio:.4f}")
    assert abs(ratio - 1) < 0.02


def test_luxcore_attenuates_camera_rays_in_the_camera_medium(tmp_path):
    img = _luxcore(_camera_in_medium(tmp_path), tmp_path / "lux", spp=16)[..., :3].mean(-1)
    ratio = float(img.mean() / _attenuated().mean())
    print(f"LuxCore / analytic: {ratio:.4f}")
    assert abs(ratio - 1) < 0.02


@pytest.mark.xfail(strict=True, reason="rs_pbrt 0.9.12 starts camera rays in vacuum (make_camera uses "
                                       "MediumInterface::default(), docs/rs_pbrt-notes.md): measured 2.76x "
                                       "the analytic value, exp(+1), no attenuation at all")
def test_rs_pbrt_attenuates_camera_rays_in_the_camera_medium(tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    out = sceneport.write(_camera_in_medium(tmp_path), tmp_path / "rs", "pbrt-v3", force=True, renderer="rs_pbrt")
    img = render_rs_pbrt(Path(out.main_file), tmp_path / "rs")[..., :3].mean(-1)
    ratio = float(img.mean() / _attenuated().mean())
    print(f"rs_pbrt volpath / analytic: {ratio:.4f}")
    assert abs(ratio - 1) < 0.03  # 8-bit sRGB output: 1/255 steps near 0.18


def test_mitsuba_writes_a_moving_instance_at_mid_shutter(tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    text = MOVING_SPHERE.replace('Material "matte" "rgb Kd" [1 1 1]\nShape "sphere" "float radius" [0.25]\n',
                                 'ObjectInstance "ball"\n')
    text = text.replace("WorldBegin\n", 'WorldBegin\nObjectBegin "ball"\nMaterial "matte" "rgb Kd" [1 1 1]\n'
                                        'Shape "sphere" "float radius" [0.25]\nObjectEnd\n')
    src = tmp_path / "instance.pbrt"
    src.write_text(text)
    scene = sceneport.read(src)
    assert scene.instances and scene.instances[0].transform_end is not None
    out = sceneport.write(scene, tmp_path / "m3", "mitsuba-3", force=True)
    assert any(d.code == "approximated" and "mid-shutter" in d.message for d in out.diagnostics)
    cols = _columns(render_mitsuba(out.main_file, None, 16, seed=1).image)
    centre = float((cols * np.arange(cols.size)).sum() / cols.sum()) + 0.5
    assert abs(centre - 32) < 0.5, centre


def test_luxcore_motion_reads_back(tmp_path):
    """slg/scene/parseobjects.cpp motion.N.time/transformation: written by
    the LuxCore writer, read back as the shape's start and end transforms."""
    import sceneport
    from sceneport.scene import shapes as S
    start, end = np.eye(4), np.eye(4)
    end[:3, 3] = (2.0, 0.0, 0.0)
    (tmp_path / "s.pbrt").write_text(
        'LookAt 0 0 5 0 0 0 0 1 0\nCamera "perspective"\nFilm "rgb" "integer xresolution" 8 "integer yresolution" 8\n'
        'WorldBegin\nActiveTransform EndTime\nTranslate 2 0 0\nActiveTransform All\n'
        'Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0] "integer indices" [0 1 2]\n')
    scene = sceneport.read(str(tmp_path / "s.pbrt"))
    out = sceneport.write(scene, tmp_path / "lux", "luxcore")
    back = sceneport.read(out.main_file)
    (shape,) = [s for s in back.shapes if isinstance(s, S.TriangleMesh)]
    assert shape.transform_end is not None
    np.testing.assert_allclose(shape.transform, start, atol=1e-9)
    np.testing.assert_allclose(shape.transform_end, end, atol=1e-9)
    assert not [d for d in back.diagnostics if d.code == "unused-parameter"]


def test_luxcore_objects_moving_over_other_times_are_reported(tmp_path):
    """The model has one pair of transform times: a second object moving over
    other times is read over the first one's, and the reader says so."""
    import sceneport
    move = "1 0 0 0 0 1 0 0 0 0 1 0 {x} 0 0 1"
    lines = ['scene.camera.lookat.orig = 0 0 5', 'scene.camera.lookat.target = 0 0 0', 'scene.camera.up = 0 1 0',
             'scene.materials.m.type = matte',
             'scene.shapes.t.type = inlinedmesh', 'scene.shapes.t.vertices = 0 0 0 1 0 0 0 1 0',
             'scene.shapes.t.faces = 0 1 2']
    for name, (t0, t1) in (("a", (0, 1)), ("b", (0, 0.5))):
        lines += [f"scene.objects.{name}.shape = t", f"scene.objects.{name}.material = m",
                  f"scene.objects.{name}.motion.0.time = {t0}",
                  f"scene.objects.{name}.motion.0.transformation = {move.format(x=0)}",
                  f"scene.objects.{name}.motion.1.time = {t1}",
                  f"scene.objects.{name}.motion.1.transformation = {move.format(x=2)}"]
    (tmp_path / "s.scn").write_text("\n".join(lines) + "\n")
    (tmp_path / "s.cfg").write_text('scene.file = "s.scn"\nfilm.width = 8\nfilm.height = 8\n')
    scene = sceneport.read(str(tmp_path / "s.cfg"))
    assert scene.options.transform_times == (0.0, 1.0)
    said = [str(d) for d in scene.diagnostics if "object 'b'" in d.message and "0 to 0.5" in d.message]
    assert len(said) == 1 and "s.scn:" in said[0], [str(d) for d in scene.diagnostics]

"""pbrt's realistic camera (a lens file) becomes the thin lens of the same
field of view, aperture and focus for renderers that have none."""

from __future__ import annotations


import numpy as np
import pytest

import sceneport
from sceneport.formats.pbrt import lens

# A biconvex singlet: R1 = 50 mm, 5 mm of glass (n = 1.5), R2 = -50 mm, a stop
# 2 mm behind it; the thick-lens formula gives
# 1/f = (n-1) (1/R1 - 1/R2 + (n-1) t / (n R1 R2)) -> f = 50.85 mm.
SINGLET = """# radius thickness eta aperture
50 5 1.5 20
-50 2 0 20
0 50 0 {stop}
"""


def test_effective_focal_length_of_a_thick_singlet(tmp_path):
    (tmp_path / "singlet.dat").write_text(SINGLET.format(stop=4))
    rows = lens.read_lens_file(str(tmp_path / "singlet.dat"))
    n, t, r1, r2 = 1.5, 5.0, 50.0, -50.0
    f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2)))
    assert lens.effective_focal_length(rows) == pytest.approx(f, rel=1e-9)


def test_a_lens_file_that_is_not_rows_of_four_is_refused(tmp_path):
    (tmp_path / "bad.dat").write_text("50 5 1.5\n")
    with pytest.raises(ValueError, match="rows of four"):
        lens.read_lens_file(str(tmp_path / "bad.dat"))


def scene_text(stop_mm: float) -> str:
    # a sphere up and to the right of the axis, 2 m away, lit from the camera
    return f"""LookAt 0 0 0  0 0 1  0 1 0
Camera "realistic" "string lensfile" "singlet.dat" "float aperturediameter" {stop_mm}
    "float focusdistance" 2
Film "image" "integer xresolution" 48 "integer yresolution" 32 "float diagonal" 35 "string filename" "out.png"
Sampler "halton" "integer pixelsamples" 16
Integrator "path" "integer maxdepth" 2
WorldBegin
LightSource "point" "rgb I" [4 4 4] "point from" [0 0 0]
AttributeBegin
  Translate 0.12 0.08 2
  Material "matte" "rgb Kd" [0.8 0.8 0.8]
  Shape "sphere" "float radius" 0.1
AttributeEnd
"""


def test_realistic_camera_becomes_its_thin_lens_for_mitsuba(tmp_path):
    # Not checked by rendering: rs_pbrt's realistic camera did not finish a
    # 48x32 image at 1 spp in 5 minutes here (its exit-pupil bounds).
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    src = tmp_path / "src"
    src.mkdir()
    (src / "singlet.dat").write_text(SINGLET.format(stop=4))
    (src / "scene.pbrt").write_text(scene_text(4))
    scene = sceneport.read(str(src / "scene.pbrt"), "pbrt-v3")
    v3 = sceneport.write(scene, tmp_path / "v3", "pbrt-v3")
    assert (tmp_path / "v3" / "singlet.dat").exists()  # the lens file goes with the scene
    assert "lensradius" not in open(v3.main_file).read()  # realistic takes aperturediameter
    m3 = sceneport.write(scene, tmp_path / "m3", "mitsuba-3")
    sensor = mi.load_file(m3.main_file).sensors()[0]
    params = mi.traverse(sensor)
    # the thin lens focused at 2 m: v = f d / (d - f); the 35 mm diagonal's
    # shorter side (32 of 48 px) seen from v
    f = lens.effective_focal_length(lens.read_lens_file(str(src / "singlet.dat")))
    v = f * 2000 / (2000 - f)
    short = 35 * 32 / np.hypot(48, 32)
    fov_y = np.degrees(2 * np.arctan(short / 2 / v))
    fov_x = np.degrees(2 * np.arctan(np.tan(np.radians(fov_y) / 2) * 48 / 32))
    assert params["x_fov"] == pytest.approx(fov_x, rel=1e-4)
    assert "ThinLens" in str(sensor) and params["aperture_radius"] == pytest.approx(0.002)
    assert params["focus_distance"] == pytest.approx(2.0)

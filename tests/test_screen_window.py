"""A pbrt (or LuxCore) perspective camera with an explicit screen window in
Mitsuba 3: pbrt's fov spans screen coordinates -1..1 and the window is the
film's extent in them (cameras.cpp), so a window narrower than the default
zooms in. Found on LuxCore's own bake scene (a 16:9 window [-1 1 -0.5625
0.5625] with fieldofview 39.6: Mitsuba showed 1.78x too much and rendered
2.5x too dark)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sceneport
from renderers import mean_abs_diff, render_rs_pbrt, require_rs_pbrt

SCENE = """LookAt 0 0 6  0 0 0  0 1 0
Camera "perspective" "float fov" [ 40 ] "float screenwindow" [ -1 1 -0.5625 0.5625 ]
Film "image" "integer xresolution" [ 48 ] "integer yresolution" [ 27 ] "string filename" "out.png"
Sampler "halton" "integer pixelsamples" [ 16 ]
PixelFilter "box"
WorldBegin
LightSource "point" "point from" [ 0 0 6 ] "rgb I" [ 40 40 40 ]
Material "matte" "rgb Kd" [ 0.7 0.2 0.2 ]
Shape "sphere" "float radius" [ 1 ]
AttributeBegin
Translate 2.2 0.9 0
Material "matte" "rgb Kd" [ 0.2 0.7 0.2 ]
Shape "sphere" "float radius" [ 0.5 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -9 -9 -2  9 -9 -2  9 9 -2  -9 9 -2 ]
WorldEnd
"""


def test_mitsuba_writes_the_field_of_view_the_window_gives(tmp_path):
    src = tmp_path / "s.pbrt"
    src.write_text(SCENE)
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3")
    xml = Path(out.main_file).read_text()
    want = 2 * np.degrees(np.arctan(np.tan(np.radians(20))))  # x spans screen -1..1: 40 degrees along x
    assert f'<float name="fov" value="{want:.9g}"/>' in xml or f'value="{want:.7g}' in xml, xml[:600]
    assert '<string name="fov_axis" value="x"/>' in xml
    assert not [d for d in out.diagnostics if "screen window" in d.message]


@pytest.mark.render
def test_windowed_camera_frames_like_rs_pbrt(tmp_path):
    require_rs_pbrt()
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    src = tmp_path / "s.pbrt"
    src.write_text(SCENE)
    ref = render_rs_pbrt(src, tmp_path / "rs").astype(np.float64)
    out = sceneport.write(sceneport.read(src), tmp_path / "m3", "mitsuba-3")
    img = np.clip(render_mitsuba(out.main_file, None, 16, seed=1).image, 0, 1).astype(np.float64)
    img2 = np.clip(render_mitsuba(out.main_file, None, 16, seed=2).image, 0, 1).astype(np.float64)
    err, floor = mean_abs_diff(img, ref), mean_abs_diff(img, img2)
    print(f"windowed camera: Mitsuba vs rs_pbrt {err:.4f}, noise {floor:.4f}, means {img.mean():.4f} / {ref.mean():.4f}")
    assert img.shape == ref.shape
    # 8-bit rs_pbrt output. Measured: 0.0013 vs noise 0.0010; the old framing
    # (the window dropped, fov 40 along the shorter axis) was 0.0294
    assert err <= 2 * floor + 0.004

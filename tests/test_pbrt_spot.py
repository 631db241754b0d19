"""pbrt-v3 and v4 name the spot light's falloff width `conedeltaangle`
(pbrt-v3 src/lights/spot.cpp, pbrt-v4 src/pbrt/lights.cpp SpotLight::Create);
it was read and written as `conedelta`, which pbrt ignores."""

from __future__ import annotations

from pathlib import Path

import pytest

import sceneport

SCENE = """LookAt 0 0 4  0 0 0  0 1 0
Camera "perspective" "float fov" 60
Film "{film}" "integer xresolution" 32 "integer yresolution" 32 "string filename" "pbrt.png"
Sampler "halton" "integer pixelsamples" 16
Integrator "path" "integer maxdepth" 1
WorldBegin
LightSource "spot" "point from" [0 0 3] "point to" [0 0 0] "float coneangle" 20 "float conedeltaangle" {delta}
    "rgb I" [8 8 8]
Material "matte" "rgb Kd" [0.8 0.8 0.8]
Shape "trianglemesh" "point P" [-3 -3 0 3 -3 0 3 3 0 -3 3 0] "integer indices" [0 1 2 0 2 3]
"""


@pytest.mark.parametrize("version,film", [("pbrt-v3", "image"), ("pbrt-v4", "rgb")])
def test_conedeltaangle_is_read_and_written(version, film, tmp_path):
    (tmp_path / "s.pbrt").write_text(SCENE.format(film=film, delta=12))
    scene = sceneport.read(str(tmp_path / "s.pbrt"), version)
    assert scene.lights[0].cone_delta == 12
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter" and "cone" in d.message]
    out = sceneport.write(scene, tmp_path / "out", version)
    assert '"float conedeltaangle" [ 12 ]' in open(out.main_file).read()


def test_rs_pbrt_renders_the_falloff_width_it_is_given(tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    edges = []
    for delta in (0, 15):
        (tmp_path / f"d{delta}").mkdir()
        (tmp_path / f"d{delta}" / "s.pbrt").write_text(SCENE.format(film="image", delta=delta))
        out = sceneport.convert(str(tmp_path / f"d{delta}" / "s.pbrt"), str(tmp_path / f"o{delta}"), "pbrt-v3",
                                renderer="rs_pbrt")
        img = render_rs_pbrt(Path(out.main_file), tmp_path / f"o{delta}")
        edges.append(img[16, :, 0])
    hard, soft = edges
    # a hard-edged spot is brighter just inside its edge than one whose
    # falloff starts 15 degrees inside it
    assert hard.sum() > 1.2 * soft.sum(), (hard.sum(), soft.sum())

"""Conductors given by a colour in LuxCore. LuxCore's `fresnelcolor`
texture evaluates the conductor of n = ApproxN(kr), k = ApproxK(kr)
(slg/textures/fresnel/fresnelcolor.cpp), whose normal-incidence reflectance
is not kr; a conductor that must reflect r at normal incidence (pbrt-v4's
conductor `reflectance`, glTF metals) is metal2 with n = 1 and k =
fresnelapproxk(r)."""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from sceneport.scene import materials as M
from sceneport.scene.spectra import RGB
from test_luxcore_helpers import require_pyluxcore

SCN = """scene.camera.lookat.orig = 0 0 5
scene.camera.up = 0 1 0
scene.camera.lookat.target = 0 0 0
scene.textures.col.type = "fresnelcolor"
scene.textures.col.kr = {kr}
scene.materials.gold.type = "metal2"
scene.materials.gold.fresnel = "col"
scene.objects.ball.vertices = -1 -1 0 1 -1 0 1 1 0
scene.objects.ball.faces = 0 1 2
scene.objects.ball.material = "gold"
"""


def _normal_reflectance(n, k):
    return ((n - 1) ** 2 + k ** 2) / ((n + 1) ** 2 + k ** 2)


def _luxcore_fresnelcolor_f0(r):
    """Written here from fresneltexture.cpp: ApproxN and ApproxK of r."""
    r = min(r, 0.999)
    n = (1 + np.sqrt(r)) / (1 - np.sqrt(r))
    k = 2 * np.sqrt(r / (1 - r))
    return _normal_reflectance(n, k)


def test_fresnelcolor_is_read_as_the_conductor_luxcore_evaluates(tmp_path):
    (tmp_path / "s.scn").write_text(SCN.format(kr="0.3 0.6 0.9"))
    (tmp_path / "s.cfg").write_text('scene.file = "s.scn"\n')
    mat = next(m for m in sceneport.read(str(tmp_path / "s.cfg")).materials.values() if isinstance(m, M.Conductor))
    assert mat.reflectance is None
    f0 = _normal_reflectance(np.array(mat.eta.as_tuple()), np.array(mat.k.as_tuple()))
    want = [_luxcore_fresnelcolor_f0(r) for r in (0.3, 0.6, 0.9)]
    assert np.allclose(f0, want, rtol=1e-6), (f0, want)
    assert f0[0] > 0.35  # not kr: 0.357 for 0.3


def test_a_conductor_given_by_its_reflectance_round_trips_through_luxcore(tmp_path):
    src = tmp_path / "s.pbrt"
    src.write_text('Camera "perspective"\nWorldBegin\n'
                   'Material "conductor" "rgb reflectance" [ 0.3 0.6 0.9 ] "float roughness" [ 0.2 ]\nShape "sphere"\n')
    out = sceneport.write(sceneport.read(src), tmp_path / "lux", "luxcore")
    text = (tmp_path / "lux" / "s.scn").read_text()
    assert '"fresnelapproxk"' in text and "fresnelcolor" not in text
    back = next(m for m in sceneport.read(out.main_file).materials.values() if isinstance(m, M.Conductor))
    assert back.reflectance == RGB(0.3, 0.6, 0.9)


@pytest.mark.render
def test_luxcore_renders_the_written_reflectance_at_normal_incidence(tmp_path):
    """A smooth conductor of reflectance 0.3/0.6/0.9 under a white sky, seen
    orthographically: the sphere's centre shows its normal-incidence
    reflectance. Within 5% (LuxCore's metal2 is itself ~4% off the exact
    Fresnel: tests/test_luxcore_coated_conductor.py); fresnelcolor gave
    0.357 for 0.3 (19%)."""
    lux = require_pyluxcore()
    src = tmp_path / "s.pbrt"
    src.write_text("""LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [ -0.2 0.2 -0.2 0.2 ]
Film "rgb" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ]
Sampler "independent" "integer pixelsamples" [ 16 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material "conductor" "rgb reflectance" [ 0.3 0.6 0.9 ]
Shape "sphere" "float radius" [ 1 ]
""")
    out = sceneport.write(sceneport.read(src), tmp_path / "lux", "luxcore")
    centre = lux.render(out.main_file, spp=16, seed=1).image[..., :3].reshape(-1, 3).mean(axis=0)
    print(f"LuxCore centre {centre.round(4)} for 0.3 0.6 0.9")
    assert np.allclose(centre, [0.3, 0.6, 0.9], rtol=0.05), centre

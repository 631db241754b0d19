"""A LuxCore volume's single scattering (multiscattering 0, LuxCore's
default: slg/volumes/homogenous.cpp) reaches the other writers, whose
renderers always scatter multiply: each reports it instead of losing it."""

from __future__ import annotations

import pytest

import sceneport

_SCN = """scene.camera.lookat.orig = 0 -6 3
scene.camera.lookat.target = 0 0 0
scene.camera.volume = fog
scene.volumes.fog.type = homogeneous
scene.volumes.fog.absorption = 0.01 0.01 0.01
scene.volumes.fog.scattering = 0.05 0.05 0.05
scene.volumes.fog.multiscattering = {multi}
scene.materials.m.type = matte
scene.materials.m.kd = 0.5 0.5 0.5
scene.materials.m.volume.exterior = fog
scene.shapes.p.type = inlinedmesh
scene.shapes.p.vertices = -10 -10 0 10 -10 0 10 10 0 -10 10 0
scene.shapes.p.faces = 0 1 2 0 2 3
scene.objects.p.shape = p
scene.objects.p.material = m
scene.lights.l.type = point
scene.lights.l.position = 0 0 3
scene.lights.l.color = 1 1 1
"""


@pytest.mark.parametrize("target", ["pbrt-v3", "pbrt-v4", "mitsuba-0.6", "mitsuba-3"])
@pytest.mark.parametrize("multi", [0, 1])
def test_single_scattering_is_reported_by_every_writer(target, multi, tmp_path):
    (tmp_path / "v.scn").write_text(_SCN.format(multi=multi))
    (tmp_path / "v.cfg").write_text("scene.file = v.scn\nfilm.width = 8\nfilm.height = 6\n")
    scene = sceneport.read(tmp_path / "v.cfg")
    assert scene.media["fog"].single_scattering == (multi == 0)
    res = sceneport.write(scene, tmp_path / "out", target)
    said = [d for d in res.diagnostics if d.code == "approximated" and "single scattering" in d.message]
    assert len(said) == (1 if multi == 0 else 0), [str(d) for d in res.diagnostics]

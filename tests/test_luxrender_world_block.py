"""LuxRender v1 takes volumes, textures and Exterior/Interior only inside
the world block, and gives the camera the exterior in effect at WorldEnd
(lux core/context.cpp VERIFY_WORLD and ParseEnd)."""

from __future__ import annotations

import sceneport

FOG = """LookAt 0 0 5 0 0 0 0 1 0
Camera "perspective" "float fov" 30
Film "rgb" "integer xresolution" 8 "integer yresolution" 8
WorldBegin
MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [0.1 0.1 0.1] "rgb sigma_s" [0.2 0.2 0.2]
Texture "checks" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 4
Material "diffuse" "texture reflectance" "checks"
Shape "sphere"
"""


def test_camera_medium_and_volumes_are_written_inside_the_world(tmp_path):
    (tmp_path / "s.pbrt").write_text(FOG.replace("LookAt", 'MediumInterface "" "fog"\nLookAt', 1)
                                     .replace("WorldBegin\n", "WorldBegin\n", 1))
    scene = sceneport.read(str(tmp_path / "s.pbrt"))
    scene.options.camera.medium = "fog"  # pbrt: the camera's medium is the outside one at Camera
    out = sceneport.write(scene, tmp_path / "lxs", "luxrender")
    lines = [ln.strip() for ln in open(out.main_file) if ln.strip()]
    world = lines.index("WorldBegin")
    for i, ln in enumerate(lines):
        if ln.startswith(("MakeNamedVolume", "Texture", "Exterior", "Interior")):
            assert i > world, f"{ln!r} before WorldBegin"
    assert lines[-2] == 'Exterior "fog"' and lines[-1] == "WorldEnd"
    back = sceneport.read(out.main_file)
    assert back.options.camera.medium == "fog"
    assert not [d for d in back.diagnostics if "before WorldBegin" in d.message]


def test_exterior_before_world_is_reported(tmp_path):
    (tmp_path / "s.lxs").write_text('MakeNamedVolume "fog" "homogeneous" "color sigma_a" [0.1 0.1 0.1]\n'
                                    'Exterior "fog"\nCamera "perspective"\nWorldBegin\nShape "sphere"\nWorldEnd\n')
    scene = sceneport.read(str(tmp_path / "s.lxs"))
    said = [str(d) for d in scene.diagnostics if "before WorldBegin is ignored by LuxRender v1" in d.message]
    assert len(said) == 2 and "s.lxs:1:1" in said[0] and "s.lxs:2:1" in said[1]

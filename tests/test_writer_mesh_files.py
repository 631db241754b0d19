"""Writers name mesh files by the mesh they hold. Primitives (a rectangle,
a cube) become meshes made on the fly; each must get its own file, even when
Python reuses the id() of a mesh that is gone (a cube once came out of the
LuxCore writer as the left wall of the Bitterli Cornell box)."""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from sceneport.scene import Scene
from sceneport.scene import materials as M
from sceneport.scene import shapes as S


def _scene() -> Scene:
    scene = Scene()
    scene.materials["grey"] = M.Diffuse(reflectance=0.5)
    for i in range(6):  # alternate kinds, so that short-lived meshes come and go
        shape = S.Rectangle() if i % 2 == 0 else S.Cube()
        shape.material = "grey"
        shape.transform = np.diag([1.0, 1.0, 1.0, 1.0])
        shape.transform[0, 3] = 3.0 * i
        scene.shapes.append(shape)
    return scene


@pytest.mark.parametrize("target", ["luxcore", "luxrender", "pbrt-v4"])
def test_each_primitive_gets_its_own_mesh(target, tmp_path):
    out = sceneport.write(_scene(), str(tmp_path / target), target)
    back = sceneport.read(out.main_file, target)
    triangles = sorted(len(s.mesh.indices) for s in back.shapes if isinstance(s, S.TriangleMesh))
    assert triangles == [2, 2, 2, 12, 12, 12]


@pytest.mark.parametrize("target", ["luxcore", "luxrender", "pbrt-v4", "mitsuba-3"])
def test_cornell_box_boxes_stay_boxes(target, tmp_path):
    """The Bitterli Cornell box (Mitsuba 0.6: rectangles and two cubes): the
    case where the LuxCore writer gave the tall box the left wall's mesh."""
    from conftest import CORPUS
    src = CORPUS / "bitterli" / "cornell-box.mitsuba06" / "cornell-box.xml"
    if not src.exists():
        pytest.skip(f"corpus not found at {CORPUS}")
    out = sceneport.write(sceneport.read(str(src)), str(tmp_path / target), target)
    back = sceneport.read(out.main_file, target)
    kinds = sorted(f"{len(s.mesh.indices)} triangles" if isinstance(s, S.TriangleMesh) else type(s).__name__
                   for s in back.shapes)
    if target == "mitsuba-3":  # Mitsuba keeps its primitives
        assert kinds == ["Cube"] * 2 + ["Rectangle"] * 6
    else:
        assert kinds == ["12 triangles"] * 2 + ["2 triangles"] * 6

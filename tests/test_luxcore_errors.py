"""Bad LuxCore input: one line `file:line:col: error: ...`, exit 1, no traceback, no output."""

from __future__ import annotations

import pytest

from cli_errors import convert_bad, run_cli

CFG = "film.width = 32\nfilm.height = 32\nscene.file = s.scn\n"
HEAD = "scene.camera.lookat.orig = 0 -5 0\nscene.camera.lookat.target = 0 0 0\n"
TRI = ("scene.shapes.t.type = inlinedmesh\nscene.shapes.t.vertices = 0 0 0 1 0 0 0 1 0\n"
       "scene.shapes.t.faces = 0 1 2\n")

CASES = [
    ("no equals sign", HEAD + "scene.materials.m.type matte\n",
     "s.scn:3:1: error: expected 'name = value', found 'scene.materials.m.type matte'"),
    ("unterminated string", HEAD + 'scene.materials.m.type = "matte\n',
     "s.scn:3:26: error: unterminated string"),
    ("no value", HEAD + "scene.camera.fieldofview =\n",
     "s.scn:3:26: error: property 'scene.camera.fieldofview' has no value"),
    ("not a number", HEAD + "scene.camera.fieldofview = wide\n",
     "s.scn:3:28: error: property 'scene.camera.fieldofview': expected a number, found 'wide'"),
    ("wrong count", HEAD + "scene.camera.up = 0 1\n",
     "s.scn:3:1: error: property 'scene.camera.up': expected 3 number(s), found 2"),
    ("missing ply", HEAD + "scene.materials.m.type = matte\nscene.objects.o.ply = gone.ply\n"
     "scene.objects.o.material = m\n", "s.scn:4:23: error: mesh file not found: 'gone.ply'"),
    ("undefined material", HEAD + TRI + "scene.objects.o.shape = t\nscene.objects.o.material = nope\n",
     "s.scn:7:28: error: object 'o': undefined material 'nope'"),
    ("undefined texture", HEAD + "scene.materials.m.type = matte\nscene.materials.m.kd = wood\n",
     "s.scn:4:24: error: property 'scene.materials.m.kd': undefined texture 'wood'"),
    ("index out of range", HEAD + TRI.replace("0 1 2", "0 1 7") + "scene.materials.m.type = matte\n"
     "scene.objects.o.shape = t\nscene.objects.o.material = m\n",
     "s.scn:5:1: error: shape 't': index 7 out of range for 3 vertices"),
    ("bad camera type", HEAD + 'scene.camera.type = "fisheye"\n',
     "s.scn:3:1: error: unknown camera type 'fisheye'"),
]


@pytest.mark.parametrize("scn,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scene_gives_one_located_error(tmp_path, scn, expected):
    assert convert_bad(tmp_path, {"s.cfg": CFG, "s.scn": scn}, entry="s.cfg") == expected


def test_missing_scene_file(tmp_path):
    (tmp_path / "s.cfg").write_text("film.width = 8\n\nscene.file = scenes/none.scn\n")
    code, _, stderr = run_cli("convert", "s.cfg", "-t", "luxcore", "-o", tmp_path / "out", cwd=tmp_path)
    assert code == 1 and stderr.strip() == "s.cfg:3:14: error: scene file not found: 'scenes/none.scn'"
    assert not (tmp_path / "out").exists()

"""Bad .lxs input through the CLI: one line `file:line:col: error: ...`,
exit 1, no traceback, no output folder."""

from __future__ import annotations

import pytest

from cli_errors import convert_bad, run_cli

HEAD = 'LookAt 0 -5 0  0 0 0  0 0 1\nCamera "perspective" "float fov" [45]\nWorldBegin\n'
TRI = '"integer indices" [0 1 2] "point P" [0 0 0 1 0 0 0 0 1]'


CASES = [
    ("unknown directive", {"scene.lxs": HEAD + "SurfaceIntegrater \"path\"\n"},
     "scene.lxs:4:1: error: unknown directive 'SurfaceIntegrater'"),
    ("pbrt-only directive", {"scene.lxs": HEAD + 'MakeNamedMedium "fog" "string type" "homogeneous"\n'},
     "scene.lxs:4:1: error: unknown directive 'MakeNamedMedium'"),
    ("undefined named material", {"scene.lxs": HEAD + 'NamedMaterial "nope"\n'},
     'scene.lxs:4:1: error: NamedMaterial: material "nope" is not defined'),
    ("mix of an undefined material",
     {"scene.lxs": HEAD + 'MakeNamedMaterial "a" "string type" ["matte"]\n'
                          'MakeNamedMaterial "m" "string type" ["mix"]\n'
                          '  "string namedmaterial1" ["a"] "string namedmaterial2" ["b"]\n'},
     'scene.lxs:6:33: error: material "b" (in "string namedmaterial2") is not defined'),
    ("undefined texture", {"scene.lxs": HEAD + 'Material "matte" "texture Kd" ["wood"]\n'},
     "scene.lxs:4:18: error: undefined color texture 'wood'"),
    ("undefined volume", {"scene.lxs": HEAD + 'Interior "water"\n'},
     'scene.lxs:4:1: error: Interior: volume "water" is not defined'),
    ("missing include", {"scene.lxs": HEAD + 'Include "scene-mat.lxm"\n'},
     "scene.lxs:4:9: error: Include: file not found: 'scene-mat.lxm'"),
    ("error inside an include", {"scene.lxs": HEAD + 'Include "geom.lxo"\n',
                                 "geom.lxo": '\nShape "trianglemesh" "integer indices" [0 1 7] "point P" [0 0 0 1 0 0 0 0 1]\n'},
     "geom.lxo:2:1: error: trianglemesh: index 7 out of range for 3 points"),
    ("quad indices", {"scene.lxs": HEAD + 'Shape "mesh" "integer quadindices" [0 1 2] "point P" [0 0 0 1 0 0 0 0 1]\n'},
     "scene.lxs:4:1: error: mesh: 3 quad indices is not a multiple of 4"),
    ("motion without list", {"scene.lxs": HEAD + "MotionBegin 0 1\n"},
     "scene.lxs:4:13: error: MotionBegin: expected '[' and a list of numbers, found '0'"),
    ("motion time not a number", {"scene.lxs": HEAD + "MotionBegin [0 x]\n"},
     "scene.lxs:4:16: error: MotionBegin: expected a number, found 'x'"),
    ("motion not closed", {"scene.lxs": HEAD + "MotionBegin [0 1]\nTransform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]\n"},
     "scene.lxs:4:1: error: MotionBegin without MotionEnd"),
    ("wrong colour length", {"scene.lxs": HEAD + 'Material "matte" "color Kd" [0.5 0.5]\n'},
     'scene.lxs:4:18: error: parameter "color Kd": 2 values is not a multiple of 3'),
    ("screen window length", {"scene.lxs": 'LookAt 0 -5 0  0 0 0  0 0 1\n'
                                           'Camera "perspective" "float screenwindow" [-1 1 -1]\nWorldBegin\n'},
     'scene.lxs:2:22: error: Camera: "float screenwindow" needs 4 values'),
    ("unbalanced", {"scene.lxs": HEAD + "AttributeBegin\nShape \"trianglemesh\" " + TRI + "\n"},
     "scene.lxs:4:1: error: AttributeBegin without a matching AttributeEnd"),
    ("area light type", {"scene.lxs": HEAD + 'AreaLightSource "diffuse"\nShape "trianglemesh" ' + TRI + "\n"},
     'scene.lxs:4:1: error: AreaLightSource: unknown type "diffuse" (LuxRender has "area")'),
]


@pytest.mark.parametrize("files,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_lxs_gives_one_located_error(tmp_path, files, expected):
    assert convert_bad(tmp_path, files, entry="scene.lxs") == expected


def test_good_lxs_converts_with_located_warnings(tmp_path):
    (tmp_path / "scene.lxs").write_text(HEAD + 'Material "matte" "float rougness" [0.3]\nShape "trianglemesh" ' + TRI
                                        + "\nWorldEnd\n")
    code, stdout, stderr = run_cli("convert", "scene.lxs", "-t", "luxrender", "-o", "out", cwd=tmp_path)
    assert code == 0, stderr
    assert "scene.lxs:4:18: warning[unused-parameter]: parameter \"float rougness\" is not used by LuxRender v1" \
        in stderr + stdout
    assert (tmp_path / "out" / "scene.lxs").exists()

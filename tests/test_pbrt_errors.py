"""Bad input: one line `file:line:col: error: ...`, exit 1, no traceback, no output."""

from __future__ import annotations

import pytest

from cli_errors import convert_bad, run_cli

GOOD_HEAD = 'LookAt 0 0 5  0 0 0  0 1 0\nCamera "perspective" "float fov" [ 45 ]\nWorldBegin\n'


CASES = [
    ("truncated string", {"scene.pbrt": GOOD_HEAD + 'Shape "sphere" "float radius" [ 1 '},
     "scene.pbrt:4:31: error: unterminated '[': end of file before ']'"),
    ("truncated quote", {"scene.pbrt": GOOD_HEAD + 'Shape "sphere'},
     "scene.pbrt:4:7: error: unterminated string"),
    ("unknown directive", {"scene.pbrt": GOOD_HEAD + "  Shapes \"sphere\"\n"},
     "scene.pbrt:4:3: error: unknown directive 'Shapes'"),
    ("wrong type", {"scene.pbrt": GOOD_HEAD + 'Shape "sphere" "integer radius" [ 1.5 ]\n'},
     "scene.pbrt:4:35: error: parameter \"integer radius\": expected an integer, found '1.5'"),
    ("wrong length", {"scene.pbrt": GOOD_HEAD + 'Material "diffuse" "rgb reflectance" [ 1 0.5 ]\n'},
     "scene.pbrt:4:20: error: parameter \"rgb reflectance\": 2 values is not a multiple of 3"),
    ("type mismatch", {"scene.pbrt": GOOD_HEAD + 'Shape "sphere" "string radius" "big"\n'},
     "scene.pbrt:4:16: error: parameter \"string radius\": expected type float"),
    ("unknown parameter type", {"scene.pbrt": GOOD_HEAD + 'Shape "sphere" "flaot radius" 1\n'},
     "scene.pbrt:4:16: error: Shape: unknown parameter type 'flaot' in \"flaot radius\""),
    ("missing include", {"scene.pbrt": GOOD_HEAD + 'Include "geometry/missing.pbrt"\n'},
     "scene.pbrt:4:9: error: Include: file not found: 'geometry/missing.pbrt'"),
    ("include cycle", {"scene.pbrt": GOOD_HEAD + 'Include "a.pbrt"\n', "a.pbrt": '\n\nInclude "scene.pbrt"\n'},
     "a.pbrt:3:9: error: include cycle: scene.pbrt -> a.pbrt -> scene.pbrt"),
    ("non-UTF-8", {"scene.pbrt": GOOD_HEAD.encode() + b'# caf\xe9\nShape "sphere"\n'},
     "scene.pbrt:4:6: error: file is not valid UTF-8 (byte 0xe9)"),
    ("missing ply", {"scene.pbrt": GOOD_HEAD + '\n Shape "plymesh" "string filename" "m.ply"\n'},
     "scene.pbrt:5:2: error: plymesh: mesh file not found: 'm.ply'"),
    ("index out of range", {"scene.pbrt": GOOD_HEAD + 'Shape "trianglemesh" "integer indices" [0 1 5] '
                                                     '"point3 P" [0 0 0 1 0 0 0 1 0]\n'},
     "scene.pbrt:4:1: error: trianglemesh: index 5 out of range for 3 points"),
    ("crop window length", {"scene.pbrt": 'Film "rgb" "float cropwindow" [ 0 1 0 ]\n' + GOOD_HEAD},
     'scene.pbrt:1:1: error: Film: "float cropwindow" needs 4 values'),
    ("unbalanced", {"scene.pbrt": GOOD_HEAD + "AttributeBegin\nShape \"sphere\"\n"},
     "scene.pbrt:4:1: error: AttributeBegin without a matching AttributeEnd"),
]


@pytest.mark.parametrize("files,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gives_one_located_error(tmp_path, files, expected):
    assert convert_bad(tmp_path, files, entry="scene.pbrt") == expected


def test_missing_input_file(tmp_path):
    code, _, stderr = run_cli("convert", "nope.pbrt", "-t", "pbrt-v3", "-o", "out", cwd=tmp_path)
    assert code == 1 and stderr.strip() == "error: no such file: 'nope.pbrt'"


def test_unknown_target_format(tmp_path):
    (tmp_path / "s.pbrt").write_text(GOOD_HEAD + 'Shape "sphere"\n')
    code, _, stderr = run_cli("convert", "s.pbrt", "-t", "pbrt-v5", "-o", "out", cwd=tmp_path)
    assert code == 1 and "unknown format 'pbrt-v5'" in stderr and "pbrt-v4" in stderr
    assert not (tmp_path / "out").exists()


def test_parser_takes_the_directive_table_of_its_syntax():
    """Another syntax of pbrt's tokens (LuxRender's .lxs) gives `Parser` its
    own directives; pbrt's are then unknown, with their location."""
    from sceneport.diagnostics import SceneError
    from sceneport.formats.pbrt.parser import Parser

    def parse(text):
        parser = Parser("scene.x", read_text=lambda path, loc: text,
                        directives={"Frames": "A", "WorldBegin": ""}, includes=())
        return list(parser.directives())

    d = parse("Frames [0 2.5]\nWorldBegin\n")
    assert [(x.name, x.args) for x in d] == [("Frames", [[0.0, 2.5]]), ("WorldBegin", [])]
    with pytest.raises(SceneError) as e:
        parse("WorldBegin\n  Shape \"sphere\"\n")
    assert str(e.value).endswith("scene.x:2:3: error: unknown directive 'Shape'")

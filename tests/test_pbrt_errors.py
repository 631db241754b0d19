"""Bad input: one line `file:line:col: error: ...`, exit 1, no traceback, no output."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

GOOD_HEAD = 'LookAt 0 0 5  0 0 0  0 1 0\nCamera "perspective" "float fov" [ 45 ]\nWorldBegin\n'


def run_cli(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "sceneport", *map(str, args)], cwd=cwd,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


def convert_bad(tmp_path: Path, files: dict[str, bytes | str], entry="scene.pbrt"):
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content.encode() if isinstance(content, str) else content)
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("convert", entry, "-t", "pbrt-v4", "-o", out, cwd=tmp_path)
    assert code == 1, (stdout, stderr)
    assert "Traceback" not in stderr
    assert not out.exists(), "no output folder is left behind"
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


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
    ("unbalanced", {"scene.pbrt": GOOD_HEAD + "AttributeBegin\nShape \"sphere\"\n"},
     "scene.pbrt:4:1: error: AttributeBegin without a matching AttributeEnd"),
]


@pytest.mark.parametrize("files,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gives_one_located_error(tmp_path, files, expected):
    assert convert_bad(tmp_path, files) == expected


def test_missing_input_file(tmp_path):
    code, _, stderr = run_cli("convert", "nope.pbrt", "-t", "pbrt-v3", "-o", "out", cwd=tmp_path)
    assert code == 1 and stderr.strip() == "error: no such file: 'nope.pbrt'"


def test_unknown_target_format(tmp_path):
    (tmp_path / "s.pbrt").write_text(GOOD_HEAD + 'Shape "sphere"\n')
    code, _, stderr = run_cli("convert", "s.pbrt", "-t", "pbrt-v5", "-o", "out", cwd=tmp_path)
    assert code == 1 and "unknown format 'pbrt-v5'" in stderr and "pbrt-v4" in stderr
    assert not (tmp_path / "out").exists()

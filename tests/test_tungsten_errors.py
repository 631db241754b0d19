"""Bad Tungsten input: one line `file:line:col: error: ...`, exit 1, no traceback, no output."""

from __future__ import annotations

import json

import pytest

from cli_errors import convert_bad

GOOD = {"bsdfs": [{"name": "white", "type": "lambert"}],
        "primitives": [{"type": "quad", "bsdf": "white"}]}


def _doc(**changes) -> str:
    d = json.loads(json.dumps(GOOD))
    d.update(changes)
    return json.dumps(d, indent=4)


CASES = [
    ("trailing comma", {"scene.json": '{\n    "bsdfs": [],\n}\n'},
     "scene.json:3:1: error: invalid JSON: expected a key string"),
    ("truncated", {"scene.json": '{\n    "bsdfs": [\n        {"name": "a"'},
     "scene.json:3:21: error: invalid JSON: unexpected end of file in object"),
    ("unterminated string", {"scene.json": '{"bsdfs": [{"name": "a}]}'},
     "scene.json:1:21: error: invalid JSON: unterminated string"),
    ("unknown bsdf", {"scene.json": _doc(primitives=[{"type": "quad", "bsdf": "whit"}])},
     "scene.json:11:21: error: unknown bsdf 'whit'"),
    ("missing mesh", {"scene.json": _doc(primitives=[{"type": "mesh", "file": "meshes/nope.wo3"}])},
     "scene.json:11:21: error: mesh file not found: 'meshes/nope.wo3'"),
    ("unknown medium", {"scene.json": _doc(primitives=[{"type": "sphere", "int_medium": "fog"}])},
     "scene.json:11:27: error: unknown medium 'fog'"),
    ("wrong type", {"scene.json": _doc(bsdfs=[{"name": "g", "type": "dielectric", "ior": "glass"}])},
     "scene.json:6:20: error: \"ior\": expected a number"),
    ("bad matrix", {"scene.json": _doc(primitives=[{"type": "quad", "transform": [1, 0, 0]}])},
     "scene.json:11:26: error: \"transform\": a matrix needs 16 numbers, found 3"),
    ("non-UTF-8", {"scene.json": b'{\n "bsdfs": [{"name": "caf\xe9"}]}'},
     "scene.json:2:25: error: file is not valid UTF-8 (byte 0xe9)"),
]


@pytest.mark.parametrize("files,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_tungsten_input_gives_one_located_error(tmp_path, files, expected):
    assert convert_bad(tmp_path, files, entry="scene.json") == expected

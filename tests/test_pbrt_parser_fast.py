"""The pbrt parser's fast path (whole statements by a few patterns) must give
exactly what the token-by-token path gives: the same directives, arguments,
parameter values and types, and the same source locations; and every
statement it does not take must still be read (or rejected) by the token
path with the same error."""

from __future__ import annotations

import gc

import numpy as np
import pytest

import sceneport
from sceneport.diagnostics import SceneError
from sceneport.formats.pbrt.parser import Parser

# Statements of every shape the fast path takes, and some it leaves to the
# token path (escapes, comments inside arrays, several strings, bare values,
# a number list over 512 characters, an optional argument left out).
STATEMENTS = r'''
LookAt 0 0 -5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "rgb" "integer xresolution" 32 "integer yresolution" [ 24 ] "string filename" "out.exr"
Sampler "zsobol" "integer pixelsamples" [ 4 ] # a comment after a statement
Transform [ 1 0 0 0  0 1 0 0  0 0 1 0  0.5 -2e-3 3.25 1 ]
ConcatTransform [ 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 ]
Translate 1 2 3
Rotate 30 0 0 1
ActiveTransform All
WorldBegin
Attribute "shape" "float radius" [ 0.25 ]
MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [ 0.1 0.2 0.3 ]
MediumInterface "fog"
MediumInterface "" "fog"
Texture "checks" "spectrum" "checkerboard" "float uscale" [ 4 ] "rgb tex1" [ 1 0 0 ]
Texture "esc\"aped" "float" "constant" "float value" 0.5
MakeNamedMaterial "gold" "string type" [ "conductor" ] "spectrum eta" [ "metal-Au-eta" ]
  "spectrum k" "metal-Au-k" "float roughness" [ 0.1 ] "bool remaproughness" false
MakeNamedMaterial "two" "string type" [ "coateddiffuse" ] "bool remaproughness" [ true ]
  "spectrum reflectance" [ 400 0.5 700 0.8 ] "blackbody unused" 5500
NamedMaterial "gold"
AttributeBegin
  Shape "curve" "point3 P" [ 0 0 0 1 1 0 2 0 0 3 1 0 ] "string type" [ "cylinder" ]
    "float width0" [ 0.01 ] "float width1" [ .005 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 ] "point3 P" [ 0 0 0 # a comment inside
    1 0 0 0 1 0 ]
  Shape "sphere" "float radius" 2
  Shape "trianglemesh" "string names" [ "a" "b" ] "integer indices" [ 0 1 2 ] "point3 P" [ 0 0 0 1 0 0 0 1 0 ]
AttributeEnd
ObjectBegin "x"
  Shape "disk"
ObjectEnd
ObjectInstance "x"
'''


def _long_list_statement() -> str:
    numbers = " ".join(["0.000000000000"] * 60)  # over 512 characters
    return f'Shape "bilinearmesh" "point3 P" [ {numbers} ]\n'


def _parse(path, fast: bool):
    parser = Parser(str(path))
    if not fast:
        parser._fast_directive = lambda text, pos, lines: None
    return list(parser.directives()), parser


def _summary(directives):
    out = []
    for d in directives:
        params = []
        for p in d.params:
            v = p.values
            kind = type(v).__name__, (v.dtype.str if isinstance(v, np.ndarray) else None)
            values = v.tolist() if isinstance(v, np.ndarray) else list(v)
            params.append((p.type, p.name, kind, values, [type(x).__name__ for x in values], p.loc))
        out.append((d.name, d.args, d.loc, [d.lines.loc(o) for o in d.arg_offsets], params))
    return out


def test_fast_path_gives_what_the_token_path_gives(tmp_path):
    path = tmp_path / "s.pbrt"
    path.write_text(STATEMENTS + _long_list_statement())
    fast, fast_parser = _parse(path, True)
    slow, slow_parser = _parse(path, False)
    assert _summary(fast) == _summary(slow)
    assert [p.decl for p in fast_parser.all_params] == [p.decl for p in slow_parser.all_params]


def test_fast_path_takes_the_common_statements(tmp_path):
    """The statements of hair, instance and material files go through the
    fast path (else the speed is lost without any test noticing)."""
    text = ('AttributeBegin\n Transform [ 1 0 0 0 0 1 0 0 0 0 1 0 1 2 3 1 ]\n ObjectInstance "x"\nAttributeEnd\n'
            'Shape "curve" "point3 P" [ 0 0 0 1 1 0 2 0 0 3 1 0 ] "string type" [ "cylinder" ] "float width0" [ 0.01 ]\n'
            'MakeNamedMaterial "m" "string type" [ "diffuse" ] "rgb reflectance" [ 0.1 0.2 0.3 ]\n')
    path = tmp_path / "c.pbrt"
    path.write_text(text)
    parser = Parser(str(path))
    taken = []
    fast = parser._fast_directive

    def spy(text, pos, lines):
        r = fast(text, pos, lines)
        if r is not None:
            taken.append(r[0].name)
        return r
    parser._fast_directive = spy
    names = [d.name for d in parser.directives()]
    assert taken == names == ["AttributeBegin", "Transform", "ObjectInstance", "AttributeEnd", "Shape",
                              "MakeNamedMaterial"]


@pytest.mark.parametrize("text, message", [
    ('Shape "sphere" "float radius" [ 1 x ]\n', "s.pbrt:1:35: error: parameter \"float radius\": expected a number, found 'x'"),
    ('Shape "sphere" "float radius" [ 1 2\n', "s.pbrt:1:31: error: unterminated '[': end of file before ']'"),
    ('Transform [ 1 0 0 ]\n', "s.pbrt:1:11: error: Transform: expected 16 numbers, got 3"),
    ('Translate 1 two 3\n', "s.pbrt:1:13: error: Translate: expected a number, found 'two'"),
    ('Shape "sphere" "rgb L" [ 1 2 ]\n', 's.pbrt:1:16: error: parameter "rgb L": 2 values is not a multiple of 3'),
    ('Shape "sphere" "bool on" [ 1 ]\n', "s.pbrt:1:28: error: parameter \"bool on\": expected true or false, found '1'"),
    ('Shape "sphere" "quux radius" 1\n', "s.pbrt:1:16: error: Shape: unknown parameter type 'quux' in \"quux radius\""),
    ('Shape "sphere" "float radius one" 1\n',
     's.pbrt:1:16: error: Shape: expected a parameter declaration "type name", found "float radius one"'),
])
def test_bad_statements_keep_their_error_and_location(tmp_path, text, message):
    path = tmp_path / "s.pbrt"
    path.write_text(text)
    errors = []
    for fast in (True, False):
        with pytest.raises(SceneError) as e:
            _parse(path, fast)
        errors.append(str(e.value).replace(str(tmp_path) + "/", ""))
    assert errors == [message, message]


def test_read_leaves_the_garbage_collector_as_it_was(tmp_path):
    path = tmp_path / "g.pbrt"
    path.write_text('Camera "perspective"\nWorldBegin\nShape "sphere"\n')
    assert gc.isenabled()
    sceneport.read(str(path))
    assert gc.isenabled()
    gc.disable()
    try:
        sceneport.read(str(path))
        assert not gc.isenabled()
    finally:
        gc.enable()

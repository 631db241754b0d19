"""Bad Mitsuba input through the CLI: one line `file:line:col: error: ...`,
exit 1, no traceback, no output folder."""

from __future__ import annotations

import time

import pytest

from cli_errors import convert_bad

HEAD = '<scene version="3.0.0">\n'


BOMB = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
        + "".join(f' <!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">\n' for i in range(1, 10))
        + ']>\n<scene version="3.0.0"><string name="x" value="&lol9;"/></scene>\n')

EXTERNAL = ('<?xml version="1.0"?>\n<!DOCTYPE scene [ <!ENTITY xxe SYSTEM "file:///etc/passwd"> ]>\n'
            '<scene version="3.0.0">&xxe;</scene>\n')

CASES = [
    ("malformed XML", {"scene.xml": HEAD + '  <shape type="sphere">\n  </shap>\n</scene>\n'},
     "scene.xml:3:5: error: malformed XML: mismatched tag"),
    ("unknown plugin", {"scene.xml": HEAD + '  <shape type="sphere">\n    <bsdf type="difuse"/>\n  </shape>\n</scene>\n'},
     "scene.xml:3:5: error: unknown bsdf plugin 'difuse'"),
    ("dangling ref", {"scene.xml": HEAD + '  <shape type="sphere">\n    <ref id="wood"/>\n  </shape>\n</scene>\n'},
     "scene.xml:3:5: error: reference to unknown id 'wood'"),
    ("reference cycle", {"scene.xml": HEAD + '  <bsdf type="twosided" id="a">\n    <ref id="b"/>\n  </bsdf>\n'
                         '  <bsdf type="twosided" id="b">\n    <ref id="a"/>\n  </bsdf>\n</scene>\n'},
     "scene.xml:6:5: error: reference cycle: a -> b -> a"),
    ("entity bomb", {"scene.xml": BOMB},
     "scene.xml:2:1: error: DTDs (<!DOCTYPE>) are not allowed in a scene file (entity expansion and "
     "external entities are refused)"),
    ("external entity", {"scene.xml": EXTERNAL},
     "scene.xml:2:1: error: DTDs (<!DOCTYPE>) are not allowed in a scene file (entity expansion and "
     "external entities are refused)"),
    ("missing mesh", {"scene.xml": HEAD + '  <shape type="obj">\n      <string name="filename" value="meshes/gone.obj"/>\n'
                      '  </shape>\n</scene>\n'},
     "scene.xml:3:7: error: obj: mesh file not found: 'meshes/gone.obj'"),
    ("missing serialized", {"scene.xml": HEAD + '<shape type="serialized"><string name="filename" value="m.serialized"/>'
                            '</shape>\n</scene>\n'},
     "scene.xml:2:26: error: serialized: mesh file not found: 'm.serialized'"),
    ("undefined parameter", {"scene.xml": HEAD + '  <sampler type="independent">\n'
                             '    <integer name="sample_count" value="$spp"/>\n  </sampler>\n</scene>\n'},
     "scene.xml:3:5: error: undefined parameter: $spp (give it with <default> or on the command line)"),
    ("include cycle", {"scene.xml": HEAD + '  <include filename="a.xml"/>\n</scene>\n',
                       "a.xml": HEAD + '\n  <include filename="scene.xml"/>\n</scene>\n'},
     "a.xml:3:3: error: include cycle: scene.xml -> a.xml -> scene.xml"),
    ("error inside an include", {"scene.xml": HEAD + '  <include filename="parts/a.xml"/>\n</scene>\n',
                                 "parts/a.xml": HEAD + '  <bsdf type="diffuse">\n    <float name="x" value="1 2"/>\n'
                                 '  </bsdf>\n</scene>\n'},
     "parts/a.xml:3:5: error: <float name=\"x\">: '1 2' is not one number"),
    ("missing include", {"scene.xml": HEAD + '  <include filename="nope.xml"/>\n</scene>\n'},
     "scene.xml:2:3: error: <include>: file not found: 'nope.xml'"),
    ("bad number", {"scene.xml": HEAD + '  <shape type="sphere">\n    <float name="radius" value="big"/>\n  </shape>\n'
                    '</scene>\n'},
     "scene.xml:3:5: error: <float> value: could not parse 'big' as a number"),
    ("duplicate property", {"scene.xml": HEAD + '  <shape type="sphere">\n    <float name="radius" value="1"/>\n'
                            '    <float name="radius" value="2"/>\n  </shape>\n</scene>\n'},
     "scene.xml:4:5: error: property 'radius' is specified twice in shape 'sphere' (first at line 3)"),
    ("unknown element", {"scene.xml": HEAD + '  <shape type="sphere">\n    <flaot name="radius" value="1"/>\n'
                         '  </shape>\n</scene>\n'},
     "scene.xml:3:5: error: unexpected <flaot> inside <shape>"),
    ("no version", {"scene.xml": '<scene>\n</scene>\n'},
     "scene.xml:1:1: error: <scene> needs a version attribute (e.g. version=\"3.0.0\")"),
    ("wrong property type", {"scene.xml": HEAD + '  <shape type="sphere">\n    <string name="radius" value="1"/>\n'
                             '  </shape>\n</scene>\n'},
     "scene.xml:3:5: error: shape 'sphere': property 'radius' must be float or integer, found <string>"),
]


@pytest.mark.parametrize("files,expected", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gives_one_located_error(tmp_path, files, expected):
    assert convert_bad(tmp_path, files, entry="scene.xml") == expected


def test_entity_bomb_fails_fast(tmp_path):
    """The refusal happens at the DOCTYPE, before any expansion (a billion
    laughs would need gigabytes)."""
    from sceneport.diagnostics import SceneError
    from sceneport.formats.mitsuba.xml import parse_file
    (tmp_path / "bomb.xml").write_text(BOMB)
    t0 = time.perf_counter()
    with pytest.raises(SceneError):
        parse_file(str(tmp_path / "bomb.xml"))
    assert time.perf_counter() - t0 < 0.5

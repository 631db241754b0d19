"""The position-keeping JSON parser shared by the Tungsten and glTF readers."""

from __future__ import annotations

import json
import time

import pytest

from sceneport.diagnostics import LineIndex, SceneError
from sceneport.formats import jsonloc

# a BOM, empty containers, brackets and quotes inside strings, a repeated key,
# a space before ':', escapes, nested lists of objects
TRICKY = ('\ufeff{"a": [], "b": {}, "c": [[1, 2], [3, {"x": "y\\"}{[,:"}], -0, 1e5, true, null],\n'
          ' "a": {"dup": [1]}, "d" :\n  "\\u00e9\\n", "e": [{"k": 1}, {"k": [ ]}], "f": [1.5, -2, 3e-2],\n'
          ' "g": [ "s", 1 ], "h": "key\\\\", "i": {"j": {"k": [[{"l": 0}]]}}}')


def _same(fast, slow):
    """Same values, same types, same offsets everywhere."""
    assert type(fast) is type(slow)
    if isinstance(slow, jsonloc.JObject):
        assert (fast.pos, fast.key_pos, fast.value_pos, list(fast)) == \
               (slow.pos, slow.key_pos, slow.value_pos, list(slow))
        for k in slow:
            _same(fast[k], slow[k])
    elif isinstance(slow, jsonloc.JArray):
        assert (fast.pos, len(fast)) == (slow.pos, len(slow))
        for a, b in zip(fast, slow):
            _same(a, b)
    else:
        assert fast == slow


def _slow(text):
    return jsonloc._slow_parse(text, LineIndex("t.json", text))


def test_positions_match_the_hand_written_parser():
    value, lines, dups = jsonloc.parse(TRICKY, "t.json")
    slow_value, slow_dups = _slow(TRICKY)
    _same(value, slow_value)
    assert dups == slow_dups and [k for _, k in dups] == ["a"]
    # the located answers a reader uses
    assert lines.loc(value.value_pos["d"]).line == 3 and TRICKY[value.value_pos["d"]] == '"'
    assert value["a"] == jsonloc.JArray(0) and value["i"]["j"]["k"][0][0]["l"] == 0
    assert TRICKY[value["i"]["j"]["k"][0][0].key_pos["l"]:].startswith('"l"')


@pytest.mark.parametrize("text, message", [
    ('{"a": 1,\n}', "t.json:2:1: error: invalid JSON: expected a key string"),
    ('{"a": NaN}', "t.json:1:7: error: invalid JSON: unexpected character 'N', expected a value"),
    ('[1, 2] 3', "t.json:1:8: error: invalid JSON: extra data after the document"),
    ('{"a": "b\tc"}', "t.json:1:9: error: invalid JSON: control character in string"),
])
def test_bad_json_keeps_the_worded_located_errors(text, message):
    with pytest.raises(SceneError) as e:
        jsonloc.parse(text, "t.json")
    assert str(e.value) == message


def _big_document() -> str:
    """About 3 MB shaped like a large glTF: many small objects and number lists."""
    nodes = [{"name": f"node_{i}", "mesh": i, "translation": [1.5, 2.0, -3.25], "extras": {"id": i, "on": True}}
             for i in range(7000)]
    accessors = [{"bufferView": i, "componentType": 5126, "count": 24, "type": "VEC3", "max": [1, 1, 1],
                  "min": [-1, -1, -1]} for i in range(5000)]
    return json.dumps({"asset": {"version": "2.0"}, "nodes": nodes, "accessors": accessors,
                       "data": [i * 0.5 for i in range(20000)]}, indent=2)


def test_big_document_same_as_and_faster_than_the_hand_written_parser():
    text = _big_document()
    start = time.process_time()
    value, _, _ = jsonloc.parse(text, "big.json")
    fast = time.process_time() - start
    start = time.process_time()
    slow_value, _ = _slow(text)
    slow = time.process_time() - start
    _same(value, slow_value)
    print(f"{len(text) / 1e6:.1f} MB: {fast:.2f} s against {slow:.2f} s")
    assert fast < slow

"""A small JSON parser that keeps where every key and value was written.

Python's `json` module gives no positions, and the reader must report each
key it does not consume at its line and column (the pbrt-v4 "looked up"
rule). Objects come back as `JObject` (a dict that remembers the offset of
each key and which keys were read), arrays as `JArray` (a list with its
offset). Scalars are plain Python values; their offsets are in the parent's
`value_pos`.

Strict JSON (RFC 8259), plus what Tungsten's rapidjson accepts in its
files: nothing else (no comments, no trailing commas).

Speed: Python's C-backed `json` module parses the values; one regex scan of
the text finds where each object, array, key and value starts, and a walk of
the parsed tree (in document order, the order of the scan) attaches those
offsets. The hand-written parser is kept to report the exact error of bad
input (measured speeds: tests/test_jsonloc.py).
"""

from __future__ import annotations

import gc
import json
import re

from ..diagnostics import LineIndex, SceneError, SourceLoc


class JObject(dict):
    """A JSON object. `key_pos[k]`: offset of key `k`; `value_pos[k]`: of its
    value; `used`: the keys the lowering looked at."""

    def __init__(self, pos: int):
        super().__init__()
        self.pos = pos
        self.key_pos: dict[str, int] = {}
        self.value_pos: dict[str, int] = {}
        self.used: set[str] = set()

    def take(self, key: str, default=None):
        """The value of `key` (marking it consumed), or `default`."""
        if key in self:
            self.used.add(key)
            return self[key]
        return default

    def unused(self) -> list[str]:
        return [k for k in self if k not in self.used]


class JArray(list):
    def __init__(self, pos: int):
        super().__init__()
        self.pos = pos


_NUM = r"-?(?:0|[1-9]\d*)(?:\.\d+)?(?:[eE][-+]?\d+)?"
_FLAT_NUMBERS = re.compile(rf"\[[ \t\n\r]*{_NUM}(?:[ \t\n\r]*,[ \t\n\r]*{_NUM})*[ \t\n\r]*\]")
_WS = re.compile(r"[ \t\n\r]*")
_NUMBER = re.compile(r"-?(?:0|[1-9]\d*)(\.\d+)?([eE][-+]?\d+)?")
_STRING_CHUNK = re.compile(r'[^"\\\x00-\x1f]*')
_ESCAPES = {'"': '"', "\\": "\\", "/": "/", "b": "\b", "f": "\f", "n": "\n", "r": "\r", "t": "\t"}


class _Parser:
    def __init__(self, text: str, lines: LineIndex):
        self.text = text
        self.lines = lines
        self.duplicates: list[tuple[int, str]] = []  # (offset, key) of ignored repeats

    def error(self, offset: int, message: str) -> SceneError:
        return SceneError(message, self.lines.loc(offset))

    def ws(self, i: int) -> int:
        return _WS.match(self.text, i).end()

    def value(self, i: int):
        """Parse a value at `i` (after whitespace); returns (value, end)."""
        t = self.text
        if i >= len(t):
            raise self.error(i, "invalid JSON: unexpected end of file, expected a value")
        c = t[i]
        if c == "{":
            return self.obj(i)
        if c == "[":
            return self.arr(i)
        if c == '"':
            return self.string(i)
        if c == "-" or c.isdigit():
            m = _NUMBER.match(t, i)
            if not m or m.end() == i:
                raise self.error(i, "invalid JSON: malformed number")
            s = m.group(0)
            return (float(s) if (m.group(1) or m.group(2)) else int(s)), m.end()
        for word, val in (("true", True), ("false", False), ("null", None)):
            if t.startswith(word, i):
                return val, i + len(word)
        raise self.error(i, f"invalid JSON: unexpected character {c!r}, expected a value")

    def string(self, i: int):
        t = self.text
        j = i + 1
        parts = []
        while True:
            m = _STRING_CHUNK.match(t, j)
            parts.append(m.group(0))
            j = m.end()
            if j >= len(t):
                raise self.error(i, "invalid JSON: unterminated string")
            c = t[j]
            if c == '"':
                return "".join(parts), j + 1
            if c == "\\":
                e = t[j + 1:j + 2]
                if e in _ESCAPES:
                    parts.append(_ESCAPES[e])
                    j += 2
                elif e == "u" and re.fullmatch(r"[0-9a-fA-F]{4}", t[j + 2:j + 6]):
                    parts.append(chr(int(t[j + 2:j + 6], 16)))
                    j += 6
                else:
                    raise self.error(j, "invalid JSON: bad escape in string")
            else:
                raise self.error(j, "invalid JSON: control character in string")

    def obj(self, i: int):
        t = self.text
        o = JObject(i)
        j = self.ws(i + 1)
        if t.startswith("}", j):
            return o, j + 1
        while True:
            if not t.startswith('"', j):
                raise self.error(j, "invalid JSON: expected a key string" if j < len(t)
                                 else "invalid JSON: unexpected end of file in object")
            kpos = j
            key, j = self.string(j)
            j = self.ws(j)
            if not t.startswith(":", j):
                raise self.error(j, f"invalid JSON: expected ':' after key \"{key}\"")
            j = self.ws(j + 1)
            vpos = j
            val, j = self.value(j)
            if key in o:
                # rapidjson keeps both members; Tungsten's FindMember finds the first
                self.duplicates.append((kpos, key))
            else:
                o[key] = val
                o.key_pos[key] = kpos
                o.value_pos[key] = vpos
            j = self.ws(j)
            if t.startswith(",", j):
                j = self.ws(j + 1)
                continue
            if t.startswith("}", j):
                return o, j + 1
            raise self.error(j, "invalid JSON: expected ',' or '}'" if j < len(t)
                             else "invalid JSON: unexpected end of file in object")

    def arr(self, i: int):
        t = self.text
        a = JArray(i)
        flat = _FLAT_NUMBERS.match(t, i)
        if flat:  # fast path for long number lists (vertex data, matrices)
            a.extend(json.loads(flat.group(0)))
            return a, flat.end()
        j = self.ws(i + 1)
        if t.startswith("]", j):
            return a, j + 1
        while True:
            val, j = self.value(j)
            a.append(val)
            j = self.ws(j)
            if t.startswith(",", j):
                j = self.ws(j + 1)
                continue
            if t.startswith("]", j):
                return a, j + 1
            raise self.error(j, "invalid JSON: expected ',' or ']'" if j < len(t)
                             else "invalid JSON: unexpected end of file in array")


def _slow_parse(text: str, lines: LineIndex):
    """The hand-written parser: slow, but its errors say what was expected."""
    p = _Parser(text, lines)
    i = p.ws(0)
    if text.startswith("\ufeff"):
        i = p.ws(1)
    val, j = p.value(i)
    j = p.ws(j)
    if j != len(text):
        raise p.error(j, "invalid JSON: extra data after the document")
    return val, p.duplicates


# One token per match: a key with its ':' (group 1: a string followed by ':'
# can only be a key), another string (matched so that its contents are
# skipped), a flat list of numbers (one token, so that vertex data costs one
# match), or a bracket. Numbers, true, false and null outside flat lists are
# skipped: their positions come from the parent key's ':'.
_TOKEN = re.compile(r'("[^"\\]*(?:\\.[^"\\]*)*"[ \t\n\r]*:[ \t\n\r]*)|"[^"\\]*(?:\\.[^"\\]*)*"|'
                    + _FLAT_NUMBERS.pattern + r'|[{}\[\]]')


def _scan(text: str) -> list:
    """Containers of a valid document in pre-order: (offset, key offsets,
    value offsets) for an object, (offset, None, None) for an array."""
    records = []
    stack: list = []  # the open containers' records
    keys = values = None  # offset lists of the innermost open object
    for m in _TOKEN.finditer(text):
        if m.lastindex:  # a key
            keys.append(m.start())
            values.append(m.end())
            continue
        start = m.start()
        c = text[start]
        if c == "{":
            rec = (start, [], [])
            records.append(rec)
            stack.append(rec)
            keys, values = rec[1], rec[2]
        elif c == "[":
            records.append((start, None, None))
            if m.end() - start == 1:  # not a flat number list: its items follow
                stack.append(records[-1])
        elif c == "}" or c == "]":
            stack.pop()
            if stack and stack[-1][1] is not None:
                keys, values = stack[-1][1], stack[-1][2]
    return records


class _Pairs(list):
    """An object's (key, value) pairs as json gives them, repeats included."""


class _BadConstant(ValueError):
    pass


def _no_constant(name):
    raise _BadConstant(name)  # NaN, Infinity: not JSON (RFC 8259 section 6)


def _attach(tree, records: list, duplicates: list):
    """The parsed tree rebuilt as JObject/JArray with the scan's offsets."""
    it = iter(records)
    containers = (_Pairs, list)

    def build(v):
        if type(v) is _Pairs:
            pos, key_pos, value_pos = next(it)
            o = JObject(pos)
            # children first, in document order: their records come next in the scan
            values = [build(x) if type(x) in containers else x for _, x in v]
            keys = [k for k, _ in v]
            if len(set(keys)) == len(keys):
                dict.update(o, zip(keys, values))
                o.key_pos = dict(zip(keys, key_pos))
                o.value_pos = dict(zip(keys, value_pos))
                return o
            for k, val, kp, vp in zip(keys, values, key_pos, value_pos):
                if k in o:
                    # rapidjson keeps both members; Tungsten's FindMember finds the first
                    duplicates.append((kp, k))
                else:
                    o[k] = val
                    o.key_pos[k] = kp
                    o.value_pos[k] = vp
            return o
        a = JArray(next(it)[0])
        a.extend([build(x) if type(x) in containers else x for x in v])
        return a

    return build(tree) if type(tree) in containers else tree


def parse(text: str, filename: str) -> tuple[object, LineIndex, list[tuple[int, str]]]:
    """Parse a whole JSON document; raises SceneError with file:line:col.
    Returns the value, the line index and the repeated keys that were ignored."""
    lines = LineIndex(filename, text)
    body = text[1:] if text.startswith("\ufeff") else text
    # Many small containers are made and none is garbage: the cyclic
    # collector's passes would cost a third of the time.
    gc_was_on = gc.isenabled()
    gc.disable()
    try:
        try:
            tree = json.loads(body, object_pairs_hook=_Pairs, parse_constant=_no_constant)
        except (ValueError, RecursionError) as e:
            _slow_parse(text, lines)  # raises the located, worded error
            raise SceneError(f"invalid JSON: {getattr(e, 'msg', e)}",  # not reached for bad JSON
                             lines.loc(getattr(e, "pos", 0))) from None
        duplicates: list[tuple[int, str]] = []
        val = _attach(tree, _scan(text), duplicates)
    finally:
        if gc_was_on:
            gc.enable()
    duplicates.sort()
    return val, lines, duplicates


def loc_of_key(obj: JObject, key: str, lines: LineIndex) -> SourceLoc:
    return lines.loc(obj.key_pos.get(key, obj.pos))


def loc_of_value(obj: JObject, key: str, lines: LineIndex) -> SourceLoc:
    return lines.loc(obj.value_pos.get(key, obj.pos))

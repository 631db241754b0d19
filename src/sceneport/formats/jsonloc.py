"""A small JSON parser that keeps where every key and value was written.

Python's `json` module gives no positions, and the reader must report each
key it does not consume at its line and column (the pbrt-v4 "looked up"
rule). Objects come back as `JObject` (a dict that remembers the offset of
each key and which keys were read), arrays as `JArray` (a list with its
offset). Scalars are plain Python values; their offsets are in the parent's
`value_pos`.

Strict JSON (RFC 8259), plus what Tungsten's rapidjson accepts in its
files: nothing else (no comments, no trailing commas).
"""

from __future__ import annotations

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


def parse(text: str, filename: str) -> tuple[object, LineIndex, list[tuple[int, str]]]:
    """Parse a whole JSON document; raises SceneError with file:line:col.
    Returns the value, the line index and the repeated keys that were ignored."""
    lines = LineIndex(filename, text)
    p = _Parser(text, lines)
    i = p.ws(0)
    if text.startswith("\ufeff"):
        i = p.ws(1)
    val, j = p.value(i)
    j = p.ws(j)
    if j != len(text):
        raise p.error(j, "invalid JSON: extra data after the document")
    return val, lines, p.duplicates


def loc_of_key(obj: JObject, key: str, lines: LineIndex) -> SourceLoc:
    return lines.loc(obj.key_pos.get(key, obj.pos))


def loc_of_value(obj: JObject, key: str, lines: LineIndex) -> SourceLoc:
    return lines.loc(obj.value_pos.get(key, obj.pos))

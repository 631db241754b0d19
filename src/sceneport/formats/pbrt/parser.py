"""pbrt tokenizer and directive parser, shared by pbrt-v3 and pbrt-v4.

The parser turns text into `Directive`s (name, positional arguments, a
`ParamSet`) with source offsets; it knows the syntax of both versions and none
of their semantics (that is `read.py`'s job). `Include` and `Import` are
followed here, relative to the folder of the top-level file, as pbrt does.

Speed: numeric arrays (`[ ... ]` without strings or comments) are parsed in
one call to numpy, which is what makes million-triangle inline meshes cheap.
Files of many small statements (hair, instances, material libraries) go
through `Parser._fast_directive`: a few compiled patterns take a whole
statement (directive word, arguments, `"type name" value` pairs) without
per-token objects. Whatever that path does not recognise (escapes, comments
inside arrays, bad values...) is read again by the token-by-token path, which
is the one that accepts or rejects and locates every error; the fast path only
takes what that path would take, with the same values.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from ...diagnostics import LineIndex, SceneError, SourceLoc

_SKIP = re.compile(r"(?:[ \t\r\n\f\v]+|#[^\n]*)*")
_WORD = re.compile(r'[^\s\[\]"#]+')
_STRING = re.compile(r'"((?:[^"\\\n]|\\.)*)"')
# The fast path's patterns (Parser._fast_directive). Each skips blanks and
# comments first, possessively: backtracking into a long run of blanks after a
# failed match would be exponential.
_WS = r"(?:[ \t\r\n\f\v]++|#[^\n]*+)*+"
_F_WORD = re.compile(_WS + r'([^\s\[\]"#]++)')
_F_STRING = re.compile(_WS + r'"([^"\\\n]*+)"')
_F_NUMBERS = re.compile(_WS + r'\[([^\]\["#]*+)\]')
# "type name", up to its value; then one bracketed string, or one bare string.
# (A bracketed list is found with str.find, as Tokenizer.read_array does: a
# pattern scanning a million-number list would be slower.)
_F_DECL = re.compile(_WS + r'"([^\s"\\]++)[ \t]++([^\s"\\]++)"' + _WS)
_F_ONE_STRING = re.compile(r'\[' + _WS + r'"([^"\\\n]*+)"' + _WS + r'\]')
_F_BARE_STRING = re.compile(r'"([^"\\\n]*+)"')
_F_BARE_WORD = re.compile(r'[^\s\[\]"#]++')
_ESCAPES = {"n": "\n", "t": "\t", "b": "\b", "f": "\f", "r": "\r", "\\": "\\", "'": "'", '"': '"'}

# Parameter types and the kind of value each holds.
NUMERIC_TYPES = {
    "float": 1, "integer": 1, "point2": 2, "vector2": 2, "point3": 3, "vector3": 3,
    "normal3": 3, "normal": 3, "point": 3, "vector": 3, "color": 3, "rgb": 3, "xyz": 3,
}
V3_ONLY_TYPES = {"point", "vector", "color", "xyz"}
V4_ONLY_TYPES = {"point3", "vector3", "normal3"}
_MAY_BE_EMPTY = {"integer", "float", "point3", "point", "normal", "normal3", "point2", "vector3", "vector",
                 "vector2", "string"}
ALL_TYPES = set(NUMERIC_TYPES) | {"bool", "string", "texture", "spectrum", "blackbody"}


@dataclass(eq=False, slots=True)  # slots: one per parameter of files of many statements
class Param:
    """One ``"type name" value`` of a directive.

    `values` is a numpy array for numeric types, a list of str for string,
    texture and file-or-name spectrum values, a list of bool for bool.
    `looked_up` is set by whoever consumes it; what is left unset at the end
    is reported as unused (pbrt-v4's rule).
    """

    type: str
    name: str
    values: object
    offset: int
    lines: LineIndex
    looked_up: bool = False

    @property
    def loc(self) -> SourceLoc:
        return self.lines.loc(self.offset)

    def __len__(self) -> int:
        return len(self.values)

    @property
    def decl(self) -> str:
        return f'"{self.type} {self.name}"'


class ParamSet:
    """The parameters of one directive, looked up by name."""

    def __init__(self, params: list[Param] | None = None):
        self.params: list[Param] = params or []

    def __iter__(self):
        return iter(self.params)

    def __bool__(self):
        return bool(self.params)

    def find(self, name: str, types: tuple[str, ...] | None = None) -> Param | None:
        """The parameter `name` (marked as looked up), or None. A parameter of
        that name but another type is an error, as in pbrt."""
        for p in self.params:
            if p.name == name:
                if types is not None and p.type not in types:
                    raise SceneError(
                        f"parameter {p.decl}: expected type {' or '.join(types)}", p.loc)
                p.looked_up = True
                return p
        return None

    def has(self, name: str) -> bool:
        return any(p.name == name for p in self.params)

    def extend_defaults(self, defaults: "ParamSet") -> "ParamSet":
        """This set plus the parameters of `defaults` it does not override
        (pbrt-v4 ``Attribute``); the Param objects are shared, so a look-up
        through either marks the same parameter."""
        names = {p.name for p in self.params}
        return ParamSet(self.params + [p for p in defaults.params if p.name not in names])

    # -- typed look-ups ----------------------------------------------------

    def _one(self, name: str, types: tuple[str, ...]):
        p = self.find(name, types)
        if p is None:
            return None, None
        if len(p.values) != NUMERIC_TYPES.get(p.type, 1):
            raise SceneError(f"parameter {p.decl}: expected one value, got {len(p.values)}", p.loc)
        return p, p.values[0]

    def float(self, name: str, default=None):
        p, v = self._one(name, ("float",))
        return default if p is None else float(v)

    def int(self, name: str, default=None):
        p, v = self._one(name, ("integer",))
        return default if p is None else int(v)

    def bool(self, name: str, default=None):
        p, v = self._one(name, ("bool",))
        return default if p is None else bool(v)

    def string(self, name: str, default=None):
        p, v = self._one(name, ("string",))
        return default if p is None else v

    def texture(self, name: str):
        p, v = self._one(name, ("texture",))
        return None if p is None else v

    def floats(self, name: str, default=None) -> np.ndarray | None:
        p = self.find(name, ("float",))
        return default if p is None else np.asarray(p.values, dtype=np.float64)

    def ints(self, name: str, default=None) -> np.ndarray | None:
        p = self.find(name, ("integer",))
        return default if p is None else np.asarray(p.values, dtype=np.int64)

    def strings(self, name: str, default=None) -> list[str] | None:
        p = self.find(name, ("string",))
        return default if p is None else list(p.values)

    def vectors(self, name: str, types: tuple[str, ...], width: int) -> np.ndarray | None:
        p = self.find(name, types)
        if p is None:
            return None
        a = np.asarray(p.values, dtype=np.float64)
        if a.size % width:
            raise SceneError(f"parameter {p.decl}: {a.size} values is not a multiple of {width}", p.loc)
        return a.reshape(-1, width)

    def point3(self, name: str, default=None):
        a = self.vectors(name, ("point3", "point"), 3)
        return default if a is None else a[0]

    def unused(self) -> list[Param]:
        return [p for p in self.params if not p.looked_up]


@dataclass(slots=True)
class Directive:
    name: str
    args: list
    params: ParamSet
    offset: int
    lines: LineIndex
    arg_offsets: list = field(default_factory=list)

    @property
    def loc(self) -> SourceLoc:
        return self.lines.loc(self.offset)


# Positional arguments of each directive: a string of kinds, 's' a string, 'n'
# a number, 'N' a bracketed-or-bare list of 16 numbers, 'A' a bracketed list of
# any count of numbers, 'w' a bare word, '?' after a kind: optional, '*' then a
# parameter list. Another syntax of the same tokens (LuxRender's .lxs) gives
# `Parser` its own table.
DIRECTIVES = {
    "AttributeBegin": "", "AttributeEnd": "", "TransformBegin": "", "TransformEnd": "",
    "WorldBegin": "", "WorldEnd": "", "Identity": "", "ReverseOrientation": "", "ObjectEnd": "",
    "Translate": "nnn", "Scale": "nnn", "Rotate": "nnnn", "LookAt": "nnnnnnnnn",
    "Transform": "N", "ConcatTransform": "N", "TransformTimes": "nn",
    "CoordinateSystem": "s", "CoordSysTransform": "s", "NamedMaterial": "s",
    "ObjectBegin": "s", "ObjectInstance": "s", "Include": "s", "Import": "s",
    "ActiveTransform": "w", "ColorSpace": "s", "MediumInterface": "ss?",
    "Camera": "s*", "Sampler": "s*", "Film": "s*", "PixelFilter": "s*", "Integrator": "s*",
    "Accelerator": "s*", "Shape": "s*", "Material": "s*", "LightSource": "s*",
    "AreaLightSource": "s*", "MakeNamedMedium": "s*", "MakeNamedMaterial": "s*",
    "Texture": "sss*", "Option": "*", "Attribute": "s*",
}
V4_ONLY_DIRECTIVES = {"ColorSpace", "Option", "Attribute", "Import"}


class Tokenizer:
    """Tokens of one file: ('word'|'string'|'['|']'|'eof', value, offset)."""

    def __init__(self, text: str, lines: LineIndex):
        self.text = text
        self.lines = lines
        self.pos = 0
        self._peeked = None

    def error(self, message: str, offset: int) -> SceneError:
        return SceneError(message, self.lines.loc(offset))

    def peek(self):
        if self._peeked is None:
            self._peeked = self._next()
        return self._peeked

    def next(self):
        if self._peeked is not None:
            t, self._peeked = self._peeked, None
            return t
        return self._next()

    def _next(self):
        text = self.text
        pos = _SKIP.match(text, self.pos).end()
        if pos >= len(text):
            self.pos = pos
            return ("eof", None, pos)
        c = text[pos]
        if c == "[" or c == "]":
            self.pos = pos + 1
            return (c, c, pos)
        if c == '"':
            m = _STRING.match(text, pos)
            if m is None:
                raise self.error("unterminated string", pos)
            self.pos = m.end()
            s = m.group(1)
            if "\\" in s:
                s = re.sub(r"\\(.)", lambda e: _ESCAPES.get(e.group(1), e.group(1)), s)
            return ("string", s, pos)
        m = _WORD.match(text, pos)
        self.pos = m.end()
        return ("word", m.group(0), pos)

    def read_array(self, open_offset: int, numeric_dtype) -> tuple[object, list[int] | None]:
        """After a '[': the values up to the matching ']'. Numeric arrays take
        the numpy fast path; returns (values, None) then, else (tokens, offsets)."""
        assert self._peeked is None
        text = self.text
        start = self.pos
        end = text.find("]", start)
        if numeric_dtype is not None and end >= 0:
            segment = text[start:end]
            if '"' not in segment and "#" not in segment:
                values = _parse_numbers(segment, numeric_dtype)
                if values is not None:
                    self.pos = end + 1
                    return values, None
        values, offsets = [], []
        while True:
            kind, value, off = self.next()
            if kind == "]":
                return values, offsets
            if kind == "eof":
                raise self.error("unterminated '[': end of file before ']'", open_offset)
            if kind == "[":
                raise self.error("'[' inside an array", off)
            values.append((kind, value))
            offsets.append(off)


def _parse_numbers(segment: str, dtype) -> np.ndarray | None:
    """All numbers of `segment`, or None if anything in it is not a number of
    that dtype (the caller then takes the token path to locate it)."""
    if len(segment) < 512:  # short arrays: cheaper without numpy's text parser
        conv = int if dtype is np.int64 else float
        try:
            return np.array([conv(x) for x in segment.split()], dtype=dtype)
        except ValueError:
            return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return np.fromstring(segment, dtype=dtype, sep=" ")
        except (DeprecationWarning, ValueError):
            return None


class Parser:
    """Parses a pbrt file and the files it includes into `Directive`s.

    `directives` (name -> spec, as `DIRECTIVES`) is the directive set of the
    syntax; `includes` names the directives whose file is parsed in place."""

    def __init__(self, path: str, *, read_text=None, directives: dict[str, str] | None = None,
                 includes: tuple[str, ...] = ("Include", "Import")):
        self.top = os.path.abspath(path)
        self.base_dir = os.path.dirname(self.top)
        self.read_text = read_text or _read_text
        self.directive_specs = DIRECTIVES if directives is None else directives
        self.includes = includes
        self.files: list[str] = []
        self.all_params: list[Param] = []

    def directives(self) -> Iterator[Directive]:
        yield from self._file(self.top, [], None)

    def _file(self, path: str, stack: list[str], include_loc: SourceLoc | None) -> Iterator[Directive]:
        if path in stack:
            chain = " -> ".join(os.path.basename(p) for p in stack + [path])
            raise SceneError(f"include cycle: {chain}", include_loc)
        text = self.read_text(path, include_loc)
        self.files.append(path)
        lines = LineIndex(path, text)
        tok = Tokenizer(text, lines)
        stack = stack + [path]
        fast = self._fast_directive
        pos = 0
        while True:
            d = fast(text, pos, lines)
            if d is not None:
                d, pos = d
            else:  # the token path: what the fast path does not take, and every error
                tok.pos, tok._peeked = pos, None
                kind, value, off = tok.next()
                if kind == "eof":
                    return
                if kind != "word":
                    raise tok.error(f"expected a directive, found {_describe(kind, value)}", off)
                spec = self.directive_specs.get(value)
                if spec is None:
                    raise tok.error(f"unknown directive '{value}'", off)
                d = self._directive(tok, value, spec, off)
                # A parameter list ends on a peeked token: resume before it.
                pos = tok._peeked[2] if tok._peeked is not None else tok.pos
            if d.name in self.includes:
                target = d.args[0]
                full = target if os.path.isabs(target) else os.path.join(self.base_dir, target)
                full = os.path.abspath(full)
                if not os.path.exists(full):
                    raise SceneError(f"{d.name}: file not found: '{target}'", lines.loc(d.arg_offsets[0]))
                yield d  # the reader sees the boundary (Import has its own rules)
                yield from self._file(full, stack, lines.loc(d.arg_offsets[0]))
                continue
            yield d

    def _fast_directive(self, text: str, pos: int, lines: LineIndex):
        """(the Directive at `pos`, the offset after it), or None when the
        statement has anything but plain words, strings without escapes and
        number lists, or is not valid: the token path then reads it (and
        raises its error). Values are made exactly as the token path makes
        them (`_parse_numbers`, `float`, `int`)."""
        m = _F_WORD.match(text, pos)
        if m is None:
            return None
        name = m.group(1)
        spec = self.directive_specs.get(name)
        if spec is None:
            return None
        offset = m.start(1)
        pos = m.end()
        if not spec:  # AttributeBegin, AttributeEnd...: the most frequent statements
            return Directive(name, [], ParamSet(), offset, lines, []), pos
        args, arg_offsets = [], []
        n = len(spec)
        i = 0
        while i < n:
            kind = spec[i]
            if kind == "*":
                break
            optional = i + 1 < n and spec[i + 1] == "?"
            if kind == "s":
                m = _F_STRING.match(text, pos)
                if m is None:
                    if optional and not text.startswith('"', _SKIP.match(text, pos).end()):
                        i += 2
                        continue
                    return None
                args.append(m.group(1))
                arg_offsets.append(m.start(1) - 1)
            elif kind == "w":
                m = _F_WORD.match(text, pos)
                if m is not None:
                    arg_offsets.append(m.start(1))
                else:
                    m = _F_STRING.match(text, pos)
                    if m is None:
                        return None
                    arg_offsets.append(m.start(1) - 1)
                args.append(m.group(1))
            elif kind == "n":
                m = _F_WORD.match(text, pos)
                if m is None:
                    return None
                try:
                    args.append(float(m.group(1)))
                except ValueError:
                    return None
                arg_offsets.append(m.start(1))
            else:  # "N" (16 numbers in brackets) or "A" (any count)
                m = _F_NUMBERS.match(text, pos)
                if m is None:
                    return None
                segment = m.group(1)
                if len(segment) >= 512:  # as _parse_numbers: numpy's text parser, on the token path
                    return None
                try:
                    values = [float(x) for x in segment.split()]
                except ValueError:
                    return None
                if kind == "N" and len(values) != 16:
                    return None
                args.append(values)
                arg_offsets.append(m.start(1) - 1)
            pos = m.end()
            i += 2 if optional else 1
        if not spec.endswith("*"):
            return Directive(name, args, ParamSet(), offset, lines, arg_offsets), pos
        params = []
        match = _F_DECL.match
        while True:
            m = match(text, pos)
            if m is None:
                break
            ptype, pname = m.groups()
            decl_offset = m.start(1) - 1
            pos = m.end()
            numbers = one_string = bare_string = word = None
            c = text[pos:pos + 1]
            if c == "[":
                end = text.find("]", pos)
                if end < 0:
                    return None
                segment = text[pos + 1:end]
                if '"' in segment:
                    v = _F_ONE_STRING.match(text, pos)
                    if v is None:
                        return None
                    one_string, pos = v.group(1), v.end()
                elif "#" in segment:
                    return None
                else:
                    numbers, pos = segment, end + 1
            elif c == '"':
                v = _F_BARE_STRING.match(text, pos)
                if v is None:
                    return None
                bare_string, pos = v.group(1), v.end()
            else:
                v = _F_BARE_WORD.match(text, pos)
                if v is None:
                    return None
                word, pos = v.group(0), v.end()
            numeric = NUMERIC_TYPES.get(ptype)
            if numeric is not None or ptype == "spectrum" or ptype == "blackbody":
                dtype = np.int64 if ptype == "integer" else np.float64
                if numbers is not None:
                    values = _parse_numbers(numbers, dtype)
                    if values is None:
                        return None
                elif word is not None:
                    try:
                        values = np.asarray([int(word) if ptype == "integer" else float(word)], dtype=dtype)
                    except ValueError:
                        return None
                elif ptype == "spectrum":  # a file name or a named spectrum
                    values = [one_string if one_string is not None else bare_string]
                else:
                    return None
                if numeric is not None and len(values) % numeric:
                    return None
            elif ptype == "string" or ptype == "texture":
                if one_string is not None:
                    values = [one_string]
                elif bare_string is not None:
                    values = [bare_string]
                else:
                    return None
            elif ptype == "bool":
                words = numbers.split() if numbers is not None else [
                    one_string if one_string is not None else bare_string if bare_string is not None else word]
                if not words or any(w != "true" and w != "false" for w in words):
                    return None
                values = [w == "true" for w in words]
            else:
                return None
            if len(values) == 0 and ptype not in _MAY_BE_EMPTY:
                return None
            params.append(Param(ptype, pname, values, decl_offset, lines))
        if text.startswith('"', _SKIP.match(text, pos).end()):
            return None  # a parameter this path does not take
        self.all_params.extend(params)
        return Directive(name, args, ParamSet(params), offset, lines, arg_offsets), pos

    def _directive(self, tok: Tokenizer, name: str, spec: str, offset: int) -> Directive:
        args, arg_offsets = [], []
        i = 0
        while i < len(spec):
            kind = spec[i]
            optional = i + 1 < len(spec) and spec[i + 1] == "?"
            if kind == "*":
                break
            if kind == "s":
                k, v, off = tok.peek()
                if k != "string":
                    if optional:
                        i += 2
                        continue
                    raise tok.error(f"{name}: expected a quoted string, found {_describe(k, v)}", off)
                tok.next()
                args.append(v)
                arg_offsets.append(off)
            elif kind == "w":
                k, v, off = tok.next()
                if k not in ("word", "string"):
                    raise tok.error(f"{name}: expected a name, found {_describe(k, v)}", off)
                args.append(v)
                arg_offsets.append(off)
            elif kind == "n":
                k, v, off = tok.next()
                args.append(_number(tok, k, v, off, name))
                arg_offsets.append(off)
            elif kind == "N":
                k, v, off = tok.next()
                if k == "[":
                    vals, offs = tok.read_array(off, np.float64)
                    if offs is not None:
                        vals = [_number(tok, kk, vv, oo, name) for (kk, vv), oo in zip(vals, offs)]
                    vals = list(np.asarray(vals, dtype=np.float64))
                else:
                    vals = [_number(tok, k, v, off, name)]
                    for _ in range(15):
                        k, v, o = tok.next()
                        vals.append(_number(tok, k, v, o, name))
                if len(vals) != 16:
                    raise tok.error(f"{name}: expected 16 numbers, got {len(vals)}", off)
                args.append(vals)
                arg_offsets.append(off)
            elif kind == "A":
                k, v, off = tok.next()
                if k != "[":
                    raise tok.error(f"{name}: expected '[' and a list of numbers, found {_describe(k, v)}", off)
                vals, offs = tok.read_array(off, np.float64)
                if offs is not None:
                    vals = [_number(tok, kk, vv, oo, name) for (kk, vv), oo in zip(vals, offs)]
                args.append([float(x) for x in vals])
                arg_offsets.append(off)
            i += 2 if optional else 1
        params = self._params(tok, name) if spec.endswith("*") else ParamSet()
        return Directive(name, args, params, offset, tok.lines, arg_offsets)

    def _params(self, tok: Tokenizer, directive: str) -> ParamSet:
        params = []
        while True:
            k, v, off = tok.peek()
            if k != "string":
                return ParamSet(params)
            tok.next()
            parts = v.split()
            if len(parts) != 2:
                raise tok.error(f"{directive}: expected a parameter declaration \"type name\", found \"{v}\"", off)
            ptype, pname = parts
            if ptype not in ALL_TYPES:
                raise tok.error(f"{directive}: unknown parameter type '{ptype}' in \"{v}\"", off)
            values = self._param_values(tok, ptype, v, off)
            p = Param(ptype, pname, values, off, tok.lines)
            params.append(p)
            self.all_params.append(p)

    def _param_values(self, tok: Tokenizer, ptype: str, decl: str, decl_off: int):
        numeric = NUMERIC_TYPES.get(ptype)
        dtype = None
        if numeric is not None:
            dtype = np.int64 if ptype == "integer" else np.float64
        elif ptype in ("spectrum", "blackbody"):
            dtype = np.float64
        k, v, off = tok.next()
        if k == "[":
            raw, offsets = tok.read_array(off, dtype)
            if offsets is None:
                values = raw
            else:
                values = [self._scalar(tok, ptype, decl, kk, vv, oo) for (kk, vv), oo in zip(raw, offsets)]
                if dtype is not None and all(not isinstance(x, str) for x in values):
                    values = np.asarray(values, dtype=dtype)
        elif k in ("word", "string"):
            values = [self._scalar(tok, ptype, decl, k, v, off)]
            if dtype is not None and not isinstance(values[0], str):
                values = np.asarray(values, dtype=dtype)
        else:
            raise tok.error(f"parameter \"{decl}\": expected a value, found {_describe(k, v)}", off)
        if numeric is not None and len(values) % numeric:
            raise tok.error(f"parameter \"{decl}\": {len(values)} values is not a multiple of {numeric}", decl_off)
        if len(values) == 0 and ptype not in _MAY_BE_EMPTY:
            raise tok.error(f"parameter \"{decl}\": no values", decl_off)
        return values

    def _scalar(self, tok, ptype, decl, kind, value, off):
        if ptype in ("string", "texture"):
            if kind != "string":
                raise tok.error(f"parameter \"{decl}\": expected a quoted string, found {_describe(kind, value)}", off)
            return value
        if ptype == "bool":
            if value in ("true", "false"):
                return value == "true"
            raise tok.error(f"parameter \"{decl}\": expected true or false, found {_describe(kind, value)}", off)
        if ptype == "spectrum" and kind == "string":
            return value  # a file name or a named spectrum
        if kind != "word":
            raise tok.error(f"parameter \"{decl}\": expected a number, found {_describe(kind, value)}", off)
        try:
            if ptype == "integer":
                return int(value)
            return float(value)
        except ValueError:
            what = "an integer" if ptype == "integer" else "a number"
            raise tok.error(f"parameter \"{decl}\": expected {what}, found '{value}'", off) from None


def _number(tok: Tokenizer, kind: str, value, off: int, directive: str) -> float:
    if kind == "word":
        try:
            return float(value)
        except ValueError:
            pass
    raise tok.error(f"{directive}: expected a number, found {_describe(kind, value)}", off)


def _describe(kind: str, value) -> str:
    if kind == "eof":
        return "end of file"
    if kind == "string":
        return f'"{value}"'
    return f"'{value}'"


def _read_text(path: str, include_loc: SourceLoc | None) -> str:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneError(f"cannot read '{path}': {e.strerror}", include_loc) from None
    if path.endswith(".gz"):
        import gzip
        data = gzip.decompress(data)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise SceneError(f"file is not valid UTF-8 (byte 0x{data[e.start]:02x})",
                         SourceLoc(path, line, col)) from None

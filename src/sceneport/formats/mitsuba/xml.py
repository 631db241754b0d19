"""Mitsuba scene XML: safe parsing, includes, defaults, `$name` substitution,
references, and the plugin tree the lowering (read.py) consumes.

Three stages, as Mitsuba 3's own parser (src/core/parser.cpp):
1. `parse_file`: expat into plain `Element`s with their file:line:col. DTDs,
   entity declarations and external entities are refused outright, so an
   entity-expansion bomb fails at its `<!DOCTYPE`, before any expansion.
2. `load`: `<include>` spliced in place (cycle-checked), `<default>` and `$name`
   substituted in document order (values given by the caller win, as
   Mitsuba's `-D`; a `<default>` only sets a name not yet set, parser.cpp
   TagType::Default), `<path>` folders collected, 0.x property names upgraded
   to snake_case as Mitsuba 3 does (parser.cpp `upgrade_from_v1`).
3. `Plugin`s with typed `Prop`s; `<ref>` resolved by id, cycles refused.

Every `Prop` and nested plugin has a `used` flag: the lowering marks what it
consumes and `unused` lists the rest, with locations (pbrt-v4's `lookedUp`).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from xml.parsers import expat

import numpy as np

from ...diagnostics import SceneError, SourceLoc
from ...scene.spectra import RGB, Blackbody, SampledSpectrum, srgb_to_linear

PLUGIN_TAGS = ("bsdf", "texture", "emitter", "shape", "sensor", "film", "rfilter", "sampler",
               "integrator", "medium", "phase", "volume", "spectrum", "subsurface")
VALUE_TAGS = ("float", "integer", "boolean", "string", "point", "vector", "rgb", "srgb", "color",
              "spectrum", "blackbody", "transform")
TRANSFORM_OPS = ("translate", "rotate", "scale", "matrix", "lookat")


# --------------------------------------------------------------------------- stage 1

@dataclass
class Element:
    tag: str
    attrs: dict[str, str]
    loc: SourceLoc
    children: list["Element"] = field(default_factory=list)
    version: tuple[int, int, int] = (3, 0, 0)  # of the file the element comes from


def _refuse(parser, data: bytes, path: str, what: str, marker: bytes):
    def handler(*_args):
        # Expat reports the event after the declaration's head; point at its '<!'.
        end = max(parser.CurrentByteIndex, 0) + 1
        start = data.rfind(marker, 0, end + len(marker))
        if start < 0:
            loc = SourceLoc(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        else:
            line = data.count(b"\n", 0, start) + 1
            col = start - (data.rfind(b"\n", 0, start) + 1) + 1
            loc = SourceLoc(path, line, col)
        raise SceneError(f"{what} are not allowed in a scene file (entity expansion and external "
                         "entities are refused)", loc)
    return handler


def parse_file(path: str, display: str | None = None) -> Element:
    """The root element of one XML file, every element located."""
    name = display or path
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneError(f"cannot read '{name}': {e.strerror}") from None
    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.StartDoctypeDeclHandler = _refuse(parser, data, name, "DTDs (<!DOCTYPE>)", b"<!DOCTYPE")
    parser.EntityDeclHandler = _refuse(parser, data, name, "entity declarations", b"<!ENTITY")
    parser.ExternalEntityRefHandler = _refuse(parser, data, name, "external entities", b"&")
    stack: list[Element] = []
    roots: list[Element] = []

    def start(tag, attrs):
        el = Element(tag, dict(attrs), SourceLoc(name, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))
        (stack[-1].children if stack else roots).append(el)
        stack.append(el)

    def end(_tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        raise SceneError(f"malformed XML: {expat.errors.messages[e.code]}",
                         SourceLoc(name, e.lineno, e.offset + 1)) from None
    return roots[0]


# --------------------------------------------------------------------------- stage 2

_VERSION = re.compile(r"^\s*(\d+)\.(\d+)(?:\.(\d+))?\s*$")


def _version(root: Element) -> tuple[int, int, int]:
    if root.tag != "scene":
        raise SceneError(f"the root element must be <scene>, found <{root.tag}>", root.loc)
    v = root.attrs.get("version")
    if v is None:
        raise SceneError("<scene> needs a version attribute (e.g. version=\"3.0.0\")", root.loc)
    m = _VERSION.match(v)
    if not m:
        raise SceneError(f"<scene> version '{v}' is not of the form major.minor.patch", root.loc)
    return int(m.group(1)), int(m.group(2)), int(m.group(3) or 0)


def camel_to_snake(name: str) -> str:
    """Mitsuba 3's `camel_to_underscore_case` (parser.cpp): 'intIOR' -> 'int_ior'."""
    out = []
    i = 0
    while i < len(name):
        c = name[i]
        if i > 0 and name[i - 1].islower() and c.isupper():
            out.append("_" + c.lower())
            while i + 1 < len(name) and name[i + 1].isupper():
                i += 1
                out.append(name[i].lower())
        else:
            out.append(c)
        i += 1
    return "".join(out)


_DOLLAR = re.compile(r"(?<!\\)\$([A-Za-z0-9_]+)")


@dataclass
class Document:
    elements: list[Element]  # the children of <scene>, includes spliced in
    version: tuple[int, int, int]  # of the main file
    files: list[str]  # every XML file read
    search_paths: list[str]  # <path> folders, most recent first, then the main file's folder
    main_dir: str
    warnings: list[tuple[str, SourceLoc]] = field(default_factory=list)  # (message, loc): missing <path> folders


def load(path: str, defines: dict[str, str] | None = None) -> Document:
    params: dict[str, str] = dict(defines or {})
    files: list[str] = []
    search: list[str] = []
    warnings: list[tuple[str, SourceLoc]] = []

    def substitute(el: Element):
        # parser.cpp substitute_parameters: every '$name' not escaped as '\\$' is
        # replaced, longest defined names first; a '$' left over is an error.
        for k, v in el.attrs.items():
            if "$" not in v:
                continue
            for name in sorted(params, key=len, reverse=True):
                v = re.sub(r"(?<!\\)\$" + re.escape(name), lambda _m, n=name: params[n], v)
            left = _DOLLAR.search(v)
            if left:
                raise SceneError(f"undefined parameter: ${left.group(1)} (give it with <default> or on "
                                 "the command line)", el.loc)
            el.attrs[k] = v.replace("\\$", "$")

    def expand(file_path: str, display: str, chain: list[str], inc_loc: SourceLoc | None,
               outer: tuple[str, ...] = ()) -> tuple[list, tuple]:
        real = os.path.realpath(file_path)
        if real in chain:
            names = [os.path.basename(c) for c in chain[chain.index(real):]] + [os.path.basename(real)]
            raise SceneError("include cycle: " + " -> ".join(names), inc_loc)
        root = parse_file(file_path, display)
        files.append(file_path)
        version = _version(root)
        out: list[Element] = []
        here = os.path.dirname(file_path)

        def walk(el: Element, top: bool) -> Element | None:
            substitute(el)
            el.version = version
            if el.tag == "default":
                _need(el, "name", "value")
                params.setdefault(el.attrs["name"], el.attrs["value"])
                return None
            if el.tag == "path" and top:
                _need(el, "value")
                folder = el.attrs["value"]
                full = folder if os.path.isabs(folder) else os.path.join(here, folder)
                if not os.path.isdir(full):
                    # Mitsuba 3 refuses this (parser.cpp TagType::Resource); a search
                    # folder that is not there finds nothing, so the reader goes on.
                    warnings.append((f"<path>: folder '{folder}' not found (Mitsuba 3 refuses the scene)", el.loc))
                else:
                    search.insert(0, full)
                return None
            if el.tag == "include":
                _need(el, "filename")
                fn = el.attrs["filename"]
                # mitsuba3 src/core/parser.cpp TagType::Include: the including
                # file's folder is prepended to the resolver, which still has the
                # folders of the files around it (mitsuba-data's participating_media
                # tests include "include/preamble.xml" from include/test-scene-base.xml)
                full = _find(fn, [here, *outer] + search)
                if full is None:
                    raise SceneError(f"<include>: file not found: '{fn}'", el.loc)
                disp = os.path.join(os.path.dirname(display), fn) if not os.path.isabs(fn) else fn
                included, _ = expand(full, os.path.normpath(disp), chain + [real], el.loc, (here, *outer))
                return included  # type: ignore[return-value]
            kids = []
            for c in el.children:
                r = walk(c, False)
                if isinstance(r, list):
                    kids.extend(r)
                elif r is not None:
                    kids.append(r)
            el.children = kids
            if version[0] < 2 and "name" in el.attrs:
                el.attrs["name:written"] = el.attrs["name"]
                el.attrs["name"] = camel_to_snake(el.attrs["name"])
            return el

        for c in root.children:
            r = walk(c, True)
            if isinstance(r, list):
                out.extend(r)
            elif r is not None:
                out.append(r)
        return out, version

    elements, main_version = expand(path, path, [], None)
    main_dir = os.path.dirname(os.path.abspath(path))
    return Document(elements, main_version, files, search, main_dir, warnings)


def _need(el: Element, *attrs: str):
    for a in attrs:
        if a not in el.attrs:
            raise SceneError(f"<{el.tag}> needs a '{a}' attribute", el.loc)


def _find(name: str, folders: list[str]) -> str | None:
    if os.path.isabs(name):
        return name if os.path.exists(name) else None
    for d in folders:
        p = os.path.join(d, name)
        if os.path.exists(p):
            # absolute: the model's file names must not depend on the
            # working directory (the scene's base_dir is absolute)
            return os.path.abspath(p)
    return None


# --------------------------------------------------------------------------- stage 3

@dataclass
class Prop:
    name: str
    kind: str  # float integer boolean string point vector rgb spectrum transform plugin
    value: object
    loc: SourceLoc
    used: bool = False
    written: str = ""  # the name as written (0.x camelCase)


@dataclass
class Plugin:
    tag: str  # bsdf, shape, ...
    type: str
    id: str | None
    loc: SourceLoc
    version: tuple[int, int, int]
    props: dict[str, Prop] = field(default_factory=dict)
    children: list["Plugin"] = field(default_factory=list)  # unnamed nested plugins and refs
    child_used: list[bool] = field(default_factory=list)
    child_locs: list[SourceLoc] = field(default_factory=list)  # of the nested element or the <ref>

    @property
    def v06(self) -> bool:
        return self.version[0] < 2

    def __hash__(self):
        return id(self)

    def __eq__(self, other):
        return self is other

    # --- typed access; each marks the property used

    def get(self, name: str, kinds: tuple[str, ...] | None = None) -> Prop | None:
        p = self.props.get(name)
        if p is None:
            return None
        if kinds is not None and p.kind not in kinds:
            raise SceneError(f"{self.tag} '{self.type}': property '{p.written or name}' must be "
                             f"{' or '.join(kinds)}, found <{p.kind}>", p.loc)
        p.used = True
        return p

    def has(self, name: str) -> bool:
        return name in self.props

    def float(self, name: str, default=None):
        p = self.get(name, ("float", "integer"))
        return default if p is None else float(p.value)

    def int(self, name: str, default=None):
        p = self.get(name, ("integer",))
        return default if p is None else int(p.value)

    def bool(self, name: str, default=None):
        p = self.get(name, ("boolean",))
        return default if p is None else bool(p.value)

    def string(self, name: str, default=None):
        p = self.get(name, ("string",))
        return default if p is None else str(p.value)

    def point(self, name: str, default=None):
        p = self.get(name, ("point", "vector"))
        return default if p is None else np.asarray(p.value, dtype=np.float64)

    def transform(self, name: str, default=None):
        p = self.get(name, ("transform",))
        return default if p is None else p.value

    def child_plugins(self, tag: str) -> list["Plugin"]:
        """Unnamed nested plugins (and unnamed refs) with this tag, marked used."""
        out = []
        for i, c in enumerate(self.children):
            if c.tag == tag:
                self.child_used[i] = True
                out.append(c)
        return out

    def unused(self):
        """(what, loc) of every property and nested plugin nobody consumed."""
        for p in self.props.values():
            if not p.used:
                yield f"property '{p.written or p.name}' of {self.tag} '{self.type}'", p.loc
        for c, u, loc in zip(self.children, self.child_used, self.child_locs):
            if not u:
                yield f"nested {c.tag} '{c.type}' of {self.tag} '{self.type}'", loc


def _floats(text: str, el: Element, what: str) -> list[float]:
    parts = text.replace(",", " ").split()
    try:
        return [float(t) for t in parts]
    except ValueError:
        bad = next(t for t in parts if not _is_float(t))
        raise SceneError(f"<{el.tag}> {what}: could not parse '{bad}' as a number", el.loc) from None


def _is_float(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False


def _xyz(el: Element, default: float) -> np.ndarray:
    """x/y/z attributes, or `value` with one or three numbers (parser.cpp
    expand_value_to_xyz)."""
    if "value" in el.attrs:
        v = _floats(el.attrs["value"], el, "value")
        if len(v) == 1:
            return np.array(v * 3)
        if len(v) != 3:
            raise SceneError(f"<{el.tag}> value must have 1 or 3 numbers, found {len(v)}", el.loc)
        return np.array(v)
    return np.array([_floats(el.attrs.get(a, str(default)), el, a)[0] for a in "xyz"])


def _vec3(el: Element, attr: str, default=None) -> np.ndarray:
    if attr not in el.attrs:
        if default is None:
            raise SceneError(f"<{el.tag}> needs a '{attr}' attribute", el.loc)
        return np.asarray(default, dtype=np.float64)
    v = _floats(el.attrs[attr], el, attr)
    if len(v) != 3:
        raise SceneError(f"<{el.tag}> {attr} must have 3 numbers, found {len(v)}", el.loc)
    return np.array(v)


def look_at(origin, target, up) -> np.ndarray:
    """Mitsuba's `Transform4f::look_at` (include/mitsuba/core/transform.h):
    columns left = cross(up, dir), new up, dir, origin. Camera +x is this
    'left' vector, shown as image left by Mitsuba (see read.py)."""
    d = target - origin
    if np.linalg.norm(d) == 0:
        raise ValueError("origin and target coincide")
    d = d / np.linalg.norm(d)
    left = np.cross(up, d)
    if np.linalg.norm(left) < 1e-12:
        raise ValueError("up is parallel to the viewing direction")
    left /= np.linalg.norm(left)
    new_up = np.cross(d, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, new_up, d, origin
    return m


def _rotate(axis: np.ndarray, angle_deg: float, normalize: bool) -> np.ndarray:
    """Rodrigues' rotation (right-handed). Mitsuba 3 uses the axis as written
    (parser.cpp -> drjit `rotate`, no normalisation: measured against
    mi.ScalarTransform4f.rotate), 0.6 normalises it (libcore/transform.cpp)."""
    n = np.linalg.norm(axis)
    m = np.eye(4)
    if n == 0:
        return m
    a = axis / n if normalize else axis
    s, c = np.sin(np.radians(angle_deg)), np.cos(np.radians(angle_deg))
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m[:3, :3] = c * np.eye(3) + s * k + (1 - c) * np.outer(a, a)  # Rodrigues, right-handed
    return m


def parse_transform(el: Element) -> np.ndarray:
    """A <transform>: each element left-multiplies what came before
    (parser.cpp: `transform = op * transform`)."""
    m = np.eye(4)
    for op in el.children:
        if op.tag == "lookAt" and op.version[0] < 2:
            op.tag = "lookat"  # 0.x files in the wild write <lookAt>; Mitsuba 0.6 takes it
        if op.tag == "translate":
            t = np.eye(4)
            t[:3, 3] = _xyz(op, 0.0)
        elif op.tag == "scale":
            t = np.diag(list(_xyz(op, 1.0)) + [1.0])
        elif op.tag == "rotate":
            if "angle" not in op.attrs:
                raise SceneError("<rotate> needs an 'angle' attribute", op.loc)
            axis = _xyz(op, 0.0)
            if not axis.any():
                raise SceneError("<rotate>: the rotation axis cannot be zero", op.loc)
            t = _rotate(axis, _floats(op.attrs["angle"], op, "angle")[0], op.version[0] < 2)
        elif op.tag == "matrix":
            if "value" not in op.attrs:
                raise SceneError("<matrix> needs a 'value' attribute", op.loc)
            v = _floats(op.attrs["value"], op, "value")
            if len(v) == 16:
                t = np.array(v).reshape(4, 4)  # row-major, as written
            elif len(v) == 9:
                t = np.eye(4)
                t[:3, :3] = np.array(v).reshape(3, 3)
            else:
                raise SceneError(f"<matrix> needs 9 or 16 values, found {len(v)}", op.loc)
        elif op.tag == "lookat":
            origin = _vec3(op, "origin")
            target = _vec3(op, "target")
            d = target - origin
            up = _vec3(op, "up", _any_perpendicular(d))
            try:
                t = look_at(origin, target, up)
            except ValueError as e:
                raise SceneError(f"<lookat>: {e}", op.loc) from None
        else:
            raise SceneError(f"<{op.tag}> is not a transform operation (expected one of "
                             f"{', '.join(TRANSFORM_OPS)})", op.loc)
        m = t @ m
    return m


def _any_perpendicular(d: np.ndarray) -> np.ndarray:
    # Mitsuba 3 picks up with coordinate_system(dir) when 'up' is omitted.
    d = d / (np.linalg.norm(d) or 1.0)
    a = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
    return np.cross(d, a)


def _spectrum_value(el: Element, resolve):
    """<spectrum value="..."> (constant, or 'lambda:value' pairs) or
    filename="x.spd"; <blackbody temperature=... scale=...> (0.x)."""
    if el.tag == "blackbody":
        _need(el, "temperature")
        t = el.attrs["temperature"].strip().rstrip("kK")
        kelvin = _floats(t, el, "temperature")[0]
        scale = _floats(el.attrs.get("scale", "1"), el, "scale")[0]
        return Blackbody(kelvin, "none"), scale
    if "filename" in el.attrs:
        full = resolve(el.attrs["filename"], el.loc)
        try:
            with open(full, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise SceneError(f"cannot read spectrum file '{el.attrs['filename']}': {e}", el.loc) from None
        lam, val = [], []
        for ln in text.splitlines():
            ln = ln.split("#", 1)[0].strip()
            if not ln:
                continue
            nums = _floats(ln, el, f"in '{el.attrs['filename']}'")
            if len(nums) != 2:
                raise SceneError(f"spectrum file '{el.attrs['filename']}': expected 'wavelength value' "
                                 f"lines, found '{ln}'", el.loc)
            lam.append(nums[0])
            val.append(nums[1])
        return SampledSpectrum(tuple(lam), tuple(val), source_file=el.attrs["filename"]), 1.0
    _need(el, "value")
    text = el.attrs["value"]
    if ":" in text:
        lam, val = [], []
        for pair in [t for t in re.split(r"[\s,]+", text.strip()) if t]:
            if pair.count(":") != 1:
                raise SceneError(f"<spectrum> value: '{pair}' is not a 'wavelength:value' pair", el.loc)
            a, b = pair.split(":")
            lam.append(_floats(a, el, "wavelength")[0])
            val.append(_floats(b, el, "value")[0])
        return SampledSpectrum(tuple(lam), tuple(val)), 1.0
    v = _floats(text, el, "value")
    if len(v) == 1:
        return v[0], 1.0
    if len(v) == 3 and el.version[0] < 2:
        # 0.6's default build has SPECTRUM_SAMPLES = 3: the three samples are linear RGB.
        return RGB(*v), 1.0
    raise SceneError(f"<spectrum> value: give one number or 'wavelength:value' pairs, found {len(v)} numbers "
                     "(0.x equally spaced spectra are not supported)", el.loc)


def _colour(el: Element):
    _need(el, "value")
    v = _floats(el.attrs["value"], el, "value")
    if len(v) == 1:
        v = v * 3
    if len(v) != 3:
        raise SceneError(f"<{el.tag}> needs 1 or 3 numbers, found {len(v)}", el.loc)
    if el.tag == "srgb":
        # 0.x <srgb>: sRGB-encoded, linearised here (IEC 61966-2-1).
        v = [srgb_to_linear(x) for x in v]
    return RGB(*v)


def _hex(el: Element):
    t = el.attrs.get("value", "")
    if t.startswith("#") and len(t) == 7:
        try:
            return RGB(*(srgb_to_linear(int(t[i:i + 2], 16) / 255.0) for i in (1, 3, 5)))
        except ValueError:
            pass
    return None


class Builder:
    """Elements to plugins, with ids; then refs resolved and cycles refused."""

    def __init__(self, resolve):
        self.resolve = resolve
        self.ids: dict[str, Plugin] = {}
        self.refs: list[tuple[Plugin, int | str, str, SourceLoc]] = []  # owner, slot, id, loc

    def build(self, elements: list[Element]) -> list[Plugin]:
        top = []
        for el in elements:
            if el.tag == "ref":
                raise SceneError("<ref> at the top of the scene refers to nothing", el.loc)
            if el.tag == "alias":
                _need(el, "id", "as")
                self.refs.append((None, el.attrs["as"], el.attrs["id"], el.loc))
                continue
            if el.tag not in PLUGIN_TAGS:
                raise SceneError(f"unexpected <{el.tag}> at the top of the scene", el.loc)
            top.append(self.plugin(el))
        self._resolve()
        self._check_cycles(top)
        return top

    def plugin(self, el: Element) -> Plugin:
        if "type" not in el.attrs:
            raise SceneError(f"<{el.tag}> needs a 'type' attribute", el.loc)
        p = Plugin(el.tag, el.attrs["type"], el.attrs.get("id"), el.loc, el.version)
        if p.id is not None:
            if p.id in self.ids:
                raise SceneError(f"id '{p.id}' is defined twice (first at {self.ids[p.id].loc})", el.loc)
            self.ids[p.id] = p
        for c in el.children:
            name = c.attrs.get("name")
            if c.tag == "ref":
                _need(c, "id")
                if name is None:
                    p.children.append(None)  # filled by _resolve
                    p.child_used.append(False)
                    p.child_locs.append(c.loc)
                    self.refs.append((p, len(p.children) - 1, c.attrs["id"], c.loc))
                else:
                    self._add(p, Prop(name, "plugin", None, c.loc), c)
                    self.refs.append((p, name, c.attrs["id"], c.loc))
                continue
            if c.tag in PLUGIN_TAGS and "type" in c.attrs:
                child = self.plugin(c)
                if name is None:
                    p.children.append(child)
                    p.child_used.append(False)
                    p.child_locs.append(c.loc)
                else:
                    self._add(p, Prop(name, "plugin", child, c.loc), c)
                continue
            if c.tag not in VALUE_TAGS:
                raise SceneError(f"unexpected <{c.tag}> inside <{el.tag}>", c.loc)
            if name is None:
                raise SceneError(f"<{c.tag}> inside <{el.tag}> needs a 'name' attribute", c.loc)
            self._add(p, self.value(c), c)
        return p

    def _add(self, p: Plugin, prop: Prop, el: Element):
        if prop.name in p.props:
            raise SceneError(f"property '{prop.name}' is specified twice in {p.tag} '{p.type}' "
                             f"(first at line {p.props[prop.name].loc.line})", el.loc)
        prop.written = el.attrs.get("name:written", prop.name)
        p.props[prop.name] = prop

    def value(self, c: Element) -> Prop:
        name, tag = c.attrs["name"], c.tag
        if tag == "transform":
            return Prop(name, "transform", parse_transform(c), c.loc)
        if tag in ("point", "vector"):
            return Prop(name, tag, _xyz(c, 0.0), c.loc)
        if tag in ("rgb", "srgb", "color"):
            return Prop(name, "rgb", _hex(c) or _colour(c), c.loc)
        if tag in ("spectrum", "blackbody"):
            v, s = _spectrum_value(c, self.resolve)
            return Prop(name, "spectrum", (v, s), c.loc)
        _need(c, "value")
        text = c.attrs["value"]
        if tag == "float":
            return Prop(name, "float", _floats(text, c, "value")[0] if _single(text) else _bad(c), c.loc)
        if tag == "integer":
            try:
                return Prop(name, "integer", int(text.strip()), c.loc)
            except ValueError:
                raise SceneError(f"<integer name=\"{name}\">: '{text}' is not an integer", c.loc) from None
        if tag == "boolean":
            t = text.strip().lower()
            if t not in ("true", "false"):
                raise SceneError(f"<boolean name=\"{name}\">: '{text}' is not true or false", c.loc)
            return Prop(name, "boolean", t == "true", c.loc)
        return Prop(name, "string", text, c.loc)

    def _resolve(self):
        for owner, slot, target, loc in self.refs:
            p = self.ids.get(target)
            if p is None:
                raise SceneError(f"reference to unknown id '{target}'", loc)
            if owner is None:  # <alias id= as=>
                self.ids.setdefault(slot, p)
            elif isinstance(slot, int):
                owner.children[slot] = p
            else:
                owner.props[slot].value = p

    def _check_cycles(self, top: list[Plugin]):
        state: dict[int, int] = {}  # 1 visiting, 2 done
        path: list[Plugin] = []

        def visit(p: Plugin, via: SourceLoc | None):
            s = state.get(id(p))
            if s == 2:
                return
            if s == 1:
                names = [q.id or q.type for q in path[path.index(p):]] + [p.id or p.type]
                raise SceneError("reference cycle: " + " -> ".join(names), via)
            state[id(p)] = 1
            path.append(p)
            for c, loc in _edges(p):
                visit(c, loc)
            path.pop()
            state[id(p)] = 2

        for p in top:
            visit(p, p.loc)


def _edges(p: Plugin):
    for pr in p.props.values():
        if pr.kind == "plugin":
            yield pr.value, pr.loc
    yield from zip(p.children, p.child_locs)


def _single(text: str) -> bool:
    return len(text.replace(",", " ").split()) == 1


def _bad(c: Element):
    raise SceneError(f"<float name=\"{c.attrs['name']}\">: '{c.attrs['value']}' is not one number", c.loc)

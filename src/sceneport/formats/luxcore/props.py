"""LuxCore property files (.cfg, .scn): ``name = value value ...`` per line.

The syntax is luxrays' `Properties::SetFromStream` (src/luxrays/utils/
properties.cpp): one property per line, ``#`` starts a comment, values are
separated by blanks, a value in double quotes may hold blanks. A name defined
twice keeps the last value (the file is read in order into one map).

Every `Prop` remembers where it was written and whether the lowering looked
at it (pbrt-v4's ``lookedUp`` flag), so that whatever nobody used is reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ...diagnostics import Diagnostics, SceneError, SourceLoc

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


@dataclass
class Prop:
    name: str
    values: list[str]
    quoted: list[bool]
    loc: SourceLoc  # of the name
    value_locs: list[SourceLoc] = field(default_factory=list)
    used: bool = False

    def value_loc(self, i: int = 0) -> SourceLoc:
        return self.value_locs[i] if i < len(self.value_locs) else self.loc


def _tokens(line: str, start: int, file: str, lineno: int):
    """Values of one line from column `start`: (text, quoted, column)."""
    out = []
    i, n = start, len(line)
    while i < n:
        c = line[i]
        if c in " \t\r":
            i += 1
        elif c == "#":
            break
        elif c == '"':
            j = line.find('"', i + 1)
            if j < 0:
                raise SceneError("unterminated string", SourceLoc(file, lineno, i + 1))
            out.append((line[i + 1:j], True, i + 1))
            i = j + 1
        else:
            j = i
            while j < n and line[j] not in " \t\r\"#":
                j += 1
            out.append((line[i:j], False, i + 1))
            i = j
    return out


def parse(text: str, file: str, props: "Properties | None" = None) -> "Properties":
    """Parse `text` (the content of `file`) into `props` (a new set if None)."""
    props = props if props is not None else Properties()
    for lineno, line in enumerate(text.split("\n"), 1):
        stripped = line.lstrip(" \t\r")
        if not stripped or stripped.startswith("#"):
            continue
        col = len(line) - len(stripped) + 1
        eq = line.find("=")
        hash_at = line.find("#")
        if eq < 0 or (0 <= hash_at < eq):
            raise SceneError(f"expected 'name = value', found '{stripped.rstrip()[:40]}'",
                             SourceLoc(file, lineno, col))
        name = line[col - 1:eq].strip()
        if not name:
            raise SceneError("property without a name before '='", SourceLoc(file, lineno, col))
        if not _NAME.match(name):
            raise SceneError(f"invalid property name '{name}'", SourceLoc(file, lineno, col))
        toks = _tokens(line, eq + 1, file, lineno)
        if not toks:
            raise SceneError(f"property '{name}' has no value", SourceLoc(file, lineno, eq + 1))
        prop = Prop(name, [t[0] for t in toks], [t[1] for t in toks], SourceLoc(file, lineno, col),
                    [SourceLoc(file, lineno, t[2]) for t in toks])
        props.add(prop)
    return props


class Properties:
    """Properties by name, in file order, with lookup tracking."""

    def __init__(self):
        self.by_name: dict[str, Prop] = {}
        self.overridden: list[tuple[Prop, Prop]] = []  # (earlier, later) definitions of one name

    def add(self, prop: Prop) -> None:
        old = self.by_name.pop(prop.name, None)
        if old is not None:
            self.overridden.append((old, prop))
        self.by_name[prop.name] = prop

    def __contains__(self, name: str) -> bool:
        return name in self.by_name

    def get(self, name: str) -> Prop | None:
        p = self.by_name.get(name)
        if p is not None:
            p.used = True
        return p

    def names(self, prefix: str) -> list[str]:
        """The distinct next name components after `prefix` (e.g. material
        names after ``scene.materials.``), in order of first appearance."""
        seen: dict[str, None] = {}
        for name in self.by_name:
            if name.startswith(prefix):
                rest = name[len(prefix):]
                seen.setdefault(rest.split(".", 1)[0], None)
        return list(seen)

    def with_prefix(self, prefix: str) -> list[Prop]:
        return [p for n, p in self.by_name.items() if n.startswith(prefix)]

    def report(self, diagnostics: Diagnostics, fmt: str = "luxcore") -> None:
        for old, new in self.overridden:
            diagnostics.add("duplicate", f"'{old.name}' is defined again at {new.loc}; the later value is used",
                            old.loc, "note", (fmt,))
        for p in self.by_name.values():
            if not p.used:
                diagnostics.add("unused-parameter", f"property '{p.name}' is not used", p.loc, "warning", (fmt,))

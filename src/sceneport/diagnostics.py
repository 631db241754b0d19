"""Diagnostics: what a conversion consumed, approximated, lost or refused.

Every event is one `Diagnostic` with a stable `code`; readers and writers never
print. Fatal problems raise `SceneError`, which carries the same location.
The CLI formats both as ``file:line:col: severity[code]: message``.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Iterable

# Stable codes. A code is part of the public interface (JSON reports, --strict).
CODES = {
    "unused-parameter": "a parameter of the source was not consumed by the lowering",
    "unknown-type": "a type (material, shape, light, ...) the model does not know; kept as unknown",
    "approximated": "the target cannot express this exactly; an approximation was written",
    "dropped": "the target cannot hold this at all; it was not written",
    "unsupported": "the reader does not support this construct yet",
    "missing-file": "a file the scene refers to does not exist",
    "deprecated": "a construct the renderer accepts but warns about",
    "invalid-value": "a value out of the renderer's range, replaced by its default or clamped",
    "duplicate": "a name defined twice; the renderer's rule decides which wins",
    "undefined-reference": "a name used before or without its definition",
    "asset": "a file was converted or copied for the target",
}

SEVERITIES = ("note", "warning", "error")


@dataclass(frozen=True)
class SourceLoc:
    """A place in a source file: 1-based line and column."""

    file: str
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        if self.line <= 0:
            return self.file
        return f"{self.file}:{self.line}:{self.col}"


class LineIndex:
    """Maps character offsets of one text to (line, col) lazily.

    Tokenizers keep plain offsets (cheap for million-number arrays); only the
    tokens that end up in a diagnostic pay for the line lookup.
    """

    def __init__(self, file: str, text: str):
        self.file = file
        self._text = text
        self._starts: list[int] | None = None

    def loc(self, offset: int) -> SourceLoc:
        if self._starts is None:
            starts = [0]
            find = self._text.find
            i = find("\n")
            while i >= 0:
                starts.append(i + 1)
                i = find("\n", i + 1)
            self._starts = starts
        line = bisect.bisect_right(self._starts, offset)
        return SourceLoc(self.file, line, offset - self._starts[line - 1] + 1)


@dataclass
class Diagnostic:
    code: str
    message: str
    severity: str = "warning"
    loc: SourceLoc | None = None
    formats: tuple[str, ...] = ()

    def __str__(self) -> str:
        where = f"{self.loc}: " if self.loc else ""
        return f"{where}{self.severity}[{self.code}]: {self.message}"

    def to_json(self) -> dict:
        d = {"code": self.code, "severity": self.severity, "message": self.message}
        if self.loc:
            d["file"], d["line"], d["column"] = self.loc.file, self.loc.line, self.loc.col
        if self.formats:
            d["formats"] = list(self.formats)
        return d


@dataclass
class Diagnostics:
    """An ordered collection of diagnostics; one per read or write."""

    items: list[Diagnostic] = field(default_factory=list)

    def add(self, code: str, message: str, loc: SourceLoc | None = None,
            severity: str = "warning", formats: Iterable[str] = ()) -> Diagnostic:
        assert code in CODES, code
        d = Diagnostic(code, message, severity, loc, tuple(formats))
        self.items.append(d)
        return d

    def extend(self, other: "Diagnostics | Iterable[Diagnostic]") -> None:
        self.items.extend(other.items if isinstance(other, Diagnostics) else other)

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def by_code(self, code: str) -> list[Diagnostic]:
        return [d for d in self.items if d.code == code]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for d in self.items:
            out[d.code] = out.get(d.code, 0) + 1
        return out


class SceneError(Exception):
    """A fatal problem in the input (or in a write), with its location."""

    def __init__(self, message: str, loc: SourceLoc | None = None, code: str = "error"):
        super().__init__(message)
        self.message = message
        self.loc = loc
        self.code = code

    def __str__(self) -> str:
        where = f"{self.loc}: " if self.loc else ""
        return f"{where}error: {self.message}"

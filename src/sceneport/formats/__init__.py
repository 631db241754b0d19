"""The format registry: names, extensions, content sniffers, readers, writers.

Each format module registers itself here; `get_format` fails with a named
error listing what exists (pandoc's `getReader`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..diagnostics import SceneError


@dataclass
class Format:
    name: str
    extensions: tuple[str, ...]
    description: str
    read: Callable | None = None  # (path, diagnostics) -> Scene
    write: Callable | None = None  # (scene, Output, diagnostics, main_name) -> main name
    sniff: Callable[[str], bool] | None = None  # (first bytes as text) -> bool
    status: dict = field(default_factory=dict)  # what it supports today, for `formats` and the README


FORMATS: dict[str, Format] = {}


def register(fmt: Format) -> Format:
    FORMATS[fmt.name] = fmt
    return fmt


def get_format(name: str) -> Format:
    _load(_PACKAGE_OF_FORMAT.get(name))
    f = FORMATS.get(name)
    if f is None:
        _load()
        f = FORMATS.get(name)
    if f is None:
        raise SceneError(f"unknown format '{name}' (known: {', '.join(sorted(FORMATS))})")
    return f


def detect_format(path: str) -> Format:
    """The format of `path`: by extension, then confirmed or decided by content."""
    lower = path.lower()
    for ext, packages in _PACKAGES_OF_EXTENSION.items():
        if lower.endswith(ext):
            for package in packages:
                _load(package)
    candidates = [f for f in FORMATS.values() if any(lower.endswith(e) for e in f.extensions) and f.read]
    if len(candidates) == 1:
        return candidates[0]
    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 16).decode("utf-8", errors="replace")
    except OSError as e:
        raise SceneError(f"cannot read '{path}': {e.strerror}") from None
    if not candidates:
        _load()
    pool = candidates or [f for f in FORMATS.values() if f.read]
    for f in pool:
        if f.sniff and f.sniff(head):
            return f
    if candidates:
        return candidates[0]
    raise SceneError(f"cannot tell the format of '{path}'; name it with -f "
                     f"(readable: {', '.join(sorted(n for n, f in FORMATS.items() if f.read))})")


# Each package registers its formats when imported. Only the package a
# command needs is imported (each costs start-up time); a package not written
# yet is skipped, so that formats can land one at a time.
_PACKAGES = ("pbrt", "mitsuba", "luxcore", "luxrender", "tungsten", "gltf")
_PACKAGE_OF_FORMAT = {"pbrt-v3": "pbrt", "pbrt-v4": "pbrt", "mitsuba-0.6": "mitsuba",
                      "mitsuba-3": "mitsuba", "luxcore": "luxcore", "luxrender": "luxrender",
                      "tungsten": "tungsten", "gltf": "gltf"}
_PACKAGES_OF_EXTENSION = {".pbrt": ("pbrt",), ".pbrt.gz": ("pbrt",), ".xml": ("mitsuba",),
                          ".cfg": ("luxcore",), ".scn": ("luxcore",), ".lxs": ("luxrender",),
                          ".lxm": ("luxrender",), ".lxo": ("luxrender",), ".lxv": ("luxrender",),
                          ".json": ("tungsten", "gltf"), ".gltf": ("gltf",), ".glb": ("gltf",)}
_loaded: set[str] = set()


def _load(package: str | None = None) -> None:
    """Import `package` (every package when None) so that it registers."""
    import importlib
    import importlib.util
    for name in (_PACKAGES if package is None else (package,)):
        if name not in _loaded:
            _loaded.add(name)
            if importlib.util.find_spec(f"{__name__}.{name}") is not None:
                importlib.import_module(f"{__name__}.{name}")


def readable() -> list[str]:
    _load()
    return sorted(n for n, f in FORMATS.items() if f.read)


def writable() -> list[str]:
    _load()
    return sorted(n for n, f in FORMATS.items() if f.write)

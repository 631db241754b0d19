"""sceneport: convert scenes between physically based renderers through one
canonical scene model."""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["read", "write", "convert", "dry_run", "verify", "Scene", "SceneError", "StrictError", "Diagnostic",
           "Diagnostics", "SourceLoc", "WriteResult", "ConversionResult", "__version__"]

# The public names are imported on first use (PEP 562), so that `import
# sceneport` and the command line's start do not pay for numpy and the scene
# model before a command needs them.
_LAZY = {
    "read": "api", "write": "api", "convert": "api", "dry_run": "api", "StrictError": "api",
    "WriteResult": "api", "ConversionResult": "api",
    "Diagnostic": "diagnostics", "Diagnostics": "diagnostics", "SceneError": "diagnostics",
    "SourceLoc": "diagnostics",
    "Scene": "scene",
}

if TYPE_CHECKING:
    from .api import ConversionResult, StrictError, WriteResult, convert, dry_run, read, write
    from .diagnostics import Diagnostic, Diagnostics, SceneError, SourceLoc
    from .scene import Scene


def __getattr__(name: str):
    import importlib
    import importlib.util
    module = _LAZY.get(name)
    if module is None:
        # `sceneport.scene` etc. without importing it first, as when this
        # package imported them eagerly.
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'sceneport' has no attribute '{name}'")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

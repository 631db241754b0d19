"""sceneport: convert scenes between physically based renderers through one
canonical scene model."""

from .api import ConversionResult, StrictError, WriteResult, convert, dry_run, read, write
from .diagnostics import Diagnostic, Diagnostics, SceneError, SourceLoc
from .scene import Scene

__version__ = "0.1.0"

__all__ = ["read", "write", "convert", "dry_run", "Scene", "SceneError", "StrictError", "Diagnostic",
           "Diagnostics", "SourceLoc", "WriteResult", "ConversionResult", "__version__"]

"""Compare two canonical scenes field by field, within a float tolerance.

`diff(a, b)` lists the paths that differ ("materials.Floor.reflectance.r:
0.5 != 0.6"); an empty list means equal. Fields that describe where a scene
came from (base folder, source format, file names of assets) are not part of
its content and are skipped.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sceneport.scene.shapes import MeshData

SKIP = {"base_dir", "source_format", "source_files", "diagnostics", "source_file", "filename_source"}


def diff(a, b, path: str = "", rtol: float = 1e-5, atol: float = 1e-6) -> list[str]:
    out: list[str] = []
    _diff(a, b, path, rtol, atol, out)
    return out


def _close(x: float, y: float, rtol: float, atol: float) -> bool:
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= atol + rtol * max(abs(x), abs(y))


def _diff(a, b, path, rtol, atol, out):
    if len(out) > 50:
        return
    if isinstance(a, MeshData) or isinstance(b, MeshData):
        if not (isinstance(a, MeshData) and isinstance(b, MeshData)):
            out.append(f"{path}: {type(a).__name__} != {type(b).__name__}")
            return
        for f in MeshData._FIELDS:
            _diff(getattr(a, f), getattr(b, f), f"{path}.{f}", rtol, atol, out)
        return
    if isinstance(a, (int, float, np.floating, np.integer)) and isinstance(b, (int, float, np.floating, np.integer)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if not _close(float(a), float(b), rtol, atol):
            out.append(f"{path}: {a!r} != {b!r}")
        return
    from sceneport.scene.spectra import RGB
    if isinstance(a, RGB) and isinstance(b, (int, float)) and not isinstance(b, bool):
        b = RGB(b, b, b)  # a float is a constant grey (spectra.py)
    if isinstance(b, RGB) and isinstance(a, (int, float)) and not isinstance(a, bool):
        a = RGB(a, a, a)
    if type(a) is not type(b):
        if not (isinstance(a, (list, tuple, np.ndarray)) and isinstance(b, (list, tuple, np.ndarray))):
            out.append(f"{path}: {type(a).__name__} {a!r:.60} != {type(b).__name__} {b!r:.60}")
            return
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape and x.size == y.size:
            x = x.reshape(y.shape)
        if x.shape != y.shape:
            out.append(f"{path}: shape {x.shape} != {y.shape}")
        elif x.dtype.kind in "fiu" and y.dtype.kind in "fiu":
            if not np.allclose(x.astype(np.float64), y.astype(np.float64), rtol=rtol, atol=atol):
                k = int(np.argmax(np.abs(x.astype(np.float64) - y.astype(np.float64))))
                out.append(f"{path}: arrays differ (at flat index {k}: {x.reshape(-1)[k]} != {y.reshape(-1)[k]})")
        elif not np.array_equal(x, y):
            out.append(f"{path}: arrays differ")
        return
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            if f.name in SKIP:
                continue
            _diff(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}" if path else f.name, rtol, atol, out)
        return
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b), key=str):
            if k not in a or k not in b:
                out.append(f"{path}[{k!r}]: only in {'first' if k in a else 'second'}")
            else:
                _diff(a[k], b[k], f"{path}[{k!r}]", rtol, atol, out)
        return
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{path}[{i}]", rtol, atol, out)
        return
    if a != b:
        out.append(f"{path}: {a!r:.80} != {b!r:.80}")

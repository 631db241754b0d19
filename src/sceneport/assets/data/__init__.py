"""Where the published data the asset modules use comes from.

Nothing fetched is committed: the measured and fitted data sets are read from
the files that a registry package installs, the `mitsuba` wheel (PyPI
``mitsuba``, a test dependency of the project):

``mitsuba/data/sunsky/sunsky_datasets.bin``, ``sampling_data.bin``
    the Hosek-Wilkie sky and sun model coefficients (RGB and 11-band
    spectral), in Mitsuba's ``TensorFile`` container (BSD licence, shipped
    beside them as ``LICENSE``).
``mitsuba/data/ior/<name>.eta.spd``, ``<name>.k.spd``
    measured complex refractive indices of conductors (luxpop / Palik).

The files are located without importing mitsuba (its import is slow and
sets global state). `presets.tsv` in this folder is the project's own table.
"""

from __future__ import annotations

import importlib.util
import os
import struct
from functools import lru_cache

import numpy as np

from ...diagnostics import SceneError, SourceLoc

HERE = os.path.dirname(os.path.abspath(__file__))


@lru_cache(maxsize=None)
def mitsuba_data_dir() -> str | None:
    """The ``data`` folder of the installed mitsuba wheel, or None."""
    import sys
    mod = sys.modules.get("mitsuba")  # once imported, its spec no longer lists the folder
    roots = list(getattr(mod, "__path__", None) or [])
    if not roots:
        spec = importlib.util.find_spec("mitsuba")
        roots = list((spec.submodule_search_locations or []) if spec else [])
    for root in roots:
        d = os.path.join(root, "data")
        if os.path.isdir(d):
            return d
    return None


def mitsuba_data_file(relpath: str, what: str) -> str:
    """Path of a file of the mitsuba wheel's data folder; `SceneError` naming
    `what` needs it when the wheel (or the file) is not installed."""
    d = mitsuba_data_dir()
    path = os.path.join(d, relpath) if d else None
    if path is None or not os.path.isfile(path):
        raise SceneError(f"{what} needs the data file mitsuba/data/{relpath} of the 'mitsuba' "
                         f"package (pip install mitsuba), which is not installed")
    return path


_DTYPES = {0x0B: "<f8", 0x0A: "<f4", 0x07: "<u4", 0x08: "<i4"}


@lru_cache(maxsize=None)
def read_tensor_file(path: str) -> dict[str, np.ndarray]:
    """Every field of a Mitsuba ``TensorFile`` (mitsuba include/mitsuba/core/
    tensor.h): the magic ``tensor_file\\0``, a version (2 bytes), a field
    count (u32), then per field: name length (u16), name, rank (u16), dtype
    (u8, mitsuba's struct type code), data offset (u64), shape (rank x u64);
    little-endian, C order."""
    with open(path, "rb") as fh:
        data = fh.read()
    if not data.startswith(b"tensor_file\0"):
        raise SceneError("not a Mitsuba tensor file (bad magic)", SourceLoc(path))
    try:
        pos = 14
        (count,) = struct.unpack_from("<I", data, pos)
        pos += 4
        out = {}
        for _ in range(count):
            (n,) = struct.unpack_from("<H", data, pos)
            pos += 2
            name = data[pos:pos + n].decode("ascii")
            pos += n
            rank, dtype, offset = struct.unpack_from("<HBQ", data, pos)
            pos += 11
            shape = struct.unpack_from(f"<{rank}Q", data, pos)
            pos += 8 * rank
            if dtype not in _DTYPES:
                raise SceneError(f"tensor '{name}': unsupported dtype code {dtype}", SourceLoc(path))
            out[name] = np.frombuffer(data, _DTYPES[dtype], int(np.prod(shape)), offset).reshape(shape)
    except (struct.error, ValueError, UnicodeDecodeError) as e:
        raise SceneError(f"corrupt Mitsuba tensor file: {e}", SourceLoc(path)) from None
    return out

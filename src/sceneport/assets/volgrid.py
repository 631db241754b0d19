"""Mitsuba's binary grid volume files (``.vol``).

The layout (little endian), as both Mitsuba versions read it:
mitsuba3 src/render/volumegrid.cpp `VolumeGrid::read` and src/volumes/grid.cpp,
mitsuba 0.6 src/volume/gridvolume.cpp `GridDataSource::loadFromFile`:

  bytes 0-2   'VOL'
  byte  3     version 3 (the only one either reads)
  int32       encoding: 1 float32 (the only one Mitsuba 3 reads); 0.6 also
              reads 3 uint8 (0..255 mapped to 0..1) and 4 quantized directions
  int32 x3    xres, yres, zres
  int32       channels (1, 3; Mitsuba 3 also 6)
  float32 x6  bounding box xmin ymin zmin xmax ymax zmax
  data        data[((z*yres + y)*xres + x)*channels + c], from byte 48

Grids are returned as numpy arrays of shape (zres, yres, xres, channels),
mapped from the file (no copy, no Python loop).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..diagnostics import SceneError, SourceLoc

_HEADER = np.dtype([("magic", "S3"), ("version", "u1"), ("encoding", "<i4"), ("res", "<i4", 3),
                    ("channels", "<i4"), ("bbox", "<f4", 6)])
HEADER_SIZE = _HEADER.itemsize  # 48

FLOAT32, UINT8 = 1, 3


@dataclass
class VolGrid:
    data: np.ndarray  # (zres, yres, xres, channels), float32
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    encoding: int = FLOAT32

    @property
    def channels(self) -> int:
        return self.data.shape[3]


def read_header(path: str) -> dict:
    """The header fields of a .vol file (for deciding whether it can be copied)."""
    try:
        raw = np.fromfile(path, dtype=_HEADER, count=1)
    except FileNotFoundError:
        raise SceneError("volume file not found", SourceLoc(path), code="missing-file") from None
    if len(raw) != 1 or raw["magic"][0] != b"VOL":
        raise SceneError("not a Mitsuba volume file (no 'VOL' header)", SourceLoc(path))
    h = raw[0]
    return {"version": int(h["version"]), "encoding": int(h["encoding"]),
            "res": tuple(int(v) for v in h["res"]), "channels": int(h["channels"]),
            "bbox": tuple(float(v) for v in h["bbox"])}


def read_vol(path: str) -> VolGrid:
    """Read a .vol grid: float32 data are memory-mapped, uint8 scaled to 0..1."""
    h = read_header(path)
    loc = SourceLoc(path)
    if h["version"] != 3:
        raise SceneError(f"volume file version {h['version']}: only version 3 exists", loc)
    nx, ny, nz = h["res"]
    nc = h["channels"]
    if min(nx, ny, nz) < 1 or nc not in (1, 3, 6):
        raise SceneError(f"volume file with resolution {nx}x{ny}x{nz} and {nc} channels", loc)
    shape = (nz, ny, nx, nc)
    count = nx * ny * nz * nc
    if h["encoding"] == FLOAT32:
        dtype = np.dtype("<f4")
    elif h["encoding"] == UINT8:  # 0.6 gridvolume.cpp: m_densityMap[i] = i / 255
        dtype = np.dtype("u1")
    else:
        raise SceneError(f"volume file encoding {h['encoding']} is not supported (1 float32 and 3 uint8 are)", loc)
    need = HEADER_SIZE + count * dtype.itemsize
    if os.path.getsize(path) < need:
        raise SceneError(f"volume file is truncated: {nx}x{ny}x{nz}x{nc} values need {need} bytes, "
                         f"the file has {os.path.getsize(path)}", loc)
    data = np.memmap(path, dtype=dtype, mode="r", offset=HEADER_SIZE, shape=shape)
    if dtype.kind == "u":
        data = data.astype(np.float32) / np.float32(255.0)
    b = h["bbox"]
    return VolGrid(data, (b[0], b[1], b[2]), (b[3], b[4], b[5]), h["encoding"])


def write_vol(path: str, data: np.ndarray, bbox_min=(0.0, 0.0, 0.0), bbox_max=(1.0, 1.0, 1.0)) -> None:
    """Write `data` ((z, y, x) or (z, y, x, channels)) as a float32 .vol file."""
    a = np.asarray(data, dtype="<f4")
    if a.ndim == 3:
        a = a[..., None]
    if a.ndim != 4 or a.shape[3] not in (1, 3, 6):
        raise SceneError(f"a grid of shape {a.shape} cannot be written as a .vol file")
    nz, ny, nx, nc = a.shape
    header = np.zeros(1, dtype=_HEADER)
    header["magic"], header["version"], header["encoding"] = b"VOL", 3, FLOAT32
    header["res"] = (nx, ny, nz)
    header["channels"] = nc
    header["bbox"] = tuple(bbox_min) + tuple(bbox_max)
    with open(path, "wb") as f:
        f.write(header.tobytes())
        f.write(np.ascontiguousarray(a).tobytes())


def medium_density(medium, base_dir: str) -> tuple[np.ndarray | None, int]:
    """The (nz, ny, nx) density of a grid medium, loaded from its .vol file
    when the model holds only the file name; with the file's channel count
    (several channels are averaged; the caller reports it). (None, 0) when
    there is no density to be had."""
    if medium.density is not None:
        return np.asarray(medium.density), 1
    fn = medium.filename or ""
    path = fn if os.path.isabs(fn) else os.path.join(base_dir or "", fn)
    if not fn.lower().endswith(".vol") or not os.path.exists(path):
        return None, 0
    try:
        data = read_vol(path).data
    except SceneError:
        return None, 0
    return np.mean(data, axis=3, dtype=np.float32), data.shape[3]


def border_is_empty(density) -> bool:
    """Whether every cell on the grid's faces is 0. Only then do pbrt's and
    Mitsuba's/LuxCore's grids agree up to the box's faces: pbrt (pbrt-v4
    util/containers.h SampledGrid::Lookup, pbrt-v3 media/grid.h D()) treats
    samples outside the grid as 0, so the density fades to 0 over the outer
    half cell; Mitsuba 3 (wrap_mode clamp) and LuxCore (wrap clamp) hold the
    border value there. Measured: an 8-cell ramp seen through two faces
    renders 3% brighter in rs_pbrt than in Mitsuba 3 and LuxCore, and alike
    once the grid has an empty border."""
    d = np.asarray(density)
    if d.ndim != 3 or min(d.shape) < 3:
        return not np.any(d)
    inner = d[1:-1, 1:-1, 1:-1]
    return float(np.abs(d).sum()) == float(np.abs(inner).sum())


BORDER_NOTE = ("the grid's border cells are not empty: pbrt fades the density to 0 over the outer half cell, "
               "Mitsuba and LuxCore keep the border value there (a thin shell of the box differs)")


def writable_density(medium, scene, what: str, note, to_pbrt: bool) -> np.ndarray | None:
    """The density a writer writes for the grid medium `medium` of `scene`,
    with what it loses said through `note(code, message, severity)`: a grid
    that cannot be had (None), channels averaged, and a border that pbrt and
    the others treat differently (`border_is_empty`) when the conversion
    crosses between them (`to_pbrt`: the target is pbrt)."""
    density, channels = medium_density(medium, scene.base_dir)
    if density is None:
        note("dropped", f"{what}: its grid ('{medium.filename}') cannot be read; it is written without it", "warning")
        return None
    if channels > 1:
        note("approximated", f"{what}: the {channels}-channel grid is written as the mean of its channels", "warning")
    if scene.source_format.startswith("pbrt") != to_pbrt and not border_is_empty(density):
        note("approximated", f"{what}: {BORDER_NOTE}", "note")
    return density

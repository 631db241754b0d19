"""Mitsuba ``.serialized`` triangle meshes: read (every version) and write.

The format (mitsuba 0.6 ``src/librender/trimesh.cpp``, mitsuba3
``src/shapes/serialized.cpp``), little endian throughout. A file is a
sequence of shapes, each::

    uint16 0x041C, uint16 version (3 or 4)            -- uncompressed
    zlib stream of:
      uint32 flags   0x0001 normals, 0x0002 uvs, 0x0008 vertex colours,
                     0x0010 face normals, 0x1000 single, 0x2000 double
      (version 4 only) the shape's name, UTF-8, NUL-terminated
      uint64 vertex count, uint64 triangle count
      positions, [normals], [uvs], [colours]   float32, or float64 with 0x2000
      indices (m, 3)   uint32 (uint64 when there are more than 2^32 - 1 vertices)

and the file ends with a dictionary: the byte offset of each shape (uint64 in
version 4, uint32 in version 3) and a uint32 shape count. Both Mitsubas read
the count and the offset of `shape_index` from there; a file without a valid
dictionary is read here by walking the streams from the start.

What `read_serialized` returns follows `sceneport.scene.shapes.MeshData`:
``positions`` (n, 3), ``normals`` (n, 3) or None as float32 (float64 for a
double-precision file), ``uvs`` (n, 2) or None (float64 when flipped, see
below), ``indices`` (m, 3) int32
(int64 when n > 2^31 - 1), ``face_ids`` None. Also ``name`` (the version 4
shape name, "" otherwise), ``version``, ``face_normals`` (bool: Mitsuba then
renders the mesh flat) and ``colors`` (n, 3) or None (Mitsuba reads and
discards them: mitsuba3 serialized.cpp "advance_helper ... TODO").

UVs: Mitsuba looks textures up with v = 0 at the top row of the image
(FORMAT-FACTS "Image textures", verified by rendering for Mitsuba's PLY, which
is read like this format: no flip anywhere in serialized.cpp). The canonical
convention is v up, so `read_serialized` returns ``1 - v`` unless
``flip_v=False``; `write_serialized` applies the same flip by default.

Memory: the file is memory-mapped and each array is inflated straight into
its final numpy buffer (zlib ``decompressobj`` with ``max_length``), so a large
mesh is held once, never as a decompressed copy plus the arrays. Writing
converts and compresses a block of rows at a time: no converted copy of a
whole array.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from ..diagnostics import SceneError, SourceLoc
from .mapped import close_mapped, map_file

__all__ = ["read_serialized", "serialized_shape_count", "write_serialized"]

MAGIC = 0x041C
HAS_NORMALS, HAS_UVS, HAS_TANGENTS, HAS_COLORS, FACE_NORMALS = 0x1, 0x2, 0x4, 0x8, 0x10
SINGLE, DOUBLE = 0x1000, 0x2000
_KNOWN_FLAGS = HAS_NORMALS | HAS_UVS | HAS_TANGENTS | HAS_COLORS | FACE_NORMALS | SINGLE | DOUBLE
_CHUNK = 1 << 20  # compressed bytes fed to zlib at a time
_U32_MAX = 2**32 - 1
_WRITE_ROWS = 1 << 18  # rows converted and compressed at a time


class _Bad(Exception):
    pass


class _Inflater:
    """Reads the decompressed stream of one shape, into caller buffers."""

    def __init__(self, data, start: int):
        self.data = data
        self.pos = start  # next compressed byte to feed
        self.z = zlib.decompressobj()
        self.pending = b""  # compressed input zlib has not consumed yet

    def read_into(self, out: memoryview, what: str) -> None:
        filled = 0
        while filled < len(out):
            if not self.pending:
                if self.z.eof or self.pos >= len(self.data):
                    raise _Bad(f"truncated file: the compressed data ends inside the {what}")
                self.pending = self.data[self.pos:self.pos + _CHUNK]
                self.pos += len(self.pending)
            try:
                chunk = self.z.decompress(self.pending, len(out) - filled)
            except zlib.error as e:
                raise _Bad(f"corrupt compressed data in the {what} ({e})") from None
            self.pending = self.z.unconsumed_tail
            if self.z.eof and self.z.unused_data:
                self.pending = b""
            out[filled:filled + len(chunk)] = chunk
            filled += len(chunk)

    def read(self, n: int, what: str) -> bytes:
        buf = bytearray(n)
        self.read_into(memoryview(buf).cast("B"), what)
        return bytes(buf)

    def end(self) -> int:
        """Finish the stream; the byte offset just after it."""
        while not self.z.eof:
            if not self.pending:
                if self.pos >= len(self.data):
                    raise _Bad("truncated file: the compressed stream of a shape has no end")
                self.pending = self.data[self.pos:self.pos + _CHUNK]
                self.pos += len(self.pending)
            try:
                extra = self.z.decompress(self.pending, 1)
            except zlib.error as e:
                raise _Bad(f"corrupt compressed data ({e})") from None
            if extra:
                raise _Bad("unexpected data after the indices of a shape")
            self.pending = self.z.unconsumed_tail
        return self.pos - len(self.z.unused_data) - len(self.pending)


def _bytes_of(a: np.ndarray) -> memoryview:
    """A writable byte view of a contiguous array (empty arrays included)."""
    return memoryview(a.reshape(-1).view(np.uint8))


def _header(data, offset: int) -> int:
    if len(data) < offset + 4:
        raise _Bad("not a Mitsuba serialized mesh (file too short)")
    magic, version = struct.unpack_from("<HH", data, offset)
    if magic == 0x1C04:
        raise _Bad("a serialized mesh from an old Mitsuba version (byte-swapped header); "
                   "re-export it with Mitsuba 0.6 or 3")
    if magic != MAGIC:
        raise _Bad(f"not a Mitsuba serialized mesh (header 0x{magic:04X} at byte {offset}, "
                   "expected 0x041C)")
    if version not in (3, 4):
        raise _Bad(f"unsupported serialized mesh version {version} (Mitsuba reads 3 and 4)")
    return version


def _dictionary(data, version: int) -> list[int] | None:
    """Shape offsets from the end-of-file dictionary, or None when it is not
    valid (each offset must point at a shape header, the first at 0)."""
    size = len(data)
    if size < 8:
        return None
    (count,) = struct.unpack_from("<I", data, size - 4)
    width = 8 if version == 4 else 4
    table = size - 4 - width * count
    # a shape is at least 4 + 2 bytes (header + a zlib stream); mitsuba 0.6 readOffsetDictionary
    if count == 0 or table < 6 * count:
        return None
    offsets = np.frombuffer(data, "<u8" if version == 4 else "<u4", count, table).astype(np.int64).tolist()
    if offsets[0] != 0 or any(b <= a for a, b in zip(offsets, offsets[1:])) or offsets[-1] + 4 > table:
        return None
    for off in offsets:
        if struct.unpack_from("<H", data, off)[0] != MAGIC:
            return None
    return offsets


def _walk(data) -> list[int]:
    """Shape offsets found by inflating every stream from the start."""
    offsets, pos = [], 0
    while pos + 4 <= len(data) and struct.unpack_from("<H", data, pos)[0] == MAGIC:
        offsets.append(pos)
        z = _Inflater(data, pos + 4)
        # inflate and discard, a megabyte at a time
        buf = memoryview(bytearray(_CHUNK))
        while not z.z.eof:
            if not z.pending:
                if z.pos >= len(data):
                    raise _Bad(f"truncated file: the compressed stream of shape {len(offsets) - 1} has no end")
                z.pending = data[z.pos:z.pos + _CHUNK]
                z.pos += len(z.pending)
            try:
                z.z.decompress(z.pending, len(buf))
            except zlib.error as e:
                raise _Bad(f"corrupt compressed data in shape {len(offsets) - 1} ({e})") from None
            z.pending = z.z.unconsumed_tail
        pos = z.pos - len(z.z.unused_data) - len(z.pending)
    return offsets


def _offsets(data) -> list[int]:
    version = _header(data, 0)
    return _dictionary(data, version) or _walk(data)


def serialized_shape_count(path) -> int:
    """The number of shapes in a ``.serialized`` file."""
    path = os.fspath(path)
    data = map_file(path, "serialized mesh file")
    try:
        return len(_offsets(data))
    except _Bad as e:
        raise SceneError(str(e), SourceLoc(path)) from None
    finally:
        close_mapped(data)


def read_serialized(path, shape_index: int = 0, *, flip_v: bool = True, info: dict | None = None) -> dict:
    """Shape `shape_index` of a Mitsuba ``.serialized`` file (see the module
    doc for the keys). `info`, when given, receives ``shape_count``,
    ``flags`` and ``unused`` (``["colors"]`` when the file has vertex colours
    the canonical mesh cannot hold)."""
    path = os.fspath(path)
    data = map_file(path, "serialized mesh file")
    try:
        return _read(data, shape_index, flip_v, info)
    except _Bad as e:
        raise SceneError(str(e) if shape_index == 0 else f"shape {shape_index}: {e}", SourceLoc(path)) from None
    finally:
        close_mapped(data)


def _read(data, shape_index: int, flip_v: bool, info: dict | None) -> dict:
    version = _header(data, 0)
    if shape_index < 0:
        raise _Bad(f"shape index {shape_index} must be nonnegative")
    offsets = None
    if shape_index != 0 or info is not None:
        offsets = _dictionary(data, version) or _walk(data)
        if shape_index >= len(offsets):
            raise _Bad(f"shape index {shape_index} out of range (the file has {len(offsets)} shapes)")
    start = offsets[shape_index] if offsets else 0
    version = _header(data, start)
    z = _Inflater(data, start + 4)
    (flags,) = struct.unpack("<I", z.read(4, "flags"))
    if flags & ~_KNOWN_FLAGS:
        raise _Bad(f"unknown flags 0x{flags & ~_KNOWN_FLAGS:X} in the shape header")
    name = ""
    if version == 4:
        raw = bytearray()
        while True:
            c = z.read(1, "shape name")
            if c == b"\0":
                break
            raw += c
            if len(raw) > 1 << 16:
                raise _Bad("bad shape name: no NUL terminator within 64 KiB")
        name = raw.decode("utf-8", "replace")
    n, m = struct.unpack("<QQ", z.read(16, "vertex and triangle counts"))
    # each vertex and triangle costs compressed bytes; a count far beyond the
    # file size is corruption, not a mesh to allocate for (zlib's best ratio
    # is about 1032:1)
    if (n * 12 + m * 12) > 1100 * max(len(data), 1):
        raise _Bad(f"bad counts ({n} vertices, {m} triangles) for a file of {len(data)} bytes")
    fdt = np.dtype("<f8") if flags & DOUBLE else np.dtype("<f4")

    def floats(width, what):
        a = np.empty((n, width), fdt)
        z.read_into(_bytes_of(a), what)
        return a

    positions = floats(3, "positions")
    normals = floats(3, "normals") if flags & HAS_NORMALS else None
    uvs = floats(2, "uvs") if flags & HAS_UVS else None
    colors = floats(3, "vertex colours") if flags & HAS_COLORS else None
    idt = np.dtype("<u8") if n > _U32_MAX else np.dtype("<u4")
    indices = np.empty((m, 3), idt)
    z.read_into(_bytes_of(indices), "indices")
    z.end()
    if m:
        hi = int(indices.max())
        if hi >= n:
            bad = int(np.flatnonzero((indices >= n).any(axis=1))[0])
            raise _Bad(f"bad index: triangle {bad} refers to vertex {hi} of {n}")
    # reinterpret in place where the values fit (no copy)
    indices = indices.view(np.int32) if n <= 2**31 - 1 else indices.view(np.int64)
    if idt == np.dtype("<u8") and m and int(indices.min()) < 0:
        raise _Bad("bad index: a vertex index beyond 2^63")
    if uvs is not None and flip_v:
        # float64: 1 - v is exact there for a float32 v, so flipping back
        # (write_ply(flip_v=True) for Mitsuba) gives the stored bits again
        uvs = uvs.astype(np.float64)
        uvs[:, 1] = 1 - uvs[:, 1]
    if info is not None:
        info["shape_count"] = len(offsets)
        info["flags"] = flags
        info["unused"] = ["colors"] if colors is not None else []
    return {"positions": positions, "indices": indices, "normals": normals, "uvs": uvs,
            "face_ids": None, "colors": colors, "name": name, "version": version,
            "face_normals": bool(flags & FACE_NORMALS)}


def write_serialized(path, shapes, *, version: int = 4, flip_v: bool = True, level: int = 6) -> None:
    """Write `shapes` (a list of dicts with the keys `read_serialized`
    returns; ``normals``, ``uvs``, ``colors``, ``name``, ``face_normals``
    optional) as one ``.serialized`` file with its dictionary. Arrays given
    as float64 are written in double precision. Deterministic bytes."""
    path = os.fspath(path)
    loc = SourceLoc(path)
    if version not in (3, 4):
        raise SceneError(f"cannot write serialized version {version} (3 or 4)", loc)
    try:
        with open(path, "wb") as f:
            offsets = []
            for s in shapes:
                offsets.append(f.tell())
                P = np.asarray(s["positions"]).reshape(-1, 3)
                n = len(P)
                I = np.asarray(s["indices"]).reshape(-1, 3)
                if len(I) and (int(I.min()) < 0 or int(I.max()) >= n):
                    raise SceneError(f"cannot write serialized mesh: index out of range ({n} vertices)", loc)
                double = P.dtype == np.float64
                fdt = "<f8" if double else "<f4"
                N, UV, C = s.get("normals"), s.get("uvs"), s.get("colors")
                flags = (DOUBLE if double else SINGLE) | (HAS_NORMALS if N is not None else 0) \
                    | (HAS_UVS if UV is not None else 0) | (HAS_COLORS if C is not None else 0) \
                    | (FACE_NORMALS if s.get("face_normals") else 0)
                f.write(struct.pack("<HH", MAGIC, version))
                c = zlib.compressobj(level)
                head = struct.pack("<I", flags)
                if version == 4:
                    head += str(s.get("name", "")).encode("utf-8") + b"\0"
                head += struct.pack("<QQ", n, len(I))
                f.write(c.compress(head))
                arrays = []
                for a, w, flip in ((P, 3, False), (N, 3, False), (UV, 2, flip_v), (C, 3, False)):
                    if a is not None:
                        a = np.asarray(a).reshape(-1, w)
                        if len(a) != n:
                            raise SceneError(f"cannot write serialized mesh: {len(a)} values for {n} vertices", loc)
                        arrays.append((a, fdt, flip))
                arrays.append((I, "<u8" if n > _U32_MAX else "<u4", False))
                # converted and compressed a block of rows at a time (zlib's
                # output does not depend on how its input is cut): never a
                # converted copy of a whole array
                for a, dt, flip in arrays:
                    for r in range(0, len(a), _WRITE_ROWS):
                        block = a[r:r + _WRITE_ROWS]
                        if flip:  # in float64, then stored as `dt`
                            block = block.astype(np.float64)
                            block[:, 1] = 1 - block[:, 1]
                        f.write(c.compress(np.ascontiguousarray(block, dt).view(np.uint8)))
                f.write(c.flush())
            f.write(np.asarray(offsets, "<u8" if version == 4 else "<u4").tobytes())
            f.write(struct.pack("<I", len(offsets)))
    except OSError as e:
        raise SceneError(f"cannot write serialized mesh: {e.strerror or e}", loc) from None

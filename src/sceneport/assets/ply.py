"""PLY triangle meshes: read and write.

Reads ``ascii``, ``binary_little_endian`` and ``binary_big_endian`` PLY 1.0,
plain or gzip-compressed (``.ply.gz``; detected from the gzip magic bytes, not
the name), with any property types (``char uchar short ushort int uint float
double`` and the ``int8 .. float64`` aliases; ``int64``/``uint64`` too, which a
few tools write), any list count types, comments and ``obj_info`` lines, and
any number of extra elements and properties, which are skipped (lists too).

What `read_ply` returns follows `sceneport.scene.shapes.MeshData`:

- ``positions`` (n, 3): float32 when x, y, z are stored as float32, else
  float64.
- ``indices`` (m, 3): int32, or int64 when the file has more than 2^31
  vertices.  Polygons are fan-triangulated in file order, polygon
  ``(v0 v1 .. vk)`` giving ``(v0 v1 v2) (v0 v2 v3) ..``, so a polygon's
  winding is kept and its triangles are consecutive.  Faces with fewer than
  three vertices are dropped (counted in ``info["skipped_faces"]``).
  Note that pbrt-v4 renders the quads of a PLY file as bilinear patches; a
  non-planar quad is therefore only approximated by its two triangles.
- ``normals`` (n, 3) from ``nx ny nz``, or None.
- ``uvs`` (n, 2) from the first pair found of ``u v``, ``s t``,
  ``texture_u texture_v``, ``texture_s texture_t``; as stored (no v flip:
  PLY writers, like pbrt, use the bottom-left origin, but the caller decides).
- ``face_ids`` (m,) from pbrt-v4's per-face ``face_indices`` property, repeated
  for each triangle of a polygon; int32 (int64 for uint32/64 storage), or None.

Pass ``info={}`` to learn what was not used (``info["unused"]``, e.g.
``["vertex.red", "edge"]``), the number of dropped faces, the format and the
comments: the caller reports them, as the design asks.

A file that is not PLY, has a bad header, is truncated, has a negative or
non-integral count or an index out of range raises
`sceneport.diagnostics.SceneError` located at the file (and line, for header
and ASCII errors).

Speed and memory.  A plain file is memory-mapped (the returned arrays are
copies, never views of it). A gzip file is mapped too and inflated a chunk at
a time into one buffer sized from the gzip trailer, so the compressed bytes
are never held with the inflated ones: the peak is the inflated bytes plus the
arrays (570 MB for a 10M-triangle file with normals and uvs, 280 MB of arrays;
832 MB when the compressed bytes were read and inflated whole). Binary
elements are read with one numpy structured dtype over the file's bytes when
every record has the same size (checked on a strided view of the list counts),
i.e. at memory speed.  Mixed polygon sizes take a vectorised path: record
starts are found by advancing speculative record chains from evenly spaced
positions in lock step (one numpy step for all chains) and stitching them
where they meet the true chain; the values are then gathered at once.  ASCII
bodies are tokenised with one numpy call and go through the same code with
tokens instead of bytes; for mixed sizes the line starts are tried first as
record starts (verified in one step).

`write_ply` writes binary little-endian PLY (``.gz`` when the name ends with
it, with a zeroed gzip timestamp), byte-for-byte deterministic, making the
interleaved records a block of rows at a time (`_WRITE_ROWS`): its heap use
is a block, never a second copy of the mesh.
"""

from __future__ import annotations

import gzip
import math
import mmap
import os
import re
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..diagnostics import SceneError, SourceLoc
from .mapped import close_mapped

__all__ = ["read_ply", "read_ply_header", "write_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
    "int64": "i8", "uint64": "u8",
}
_FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
_UV_NAMES = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
_END_HEADER = re.compile(rb"(?:^|\n|\r)end_header[ \t]*(\r\n|\n|\r|$)")
_INT32_MAX = 2**31 - 1
_WRITE_ROWS = 1 << 18  # vertices or faces per block written: about 8 MB of records


class _Bad(Exception):
    """A problem in the file; turned into a SceneError at the API boundary."""

    def __init__(self, message: str, line: int = 0):
        super().__init__(message)
        self.message = message
        self.line = line


# --------------------------------------------------------------------- header


@dataclass
class _Prop:
    name: str
    type: str                    # as written in the file
    dt: np.dtype                 # native dtype of the value (of the items, for a list)
    count_type: str | None = None
    cdt: np.dtype | None = None  # native dtype of a list's count

    @property
    def is_list(self) -> bool:
        return self.cdt is not None


@dataclass
class _Element:
    name: str
    count: int
    line: int
    props: list[_Prop] = field(default_factory=list)


@dataclass
class _Header:
    format: str = ""
    version: str = ""
    elements: list[_Element] = field(default_factory=list)
    comments: list[str] = field(default_factory=list)
    obj_info: list[str] = field(default_factory=list)
    data_start: int = 0  # byte offset of the body
    lines: int = 0       # number of header lines


def _dtype(name: str, line: int) -> np.dtype:
    code = _TYPES.get(name)
    if code is None:
        raise _Bad(f"unknown PLY property type {name!r}", line)
    return np.dtype(code)


def _parse_header(data: bytes) -> _Header:
    if not (data[:3] == b"ply" and data[3:4] in (b"\n", b"\r", b" ", b"\t")):
        if data[:40] == b"version https://git-lfs.github.com/spec/":  # e.g. LuxCoreTestScenes' meshes
            raise _Bad("not a PLY file but a Git LFS pointer to it (fetch it with 'git lfs pull')", 1)
        raise _Bad("not a PLY file (it does not start with the line 'ply')", 1)
    m = _END_HEADER.search(data)
    if m is None:
        raise _Bad("bad PLY header: no 'end_header' line")
    h = _Header(data_start=m.end())
    text = data[:m.start()].decode("latin-1")
    if text.endswith("\r"):  # the "\r" of a "\r\n" before end_header
        text = text[:-1]
    lines = re.split(r"\r\n|\n|\r", text)
    h.lines = len(lines) + 1
    el: _Element | None = None
    for lineno, raw in enumerate(lines, 1):
        parts = raw.split()
        if lineno == 1:
            if parts != ["ply"]:
                raise _Bad("not a PLY file (it does not start with the line 'ply')", 1)
            continue
        if not parts:
            continue
        kw = parts[0]
        if kw == "comment" or kw == "obj_info":
            rest = raw.strip()[len(kw):]
            (h.comments if kw == "comment" else h.obj_info).append(rest[1:] if rest[:1] in (" ", "\t") else rest)
        elif kw == "format":
            if h.format:
                raise _Bad("bad PLY header: a second 'format' line", lineno)
            if len(parts) != 3 or parts[1] not in _FORMATS:
                raise _Bad(f"unsupported PLY format {' '.join(parts[1:])!r} (expected "
                           "ascii, binary_little_endian or binary_big_endian 1.0)", lineno)
            if parts[2] not in ("1.0", "1"):
                raise _Bad(f"unsupported PLY version {parts[2]!r} (expected 1.0)", lineno)
            h.format, h.version = parts[1], parts[2]
        elif kw == "element":
            if len(parts) != 3 or not re.fullmatch(r"\d+", parts[2]):
                raise _Bad(f"bad PLY header: expected 'element <name> <count>', got {raw.strip()!r}", lineno)
            el = _Element(parts[1], int(parts[2]), lineno)
            h.elements.append(el)
        elif kw == "property":
            if el is None:
                raise _Bad("bad PLY header: 'property' before any 'element'", lineno)
            if len(parts) >= 2 and parts[1] == "list":
                if len(parts) != 5:
                    raise _Bad("bad PLY header: expected 'property list <count type> <item type> <name>', "
                               f"got {raw.strip()!r}", lineno)
                cdt = _dtype(parts[2], lineno)
                if cdt.kind not in "iu":
                    raise _Bad(f"bad PLY header: list count type {parts[2]!r} is not an integer type", lineno)
                p = _Prop(parts[4], parts[3], _dtype(parts[3], lineno), parts[2], cdt)
            else:
                if len(parts) != 3:
                    raise _Bad(f"bad PLY header: expected 'property <type> <name>', got {raw.strip()!r}", lineno)
                p = _Prop(parts[2], parts[1], _dtype(parts[1], lineno))
            if any(q.name == p.name for q in el.props):
                raise _Bad(f"bad PLY header: property {p.name!r} of element {el.name!r} declared twice", lineno)
            el.props.append(p)
        else:
            raise _Bad(f"bad PLY header: unknown keyword {kw!r}", lineno)
    if not h.format:
        raise _Bad("bad PLY header: no 'format' line", 2)
    return h


def _header_dict(h: _Header) -> dict:
    return {
        "format": h.format,
        "version": h.version,
        "comments": list(h.comments),
        "obj_info": list(h.obj_info),
        "header_bytes": h.data_start,
        "elements": [
            {"name": e.name, "count": e.count,
             "properties": [{"name": p.name, "type": p.type, "list": p.is_list,
                             "count_type": p.count_type} for p in e.props]}
            for e in h.elements],
    }


# ---------------------------------------------------------------------- files


def _fail(path: str, e: _Bad) -> SceneError:
    return SceneError(e.message, SourceLoc(path, e.line, 1 if e.line else 0))


def _read_file(path: str):
    """The file's bytes (decompressed): an mmap of the file (no copy; the
    arrays read_ply returns never refer to it), or for gzip data a buffer
    inflated from that mmap chunk by chunk (`_gunzip`)."""
    try:
        with open(path, "rb") as f:
            try:
                data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
            except (OSError, ValueError):  # empty file, or a file that cannot be mapped
                data = f.read()
    except FileNotFoundError:
        raise SceneError("PLY file not found", SourceLoc(path), code="missing-file") from None
    except OSError as e:
        raise SceneError(f"cannot read PLY file: {e.strerror or e}", SourceLoc(path)) from None
    if data[:2] == b"\x1f\x8b":
        try:
            return _gunzip(data)
        except EOFError:
            raise SceneError("truncated gzip data (the compressed PLY file is cut short)",
                             SourceLoc(path)) from None
        except zlib.error as e:
            raise SceneError(f"corrupt gzip data: {e}", SourceLoc(path)) from None
        finally:
            close_mapped(data)
    return data


_GZ_CHUNK = 1 << 22  # compressed bytes inflated at a time, and the most output per call


def _gunzip(raw) -> bytearray:
    """All gzip members of `raw` (the mapped file) inflated into one buffer,
    allocated once at the size the gzip trailer gives (ISIZE, the last
    member's size mod 2^32) and grown only when that is short (several
    members, or 4 GiB and more). The compressed bytes are read through the
    map a chunk at a time: they are never held with the inflated ones."""
    hint = struct.unpack_from("<I", raw, len(raw) - 4)[0] if len(raw) >= 18 else 0
    out = bytearray(max(hint, 1 << 16))
    size = 0
    pos = 0
    z = zlib.decompressobj(16 + zlib.MAX_WBITS)  # gzip wrapper
    tail = b""  # input zlib has not consumed yet
    while True:
        if not tail:
            if pos >= len(raw):
                if z.eof:
                    break
                raise EOFError
            tail = raw[pos:pos + _GZ_CHUNK]
            pos += len(tail)
        if z.eof:  # bytes after a member: zero padding (skipped, as gzip.decompress does) or the next member
            tail = tail.lstrip(b"\0")
            if not tail:
                continue
            z = zlib.decompressobj(16 + zlib.MAX_WBITS)
        piece = z.decompress(tail, _GZ_CHUNK)
        tail = z.unconsumed_tail or z.unused_data
        if size + len(piece) > len(out):
            out.extend(bytes(max(len(out), len(piece))))  # a wrong size hint: grow by doubling
        out[size:size + len(piece)] = piece
        size += len(piece)
    del out[size:]
    return out


def _read_head(path: str) -> bytes:
    """The file's first bytes, up to and including the end_header line."""
    try:
        with open(path, "rb") as raw:
            magic = raw.read(2)
            raw.seek(0)
            f = gzip.GzipFile(fileobj=raw, mode="rb") if magic == b"\x1f\x8b" else raw
            buf = b""
            while True:
                chunk = f.read(1 << 16)
                buf += chunk
                m = _END_HEADER.search(buf)
                # the line terminator may be split over two chunks ("\r" | "\n")
                if (m and m.end() < len(buf)) or not chunk:
                    return buf
    except FileNotFoundError:
        raise SceneError("PLY file not found", SourceLoc(path), code="missing-file") from None
    except (OSError, EOFError, zlib.error) as e:
        raise SceneError(f"cannot read PLY file: {getattr(e, 'strerror', None) or e}", SourceLoc(path)) from None


def read_ply_header(path: str) -> dict:
    """The header of a PLY file, without reading its body.

    ``{"format", "version", "comments", "obj_info", "header_bytes",
    "elements": [{"name", "count", "properties": [{"name", "type", "list",
    "count_type"}]}]}``; ``type`` is the item type for a list, as written.
    """
    path = os.fspath(path)
    try:
        return _header_dict(_parse_header(_read_head(path)))
    except _Bad as e:
        raise _fail(path, e) from None


# -------------------------------------------------------------------- streams
#
# An element is read from a stream of "units": bytes for binary files, tokens
# for ASCII ones. Offsets are int64 numpy arrays of unit positions.


class _Binary:
    ascii = False

    def hints(self):
        return None

    def __init__(self, data: bytes, endian: str):
        self.data = data
        self.u8 = np.frombuffer(data, np.uint8)
        self.endian = endian
        self.limit = len(data)

    @staticmethod
    def usize(dt: np.dtype) -> int:
        return dt.itemsize

    def gather(self, off: np.ndarray, dt: np.dtype) -> np.ndarray:
        """Values of type dt at byte offsets off (all in range), native order."""
        k = dt.itemsize
        if k == 1:
            return self.u8[off].view(dt)
        b = np.empty((len(off), k), np.uint8)
        for j in range(k):
            b[:, j] = self.u8[off + j]
        return b.view(dt.newbyteorder(self.endian))[:, 0].astype(dt)

    def counts(self, off: np.ndarray, dt: np.dtype) -> np.ndarray:
        """List counts at off for stepping over records.

        Defined at every offset (reads clamped to the data, counts clamped to
        [0, limit]) so that speculative chains can start anywhere; `count1`
        is the same function for one offset. Only the counts of the true
        records are validated, when their values are read."""
        k = dt.itemsize
        if self.limit < k:
            return np.zeros(len(off), np.int64)
        c = self.gather(np.minimum(off, self.limit - k), dt)
        if dt == np.uint64:
            return np.minimum(c, np.uint64(self.limit)).astype(np.int64)
        c = c.astype(np.int64)
        return np.minimum(np.maximum(c, 0, out=c), self.limit, out=c)

    def count1(self, dt: np.dtype):
        k, limit, data = dt.itemsize, self.limit, self.data
        if limit < k:
            return lambda o: 0
        if dt == np.uint8:
            return lambda o: min(data[o if o < limit else limit - 1], limit)
        unpack = struct.Struct(self.endian + dt.char).unpack_from
        last = limit - k

        def count(o: int) -> int:
            c = unpack(data, o if o < last else last)[0]
            return 0 if c < 0 else (c if c < limit else limit)

        return count

    def block(self, start: int, n: int, props: list[_Prop], counts: list[int]) -> dict:
        """Uniform records: each property's values as a (strided) view."""
        e = self.endian
        fields = []
        it = iter(counts)
        for i, p in enumerate(props):
            if p.is_list:
                c = next(it)
                fields.append((f"c{i}", p.cdt.newbyteorder(e)))
                if c:
                    fields.append((f"v{i}", p.dt.newbyteorder(e), (c,)))
            else:
                fields.append((f"s{i}", p.dt.newbyteorder(e)))
        arr = np.frombuffer(self.data, np.dtype(fields), count=n, offset=start)
        out = {}
        it = iter(counts)
        for i, p in enumerate(props):
            if p.is_list:
                c = next(it)
                items = arr[f"v{i}"] if c else np.zeros((n, 0), p.dt)
                out[i] = (arr[f"c{i}"], items)
            else:
                out[i] = arr[f"s{i}"]
        return out


class _Ascii:
    ascii = True

    def __init__(self, tokens: np.ndarray, text: bytes | None = None):
        self.tok = tokens
        self.limit = len(tokens)
        self.text = text
        self._hints: np.ndarray | None = None

    @staticmethod
    def usize(dt: np.dtype) -> int:
        return 1

    def gather(self, off: np.ndarray, dt: np.dtype) -> np.ndarray:
        return self.tok[off]  # float64; checked and cast by the consumer

    def counts(self, off: np.ndarray, dt: np.dtype) -> np.ndarray:
        if self.limit == 0:
            return np.zeros(len(off), np.int64)
        c = self.tok[np.minimum(off, self.limit - 1)]
        c = np.nan_to_num(c, nan=0.0, posinf=0.0, neginf=0.0)
        np.clip(c, 0, self.limit, out=c)
        return np.floor(c).astype(np.int64)

    def count1(self, dt: np.dtype):
        tok, limit = self.tok, self.limit
        if limit == 0:
            return lambda o: 0

        def count(o: int) -> int:
            x = float(tok[o if o < limit else limit - 1])
            if not math.isfinite(x) or x <= 0:
                return 0
            return math.floor(x) if x < limit else limit

        return count

    def hints(self) -> np.ndarray | None:
        """Token indices of the first token of each line: ASCII writers put
        one record per line, so these are the record starts to try first."""
        if self._hints is None and self.text is not None:
            b = np.frombuffer(self.text, np.uint8)
            if b.size == 0:
                self._hints, self.text = np.zeros(0, np.int64), None
                return self._hints
            ws = b <= 32
            starts = np.flatnonzero(~ws & np.concatenate(([True], ws[:-1])))
            line = np.flatnonzero((b == 10) | (b == 13)).searchsorted(starts)
            self._hints = np.flatnonzero(np.concatenate(([True], line[1:] != line[:-1])))
            self.text = None
        return self._hints

    def block(self, start: int, n: int, props: list[_Prop], counts: list[int]) -> dict:
        r = sum(1 + c for c in counts) + sum(1 for p in props if not p.is_list)
        arr = self.tok[start:start + n * r].reshape(n, r)
        out = {}
        col = 0
        it = iter(counts)
        for i, p in enumerate(props):
            if p.is_list:
                c = next(it)
                out[i] = (arr[:, col], arr[:, col + 1:col + 1 + c])
                col += 1 + c
            else:
                out[i] = arr[:, col]
                col += 1
        return out


def _ascii_tokens(data: bytes, start: int, header_lines: int) -> np.ndarray:
    text = data[start:].decode("latin-1")
    if not text or text.isspace():  # np.fromstring returns [-1.] for blank text
        return np.zeros(0, np.float64)
    try:
        return np.fromstring(text, dtype=np.float64, sep=" ")
    except ValueError:
        pass
    for m in re.finditer(r"\S+", text):
        try:
            float(m.group())
        except ValueError:
            line = header_lines + 1 + text.count("\n", 0, m.start())
            raise _Bad(f"invalid number {m.group()[:40]!r} in the ASCII PLY data", line) from None
    raise _Bad("cannot parse the ASCII PLY data")


def _ints(st, v: np.ndarray, dt: np.dtype, what: str) -> np.ndarray:
    """Integer values of an ASCII file must be integers in the declared type's range."""
    if not st.ascii or v.size == 0:
        return v
    info = np.iinfo(dt)
    bad = ~np.isfinite(v) | (v != np.floor(v)) | (v < info.min) | (v > info.max)
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        raise _Bad(f"invalid {what} {v.ravel()[i]!r} (not a {dt.name} integer)")
    return v.astype(np.int64)


# ------------------------------------------------------------------- elements


def _plural(el: _Element) -> str:
    return {"vertex": "vertices", "face": "faces"}.get(el.name, f"'{el.name}' elements")


def _truncated(st, el: _Element, found: int) -> _Bad:
    kind = "ASCII values" if st.ascii else "bytes"
    return _Bad(f"truncated PLY: expected {el.count} {_plural(el)}, found {found} "
                f"(the data ends after {st.limit} {kind})")


@dataclass
class _List:
    counts: np.ndarray  # (n,) int
    items: np.ndarray   # (n, width) when width is not None, else flat
    width: int | None


def _step_fns(st, props: list[_Prop]):
    """The start of the next record as a function of a record start:
    vectorised, and the same function for one Python int."""
    segs: list = []  # (units of scalars before the list, list property)
    fixed = 0
    for p in props:
        if p.is_list:
            segs.append((fixed, p))
            fixed = 0
        else:
            fixed += st.usize(p.dt)
    tail = fixed

    if len(segs) == 1 and not st.ascii and segs[0][1].cdt.itemsize == 1 and st.limit > 0:
        # one list with a one-byte count: the step is a table lookup
        b0, p0 = segs[0]
        raw = np.arange(256, dtype=np.uint8).view(p0.cdt).astype(np.int64)
        table = b0 + 1 + tail + st.usize(p0.dt) * np.minimum(np.maximum(raw, 0), st.limit)
        u8, last = st.u8, st.limit - 1

        def step(pos: np.ndarray) -> np.ndarray:
            return pos + table[u8[np.minimum(pos + b0 if b0 else pos, last)]]
    else:
        def step(pos: np.ndarray) -> np.ndarray:
            off = pos
            for before, p in segs:
                off = off + before
                c = st.counts(off, p.cdt)
                off = off + st.usize(p.cdt) + c * st.usize(p.dt)
            return off + tail

    segs1 = [(before, st.usize(p.cdt), st.usize(p.dt), st.count1(p.cdt)) for before, p in segs]
    if len(segs1) == 1:
        (b0, k0, s0, c0), = segs1
        a0 = b0 + k0

        def step1(o: int) -> int:
            return o + a0 + s0 * c0(o + b0) + tail
    else:
        def step1(o: int) -> int:
            for before, k, isz, count in segs1:
                o += before
                o += k + isz * count(o)
            return o + tail

    return step, step1


def _chain(step, step1, start: int, n: int, limit: int, r0: int, hints=None) -> np.ndarray:
    """Starts of the records from `start` on, plus the end of the last one:
    n + 1 offsets, or fewer when the data ends first (the last offset is then
    the end of the last complete record)."""
    if n == 0 or start >= limit:
        return np.array([start], np.int64)
    done = np.zeros(0, np.int64)
    if hints is not None:
        # one record per line: verify all the line starts at once
        h = hints[hints.searchsorted(start):][:n + 1]
        if len(h) and h[0] == start:
            if len(h) < n + 1:
                h = np.append(h, limit)
            ok = step(h[:-1]) == h[1:]
            k = len(ok) if ok.all() else int(ok.argmin())
            if k == n:
                return h
            done, start, n = h[:k], int(h[k]), n - k
    return np.concatenate((done, _spec_chain(step, step1, start, n, limit, r0)))


def _walk(step1, q: int, steps: int, limit: int) -> list[int]:
    out = [q]
    for _ in range(steps):
        if q >= limit:
            break
        q = step1(q)
        out.append(q)
    return out


def _spec_chain(step, step1, start: int, n: int, limit: int, r0: int) -> np.ndarray:
    """`_chain` without hints.

    Speculative chains start every L units and advance in lock step, one
    vectorised step for all. A chain that starts inside a record soon lands
    on a true record start (a count read from the middle of a record sends it
    to some other position, a true start with a fair probability), and from
    there on it is the true chain. So the true chain is followed along the
    chains, switching to the next one where they meet, and walked one record
    at a time where no chain is known to be true. The result does not depend
    on where chains meet: every chain uses the same step function.
    """
    need = n + 1
    R = limit - start
    L = min(max(R // 32, 2048), 32768)
    K = -(-R // L)
    starts = start + np.arange(K, dtype=np.int64) * L
    stop = np.minimum(starts + 2 * L, limit)  # each chain overlaps the next one by L
    max_iter = 4 * (2 * L) // max(r0, 1) + 64
    cur = starts
    cols = [cur]
    for it in range(max_iter):
        if it % 16 == 0 and not (cur < stop).any():
            break
        cur = step(cur)
        cols.append(cur)
    H = np.ascontiguousarray(np.stack(cols).T)  # (K, steps + 1), rows increasing
    lens = np.minimum(np.count_nonzero(H < stop[:, None], axis=1) + 1, H.shape[1])
    rows = [H[j, :lens[j]] for j in range(K)]

    def find(q: int):
        """(chain, index) of a chain through q, preferring the later chain."""
        j = int(starts.searchsorted(q, side="right")) - 1
        for c in (j, j - 1):
            if c >= 0:
                i = int(rows[c].searchsorted(q))
                if i < lens[c] and rows[c][i] == q:
                    return c, i
        return -1, -1

    out: list[np.ndarray] = []
    total = 0
    q = start
    batch = 64
    while total < need and q < limit:
        c, i = find(q)
        if c >= 0:
            seg = rows[c][i:]
            if c + 1 < K:
                nrow = rows[c + 1]
                pos = np.minimum(nrow.searchsorted(seg), lens[c + 1] - 1)
                hit = nrow[pos] == seg
                f = int(hit.argmax()) if hit.any() else -1
                if f > 0:
                    out.append(seg[:f])
                    total += f
                    q = int(seg[f])
                    continue
            if len(seg) > 1:
                out.append(seg[:-1])
                total += len(seg) - 1
                q = int(seg[-1])
                continue
        # no chain known through q: walk some records, then look for a chain
        w = np.array(_walk(step1, q, min(batch, need - total), limit), np.int64)
        t = len(w) - 1
        ws = w[1:]
        hit = ws >= limit
        js = starts.searchsorted(ws, side="right") - 1
        for c in np.unique(np.concatenate((js, js - 1))):
            if c >= 0:
                pos = np.minimum(rows[c].searchsorted(ws), lens[c] - 1)
                hit |= rows[c][pos] == ws
        if hit.any():
            t = 1 + int(hit.argmax())
            batch = 64
        else:
            batch = min(2 * batch, 8192)
        out.append(w[:t])
        total += t
        q = int(w[t])
    if total < need and q == limit:
        out.append(np.array([q], np.int64))
    return np.concatenate(out)[:need]


def _read_element(st, el: _Element, start: int, need: set[int]) -> tuple[dict, int]:
    """Values of the properties in need (by index) and the end offset."""
    n, props = el.count, el.props
    if n == 0 or not props:
        return {}, start
    limit = st.limit
    if not any(p.is_list for p in props):
        r = sum(st.usize(p.dt) for p in props)
        if start + n * r > limit:
            raise _truncated(st, el, max(0, (limit - start) // r))
        vals = {}
        if need:
            blk = st.block(start, n, props, [])
            vals = {i: blk[i] for i in need}
        return vals, start + n * r

    # the first record's list counts, read exactly
    off, counts = start, []
    for p in props:
        if p.is_list:
            if off + st.usize(p.cdt) > limit:
                raise _truncated(st, el, 0)
            c = st.gather(np.array([off], np.int64), p.cdt)
            c = int(_ints(st, c, p.cdt, f"list count of {el.name} 0")[0])
            if c < 0:
                raise _Bad(f"negative list count {c} in {el.name} 0 (property {p.name})")
            counts.append(c)
            off += st.usize(p.cdt) + c * st.usize(p.dt)
        else:
            off += st.usize(p.dt)
    r0 = off - start
    if off > limit:
        raise _truncated(st, el, 0)

    if start + n * r0 <= limit:
        blk = st.block(start, n, props, counts)
        it = iter(counts)
        uniform = all(bool(np.all(blk[i][0] == next(it))) for i, p in enumerate(props) if p.is_list)
        if uniform:
            vals = {}
            for i in need:
                if props[i].is_list:
                    cnt, items = blk[i]
                    vals[i] = _List(cnt, items, items.shape[1])
                else:
                    vals[i] = blk[i]
            return vals, start + n * r0

    step, step1 = _step_fns(st, props)
    P = _chain(step, step1, start, n, limit, r0, st.hints())
    if len(P) - 1 < n:
        raise _truncated(st, el, len(P) - 1)
    off = P[:-1].copy()
    vals = {}
    for i, p in enumerate(props):
        if not p.is_list:
            if i in need:
                vals[i] = st.gather(off, p.dt)
            off += st.usize(p.dt)
            continue
        c = _ints(st, st.gather(off, p.cdt), p.cdt, f"list count of a {el.name}").astype(np.int64)
        if (c < 0).any():
            k = int(np.flatnonzero(c < 0)[0])
            raise _Bad(f"negative list count {c[k]} in {el.name} {k} (property {p.name})")
        off += st.usize(p.cdt)
        if i in need and not st.ascii and sum(q.is_list for q in props) == 1:
            # the only list: its items are all the bytes but the scalars and counts
            base, end = int(P[0]), int(P[-1])
            keep = np.ones(end - base, bool)
            head = off - P[:-1]  # scalars before the list and the count
            tail = P[1:] - off - c * st.usize(p.dt)  # scalars after the list
            for k in range(int(head[0]) if n else 0):
                keep[P[:-1] - base + k] = False
            for k in range(int(tail[0]) if n else 0):
                keep[P[1:] - base - 1 - k] = False
            raw = st.u8[base:end][keep]
            vals[i] = _List(c, raw.view(p.dt.newbyteorder(st.endian)).astype(p.dt), None)
        elif i in need:
            total = int(c.sum())
            first = np.cumsum(c) - c
            flat = np.repeat(off, c) + (np.arange(total, dtype=np.int64) - np.repeat(first, c)) * st.usize(p.dt)
            vals[i] = _List(c, st.gather(flat, p.dt), None)
        off += c * st.usize(p.dt)
    if not np.array_equal(off, P[1:]):  # cannot happen: the chain was built with the same steps
        raise _Bad(f"inconsistent records in element {el.name!r}")
    return vals, int(P[-1])


# ---------------------------------------------------------------------- faces


def _triangulate(st, lst: _List, p: _Prop, nv: int, fid):
    """(indices (m, 3), face_ids (m,) or None, skipped faces)."""
    idt = np.int32 if nv <= 2**31 else np.int64
    items = _ints(st, lst.items, p.dt, "vertex index")
    copied = p.dt.itemsize < 4 or p.dt == np.int32
    if copied:
        items = items.astype(idt)  # exact, and contiguous for the range check
    if items.size:
        lo, hi = items.min(), items.max()
        if lo < 0 or hi >= nv:
            bad = np.flatnonzero(((items < 0) | (items >= nv)).ravel())[0]
            if lst.width is not None:
                face = bad // lst.width
            else:
                face = int(np.searchsorted(np.cumsum(lst.counts), bad, side="right"))
            raise _Bad(f"vertex index {items.ravel()[bad]} out of range in face {face} "
                       f"(the file has {nv} vertices; faces count from 0)")
    n = len(lst.counts)
    if lst.width is not None:
        w = lst.width
        if w < 3:
            return np.zeros((0, 3), idt), (None if fid is None else fid[:0]), n
        if w == 3:  # a copy in any case: items may be a view of the file's bytes
            return (items if copied else items.astype(idt)), fid, 0
        tri = np.empty((n, w - 2, 3), idt)
        tri[:, :, 0] = items[:, :1]
        tri[:, :, 1] = items[:, 1:w - 1]
        tri[:, :, 2] = items[:, 2:]
        return tri.reshape(-1, 3), (None if fid is None else np.repeat(fid, w - 2)), 0
    c = lst.counts
    ntri = np.maximum(c - 2, 0)
    skipped = int(np.count_nonzero(c < 3))
    T = int(ntri.sum())
    face = np.repeat(np.arange(n, dtype=np.int64), ntri)
    first = (np.cumsum(c) - c)[face]
    k = np.arange(T, dtype=np.int64) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    tri = np.empty((T, 3), idt)
    tri[:, 0] = items[first]
    tri[:, 1] = items[first + k + 1]
    tri[:, 2] = items[first + k + 2]
    return tri, (None if fid is None else fid[face]), skipped


# ----------------------------------------------------------------------- read


def _float_out(st, vals: dict, props: list[_Prop], idx: list[int]) -> np.ndarray:
    dt = np.dtype(np.float32 if all(props[i].dt == np.float32 for i in idx) else np.float64)
    cols = [vals[i] for i in idx]
    n, k = len(cols[0]), len(cols)
    a = cols[0]
    if (a.ndim == 1 and all(c.dtype == a.dtype and c.strides == a.strides for c in cols)
            and all(c.__array_interface__["data"][0] - a.__array_interface__["data"][0] == j * a.itemsize
                    for j, c in enumerate(cols))):
        # adjacent fields of the same type (x y z of a record): one strided copy
        return np.lib.stride_tricks.as_strided(a, (n, k), (a.strides[0], a.itemsize),
                                               writeable=False).astype(dt)
    out = np.empty((n, k), dt)
    for j, c in enumerate(cols):
        out[:, j] = c
    return out


def read_ply(path: str, info: dict | None = None) -> dict:
    """Read a PLY mesh: ``{"positions", "indices", "normals", "uvs", "face_ids"}``
    (see the module docstring). If `info` is a dict it receives ``format``,
    ``comments``, ``obj_info``, ``unused`` (``element.property`` names and
    whole elements that were skipped) and ``skipped_faces``."""
    path = os.fspath(path)
    data = _read_file(path)
    try:
        return _read(data, info)
    except _Bad as e:
        raise _fail(path, e) from None
    except (ValueError, IndexError, TypeError, OverflowError, MemoryError) as e:
        raise SceneError(f"malformed PLY file ({type(e).__name__}: {e})", SourceLoc(path)) from None
    finally:
        close_mapped(data)


def _read(data: bytes, info: dict | None) -> dict:
    h = _parse_header(data)
    if h.format == "ascii":
        st = _Ascii(_ascii_tokens(data, h.data_start, h.lines), memoryview(data)[h.data_start:])
        off = 0
    else:
        st = _Binary(data, "<" if h.format == "binary_little_endian" else ">")
        off = h.data_start

    vel = next((e for e in h.elements if e.name == "vertex"), None)
    fel = next((e for e in h.elements if e.name == "face"), None)
    if vel is None:
        raise _Bad("PLY file has no 'vertex' element")
    unused: list[str] = []

    vnames = {p.name: i for i, p in enumerate(vel.props)}
    missing = [a for a in "xyz" if a not in vnames or vel.props[vnames[a]].is_list]
    if missing:
        raise _Bad(f"PLY 'vertex' element has no scalar {', '.join(missing)} propert"
                   f"{'y' if len(missing) == 1 else 'ies'}", vel.line)

    def scalar(*names):
        if all(a in vnames and not vel.props[vnames[a]].is_list for a in names):
            return [vnames[a] for a in names]
        return None

    v_pos = scalar("x", "y", "z")
    v_nrm = scalar("nx", "ny", "nz")
    v_uv = next((ix for ix in (scalar(*pair) for pair in _UV_NAMES) if ix), None)
    vneed = set(v_pos) | set(v_nrm or ()) | set(v_uv or ())
    unused += [f"vertex.{p.name}" for i, p in enumerate(vel.props) if i not in vneed]

    f_idx = f_fid = None
    fneed: set[int] = set()
    if fel is not None:
        for i, p in enumerate(fel.props):
            if p.name in ("vertex_indices", "vertex_index") and p.is_list and f_idx is None:
                f_idx = i
            elif p.name == "face_indices" and not p.is_list and p.dt.kind in "iu":
                f_fid = i
        if f_idx is None:
            raise _Bad("PLY 'face' element has no 'vertex_indices' list property", fel.line)
        fneed = {f_idx} | ({f_fid} if f_fid is not None else set())
        unused += [f"face.{p.name}" for i, p in enumerate(fel.props) if i not in fneed]
    unused += [e.name for e in h.elements if e is not vel and e is not fel]

    wanted = {id(vel): vneed}
    if fel is not None:
        wanted[id(fel)] = fneed
    got: dict[int, dict] = {}
    for el in h.elements:
        if len(got) == len(wanted):
            break  # the elements after the last one we need are not read
        need = wanted.get(id(el), set())
        vals, off = _read_element(st, el, off, need)
        if id(el) in wanted:
            got[id(el)] = vals

    vv = got[id(vel)]
    nv = vel.count
    if nv == 0:
        positions = np.zeros((0, 3), np.float32 if all(vel.props[i].dt == np.float32 for i in v_pos) else np.float64)
        normals = np.zeros((0, 3), positions.dtype) if v_nrm else None
        uvs = np.zeros((0, 2), positions.dtype) if v_uv else None
    else:
        positions = _float_out(st, vv, vel.props, v_pos)
        normals = _float_out(st, vv, vel.props, v_nrm) if v_nrm else None
        uvs = _float_out(st, vv, vel.props, v_uv) if v_uv else None

    idt = np.int32 if nv <= 2**31 else np.int64
    indices, face_ids, skipped = np.zeros((0, 3), idt), None, 0
    if fel is not None and fel.count:
        fv = got[id(fel)]
        fid = None
        if f_fid is not None:
            p = fel.props[f_fid]
            fid = _ints(st, fv[f_fid], p.dt, "face_indices value")
            fid = fid.astype(np.int32 if p.dt.itemsize < 4 or p.dt == np.int32 else np.int64)
        indices, face_ids, skipped = _triangulate(st, fv[f_idx], fel.props[f_idx], nv, fid)
    elif fel is not None and f_fid is not None:
        face_ids = np.zeros(0, np.int32)

    if info is not None:
        info.update(format=h.format, comments=list(h.comments), obj_info=list(h.obj_info),
                    unused=unused, skipped_faces=skipped)
    return {"positions": positions, "indices": indices, "normals": normals,
            "uvs": uvs, "face_ids": face_ids}


# ---------------------------------------------------------------------- write


def write_ply(path: str, positions, indices, normals=None, uvs=None, face_ids=None,
              uv_names=("u", "v"), comment=None, double: bool = False, flip_v: bool = False) -> None:
    """Write a triangle mesh as binary little-endian PLY (gzip if `path` ends
    in ``.gz``).

    Vertex properties are float32 (float64 for an array given as float64 when
    `double` is true); ``vertex_indices`` is ``uchar`` count + ``int`` (``uint``
    when the mesh has more than 2^31 vertices); `face_ids` becomes pbrt-v4's
    ``int face_indices``. `uv_names` names the uv properties, `comment` (may
    have several lines) goes in ``comment`` lines. The bytes depend only on
    the arguments.

    The target's v convention: canonical uvs have v up (bottom-left origin),
    as pbrt reads PLY. Mitsuba reads PLY uvs with v = 0 at the top row of the
    image (FORMAT-FACTS "Image textures", verified by rendering; and
    tests/test_render_meshes.py), and LuxCore's v = 0 is the top row too
    (verified there for its inline meshes), so their writers pass
    ``flip_v=True`` (v written as 1 - v). LuxCore reads only properties
    named ``s``/``t``: pass ``uv_names=("s", "t")``.
    """
    path = os.fspath(path)
    loc = SourceLoc(path)

    def arr(a, width, what):
        a = np.asarray(a)
        if a.ndim == 0 or a.size % width or (a.ndim > 1 and a.shape[-1] != width):
            raise SceneError(f"cannot write PLY: {what} must have shape (n, {width}), got {a.shape}", loc)
        return a.reshape(-1, width)

    P = arr(positions, 3, "positions")
    n = len(P)
    I = arr(indices, 3, "indices")
    m = len(I)
    if I.dtype.kind not in "iu":
        if I.dtype.kind == "f" and np.array_equal(I, np.floor(I)):
            I = I.astype(np.int64)
        elif I.size:
            raise SceneError(f"cannot write PLY: indices must be integers, got {I.dtype}", loc)
    if n > 2**32:
        raise SceneError(f"cannot write PLY: {n} vertices do not fit 32-bit indices", loc)
    if m:
        lo, hi = int(I.min()), int(I.max())
        if lo < 0 or hi >= n:
            raise SceneError(f"cannot write PLY: vertex index {lo if lo < 0 else hi} out of range "
                             f"({n} vertices)", loc)
    N = arr(normals, 3, "normals") if normals is not None else None
    UV = arr(uvs, 2, "uvs") if uvs is not None else None
    for a, what in ((N, "normals"), (UV, "uvs")):
        if a is not None and len(a) != n:
            raise SceneError(f"cannot write PLY: {len(a)} {what} for {n} vertices", loc)
    F = None
    if face_ids is not None:
        F = np.asarray(face_ids).reshape(-1)
        if len(F) != m:
            raise SceneError(f"cannot write PLY: {len(F)} face_ids for {m} triangles", loc)
        if m and (F.dtype.kind not in "iu" or int(F.min()) < -2**31 or int(F.max()) > _INT32_MAX):
            raise SceneError("cannot write PLY: face_ids must be integers in the int32 range", loc)
    uv_names = tuple(uv_names)
    if len(uv_names) != 2 or not all(re.fullmatch(r"[^\s]+", str(s)) for s in uv_names):
        raise SceneError(f"cannot write PLY: bad uv property names {uv_names!r}", loc)

    def fdt(a):
        return np.dtype("<f8") if double and a.dtype == np.float64 else np.dtype("<f4")

    vfields = [(a, fdt(P)) for a in ("x", "y", "z")]
    if N is not None:
        vfields += [(a, fdt(N)) for a in ("nx", "ny", "nz")]
    if UV is not None:
        # flipped v is computed in float64 (below), and written as double when asked
        uv_dt = np.dtype("<f8" if double else "<f4") if flip_v else fdt(UV)
        vfields += [(str(a), uv_dt) for a in uv_names]
    itype, idt = ("int", "<i4") if n <= 2**31 else ("uint", "<u4")
    ffields = [("n", "u1"), ("v", idt, (3,))] + ([("f", "<i4")] if F is not None else [])

    def vertex_records(a: int, b: int) -> np.ndarray:
        V = np.empty(b - a, np.dtype(vfields))
        for k, name in enumerate("xyz"):
            V[name] = P[a:b, k]
        if N is not None:
            for k, name in enumerate(("nx", "ny", "nz")):
                V[name] = N[a:b, k]
        if UV is not None:
            V[str(uv_names[0])] = UV[a:b, 0]
            # in float64, where 1 - v is exact for float32 v: a float32 v that
            # read_serialized flipped (to float64) is written back bit for bit
            V[str(uv_names[1])] = 1 - UV[a:b, 1].astype(np.float64) if flip_v else UV[a:b, 1]
        return V

    def face_records(a: int, b: int) -> np.ndarray:
        Fa = np.empty(b - a, np.dtype(ffields))
        Fa["n"] = 3
        Fa["v"] = I[a:b]
        if F is not None:
            Fa["f"] = F[a:b]
        return Fa

    names = {np.dtype("<f4"): "float", np.dtype("<f8"): "double"}
    lines = ["ply", "format binary_little_endian 1.0"]
    if comment:
        lines += ["comment " + s.strip() if s.strip() else "comment" for s in str(comment).splitlines()]
    lines.append(f"element vertex {n}")
    lines += [f"property {names[np.dtype(t)]} {a}" for a, t in vfields]
    lines.append(f"element face {m}")
    lines.append(f"property list uchar {itype} vertex_indices")
    if F is not None:
        lines.append("property int face_indices")
    lines.append("end_header")
    header = ("\n".join(lines) + "\n").encode("utf-8")

    def write_body(f) -> None:
        # records made and written a block at a time: never a second full
        # copy of the mesh (the interleaved records of the whole file)
        f.write(header)
        for count, records in ((n, vertex_records), (m, face_records)):
            for a in range(0, count, _WRITE_ROWS):
                f.write(records(a, min(a + _WRITE_ROWS, count)).view(np.uint8))

    try:
        if path.endswith(".gz"):
            with open(path, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as g:
                write_body(g)
        else:
            with open(path, "wb") as f:
                write_body(f)
    except OSError as e:
        raise SceneError(f"cannot write PLY file: {e.strerror or e}", loc) from None

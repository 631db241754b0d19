"""Wavefront OBJ triangle meshes: read.

`read_obj(path)` returns a dict following `sceneport.scene.shapes.MeshData`
plus the per-face material and group of every triangle:

- ``positions`` (n, 3) float64, ``indices`` (m, 3) int32 (int64 beyond 2^31
  vertices), ``normals`` (n, 3) or None, ``uvs`` (n, 2) or None, as stored:
  OBJ's v axis points up with (0, 0) at the bottom-left of the image, which is
  the canonical convention (Mitsuba flips it on load because its own v points
  down: mitsuba3 src/shapes/obj.cpp ``flip_tex_coords`` default true).
  ``face_ids`` is None (OBJ has none).
- ``face_materials`` (m,) int32: index into ``materials`` (the ``usemtl``
  names in order of first use), -1 before any ``usemtl``;
  ``face_groups`` (m,) int32 into ``groups`` (the first name of each ``g``
  line; an ``o`` line starts a group too, named by the object: both label
  the faces that follow; -1 before any), ``mtllibs`` the ``mtllib`` file
  names. (Mitsuba 3's OBJ loader ignores all of these: one mesh per file.)
- Polygons are triangulated as a fan in file order, ``(v0 v1 v2) (v0 v2 v3)
  ..`` (as mitsuba3 src/shapes/obj.cpp does: ``tri[1] = tri[2]; tri[2] =
  id``), so winding is kept and the triangles of a polygon are consecutive.

Vertices: OBJ indexes positions, uvs and normals separately. When every face
corner uses the same index for all three (or only positions are given), the
vertex arrays are returned as stored, unreferenced vertices included.
Otherwise the mesh is re-indexed by unique (position, uv, normal) triples in
order of first use, like Mitsuba's OBJ loader (a hash map keyed on the
triple, mitsuba3 src/shapes/obj.cpp, which also drops unreferenced vertices)
and assimp's: vertices are split where the triples differ. Negative
(relative) indices are resolved against the elements defined before the
line, as the OBJ specification says (Mitsuba 3 does not accept them).

`read_obj_parts(path)` splits the same mesh by (material, group), in order of
first appearance: ``[(material_name or None, group_name or None, mesh)]``,
each mesh compacted to the vertices it uses.

Pass ``info={}`` to learn what was not used: ``info["unused"]`` maps each
statement or datum not in the returned mesh (``s``, ``l``, ``p``, ``vp``,
``v w``, ``vertex colours``, ``vt w``, ...) to the number of lines that had
it; ``info["skipped_faces"]`` counts faces of fewer than 3 corners;
``info["dropped"]`` names arrays dropped because only some faces had them
(a mesh with normals on some faces and not on others loses its normals: a
renderer would otherwise see zero normals).

Bad input (a malformed number, an index 0 or out of range, a face with
corners of different forms ``1/2`` and ``1//3``) raises `SceneError` at
``file:line:col``.

Speed and memory: the file is memory-mapped and parsed in blocks of about
8 MB with numpy (line kinds from the first bytes of each line; the numbers
of each kind parsed with one C-level ``np.fromstring`` call per block, about
50 MB/s for floats, which bounds the whole reader). Each block's faces are
triangulated and re-indexed before the next block is read, so the corner
triples of the file are never held: a block keeps only its triangles, as
position indices while every corner so far has the same index for all three
(they are then the result), else as vertex numbers from `_Reindex`, a hash
table of the unique triples (int32 slots, keys read back from the triples
of the vertices: 12 bytes a vertex plus 8 to 16 bytes of table, up to twice
the 12 while it grows). A file that turns out to need re-indexing after
aligned blocks re-indexes their stored triangles; one whose uvs or normals
must be dropped after they were used as keys is read again without them
(rare: some faces without uvs). Peak heap, measured with tracemalloc on a
generated 10M-triangle OBJ with split vertices (5M vertices): 691 MB for
520 MB of result arrays (float64 vertices, int32 indices, per-triangle
material and group), i.e. the result, the vertex arrays as stored while the
result's are gathered from them (one array at a time), the hash table and
about 7 times the block size of temporaries. An index out of range is found
from the largest index of each block, then located by parsing that block
again. Only statements other than ``v vt vn f`` (groups, materials...) go
through Python one line at a time. A vectorised fixed-point float parser was
tried and was slower than ``np.fromstring`` (one numpy pass per character
column).
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..diagnostics import SceneError, SourceLoc
from .mapped import close_mapped, map_file

__all__ = ["read_obj", "read_obj_parts"]

_BLOCK = 8 << 20  # bytes of text per block: the temporaries are a few times this
_TOKEN = re.compile(rb"\S+")
# line kinds
_OTHER, _V, _VT, _VN, _F, _SKIP = 0, 1, 2, 3, 4, 5


class _Bad(Exception):
    def __init__(self, message: str, line: int = 0, col: int = 0):
        super().__init__(message)
        self.message, self.line, self.col = message, line, col


def _exclusive(counts) -> np.ndarray:
    """Exclusive prefix sum: where each run starts (int64)."""
    c = np.asarray(counts, np.int64)
    return np.cumsum(c) - c


_BLANK = np.zeros(256, bool)
_BLANK[[9, 10, 11, 12, 13, 32]] = True  # whitespace and the newline


def _is_space(b: np.ndarray) -> np.ndarray:
    """Blanks within a line (not the newline)."""
    return _BLANK[b] & (b != 10)


def _numbers(buf: bytes, dtype, expected: int, what: str, lines):
    """Parse whitespace-separated numbers; on failure find the bad line."""
    try:
        vals = np.fromstring(buf, dtype=dtype, sep=" ") if buf.strip() else np.empty(0, dtype)
    except ValueError:
        vals = None
    if vals is not None and len(vals) == expected:
        return vals
    for text, lineno in lines():  # slow path, only to report the error
        keyword = re.match(rb"\s*\S+", text)
        for tok in _TOKEN.finditer(text, keyword.end()):
            value = tok.group().replace(b"/", b" ").split() if dtype != np.float64 else [tok.group()]
            try:
                for v in value:
                    float(v) if dtype == np.float64 else int(v)
            except ValueError:
                raise _Bad(f"bad {what}: {tok.group().decode('latin-1')!r} is not a number", lineno,
                           tok.start() + 1) from None
    raise _Bad(f"bad {what}")


class _Block:
    """One block of whole lines: byte array, line starts/ends, first non-blank."""

    def __init__(self, u8: np.ndarray, line0: int):
        self.u8 = u8
        nl = np.flatnonzero(u8 == 10)
        self.starts = np.concatenate([[0], nl + 1])
        self.ends = np.concatenate([nl, [len(u8)]])
        if self.starts[-1] == len(u8):  # the block ends with a newline
            self.starts, self.ends = self.starts[:-1], self.ends[:-1]
        self.line0 = line0  # 1-based number of the block's first line
        # first non-blank byte of each line (== end for a blank line); lines
        # rarely start with blanks, so advance only those, a byte at a time
        first = self.starts.copy()
        todo = np.flatnonzero(first < self.ends)
        while len(todo):
            todo = todo[_is_space(u8[first[todo]])]
            first[todo] += 1
            todo = todo[first[todo] < self.ends[todo]]
        self.first = first
        self.kinds = self._kinds()
        self.kind_of_byte = None  # the kind of each byte's line, made when needed
        self.newlines = None      # newline positions in the last `bodies` buffer

    def byte(self, pos: np.ndarray) -> np.ndarray:
        """Bytes at pos, 10 (newline) beyond the block."""
        out = np.full(len(pos), 10, np.uint8)
        ok = pos < len(self.u8)
        out[ok] = self.u8[pos[ok]]
        return out

    def _kinds(self) -> np.ndarray:
        f = self.first
        c0, c1, c2 = self.byte(f), self.byte(f + 1), self.byte(f + 2)
        sep1 = _is_space(c1) | (c1 == 10)
        sep2 = _is_space(c2) | (c2 == 10)
        k = np.full(len(f), _OTHER, np.int8)
        k[(f >= self.ends) | (c0 == ord("#"))] = _SKIP
        k[(c0 == ord("v")) & sep1] = _V
        k[(c0 == ord("v")) & (c1 == ord("t")) & sep2] = _VT
        k[(c0 == ord("v")) & (c1 == ord("n")) & sep2] = _VN
        k[(c0 == ord("f")) & sep1] = _F
        return k

    def text(self, i: int) -> bytes:
        return self.u8[self.starts[i]:self.ends[i]].tobytes()

    def bodies(self, kind: int, sel: np.ndarray, skip: int):
        """The bytes of the lines `sel` (all the lines of `kind`) with their
        keyword (`skip` bytes) blanked, newline-separated, and the number of
        tokens of each line. One boolean-mask copy of those lines' bytes."""
        if not len(sel):
            return np.zeros(0, np.uint8), np.zeros(0, np.int64)
        if self.kind_of_byte is None:
            self.kind_of_byte = np.repeat(self.kinds, np.diff(np.append(self.starts, len(self.u8))))
        buf = self.u8[self.kind_of_byte == kind]
        lens = np.diff(np.append(self.starts, len(self.u8)))[sel]
        key = _exclusive(lens) + (self.first[sel] - self.starts[sel])
        for j in range(skip):
            buf[key + j] = 32
        blank = _BLANK[buf]
        start = ~blank
        start[1:] &= blank[:-1]
        del blank
        tokpos = np.flatnonzero(start)
        del start
        self.newlines = np.flatnonzero(buf == 10)
        ntok = np.bincount(np.searchsorted(self.newlines, tokpos), minlength=len(sel))[:len(sel)]
        return buf, ntok


def _split_blocks(data, size: int):
    """Byte ranges of about `size` bytes, cut after a newline."""
    n = len(data)
    a = 0
    while a < n:
        b = min(a + size, n)
        if b < n:
            j = data.find(b"\n", b)
            b = n if j < 0 else j + 1
        yield a, b
        a = b


def _take(vals: np.ndarray, ntok: np.ndarray, width: int) -> np.ndarray:
    """The first `width` values of each line (lines have ntok values)."""
    if len(ntok) and np.all(ntok == width):
        return vals.reshape(-1, width)
    start = _exclusive(ntok)
    return vals[start[:, None] + np.arange(width)]


def _concat_and_free(parts: list) -> np.ndarray:
    """np.concatenate(parts), emptying `parts` as it goes (peak: the result
    plus one part, not twice the result)."""
    out = np.empty((sum(len(x) for x in parts),) + parts[0].shape[1:],
                   np.result_type(*parts))
    k = 0
    while parts:
        x = parts.pop(0)
        out[k:k + len(x)] = x
        k += len(x)
    return out


def _has_continuations(data) -> bool:
    """Whether a line ends with a backslash (scanned with numpy in blocks:
    mmap.find is slow)."""
    for a, b in _split_blocks(data, _BLOCK):
        u8 = np.frombuffer(data, np.uint8, b - a, a)
        k = np.flatnonzero(u8 == 92)
        if len(k):
            nxt = u8[np.minimum(k + 1, len(u8) - 1)]
            nxt2 = u8[np.minimum(k + 2, len(u8) - 1)]
            if np.any((nxt == 10) | ((nxt == 13) & (nxt2 == 10))):
                return True
    return False


def read_obj(path, info: dict | None = None) -> dict:
    """The whole OBJ file as one triangle mesh (see the module doc)."""
    path = os.fspath(path)
    data = map_file(path, "OBJ file")
    try:
        return _read(data, info)
    except _Bad as e:
        raise SceneError(e.message, SourceLoc(path, e.line, e.col if e.line else 0)) from None
    finally:
        close_mapped(data)


class _Restart(Exception):
    """Uvs or normals turned out to be dropped after the hash keys used them."""

    def __init__(self, ignore: frozenset):
        super().__init__()
        self.ignore = ignore


def _read(data, info: dict | None) -> dict:
    if len(data) == 0:
        data = b"\n"
    if _has_continuations(data):
        # line continuations: join them (rare; this copies the text once and
        # shifts the line numbers of later errors)
        data = re.sub(rb"\\\r?\n", b" ", bytes(data))
    if data.find(b"\n") < 0 and data.find(b"\r") >= 0:  # classic Mac line ends
        data = bytes(data).replace(b"\r", b"\n")
    ignore = frozenset()
    while True:
        try:
            return _read_blocks(data, info, ignore)
        except _Restart as r:  # rare: a file with uvs (or normals) on some faces only
            ignore = r.ignore


def _fan(ncorner: np.ndarray):
    """Corner numbers (within a block) of the fan triangles of its faces,
    flat, or None when every face is a triangle (corner k of triangle i is
    then corner 3i + k)."""
    if np.all(ncorner == 3):
        return None
    ntri = np.maximum(ncorner - 2, 0)
    tri_face = np.repeat(np.arange(len(ncorner)), ntri)
    j = np.arange(len(tri_face)) - np.repeat(_exclusive(ntri), ntri)
    c0 = _exclusive(ncorner)[tri_face]
    return np.stack([c0, c0 + j + 1, c0 + j + 2], 1).ravel()


class _Kind:
    """What the faces so far say about one of the uv or normal indices."""

    def __init__(self, name: str, ignored: bool):
        self.name = name
        self.ignored = ignored   # dropped: keys leave it out
        self.present = False     # some corner has it (one of a skipped face too)
        self.missing = False     # some corner of a triangle has not
        self.equal = True        # equal to the position index at every corner
        self.keyed = False       # a hash key used its values

    def update(self, idx: np.ndarray, p: np.ndarray, used: np.ndarray) -> None:
        self.present |= bool((idx >= 0).any())
        self.missing |= bool((used < 0).any())
        self.equal &= np.array_equal(idx, p)

    @property
    def dropped(self) -> bool:
        # only some faces have it: a renderer would otherwise see zeros (see the module doc)
        return self.present and self.missing

    @property
    def used(self) -> bool:
        return self.present and not self.missing and not self.ignored

    def aligned(self) -> bool:
        """Whether it may still be the position index (the counts aside)."""
        return not self.used or self.equal


def _read_blocks(data, info: dict | None, ignore: frozenset) -> dict:
    unused: dict[str, int] = {}
    skipped = 0
    P, T, N = [], [], []          # per block: value arrays
    tris = []                     # per block: (k, 3) int32 triangles, position indices or vertex numbers
    ntri_of_face = []             # per block: triangles of each face, when some face is not a triangle
    face_blocks = []              # per block with faces: what _locate needs, and the largest p, t, n
    kt, kn = _Kind("uvs", "uvs" in ignore), _Kind("normals", "normals" in ignore)
    reindex = None                # _Reindex once the vertices must be split
    counts = np.zeros(4, np.int64)  # elements defined so far, by kind (v, vt, vn)
    events = []                   # (face number before which it applies, kind, name)
    materials, groups, mtllibs = [], [], []
    n_faces = 0
    line0 = 1

    def keys_of(p, t, n):
        """(k, 3) int32 hash keys; -1 for an index that is not used."""
        keys = np.full((len(p), 3), -1, np.int32)
        keys[:, 0] = p
        for col, idx, kind in ((1, t, kt), (2, n, kn)):
            if kind.used:
                keys[:, col] = idx
                kind.keyed = True
        return keys

    def split_stored():
        """Switch to re-indexing: the triangles stored so far hold position
        indices, and their uv and normal indices were equal to them."""
        nonlocal reindex
        reindex = _Reindex(int(counts[_V]))
        for i, tri in enumerate(tris):
            flat = tri.ravel()
            tris[i] = reindex.add(keys_of(flat, flat, flat)).reshape(-1, 3)
            del flat

    for a, b in _split_blocks(data, _BLOCK):
        u8 = np.frombuffer(data, np.uint8, b - a, a)
        blk = _Block(u8, line0)
        kinds = blk.kinds
        lineno = line0 + np.arange(len(kinds))

        def lines_of(sel, blk=blk, lineno=lineno):
            return lambda: ((blk.text(i), int(lineno[i])) for i in sel)

        # --- vertex data
        for kind, skip, store, width, what in ((_V, 1, P, 3, "vertex"), (_VT, 2, T, 2, "texture coordinate"),
                                               (_VN, 2, N, 3, "normal")):
            sel = np.flatnonzero(kinds == kind)
            if not len(sel):
                continue
            buf, ntok = blk.bodies(kind, sel, skip)
            vals = _numbers(buf.tobytes(), np.float64, int(ntok.sum()), what, lines_of(sel))
            del buf
            lo = 1 if kind == _VT else 3
            short = np.flatnonzero(ntok < lo)
            if len(short):
                i = sel[short[0]]
                raise _Bad(f"bad {what}: {int(ntok[short[0]])} values, expected {lo}", int(lineno[i]), 1)
            if kind == _VT and np.any(ntok == 1):
                # 'vt u' alone: v = 0 (the OBJ specification's default)
                start = _exclusive(ntok)
                arr = np.zeros((len(sel), 2))
                arr[:, 0] = vals[start]
                two = ntok >= 2
                arr[two, 1] = vals[start[two] + 1]
            else:
                arr = _take(vals, ntok, width)
            extra = ntok > width
            if kind == _V and extra.any():
                unused["v w / vertex colours"] = unused.get("v w / vertex colours", 0) + int(extra.sum())
            elif kind == _VT and extra.any():
                unused["vt w"] = unused.get("vt w", 0) + int(extra.sum())
            elif kind == _VN and extra.any():
                i = sel[np.flatnonzero(extra)[0]]
                raise _Bad("bad normal: more than 3 values", int(lineno[i]), 1)
            store.append(arr)
            del vals, arr
        counts_at_start = counts.copy()
        for k in (_V, _VT, _VN):
            counts[k] += int(np.sum(kinds == k))

        # --- statements other than v vt vn f, one at a time (they are few)
        faces_before_line = _exclusive(kinds == _F) + n_faces
        for i in np.flatnonzero(kinds == _OTHER):
            text = blk.text(i).decode("utf-8", "replace")
            parts = text.split()
            kw, rest = parts[0], " ".join(parts[1:])
            at = int(faces_before_line[i])
            if kw == "usemtl":
                events.append((at, "m", rest))
            elif kw == "g":
                events.append((at, "g", rest.split()[0] if rest else "default"))
            elif kw == "o":
                events.append((at, "g", rest))
            elif kw == "mtllib":
                mtllibs.extend(parts[1:])
            else:
                unused[kw] = unused.get(kw, 0) + 1

        # --- faces, triangulated and re-indexed block by block
        face_corners = _block_faces(blk, counts_at_start)
        line0 += len(kinds)
        if face_corners is None:
            continue
        p, t, n, ncorner, _ = face_corners
        del face_corners
        largest = [int(x.max()) if len(x) else -1 for x in (p, t, n)]  # faces of no corners: none
        face_blocks.append((a, b, blk.line0, counts_at_start, *largest))
        del blk
        skipped += int(np.count_nonzero(ncorner < 3))
        n_faces += len(ncorner)
        corner = _fan(ncorner)  # corners of the triangles, in the order of their first use
        ntri_of_face.append(len(ncorner) if corner is None else np.maximum(ncorner - 2, 0).astype(np.int32))
        del ncorner
        for kind, idx in ((kt, t), (kn, n)):
            was_keyed = kind.keyed
            kind.update(idx, p, idx if corner is None else idx[corner])
            if kind.dropped and not kind.ignored:
                kind.ignored = True
                if was_keyed:
                    raise _Restart(ignore | {kind.name})
        if corner is not None:
            p, t, n = p[corner], t[corner], n[corner]
        del corner
        if reindex is None and not (kt.aligned() and kn.aligned()):
            split_stored()
        if reindex is None:
            tris.append(p.reshape(-1, 3))  # position indices: may stay as they are
        else:
            tris.append(reindex.add(keys_of(p, t, n)).reshape(-1, 3))
        del p, t, n

    positions = _concat_and_free(P) if P else np.zeros((0, 3))
    uvs_all = _concat_and_free(T) if T else None
    normals_all = _concat_and_free(N) if N else None
    nv, nt, nn_ = (len(positions), 0 if uvs_all is None else len(uvs_all),
                   0 if normals_all is None else len(normals_all))
    for col, count, what in ((4, nv, "vertex"), (5, nt, "texture coordinate"), (6, nn_, "normal")):
        for fb in face_blocks:
            if fb[col] >= count:
                _locate(data, fb, col - 4, count, what)

    if reindex is None and not ((not kt.used or nt == nv) and (not kn.used or nn_ == nv)):
        split_stored()
    indices = _concat_and_free(tris) if tris else np.zeros((0, 3), np.int32)
    if reindex is None:
        out_p = positions
        out_t = uvs_all if kt.used else None
        out_n = normals_all if kn.used else None
    else:
        # each array gathered from the first-use triple of its vertices, the
        # stored array freed before the next one is made
        src = reindex.src[:reindex.count]
        del reindex
        out_p = positions[src[:, 0]]
        del positions
        out_t = uvs_all[src[:, 1]] if kt.used else None
        del uvs_all
        out_n = normals_all[src[:, 2]] if kn.used else None
        del normals_all, src
    idt = np.int32 if len(out_p) <= 2**31 - 1 else np.int64
    indices = indices.astype(idt, copy=False)

    # --- materials and groups per face, then per triangle
    ntri = None  # triangles of each face, when some face is not one triangle
    if not all(isinstance(x, int) for x in ntri_of_face):
        ntri = np.concatenate([np.ones(x, np.int32) if isinstance(x, int) else x for x in ntri_of_face])
    del ntri_of_face
    per_tri = {}
    for kind, names in (("m", materials), ("g", groups)):
        ids_of = {}
        starts, ids = [0], [-1]
        for at, k, name in events:
            if k != kind:
                continue
            if name not in ids_of:
                ids_of[name] = len(names)
                names.append(name)
            starts.append(at)
            ids.append(ids_of[name])
        per_face = np.repeat(np.array(ids, np.int32), np.diff(np.append(starts, n_faces)))
        per_tri[kind] = per_face if ntri is None else np.repeat(per_face, ntri)
    if info is not None:
        info["unused"] = unused
        info["skipped_faces"] = skipped
        info["dropped"] = [k.name for k in (kt, kn) if k.dropped]
    return {"positions": out_p, "indices": indices, "normals": out_n, "uvs": out_t, "face_ids": None,
            "face_materials": per_tri["m"], "materials": materials,
            "face_groups": per_tri["g"], "groups": groups, "mtllibs": mtllibs}



# corner forms: p, p/t, p/t/n, p//n
_FORMS = {(0, 0): (1, (0,)), (1, 0): (2, (0, 1)), (2, 0): (3, (0, 1, 2)), (2, 1): (2, (0, 2))}


def _faces(blk: _Block, fsel, lineno, before):
    """Corner indices of the face lines `fsel`: p, t, n (0-based, -1 absent;
    int32 while the counts allow), corners per face, the faces' line numbers."""
    buf, ntok = blk.bodies(_F, fsel, 1)
    nl = blk.newlines
    nf = len(fsel)
    # per line: slashes and double slashes, to know each line's corner form
    slash = buf == ord("/")
    ns = np.bincount(np.searchsorted(nl, np.flatnonzero(slash)), minlength=nf)[:nf]
    dbl = np.flatnonzero(slash[:-1] & slash[1:])
    nd = np.bincount(np.searchsorted(nl, dbl), minlength=nf)[:nf] if len(dbl) else np.zeros(nf, np.int64)
    nt1 = np.maximum(ntok, 1)
    per, dper = ns // nt1, nd // nt1
    uniform = (per * ntok == ns) & (dper * ntok == nd) & (per <= 2) & ((dper == 0) | (per == 2))
    if not uniform.all():
        i = int(np.flatnonzero(~uniform)[0])
        raise _Bad("a face whose corners have different forms (e.g. 1/2 and 1//3) or more than 2 "
                   "slashes; not supported", int(lineno[fsel[i]]), 1)
    form = per * 2 + np.minimum(dper, 1)  # 0: p, 2: p/t, 4: p/t/n, 5: p//n
    width = np.select([form == 0, form == 2, form == 4, form == 5], [1, 2, 3, 2])
    buf[slash] = 32
    del slash
    vals = _numbers(buf.tobytes(), np.int64, int((ntok * width).sum()), "face index",
                    lambda: ((blk.text(i), int(lineno[i])) for i in fsel))
    del buf
    ncorner = ntok.astype(np.int32)
    total = int(ncorner.sum())
    flines = lineno[fsel].astype(np.int32)
    col = {0: None, 2: 1, 4: 1, 5: None}, {0: None, 2: None, 4: 2, 5: 1}  # uv, normal column by form
    if nf and np.all(form == form[0]):
        # one form for the whole block (the usual case): columns of a reshape
        f0, w0 = int(form[0]), int(width[0])
        v = vals.reshape(-1, w0)
        p = v[:, 0]
        t = v[:, col[0][f0]] if col[0][f0] is not None else np.zeros(total, np.int64)
        n = v[:, col[1][f0]] if col[1][f0] is not None else np.zeros(total, np.int64)
        has_t = np.full(total, col[0][f0] is not None)
        has_n = np.full(total, col[1][f0] is not None)
    else:
        line_of_corner = np.repeat(np.arange(nf), ncorner)
        f = form[line_of_corner]
        cstart = _exclusive(width[line_of_corner])
        p = vals[cstart]
        t = np.zeros(total, np.int64)
        n = np.zeros(total, np.int64)
        for fm in (2, 4):
            m = f == fm
            t[m] = vals[cstart[m] + 1]
        m = f == 4
        n[m] = vals[cstart[m] + 2]
        m = f == 5
        n[m] = vals[cstart[m] + 1]
        has_t = (f == 2) | (f == 4)
        has_n = (f == 4) | (f == 5)

    def line_of(k: int) -> int:
        return int(flines[np.searchsorted(np.cumsum(ncorner), k, side="right")])

    def resolve(a, present, defined, what):
        """1-based (or negative, relative) indices -> 0-based; -1 where absent."""
        bad0 = present & (a == 0)
        if bad0.any():
            k = int(np.flatnonzero(bad0)[0])
            raise _Bad(f"bad {what} index 0 (OBJ indices count from 1)", line_of(k), 1)
        out = a - 1
        neg = present & (a < 0)
        if neg.any():  # relative to the elements defined before the line
            out[neg] = a[neg] + np.repeat(defined, ncorner)[neg]
            before_first = neg & (out < 0)
            if before_first.any():
                k = int(np.flatnonzero(before_first)[0])
                raise _Bad(f"bad {what} index {int(a[k])}: refers before the first {what}", line_of(k), 1)
        out[~present] = -1
        return out.astype(np.int32) if len(out) and -1 <= out.min() and out.max() < 2**31 - 1 else out

    p = resolve(p, np.ones(total, bool), before[_V], "vertex")
    t = resolve(t, has_t, before[_VT], "texture coordinate")
    n = resolve(n, has_n, before[_VN], "normal")
    return p, t, n, ncorner, flines


def _block_faces(blk: _Block, counts_at_start: np.ndarray):
    """The block's faces (see `_faces`), or None when it has none;
    `counts_at_start`: the v, vt, vn defined before the block."""
    kinds = blk.kinds
    fsel = np.flatnonzero(kinds == _F)
    if not len(fsel):
        return None
    lineno = blk.line0 + np.arange(len(kinds))
    before = {k: (counts_at_start[k] + _exclusive(kinds == k))[fsel] for k in (_V, _VT, _VN)}
    return _faces(blk, fsel, lineno, before)


def _locate(data, face_block, which: int, count: int, what: str):
    """Raise the error for the first index >= count (of p, t or n: `which`)
    in a block of faces, parsed again (errors only: the corners of the
    blocks are not kept)."""
    a, b, line0, counts_at_start = face_block[:4]
    p, t, n, ncorner, flines = _block_faces(_Block(np.frombuffer(data, np.uint8, b - a, a), line0),
                                            counts_at_start)
    arr = (p, t, n)[which]
    k = int(np.flatnonzero(arr >= count)[0])
    face = int(np.searchsorted(np.cumsum(ncorner), k, side="right"))
    plural = {"vertex": "vertices"}.get(what, what + "s") if count != 1 else what
    raise _Bad(f"bad {what} index {int(arr[k]) + 1}: the file defines {count} {plural} "
               "(indices count from 1)", int(flines[face]), 1)


# ------------------------------------------------------------------ re-indexing


def _first_use(keys: np.ndarray):
    """The distinct rows of `keys` (k, 3) in order of first use: the row
    number of each one's first use, and each row's rank among them."""
    cols = [keys[:, j].astype(np.int64) for j in range(3)]
    cols = [c - c.min() for c in cols]
    span = [int(c.max()) + 1 for c in cols]
    if span[0] * span[1] * span[2] >= 2**62:
        # columns spread wider than the block: their ranks instead (the same
        # rows are equal), so that the three fit one int64
        for j, c in enumerate(cols):
            if span[j] > len(c):
                cols[j] = np.unique(c, return_inverse=True)[1].ravel()
                span[j] = int(cols[j].max()) + 1
    if span[0] * span[1] * span[2] < 2**62:
        # one int64 key per row (a block's indices span a small range)
        packed = cols[0] * (span[1] * span[2])
        packed += cols[1] * span[2]
        packed += cols[2]
        del cols
        _, first, inv = np.unique(packed, return_index=True, return_inverse=True)
    else:
        _, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    by_first = np.argsort(first)
    rank = np.empty(len(first), np.int32)
    rank[by_first] = np.arange(len(first), dtype=np.int32)
    return first[by_first], rank[inv.ravel()]


class _Reindex:
    """Vertex numbers for unique (position, uv, normal) index triples, in
    order of first use, built block by block (what Mitsuba does with a hash
    map, mitsuba3 src/shapes/obj.cpp). The table is open addressing with
    linear probing, at most half full, and holds only int32 vertex numbers:
    the key of a slot is read back from the triple of its vertex (`src`,
    which the output arrays are gathered from). Memory: 12 bytes per vertex
    for `src` (up to twice that while it grows) and 8 to 16 for the table."""

    _GROW = 1 << 20  # rows rehashed at a time when the table grows

    def __init__(self, expected: int):
        self.bits = max(10, int(2 * max(expected, 1) - 1).bit_length())
        self.table = np.full(1 << self.bits, -1, np.int32)
        self.src = np.empty((max(expected, 1024), 3), np.int32)  # (p, t, n) of each vertex
        self.count = 0

    def _hash(self, keys: np.ndarray) -> np.ndarray:
        k = keys.astype(np.uint64)  # -1 wraps: a fine key
        h = k[:, 0] * np.uint64(0x9E3779B97F4A7C15)
        h += k[:, 1] * np.uint64(0xC2B2AE3D27D4EB4F)
        h += k[:, 2] * np.uint64(0x165667B19E3779F9)
        h ^= h >> np.uint64(31)
        h *= np.uint64(0x9E3779B97F4A7C15)
        return (h >> np.uint64(64 - self.bits)).astype(np.int64)

    def _find(self, keys: np.ndarray, slot: np.ndarray) -> np.ndarray:
        """The vertex number of each key, -1 for keys not in the table."""
        found = np.full(len(keys), -1, np.int32)
        mask = len(self.table) - 1
        todo = np.arange(len(keys))
        while len(todo):
            v = self.table[slot[todo]]
            occupied = v >= 0
            todo, v = todo[occupied], v[occupied]
            same = (self.src[v] == keys[todo]).all(1)
            found[todo[same]] = v[same]
            todo = todo[~same]
            slot[todo] = (slot[todo] + 1) & mask
        return found

    def _insert(self, ids: np.ndarray, slot: np.ndarray) -> None:
        """Put the vertices `ids` (distinct keys, none in the table) in it."""
        mask = len(self.table) - 1
        todo = np.arange(len(ids))
        while len(todo):
            s = slot[todo]
            free = self.table[s] < 0
            claim, s = todo[free], s[free]
            self.table[s] = ids[claim]  # several claims of one slot: one wins
            won = self.table[s] == ids[claim]
            todo = np.concatenate([todo[~free], claim[~won]])
            slot[todo] = (slot[todo] + 1) & mask

    def _reserve(self, count: int) -> None:
        if count > len(self.src):
            src = np.empty((max(count, 2 * len(self.src)), 3), np.int32)
            src[:self.count] = self.src[:self.count]
            self.src = src
        if 2 * count > len(self.table):
            while 2 * count > (1 << self.bits):
                self.bits += 1
            self.table = np.full(1 << self.bits, -1, np.int32)
            for a in range(0, self.count, self._GROW):
                ids = np.arange(a, min(a + self._GROW, self.count), dtype=np.int32)
                self._insert(ids, self._hash(self.src[ids]))

    def add(self, keys: np.ndarray) -> np.ndarray:
        """Vertex numbers (int32) of the rows of `keys` (k, 3) int32; new
        triples are numbered in order of first use."""
        if not len(keys):
            return np.zeros(0, np.int32)
        first, rank = _first_use(keys)
        u = keys[first]
        del first
        ids = self._find(u, self._hash(u))
        new = np.flatnonzero(ids < 0)
        if len(new):
            n0, n1 = self.count, self.count + len(new)
            if n1 > 2**31 - 1:
                raise _Bad("more than 2^31 - 1 distinct vertices: not supported")
            self._reserve(n1)
            ids[new] = np.arange(n0, n1, dtype=np.int32)
            self.src[n0:n1] = u[new]
            self.count = n1
            self._insert(ids[new], self._hash(u[new]))
        return ids[rank]


def read_obj_parts(path, info: dict | None = None) -> list[tuple[str | None, str | None, dict]]:
    """The OBJ file split by (material, group), in order of first appearance;
    each part a mesh dict (positions, indices, normals, uvs; tangents and
    face_ids None): passes/meshes.triangle_subset."""
    from ..passes.meshes import triangle_subset
    mesh = read_obj(path, info)
    key = (mesh["face_materials"].astype(np.int64) + 1) * (len(mesh["groups"]) + 1) + mesh["face_groups"] + 1
    # triangles grouped by key with one stable sort (file order kept within a part)
    order = np.argsort(key, kind="stable")
    uniq, start = np.unique(key[order], return_index=True)
    bounds = np.append(start, len(order))
    parts = []
    for j in np.argsort(order[start], kind="stable"):  # parts in order of first appearance
        k = int(uniq[j])
        mi, gi = k // (len(mesh["groups"]) + 1) - 1, k % (len(mesh["groups"]) + 1) - 1
        tri = order[bounds[j]:bounds[j + 1]]
        parts.append((mesh["materials"][mi] if mi >= 0 else None, mesh["groups"][gi] if gi >= 0 else None,
                      triangle_subset(mesh, tri)))
    return parts

"""Reading and writing the images scenes refer to (environment maps, textures).

`read_image` returns ``float32`` arrays of shape ``(h, w, 3)``, row 0 the top
row of the picture, values *as stored*: no transfer function is undone, so an
8-bit file comes back as ``value / 255`` (16-bit PNG as ``value / 65535``)
and whoever knows the file's encoding (sRGB, gamma) applies it.  Alpha is
dropped; a greyscale file is repeated into three channels.

Formats:

``.exr``  OpenEXR via the ``OpenEXR`` package (half, float or uint pixels;
    R,G,B[,A], a layer's ``<layer>.R/G/B``, or Y / a single channel).  The
    data window is returned.
``.hdr`` (``.rgbe``, ``.pic``)  Radiance RGBE, read here with numpy: flat
    and run-length encoded scanlines, every orientation of the resolution
    line.  A byte triple with exponent e decodes as
    ``(m + 0.5) * 2**(e - 136)`` (Radiance's ``colr_color``; e = 0 is black).
    ``EXPOSURE`` is ignored (so does stb_image, which pbrt-v4 uses).  pbrt-v4
    (stb_image) and Mitsuba 3 decode without the ``+ 0.5``, so they see
    about 0.3% less (half a mantissa step) than the file's exact value;
    with Radiance's rounding the write/read round trip here is unbiased.
``.pfm``  Portable float map, ``PF`` (colour) and ``Pf`` (grey), both byte
    orders; stored bottom row first, flipped on read and write; values are
    multiplied by the header's ``|scale|`` (as pbrt-v3 and pbrt-v4 do).
``.png .jpg .jpeg .tga .bmp``  Pillow; 16-bit colour PNGs (which Pillow
    truncates to 8 bits) are decoded here (zlib + PNG un-filtering).

`write_image` writes ``.exr`` (float32, or half with ``half=True``; RGB, ZIP
compression), ``.hdr`` (flat RGBE, no run-length encoding), ``.pfm``
(little-endian; ``Pf`` for one-channel input) and ``.png`` (8-bit, values
clamped to [0, 1] and scaled by 255, no transfer function applied).

Every failure is a `SceneError` located at the file.

EXR library choice: imageio has no EXR backend in this environment (it needs
its FreeImage binary, pyav or opencv, none of them installed;
``imageio.v3.imwrite('x.exr', ...)`` raises "Could not find a backend"), so
there was nothing to race and the ``OpenEXR`` bindings are used; they are
also fast.  Measured here (OpenEXR 3.5.3, 2 cores, 2048x1024 RGB, best of 3,
through `write_image` / `read_image`):

    ============  =====  ===========  ==========  =======
    pixels        codec  write        read        size
    ============  =====  ===========  ==========  =======
    float32       ZIP    0.24 s       0.13 s      8.4 MB   (smooth map)
    float32       PIZ    0.73 s       0.17 s      9.9 MB   (smooth map)
    half          ZIP    0.16 s       0.08 s      1.0 MB   (smooth map)
    float32       ZIP    0.53 s       0.16 s      23.6 MB  (1% noise)
    float32       PIZ    1.11 s       0.23 s      19.5 MB  (1% noise)
    ============  =====  ===========  ==========  =======

ZIP is written: lossless, read by every renderer targeted, faster than PIZ,
and smaller on smooth maps (PIZ wins only on noisy ones).
"""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import numpy as np

from ..diagnostics import SceneError, SourceLoc

__all__ = ["read_image", "write_image", "READ_EXTENSIONS", "WRITE_EXTENSIONS"]

READ_EXTENSIONS = (".exr", ".hdr", ".rgbe", ".pic", ".pfm", ".png", ".jpg", ".jpeg",
                   ".tga", ".bmp")
WRITE_EXTENSIONS = (".exr", ".hdr", ".pfm", ".png")


class _Bad(Exception):
    """A format problem found while decoding; becomes a SceneError."""


def _err(path, message: str) -> SceneError:
    return SceneError(message, SourceLoc(str(path)))


# ---------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------


def read_image(path) -> np.ndarray:
    """Read an image as float32 ``(h, w, 3)``, linear *as stored* (8-bit
    values / 255, 16-bit / 65535, no sRGB or gamma decoding), row 0 at the
    top.  Raises `SceneError` for a missing, unreadable, unsupported or
    corrupt file."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in READ_EXTENSIONS:
        raise _err(path, f"unsupported image format {ext or '(no extension)'!r}; "
                         f"readable: {', '.join(READ_EXTENSIONS)}")
    if not p.is_file():
        raise _err(path, "image file not found" if not p.exists() else "not a regular file")
    try:
        if ext == ".exr":
            img = _read_exr(p)
        elif ext in (".hdr", ".rgbe", ".pic"):
            img = _read_hdr(p.read_bytes())
        elif ext == ".pfm":
            img = _read_pfm(p.read_bytes())
        else:
            img = _read_pillow(p)
    except SceneError:
        raise
    except _Bad as e:
        raise _err(path, f"cannot read {ext[1:].upper()} image: {e}") from None
    except MemoryError:
        raise _err(path, f"cannot read {ext[1:].upper()} image: out of memory") from None
    except Exception as e:  # library errors (OSError, RuntimeError, zlib, struct, ...)
        msg = str(e) or type(e).__name__
        raise _err(path, f"cannot read {ext[1:].upper()} image: {msg}") from None
    return _to_rgb32(img)


def image_size(path) -> tuple[int, int] | None:
    """(width, height) of an image from its header only (readers check
    sizes without decoding a large map); None when it cannot be told."""
    p = Path(path)
    ext = p.suffix.lower()
    try:
        if ext == ".exr":
            import OpenEXR
            lo, hi = OpenEXR.File(str(p), header_only=True).header()["dataWindow"]
            return int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
        if ext == ".pfm":
            tokens = p.read_bytes()[:256].split()
            return int(tokens[1]), int(tokens[2])
        if ext in (".hdr", ".rgbe", ".pic"):
            with open(p, "rb") as fh:
                for line in fh:
                    words = line.split()
                    if len(words) == 4 and words[0] in (b"-Y", b"+Y"):
                        return int(words[3]), int(words[1])
            return None
        from PIL import Image
        with Image.open(p) as im:  # lazy: the header only
            return im.size
    except Exception:  # noqa: BLE001 - unreadable here; read_image reports it when the pixels are needed
        return None


def write_image(path, array, *, half: bool = False) -> None:
    """Write ``array`` (``(h, w)``, ``(h, w, 1)``, ``(h, w, 3)`` or
    ``(h, w, 4)``; alpha dropped, grey repeated to RGB except for PFM) to
    `path`, the format chosen by its extension: ``.exr`` (float32, or half if
    `half`), ``.hdr`` (flat RGBE), ``.pfm`` or ``.png`` (8-bit, clamped, no
    transfer function).  Raises `SceneError` on failure."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in WRITE_EXTENSIONS:
        raise _err(path, f"cannot write image format {ext or '(no extension)'!r}; "
                         f"writable: {', '.join(WRITE_EXTENSIONS)}")
    try:
        a = np.asarray(array)
        if a.ndim == 3 and a.shape[2] == 1:
            a = a[:, :, 0]
        if a.ndim == 3 and a.shape[2] == 4:
            a = a[:, :, :3]
        if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)) or a.shape[0] < 1 \
                or a.shape[1] < 1:
            raise _Bad(f"expected an image of shape (h, w), (h, w, 1), (h, w, 3) or "
                       f"(h, w, 4), got {a.shape}")
        if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)
                or a.dtype == bool):
            raise _Bad(f"cannot write pixels of type {a.dtype}")
        a = a.astype(np.float32)
        if ext == ".pfm":
            data = _encode_pfm(a)
        else:
            if a.ndim == 2:
                a = np.repeat(a[:, :, None], 3, axis=2)
            if ext == ".exr":
                _write_exr(p, a, half)
                return
            data = _encode_hdr(a) if ext == ".hdr" else _encode_png8(a)
        p.write_bytes(data)
    except SceneError:
        raise
    except _Bad as e:
        raise _err(path, f"cannot write {ext[1:].upper()} image: {e}") from None
    except Exception as e:
        msg = str(e) or type(e).__name__
        raise _err(path, f"cannot write {ext[1:].upper()} image: {msg}") from None


def _to_rgb32(img: np.ndarray) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    elif a.shape[2] == 2:  # grey + alpha
        a = np.repeat(a[:, :, :1], 3, axis=2)
    elif a.shape[2] > 3:
        a = a[:, :, :3]
    return np.ascontiguousarray(a, dtype=np.float32)


# ---------------------------------------------------------------------------
# OpenEXR
# ---------------------------------------------------------------------------


def _read_exr(p: Path) -> np.ndarray:
    import OpenEXR

    with open(p, "rb") as fh:
        magic = fh.read(4)
    if magic != b"\x76\x2f\x31\x01":
        raise _Bad("not an OpenEXR file (bad magic number)")
    f = OpenEXR.File(str(p), separate_channels=True)
    if not f.parts:
        raise _Bad("the file has no image parts")
    part = f.parts[0]
    chans = {name: ch.pixels for name, ch in part.channels.items()}
    if not chans:
        raise _Bad("the file has no channels")

    def pick(names):
        return [chans[n] for n in names] if all(n in chans for n in names) else None

    planes = pick(("R", "G", "B"))
    if planes is None:
        # a layer's R, G, B (the first layer in name order that has all three)
        layers = sorted({n[:-2] for n in chans if n.endswith((".R", ".G", ".B"))})
        for layer in layers:
            planes = pick((f"{layer}.R", f"{layer}.G", f"{layer}.B"))
            if planes is not None:
                break
    if planes is None:
        planes = pick(("Y",))
    if planes is None:
        colour = [n for n in sorted(chans) if n not in ("A",) and not n.endswith(".A")]
        if len(colour) == 1:
            planes = [chans[colour[0]]]
        else:
            raise _Bad("no R, G, B or Y channels (has " + ", ".join(sorted(chans)) + ")")
    shapes = {pl.shape for pl in planes}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise _Bad("channels are subsampled or of different sizes, which is not supported")
    if any(pl.dtype.kind not in "fui" for pl in planes):
        raise _Bad("unsupported channel pixel type")
    return np.stack([pl.astype(np.float32) for pl in planes], axis=-1)


def _write_exr(p: Path, a: np.ndarray, half: bool) -> None:
    import OpenEXR

    rgb = np.ascontiguousarray(a, dtype=np.float16 if half else np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"RGB": rgb}).write(str(p))


# ---------------------------------------------------------------------------
# Radiance RGBE
# ---------------------------------------------------------------------------

_RES_RE = re.compile(rb"^([-+])([XY])\s+(\d+)\s+([-+])([XY])\s+(\d+)\s*$")


def _read_hdr(data: bytes) -> np.ndarray:
    if not data.startswith(b"#?"):
        raise _Bad("not a Radiance file (no '#?' signature)")
    pos = 0
    fmt = None
    # header: lines up to an empty line
    while True:
        nl = data.find(b"\n", pos)
        if nl < 0:
            raise _Bad("truncated header (no blank line before the resolution)")
        line = data[pos:nl].rstrip(b"\r")
        pos = nl + 1
        if not line:
            break
        if line.startswith(b"FORMAT="):
            fmt = line[7:].strip()
    if fmt is not None and fmt != b"32-bit_rle_rgbe":
        raise _Bad(f"unsupported pixel format {fmt.decode('latin-1')!r} "
                   f"(only 32-bit_rle_rgbe)")
    nl = data.find(b"\n", pos)
    if nl < 0:
        raise _Bad("missing resolution line")
    m = _RES_RE.match(data[pos:nl].rstrip(b"\r"))
    if not m or m.group(2) == m.group(5):
        raise _Bad(f"bad resolution line {data[pos:nl][:40]!r}")
    pos = nl + 1
    s1, a1, n1, s2, a2, n2 = m.groups()
    n_lines, n_per_line = int(n1), int(n2)
    if n_lines <= 0 or n_per_line <= 0:
        raise _Bad("empty image")
    if n_lines * n_per_line > 1 << 30:
        raise _Bad("image too large")
    body = memoryview(data)[pos:]
    rgbe = _decode_rgbe_scanlines(body, n_lines, n_per_line)  # (n_lines, n_per_line, 4)
    # orient to rows top to bottom, columns left to right.  Radiance's Y
    # points up (-Y: from the top down), X to the right.
    if a1 == b"Y":
        if s1 == b"+":
            rgbe = rgbe[::-1]
        if s2 == b"-":
            rgbe = rgbe[:, ::-1]
    else:  # scanlines are columns
        rgbe = rgbe.transpose(1, 0, 2)
        if s2 == b"+":
            rgbe = rgbe[::-1]
        if s1 == b"-":
            rgbe = rgbe[:, ::-1]
    return _rgbe_to_float(rgbe)


def _decode_rgbe_scanlines(body: memoryview, n_lines: int, w: int) -> np.ndarray:
    out = bytearray()
    pos = 0
    size = len(body)
    flat_len = 4 * w
    for y in range(n_lines):
        if pos + 4 > size:
            raise _Bad(f"truncated pixel data (scanline {y} of {n_lines})")
        b0, b1, b2, b3 = body[pos], body[pos + 1], body[pos + 2], body[pos + 3]
        if 8 <= w < 0x8000 and b0 == 2 and b1 == 2 and not (b2 & 0x80):
            # new-style run-length encoding: four channels, each runs/literals
            if (b2 << 8) | b3 != w:
                raise _Bad(f"scanline {y}: encoded width {(b2 << 8) | b3} != {w}")
            pos += 4
            line = bytearray()
            for c in range(4):
                n = 0
                while n < w:
                    if pos >= size:
                        raise _Bad(f"truncated run-length data (scanline {y})")
                    k = body[pos]
                    if k > 128:
                        k -= 128
                        if n + k > w or pos + 1 >= size:
                            raise _Bad(f"bad run-length data (scanline {y})")
                        line += bytes((body[pos + 1],)) * k
                        pos += 2
                    else:
                        if k == 0 or n + k > w or pos + 1 + k > size:
                            raise _Bad(f"bad run-length data (scanline {y})")
                        line += body[pos + 1:pos + 1 + k]
                        pos += 1 + k
                    n += k
            # planar (R..., G..., B..., E...) to interleaved
            out += np.frombuffer(bytes(line), np.uint8).reshape(4, w).T.tobytes()
        else:
            if pos + flat_len > size:
                raise _Bad(f"truncated pixel data (scanline {y} of {n_lines})")
            chunk = body[pos:pos + flat_len]
            px = np.frombuffer(chunk, np.uint8).reshape(w, 4)
            if np.any((px[:, 0] == 1) & (px[:, 1] == 1) & (px[:, 2] == 1)):
                raise _Bad("old-style (pre-1991) run-length encoding is not supported")
            out += chunk
            pos += flat_len
    return np.frombuffer(bytes(out), np.uint8).reshape(n_lines, w, 4)


def _rgbe_to_float(rgbe: np.ndarray) -> np.ndarray:
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e == 0, 0.0, np.ldexp(1.0, e - 136)).astype(np.float32)
    return (rgbe[..., :3].astype(np.float32) + 0.5) * scale[..., None]


def _encode_hdr(a: np.ndarray) -> bytes:
    h, w, _ = a.shape
    v = np.nan_to_num(a.astype(np.float64), nan=0.0, posinf=1e38, neginf=0.0)
    v = np.clip(v, 0.0, 1e38)
    mx = v.max(axis=2)
    mant, ex = np.frexp(mx)  # mx = mant * 2**ex, mant in [0.5, 1)
    ok = mx >= 1e-32
    scale = np.where(ok, mant * 256.0 / np.where(ok, mx, 1.0), 0.0)
    rgb = np.minimum(np.floor(v * scale[..., None]), 255).astype(np.uint8)
    e = np.where(ok, ex + 128, 0).astype(np.uint8)
    pix = np.concatenate([rgb, e[..., None]], axis=2)
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode("ascii")
    return header + pix.tobytes()


# ---------------------------------------------------------------------------
# PFM
# ---------------------------------------------------------------------------


def _read_pfm(data: bytes) -> np.ndarray:
    # header: "PF"|"Pf", width, height, scale -- whitespace separated, then
    # exactly one whitespace character before the binary data
    tokens = []
    pos = 0
    n = len(data)
    while len(tokens) < 4:
        while pos < n and data[pos:pos + 1].isspace():
            pos += 1
        start = pos
        while pos < n and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos or pos - start > 64:
            raise _Bad("truncated or malformed header")
        tokens.append(data[start:pos])
    pos += 1  # the single whitespace character
    kind, ws, hs, ss = tokens
    if kind not in (b"PF", b"Pf"):
        raise _Bad(f"not a PFM file (starts with {kind[:8]!r}, expected 'PF' or 'Pf')")
    try:
        w, h, scale = int(ws), int(hs), float(ss)
    except ValueError:
        raise _Bad("malformed width, height or scale in the header") from None
    if w <= 0 or h <= 0 or scale == 0 or not np.isfinite(scale):
        raise _Bad(f"bad header values (width {w}, height {h}, scale {scale})")
    c = 3 if kind == b"PF" else 1
    count = w * h * c
    if n - pos < 4 * count:
        raise _Bad(f"truncated pixel data ({n - pos} bytes, need {4 * count})")
    dt = np.dtype("<f4") if scale < 0 else np.dtype(">f4")
    img = np.frombuffer(data, dtype=dt, count=count, offset=pos).reshape(h, w, c)
    img = img[::-1].astype(np.float32)  # bottom row first in the file
    if abs(scale) != 1.0:
        img *= abs(scale)
    return img


def _encode_pfm(a: np.ndarray) -> bytes:
    h, w = a.shape[:2]
    kind = b"Pf" if a.ndim == 2 else b"PF"
    body = np.ascontiguousarray(a[::-1], dtype="<f4").tobytes()
    return kind + f"\n{w} {h}\n-1.0\n".encode("ascii") + body


# ---------------------------------------------------------------------------
# Pillow formats (and 16-bit colour PNG)
# ---------------------------------------------------------------------------


def _read_pillow(p: Path) -> np.ndarray:
    with open(p, "rb") as fh:
        head = fh.read(33)
    if head.startswith(b"\x89PNG\r\n\x1a\n") and len(head) >= 29 and head[12:16] == b"IHDR":
        depth, ctype, interlace = head[24], head[25], head[28]
        if depth == 16 and ctype in (2, 4, 6):
            if interlace:
                raise _Bad("interlaced 16-bit colour PNG is not supported")
            return _read_png16(p.read_bytes())

    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(p) as im:
            im.load()
            mode = im.mode
            if mode.startswith("I;16"):
                return np.asarray(im, dtype=np.float32) / 65535.0
            if mode == "I":  # 16-bit greyscale PNG, in some Pillow versions
                return np.asarray(im, dtype=np.float32) / 65535.0
            if mode == "F":
                return np.asarray(im, dtype=np.float32)
            if mode not in ("RGB", "L"):
                im = im.convert("RGBA" if "A" in mode or "transparency" in im.info else "RGB")
            return np.asarray(im, dtype=np.float32) / 255.0
    except UnidentifiedImageError:
        raise _Bad("not a recognised image file") from None


def _read_png16(data: bytes) -> np.ndarray:
    """16-bit PNG (grey+alpha, RGB, RGBA), non-interlaced: inflate the IDAT
    stream and undo the per-row filters."""
    pos = 8
    idat = []
    ihdr = None
    while pos + 8 <= len(data):
        length, ctype = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if len(chunk) != length:
            raise _Bad("truncated chunk")
        if ctype == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", chunk)
        elif ctype == b"IDAT":
            idat.append(chunk)
        elif ctype == b"IEND":
            break
        pos += 12 + length
    if ihdr is None or not idat:
        raise _Bad("missing IHDR or IDAT chunk")
    w, h, depth, colour, _, _, _ = ihdr
    nch = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    bpp = 2 * nch
    raw = zlib.decompress(b"".join(idat))
    stride = 1 + w * bpp
    if len(raw) < h * stride:
        raise _Bad("truncated image data")
    rows = np.frombuffer(raw, np.uint8, count=h * stride).reshape(h, stride)
    ftype = rows[:, 0]
    if np.any(ftype > 4):
        raise _Bad("bad row filter type")
    pix = _png_unfilter(rows[:, 1:].reshape(h, w, bpp), ftype)
    vals = pix.reshape(h, w, nch, 2).astype(np.uint16)
    vals = (vals[..., 0] << 8) | vals[..., 1]
    return vals.astype(np.float32) / 65535.0


def _png_unfilter(f: np.ndarray, ftype: np.ndarray) -> np.ndarray:
    """Undo PNG filtering of ``f[h, w, bpp]`` (bytes; ``ftype[h]`` per row).

    A byte depends on its left, upper and upper-left neighbours, so all the
    pixels of one anti-diagonal ``x + y = k`` can be undone at once: the
    image is skewed (``S[k, y] = f[y, k - y]``) and undone one diagonal per
    numpy step, each row with its own filter type.  Cells left of the image
    stay zero, which is what PNG takes for missing neighbours."""
    h, w, bpp = f.shape
    k_total = w + h - 1
    ys, xs = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    skew = np.zeros((k_total + 1, h + 1, bpp), np.int16)  # index 0: k = -1
    skew[xs + ys + 1, ys + 1] = f
    rec = np.zeros((k_total + 2, h + 1, bpp), np.int16)  # 0: k = -2, 1: k = -1; row 0: y = -1
    t = ftype.astype(np.int16)[:, None]
    is_sub, is_up, is_avg, is_paeth = (t == 1), (t == 2), (t == 3), (t == 4)
    for k in range(k_total):
        a = rec[k + 1, 1:]  # left: (y, x - 1)
        b = rec[k + 1, :-1]  # up: (y - 1, x)
        c = rec[k, :-1]  # up-left: (y - 1, x - 1)
        pa = np.abs(b - c)
        pb = np.abs(a - c)
        pc = np.abs(a + b - 2 * c)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
        pred = np.where(is_sub, a, np.where(is_up, b, np.where(is_avg, (a + b) >> 1,
                                                                 np.where(is_paeth, paeth, 0))))
        rec[k + 2, 1:] = (skew[k + 1, 1:] + pred) & 255
    return rec[xs + ys + 2, ys + 1].astype(np.uint8)


def _encode_png8(a: np.ndarray) -> bytes:
    from io import BytesIO

    from PIL import Image

    v = np.nan_to_num(a, nan=0.0, posinf=1.0, neginf=0.0)
    b = np.rint(np.clip(v, 0.0, 1.0) * 255.0).astype(np.uint8)
    buf = BytesIO()
    Image.fromarray(b, "RGB").save(buf, format="PNG")
    return buf.getvalue()


"""Pass: image files converted to a file type and colour encoding the target
reads.

Colour encodings (`ImageTexture.encoding`, canonical): ``"srgb"`` (the IEC
61966-2-1 curve), ``"linear"``, ``"gamma G"`` (a pure power, stored =
linear^(1/G)). They apply to 8/16-bit files; float files (EXR, HDR, PFM)
are linear in every renderer here, except that LuxCore applies its
``gamma`` to every file type (FORMAT-FACTS), so its writer must declare
gamma 1 for them.

What each target can declare for an 8-bit file (`EXPRESSIBLE`):
pbrt-v4 ``encoding`` "sRGB" / "linear" / "gamma G" (src/pbrt/textures.cpp,
util/colorspace ``ColorEncoding::Get``); pbrt-v3 ``bool gamma`` (the sRGB
curve or nothing, src/textures/imagemap.cpp); Mitsuba 3 ``bitmap`` ``raw``
(sRGB or linear, src/textures/bitmap.cpp); Mitsuba 0.6 ``bitmap`` ``gamma``
(-1 = sRGB, else a power); LuxCore and LuxRender ``gamma`` (a power only,
slg/imagemap/imagemap.cpp). An encoding a target cannot declare is not
approximated: the pixels are decoded to linear and written as a float file
(EXR, or PFM where EXR is not read), which is exact to float precision and
needs no curve at all.

File types each target reads (`READS`), for textures and for environment
maps. pbrt-v3 itself reads .exr/.tga/.pfm/.png (src/core/imageio.cpp
`ReadImage`), not .hdr; rs_pbrt, the pbrt-v3 renderer on the registries,
reads only Radiance .hdr environment maps (anything else silently becomes
white light). So "pbrt-v3/rs_pbrt" is a target of its own here: pbrt-v3 as
rs_pbrt reads it, chosen by writing for the renderer "rs_pbrt"
(`Output.renderer`, the CLI's `--for rs_pbrt`).

Names are stable: a relative name inside the scene's folder keeps its path
(its extension changed when converted), any other goes to
``textures/<stem>.<ext>``; numbered by `Output.unique` when taken, so the
same input gives the same output.
"""

from __future__ import annotations

import os

import numpy as np

from ..assets.images import read_image, write_image
from ..diagnostics import Diagnostics, SceneError
from ..output import Output

FLOAT_EXTS = (".exr", ".hdr", ".rgbe", ".pic", ".pfm")
EIGHT_BIT_EXTS = (".png", ".jpg", ".jpeg", ".tga", ".bmp")

READS = {
    # pbrt-v3 reads .pfm too, but rs_pbrt 0.9.12 panics on a .pfm imagemap
    # and misreads an .hdr one (0.07 for a constant 0.3); it reads .exr
    # textures but keeps them as 8-bit linear values (0.017 renders as 4/255):
    # dark float textures lose precision there (measured here)
    "pbrt-v3/rs_pbrt": (".exr", ".tga", ".png"),
    "pbrt-v3": (".exr", ".tga", ".png", ".pfm"),
    "pbrt-v4": (".exr", ".png", ".pfm", ".hdr", ".tga", ".jpg", ".jpeg", ".bmp"),
    "mitsuba-3": (".exr", ".hdr", ".rgbe", ".pfm", ".png", ".jpg", ".jpeg", ".tga", ".bmp"),
    "mitsuba-0.6": (".exr", ".hdr", ".rgbe", ".pfm", ".png", ".jpg", ".jpeg", ".tga", ".bmp"),
    "luxcore": (".exr", ".hdr", ".pfm", ".png", ".jpg", ".jpeg", ".tga", ".bmp"),
    "luxrender": (".exr", ".hdr", ".pfm", ".png", ".jpg", ".jpeg", ".tga", ".bmp"),
    # tungsten src/core/io/ImageIO.cpp: stb_image types, .hdr, and .exr
    # only when built with OpenEXR, so float files are written as .hdr
    "tungsten": (".hdr", ".png", ".jpg", ".jpeg", ".tga", ".bmp"),
}
# The float format written when a conversion is needed.
FLOAT_EXT = {"pbrt-v3": ".exr", "pbrt-v3/rs_pbrt": ".exr", "pbrt-v4": ".exr", "mitsuba-3": ".exr", "mitsuba-0.6": ".exr",
             "luxcore": ".exr", "luxrender": ".exr", "tungsten": ".hdr"}
# Environment maps: the type written for each target (see the module doc).
ENV_MAP_EXT = {"pbrt-v3": ".exr", "pbrt-v3/rs_pbrt": ".hdr", "pbrt-v4": ".exr", "mitsuba-3": ".exr", "mitsuba-0.6": ".exr",
               "luxcore": ".exr", "luxrender": ".exr"}
ENV_MAP_MAPPING = {"pbrt-v4": "equal-area"}  # every other target: equirect
# Environment-map file types, where they differ from `READS`.
ENV_MAP_READS = {"pbrt-v3/rs_pbrt": (".hdr", ".rgbe", ".pic")}

EXPRESSIBLE = {
    "pbrt-v4": ("srgb", "linear", "gamma"),
    "pbrt-v3": ("srgb", "linear"),
    "pbrt-v3/rs_pbrt": ("srgb", "linear"),
    "mitsuba-3": ("srgb", "linear"),
    "mitsuba-0.6": ("srgb", "linear", "gamma"),
    "luxcore": ("linear", "gamma"),
    "luxrender": ("linear", "gamma"),
    # tungsten src/core/textures/BitmapTexture.cpp: bool gamma_correct (sRGB)
    "tungsten": ("srgb", "linear"),
}


# ------------------------------------------------------------------ encodings

def parse_encoding(encoding: str) -> tuple[str, float]:
    """("srgb" | "linear" | "gamma", exponent)."""
    e = encoding.strip().lower()
    if e in ("srgb", "linear"):
        return e, 1.0
    if e.startswith("gamma"):
        try:
            g = float(e.split()[1])
        except (IndexError, ValueError):
            raise SceneError(f"bad colour encoding '{encoding}' (expected 'gamma G')") from None
        if g <= 0:
            raise SceneError(f"bad colour encoding '{encoding}': the exponent must be positive")
        return ("linear", 1.0) if g == 1.0 else ("gamma", g)
    raise SceneError(f"unknown colour encoding '{encoding}' (srgb, linear, gamma G)")


def decode(stored: np.ndarray, encoding: str) -> np.ndarray:
    """Stored values (0..1) to linear."""
    kind, g = parse_encoding(encoding)
    v = np.asarray(stored, dtype=np.float64)
    if kind == "srgb":
        return np.where(v <= 0.04045, v / 12.92, ((np.maximum(v, 0) + 0.055) / 1.055) ** 2.4)
    if kind == "gamma":
        return np.maximum(v, 0) ** g
    return v


def encode(linear: np.ndarray, encoding: str) -> np.ndarray:
    """Linear values to stored values (the inverse of `decode`)."""
    kind, g = parse_encoding(encoding)
    v = np.asarray(linear, dtype=np.float64)
    if kind == "srgb":
        return np.where(v <= 0.0031308, v * 12.92, 1.055 * np.maximum(v, 0) ** (1 / 2.4) - 0.055)
    if kind == "gamma":
        return np.maximum(v, 0) ** (1.0 / g)
    return v


def can_express(encoding: str, target: str) -> bool:
    kind, _ = parse_encoding(encoding)
    return kind in EXPRESSIBLE.get(target, ("srgb", "linear"))


# ------------------------------------------------------------------ textures

def _stem(filename: str) -> str:
    base = os.path.basename(filename)
    for ext in (".gz",):
        if base.lower().endswith(ext):
            base = base[: -len(ext)]
    return os.path.splitext(base)[0] or "image"


def _written_name(filename: str, ext: str) -> str:
    """Where a texture goes in the output folder: a relative name inside the
    scene's folder keeps its path (so names survive a round trip, as
    formats/asset_copy.py does), anything else goes to ``textures/``; `ext`
    is the extension written."""
    norm = os.path.normpath(filename)
    if os.path.isabs(filename) or norm.startswith(".."):
        return f"textures/{_stem(filename)}{ext}"
    return os.path.join(os.path.dirname(norm), _stem(filename) + ext).replace(os.sep, "/")


# pbrt-v3 (src/core/mipmap.h, MIPMap constructor, and rs_pbrt's port)
# resamples a texture whose sides are not powers of two with a Lanczos
# windowed sinc and clamps the result only below at 0: a sharp 8-bit image
# rings above 1, and a "substrate" Ks above 1 makes FresnelBlend's diffuse
# term (1 - Rs) negative, which rs_pbrt's path integrator panics on
# (integrators/path.rs:138; measured on luxrender-testsuite/fullcornell-path,
# whose Ks is a 1009x953 image). Such images are written already resized to
# powers of two with a filter of non-negative weights, so nothing overshoots.
POW2_TARGETS = ("pbrt-v3", "pbrt-v3/rs_pbrt")


def _is_pow2(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


def _resize_to_pow2(img: np.ndarray) -> np.ndarray:
    """Resize to the nearest powers of two (rounded up) with PIL's bilinear
    (triangle) filter: non-negative weights, so values stay in range."""
    from PIL import Image
    h, w = img.shape[:2]
    size = (1 << max(w - 1, 0).bit_length(), 1 << max(h - 1, 0).bit_length())
    chans = [np.asarray(Image.fromarray(np.ascontiguousarray(img[..., c], dtype=np.float32), "F")
                        .resize(size, Image.BILINEAR)) for c in range(img.shape[2])]
    return np.stack(chans, -1).astype(np.float32)


def _image_size(path: str) -> tuple[int, int] | None:
    try:
        from PIL import Image
        with Image.open(path) as im:
            return im.size
    except Exception:  # not a PIL type (EXR, PFM...): read it whole
        return None


def texture_for_target(filename: str, encoding: str, target: str, out: Output,
                       diagnostics: Diagnostics, base_dir: str = ".",
                       copied: dict | None = None) -> tuple[str, str]:
    """Make an image texture readable by `target`: returns (file name inside
    the output folder, encoding the writer must declare). The file is copied
    when the target reads its type and can declare its encoding (or it is a
    float file); otherwise it is decoded to linear and written as a float
    file (``encoding`` then "linear"). `copied` (optional) remembers plain
    copies so that one file read with two encodings is copied once."""
    src = filename if os.path.isabs(filename) else os.path.join(base_dir, filename)
    ext = os.path.splitext(filename)[1].lower()
    is_float = ext in FLOAT_EXTS
    reads = READS.get(target)
    if reads is None:
        raise SceneError(f"no image rules for target '{target}'")
    declared = "linear" if is_float else encoding
    formats = ("", target)
    resize = False
    if target in POW2_TARGETS and os.path.exists(src):
        size = _image_size(src)
        if size is None:
            size = read_image(src).shape[1::-1]
        resize = not (_is_pow2(size[0]) and _is_pow2(size[1]))
    if resize and ext in reads and (is_float or can_express(encoding, target)):
        # same type and encoding, only the size changed (see POW2_TARGETS)
        stored = _resize_to_pow2(read_image(src))
        rel = out.unique(_written_name(filename, ext if ext in (".exr", ".pfm") else ".png"))
        write_image(out.path(rel), stored)
        diagnostics.add("approximated", f"texture '{filename}' resized to {stored.shape[1]}x{stored.shape[0]} "
                        f"(bilinear) as {rel}: {target} would resample it with a ringing Lanczos filter",
                        formats=formats)
        return rel, declared
    if ext in reads and (is_float or can_express(encoding, target)):
        if copied is not None and ("image-copy", filename) in copied:
            return copied[("image-copy", filename)], declared
        rel = out.unique(_written_name(filename, os.path.splitext(filename)[1]))
        if copied is not None:
            copied[("image-copy", filename)] = rel
        if os.path.exists(src):
            out.copy(src, rel)
        else:
            diagnostics.add("missing-file", f"texture '{filename}' does not exist; not copied", formats=formats)
        return rel, declared
    if not os.path.exists(src):
        diagnostics.add("missing-file", f"texture '{filename}' does not exist; not converted", formats=formats)
        return filename, declared
    stored = read_image(src)  # values as stored, 0..1 for 8-bit
    if resize:
        stored = _resize_to_pow2(stored)
        diagnostics.add("approximated", f"texture '{filename}' resized to {stored.shape[1]}x{stored.shape[0]} "
                        f"(bilinear): {target} would resample it with a ringing Lanczos filter", formats=formats)
    linear = stored if is_float else decode(stored, encoding).astype(np.float32)
    rel = out.unique(_written_name(filename, FLOAT_EXT[target]))
    write_image(out.path(rel), linear)
    why = (f"{target} cannot read {ext} files" if ext not in reads
           else f"{target} cannot declare the '{encoding}' encoding")
    diagnostics.add("asset", f"texture '{filename}' converted to linear float {rel} ({why})",
                    severity="note", formats=formats)
    return rel, "linear"


def image_texture_for_target(tex, target: str, out: Output, diagnostics: Diagnostics, base_dir: str,
                             converted: dict):
    """`tex` (an `ImageTexture`) with its file made readable by `target`
    through `texture_for_target`: a copy whose `filename` is the name written
    inside the output folder (not to be copied again) and whose `encoding` is
    what the writer must declare. `converted` (kept by the writer) makes a
    file used by several textures convert once."""
    import dataclasses
    if tex.channel is not None and target != "luxcore":
        return _channel_texture(tex, target, out, diagnostics, base_dir, converted)
    key = ("image-texture", tex.filename, tex.encoding)
    if key not in converted:
        converted[key] = texture_for_target(tex.filename, tex.encoding, target, out, diagnostics, base_dir,
                                            converted)
    rel, encoding = converted[key]
    return dataclasses.replace(tex, filename=rel.replace(os.sep, "/"), encoding=encoding)


# A float texture that reads one channel of an image (LuxCore `channel`, glTF's
# metallic-roughness G and B, a base colour's alpha). Only LuxCore can say so;
# for the other targets that channel is written as a grey linear float file.
_CHANNEL_INDEX = {"red": 0, "r": 0, "green": 1, "g": 1, "blue": 2, "b": 2, "alpha": 3, "a": 3}


def _channel_texture(tex, target: str, out: Output, diagnostics: Diagnostics, base_dir: str, converted: dict):
    import dataclasses
    key = ("image-channel", tex.filename, tex.encoding, tex.channel)
    if key not in converted:
        src = tex.filename if os.path.isabs(tex.filename) else os.path.join(base_dir, tex.filename)
        index = _CHANNEL_INDEX.get(tex.channel.lower())
        if tex.channel.lower() not in ("mean", "colored_mean") and index is None:
            raise SceneError(f"texture '{tex.filename}': unknown channel '{tex.channel}'")
        pixels = _read_with_alpha(src)
        colour = pixels[..., :3]
        if os.path.splitext(src)[1].lower() in EIGHT_BIT_EXTS:
            colour = decode(colour, tex.encoding)  # alpha is stored linear (PNG spec 12.4)
        if index == 3:
            grey = pixels[..., 3] if pixels.shape[-1] > 3 else np.ones(pixels.shape[:2])
        elif index is not None:
            grey = colour[..., index]
        else:
            grey = colour.mean(axis=-1)
        rel = out.unique(f"textures/{_stem(tex.filename)}-{tex.channel.lower()}{FLOAT_EXT.get(target, '.exr')}")
        write_image(out.path(rel), np.repeat(np.asarray(grey, np.float32)[..., None], 3, axis=-1))
        diagnostics.add("asset", f"texture '{tex.filename}': its {tex.channel} channel written as {rel} "
                        f"({target} cannot select a channel)", severity="note", formats=("", target))
        converted[key] = rel
    return dataclasses.replace(tex, filename=converted[key].replace(os.sep, "/"), encoding="linear", channel=None)


def _read_with_alpha(path: str) -> np.ndarray:
    """(h, w, 3 or 4) float: 8-bit files through PIL keep their alpha (/ 255);
    float files as `read_image` reads them (no alpha)."""
    if os.path.splitext(path)[1].lower() in EIGHT_BIT_EXTS:
        from PIL import Image
        try:
            with Image.open(path) as im:
                mode = "RGBA" if "A" in im.getbands() else "RGB"
                a = np.asarray(im.convert(mode))
        except OSError as e:
            raise SceneError(f"cannot read image '{path}': {e}") from None
        return a.astype(np.float64) / (65535.0 if a.dtype == np.uint16 else 255.0)
    return np.asarray(read_image(path), np.float64)


# ------------------------------------------------------------ environment maps

def env_map_for_target(image: np.ndarray, mapping: str, target: str, out: Output,
                       stem: str = "sky") -> str:
    """Write an in-memory environment image (linear float, `mapping`) as the
    file type and mapping `target` reads; returns its name in the output."""
    from ..assets import envmap as EM
    want = ENV_MAP_MAPPING.get(target, "equirect")
    img = np.asarray(image, dtype=np.float32)
    if mapping != want:
        img = EM.equirect_to_equal_area(img) if want == "equal-area" else EM.equal_area_to_equirect(img)
    suffix = "equalarea" if want == "equal-area" else "equirect"
    rel = out.unique(f"textures/{stem}-{suffix}{ENV_MAP_EXT.get(target, '.exr')}")
    write_image(out.path(rel), img)
    return rel


def env_file_for_target(filename: str, mapping: str, target: str, out: Output,
                        diagnostics: Diagnostics, base_dir: str = ".",
                        encoding: str = "srgb") -> tuple[str, str] | None:
    """An environment map file re-encoded for `target` when it cannot read the
    file's type (e.g. an .exr for rs_pbrt); returns (name in the output,
    mapping) or None when the file can be used as it is."""
    ext = os.path.splitext(filename)[1].lower()
    if ext in ENV_MAP_READS.get(target, READS.get(target, ())):
        return None
    src = filename if os.path.isabs(filename) else os.path.join(base_dir, filename)
    if not os.path.exists(src):
        diagnostics.add("missing-file", f"environment map '{filename}' does not exist; not converted",
                        formats=("", target))
        return None
    img = read_image(src)
    if ext in EIGHT_BIT_EXTS:
        img = decode(img, encoding).astype(np.float32)  # the light's encoding of its 8-bit file
    rel = env_map_for_target(img, mapping, target, out, _stem(filename))
    diagnostics.add("asset", f"environment map '{filename}' re-encoded as {rel} for {target}",
                    severity="note", formats=("", target))
    return rel, ENV_MAP_MAPPING.get(target, "equirect")

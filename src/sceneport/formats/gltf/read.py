"""glTF 2.0 importer (.gltf with external or data-URI buffers, .glb).

A small hand-written reader: the format is JSON plus binary buffers read with
numpy (Khronos glTF 2.0 specification, sections cited as "spec 3.x"). The JSON
goes through the Tungsten package's position-keeping parser, so errors and
unused keys of the parts we lower carry line:col (for .glb, of its JSON
chunk).

Conventions mapped to the canonical model:
- World space kept as authored (glTF: +y up, right-handed, metres).
- Node transforms: `matrix` (column-major) or T * R * S (spec 3.5.3).
- uv: glTF (0, 0) is the top-left of an image (spec 3.7.2.1); canonical is
  the bottom-left, so v is flipped on read.
- Cameras look down their local -z with +y up and +x right (spec 3.10.1);
  canonical cameras look down +z with +x right: camera-to-world is
  node * diag(1, 1, -1). `yfov` is vertical, in radians.
- Materials: metallic-roughness becomes `Principled` (base colour, metallic,
  perceptual roughness, eta from KHR_materials_ior, spec_trans from
  KHR_materials_transmission); emission from `emissiveFactor` times
  KHR_materials_emissive_strength on the shapes that use the material.
  metallicRoughnessTexture: float image textures reading channel G
  (roughness) and B (metallic), times their factors; KHR_texture_transform:
  the texture's uv mapping (no rotation in the model); alphaMode MASK/BLEND:
  the shapes' cut-out `alpha`; normalTexture: the material's normal map;
  occlusionTexture: dropped (a path tracer computes occlusion).
- Sparse accessors are applied. A mesh is posed as a viewer shows the file
  without playing it (deform.py): morph targets at the default weights
  (node.weights, else mesh.weights, else 0; spec 3.7.2.2), then skinned by
  its joints at the nodes' rest transforms (spec 3.7.3; the skinned mesh's
  node transform is ignored, the posed positions are in world space).
  Animations are not played: the rest pose is what three.js's GLTFLoader
  shows until a clip plays (Blender's importer instead shows animations[0]
  at its start); the diagnostic says so.
- KHR_lights_punctual: point and spot in candela, directional in lux,
  divided by 683 lm/W into the renderer's W/sr and W/m^2, as Blender's
  glTF exporter (default "Standard" mode) converts watts (see `light`).
- KHR_draco_mesh_compression (draco.py, DracoPy), KHR_mesh_quantization
  (integer and normalized accessors everywhere), the uv set a material's
  textures name (texCoord); KHR_materials_clearcoat, _sheen, _specular,
  _volume, _unlit, _anisotropy, _diffuse_transmission; _iridescence and
  _dispersion reported dropped (material_extensions.py);
  KHR_materials_variants: the default materials; EXT_texture_webp
  (Pillow, converted to PNG for the writers); KHR_texture_basisu: the
  fallback `source` (KTX2 is not decoded). EXT_meshopt_compression is not
  decoded (no maintained Python decoder): a SceneError when the file
  needs it, its uncompressed fallback when it has one.
"""

from __future__ import annotations

import atexit
import base64
import functools
import io
import math
import os
import shutil
import struct
import tempfile
import urllib.parse
from dataclasses import dataclass

import numpy as np

from ...diagnostics import Diagnostics, SceneError, SourceLoc
from ...scene import camera as cam
from ...scene import lights as L
from ...scene import materials as M
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import RGB
from ..jsonloc import JObject, parse
from . import deform, draco, material_extensions

FORMAT = "gltf"
_COMPONENTS = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_EXTENSIONS = {"KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_transmission",
               "KHR_lights_punctual", "KHR_texture_transform", "KHR_draco_mesh_compression",
               "KHR_mesh_quantization", "KHR_materials_variants", "EXT_texture_webp", "KHR_texture_basisu",
               *material_extensions.READ}
LUMENS_PER_WATT = 683.0  # photometric to radiometric, as Blender's glTF exporter converts (see `light`)
_IGNORED = ("extras", "name")  # free-form data and names: consumed without meaning


def _normalized(values: np.ndarray, ctype: int) -> np.ndarray:
    """glTF 2.0 spec, the table of normalized integer types (used by
    KHR_mesh_quantization as well): a normalized integer c is
    c / max for unsigned types, max(c / max, -1) for signed ones."""
    if ctype not in _NORMALIZE:
        return values
    return np.maximum(values.astype(np.float64) / _NORMALIZE[ctype], -1.0)


@functools.cache
def _webp_readable() -> bool:
    from PIL import features
    return bool(features.check("webp"))


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass
class Pose:
    """How a node shows its mesh (spec 3.7.2.2, 3.7.3): its morph `weights`
    (None: the mesh's own) and, for a skinned node, the skin's joint matrices."""

    weights: list[float] | None = None
    weights_at: SourceLoc | None = None
    joints: np.ndarray | None = None  # (joints, 4, 4): globalTransform(joint) * inverseBindMatrix


class _Reader:
    def __init__(self, path: str, diagnostics: Diagnostics):
        self.path = path
        self.diags = diagnostics
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.scene = Scene(base_dir=self.base_dir, source_format=FORMAT, diagnostics=diagnostics)
        self.scene.source_files.append(os.path.abspath(path))
        self.objects: list[JObject] = []
        self._seen: set[int] = set()  # ids of array elements already taken
        self._infos_read: set[int] = set()  # ids of textureInfo objects already read
        self.glb_bin: bytes | None = None
        self.buffers: dict[int, bytes] = {}
        self.material_names: dict[int, str] = {}
        self.material_emission: dict[int, object] = {}
        self.material_alpha: dict[int, object] = {}  # cut-out of the shapes using the material
        self.texture_names: dict[tuple, str] = {}
        self.material_medium: dict[int, str] = {}  # KHR_materials_volume: the inside of its shapes
        self.two_sided_emission: set[int] = set()  # materials whose emission shows on both sides (unlit)
        self.material_uv_set: dict[int, int] = {}  # the TEXCOORD_n its textures read
        self.uv_sets: dict[int, str] = {}  # texCoord -> the first texture reading it, of the material being read
        self.embedded_dir: str | None = None
        self.parents: dict[int, int] = {}  # node -> its parent
        self.skins: dict[int, np.ndarray] = {}  # skin -> joint matrices
        self.tangent_noted = self.variants_noted = False
        self.variant_list: list = []  # KHR_materials_variants names

    # ------------------------------------------------------------ helpers
    def loc(self, o, key: str | None = None) -> SourceLoc:
        """Where `key`'s value starts in `o` (or `o` itself)."""
        if isinstance(o, JObject):
            return self.lines.loc(o.value_pos.get(key, o.pos) if key else o.pos)
        return self.lines.loc(getattr(o, "pos", 0))

    def obj(self, v, what: str, where: SourceLoc) -> JObject:
        if not isinstance(v, JObject):
            raise SceneError(f"{what}: expected an object", where)
        self.objects.append(v)
        for k in _IGNORED:
            v.take(k)
        return v

    def item(self, root_key: str, index, where: SourceLoc) -> JObject:
        arr = self.root.get(root_key)
        self.root.take(root_key)
        if not isinstance(index, int) or isinstance(index, bool) or not isinstance(arr, list) \
                or not 0 <= index < len(arr):
            raise SceneError(f"{root_key}[{index}] does not exist", where)
        o = arr[index]
        if not isinstance(o, JObject):
            raise SceneError(f"{root_key}[{index}]: expected an object", where)
        if id(o) not in self._seen:
            self._seen.add(id(o))
            self.obj(o, root_key, where)
        return o

    def floats(self, o: JObject, key: str, n: int, default):
        v = o.take(key)
        if v is None:
            return default
        if not isinstance(v, list) or len(v) != n or not all(isinstance(x, (int, float)) for x in v):
            raise SceneError(f"\"{key}\": expected {n} numbers", self.loc(o, key))
        return [float(x) for x in v]

    def number(self, o: JObject, key: str, default: float) -> float:
        v = o.take(key)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SceneError(f"\"{key}\": expected a number", self.loc(o, key))
        return float(v)

    def extensions(self, o: JObject) -> dict:
        ext = o.take("extensions")
        if ext is None:
            return {}
        ext = self.obj(ext, "extensions", self.loc(o, "extensions"))
        out = {}
        for k in list(ext):
            if k in _EXTENSIONS:
                out[k] = self.obj(ext.take(k), k, self.loc(ext, k))
            else:
                ext.take(k)
                self.diags.add("unsupported", f"extension {k} is not read", self.loc(ext, k), formats=(FORMAT,))
        return out

    # ------------------------------------------------------------ files and buffers
    def load(self) -> None:
        try:
            with open(self.path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise SceneError(f"cannot read '{self.path}': {e.strerror}") from None
        if data[:4] == b"glTF":
            data = self._glb(data)
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            raise SceneError(f"file is not valid UTF-8 (byte 0x{data[e.start]:02x})",
                             SourceLoc(self.path, data.count(b"\n", 0, e.start) + 1, 1)) from None
        doc, self.lines, dups = parse(text, self.path)
        for off, key in dups:
            self.diags.add("duplicate", f"key \"{key}\" given twice; the first is used", self.lines.loc(off),
                           formats=(FORMAT,))
        self.root = self.obj(doc, "glTF document", self.lines.loc(0))

    def _glb(self, data: bytes) -> bytes:
        # spec 4.4: 12-byte header, then chunks (length, type, data); JSON first
        if len(data) < 20:
            raise SceneError("truncated .glb header", SourceLoc(self.path))
        magic, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise SceneError(f".glb version {version}: only glTF 2.0 is read", SourceLoc(self.path))
        off, json_chunk = 12, None
        while off + 8 <= min(length, len(data)):
            clen, ctype = struct.unpack_from("<II", data, off)
            chunk = data[off + 8:off + 8 + clen]
            if len(chunk) != clen:
                raise SceneError(f"truncated .glb chunk at byte {off}", SourceLoc(self.path))
            if ctype == 0x4E4F534A:
                json_chunk = chunk
            elif ctype == 0x004E4942 and self.glb_bin is None:
                self.glb_bin = chunk
            off += 8 + clen
        if json_chunk is None:
            raise SceneError(".glb without a JSON chunk", SourceLoc(self.path))
        return json_chunk.rstrip(b" \x00")

    def uri_bytes(self, uri: str, where: SourceLoc) -> tuple[bytes, str | None]:
        """The bytes of a URI (data: or a relative file) and the file's path."""
        if uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                raise SceneError("data URI without base64 encoding", where)
            try:
                return base64.b64decode(payload, validate=True), None
            except ValueError:
                raise SceneError("malformed base64 in data URI", where) from None
        rel = urllib.parse.unquote(uri)
        full = os.path.join(self.base_dir, rel)
        if not os.path.exists(full):
            raise SceneError(f"file not found: '{rel}'", where)
        self.scene.source_files.append(os.path.abspath(full))
        with open(full, "rb") as f:
            return f.read(), full

    def buffer(self, index: int, where: SourceLoc) -> bytes:
        if index not in self.buffers:
            b = self.item("buffers", index, where)
            uri = b.take("uri")
            length = int(self.number(b, "byteLength", 0))
            if uri is None and "EXT_meshopt_compression" in (b.get("extensions") or {}):
                # a placeholder for the decoded data of meshopt-compressed views: no bytes of its own
                raise SceneError(f"buffers[{index}] holds EXT_meshopt_compression data, which is not decoded "
                                 "(no maintained Python decoder): decompress the file first (e.g. gltf-transform "
                                 "copy)", self.loc(b, "extensions"))
            if uri is None:
                if self.glb_bin is None:
                    raise SceneError(f"buffers[{index}] has no uri and there is no .glb binary chunk", where)
                data = self.glb_bin
            else:
                data, _ = self.uri_bytes(uri, self.loc(b, "uri"))
            if len(data) < length:
                raise SceneError(f"buffers[{index}]: {len(data)} bytes, byteLength says {length}", self.loc(b))
            self.buffers[index] = data
        return self.buffers[index]

    def view_bytes(self, index: int, where: SourceLoc) -> tuple[bytes, int, int | None]:
        v = self.item("bufferViews", index, where)
        buf = self.buffer(int(self.number(v, "buffer", -1)), self.loc(v, "buffer"))
        off = int(self.number(v, "byteOffset", 0))
        length = int(self.number(v, "byteLength", 0))
        stride = v.take("byteStride")
        v.take("target")
        ext = v.take("extensions")
        if isinstance(ext, JObject) and "EXT_meshopt_compression" in ext:
            # EXT_meshopt_compression README: a view's own buffer, offset and length are the
            # uncompressed fallback; it is read when it has data (checked in `buffer`)
            self.diags.add("approximated", f"bufferViews[{index}]: EXT_meshopt_compression not decoded; the "
                           "uncompressed fallback is read", self.loc(v, "extensions"), severity="note",
                           formats=(FORMAT,))
        elif ext is not None:
            self.diags.add("unsupported", f"bufferViews[{index}]: extensions {sorted(ext)} not read",
                           self.loc(v, "extensions"), formats=(FORMAT,))
        if off + length > len(buf):
            raise SceneError(f"bufferViews[{index}] runs past the end of its buffer", self.loc(v))
        return buf[off:off + length], length, stride

    def accessor(self, index, where: SourceLoc) -> np.ndarray:
        """spec 3.6.2: typed elements of a buffer view, strided, optionally
        normalised; shape (count, width)."""
        a, ctype, count, width, normalized = self.accessor_header(index, where)
        dt = np.dtype(_COMPONENTS[ctype])
        sparse = a.take("sparse")
        if "bufferView" not in a:
            out = np.zeros((count, width), dt)  # spec: all zeros without a view
        else:
            data, length, stride = self.view_bytes(a.take("bufferView"), self.loc(a, "bufferView"))
            off = int(self.number(a, "byteOffset", 0))
            elem = dt.itemsize * width
            stride = stride or elem
            need = off + stride * (count - 1) + elem if count else 0
            if need > length:
                raise SceneError(f"accessors[{index}]: {count} elements do not fit in their buffer view",
                                 self.loc(a))
            raw = np.frombuffer(data, np.uint8, need - off, off) if count else np.zeros(0, np.uint8)
            if stride == elem:
                out = raw.view(dt).reshape(count, width)
            else:
                rows = np.lib.stride_tricks.as_strided(raw, (count, elem), (stride, 1))
                out = np.ascontiguousarray(rows).view(dt).reshape(count, width)
        if sparse is not None:
            out = self.sparse(sparse, out, dt, width, index, self.loc(a, "sparse"))
        return _normalized(out, ctype) if normalized else out

    def accessor_header(self, index, where: SourceLoc) -> tuple[JObject, int, int, int, bool]:
        """An accessor's description (spec 3.6.2): the object, componentType,
        count, components per element and `normalized`."""
        a = self.item("accessors", index, where)
        ctype = a.take("componentType")
        if ctype not in _COMPONENTS:
            raise SceneError(f"accessors[{index}]: unknown componentType {ctype}", self.loc(a, "componentType"))
        atype = a.take("type")
        if atype not in _WIDTH:
            raise SceneError(f"accessors[{index}]: unknown type {atype!r}", self.loc(a, "type"))
        count = int(self.number(a, "count", 0))
        normalized = a.take("normalized", False)
        a.take("min"), a.take("max")
        return a, ctype, count, _WIDTH[atype], bool(normalized)

    def draco_accessor(self, index, decoded: np.ndarray, where: SourceLoc) -> np.ndarray:
        """An accessor whose data comes from a Draco-decoded attribute
        (KHR_draco_mesh_compression: the accessor keeps its type, count and
        `normalized`; its bufferView, if any, is an uncompressed fallback)."""
        a, ctype, count, width, normalized = self.accessor_header(index, where)
        for k in ("bufferView", "byteOffset", "sparse"):
            a.take(k)
        if decoded.shape != (count, width):
            raise SceneError(f"accessors[{index}]: {count} x {width} components, the Draco data has "
                             f"{decoded.shape[0]} x {decoded.shape[1]}", self.loc(a))
        return _normalized(decoded, ctype) if normalized and decoded.dtype.kind in "iu" else decoded

    def view_elements(self, o: JObject, dt: np.dtype, count: int, width: int, what: str) -> np.ndarray:
        """`count` tightly packed elements at a bufferView and byteOffset."""
        data, length, _ = self.view_bytes(o.take("bufferView"), self.loc(o, "bufferView"))
        off = int(self.number(o, "byteOffset", 0))
        if off + dt.itemsize * width * count > length:
            raise SceneError(f"{what}: {count} elements do not fit in their buffer view", self.loc(o))
        return np.frombuffer(data, dt, count * width, off).reshape(count, width)

    def sparse(self, sp, base: np.ndarray, dt: np.dtype, width: int, index: int, where: SourceLoc) -> np.ndarray:
        """spec 3.6.2.3: `count` (index, value) pairs replace elements of the
        base data (the buffer view, or zeros)."""
        sp = self.obj(sp, "sparse", where)
        count = int(self.number(sp, "count", 0))
        ind = self.obj(sp.take("indices"), "sparse.indices", self.loc(sp, "indices"))
        vals = self.obj(sp.take("values"), "sparse.values", self.loc(sp, "values"))
        ictype = ind.take("componentType")
        if ictype not in (5121, 5123, 5125):
            raise SceneError(f"accessors[{index}].sparse.indices: componentType {ictype} is not an unsigned "
                             "integer type", self.loc(ind, "componentType"))
        positions = self.view_elements(ind, np.dtype(_COMPONENTS[ictype]), count, 1,
                                       f"accessors[{index}].sparse.indices").reshape(-1).astype(np.int64)
        values = self.view_elements(vals, dt, count, width, f"accessors[{index}].sparse.values")
        if count and (positions.max() >= len(base)):
            raise SceneError(f"accessors[{index}].sparse: index {int(positions.max())} out of range for "
                             f"{len(base)} elements", self.loc(sp, "indices"))
        out = np.array(base)  # a writable copy: the base may view a buffer
        out[positions] = values
        return out

    # ------------------------------------------------------------ textures and materials
    def texture(self, info, what: str, encoding: str, kind: str = "spectrum",
                channel: str | None = None) -> T.TextureRef | None:
        """A textureInfo (spec 3.9.2.2) as an image node; `channel` is the one a
        float texture reads (metallicRoughnessTexture: G roughness, B metallic)."""
        if info is None:
            return None
        if id(info) in self._infos_read:
            # read again for another channel (base colour alpha): its notes are already given
            saved, self.diags = self.diags, Diagnostics()
            self._infos_read.discard(id(info))
            try:
                return self.texture(info, what, encoding, kind, channel)
            finally:
                self.diags = saved
        self._infos_read.add(id(info))
        ti = self.obj(info, what, self.lines.loc(getattr(info, "pos", 0)))
        index = ti.take("index")
        texcoord = ti.take("texCoord", 0)
        for k in ("scale", "strength"):  # normalTexture.scale, occlusionTexture.strength
            if k in ti and self.number(ti, k, 1.0) != 1.0:
                self.diags.add("approximated", f"{what}: {k} {ti[k]} dropped; the map is used as is",
                               self.loc(ti, k), formats=(FORMAT,))
        mapping = T.UVMapping()
        if "extensions" in ti:
            ext = self.obj(ti.take("extensions"), "extensions", self.loc(ti, "extensions"))
            for k in list(ext):
                if k == "KHR_texture_transform":
                    mapping, texcoord = self.uv_transform(ext.take(k), what, self.loc(ext, k), texcoord)
                else:
                    ext.take(k)
                    self.diags.add("unsupported", f"{what}: texture extension {k} dropped", self.loc(ext, k),
                                   formats=(FORMAT,))
        if not isinstance(texcoord, int) or isinstance(texcoord, bool) or texcoord < 0:
            raise SceneError(f"{what}: texCoord {texcoord!r} is not a set number", self.loc(ti, "texCoord"))
        self.uv_sets.setdefault(texcoord, what)
        key = (index, encoding, kind, channel, mapping.su, mapping.sv, mapping.du, mapping.dv)
        if key in self.texture_names:
            return T.TextureRef(self.texture_names[key])
        t = self.item("textures", index, self.loc(ti, "index"))
        source = self.texture_source(t, index)
        img = self.item("images", source, self.loc(t, "source"))
        filename = self.image_file(img, source)
        name = f"texture-{index}-{encoding}" + ("" if kind == "spectrum" else f"-{kind}") \
            + (f"-{channel}" if channel else "")
        if mapping != T.UVMapping():
            name += f"-uv{sum(1 for k in self.texture_names if k[:4] == key[:4])}"
        tex = T.ImageTexture(name=name, kind=kind, filename=filename, encoding=encoding, mapping=mapping,
                             channel=channel)
        if "sampler" in t:
            s = self.item("samplers", t.take("sampler"), self.loc(t, "sampler"))
            # spec 3.8.4: wrap 10497 repeat (default), 33071 clamp, 33648 mirrored
            wraps = {s.take("wrapS", 10497), s.take("wrapT", 10497)}
            if wraps == {33071}:
                tex.wrap = "clamp"
            elif wraps != {10497}:
                self.diags.add("approximated", f"{what}: wrap modes {sorted(wraps)} read as repeat", self.loc(s),
                               formats=(FORMAT,))
            if s.take("magFilter") == 9728:
                tex.filter = "point"
            s.take("minFilter")
        self.scene.textures[tex.name] = tex
        self.texture_names[key] = tex.name
        return T.TextureRef(tex.name)

    def uv_transform(self, tt, what: str, where: SourceLoc, texcoord):
        """KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv in
        glTF's top-left uv frame. Canonical v is 1 - v (bottom-left origin),
        so v' = sv v + (1 - sv - offset_v) there; the model has no rotation."""
        tt = self.obj(tt, "KHR_texture_transform", where)
        ou, ov = self.floats(tt, "offset", 2, [0.0, 0.0])
        su, sv = self.floats(tt, "scale", 2, [1.0, 1.0])
        rotation = self.number(tt, "rotation", 0.0)
        if rotation != 0.0:
            self.diags.add("approximated", f"{what}: KHR_texture_transform rotation {rotation} dropped (the "
                           "canonical uv transform is scale and offset)", self.loc(tt, "rotation"), formats=(FORMAT,))
        texcoord = tt.take("texCoord", texcoord)  # overrides the textureInfo's
        return T.UVMapping(su=su, sv=sv, du=ou, dv=1.0 - sv - ov), texcoord

    def texture_source(self, t: JObject, index: int):
        """The image a texture shows (spec 3.8.2 `source`), or the one its
        EXT_texture_webp names. KHR_texture_basisu (KTX2 images) is not
        decoded: its `source`, the non-KTX2 fallback, is read instead."""
        source = t.take("source")
        ext = self.obj(t.take("extensions"), "extensions", self.loc(t, "extensions")) if "extensions" in t else {}
        for k in list(ext):
            o = self.obj(ext.take(k), k, self.loc(ext, k))
            if k == "EXT_texture_webp":
                # EXT_texture_webp README: the WebP image is preferred; `source` is the fallback
                if _webp_readable():
                    source = o.take("source")
                elif source is None:
                    raise SceneError(f"textures[{index}]: EXT_texture_webp needs Pillow built with WebP", self.loc(o))
                else:
                    o.take("source")
                    self.diags.add("approximated", f"textures[{index}]: this Pillow cannot read WebP; the "
                                   "fallback image is read", self.loc(o), formats=(FORMAT,))
            elif k == "KHR_texture_basisu":
                o.take("source")
                if source is None:
                    # no maintained Basis Universal decoder on PyPI (checked: only young single-author
                    # bindings); the file must be converted first
                    raise SceneError(f"textures[{index}]: KHR_texture_basisu (KTX2 / Basis Universal) images are "
                                     "not decoded and the texture has no fallback source; convert the textures "
                                     "first (e.g. gltf-transform png)", self.loc(ext, k))
                self.diags.add("approximated", f"textures[{index}]: its KTX2 (KHR_texture_basisu) image is not "
                               "decoded; the fallback image is read", self.loc(o), severity="note", formats=(FORMAT,))
            else:
                self.diags.add("unsupported", f"textures[{index}]: extension {k} is not read", self.loc(o),
                               formats=(FORMAT,))
        if source is None:
            raise SceneError(f"textures[{index}] has no source image", self.loc(t))
        return source

    def image_file(self, img: JObject, index: int) -> str:
        uri = img.take("uri")
        mime = img.take("mimeType", "")
        if mime == "image/ktx2" or (isinstance(uri, str) and uri.lower().endswith(".ktx2")):
            raise SceneError(f"images[{index}] is a KTX2 (Basis Universal) image, which is not decoded; convert "
                             "the textures first (e.g. gltf-transform png)", self.loc(img))
        if uri is not None and not uri.startswith("data:"):
            rel = urllib.parse.unquote(uri)
            full = os.path.join(self.base_dir, rel)
            if not os.path.exists(full):
                raise SceneError(f"image file not found: '{rel}'", self.loc(img, "uri"))
            self.scene.source_files.append(os.path.abspath(full))
            if mime == "image/webp" or rel.lower().endswith(".webp"):
                with open(full, "rb") as f:
                    return self.webp_as_png(f.read(), img, index)
            return rel
        # An embedded image (data URI or buffer view) becomes a file so that
        # writers can copy it like any other image.
        if uri is not None:
            data, _ = self.uri_bytes(uri, self.loc(img, "uri"))
            mime = mime or uri[5:].split(";")[0]
        else:
            data, _, _ = self.view_bytes(img.take("bufferView"), self.loc(img, "bufferView"))
        if mime == "image/webp":
            return self.webp_as_png(data, img, index)
        ext = {"image/png": ".png", "image/jpeg": ".jpg"}.get(mime, ".png")
        full = os.path.join(self.extract_dir(), f"image-{index}{ext}")
        with open(full, "wb") as f:
            f.write(data)
        self.diags.add("asset", f"embedded image {index} extracted to {full}", self.loc(img), severity="note",
                       formats=(FORMAT,))
        return full

    def extract_dir(self) -> str:
        if self.embedded_dir is None:
            # kept until the process ends, since writers copy images after the read
            self.embedded_dir = tempfile.mkdtemp(prefix="sceneport-gltf-")
            atexit.register(shutil.rmtree, self.embedded_dir, True)
        return self.embedded_dir

    def webp_as_png(self, data: bytes, img: JObject, index: int) -> str:
        """EXT_texture_webp: a WebP image decoded with Pillow and stored as a
        lossless PNG (8 bits, alpha kept), since pbrt, Mitsuba and LuxCore
        read no WebP."""
        from PIL import Image, UnidentifiedImageError
        try:
            with Image.open(io.BytesIO(data)) as im:
                im.load()
                im = im.convert("RGBA" if "A" in im.getbands() else "RGB")
        except (UnidentifiedImageError, OSError) as e:
            raise SceneError(f"images[{index}]: not a readable WebP image ({e})", self.loc(img)) from None
        full = os.path.join(self.extract_dir(), f"image-{index}.png")
        im.save(full, format="PNG")
        self.diags.add("asset", f"WebP image {index} converted to PNG at {full}", self.loc(img), severity="note",
                       formats=(FORMAT,))
        return full

    def material(self, index) -> str:
        if index is None:
            # spec 3.9.1: without a material, the default one: base colour 1,
            # metallic 1, roughness 1
            name = "gltf-default"
            self.scene.materials.setdefault(name, M.Principled(name=name, base_color=1.0, metallic=1.0,
                                                                 roughness=1.0, model="gltf"))
            return name
        if index in self.material_names:
            return self.material_names[index]
        where = self.lines.loc(self.root.pos)
        m = self.item("materials", index, where)
        given = m.get("name")
        name = given if isinstance(given, str) and given and given not in self.scene.materials else f"material-{index}"
        ext = self.extensions(m)
        p = M.Principled(name=name, model="gltf")  # glTF 2.0 Appendix B's BRDF, not Burley's
        self.uv_sets = {}
        pbr = m.take("pbrMetallicRoughness")
        base_factor = [1.0, 1.0, 1.0, 1.0]
        if pbr is not None:
            pbr = self.obj(pbr, "pbrMetallicRoughness", self.loc(m, "pbrMetallicRoughness"))
            base_factor = self.floats(pbr, "baseColorFactor", 4, base_factor)
            metallic = self.number(pbr, "metallicFactor", 1.0)
            rough = self.number(pbr, "roughnessFactor", 1.0)
            base_info = pbr.get("baseColorTexture")
            base_tex = self.texture(pbr.take("baseColorTexture"), f"material '{name}' baseColorTexture", "srgb")
            if "metallicRoughnessTexture" in pbr:
                # spec 3.9.2: roughness in G, metallic in B, each times its factor
                info = pbr.take("metallicRoughnessTexture")
                what = f"material '{name}' metallicRoughnessTexture"
                rough = self.scaled(self.texture(info, what, "linear", "float", "green"), rough)
                metallic = self.scaled(self.texture(info, what, "linear", "float", "blue"), metallic)
        else:
            metallic, rough, base_tex, base_info = 1.0, 1.0, None, None
        colour = RGB(*base_factor[:3])
        if base_tex is not None:
            if base_factor[:3] != [1.0, 1.0, 1.0]:
                sname = f"{base_tex.name}-scaled"
                self.scene.textures[sname] = T.ScaleTexture(sname, "spectrum", tex=base_tex, scale=colour)
                p.base_color = T.TextureRef(sname)
            else:
                p.base_color = base_tex
        else:
            p.base_color = colour
        p.metallic, p.roughness = metallic, rough  # perceptual roughness, alpha = r^2 (spec 3.9.2)
        self.alpha(m, name, index, base_factor[3], base_info)
        if not m.take("doubleSided", False):
            self.diags.add("approximated", f"material '{name}': single-sided in glTF (back faces culled by "
                           "rasterisers); both sides are shaded", self.loc(m), severity="note", formats=(FORMAT,))
        if "normalTexture" in m:
            nt = self.texture(m.take("normalTexture"), f"material '{name}' normalTexture", "linear")
            p.normal_map = self.scene.textures.pop(nt.name).filename
            self.texture_names = {k: v for k, v in self.texture_names.items() if v != nt.name}
        if "occlusionTexture" in m:
            m.take("occlusionTexture")
            self.diags.add("dropped", f"material '{name}': occlusionTexture (baked ambient occlusion) dropped: "
                           "a path tracer computes it", self.loc(m, "occlusionTexture"), severity="note",
                           formats=(FORMAT,))
        if "KHR_materials_ior" in ext:
            p.eta = self.number(ext["KHR_materials_ior"], "ior", 1.5)
        if "KHR_materials_transmission" in ext:
            tr = ext["KHR_materials_transmission"]
            p.spec_trans = self.number(tr, "transmissionFactor", 0.0)
            if "transmissionTexture" in tr:
                tr.take("transmissionTexture")
                self.diags.add("approximated", f"material '{name}': transmissionTexture dropped",
                               self.loc(tr, "transmissionTexture"), formats=(FORMAT,))
        emissive = self.floats(m, "emissiveFactor", 3, [0.0, 0.0, 0.0])
        strength = self.number(ext["KHR_materials_emissive_strength"], "emissiveStrength", 1.0) \
            if "KHR_materials_emissive_strength" in ext else 1.0
        if "emissiveTexture" in m:
            m.take("emissiveTexture")
            self.diags.add("approximated", f"material '{name}': emissiveTexture dropped; emissiveFactor used",
                           self.loc(m, "emissiveTexture"), formats=(FORMAT,))
        if any(emissive):
            self.material_emission[index] = RGB(*(e * strength for e in emissive))
        material = material_extensions.lower(self, ext, p, index, m, base_factor)
        if self.uv_sets:
            # the canonical mesh has one uv set: the first texture's (base colour first)
            chosen, first = next(iter(self.uv_sets.items()))
            self.material_uv_set[index] = chosen
            for other, what in list(self.uv_sets.items())[1:]:
                self.diags.add("approximated", f"{what}: texCoord {other} read as TEXCOORD_{chosen} ({first}'s; "
                               "a mesh has one uv set)", self.loc(m), formats=(FORMAT,))
        self.scene.materials[name] = material
        self.material_names[index] = name
        return name

    def scaled(self, tex: T.TextureRef, factor: float) -> T.Value:
        if factor == 1.0:
            return tex
        sname = f"{tex.name}-x{factor:g}"
        self.scene.textures.setdefault(sname, T.ScaleTexture(sname, "float", tex=tex, scale=factor))
        return T.TextureRef(sname)

    def alpha(self, m: JObject, name: str, index: int, factor: float, base_info) -> None:
        """spec 3.9.4 alphaMode: OPAQUE ignores alpha; MASK keeps the surface
        where alpha >= alphaCutoff (default 0.5); BLEND composites. The
        canonical cut-out (`Shape.alpha`) is a value where 0 removes the
        surface: MASK with a constant alpha is exact; an alpha channel is
        used as is (renderers cut at 0 or treat it as a probability), and
        BLEND becomes that stochastic cut-out."""
        mode = m.take("alphaMode", "OPAQUE")
        cutoff = self.number(m, "alphaCutoff", 0.5)
        where = self.loc(m, "alphaMode") if "alphaMode" in m else self.loc(m)
        if mode == "OPAQUE":
            return
        if mode not in ("MASK", "BLEND"):
            raise SceneError(f"alphaMode {mode!r}: expected OPAQUE, MASK or BLEND", where)
        if base_info is None:
            if mode == "MASK":
                value = 1.0 if factor >= cutoff else 0.0
            else:
                value = factor
                if factor not in (0.0, 1.0):
                    self.diags.add("approximated", f"material '{name}': alphaMode BLEND with alpha {factor:g} "
                                   "becomes a stochastic cut-out", where, formats=(FORMAT,))
        else:
            value = self.scaled(self.texture(base_info, f"material '{name}' baseColorTexture alpha", "linear",
                                             "float", "alpha"), factor)
            self.diags.add("approximated", f"material '{name}': alphaMode {mode}"
                           + (f" (alphaCutoff {cutoff:g})" if mode == "MASK" else "")
                           + ": the base colour's alpha channel is the cut-out as is", where, formats=(FORMAT,))
        if value != 1.0:
            self.material_alpha[index] = value

    # ------------------------------------------------------------ nodes
    def node_matrix(self, n: JObject) -> np.ndarray:
        if "matrix" in n:
            v = self.floats(n, "matrix", 16, None)
            return np.array(v, dtype=np.float64).reshape(4, 4).T  # column-major (spec 3.5.3)
        t = self.floats(n, "translation", 3, [0.0, 0.0, 0.0])
        r = self.floats(n, "rotation", 4, [0.0, 0.0, 0.0, 1.0])
        s = self.floats(n, "scale", 3, [1.0, 1.0, 1.0])
        m = np.eye(4)
        m[:3, :3] = _quat_matrix(r) @ np.diag(s)
        m[:3, 3] = t
        return m

    def visit(self, index: int, parent: np.ndarray, where: SourceLoc, path: tuple) -> None:
        if index in path:
            raise SceneError(f"nodes[{index}] is its own ancestor", where)
        n = self.item("nodes", index, where)
        world = parent @ self.node_matrix(n)
        name = n.get("name") if isinstance(n.get("name"), str) else f"node-{index}"
        ext = self.extensions(n)
        if "mesh" in n:
            pose = Pose(self.weights(n, "weights") if "weights" in n else None, self.loc(n, "weights"))
            if "skin" in n:
                pose.joints = self.skin(n.take("skin"), self.loc(n, "skin"))
                if not np.allclose(world, np.eye(4)):
                    # spec 3.7.3.3: the skinned mesh node's transform MUST be ignored
                    self.diags.add("approximated", f"node '{name}': the transform of a skinned mesh's node is "
                                   "ignored (glTF 2.0 spec 3.7.3.3; only its joints place it)", self.loc(n, "skin"),
                                   severity="note", formats=(FORMAT,))
            self.mesh(n.take("mesh"), world, name, self.loc(n, "mesh"), pose)
        else:
            for k in ("weights", "skin"):
                if k in n:
                    n.take(k)
                    self.diags.add("unused-parameter", f"node '{name}': {k} without a mesh is not used",
                                   self.loc(n, k), formats=(FORMAT,))
        if "camera" in n:
            self.camera(n.take("camera"), world, name, self.loc(n, "camera"))
        if "KHR_lights_punctual" in ext:
            self.light(ext["KHR_lights_punctual"], world, name)
        for child in n.take("children", []):
            self.visit(child, world, self.loc(n, "children"), path + (index,))

    def mesh(self, index, world, node_name, where, pose: "Pose") -> None:
        mesh = self.item("meshes", index, where)
        weights, weights_at = pose.weights, pose.weights_at
        if "weights" in mesh:
            own = self.weights(mesh, "weights")
            if weights is None:  # spec 3.7.2.2: node.weights overrides mesh.weights
                weights, weights_at = own, self.loc(mesh, "weights")
        prims = mesh.take("primitives")
        if not isinstance(prims, list):
            raise SceneError(f"meshes[{index}] has no primitives", self.loc(mesh))
        for k, prim in enumerate(prims):
            p = self.obj(prim, "primitive", self.loc(mesh, "primitives"))
            what = f"mesh {index} primitive {k}"
            mode = p.take("mode", 4)
            attrs = self.obj(p.take("attributes"), "attributes", self.loc(p))
            if "POSITION" not in attrs:
                raise SceneError("primitive without POSITION", self.loc(p, "attributes"))
            ext = self.extensions(p)
            if "KHR_materials_variants" in ext:
                self.variants(ext["KHR_materials_variants"], what)
            draco_mesh, draco_ids = None, {}
            if "KHR_draco_mesh_compression" in ext:
                dr = ext["KHR_draco_mesh_compression"]
                data, _, _ = self.view_bytes(dr.take("bufferView"), self.loc(dr, "bufferView"))
                draco_mesh = draco.decode_mesh(data, self.loc(dr, "bufferView"))
                draco_ids = self.obj(dr.take("attributes"), "KHR_draco_mesh_compression attributes", self.loc(dr))

            def attribute(key):
                if key in draco_ids:
                    values = draco.attribute(draco_mesh, draco_ids.take(key), key, self.loc(draco_ids, key))
                    return self.draco_accessor(attrs.take(key), values, self.loc(attrs, key)).astype(np.float64)
                return self.accessor(attrs.take(key), self.loc(attrs, key)).astype(np.float64)

            mat_index = p.take("material")
            material = self.material(mat_index)
            uv_set = f"TEXCOORD_{self.material_uv_set.get(mat_index, 0)}"
            pos = attribute("POSITION")
            normals = uvs = None
            if "NORMAL" in attrs:
                normals = attribute("NORMAL")
            tangents = attribute("TANGENT") if "TANGENT" in attrs else None
            if uv_set in attrs:
                uvs = attribute(uv_set)
            if "targets" in p:
                pos, normals, tangents, uvs = self.morph(p, weights, weights_at, what, pos, normals, tangents,
                                                         uvs, uv_set)
            if tangents is not None:
                # glTF TANGENT is xyz plus w, the bitangent's sign; the canonical tangent is the xyz direction
                tangents = deform.unit(tangents[:, :3])
                if not self.tangent_noted:
                    self.tangent_noted = True
                    self.diags.add("approximated", f"{what}: TANGENT's w (bitangent sign) is not kept; renderers "
                                   "derive the bitangent from the normal and tangent", self.loc(attrs, "TANGENT"),
                                   severity="note", formats=(FORMAT,))
            transform = world.copy()
            if pose.joints is not None and ("JOINTS_0" in attrs or "WEIGHTS_0" in attrs):
                pos, normals, tangents = self.skinned(attrs, attribute, pose.joints, what, pos, normals, tangents)
                transform = np.eye(4)  # the joints place the mesh in the world
            elif pose.joints is not None:
                # spec 3.7.3: a skinned mesh must have JOINTS_0/WEIGHTS_0; three.js (GLTFLoader) then
                # shows a plain mesh at its node, and so does this reader
                self.diags.add("dropped", f"{what}: node '{node_name}' has a skin but the primitive no "
                               "JOINTS_0/WEIGHTS_0; shown unskinned at the node", self.loc(attrs), formats=(FORMAT,))
            elif "JOINTS_0" in attrs:
                self.diags.add("dropped", f"{what}: JOINTS_n/WEIGHTS_n ignored: node '{node_name}' has no skin",
                               self.loc(attrs, "JOINTS_0"), severity="note", formats=(FORMAT,))
                for key in [k for k in attrs if k.startswith(("JOINTS_", "WEIGHTS_"))]:
                    attrs.take(key)
            if uvs is not None:
                uvs = np.column_stack([uvs[:, 0], 1.0 - uvs[:, 1]])  # top-left origin -> bottom-left
            elif mat_index in self.material_uv_set:
                self.diags.add("approximated", f"{what}: its material's textures read {uv_set}, which the primitive "
                               "does not have; the target's default uvs apply", self.loc(p, "attributes"),
                               formats=(FORMAT,))
            for extra in attrs.unused():
                attrs.take(extra)
                self.diags.add("dropped", f"{what}: attribute {extra} dropped",
                               self.loc(attrs, extra), severity="note", formats=(FORMAT,))
            for extra in draco_ids.unused() if draco_ids else ():
                draco_ids.take(extra)
            if draco_mesh is not None:
                idx = draco.indices(draco_mesh)
                if "indices" in p:
                    self.draco_accessor(p.take("indices"), idx.reshape(-1, 1), self.loc(p, "indices"))
                if mode != 4:
                    raise SceneError(f"{what}: a Draco-compressed primitive must be triangles (mode 4), not "
                                     f"mode {mode}", self.loc(p, "mode"))
            elif "indices" in p:
                idx = self.accessor(p.take("indices"), self.loc(p, "indices")).reshape(-1).astype(np.int64)
            else:
                idx = np.arange(len(pos), dtype=np.int64)
            if idx.size and (idx.max() >= len(pos) or idx.min() < 0):
                raise SceneError(f"{what}: index {int(idx.max())} out of range for "
                                 f"{len(pos)} points", self.loc(p, "indices"))
            tris = self.triangles(idx, mode, what, self.loc(p))
            if tris is None:
                continue
            shape = S.TriangleMesh(transform=transform, material=material,
                                   name=node_name if len(prims) == 1 else f"{node_name}-{k}",
                                   mesh=S.MeshData(positions=pos, indices=tris, normals=normals, uvs=uvs,
                                                   tangents=tangents))
            if mat_index in self.material_alpha:
                shape.alpha = self.material_alpha[mat_index]
            if mat_index in self.material_emission:
                shape.emission = L.AreaEmission(radiance=self.material_emission[mat_index],
                                                two_sided=mat_index in self.two_sided_emission)
            if mat_index in self.material_medium:
                shape.media = S.MediumInterface(inside=self.material_medium[mat_index])
            self.scene.shapes.append(shape)
        if weights and not any(isinstance(q, JObject) and "targets" in q for q in prims):
            self.diags.add("unused-parameter", f"meshes[{index}] has no morph targets: its weights are not used",
                           weights_at, formats=(FORMAT,))

    def weights(self, o: JObject, key: str) -> list[float]:
        v = o.take(key)
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise SceneError(f"\"{key}\": expected a list of numbers", self.loc(o, key))
        return [float(x) for x in v]

    def morph(self, p: JObject, weights, weights_at, what, pos, normals, tangents, uvs, uv_set):
        """spec 3.7.2.2: the primitive's attributes displaced by its targets
        at the default weights (node.weights, else mesh.weights, else 0).
        Target accessors may be sparse or quantized (KHR_mesh_quantization):
        `accessor` reads both."""
        targets = p.take("targets")
        if not isinstance(targets, list):
            raise SceneError(f"{what}: \"targets\": expected a list", self.loc(p, "targets"))
        weights = [0.0] * len(targets) if weights is None else weights
        if len(weights) != len(targets):
            raise SceneError(f"{what}: {len(targets)} morph targets, {len(weights)} weights", weights_at)
        where = self.loc(p, "targets")
        objs = [self.obj(t, "morph target", where) for t in targets]

        def deltas(key, base):
            if base is None:
                for t in objs:
                    if key in t:
                        t.take(key)
                        self.diags.add("dropped", f"{what}: morph target {key} dropped (the primitive has no "
                                       f"{key})", self.loc(t, key), severity="note", formats=(FORMAT,))
                return base
            out = []
            for t in objs:
                if key not in t:
                    out.append(None)
                    continue
                d = self.accessor(t.take(key), self.loc(t, key)).astype(np.float64)
                if len(d) != len(base):
                    raise SceneError(f"{what}: morph target {key} has {len(d)} elements, the primitive "
                                     f"{len(base)}", self.loc(t, key))
                out.append(d)
            return deform.morph(base, out, weights)

        pos = deltas("POSITION", pos)
        normals = deltas("NORMAL", normals)
        if normals is not None:
            normals = deform.unit(normals)  # spec: morphed normals are renormalised
        tangents = deltas("TANGENT", tangents)  # xyz displaced, w kept
        uvs = deltas(uv_set, uvs)
        for t in objs:
            for key in t.unused():
                t.take(key)
                self.diags.add("dropped", f"{what}: morph target {key} dropped (the attribute is not read)",
                               self.loc(t, key), severity="note", formats=(FORMAT,))
        return pos, normals, tangents, uvs

    def skin(self, index, where: SourceLoc) -> np.ndarray:
        """spec 3.7.3: the joint matrices of skin `index` at the nodes' rest
        transforms: globalTransform(joint) * inverseBindMatrix (identity
        matrices when the skin gives none)."""
        if index in self.skins:
            return self.skins[index]
        sk = self.item("skins", index, where)
        joints = sk.take("joints")
        if not isinstance(joints, list) or not joints:
            raise SceneError(f"skins[{index}]: \"joints\": expected a list of node indices", self.loc(sk, "joints"))
        sk.take("skeleton")  # the root of the joint hierarchy: informative only (spec 3.7.3.1)
        if "inverseBindMatrices" in sk:
            ibm = self.accessor(sk.take("inverseBindMatrices"), self.loc(sk, "inverseBindMatrices"))
            if ibm.shape != (len(joints), 16):
                raise SceneError(f"skins[{index}]: inverseBindMatrices must be {len(joints)} MAT4, not "
                                 f"{ibm.shape[0]} x {ibm.shape[1]}", self.loc(sk, "inverseBindMatrices"))
            ibm = ibm.astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
        else:
            ibm = np.tile(np.eye(4), (len(joints), 1, 1))
        where_j = self.loc(sk, "joints")
        out = np.stack([self.global_matrix(j, where_j) @ m for j, m in zip(joints, ibm)])
        self.skins[index] = out
        return out

    def global_matrix(self, index, where: SourceLoc) -> np.ndarray:
        """A node's world transform at rest: its ancestors' matrices times its own."""
        m, seen = np.eye(4), set()
        while index is not None:
            if index in seen:
                raise SceneError(f"nodes[{index}] is its own ancestor", where)
            seen.add(index)
            m = self.node_matrix(self.item("nodes", index, where)) @ m
            index = self.parents.get(index)
        return m

    def skinned(self, attrs: JObject, attribute, joint_matrices, what, pos, normals, tangents):
        """The primitive posed by its skin: the JOINTS_n/WEIGHTS_n sets
        (spec 3.7.3.2: unsigned byte or short joints; float or normalized
        unsigned byte/short weights) blended as `deform.skin` does."""
        joints, weights, n = [], [], 0
        while f"JOINTS_{n}" in attrs or f"WEIGHTS_{n}" in attrs:
            jk, wk = f"JOINTS_{n}", f"WEIGHTS_{n}"
            if jk not in attrs or wk not in attrs:
                raise SceneError(f"{what}: {jk if jk not in attrs else wk} is missing (JOINTS_n and WEIGHTS_n "
                                 "come in pairs)", self.loc(attrs, jk if jk in attrs else wk))
            j, w = attribute(jk), attribute(wk)
            if j.shape != (len(pos), 4) or w.shape != (len(pos), 4):
                raise SceneError(f"{what}: {jk}/{wk} must be VEC4 per vertex", self.loc(attrs, jk))
            joints.append(j.astype(np.int64))
            weights.append(w)
            n += 1
        joints, weights = np.concatenate(joints, axis=1), np.concatenate(weights, axis=1)
        if weights.min() < 0:
            raise SceneError(f"{what}: negative skin weight {weights.min():g}", self.loc(attrs, "WEIGHTS_0"))
        used = weights > 0
        if used.any() and (joints[used].max() >= len(joint_matrices) or joints[used].min() < 0):
            raise SceneError(f"{what}: joint {int(joints[used].max())} out of range for the skin's "
                             f"{len(joint_matrices)} joints", self.loc(attrs, "JOINTS_0"))
        joints = np.where(used, joints, 0)  # unweighted slots may hold any index
        weights, off = deform.normalized_weights(weights)
        if off:
            self.diags.add("approximated", f"{what}: the skin weights of {off} vertices do not sum to 1; "
                           "renormalised", self.loc(attrs, "WEIGHTS_0"), severity="note", formats=(FORMAT,))
        return deform.skin(joint_matrices, joints, weights, pos, normals, tangents)

    def variants(self, o: JObject, what: str) -> None:
        """KHR_materials_variants: the primitive's own material is the default
        variant (the extension's README); the other mappings are not read."""
        mappings = o.take("mappings", [])
        if mappings and not self.variants_noted:
            self.variants_noted = True
            names = [v.get("name", f"variant {i}") if isinstance(v, JObject) else f"variant {i}"
                     for i, v in enumerate(self.variant_list)]
            self.diags.add("dropped", f"KHR_materials_variants: the default materials are read; the variants "
                           f"{names} are not", self.loc(o, "mappings"), formats=(FORMAT,))

    def triangles(self, idx, mode, what, where):
        # spec 3.7.2.1 modes: 0 points, 1 lines, 2 loop, 3 strip, 4 triangles, 5 strip, 6 fan
        if mode == 4:
            if len(idx) % 3:
                raise SceneError(f"{what}: {len(idx)} indices is not a multiple of 3", where)
            return idx.reshape(-1, 3)
        if mode == 5:
            n = len(idx) - 2
            if n <= 0:
                return None
            i = np.arange(n)
            even = (i % 2) == 0
            a, b, c = idx[i], idx[i + 1], idx[i + 2]
            return np.column_stack([a, np.where(even, b, c), np.where(even, c, b)])
        if mode == 6:
            n = len(idx) - 2
            if n <= 0:
                return None
            return np.column_stack([np.full(n, idx[0]), idx[1:-1], idx[2:]])
        self.diags.add("dropped", f"{what}: points and lines (mode {mode}) are not surfaces; dropped", where,
                       formats=(FORMAT,))
        return None

    def camera(self, index, world, node_name, where) -> None:
        c = self.item("cameras", index, where)
        ctype = c.take("type")
        o = self.scene.options
        m = world.copy()
        for col in range(3):
            m[:3, col] /= np.linalg.norm(m[:3, col]) or 1.0
        m = m @ np.diag([1.0, 1.0, -1.0, 1.0])  # glTF looks down -z, canonical down +z; +x right in both
        camera = cam.Camera(transform=m, name=node_name)
        if ctype == "perspective":
            p = self.obj(c.take("perspective"), "perspective", self.loc(c, "perspective"))
            camera.fov = math.degrees(self.number(p, "yfov", math.radians(45.0)))
            camera.fov_axis = "y"
            aspect = self.number(p, "aspectRatio", 0.0)
            camera.near_clip = self.number(p, "znear", 0.01)
            zfar = self.number(p, "zfar", 0.0)
            camera.far_clip = zfar or None
        elif ctype == "orthographic":
            p = self.obj(c.take("orthographic"), "orthographic", self.loc(c, "orthographic"))
            xmag, ymag = self.number(p, "xmag", 1.0), self.number(p, "ymag", 1.0)
            camera.projection = "orthographic"
            camera.screen_window = (-xmag, xmag, -ymag, ymag)
            aspect = xmag / ymag if ymag else 0.0
            camera.near_clip = self.number(p, "znear", 0.01)
            camera.far_clip = self.number(p, "zfar", 0.0) or None
        else:
            raise SceneError(f"unknown camera type {ctype!r}", self.loc(c, "type"))
        if self.have_camera:
            self.diags.add("dropped", f"camera of node '{node_name}' ignored: the first camera is used",
                           self.loc(c), formats=(FORMAT,))
            return
        self.have_camera = True
        o.camera = camera
        if aspect > 0:
            o.film.width, o.film.height = 640, max(1, round(640 / aspect))

    def light(self, ext: JObject, world, node_name) -> None:
        index = ext.take("light")
        lights = self.lights_ext.get("lights") if self.lights_ext is not None else None
        if not isinstance(lights, list) or not isinstance(index, int) or not 0 <= index < len(lights):
            raise SceneError(f"KHR_lights_punctual light {index} does not exist", self.loc(ext, "light"))
        li = self.obj(lights[index], "light", self.loc(ext, "light"))
        ltype = li.take("type")
        colour = RGB(*self.floats(li, "color", 3, [1.0, 1.0, 1.0]))
        intensity = self.number(li, "intensity", 1.0)
        # KHR_lights_punctual: candela (point, spot) and lux (directional).
        # Blender's exporter in its default "Standard" lighting mode writes
        # cd = W / (4 pi) * 683 for point and spot lamps of W watts and
        # lx = W/m^2 * 683 for suns (io_scene_gltf2 blender/exp/lights.py,
        # PBR_WATTS_TO_LUMENS = 683), and Cycles radiates W / (4 pi) W/sr
        # from such a lamp: the renderer's intensity is cd / 683 and its
        # irradiance lx / 683, as in Blender.
        value = colour.scaled(intensity / LUMENS_PER_WATT)
        if "range" in li:
            li.take("range")
            self.diags.add("dropped", f"light '{node_name}': range (a rasteriser cut-off) dropped",
                           self.loc(li, "range"), severity="note", formats=(FORMAT,))
        frame = world.copy()
        for col in range(3):
            frame[:3, col] /= np.linalg.norm(frame[:3, col]) or 1.0
        # glTF lights point down their local -z; canonical spot and distant
        # lights along +z: a half turn about x.
        aim = frame @ np.diag([1.0, -1.0, -1.0, 1.0])
        if ltype == "point":
            light = L.PointLight(name=node_name, transform=frame, intensity=value)
        elif ltype == "spot":
            spot = self.obj(li.take("spot"), "spot", self.loc(li, "spot")) if "spot" in li else JObject(0)
            inner = self.number(spot, "innerConeAngle", 0.0)
            outer = self.number(spot, "outerConeAngle", math.pi / 4)
            light = L.SpotLight(name=node_name, transform=aim, intensity=value, cone_angle=math.degrees(outer),
                                cone_delta=math.degrees(outer - inner), falloff="smoothstep")
        elif ltype == "directional":
            light = L.DistantLight(name=node_name, transform=aim, irradiance=value)
        else:
            raise SceneError(f"unknown light type {ltype!r}", self.loc(li, "type"))
        unit, radiometric = ("lux", "irradiance W/m^2") if ltype == "directional" else ("candela", "intensity W/sr")
        self.diags.add("approximated", f"light '{node_name}': {intensity:g} {unit} read as {radiometric} "
                       f"{unit} / {LUMENS_PER_WATT:g} (Blender glTF exporter's \"Standard\" lighting mode: "
                       f"{LUMENS_PER_WATT:g} lm/W)", self.loc(li, "intensity") if "intensity" in li else self.loc(li),
                       severity="note", formats=(FORMAT,))
        self.scene.lights.append(light)

    # ------------------------------------------------------------ defaults
    def default_camera(self) -> None:
        """Frames every mesh from the +z side (glTF's front), 45 degrees vertical."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for s in self.scene.shapes:
            p = np.asarray(s.mesh.positions, float) @ s.transform[:3, :3].T + s.transform[:3, 3]
            if len(p):
                lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
        if not np.all(np.isfinite(lo)):
            lo, hi = -np.ones(3), np.ones(3)
        centre, radius = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
        fov = 45.0
        dist = radius / math.sin(math.radians(fov) / 2)
        m = np.eye(4)
        m[:3, 2] = [0.0, 0.0, -1.0]  # looks down world -z
        m[:3, 3] = centre + np.array([0.0, 0.0, dist])
        self.scene.options.camera = cam.Camera(transform=m, fov=fov, fov_axis="y", name="default")
        self.diags.add("approximated", "the file has no camera: a default one looks at the whole scene "
                       "from +z (45 degrees vertical)", self.lines.loc(0), formats=(FORMAT,))

    # ------------------------------------------------------------ driver
    def read(self) -> Scene:
        self.load()
        r = self.root
        asset = self.obj(r.take("asset"), "asset", self.loc(r, "asset")) if "asset" in r else None
        if asset is None:
            raise SceneError("not a glTF file: no \"asset\"", self.lines.loc(0))
        version = str(asset.take("version", ""))
        if not version.startswith("2."):
            raise SceneError(f"glTF version {version!r}: only 2.x is read", self.loc(asset, "version"))
        for k in ("generator", "copyright", "minVersion"):
            asset.take(k)
        required = r.take("extensionsRequired", [])
        for e in required:
            if e == "EXT_meshopt_compression":
                raise SceneError("required extension EXT_meshopt_compression (meshoptimizer-compressed buffers) "
                                 "is not supported: no maintained Python decoder; decompress the file first "
                                 "(e.g. gltf-transform copy)", self.loc(r, "extensionsRequired"))
            if e not in _EXTENSIONS:
                raise SceneError(f"required extension {e} is not supported", self.loc(r, "extensionsRequired"))
        r.take("extensionsUsed")
        root_ext = self.extensions(r)
        self.lights_ext = root_ext.get("KHR_lights_punctual")
        if self.lights_ext is not None:
            self.lights_ext.take("lights")
        self.have_camera = False
        scenes = r.take("scenes")
        index = r.take("scene", 0)
        if isinstance(scenes, list) and scenes:
            if not isinstance(index, int) or not 0 <= index < len(scenes):
                raise SceneError(f"scenes[{index}] does not exist", self.loc(r, "scene"))
            sc = self.obj(scenes[index], "scene", self.loc(r, "scenes"))
            roots = sc.take("nodes", [])
            for i, other in enumerate(scenes):
                if i != index:
                    self.diags.add("dropped", f"scenes[{i}] is not the default scene; not read",
                                   self.loc(r, "scenes"), formats=(FORMAT,))
        else:
            nodes = r.get("nodes") or []
            children = {c for n in nodes if isinstance(n, JObject) for c in n.get("children", [])}
            roots = [i for i in range(len(nodes)) if i not in children]
        if "animations" in r:
            # three.js (GLTFLoader) shows a file at its nodes' own transforms until a clip is played;
            # Blender's importer makes animations[0] its active action. The rest pose is what the file
            # itself states, so it is read; animations are not played.
            count = len(r.take("animations") or [])
            self.diags.add("dropped", f"animations dropped ({count}): the scene is shown at its rest pose (the "
                           "nodes' own transforms and default morph weights, as three.js shows it), not at a keyframe",
                           self.loc(r, "animations"), formats=(FORMAT,))
        variants = root_ext.get("KHR_materials_variants")
        if variants is not None:
            self.variant_list = variants.take("variants") or []
        nodes = r.get("nodes") or []
        self.parents = {c: i for i, n in enumerate(nodes) if isinstance(n, JObject)
                        for c in n.get("children", []) if isinstance(c, int)}
        for i in roots:
            self.visit(i, np.eye(4), self.loc(r, "scenes" if scenes else "nodes"), ())
        if not self.have_camera:
            self.default_camera()
        if not self.scene.lights and not any(s.emission for s in self.scene.shapes):
            self.scene.lights.append(L.EnvironmentLight(name="default", radiance=1.0))
            self.diags.add("approximated", "the file has no light: a uniform white environment of radiance 1 "
                           "is added", self.lines.loc(0), formats=(FORMAT,))
        o = self.scene.options
        o.integrator.kind, o.integrator.max_depth = "path", 8
        for obj in self.objects:
            for k in obj.unused():
                if k in ("accessors", "bufferViews", "buffers", "images", "samplers", "textures", "materials",
                         "meshes", "cameras", "nodes"):
                    continue  # arrays: their elements are reported when used
                self.diags.add("unused-parameter", f"\"{k}\" is not used", self.lines.loc(obj.key_pos[k]),
                               formats=(FORMAT,))
        return self.scene


def read(path: str, diagnostics: Diagnostics | None = None) -> Scene:
    return _Reader(path, diagnostics if diagnostics is not None else Diagnostics()).read()

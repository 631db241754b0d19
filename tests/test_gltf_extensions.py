"""glTF files as the web ships them: Draco and quantized meshes, meshopt,
the KHR_materials_* extensions and photometric lights. Every file is written
by the test."""
from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.diagnostics import SceneError
from sceneport.scene import materials as M


class Glb:
    """A one-buffer .glb under construction: views appended to `blob`."""

    def __init__(self):
        self.blob = b""
        self.doc = {"asset": {"version": "2.0"}, "bufferViews": [], "accessors": [], "buffers": [{}],
                    "nodes": [], "meshes": [], "scenes": [{"nodes": []}], "scene": 0}

    def view(self, data: bytes) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)})
        self.blob += data
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, arr: np.ndarray | None, ctype: int, atype: str, count: int | None = None, **extra) -> int:
        a = {"componentType": ctype, "type": atype, "count": len(arr) if count is None else count, **extra}
        if arr is not None:
            a["bufferView"] = self.view(np.ascontiguousarray(arr).tobytes())
        self.doc["accessors"].append(a)
        return len(self.doc["accessors"]) - 1

    def node(self, **node) -> int:
        self.doc["nodes"].append(node)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)
        return len(self.doc["nodes"]) - 1

    def write(self, path):
        self.doc["buffers"][0]["byteLength"] = len(self.blob)
        js = json.dumps(self.doc).encode()
        js += b" " * (-len(js) % 4)
        bin_ = self.blob + b"\0" * (-len(self.blob) % 4)
        body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bin_), 0x004E4942) + bin_
        path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
        return path


def grid(n: int = 5):
    """A wavy n x n grid: positions, triangles, unit normals, uvs in [0, 1]."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    pos = np.column_stack([u.ravel() * 2 - 1, v.ravel() * 2 - 1, 0.2 * np.sin(3 * u.ravel())])
    nrm = np.column_stack([-0.6 * np.cos(3 * u.ravel()), np.zeros(n * n), np.ones(n * n)])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = np.column_stack([u.ravel(), v.ravel()])
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    tris = np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])
    return pos, tris, nrm, uv


# ---------------------------------------------------------------- Draco

def _draco_glb(tmp_path, ids=None):
    DracoPy = pytest.importorskip("DracoPy")
    pos, tris, nrm, uv = grid()
    data = DracoPy.encode(pos, tris, quantization_bits=14, normals=nrm, tex_coord=uv, normal_quantization_bits=10,
                          tex_coord_quantization_bits=12, preserve_order=True)
    # the ids Draco gave each attribute (draco GeometryAttribute::Type: 0 position, 1 normal, 3 uv)
    kinds = {a["attribute_type"]: a["unique_id"] for a in DracoPy.decode(data).attributes}
    ids = ids or {"POSITION": kinds[0], "NORMAL": kinds[1], "TEXCOORD_0": kinds[3]}
    g = Glb()
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    # KHR_draco_mesh_compression: the accessors describe the decoded data and have no bufferView
    attrs = {"POSITION": g.accessor(None, 5126, "VEC3", len(pos)), "NORMAL": g.accessor(None, 5126, "VEC3", len(pos)),
             "TEXCOORD_0": g.accessor(None, 5126, "VEC2", len(pos))}
    prim = {"attributes": attrs, "indices": g.accessor(None, 5125, "SCALAR", tris.size),
            "extensions": {"KHR_draco_mesh_compression": {"bufferView": g.view(data), "attributes": ids}}}
    g.doc["meshes"].append({"primitives": [prim]})
    g.node(mesh=0)
    return g.write(tmp_path / "draco.glb"), (pos, tris, nrm, uv)


def test_draco_mesh_decodes_to_the_source_mesh_within_quantisation(tmp_path):
    path, (pos, tris, nrm, uv) = _draco_glb(tmp_path)
    scene = api.read(path)
    (shape,) = scene.shapes
    mesh = shape.mesh
    assert np.array_equal(mesh.indices, tris)
    extent = np.ptp(pos, axis=0).max()
    assert np.abs(mesh.positions - pos).max() <= extent / 2 ** 14
    assert np.degrees(np.arccos(np.clip(np.sum(mesh.normals * nrm, axis=1), -1, 1))).max() < 1.0
    # canonical v is 1 - glTF v
    assert np.abs(mesh.uvs - np.column_stack([uv[:, 0], 1 - uv[:, 1]])).max() <= 1 / 2 ** 12
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "unsupported")]


def test_draco_attribute_id_the_mesh_lacks_is_located(tmp_path):
    path, _ = _draco_glb(tmp_path, ids={"POSITION": 7, "NORMAL": 1, "TEXCOORD_0": 0})
    with pytest.raises(SceneError, match="POSITION names Draco attribute 7") as e:
        api.read(path)
    assert e.value.loc is not None and e.value.loc.line >= 1


def test_corrupt_draco_data_is_a_located_error(tmp_path):
    path, _ = _draco_glb(tmp_path)
    data = bytearray(path.read_bytes())
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + n])
    view = doc["bufferViews"][doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]
                              ["bufferView"]]
    start = 20 + n + 8 + view["byteOffset"]
    data[start:start + view["byteLength"]] = b"\xff" * view["byteLength"]
    path.write_bytes(bytes(data))
    with pytest.raises(SceneError, match="KHR_draco_mesh_compression: the buffer view is not a Draco mesh") as e:
        api.read(path)
    assert e.value.loc is not None and e.value.loc.line >= 1


def test_without_dracopy_the_error_says_what_to_install(tmp_path, monkeypatch):
    path, _ = _draco_glb(tmp_path)
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # import DracoPy raises ImportError
    with pytest.raises(SceneError, match="install DracoPy to read Draco-compressed meshes"):
        api.read(path)


# ---------------------------------------------------------------- KHR_mesh_quantization

def test_quantized_attributes_and_the_uv_set_a_material_names(tmp_path):
    pos, tris, nrm, uv = grid()
    g = Glb()
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    qpos = np.round(pos * 1000).astype(np.int16)                # integer positions, scaled back by the node
    qnrm = np.round(nrm * 127).astype(np.int8)                  # normalized signed bytes
    quv = np.round(uv * 65535).astype(np.uint16)                # normalized unsigned shorts
    other_uv = np.zeros_like(uv, np.float32)
    attrs = {"POSITION": g.accessor(np.pad(qpos, ((0, 0), (0, 1))), 5122, "VEC3", byteOffset=0),
             "NORMAL": g.accessor(np.pad(qnrm, ((0, 0), (0, 1))), 5120, "VEC3", normalized=True),
             "TEXCOORD_0": g.accessor(other_uv, 5126, "VEC2"),
             "TEXCOORD_1": g.accessor(quv, 5123, "VEC2", normalized=True)}
    # elements padded to 4-byte strides as the extension requires
    for key in ("POSITION", "NORMAL"):
        g.doc["bufferViews"][g.doc["accessors"][attrs[key]]["bufferView"]]["byteStride"] = \
            8 if key == "POSITION" else 4
    png = tmp_path / "t.png"
    from PIL import Image
    Image.new("RGB", (2, 2), (200, 100, 50)).save(png)
    g.doc["images"] = [{"uri": "t.png"}]
    g.doc["textures"] = [{"source": 0}]
    g.doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}}]
    g.doc["meshes"].append({"primitives": [{"attributes": attrs, "material": 0,
                                            "indices": g.accessor(tris.astype(np.uint8).ravel(), 5121, "SCALAR")}]})
    g.node(mesh=0, scale=[1e-3, 1e-3, 1e-3])
    scene = api.read(g.write(tmp_path / "q.glb"))
    (shape,) = scene.shapes
    world = shape.mesh.positions @ shape.transform[:3, :3].T
    assert np.abs(world - pos).max() <= 0.5e-3
    assert np.abs(shape.mesh.normals - nrm).max() <= 0.5 / 127 + 1e-9
    assert np.abs(shape.mesh.uvs - np.column_stack([uv[:, 0], 1 - uv[:, 1]])).max() <= 0.5 / 65535 + 1e-9
    assert not [d for d in scene.diagnostics if "texCoord" in d.message or d.code == "unused-parameter"]
    # a second texture on the other uv set: one set per mesh, said so
    g.doc["materials"][0]["normalTexture"] = {"index": 0, "texCoord": 0}
    scene = api.read(g.write(tmp_path / "q2.glb"))
    assert np.abs(scene.shapes[0].mesh.uvs - np.column_stack([uv[:, 0], 1 - uv[:, 1]])).max() <= 0.5 / 65535 + 1e-9
    assert [d for d in scene.diagnostics if d.code == "approximated" and "texCoord 0 read as TEXCOORD_1" in d.message]


# ---------------------------------------------------------------- EXT_meshopt_compression

def _one_triangle(g: Glb) -> dict:
    return {"attributes": {"POSITION": g.accessor(np.eye(3, dtype=np.float32), 5126, "VEC3")}}


def test_required_meshopt_is_a_located_error_naming_it(tmp_path):
    g = Glb()
    g.doc["meshes"].append({"primitives": [_one_triangle(g)]})
    g.node(mesh=0)
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["EXT_meshopt_compression"]
    with pytest.raises(SceneError, match="EXT_meshopt_compression") as e:
        api.read(g.write(tmp_path / "m.glb"))
    assert e.value.loc is not None and e.value.loc.line >= 1


def test_meshopt_fallback_is_read_and_a_placeholder_buffer_is_an_error(tmp_path):
    g = Glb()
    prim = _one_triangle(g)
    g.doc["meshes"].append({"primitives": [prim]})
    g.node(mesh=0)
    g.doc["extensionsUsed"] = ["EXT_meshopt_compression"]
    view = g.doc["bufferViews"][g.doc["accessors"][0]["bufferView"]]
    view["extensions"] = {"EXT_meshopt_compression": {"buffer": 0, "byteLength": 36, "byteStride": 12,
                                                      "count": 3, "mode": "ATTRIBUTES"}}
    scene = api.read(g.write(tmp_path / "fallback.glb"))
    assert np.allclose(scene.shapes[0].mesh.positions, np.eye(3))
    assert any("EXT_meshopt_compression not decoded" in d.message for d in scene.diagnostics)
    # the view's plain data now lives in a placeholder buffer with no bytes
    g.doc["buffers"].append({"byteLength": 36, "extensions": {"EXT_meshopt_compression": {"fallback": True}}})
    view["buffer"] = 1
    with pytest.raises(SceneError, match=r"buffers\[1\] holds EXT_meshopt_compression data"):
        api.read(g.write(tmp_path / "placeholder.glb"))


# ---------------------------------------------------------------- materials

def _quad_with(tmp_path, material: dict, extra_ext=(), name="m.glb"):
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    g = Glb()
    prim = {"attributes": {"POSITION": g.accessor(pos, 5126, "VEC3")},
            "indices": g.accessor(np.array([0, 1, 2, 0, 2, 3], np.uint16), 5123, "SCALAR"), "material": 0}
    g.doc["meshes"].append({"primitives": [prim]})
    g.doc["materials"] = [dict(material, doubleSided=True)]
    g.doc["extensionsUsed"] = sorted(material.get("extensions", {})) + list(extra_ext)
    g.node(mesh=0)
    return g


def test_clearcoat_sheen_and_specular_become_principled_parameters(tmp_path):
    g = _quad_with(tmp_path, {"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.1, 0.1, 1]},
                              "extensions": {
                                  "KHR_materials_clearcoat": {"clearcoatFactor": 0.7, "clearcoatRoughnessFactor": 0.2},
                                  "KHR_materials_sheen": {"sheenColorFactor": [0.3, 0.3, 0.3]},
                                  "KHR_materials_specular": {"specularFactor": 0.5}}})
    scene = api.read(g.write(tmp_path / "m.glb"))
    p = scene.materials["paint"]
    assert isinstance(p, M.Principled)
    assert p.clearcoat == 0.7
    # Burley/Mitsuba 3: clearcoat alpha = lerp(0.1, 0.001, gloss) must equal glTF's r^2 = 0.04
    assert 0.1 + (0.001 - 0.1) * p.clearcoat_gloss == pytest.approx(0.04)
    assert p.sheen == pytest.approx(0.3) and p.sheen_tint == 0.0
    # F0 = 0.04 * specularFactor: Burley's specular is F0 / 0.08, and eta gives the same F0
    assert p.specular == pytest.approx(0.25)
    assert ((p.eta - 1) / (p.eta + 1)) ** 2 == pytest.approx(0.02)
    messages = " ".join(d.message for d in scene.diagnostics if d.code == "approximated")
    assert "clearcoat" in messages and "sheen" in messages
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "unsupported")]


def test_volume_is_a_medium_with_beer_lambert_absorption(tmp_path):
    colour, distance = [0.5, 0.8, 0.9], 2.0
    g = _quad_with(tmp_path, {"name": "jade", "extensions": {
        "KHR_materials_transmission": {"transmissionFactor": 1.0},
        "KHR_materials_volume": {"thicknessFactor": 0.3, "attenuationColor": colour,
                                 "attenuationDistance": distance}}})
    scene = api.read(g.write(tmp_path / "v.glb"))
    (shape,) = scene.shapes
    medium = scene.media[shape.media.inside]
    # after `distance`, exp(-sigma_a * distance) of the light is left: the colour
    assert np.exp(-np.array(medium.sigma_a.as_tuple()) * distance) == pytest.approx(colour)
    assert medium.sigma_s == 0.0 and shape.media.outside is None
    assert not scene.materials["jade"].thin
    # KHR_materials_volume README: without it (or with thickness 0) a transmissive surface is a thin wall
    del g.doc["materials"][0]["extensions"]["KHR_materials_volume"]
    scene = api.read(g.write(tmp_path / "thin.glb"))
    assert scene.materials["jade"].thin and scene.shapes[0].media is None


def test_unlit_quad_renders_its_base_colour_in_mitsuba3(tmp_path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    colour = [0.2, 0.5, 0.8]
    g = _quad_with(tmp_path, {"name": "flat", "pbrMetallicRoughness": {"baseColorFactor": colour + [1.0]},
                              "extensions": {"KHR_materials_unlit": {}}})
    g.doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.1}}]
    g.node(camera=0, translation=[0, 0, 3])  # the quad fills the view
    scene = api.read(g.write(tmp_path / "u.glb"))
    assert any("KHR_materials_unlit" in d.message for d in scene.diagnostics)
    scene.options.film.width = scene.options.film.height = 32
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    img = np.array(mi.render(mi.load_file(out.main_file), spp=16))[..., :3]
    assert img.reshape(-1, 3).mean(axis=0) == pytest.approx(colour, rel=0.02)


# ---------------------------------------------------------------- lights

def test_blender_point_lamp_lights_a_plane_as_in_blender(tmp_path):
    """A 1000 W Blender point lamp (exported in "Standard" mode as
    1000 / (4 pi) * 683 cd, io_scene_gltf2 exp/lights.py) 2 m above a white
    diffuse plane: radiance rho * I / d^2 / pi under it, I = 1000 / (4 pi)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    watts, height, rho = 1000.0, 2.0, 0.8
    g = _quad_with(tmp_path, {"name": "white", "pbrMetallicRoughness": {
        "baseColorFactor": [rho, rho, rho, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0}},
        extra_ext=["KHR_lights_punctual"])
    g.doc["nodes"][0]["scale"] = [50, 50, 1]  # a large plane
    g.doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "point", "intensity": watts / (4 * math.pi) * 683}]}}
    g.node(translation=[0, 0, height], extensions={"KHR_lights_punctual": {"light": 0}})
    g.doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.05, "aspectRatio": 1.0, "znear": 0.1}}]
    g.node(camera=0, translation=[0, 0, 1])  # looks down at the plane right under the lamp
    scene = api.read(g.write(tmp_path / "l.glb"))
    assert any("683" in d.message and "Standard" in d.message for d in scene.diagnostics)
    scene.options.film.width = scene.options.film.height = 8
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    img = np.array(mi.render(mi.load_file(out.main_file), spp=16))[..., :3]
    expected = rho * (watts / (4 * math.pi)) / height ** 2 / math.pi
    assert img.mean() == pytest.approx(expected, rel=0.05)


# ---------------------------------------------------------------- textures and real files

def test_metallic_roughness_channels_reach_mitsuba3_as_their_own_images(tmp_path):
    """glTF spec 3.9.2: roughness in G, metallic in B; Mitsuba 3's bitmap has
    no channel selection, so each channel must arrive as its own image."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    from PIL import Image
    import xml.etree.ElementTree as ET
    Image.new("RGB", (2, 2), (25, 77, 230)).save(tmp_path / "mr.png")
    g = _quad_with(tmp_path, {"name": "metal", "pbrMetallicRoughness": {
        "metallicRoughnessTexture": {"index": 0}}})
    g.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = g.accessor(
        np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32), 5126, "VEC2")
    g.doc["images"], g.doc["textures"] = [{"uri": "mr.png"}], [{"source": 0}]
    scene = api.read(g.write(tmp_path / "mr.glb"))
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    root = ET.parse(out.main_file).getroot()
    bitmaps = {t.get("id"): t.find("string[@name='filename']").get("value") for t in root.iter("texture")}
    bsdf = next(b for b in root.iter("bsdf") if b.get("type") == "principled")
    files = {r.get("name"): bitmaps[r.get("id")] for r in bsdf.iter("ref")}
    for param, byte in (("roughness", 77), ("metallic", 230)):
        pixels = np.array(mi.Bitmap(str(tmp_path / "mi" / files[param])))
        assert pixels.reshape(-1, pixels.shape[-1])[:, 0] == pytest.approx(byte / 255, abs=1e-3), param
    mi.load_file(out.main_file)  # Mitsuba 3 accepts the written scene


@pytest.mark.skipif(__import__("samples").gltf_samples() is None,
                    reason="glTF samples not downloaded: run `python tests/samples.py`")
def test_box_sparse_reads_its_base_positions(tmp_path):
    """easy-gltf's box_sparse.glb: a unit cube whose only sparse accessor
    feeds a morph-target animation; its default weights are 0 (no `weights`:
    glTF spec 3.7.2.2), so the rest pose is the cube itself."""
    from samples import gltf_samples
    scene = api.read(gltf_samples() / "box_sparse.glb")
    (shape,) = scene.shapes
    corners = {tuple(p) for p in np.round(shape.mesh.positions, 6)}
    assert corners == {(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)}
    dropped = " ".join(d.message for d in scene.diagnostics if d.code == "dropped")
    assert "morph targets" not in dropped and "animations dropped" in dropped and "rest pose" in dropped


def _glass_slab(tmp_path, colour: float):
    """A closed 2 x 2 x 1 box of transmissive material, seen straight through
    along z against the default white environment."""
    c = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-1, 1) for x in (-1, 1)], np.float32)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    tris = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads], np.uint16)
    g = Glb()
    g.doc["meshes"].append({"primitives": [{"attributes": {"POSITION": g.accessor(c, 5126, "VEC3")},
                                            "indices": g.accessor(tris.ravel(), 5123, "SCALAR"), "material": 0}]})
    ext = {"KHR_materials_transmission": {"transmissionFactor": 1.0}}
    if colour != 1.0:
        ext["KHR_materials_volume"] = {"thicknessFactor": 1.0, "attenuationColor": [colour] * 3,
                                       "attenuationDistance": 1.0}
    g.doc["materials"] = [{"name": "glass", "doubleSided": True, "extensions": ext, "pbrMetallicRoughness": {
        "metallicFactor": 0.0, "roughnessFactor": 0.0}}]
    g.doc["extensionsUsed"] = sorted(ext)
    g.node(mesh=0)
    g.doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.2, "aspectRatio": 1.0, "znear": 0.1}}]
    g.node(camera=0, translation=[0, 0, 4])
    return g.write(tmp_path / f"slab-{colour}.glb")


def test_volume_absorbs_as_its_attenuation_colour_in_mitsuba3(tmp_path):
    """Through 1 unit of a volume of attenuationColor c at attenuationDistance
    1, the transmitted light is c times the clear glass's; the front
    reflection R is the same in all: (I(1) - I(.5)) / (I(.5) - I(.25)) = 2."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    means = []
    for colour in (1.0, 0.5, 0.25):
        scene = api.read(_glass_slab(tmp_path, colour))
        scene.options.film.width = scene.options.film.height = 8
        out = api.write(scene, tmp_path / f"mi-{colour}", "mitsuba-3")
        means.append(float(np.array(mi.render(mi.load_file(out.main_file), spp=16))[..., :3].mean()))
    clear, half, quarter = means
    assert (clear - half) / (half - quarter) == pytest.approx(2.0, rel=0.05)
    assert 0.3 < half / clear < 0.7


# ---------------------------------------------------------------- image formats

def _textured_quad(tmp_path, texture: dict, images: list[dict]) -> Glb:
    g = _quad_with(tmp_path, {"name": "tex", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                   extra_ext=sorted(texture.get("extensions", {})))
    g.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = g.accessor(
        np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32), 5126, "VEC2")
    g.doc["textures"], g.doc["images"] = [texture], images
    return g


def _image_bytes(colour, fmt: str) -> bytes:
    import io
    from PIL import Image
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), colour).save(buf, format=fmt, **({"lossless": True} if fmt == "WEBP" else {}))
    return buf.getvalue()


def _base_colour_file(scene) -> str:
    from sceneport.scene import textures as T
    ref = scene.materials["tex"].base_color
    return scene.textures[ref.name].filename if isinstance(ref, T.TextureRef) else None


def test_webp_texture_is_preferred_and_arrives_as_a_png(tmp_path):
    """EXT_texture_webp README: the WebP image is used by clients that read
    it, `source` is the fallback. pbrt/Mitsuba/LuxCore read no WebP: the
    reader hands writers a lossless PNG of it."""
    from PIL import Image, features
    if not features.check("webp"):
        pytest.skip("this Pillow has no WebP support")
    webp, png = (200, 100, 50), (10, 20, 30)
    g = _textured_quad(tmp_path, {"source": 1, "extensions": {"EXT_texture_webp": {"source": 0}}}, [])
    g.doc["images"] = [{"bufferView": g.view(_image_bytes(webp, "WEBP")), "mimeType": "image/webp"},
                       {"bufferView": g.view(_image_bytes(png, "PNG")), "mimeType": "image/png"}]
    scene = api.read(g.write(tmp_path / "webp.glb"))
    filename = _base_colour_file(scene)
    with Image.open(filename) as im:
        assert im.format == "PNG"
        assert {tuple(p) for p in np.asarray(im.convert("RGB")).reshape(-1, 3)} == {webp}
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "unsupported")]
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    mi.load_file(out.main_file)  # Mitsuba 3 reads the converted image


def test_basisu_texture_uses_its_fallback_or_is_a_located_error(tmp_path):
    ktx2 = b"\xabKTX 20\xbb\r\n\x1a\n" + b"\0" * 64  # a KTX2 header: not decoded
    fallback = (60, 120, 180)
    g = _textured_quad(tmp_path, {"source": 1, "extensions": {"KHR_texture_basisu": {"source": 0}}}, [])
    g.doc["images"] = [{"bufferView": g.view(ktx2), "mimeType": "image/ktx2"},
                       {"bufferView": g.view(_image_bytes(fallback, "PNG")), "mimeType": "image/png"}]
    scene = api.read(g.write(tmp_path / "fallback.glb"))
    from PIL import Image
    with Image.open(_base_colour_file(scene)) as im:
        assert {tuple(p) for p in np.asarray(im.convert("RGB")).reshape(-1, 3)} == {fallback}
    assert any("KHR_texture_basisu" in d.message and "fallback" in d.message for d in scene.diagnostics)
    del g.doc["textures"][0]["source"]
    g.doc["extensionsRequired"] = ["KHR_texture_basisu"]
    with pytest.raises(SceneError, match="KHR_texture_basisu .* not decoded and the texture has no fallback") as e:
        api.read(g.write(tmp_path / "ktx2.glb"))
    assert e.value.loc is not None and e.value.loc.line >= 1


# ---------------------------------------------------------------- more material extensions

def test_anisotropy_gives_principled_the_gltf_alphas(tmp_path):
    """KHR_materials_anisotropy README: alpha_t = mix(r^2, 1, strength^2),
    alpha_b = r^2. Mitsuba 3 principled (principledhelpers.h
    calc_dist_params): alpha_u = r'^2 / aspect, alpha_v = r'^2 * aspect,
    aspect = sqrt(1 - 0.9 anisotropic)."""
    r, strength = 0.4, 0.6
    g = _quad_with(tmp_path, {"name": "brushed", "pbrMetallicRoughness": {"roughnessFactor": r},
                              "extensions": {"KHR_materials_anisotropy": {"anisotropyStrength": strength}}})
    scene = api.read(g.write(tmp_path / "a.glb"))
    p = scene.materials["brushed"]
    aspect = math.sqrt(1 - 0.9 * p.anisotropic)
    alpha = r * r
    assert (p.roughness ** 2 / aspect, p.roughness ** 2 * aspect) == pytest.approx(
        (alpha + (1 - alpha) * strength ** 2, alpha))
    assert any("KHR_materials_anisotropy" in d.message for d in scene.diagnostics if d.code == "approximated")


def test_iridescence_and_dispersion_are_reported_dropped(tmp_path):
    g = _quad_with(tmp_path, {"name": "soap", "extensions": {
        "KHR_materials_iridescence": {"iridescenceFactor": 1.0, "iridescenceIor": 1.33},
        "KHR_materials_dispersion": {"dispersion": 0.4},
        "KHR_materials_transmission": {"transmissionFactor": 1.0}}})
    scene = api.read(g.write(tmp_path / "i.glb"))
    dropped = " ".join(d.message for d in scene.diagnostics if d.code == "dropped")
    assert "KHR_materials_iridescence" in dropped and "thin film" in dropped
    assert "KHR_materials_dispersion" in dropped and "Abbe number 50" in dropped
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "unsupported")]


def test_diffuse_transmission_is_burleys_thin_diff_trans(tmp_path):
    """Burley's thin principled transmits diff_trans / 2 of the diffuse light
    (pbrt-v3 disney.cpp dt = diffTrans / 2); glTF transmits the factor."""
    g = _quad_with(tmp_path, {"name": "leaf", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.6, 0.1, 1]},
                              "extensions": {"KHR_materials_diffuse_transmission": {
                                  "diffuseTransmissionFactor": 0.3,
                                  "diffuseTransmissionColorFactor": [0.2, 0.6, 0.1]}}})
    scene = api.read(g.write(tmp_path / "d.glb"))
    p = scene.materials["leaf"]
    assert p.diff_trans / 2 == pytest.approx(0.3) and p.thin
    assert not [d for d in scene.diagnostics if "diffuseTransmissionColorFactor" in d.message]
    g.doc["materials"][0]["extensions"]["KHR_materials_diffuse_transmission"][
        "diffuseTransmissionColorFactor"] = [1, 0, 0]
    scene = api.read(g.write(tmp_path / "d2.glb"))
    assert any("diffuseTransmissionColorFactor" in d.message for d in scene.diagnostics if d.code == "approximated")


def test_variants_read_the_default_material(tmp_path):
    g = _quad_with(tmp_path, {"name": "plain"}, extra_ext=["KHR_materials_variants"])
    g.doc["materials"].append({"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.8, 0.2, 1]}})
    g.doc["extensions"] = {"KHR_materials_variants": {"variants": [{"name": "midnight"}, {"name": "golden"}]}}
    g.doc["meshes"][0]["primitives"][0]["extensions"] = {
        "KHR_materials_variants": {"mappings": [{"material": 1, "variants": [1]}]}}
    scene = api.read(g.write(tmp_path / "v.glb"))
    assert scene.shapes[0].material == "plain" and "gold" not in scene.materials
    assert any("midnight" in d.message and "golden" in d.message for d in scene.diagnostics if d.code == "dropped")
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "unsupported")]


def test_a_ktx2_image_named_as_the_plain_source_is_a_located_error(tmp_path):
    g = _textured_quad(tmp_path, {"source": 0}, [])
    g.doc["images"] = [{"bufferView": g.view(b"\xabKTX 20\xbb\r\n\x1a\n" + b"\0" * 64), "mimeType": "image/ktx2"}]
    with pytest.raises(SceneError, match=r"images\[0\] is a KTX2") as e:
        api.read(g.write(tmp_path / "k.glb"))
    assert e.value.loc is not None and e.value.loc.line >= 1


def test_diffuse_transmission_lets_through_the_gltf_share_in_rs_pbrt(tmp_path):
    """A grey quad lit from behind by 1 W/m^2 (683 lx, read as lx / 683):
    glTF's diffuse BTDF sends factor * colour / pi of it to the camera in
    front (KHR_materials_diffuse_transmission README), which pbrt-v3's thin
    disney must show once diff_trans is mapped (the reflection lobes see no
    light on that side)."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    grey = 0.8
    means = {}
    for factor in (0.25, 0.5):
        g = _quad_with(tmp_path, {"name": "leaf", "pbrMetallicRoughness": {
            "baseColorFactor": [grey, grey, grey, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_diffuse_transmission": {
                "diffuseTransmissionFactor": factor, "diffuseTransmissionColorFactor": [grey] * 3}}},
            extra_ext=["KHR_lights_punctual"])
        g.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 683.0}]}}
        # the light's -z turned to +z: it shines through the quad toward the camera
        g.node(rotation=[0, 1, 0, 0], translation=[0, 0, -2], extensions={"KHR_lights_punctual": {"light": 0}})
        g.doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.3, "aspectRatio": 1.0, "znear": 0.1}}]
        g.node(camera=0, translation=[0, 0, 3])  # the quad fills the view
        scene = api.read(g.write(tmp_path / f"dt-{factor}.glb"))
        scene.options.film.width = scene.options.film.height = 8
        out = api.write(scene, tmp_path / f"rs-{factor}", "pbrt-v3", renderer="rs_pbrt")
        means[factor] = float(render_rs_pbrt(Path(out.main_file), tmp_path / f"rs-{factor}").mean())
    for factor, mean in means.items():
        assert mean == pytest.approx(factor * grey / math.pi, rel=0.03), factor

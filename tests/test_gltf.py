"""glTF 2.0 import: samples written here (external .bin, data URI, .glb), rendered with real renderers."""

from __future__ import annotations

import base64
import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sceneport import api
from sceneport.diagnostics import SceneError

# ---------------------------------------------------------------- sample writer

RED, GREEN, BLUE = (0.8, 0.05, 0.05), (0.05, 0.8, 0.05), (0.05, 0.05, 0.8)
# (x0, x1, y0, y1) of each quad: red lower left, green lower right, blue along the top
QUADS = ((-1.0, -0.02, -1.0, 0.5), (0.02, 1.0, -1.0, 0.5), (-1.0, 1.0, 0.55, 1.0))


def _quad(x0: float, x1: float, y0: float = -1.0, y1: float = 1.0):
    """A quad in z = 0 facing +z (counter-clockwise seen from +z)."""
    pos = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # glTF: v = 0 is the image top
    nrm = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    return pos, nrm, uv, idx


def sample_gltf(*, camera: bool = True, light: bool = False, node_matrix: bool = False,
                yfov: float = math.radians(50.0), aspect: float = 1.0, parent_offset=(0.0, 0.0, 0.0)):
    """A red quad left of x = 0, a green one right of it, a blue strip above both, seen from +z.

    Returns (gltf dict, binary buffer). The quads are two primitives of one
    mesh, each with its own material; the mesh node is a child of a node
    translated by `parent_offset` (with the child translated back), so the
    hierarchy must compose for the image to be centred."""
    blobs, views, accessors = bytearray(), [], []

    def add(arr, target, ctype, atype):
        while len(blobs) % 4:
            blobs.append(0)
        views.append({"buffer": 0, "byteOffset": len(blobs), "byteLength": arr.nbytes, "target": target})
        blobs.extend(arr.tobytes())
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": int(arr.shape[0]), "type": atype}
        if atype == "VEC3" and ctype == 5126:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    prims = []
    for k, (x0, x1, y0, y1) in enumerate(QUADS):
        pos, nrm, uv, idx = _quad(x0, x1, y0, y1)
        prims.append({"attributes": {"POSITION": add(pos, 34962, 5126, "VEC3"),
                                     "NORMAL": add(nrm, 34962, 5126, "VEC3"),
                                     "TEXCOORD_0": add(uv, 34962, 5126, "VEC2")},
                      "indices": add(idx, 34963, 5123, "SCALAR"), "material": k})
    off = list(parent_offset)
    child = {"mesh": 0, "name": "quads"}
    if node_matrix:  # column-major translation by -offset
        child["matrix"] = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -off[0], -off[1], -off[2], 1]
    else:
        child["translation"] = [-v for v in off]
    nodes = [{"name": "root", "translation": off, "children": [1]}, child]
    doc = {
        "asset": {"version": "2.0", "generator": "sceneport tests"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "meshes": [{"primitives": prims}],
        "materials": [{"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [*RED, 1.0],
                                                               "metallicFactor": 0.0, "roughnessFactor": 1.0}},
                      {"name": "Green", "pbrMetallicRoughness": {"baseColorFactor": [*GREEN, 1.0],
                                                                 "metallicFactor": 0.0, "roughnessFactor": 1.0}},
                      {"name": "Blue", "pbrMetallicRoughness": {"baseColorFactor": [*BLUE, 1.0],
                                                                "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": len(blobs)}],
    }
    if camera:
        # on +z looking down its own -z; the quads' half height 1 fills 80%
        # of the half image height
        dist = 1.25 / math.tan(yfov / 2)
        doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": yfov, "aspectRatio": aspect,
                                                                  "znear": 0.01}}]
        nodes.append({"name": "cam", "camera": 0, "translation": [0, 0, dist]})
        doc["scenes"][0]["nodes"].append(2)
    if light:
        doc["extensionsUsed"] = ["KHR_lights_punctual"]
        doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 4.0}]}}
        nodes.append({"name": "lamp", "translation": [0, 0, 2],
                      "extensions": {"KHR_lights_punctual": {"light": 0}}})
        doc["scenes"][0]["nodes"].append(len(nodes) - 1)
    return doc, bytes(blobs)


def write_gltf(folder: Path, doc: dict, blob: bytes, how: str = "external") -> Path:
    """Write the sample as .gltf + .bin ("external"), .gltf with a data URI
    ("datauri") or one .glb ("glb")."""
    folder.mkdir(parents=True, exist_ok=True)
    doc = json.loads(json.dumps(doc))
    if how == "external":
        (folder / "quads.bin").write_bytes(blob)
        doc["buffers"][0]["uri"] = "quads.bin"
        path = folder / "quads.gltf"
        path.write_text(json.dumps(doc, indent=1))
    elif how == "datauri":
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
        path = folder / "quads.gltf"
        path.write_text(json.dumps(doc, indent=1))
    else:
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        bin_ = blob + b"\0" * (-len(blob) % 4)
        body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bin_), 0x004E4942) + bin_
        path = folder / "quads.glb"
        path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
    return path


# ---------------------------------------------------------------- reading


def _read(tmp_path, how="external", **kw):
    doc, blob = sample_gltf(**kw)
    return api.read(write_gltf(tmp_path / how, doc, blob, how))


def test_external_datauri_and_glb_read_alike(tmp_path):
    from modeldiff import diff
    a, b, c = (_read(tmp_path, how, parent_offset=(1.0, 2.0, 3.0)) for how in ("external", "datauri", "glb"))
    assert diff(a, b) == [] and diff(a, c) == []
    assert [s.material for s in a.shapes] == ["Red", "Green", "Blue"]  # per-primitive materials


def test_matrix_and_trs_nodes_agree(tmp_path):
    from modeldiff import diff
    trs = _read(tmp_path / "trs", parent_offset=(0.5, -1.0, 2.0))
    mat = _read(tmp_path / "mat", parent_offset=(0.5, -1.0, 2.0), node_matrix=True)
    assert diff(trs, mat) == []
    # the child undoes its parent's offset: the quads sit at the origin
    red = trs.shapes[0]
    world = red.transform @ np.append(red.mesh.positions[0], 1.0)
    assert np.allclose(world[:3], [-1, -1, 0])


def test_camera_uvs_materials_and_defaults(tmp_path):
    scene = _read(tmp_path, yfov=math.radians(40.0), aspect=1.5)
    c = scene.options.camera
    assert c.fov_axis == "y" and math.isclose(c.fov, 40.0)
    assert np.allclose(c.transform[:3, 2], [0, 0, -1])  # canonical forward = glTF -z
    assert np.allclose(c.transform[:3, 0], [1, 0, 0]) and np.allclose(c.transform[:3, 1], [0, 1, 0])
    assert (scene.options.film.width, scene.options.film.height) == (640, 427)
    # glTF uv (0, 1) is the bottom-left corner: canonical (0, 0)
    assert np.allclose(scene.shapes[0].mesh.uvs[0], [0, 0])
    red = scene.materials["Red"]
    assert red.base_color.as_tuple() == pytest.approx(RED) and red.metallic == 0 and red.roughness == 1
    assert scene.diagnostics.by_code("unused-parameter") == []
    msgs = [d.message for d in scene.diagnostics.by_code("approximated")]
    assert any("no light" in m for m in msgs)
    no_cam = _read(tmp_path / "nocam", camera=False)
    assert any("no camera" in d.message for d in no_cam.diagnostics)
    # the default camera frames the quads from +z
    cam = no_cam.options.camera
    assert cam.transform[2, 3] > 1 and np.allclose(cam.transform[:3, 2], [0, 0, -1])


def test_extensions_lights_and_emission(tmp_path):
    doc, blob = sample_gltf(light=True)
    red = doc["materials"][0]
    red["emissiveFactor"] = [1.0, 0.5, 0.25]
    red["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0},
                         "KHR_materials_ior": {"ior": 1.33},
                         "KHR_materials_transmission": {"transmissionFactor": 0.75}}
    doc["extensions"]["KHR_lights_punctual"]["lights"] += [
        {"type": "spot", "intensity": 2.0, "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}},
        {"type": "directional", "intensity": 3.0 * 683, "color": [1.0, 0.9, 0.8]}]
    # the spot and the sun hang from a node turned a quarter about +x: its -z points to world +y
    q = math.sin(math.pi / 4)
    doc["nodes"].append({"rotation": [q, 0, 0, q], "extensions": {"KHR_lights_punctual": {"light": 1}}})
    doc["nodes"].append({"rotation": [q, 0, 0, q], "extensions": {"KHR_lights_punctual": {"light": 2}}})
    doc["scenes"][0]["nodes"] += [len(doc["nodes"]) - 2, len(doc["nodes"]) - 1]
    scene = api.read(write_gltf(tmp_path, doc, blob))
    shape = scene.shapes[0]
    assert shape.emission.radiance.as_tuple() == pytest.approx((4.0, 2.0, 1.0))
    m = scene.materials["Red"]
    assert m.eta == 1.33 and m.spec_trans == 0.75
    point, spot, sun = scene.lights
    # Blender's exporter writes lux = W/m^2 * 683 and candela = W/sr * 683
    # (io_scene_gltf2 exp/lights.py, "Standard" mode): back to W/sr, W/m^2
    assert point.intensity.as_tuple() == pytest.approx((4 / 683,) * 3) \
        and np.allclose(point.transform[:3, 3], [0, 0, 2])
    assert math.isclose(spot.cone_angle, math.degrees(0.5)) and math.isclose(spot.cone_delta, math.degrees(0.4))
    # canonical spot and distant lights point down light-space +z
    assert np.allclose(spot.transform[:3, :3] @ [0, 0, 1], [0, 1, 0], atol=1e-12)
    assert np.allclose(sun.transform[:3, :3] @ [0, 0, 1], [0, 1, 0], atol=1e-12)
    assert sun.irradiance.as_tuple() == pytest.approx((3.0, 2.7, 2.4))
    assert not any("no light" in d.message for d in scene.diagnostics)


def _append(blob: bytes, doc: dict, arr: np.ndarray) -> tuple[bytes, int]:
    """`arr` appended to the buffer as a new buffer view; (blob, view index)."""
    pad = b"\0" * (-len(blob) % 4)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob) + len(pad), "byteLength": arr.nbytes})
    blob = blob + pad + arr.tobytes()
    doc["buffers"][0]["byteLength"] = len(blob)
    return blob, len(doc["bufferViews"]) - 1


def test_sparse_accessors_replace_their_elements(tmp_path):
    doc, blob = sample_gltf()
    # the red quad's corner 2 moves to (-0.5, 0.75, 0.25) through a sparse
    # substitution on its POSITION accessor (spec 3.6.2.3)
    blob, iview = _append(blob, doc, np.array([2], np.uint16))
    blob, vview = _append(blob, doc, np.array([[-0.5, 0.75, 0.25]], np.float32))
    position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    doc["accessors"][position]["sparse"] = {"count": 1, "indices": {"bufferView": iview, "componentType": 5123},
                                            "values": {"bufferView": vview}}
    # and a sparse accessor without a bufferView (zeros elsewhere) as the green quad's normals
    blob, nview = _append(blob, doc, np.array([[0, 0, 1]] * 4, np.float32))
    blob, niview = _append(blob, doc, np.array([0, 1, 2, 3], np.uint8))
    doc["accessors"].append({"componentType": 5126, "count": 4, "type": "VEC3",
                             "sparse": {"count": 4, "indices": {"bufferView": niview, "componentType": 5121},
                                        "values": {"bufferView": nview}}})
    doc["meshes"][0]["primitives"][1]["attributes"]["NORMAL"] = len(doc["accessors"]) - 1
    scene = api.read(write_gltf(tmp_path, doc, blob))
    red, green = scene.shapes[0].mesh, scene.shapes[1].mesh
    x0, x1, y0, y1 = QUADS[0]
    assert np.allclose(red.positions, [[x0, y0, 0], [x1, y0, 0], [-0.5, 0.75, 0.25], [x0, y1, 0]])
    assert np.allclose(green.normals, [[0, 0, 1]] * 4)
    assert not [d for d in scene.diagnostics if "sparse" in d.message]


def test_sparse_index_out_of_range_is_located(tmp_path):
    doc, blob = sample_gltf()
    blob, iview = _append(blob, doc, np.array([9], np.uint16))
    blob, vview = _append(blob, doc, np.array([[0, 0, 0]], np.float32))
    doc["accessors"][0]["sparse"] = {"count": 1, "indices": {"bufferView": iview, "componentType": 5123},
                                     "values": {"bufferView": vview}}
    path = write_gltf(tmp_path, doc, blob)
    with pytest.raises(SceneError, match=r"accessors\[0\]\.sparse: index 9 out of range for 4 elements") as e:
        api.read(path)
    line = next(n for n, t in enumerate(path.read_text().splitlines(), 1) if '"indices": {' in t)
    assert e.value.loc.line == line


def test_animations_reported_and_a_skin_without_joints_is_shown_unskinned(tmp_path):
    """Animations are not played (the rest pose is read, as three.js shows a
    file that is not playing); a skin whose primitives have no JOINTS_0 /
    WEIGHTS_0 (invalid, read leniently) leaves them where their node puts
    them; every such note is located."""
    doc, blob = sample_gltf()
    doc["nodes"][1]["skin"] = 0
    doc["nodes"][1]["weights"] = [0.5]
    doc["skins"] = [{"joints": [0]}]
    doc["animations"] = [{"channels": [], "samplers": []}]
    doc["meshes"][0]["primitives"][0]["targets"] = [{"POSITION": 0}]
    scene = api.read(write_gltf(tmp_path, doc, blob))
    messages = [d.message for d in scene.diagnostics]
    assert any(m.startswith("animations dropped (1): the scene is shown at its rest pose") for m in messages), messages
    unskinned = [m for m in messages if "has a skin but the primitive no JOINTS_0/WEIGHTS_0" in m]
    assert len(unskinned) == 3, messages
    assert all(d.loc is not None and d.loc.line > 0 for d in scene.diagnostics if d.code == "dropped")
    assert len(scene.shapes) == 3  # the geometry is kept


# ---------------------------------------------------------------- errors


def run_cli(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "sceneport", *map(str, args)], cwd=cwd,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


def test_missing_buffer_file_is_one_located_error(tmp_path):
    doc, blob = sample_gltf()
    path = write_gltf(tmp_path, doc, blob)
    (tmp_path / "quads.bin").unlink()
    code, out, err = run_cli("convert", path.name, "-t", "pbrt-v3", "-o", "out", cwd=tmp_path)
    assert code == 1 and "Traceback" not in err and not (tmp_path / "out").exists()
    line, col = next((n, t.index('"quads.bin"') + 1) for n, t in enumerate(path.read_text().splitlines(), 1)
                     if '"uri"' in t)
    assert err.strip() == f"quads.gltf:{line}:{col}: error: file not found: 'quads.bin'"


def test_accessor_past_its_view_is_an_error(tmp_path):
    doc, blob = sample_gltf()
    doc["accessors"][0]["count"] = 1000
    with pytest.raises(SceneError, match=r"accessors\[0\]: 1000 elements do not fit in their buffer view") as e:
        api.read(write_gltf(tmp_path, doc, blob))
    assert e.value.loc.line > 0


def test_malformed_json_is_located(tmp_path):
    (tmp_path / "bad.gltf").write_text('{"asset": {"version": "2.0"},\n "nodes": [}\n')
    with pytest.raises(SceneError) as e:
        api.read(tmp_path / "bad.gltf")
    assert str(e.value).endswith("bad.gltf:2:12: error: invalid JSON: unexpected character '}', expected a value")


# ---------------------------------------------------------------- renders

W, ASPECT = 36, 1.5  # 36 x 24 pixels


def _regions(img):
    """Mean colour of the image regions the sample's quads cover (see sample_gltf:
    the quads span 80% of the half height; the half width at the quads is 1.25 * ASPECT)."""
    return {"red": img[10:20, 10:17].mean((0, 1)), "green": img[10:20, 20:27].mean((0, 1)),
            "blue": img[3:6, 10:27].mean((0, 1)), "background": np.concatenate(
                [img[:2].reshape(-1, 3), img[:, :6].reshape(-1, 3), img[-2:].reshape(-1, 3)]).mean(0)}


def _assert_layout(img):
    r = _regions(img)
    for name, ch in (("red", 0), ("green", 1), ("blue", 2)):
        c = r[name]
        others = [c[i] for i in range(3) if i != ch]
        assert c[ch] > 3 * max(others), (name, c)
    assert r["background"].min() > 0.8, r["background"]  # the white environment around them


def test_sample_renders_with_rs_pbrt(tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt, shrink_pbrt_scene
    require_rs_pbrt()
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    conv = api.convert(write_gltf(tmp_path / "in", doc, blob, "glb"), tmp_path / "conv", "pbrt-v3")
    img = render_rs_pbrt(shrink_pbrt_scene(tmp_path / "conv", Path(conv.main_file).name, tmp_path / "r", W, 16),
                         tmp_path / "r" / "run")
    assert img.shape == (24, 36, 3)
    _assert_layout(img)


def test_sample_renders_with_mitsuba3(tmp_path):
    mi = pytest.importorskip("mitsuba")
    from sceneport.formats import get_format
    if get_format("mitsuba-3").write is None:
        pytest.skip("the Mitsuba 3 writer is not there yet")
    mi.set_variant("scalar_rgb")
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    scene = api.read(write_gltf(tmp_path / "in", doc, blob, "glb"))
    scene.options.film.width, scene.options.film.height = W, 24
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    img = np.array(mi.render(mi.load_file(out.main_file), spp=16))[..., :3]
    assert img.shape == (24, 36, 3)
    _assert_layout(np.clip(img, 0, 1))


_LUXCORE_RENDER = """
import sys, time
import numpy as np, pyluxcore
cfg, out, w, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
pyluxcore.Init()
props = pyluxcore.Properties(cfg)
# a fixed linear pipeline and a box filter (FORMAT-FACTS: LuxCore's defaults tone-map and blur)
props.Set(pyluxcore.Property("film.imagepipelines.0.0.type", "TONEMAP_LINEAR"))
props.Set(pyluxcore.Property("film.imagepipelines.0.0.scale", 1.0))
props.Set(pyluxcore.Property("film.filter.type", "BOX"))
props.Set(pyluxcore.Property("film.filter.width", 0.5))
props.Set(pyluxcore.Property("batch.haltspp", 16))
props.Set(pyluxcore.Property("renderengine.type", "PATHCPU"))
session = pyluxcore.RenderSession(pyluxcore.RenderConfig(props))
session.Start()
while not session.HasDone():
    time.sleep(0.05)
    session.UpdateStats()
session.Stop()
a = np.zeros(w * h * 3, np.float32)
session.GetFilm().GetOutputFloat(pyluxcore.FilmOutputType.RGB_IMAGEPIPELINE, a)
np.save(out, a.reshape(h, w, 3)[::-1])  # GetOutputFloat rows are bottom-up
"""


def test_sample_renders_with_luxcore(tmp_path):
    """The render harness was checked by hand on a hand-written .cfg/.scn. pyluxcore
    runs in a subprocess: with a Python log callback it aborts the interpreter at exit
    (and its tbbmalloc_proxy aborts a process that uses numpy first: never import it here)."""
    from sceneport.verify import luxcore_process
    why = luxcore_process.unavailable()
    if why:
        pytest.skip(why)
    from sceneport.formats import FORMATS, _load
    _load()
    if "luxcore" not in FORMATS or FORMATS["luxcore"].write is None:
        pytest.skip("the LuxCore writer is not there yet")
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    scene = api.read(write_gltf(tmp_path / "in", doc, blob, "glb"))
    scene.options.film.width, scene.options.film.height = W, 24
    out = api.write(scene, tmp_path / "lux", "luxcore")
    npy = tmp_path / "img.npy"
    p = subprocess.run([sys.executable, "-c", _LUXCORE_RENDER, Path(out.main_file).name, str(npy), str(W), "24"],
                       cwd=Path(out.main_file).parent, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and npy.exists(), p.stderr[-2000:]
    _assert_layout(np.clip(np.load(npy), 0, 1))


# ---------------------------------------------------------------- real files


def _installed_gltf_files():
    import site
    found = []
    for root in site.getsitepackages():
        for ext in ("*.gltf", "*.glb"):
            found += sorted(Path(root).rglob(ext))
    return found[:20]


@pytest.mark.parametrize("path", _installed_gltf_files() or [pytest.param(None, marks=pytest.mark.skip(
    reason="no .gltf/.glb files in the installed Python packages"))])
def test_real_gltf_files_from_installed_packages_read(path):
    scene = api.read(path)
    assert list(scene.all_shapes()) or scene.diagnostics.by_code("dropped")


def test_texture_orientation_renders_upright_with_rs_pbrt(tmp_path):
    """An image whose top half is red and bottom half green, on a quad whose glTF uv (0, 0)
    is its top-left corner (glTF: uv (0, 0) is the image's top-left): red must be on top."""
    from PIL import Image
    from renderers import render_rs_pbrt, require_rs_pbrt, shrink_pbrt_scene
    require_rs_pbrt()
    img = np.zeros((8, 8, 3), np.uint8)
    img[:4] = (200, 10, 10)
    img[4:] = (10, 200, 10)
    (tmp_path / "in").mkdir()
    Image.fromarray(img).save(tmp_path / "in" / "halves.png")
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    doc["images"] = [{"uri": "halves.png"}]
    doc["samplers"] = [{"magFilter": 9728, "wrapS": 33071, "wrapT": 33071}]
    doc["textures"] = [{"source": 0, "sampler": 0}]
    # one quad covering [-1, 1]^2, textured
    doc["meshes"][0]["primitives"] = doc["meshes"][0]["primitives"][:1]
    doc["materials"] = [{"name": "Tex", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                                 "metallicFactor": 0.0}}]
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    off = doc["bufferViews"][doc["accessors"][0]["bufferView"]]["byteOffset"]
    blob = blob[:off] + pos.tobytes() + blob[off + pos.nbytes:]
    path = write_gltf(tmp_path / "in", doc, blob)
    scene = api.read(path)
    tex = scene.textures[scene.materials["Tex"].base_color.name]
    assert tex.filename == "halves.png" and tex.encoding == "srgb" and tex.wrap == "clamp" and tex.filter == "point"
    conv = api.convert(path, tmp_path / "conv", "pbrt-v3")
    out = render_rs_pbrt(shrink_pbrt_scene(tmp_path / "conv", Path(conv.main_file).name, tmp_path / "r", W, 16),
                         tmp_path / "r" / "run")
    top, bottom = out[4:10, 12:24].mean((0, 1)), out[14:20, 12:24].mean((0, 1))
    assert top[0] > 3 * top[1] and bottom[1] > 3 * bottom[0], (top, bottom)


def _textured_sample(tmp_path, material: dict):
    """One quad covering [-1, 1]^2 with `material` and a 2x2 image 'mr.png'."""
    from PIL import Image
    (tmp_path / "in").mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((2, 2, 4), (10, 128, 250, 100), np.uint8)).save(tmp_path / "in" / "mr.png")
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    doc["images"] = [{"uri": "mr.png"}]
    doc["textures"] = [{"source": 0}]
    doc["meshes"][0]["primitives"] = doc["meshes"][0]["primitives"][:1]
    doc["materials"] = [material]
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    off = doc["bufferViews"][doc["accessors"][0]["bufferView"]]["byteOffset"]
    blob = blob[:off] + pos.tobytes() + blob[off + pos.nbytes:]
    return write_gltf(tmp_path / "in", doc, blob)


def test_metallic_roughness_texture_channels_and_factors(tmp_path):
    path = _textured_sample(tmp_path, {"name": "MR", "pbrMetallicRoughness": {
        "metallicRoughnessTexture": {"index": 0}, "metallicFactor": 0.5, "roughnessFactor": 1.0}})
    scene = api.read(path)
    m = scene.materials["MR"]
    rough = scene.textures[m.roughness.name]
    assert (rough.channel, rough.kind, rough.encoding, rough.filename) == ("green", "float", "linear", "mr.png")
    metal = scene.textures[m.metallic.name]  # B times metallicFactor
    assert metal.scale == 0.5 and scene.textures[metal.tex.name].channel == "blue"
    assert not [d for d in scene.diagnostics if "metallicRoughness" in d.message]


def test_texture_transform_becomes_the_canonical_uv_transform(tmp_path):
    tt = {"offset": [0.25, 0.5], "scale": [2.0, 3.0], "rotation": 0.3}
    # MASK reads the same textureInfo again for its alpha channel: one note only
    path = _textured_sample(tmp_path, {"name": "T", "alphaMode": "MASK", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": tt}}}})
    scene = api.read(path)
    assert scene.textures[scene.shapes[0].alpha.name].mapping == scene.textures[
        scene.materials["T"].base_color.name].mapping
    tex = scene.textures[scene.materials["T"].base_color.name]
    mp = tex.mapping
    # glTF uv' = s * uv + o with v down from the top; canonical v = 1 - v_glTF
    for u, v in ((0.0, 0.0), (0.3, 0.7), (1.0, 1.0)):
        gu, gv = 2.0 * u + 0.25, 3.0 * (1 - v) + 0.5
        assert (mp.su * u + mp.du, mp.sv * v + mp.dv) == pytest.approx((gu, 1 - gv))
    rotation = [d for d in scene.diagnostics if "rotation" in d.message]
    assert len(rotation) == 1 and rotation[0].code == "approximated" and rotation[0].loc.line > 0


def test_texture_offset_renders_shifted_with_rs_pbrt(tmp_path):
    """An image red on top, green below, repeated, shifted by half its height with
    KHR_texture_transform: green must now be on top."""
    from PIL import Image
    from renderers import render_rs_pbrt, require_rs_pbrt, shrink_pbrt_scene
    require_rs_pbrt()
    path = _textured_sample(tmp_path, {"name": "T", "pbrMetallicRoughness": {
        "metallicFactor": 0.0,
        "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"offset": [0.0, 0.5]}}}}})
    img = np.zeros((8, 8, 3), np.uint8)
    img[:4], img[4:] = (200, 10, 10), (10, 200, 10)
    Image.fromarray(img).save(path.parent / "mr.png")
    path.write_text(path.read_text().replace('"source": 0}', '"source": 0, "sampler": 0}').replace(
        '"images"', '"samplers": [{"magFilter": 9728}], "images"'))
    conv = api.convert(path, tmp_path / "conv", "pbrt-v3")
    out = render_rs_pbrt(shrink_pbrt_scene(tmp_path / "conv", Path(conv.main_file).name, tmp_path / "r", W, 16),
                         tmp_path / "r" / "run")
    top, bottom = out[4:10, 12:24].mean((0, 1)), out[14:20, 12:24].mean((0, 1))
    assert top[1] > 3 * top[0] and bottom[0] > 3 * bottom[1], (top, bottom)


def test_alpha_modes(tmp_path):
    def read(material):
        folder = tmp_path / str(len(list(tmp_path.iterdir())))
        return api.read(_textured_sample(folder, material))

    base = {"baseColorFactor": [1, 1, 1, 0.4]}
    assert read({"name": "A", "pbrMetallicRoughness": base}).shapes[0].alpha is None  # OPAQUE ignores alpha
    assert read({"name": "A", "pbrMetallicRoughness": base, "alphaMode": "MASK"}).shapes[0].alpha == 0.0
    assert read({"name": "A", "pbrMetallicRoughness": base, "alphaMode": "MASK",
                 "alphaCutoff": 0.3}).shapes[0].alpha is None  # 0.4 >= 0.3: kept whole
    blend = read({"name": "A", "pbrMetallicRoughness": base, "alphaMode": "BLEND"})
    assert blend.shapes[0].alpha == 0.4
    assert [d.code for d in blend.diagnostics if "BLEND" in d.message] == ["approximated"]
    textured = read({"name": "A", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                     "alphaMode": "MASK"})
    alpha = textured.textures[textured.shapes[0].alpha.name]
    assert (alpha.channel, alpha.kind, alpha.filename) == ("alpha", "float", "mr.png")
    assert [d.code for d in textured.diagnostics if "alphaMode MASK" in d.message] == ["approximated"]
    with pytest.raises(SceneError, match="alphaMode 'CLIP': expected OPAQUE, MASK or BLEND"):
        read({"name": "A", "alphaMode": "CLIP"})


def test_mask_cut_out_renders_with_rs_pbrt(tmp_path):
    """The blue strip's material is MASK with alpha under the cutoff: the strip
    disappears and the white background light shows through."""
    from renderers import render_rs_pbrt, require_rs_pbrt, shrink_pbrt_scene
    require_rs_pbrt()
    doc, blob = sample_gltf(yfov=math.radians(40.0), aspect=ASPECT)
    doc["materials"][2]["alphaMode"] = "MASK"
    doc["materials"][2]["pbrMetallicRoughness"]["baseColorFactor"][3] = 0.2
    conv = api.convert(write_gltf(tmp_path / "in", doc, blob), tmp_path / "conv", "pbrt-v3")
    out = render_rs_pbrt(shrink_pbrt_scene(tmp_path / "conv", Path(conv.main_file).name, tmp_path / "r", W, 16),
                         tmp_path / "r" / "run")
    strip = out[2:5, 8:28].mean((0, 1))
    assert strip.min() > 0.8 and abs(strip[0] - strip[2]) < 0.1, strip  # white, not blue


def test_embedded_glb_image_is_extracted_and_copied_on_write(tmp_path):
    import io
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.full((2, 2, 3), 200, np.uint8)).save(buf, "PNG")
    png = buf.getvalue()
    doc, blob = sample_gltf()
    pad = b"\0" * (-len(blob) % 4)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob) + len(pad), "byteLength": len(png)})
    blob = blob + pad + png
    doc["buffers"][0]["byteLength"] = len(blob)
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1, "mimeType": "image/png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    scene = api.read(write_gltf(tmp_path / "in", doc, blob, "glb"))
    base = scene.materials["Red"].base_color
    tex = scene.textures[scene.textures[base.name].tex.name]  # baseColorFactor times the texture
    assert Path(tex.filename).read_bytes() == png
    assert scene.textures[base.name].scale.as_tuple() == pytest.approx(RED)
    out = api.write(scene, tmp_path / "out", "pbrt-v3")
    assert any(Path(f).suffix == ".png" and Path(f).read_bytes() == png for f in out.files)

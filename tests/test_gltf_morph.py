"""glTF morph targets at their default weights (glTF 2.0 spec 3.7.2.2):
node.weights over mesh.weights, POSITION/NORMAL/TANGENT displacements,
sparse and quantized target accessors; and the posed mesh rendered by
Mitsuba 3 where the spec puts it. Every file is written here; the
expected positions are computed here from the file's own numbers."""

from __future__ import annotations

import numpy as np
import pytest

from sceneport import api
from sceneport.diagnostics import SceneError
from test_gltf_extensions import Glb

QUAD = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32)
QUAD_TRIS = np.array([0, 1, 2, 0, 2, 3], np.uint16)
STRETCH = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 0]], np.float32)  # right edge +1 in x
LIFT = np.tile(np.array([0, 0.5, 0], np.float32), (4, 1))                       # everything +0.5 in y


def morph_quad(mesh_weights=None, node_weights=None, targets=(STRETCH, LIFT)) -> tuple[Glb, dict]:
    g = Glb()
    prim = {"attributes": {"POSITION": g.accessor(QUAD, 5126, "VEC3")},
            "indices": g.accessor(QUAD_TRIS, 5123, "SCALAR"),
            "targets": [{"POSITION": g.accessor(t, 5126, "VEC3")} for t in targets]}
    mesh = {"primitives": [prim]}
    if mesh_weights is not None:
        mesh["weights"] = mesh_weights
    g.doc["meshes"].append(mesh)
    node = {"mesh": 0}
    if node_weights is not None:
        node["weights"] = node_weights
    g.node(**node)
    return g, prim


def test_node_weights_override_mesh_weights(tmp_path):
    g, _ = morph_quad(mesh_weights=[1.0, 0.0])
    (shape,) = api.read(g.write(tmp_path / "mesh.glb")).shapes
    assert np.allclose(shape.mesh.positions, QUAD + STRETCH)
    g, _ = morph_quad(mesh_weights=[1.0, 0.0], node_weights=[0.5, 1.0])
    scene = api.read(g.write(tmp_path / "node.glb"))
    assert np.allclose(scene.shapes[0].mesh.positions, QUAD + 0.5 * STRETCH + LIFT)
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "dropped", "unsupported")]
    # no weights at all: every weight is 0, the base mesh
    g, _ = morph_quad()
    assert np.allclose(api.read(g.write(tmp_path / "none.glb")).shapes[0].mesh.positions, QUAD)


def test_morphed_normals_are_renormalised_and_tangents_displaced(tmp_path):
    g, prim = morph_quad(mesh_weights=[1.0, 0.0])
    normal = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    tangent = np.tile(np.array([1, 0, 0, 1], np.float32), (4, 1))
    d_normal = np.tile(np.array([1, 0, 0], np.float32), (4, 1))   # tilts the normal 45 degrees toward +x
    d_tangent = np.tile(np.array([-1, 0, 1], np.float32), (4, 1))  # and the tangent with it
    prim["attributes"]["NORMAL"] = g.accessor(normal, 5126, "VEC3")
    prim["attributes"]["TANGENT"] = g.accessor(tangent, 5126, "VEC4")
    prim["targets"][0]["NORMAL"] = g.accessor(d_normal, 5126, "VEC3")
    prim["targets"][0]["TANGENT"] = g.accessor(d_tangent, 5126, "VEC3")
    mesh = api.read(g.write(tmp_path / "n.glb")).shapes[0].mesh
    s = np.sqrt(0.5)
    assert np.allclose(mesh.normals, [s, 0, s])
    assert np.allclose(mesh.tangents, [0, 0, 1])
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


def test_sparse_and_quantized_targets(tmp_path):
    """A target given only as a sparse accessor (no bufferView: zeros plus
    the listed elements, spec 3.6.2.3), and one of normalized shorts
    (KHR_mesh_quantization: value / 32767)."""
    g, prim = morph_quad(mesh_weights=[1.0, 1.0], targets=())
    moved = np.array([1, 2], np.uint8)                                # vertices 1 and 2
    delta = np.array([[0, 0, 0.25], [0, 0, 0.75]], np.float32)
    sparse = {"count": 2, "indices": {"bufferView": g.view(moved.tobytes()), "componentType": 5121},
              "values": {"bufferView": g.view(delta.tobytes())}}
    quant = np.round(LIFT * 32767).astype(np.int16)
    quant = np.pad(quant, ((0, 0), (0, 1)))  # 4-byte aligned elements, as the extension requires
    qi = g.accessor(quant, 5122, "VEC3", normalized=True)
    g.doc["bufferViews"][g.doc["accessors"][qi]["bufferView"]]["byteStride"] = 8
    prim["targets"] = [{"POSITION": g.accessor(None, 5126, "VEC3", 4, sparse=sparse)}, {"POSITION": qi}]
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    mesh = api.read(g.write(tmp_path / "s.glb")).shapes[0].mesh
    expected = QUAD + LIFT
    expected[1, 2] += 0.25
    expected[2, 2] += 0.75
    assert np.abs(mesh.positions - expected).max() <= 0.5 / 32767 + 1e-7


def test_weight_count_must_match_the_targets(tmp_path):
    g, _ = morph_quad(node_weights=[1.0])
    path = g.write(tmp_path / "bad.glb")
    with pytest.raises(SceneError, match="2 morph targets, 1 weights") as e:
        api.read(path)
    assert e.value.loc is not None and e.value.loc.line >= 1


# ---------------------------------------------------------------- rendering

SIZE = 32


def with_view(g: Glb, eye=(0.0, 0.0, 4.0), yfov=0.9) -> dict:
    """An unlit white material on every primitive (an emitter on black: the
    silhouette is the image) and a camera at `eye` looking down -z."""
    g.doc["materials"] = [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1]},
                           "extensions": {"KHR_materials_unlit": {}}, "doubleSided": True}]
    g.doc["extensionsUsed"] = sorted(set(g.doc.get("extensionsUsed", [])) | {"KHR_materials_unlit"})
    for mesh in g.doc["meshes"]:
        for prim in mesh["primitives"]:
            prim["material"] = 0
    g.doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": yfov, "aspectRatio": 1.0, "znear": 0.1}}]
    g.node(camera=0, translation=list(eye))
    return {"eye": np.array(eye, float), "yfov": yfov}


def expected_mask(world_tris: np.ndarray, view: dict, size: int = SIZE) -> np.ndarray:
    """Pixels whose centre falls in a triangle (world positions, (m, 3, 3))
    projected by the glTF camera: looking down -z, +y up, yfov vertical."""
    f = 1.0 / np.tan(view["yfov"] / 2)
    p = world_tris - view["eye"]
    sx = f * p[..., 0] / -p[..., 2] * size / 2 + size / 2
    sy = -f * p[..., 1] / -p[..., 2] * size / 2 + size / 2
    cy, cx = np.mgrid[0:size, 0:size] + 0.5
    inside = np.zeros((size, size), bool)
    for (x0, x1, x2), (y0, y1, y2) in zip(sx, sy):
        d = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(d) < 1e-12:
            continue
        a = ((x1 - cx) * (y2 - cy) - (x2 - cx) * (y1 - cy)) / d
        b = ((x2 - cx) * (y0 - cy) - (x0 - cx) * (y2 - cy)) / d
        inside |= (a >= 0) & (b >= 0) & (a + b <= 1)
    return inside


def rendered_mask(scene, tmp_path) -> np.ndarray:
    pytest.importorskip("mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    scene.options.film.width = scene.options.film.height = SIZE
    scene.options.sampler.spp = 4
    out = api.write(scene, tmp_path / "mi", "mitsuba-3")
    img = np.asarray(render_mitsuba(out.main_file, None, 4, seed=1).image)[..., :3].mean(axis=2)
    return img > 0.5


def assert_silhouette(lit: np.ndarray, expected: np.ndarray) -> None:
    """Away from the edges (a pixel whose 3x3 neighbours all agree), the
    render is lit exactly where the spec's mesh covers the pixel centres."""
    pad = np.pad(expected, 1, mode="edge")
    n = pad.shape[0] - 2
    shifts = [pad[1 + dy:1 + dy + n, 1 + dx:1 + dx + n] for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    core_in, core_out = np.logical_and.reduce(shifts), ~np.logical_or.reduce(shifts)
    assert core_in.sum() > 10, "the expected mesh is too small to check"
    missing = np.argwhere(core_in & ~lit)
    extra = np.argwhere(core_out & lit)
    assert not len(missing) and not len(extra), f"(y, x) unlit inside: {missing.tolist()}, lit outside: " \
                                                f"{extra.tolist()}"


def test_morphed_quad_renders_where_the_weights_put_it(tmp_path):
    g, _ = morph_quad(mesh_weights=[0.0, 0.0], node_weights=[1.0, 1.0])
    view = with_view(g)
    scene = api.read(g.write(tmp_path / "r.glb"))
    posed = (QUAD + STRETCH + LIFT).astype(float)[QUAD_TRIS.reshape(-1, 3)]
    lit = rendered_mask(scene, tmp_path)
    assert_silhouette(lit, expected_mask(posed, view))
    # and not where the base quad is: its left half's lower strip is left uncovered
    base = expected_mask(QUAD.astype(float)[QUAD_TRIS.reshape(-1, 3)], view)
    assert (base & ~lit).sum() > 10


def test_one_mesh_on_two_nodes_with_their_own_weights(tmp_path):
    g, _ = morph_quad(mesh_weights=[1.0, 0.0])
    g.node(mesh=0, weights=[0.0, 1.0], translation=[3, 0, 0])
    first, second = api.read(g.write(tmp_path / "two.glb")).shapes
    assert np.allclose(first.mesh.positions, QUAD + STRETCH)
    assert np.allclose(second.mesh.positions, QUAD + LIFT) and np.allclose(second.transform[:3, 3], [3, 0, 0])

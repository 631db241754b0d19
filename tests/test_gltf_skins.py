"""glTF skins posed at the nodes' rest transforms (glTF 2.0 spec 3.7.3):
joint matrix = globalTransform(joint) * inverseBindMatrix, the skinned
mesh's own node transform ignored, JOINTS_n/WEIGHTS_n sets with integer
joints and normalized weights, normals by the inverse transpose; and the
bent mesh rendered by Mitsuba 3 where the spec puts it. The expected
positions are computed here with the spec's formulas from the file's own
numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sceneport import api
from sceneport.diagnostics import SceneError
from test_gltf_extensions import Glb
from test_gltf_morph import assert_silhouette, expected_mask, rendered_mask, with_view

# a strip 0.5 wide along +y: rows at y = 0, 1, 2
STRIP = np.array([[x, y, 0] for y in (0.0, 1.0, 2.0) for x in (-0.25, 0.25)], np.float32)
STRIP_TRIS = np.array([0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4], np.uint16)
# bottom row on joint 0, middle row half and half, top row on joint 1
JOINTS = np.array([[0, 1, 0, 0]] * 6, np.uint8)
WEIGHTS = np.array([[1, 0, 0, 0]] * 2 + [[0.5, 0.5, 0, 0]] * 2 + [[0, 1, 0, 0]] * 2, np.float32)
BEND = [0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]  # 90 degrees about +z


def quat(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def trs(t=(0, 0, 0), r=(0, 0, 0, 1), s=(1, 1, 1)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat(r) @ np.diag(s)
    m[:3, 3] = t
    return m


def bent_strip(node_offset=(0.0, 0.0, 0.0), joints=JOINTS, weights=WEIGHTS, wtype=5126, normalized=False):
    """Joint 0 at the origin, joint 1 its child at y = 1, bound straight
    (inverse bind matrices of the straight pose) and rotated 90 degrees at
    rest: the strip bends left about (0, 1). Returns the file and the
    expected world positions (spec 3.7.3.3: sum of w * G(joint) * IBM)."""
    g = Glb()
    attrs = {"POSITION": g.accessor(STRIP, 5126, "VEC3"),
             "JOINTS_0": g.accessor(joints, 5121, "VEC4"),
             "WEIGHTS_0": g.accessor(weights, wtype, "VEC4", **({"normalized": True} if normalized else {}))}
    g.doc["meshes"].append({"primitives": [{"attributes": attrs, "indices": g.accessor(STRIP_TRIS, 5123, "SCALAR")}]})
    g.node(mesh=0, skin=0, translation=list(node_offset))
    root = g.node(children=[len(g.doc["nodes"]) + 1], translation=[0, 0, 0])
    g.doc["nodes"].append({"translation": [0, 1, 0], "rotation": BEND})
    ibm = np.stack([np.linalg.inv(trs()), np.linalg.inv(trs((0, 1, 0)))]).astype(np.float32)
    g.doc["skins"] = [{"joints": [root, root + 1], "skeleton": root,
                       "inverseBindMatrices": g.accessor(ibm.transpose(0, 2, 1).reshape(2, 16), 5126, "MAT4")}]
    world = [trs(), trs((0, 1, 0), BEND)]
    mats = [w @ b.astype(float) for w, b in zip(world, ibm)]
    w = np.asarray(weights, float)
    w = w / w.sum(axis=1, keepdims=True)
    expected = np.array([sum(w[v, k] * (mats[joints[v, k]] @ np.append(STRIP[v], 1.0))[:3] for k in range(4)
                             if w[v, k] > 0) for v in range(len(STRIP))]) if joints.max() < 2 else None
    return g, expected


def test_skin_poses_the_mesh_at_the_joints_rest_transforms(tmp_path):
    g, expected = bent_strip()
    scene = api.read(g.write(tmp_path / "skin.glb"))
    (shape,) = scene.shapes
    world = shape.mesh.positions @ shape.transform[:3, :3].T + shape.transform[:3, 3]
    assert np.allclose(world, expected, atol=1e-6)
    assert np.allclose(expected[4:], [[-1, 0.75, 0], [-1, 1.25, 0]])  # the top row turned to the left
    assert not [d for d in scene.diagnostics if d.code in ("unused-parameter", "dropped", "unsupported")]


def test_the_skinned_mesh_node_transform_is_ignored(tmp_path):
    g, expected = bent_strip(node_offset=(5.0, 0.0, 0.0))
    scene = api.read(g.write(tmp_path / "offset.glb"))
    shape = scene.shapes[0]
    world = shape.mesh.positions @ shape.transform[:3, :3].T + shape.transform[:3, 3]
    assert np.allclose(world, expected, atol=1e-6)
    assert any("3.7.3.3" in d.message for d in scene.diagnostics)


def test_two_sets_with_byte_joints_and_normalized_short_weights(tmp_path):
    """Each vertex's weights split over JOINTS_0/WEIGHTS_0 and _1, as
    unsigned shorts normalized by 65535 that sum to 0.6, not 1: blended
    after renormalising (three.js does the same)."""
    g, expected = bent_strip()
    prim = g.doc["meshes"][0]["primitives"][0]
    q = np.round(WEIGHTS * 0.6 * 65535).astype(np.uint16)
    # set 0 keeps slot 0, set 1 carries slot 1 in its first slot
    set0 = np.column_stack([q[:, 0], np.zeros((6, 3), np.uint16)])
    set1 = np.column_stack([q[:, 1], np.zeros((6, 3), np.uint16)])
    j1 = np.array([[1, 0, 0, 0]] * 6, np.uint8)
    prim["attributes"]["WEIGHTS_0"] = g.accessor(set0, 5123, "VEC4", normalized=True)
    prim["attributes"]["JOINTS_1"] = g.accessor(j1, 5121, "VEC4")
    prim["attributes"]["WEIGHTS_1"] = g.accessor(set1, 5123, "VEC4", normalized=True)
    scene = api.read(g.write(tmp_path / "sets.glb"))
    assert np.allclose(scene.shapes[0].mesh.positions, expected, atol=1e-4)
    assert any("renormalised" in d.message for d in scene.diagnostics)


def test_normals_follow_the_inverse_transpose_of_the_blended_matrix(tmp_path):
    """A joint scaled 2x along x: a 45-degree normal leans toward y."""
    g = Glb()
    normal = np.tile(np.array([1, 1, 0]) / np.sqrt(2), (6, 1)).astype(np.float32)
    attrs = {"POSITION": g.accessor(STRIP, 5126, "VEC3"), "NORMAL": g.accessor(normal, 5126, "VEC3"),
             "JOINTS_0": g.accessor(np.zeros((6, 4), np.uint16), 5123, "VEC4"),
             "WEIGHTS_0": g.accessor(np.tile(np.array([1, 0, 0, 0], np.float32), (6, 1)), 5126, "VEC4")}
    g.doc["meshes"].append({"primitives": [{"attributes": attrs, "indices": g.accessor(STRIP_TRIS, 5123, "SCALAR")}]})
    g.node(mesh=0, skin=0)
    joint = g.node(scale=[2, 1, 1], rotation=BEND)
    g.doc["skins"] = [{"joints": [joint]}]  # no inverseBindMatrices: identity
    mesh = api.read(g.write(tmp_path / "n.glb")).shapes[0].mesh
    m = trs(r=BEND, s=(2, 1, 1))[:3, :3]
    expected = normal @ np.linalg.inv(m)  # (M^-T n) for row vectors
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.allclose(mesh.normals, expected, atol=1e-6)
    assert np.allclose(mesh.positions, STRIP @ m.T, atol=1e-6)


def test_bad_skins_are_located_errors(tmp_path):
    g, _ = bent_strip(joints=np.array([[0, 7, 0, 0]] * 6, np.uint8))
    with pytest.raises(SceneError, match="joint 7 out of range for the skin's 2 joints") as e:
        api.read(g.write(tmp_path / "range.glb"))
    assert e.value.loc is not None and e.value.loc.line >= 1
    g, _ = bent_strip()
    g.doc["meshes"][0]["primitives"][0]["attributes"]["JOINTS_1"] = 2
    with pytest.raises(SceneError, match="WEIGHTS_1 is missing"):
        api.read(g.write(tmp_path / "pair.glb"))
    g, _ = bent_strip()
    g.doc["skins"][0]["inverseBindMatrices"] = g.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    with pytest.raises(SceneError, match="inverseBindMatrices must be 2 MAT4"):
        api.read(g.write(tmp_path / "ibm.glb"))


def test_bent_strip_renders_where_the_joints_put_it(tmp_path):
    g, expected = bent_strip(node_offset=(3.0, 0.0, 0.0))  # an ignored offset that would move it out of view
    view = with_view(g, eye=(-0.5, 0.62, 3.5), yfov=0.5)
    lit = rendered_mask(api.read(g.write(tmp_path / "r.glb")), tmp_path)
    posed = expected[STRIP_TRIS.reshape(-1, 3)]
    assert_silhouette(lit, expected_mask(posed, view))
    # the straight (unskinned) strip's top would be lit above the bend: it is not
    straight = expected_mask(STRIP.astype(float)[STRIP_TRIS.reshape(-1, 3)], view)
    assert (straight & ~lit).sum() > 10


def test_animations_are_not_played_the_rest_pose_is_read(tmp_path):
    """An animation that would straighten the strip at t = 0: the file is
    read at its nodes' own (rest) transforms, as three.js shows it, and the
    diagnostic says which pose that is."""
    g, expected = bent_strip()
    times = g.accessor(np.array([0.0, 1.0], np.float32), 5126, "SCALAR", min=[0.0], max=[1.0])
    keys = g.accessor(np.array([[0, 0, 0, 1], BEND], np.float32), 5126, "VEC4")
    g.doc["animations"] = [{"samplers": [{"input": times, "output": keys}],
                            "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}}]}]
    scene = api.read(g.write(tmp_path / "anim.glb"))
    assert np.allclose(scene.shapes[0].mesh.positions, expected, atol=1e-6)
    (note,) = [d for d in scene.diagnostics if d.code == "dropped"]
    assert "animations" in note.message and "rest pose" in note.message and note.loc.line >= 1


def test_a_skin_without_joints_attributes_shows_the_mesh_at_its_node(tmp_path):
    g, _ = bent_strip(node_offset=(5.0, 0.0, 0.0))
    attrs = g.doc["meshes"][0]["primitives"][0]["attributes"]
    del attrs["JOINTS_0"], attrs["WEIGHTS_0"]
    scene = api.read(g.write(tmp_path / "plain.glb"))
    shape = scene.shapes[0]
    assert np.allclose(shape.mesh.positions + shape.transform[:3, 3], STRIP + [5, 0, 0])
    assert any("no JOINTS_0/WEIGHTS_0" in d.message for d in scene.diagnostics if d.code == "dropped")


def test_morph_targets_apply_before_the_skin(tmp_path):
    """spec 3.7.3.3: the skin moves the morphed positions: a target that
    lengthens the strip by 1 along y, then the bend."""
    g, _ = bent_strip()
    lengthen = np.array([[0, 0, 0]] * 4 + [[0, 1, 0]] * 2, np.float32)
    prim = g.doc["meshes"][0]["primitives"][0]
    prim["targets"] = [{"POSITION": g.accessor(lengthen, 5126, "VEC3")}]
    g.doc["meshes"][0]["weights"] = [1.0]
    mesh = api.read(g.write(tmp_path / "both.glb")).shapes[0].mesh
    # the top row (weight 1 on joint 1, at (x, 3) after the morph) turns about (0, 1): to (-2, 1 + x)
    assert np.allclose(mesh.positions[4:], [[-2, 0.75, 0], [-2, 1.25, 0]], atol=1e-6)

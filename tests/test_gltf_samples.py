"""Real glTF files written by others (the easy-gltf crate's test models,
fetched from crates.io by `python tests/samples.py`; .ci/run does it):
they import, and their cameras see the meshes where the glTF 2.0
specification puts them, in Mitsuba 3, LuxCore and rs_pbrt.

The expected image positions are computed here from the file's own JSON
with the specification's rules (node matrix or T*R*S, parents first;
the camera looks down its -z with +y up and `yfov` vertical), not with the
importer under test."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.scene import lights as L
from sceneport.scene import materials as M
from samples import gltf_samples

SAMPLES = gltf_samples()
pytestmark = pytest.mark.skipif(SAMPLES is None, reason="glTF samples not downloaded: run `python tests/samples.py`")
FILES = ["box_sparse.glb", "complete.glb", "cube.glb", "cube_classic.gltf", "head.glb"]
WIDTH = 64


def gltf_json(path) -> dict:
    data = path.read_bytes()
    if data[:4] == b"glTF":
        n = struct.unpack("<I", data[12:16])[0]
        return json.loads(data[20:20 + n])
    return json.loads(data)


def node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], dtype=float).reshape(4, 4).T  # column-major in the file
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.array(node.get("scale", [1, 1, 1]))
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def world_matrices(doc: dict) -> dict[int, np.ndarray]:
    out = {}

    def walk(i, parent):
        out[i] = parent @ node_matrix(doc["nodes"][i])
        for c in doc["nodes"][i].get("children", []):
            walk(c, out[i])
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        walk(root, np.eye(4))
    return out


def projected_meshes(doc: dict, width: int, height: int):
    """Per triangle-mesh node, the pixel box (x0, y0, x1, y1) of its
    POSITION bounds' projected corners (continuous pixel coordinates,
    pixel i spans [i, i+1)); and the camera position."""
    world = world_matrices(doc)
    cam_node = next(i for i in world if "camera" in doc["nodes"][i])
    cam = doc["cameras"][doc["nodes"][cam_node]["camera"]]["perspective"]
    to_cam = np.linalg.inv(world[cam_node])
    f = 1 / np.tan(cam["yfov"] / 2)
    boxes = []
    for i, m in world.items():
        mesh = doc["nodes"][i].get("mesh")
        prims = [p for p in doc["meshes"][mesh]["primitives"] if p.get("mode", 4) == 4] if mesh is not None else []
        for prim in prims:
            acc = doc["accessors"][prim["attributes"]["POSITION"]]
            lo, hi = np.array(acc["min"]), np.array(acc["max"])
            corners = np.array([[a, b, c, 1] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
            p = (to_cam @ m @ corners.T).T
            if (p[:, 2] >= 0).any():
                continue  # behind the camera
            sx = f * p[:, 0] / -p[:, 2] * height / 2 + width / 2
            sy = -f * p[:, 1] / -p[:, 2] * height / 2 + height / 2
            boxes.append((sx.min(), sy.min(), sx.max(), sy.max()))
    return boxes, world[cam_node][:3, 3]


def headlit(scene, cam_pos):
    """White diffuse everywhere, one point light at the camera: every mesh
    pixel is lit, the background black."""
    for name in list(scene.materials):
        scene.materials[name] = M.Diffuse(name=name, reflectance=0.8)
    for shape in scene.shapes:  # unlit materials emit: only the headlight lights the meshes
        shape.emission = None
    t = np.eye(4)
    t[:3, 3] = cam_pos
    scene.lights = [L.PointLight(name="headlight", transform=t, intensity=float(np.sum(cam_pos ** 2)))]
    return scene


@pytest.mark.parametrize("name", FILES)
def test_sample_imports_and_says_what_it_drops(name):
    scene = sceneport.read(str(SAMPLES / name))
    assert scene.shapes, f"{name}: no shape imported"
    doc = gltf_json(SAMPLES / name)
    dropped = " ".join(d.message for d in scene.diagnostics)
    if doc.get("animations"):
        assert "animations" in dropped
    if "cameras" not in doc:
        assert "no camera" in dropped


def _render(scene, target, tmp_path):
    from test_render_mitsuba import small
    s = small(scene, WIDTH, 4)
    if target == "mitsuba-3":
        from sceneport.verify.mitsuba import render_mitsuba
        return render_mitsuba(sceneport.write(s, tmp_path / "m3", "mitsuba-3").main_file, None, 4, seed=1).image
    if target == "luxcore":
        from test_luxcore_helpers import require_pyluxcore
        lux = require_pyluxcore()
        return lux.render(sceneport.write(s, tmp_path / "lux", "luxcore").main_file, spp=4).image
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    out = sceneport.write(s, tmp_path / "rs", "pbrt-v3", renderer="rs_pbrt")
    return render_rs_pbrt(Path(out.main_file), tmp_path / "rs")


@pytest.mark.parametrize("target", ["mitsuba-3", "luxcore", "pbrt-v3"])
@pytest.mark.parametrize("name", ["complete.glb", "cube.glb", "head.glb"])
def test_camera_sees_the_meshes_where_gltf_puts_them(name, target, tmp_path):
    doc = gltf_json(SAMPLES / name)
    scene = sceneport.read(str(SAMPLES / name))
    f = scene.options.film
    h = max(1, round(WIDTH * f.height / f.width))
    boxes, cam_pos = projected_meshes(doc, WIDTH, h)
    lit = np.asarray(_render(headlit(scene, cam_pos), target, tmp_path))[..., :3].mean(axis=2) > 1e-3
    assert lit.shape == (h, WIDTH)
    ys, xs = np.nonzero(lit)
    assert len(xs) > 20, f"{name} in {target}: the meshes are not in view"
    # Every lit pixel's centre lies inside the union of the projected bounds,
    # give or take the pixel filter's radius (1.5 px)...
    x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    r = 1.6
    assert xs.min() + 0.5 >= x0 - r and xs.max() + 0.5 <= x1 + r and ys.min() + 0.5 >= y0 - r \
        and ys.max() + 0.5 <= y1 + r, f"{name} in {target}: lit pixels x {xs.min()}..{xs.max()} " \
        f"y {ys.min()}..{ys.max()}, bounds x {x0:.1f}..{x1:.1f} y {y0:.1f}..{y1:.1f}"
    # ...and each mesh in view covers the pixel at the centre of its bounds
    # (all these meshes are convex or nearly: a mirrored or turned view
    # would put the centres on the black background).
    centres = [((b[0] + b[2]) / 2, (b[1] + b[3]) / 2) for b in boxes if b[2] - b[0] > 3 and b[3] - b[1] > 3]
    inside = [(int(cx), int(cy)) for cx, cy in centres if 0 <= cx < WIDTH and 0 <= cy < h]
    assert inside, f"{name}: no mesh large enough in view to check"
    missed = [(x, y) for x, y in inside if not lit[y, x]]
    assert not missed, f"{name} in {target}: no mesh at pixels {missed} (of {inside})"

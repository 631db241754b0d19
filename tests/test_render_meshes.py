"""Meshes converted to PLY render in Mitsuba 3 like their originals.

The scenes are written here: the corpus meshes with a checkerboard texture
on their uvs (so that a v flip or a lost uv shows), smooth shading from their
normals, a directional light and a constant sky; 32x32 pixels, 16 spp.

The bound: the same scene rendered with two seeds differs by the Monte Carlo
noise, N = mean |A(seed 0) - A(seed 1)|. A conversion must differ from the
original by less than N / 4 with the same seed (identical geometry gives
identical paths, so near 0); a deliberately wrong conversion (v not
flipped) must differ by more than N, which shows the test can fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import CORPUS
from sceneport.assets.obj import read_obj
from sceneport.assets.ply import write_ply
from sceneport.assets.serialized import read_serialized, serialized_shape_count

mi = pytest.importorskip("mitsuba")


def scene_xml(shapes_xml: str, lo, hi, seed: int) -> str:
    center = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2
    eye = center + radius * np.array([0.9, 0.7, 2.2])
    c, e = (" ".join(f"{x:.6g}" for x in v) for v in (center, eye))
    return f"""<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="{e}" target="{c}" up="0 1 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/><integer name="seed" value="{seed}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
      <rfilter type="box"/></film>
  </sensor>
  <bsdf type="diffuse" id="checker">
    <texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.05 0.05 0.05"/><rgb name="color1" value="0.9 0.8 0.7"/>
      <transform name="to_uv"><scale x="6" y="6"/></transform>
    </texture>
  </bsdf>
  <emitter type="directional"><vector name="direction" value="-0.4 -1 -0.6"/>
    <rgb name="irradiance" value="3 3 3"/></emitter>
  <emitter type="constant"><rgb name="radiance" value="0.3 0.3 0.3"/></emitter>
  {shapes_xml}
</scene>"""


def render(xml: str) -> np.ndarray:
    mi.set_variant("scalar_rgb")
    return np.array(mi.render(mi.load_string(xml)))


def compare(original_shapes: str, converted_shapes: str, wrong_shapes: str, lo, hi):
    a0 = render(scene_xml(original_shapes, lo, hi, 0))
    a1 = render(scene_xml(original_shapes, lo, hi, 1))
    b0 = render(scene_xml(converted_shapes, lo, hi, 0))
    w0 = render(scene_xml(wrong_shapes, lo, hi, 0))
    noise = float(np.mean(np.abs(a0 - a1)))
    diff = float(np.mean(np.abs(a0 - b0)))
    wrong = float(np.mean(np.abs(a0 - w0)))
    assert a0.mean() > 0.05, "the scene is black: the camera misses the mesh"
    return noise, diff, wrong


def _matpreview():
    files = sorted(CORPUS.rglob("matpreview.serialized")) if CORPUS.is_dir() else []
    if not files:
        pytest.skip(f"no matpreview.serialized: the corpus folder {CORPUS} is absent")
    return files[0]


def test_serialized_to_ply_renders_alike(tmp_path):
    f = _matpreview()
    orig, conv, wrong = [], [], []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for i in range(serialized_shape_count(f)):
        m = read_serialized(f, i)
        assert m["uvs"] is not None and m["normals"] is not None
        lo, hi = np.minimum(lo, m["positions"].min(0)), np.maximum(hi, m["positions"].max(0))
        good, bad = tmp_path / f"s{i}.ply", tmp_path / f"s{i}-noflip.ply"
        # the Mitsuba target: v flipped back to Mitsuba's v-down convention
        write_ply(good, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], flip_v=True)
        write_ply(bad, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"])
        ref = '<ref id="checker"/>'
        orig.append(f'<shape type="serialized"><string name="filename" value="{f}"/>'
                    f'<integer name="shape_index" value="{i}"/>{ref}</shape>')
        conv.append(f'<shape type="ply"><string name="filename" value="{good}"/>{ref}</shape>')
        wrong.append(f'<shape type="ply"><string name="filename" value="{bad}"/>{ref}</shape>')
    noise, diff, wrong_diff = compare("".join(orig), "".join(conv), "".join(wrong), lo, hi)
    print(f"serialized -> PLY: noise {noise:.5f}, conversion {diff:.5f}, unflipped {wrong_diff:.5f}")
    assert diff < noise / 4
    assert wrong_diff > noise


def test_obj_to_ply_renders_alike(tmp_path):
    """An OBJ with uvs and normals (Mitsuba flips OBJ's v on load, not PLY's)."""
    # a uv sphere from Blender: its uvs span [0, 1]^2, so a v flip moves the checks
    files = sorted(CORPUS.rglob("sphere.obj")) if CORPUS.is_dir() else []
    if not files:
        pytest.skip(f"no sphere.obj in the corpus folder {CORPUS}")
    f = files[0]
    m = read_obj(f)
    good, bad = tmp_path / "o.ply", tmp_path / "o-noflip.ply"
    write_ply(good, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"], flip_v=True)
    write_ply(bad, m["positions"], m["indices"], normals=m["normals"], uvs=m["uvs"])
    ref = '<ref id="checker"/>'
    noise, diff, wrong_diff = compare(
        f'<shape type="obj"><string name="filename" value="{f}"/>{ref}</shape>',
        f'<shape type="ply"><string name="filename" value="{good}"/>{ref}</shape>',
        f'<shape type="ply"><string name="filename" value="{bad}"/>{ref}</shape>',
        m["positions"].min(0), m["positions"].max(0))
    print(f"OBJ -> PLY ({f.name}): noise {noise:.5f}, conversion {diff:.5f}, unflipped {wrong_diff:.5f}")
    assert diff < noise / 4
    assert wrong_diff > noise

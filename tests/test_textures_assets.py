"""Image textures and environment maps converted to what the target reads,
with their colour encoding carried exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sceneport.assets.images import read_image, write_image
from sceneport.diagnostics import Diagnostics, SceneError
from sceneport.output import Output
from sceneport.passes import textures as TX


def _png(path: Path, values: np.ndarray) -> Path:
    Image.fromarray(values.astype(np.uint8), "RGB").save(path)
    return path


def _patch(stored: int, size: int = 4) -> np.ndarray:
    return np.full((size, size, 3), stored, np.uint8)


def test_encodings_decode_and_encode():
    # IEC 61966-2-1: 0.5 -> 0.21404; the linear toe ends at 0.04045 <-> 0.0031308
    assert abs(float(TX.decode(0.5, "srgb")) - 0.214041) < 1e-6
    assert abs(float(TX.encode(0.0031308, "srgb")) - 0.040449936) < 1e-6
    assert abs(float(TX.decode(0.5, "gamma 2.2")) - 0.5 ** 2.2) < 1e-12
    v = np.linspace(0, 1, 256)
    for enc in ("srgb", "linear", "gamma 2.2", "gamma 1.8"):
        assert np.allclose(TX.encode(TX.decode(v, enc), enc), v, atol=1e-12)
    assert TX.parse_encoding("gamma 1") == ("linear", 1.0)
    for bad in ("gamma", "gamma x", "gamma -2", "rec2020"):
        with pytest.raises(SceneError):
            TX.parse_encoding(bad)


def test_srgb_png_is_copied_for_mitsuba_with_its_encoding(tmp_path):
    src = _png(tmp_path / "wood.png", _patch(40))
    out = Output(str(tmp_path / "out"))
    diags = Diagnostics()
    rel, enc = TX.texture_for_target("wood.png", "srgb", "mitsuba-3", out, diags, str(tmp_path))
    out.commit()
    assert (rel, enc) == ("wood.png", "srgb")  # a name inside the scene folder is kept
    assert (tmp_path / "out" / rel).read_bytes() == src.read_bytes()


@pytest.mark.parametrize("target, encoding", [("mitsuba-3", "gamma 2.2"), ("luxcore", "srgb"), ("pbrt-v3", "gamma 2.2")])
def test_encoding_the_target_cannot_declare_becomes_exact_linear_float(target, encoding, tmp_path):
    stored = np.arange(0, 256, dtype=np.uint8).reshape(16, 16)
    img = np.stack([stored, stored[::-1], stored.T], axis=-1)
    _png(tmp_path / "t.png", img)
    out = Output(str(tmp_path / "out"))
    diags = Diagnostics()
    rel, enc = TX.texture_for_target("t.png", encoding, target, out, diags, str(tmp_path))
    out.commit()
    assert enc == "linear" and rel == "t.exr"
    got = read_image(tmp_path / "out" / rel)
    want = TX.decode(img / 255.0, encoding)
    assert np.max(np.abs(got - want)) < 1e-6
    assert [d.code for d in diags] == ["asset"]


def test_pbrt_v4_keeps_a_gamma_png_as_it_is(tmp_path):
    _png(tmp_path / "t.png", _patch(200))
    out = Output(str(tmp_path / "out"))
    rel, enc = TX.texture_for_target("t.png", "gamma 2.2", "pbrt-v4", out, Diagnostics(), str(tmp_path))
    assert (rel, enc) == ("t.png", "gamma 2.2")


def test_float_file_the_target_cannot_read_is_rewritten(tmp_path):
    rng = np.random.default_rng(0)
    img = (rng.random((8, 8, 3)) * 5).astype(np.float32)
    write_image(tmp_path / "h.hdr", img)
    out = Output(str(tmp_path / "out"))
    rel, enc = TX.texture_for_target("h.hdr", "srgb", "pbrt-v3", out, Diagnostics(), str(tmp_path))
    out.commit()
    assert (rel, enc) == ("h.exr", "linear")  # float files are linear whatever was said
    assert np.array_equal(read_image(tmp_path / "out" / rel), read_image(tmp_path / "h.hdr"))


def test_texture_outside_the_scene_folder_goes_to_textures(tmp_path):
    (tmp_path / "scene").mkdir()
    src = _png(tmp_path / "far.png", _patch(10))
    out = Output(str(tmp_path / "out"))
    rel, _ = TX.texture_for_target(str(src), "srgb", "mitsuba-3", out, Diagnostics(), str(tmp_path / "scene"))
    rel2, _ = TX.texture_for_target("../far.png", "gamma 2.2", "mitsuba-3", out, Diagnostics(), str(tmp_path / "scene"))
    out.commit()
    assert (rel, rel2) == ("textures/far.png", "textures/far.exr")
    assert (tmp_path / "out" / rel).read_bytes() == src.read_bytes()


def test_missing_texture_is_reported_not_fatal(tmp_path):
    out = Output(str(tmp_path / "out"))
    diags = Diagnostics()
    rel, enc = TX.texture_for_target("nope.png", "srgb", "mitsuba-3", out, diags, str(tmp_path))
    assert [d.code for d in diags] == ["missing-file"]


def test_conversion_output_is_deterministic(tmp_path):
    _png(tmp_path / "t.png", np.arange(48, dtype=np.uint8).reshape(4, 4, 3) * 5)
    blobs = []
    for n in range(2):
        out = Output(str(tmp_path / f"out{n}"))
        rel, _ = TX.texture_for_target("t.png", "gamma 2.2", "mitsuba-3", out, Diagnostics(), str(tmp_path))
        out.commit()
        blobs.append((tmp_path / f"out{n}" / rel).read_bytes())
    assert blobs[0] == blobs[1]


def test_exr_environment_map_becomes_hdr_for_rs_pbrt(tmp_path):
    """rs_pbrt (our pbrt-v3 renderer) reads only .hdr environment maps."""
    img = np.zeros((16, 32, 3), np.float32)
    img[3, 7] = (50.0, 20.0, 5.0)
    img += 0.25
    write_image(tmp_path / "env.exr", img)
    out = Output(str(tmp_path / "out"))
    diags = Diagnostics()
    # real pbrt-v3 reads the .exr itself (src/core/imageio.cpp ReadImage)
    assert TX.env_file_for_target("env.exr", "equirect", "pbrt-v3", out, diags, str(tmp_path)) is None
    rel, mapping = TX.env_file_for_target("env.exr", "equirect", "pbrt-v3/rs_pbrt", out, diags, str(tmp_path))
    out.commit()
    assert rel.endswith(".hdr") and mapping == "equirect"
    got = read_image(tmp_path / "out" / rel)
    # RGBE: 8 bits of mantissa shared by the three channels
    assert np.all(np.abs(got - img) <= img.max(axis=2, keepdims=True) / 128)
    assert np.unravel_index(np.argmax(got[..., 0]), got.shape[:2]) == (3, 7)
    # a file the target reads is left alone
    assert TX.env_file_for_target("env.hdr", "equirect", "pbrt-v3/rs_pbrt", out, diags, str(tmp_path)) is None


@pytest.mark.render
def test_mitsuba_renders_the_converted_gamma_texture_at_its_linear_value(tmp_path):
    """A gamma-2.2 8-bit texture (which Mitsuba 3 cannot declare) converted
    to linear EXR and rendered by Mitsuba 3 on a plane under a constant
    white sky: the plane's radiance is the decoded reflectance, not the
    sRGB reading of the same bytes (25% apart at this value)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    _png(tmp_path / "t.png", _patch(40, 8))
    out = Output(str(tmp_path / "out"))
    rel, enc = TX.texture_for_target("t.png", "gamma 2.2", "mitsuba-3", out, Diagnostics(), str(tmp_path))
    out.commit()
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "direct"},
        "sensor": {"type": "perspective", "fov": 20,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 6, "height": 6},
                   "sampler": {"type": "independent", "sample_count": 64}},
        "plane": {"type": "rectangle", "bsdf": {"type": "diffuse", "reflectance": {
            "type": "bitmap", "filename": str(tmp_path / "out" / rel), "raw": enc == "linear"}}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
    })
    got = float(np.array(mi.render(scene, seed=2)).mean())
    want = (40 / 255) ** 2.2
    srgb_reading = float(TX.decode(40 / 255, "srgb"))
    assert abs(got / want - 1) < 0.03, (got, want)
    assert abs(got / srgb_reading - 1) > 0.15


_V3_TEXTURED = """LookAt 0 0 3  0 0 0  0 1 0
Camera "perspective" "float fov" [ 10 ]
Film "image" "integer xresolution" [ 4 ] "integer yresolution" [ 4 ] "string filename" "x.png"
Sampler "halton" "integer pixelsamples" [ 32 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
LightSource "infinite" "rgb L" [ {L} {L} {L} ]
Texture "t" "spectrum" "imagemap" "string filename" "{file}" "bool gamma" "{gamma}"
Material "matte" "texture Kd" "t"
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -5 -5 0  5 -5 0  5 5 0  -5 5 0 ]
    "float uv" [ 0 0 1 0 1 1 0 1 ]
WorldEnd
"""


@pytest.mark.render
def test_rs_pbrt_renders_the_converted_gamma_texture_at_its_linear_value(tmp_path):
    """pbrt-v3 can only say sRGB or linear: a gamma-1.8 texture becomes a
    linear EXR, which rs_pbrt renders at the decoded reflectance (not at the
    sRGB reading of the same bytes, 50% apart here). rs_pbrt stores float
    textures as 8-bit *linear* values (measured: 0.017 renders as 4/255), so
    the value is kept away from the darks."""
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    _png(tmp_path / "t.png", _patch(90, 8))
    out = Output(str(tmp_path / "out"))
    rel, enc = TX.texture_for_target("t.png", "gamma 1.8", "pbrt-v3", out, Diagnostics(), str(tmp_path))
    out.commit()
    assert enc == "linear"
    scene = tmp_path / "out" / "scene.pbrt"
    scene.write_text(_V3_TEXTURED.format(file=rel, gamma="false", L=1))
    got = float(render_rs_pbrt(scene, tmp_path / "run").mean())
    want = (90 / 255) ** 1.8
    assert abs(got / want - 1) < 0.02, (got, want)
    assert abs(got / float(TX.decode(90 / 255, "srgb")) - 1) > 0.3


def test_non_power_of_two_texture_is_resized_for_pbrt_v3_without_overshoot(tmp_path):
    """pbrt-v3 would Lanczos-resample it (ringing above 1); written resized
    to powers of two with values still inside the source's range."""
    img = np.zeros((5, 7, 3), dtype=np.uint8)
    img[:, 3:] = 255  # a sharp edge: the worst case for a ringing filter
    _png(tmp_path / "e.png", img)
    for target in ("pbrt-v3", "pbrt-v3/rs_pbrt"):
        out = Output(str(tmp_path / target.replace("/", "_")))
        diags = Diagnostics()
        rel, enc = TX.texture_for_target("e.png", "srgb", target, out, diags, str(tmp_path))
        out.commit()
        got = read_image(tmp_path / target.replace("/", "_") / rel)
        assert (rel, enc, got.shape) == ("e.png", "srgb", (8, 8, 3))
        assert got.min() >= 0 and got.max() <= 1 and got[:, 0].max() == 0 and got[:, -1].min() == 1
        assert [d.code for d in diags] == ["approximated"]
    # other targets keep the file as it is
    out = Output(str(tmp_path / "mi"))
    rel, _ = TX.texture_for_target("e.png", "srgb", "mitsuba-3", out, Diagnostics(), str(tmp_path))
    out.commit()
    assert (tmp_path / "mi" / rel).read_bytes() == (tmp_path / "e.png").read_bytes()

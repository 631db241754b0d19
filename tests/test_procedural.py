"""Procedural textures between pbrt-v3, LuxCore and LuxRender (passes/procedural.py).

The render tests draw two quads under a uniform white sky, fbm on one and
marble on the other, each looked up through a rotated, scaled and shifted
texture space, at 32x32 pixels and 16 spp: rs_pbrt for pbrt-v3, LuxCore in a
child process (never pyluxcore in this process).

Bounds, measured here: the same noise through the right mapping correlates at
0.98 (fbm luminance) and 0.95 (marble's blue-minus-red, its veins: marble is
mostly white, and sampling noise is grey, so the chroma carries the pattern);
the same scene with the texture space inverted (pbrt-v4's reading of the CTM
given to pbrt-v3) correlates below 0.2. The bounds 0.9 / 0.85 and 0.5 sit
between the two.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sceneport
from sceneport.passes import procedural as proc
from sceneport.scene import textures as T
from sceneport.scene.spectra import RGB
from sceneport.verify.rs_pbrt import render_rs_pbrt

from renderers import require_rs_pbrt
from test_luxcore_helpers import require_pyluxcore

FIX = Path(__file__).parent / "fixtures" / "procedural"
SPP = 16
# Image columns of the quads at world x > 0 and x < 0 (a column of margin
# either side of the seam): pbrt's camera looking down -z has world +x at
# image left, LuxCore's the mirror image (FORMAT-FACTS "Camera").
LEFT, RIGHT = np.s_[:, 1:15], np.s_[:, 17:31]


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(np.ravel(a), np.ravel(b))[0, 1])


def _patterns(pbrt_img: np.ndarray, lux_img: np.ndarray, fbm_cols, marble_cols) -> dict:
    """Correlations of fbm's luminance and marble's blue-minus-red, LuxCore's
    image moved up one row (it sits one pixel lower: FORMAT-FACTS)."""
    a, b = pbrt_img[:-1], lux_img[1:]
    return {"fbm": _corr(a[fbm_cols].mean(-1), b[fbm_cols].mean(-1)),
            "marble": _corr((a[..., 2] - a[..., 0])[marble_cols], (b[..., 2] - b[..., 0])[marble_cols]),
            "fbm_mean_ratio": float(a[fbm_cols].mean() / b[fbm_cols].mean()),
            "marble_mean_ratio": float(a[marble_cols].mean() / b[marble_cols].mean())}


def _render_luxcore(scene, outdir: Path) -> np.ndarray:
    lux = require_pyluxcore()
    out = sceneport.write(scene, str(outdir), "luxcore")
    return lux.render(out.main_file, spp=SPP).image


def _render_pbrt(scene_file: Path, workdir: Path) -> np.ndarray:
    require_rs_pbrt()
    return render_rs_pbrt(scene_file, workdir, width=32, spp=SPP)[0]


def _invert_texture_spaces(scene) -> None:
    for t in scene.textures.values():
        if isinstance(t, T.ProceduralTexture):
            t.mapping.transform = np.linalg.inv(t.mapping.transform)


def test_pbrt_v3_noise_renders_alike_in_luxcore(tmp_path):
    require_pyluxcore()
    ref = _render_pbrt(FIX / "noise-v3.pbrt", tmp_path / "rs")
    scene = sceneport.read(str(FIX / "noise-v3.pbrt"))
    got = _patterns(ref, _render_luxcore(scene, tmp_path / "lux"), RIGHT, LEFT)
    assert got["fbm"] > 0.9 and got["marble"] > 0.85, got
    # marble is never clamped: its brightness agrees too (fbm's negative half
    # is clamped by both mattes, and LuxCore's extra octaves move its mean)
    assert abs(got["marble_mean_ratio"] - 1) < 0.03, got
    # the test sees a wrong texture space: pbrt-v4's reading of the same CTM
    _invert_texture_spaces(scene)
    wrong = _patterns(ref, _render_luxcore(scene, tmp_path / "lux-wrong"), RIGHT, LEFT)
    assert wrong["fbm"] < 0.5 and wrong["marble"] < 0.5, wrong


def test_luxcore_noise_renders_alike_in_rs_pbrt(tmp_path):
    lux = require_pyluxcore()
    ref = lux.render(str(FIX / "noise-lux.cfg"), spp=SPP).image
    scene = sceneport.read(str(FIX / "noise-lux.cfg"))
    out = Path(sceneport.write(scene, str(tmp_path / "v3"), "pbrt-v3").main_file)
    # LuxCore's path reads back as volpath, and rs_pbrt's volpath is 5.6x too
    # dark under an infinite light (docs/format-notes.md); no media here
    text = out.read_text()
    assert 'Integrator "volpath"' in text
    out.write_text(text.replace('Integrator "volpath"', 'Integrator "path"'))
    # the LuxCore camera's frame is pbrt's mirror image, and the conversion keeps
    # the picture: fbm stays at image left
    got = _patterns(_render_pbrt(out, tmp_path / "rs"), ref, LEFT, RIGHT)
    assert got["fbm"] > 0.9 and got["marble"] > 0.85, got
    assert abs(got["marble_mean_ratio"] - 1) < 0.03, got


def _texture_of(path: Path, name: str):
    return sceneport.read(str(path)).textures[name]


def test_texture_space_survives_pbrt_v4_to_v3_and_luxcore(tmp_path):
    """pbrt-v4 reads the CTM at Texture as texture-to-world, v3 as
    world-to-texture: a v4 file written as v3 (and as LuxCore and back) keeps
    the world-to-texture matrix, so the same points get the same noise."""
    v4 = tmp_path / "in.pbrt"
    v4.write_text(
        'LookAt 0 0 5  0 0 0  0 1 0\nCamera "perspective"\nFilm "rgb" "integer xresolution" 8 '
        '"integer yresolution" 8\nWorldBegin\nAttributeBegin\nTranslate 1 2 3\nScale 2 2 2\n'
        'Texture "w" "spectrum" "wrinkled" "integer octaves" 5\nAttributeEnd\n'
        'Material "diffuse" "texture reflectance" "w"\nShape "sphere"\n')
    w2t = _texture_of(v4, "w").mapping.transform
    # texture space of v4: p_tex = (p_world - (1, 2, 3)) / 2
    assert np.allclose(w2t @ [3, 4, 5, 1], [1, 1, 1, 1])
    for fmt, name in (("pbrt-v3", "scene.pbrt"), ("luxcore", "scene.cfg")):
        out = sceneport.write(sceneport.read(str(v4)), str(tmp_path / fmt), fmt)
        back = _texture_of(Path(out.main_file), "w")
        assert np.allclose(back.mapping.transform, w2t), fmt
        params = back.params
        assert params["octaves"] == 5 and params["roughness"] == 0.5, params


def test_luxcore_bilerp_corners_follow_its_v_direction():
    """LuxCore's bilerp weights texture01 at its own v = 1, the model's v = 0."""
    tex = T.ProceduralTexture("b", type="bilerp", source_format="pbrt-v3",
                              params={"v00": RGB(1, 0, 0), "v01": RGB(0, 1, 0), "v10": 0.0, "v11": 1.0})
    name, params, _ = proc.translate(tex, "luxcore")
    assert name == "bilerp"
    assert params == {"texture01": RGB(1, 0, 0), "texture00": RGB(0, 1, 0), "texture11": 0.0, "texture10": 1.0}
    back = T.ProceduralTexture("b", type="bilerp", source_format="luxcore", params=params)
    assert proc.translate(back, "pbrt-v3")[1] == tex.params


def test_noise_targets_without_noise_get_the_computed_mean(tmp_path):
    """Mitsuba has no noise texture: wrinkled (|noise| summed) gets its mean,
    the same for pbrt-v3 and LuxCore sources; fbm's mean is about 0."""
    wr = T.ProceduralTexture("w", "float", type="wrinkled", source_format="pbrt-v3",
                             params={"octaves": 8, "roughness": 0.5}, mapping=proc.solid_mapping(np.eye(4)))
    fb = proc.fallback(wr, "mitsuba-3")
    assert isinstance(fb[0], T.ConstantTexture) and fb[1] == "approximated"
    # E|noise| of Perlin noise is about 0.2 (pbrt-v3 Turbulence's value for a
    # clamped octave), and the octaves add up as sum 0.5^i
    assert 0.15 * 2 < fb[0].value < 0.25 * 2
    lux = T.ProceduralTexture("w", "float", type="wrinkled", source_format="luxcore", params=dict(wr.params))
    assert proc.fallback(lux, "mitsuba-3")[0].value == fb[0].value
    # fbm is signed with mean 0: the mean of what materials see (clamped at 0)
    fbm = T.ProceduralTexture("f", "float", type="fbm", source_format="pbrt-v3", params={})
    assert 0.05 < proc.fallback(fbm, "mitsuba-3")[0].value < 0.3


def test_marble_in_mitsuba_has_the_brightness_and_tint_of_rs_pbrt(tmp_path):
    """Marble in Mitsuba 3 is its mean colour: the quad's mean colour within
    3% of rs_pbrt's per channel (measured: 1%; fbm's quad shows only ~80 noise
    cells, so its own mean is 0.79x the texture's and is not asserted)."""
    from sceneport.verify.mitsuba import render_mitsuba
    pytest.importorskip("mitsuba")
    ref = _render_pbrt(FIX / "noise-v3.pbrt", tmp_path / "rs")
    out = sceneport.write(sceneport.read(str(FIX / "noise-v3.pbrt")), str(tmp_path / "m3"), "mitsuba-3")
    assert any("marble" in d.message and d.code == "approximated" for d in out.diagnostics)
    img = render_mitsuba(out.main_file, width=32, spp=SPP).image
    ratio = ref[LEFT].mean(axis=(0, 1)) / img[LEFT].mean(axis=(0, 1))
    assert np.all(np.abs(ratio - 1) < 0.03), ratio


def test_pbrt_v3_dots_render_alike_in_luxcore(tmp_path):
    """dots through a scaled, shifted uv mapping: the dots land on the same
    pixels (measured: 6 of 992 pixels differ, at dot edges; brightness
    1.00x). Checks the v direction (LuxCore's v runs top-down) and pbrt's
    swapped "inside"/"outside" (an orange ground with blue dots in both);
    a mapping written the image way (v flipped about 1/2) misplaces the dots."""
    lux = require_pyluxcore()
    ref = _render_pbrt(FIX / "dots-v3.pbrt", tmp_path / "rs")
    out = sceneport.write(sceneport.read(str(FIX / "dots-v3.pbrt")), str(tmp_path / "lux"), "luxcore")
    img = lux.render(out.main_file, spp=SPP).image
    a, b = ref[:-1], img[1:]  # LuxCore sits one pixel lower (FORMAT-FACTS)
    ground_a, ground_b = a[..., 0] > a[..., 2], b[..., 0] > b[..., 2]
    assert 0.5 * ground_a.size < ground_a.sum() < 0.9 * ground_a.size  # mostly orange ground
    assert np.sum(ground_a != ground_b) <= 0.02 * ground_a.size
    assert np.all(np.abs(a.mean(axis=(0, 1)) / b.mean(axis=(0, 1)) - 1) < 0.03)
    scn = next(Path(out.main_file).parent.glob("*.scn"))
    text = scn.read_text()
    assert "spots.mapping.uvscale = 5 -3" in text
    scn.write_text(text.replace("spots.mapping.uvscale = 5 -3", "spots.mapping.uvscale = 5 3")
                   .replace("spots.mapping.uvdelta = 0.3 3.6", "spots.mapping.uvdelta = 0.3 -2.6"))
    wrong = lux.render(out.main_file, spp=SPP).image[1:]
    assert np.sum(ground_a != (wrong[..., 0] > wrong[..., 2])) > 0.1 * ground_a.size


def test_luxrender_solid_mapping_options_and_round_trip(tmp_path):
    """LuxRender v1 (core/texture.cpp): world-to-texture = CTM . S(1/scale)
    . Rx Ry Rz(rotate) . T(-translate); pbrt-v3 -> LuxRender -> model keeps
    the texture space and the parameters."""
    lxs = tmp_path / "in.lxs"
    lxs.write_text(
        'LookAt 0 0 5  0 0 0  0 1 0\nCamera "perspective"\nFilm "fleximage" "integer xresolution" [8] '
        '"integer yresolution" [8]\nWorldBegin\n'
        'Texture "m" "color" "marble" "float scale" [2] "vector scale" [2 2 2] "vector rotate" [0 0 90] '
        '"vector translate" [1 0 0] "integer octaves" [3]\n'
        'MakeNamedMaterial "x" "string type" ["matte"] "texture Kd" ["m"]\nWorldEnd\n')
    scene = sceneport.read(str(lxs))
    tex = scene.textures["m"]
    assert tex.params["scale"] == 2.0 and tex.params["octaves"] == 3
    w2t = tex.mapping.transform
    # world (1, 1, 0): minus translate -> (0, 1, 0); Rz(90) -> (-1, 0, 0); / 2 -> (-0.5, 0, 0)
    assert np.allclose(w2t @ [1, 1, 0, 1], [-0.5, 0, 0, 1])
    assert not [d for d in scene.diagnostics if d.code == "unused-parameter"]
    src = sceneport.read(str(FIX / "noise-v3.pbrt"))
    out = sceneport.write(src, str(tmp_path / "lx"), "luxrender")
    back = sceneport.read(out.main_file)
    for name in ("cloud", "stone"):
        assert np.allclose(back.textures[name].mapping.transform, src.textures[name].mapping.transform)
        assert back.textures[name].params == src.textures[name].params


def test_pbrt_v3_dots_baked_for_mitsuba_render_alike(tmp_path):
    """Mitsuba has no dots: the uv-mapped texture is baked into a 256x256
    image over the uv square. Measured: 6 of 1024 pixels differ (dot edges),
    brightness 1.000x."""
    pytest.importorskip("mitsuba")
    from sceneport.verify.mitsuba import render_mitsuba
    ref = _render_pbrt(FIX / "dots-v3.pbrt", tmp_path / "rs")
    out = sceneport.write(sceneport.read(str(FIX / "dots-v3.pbrt")), str(tmp_path / "m3"), "mitsuba-3")
    assert any("baked" in d.message for d in out.diagnostics)
    img = render_mitsuba(out.main_file, width=32, spp=SPP).image
    ground_ref, ground_img = ref[..., 0] > ref[..., 2], img[..., 0] > img[..., 2]
    assert np.sum(ground_ref != ground_img) <= 0.02 * ground_ref.size
    assert np.all(np.abs(ref.mean(axis=(0, 1)) / img.mean(axis=(0, 1)) - 1) < 0.03)

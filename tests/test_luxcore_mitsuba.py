"""LuxCore and Mitsuba 3: Mitsuba 3 -> LuxCore -> Mitsuba 3 round trips, and
LuxCore corpus scenes converted to Mitsuba 3 render in Mitsuba 3 like
LuxCore renders them.

Mitsuba 3.9 and pyluxcore 2.11 abort when both render in one process
("free(): invalid pointer", measured), so Mitsuba renders in a subprocess and
is never imported here.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_entries, corpus_params, entry_path
from test_luxcore_helpers import align_to_pbrt, mean_abs_diff, render_luxcore, require_pyluxcore, small
from modeldiff import diff

WIDTH, SPP = 48, 16

# (difference, the diagnostic of the LuxCore write that announces it)
EXPLAINED = [
    (r"shapes\[\d+\](: TriangleMesh|\.transform|\.reverse_orientation|\.mesh\.(positions|normals|uvs|indices))",
     r"is written as Mitsuba's (rectangle|cube)"),
    (r"options\.camera\.(fov|fov_axis)\b", r"field of view .* written as"),
    (r"options\.(film|integrator|sampler|camera)?\.?params\[|options\.params\[", r"settings of other renderers"),
    (r"options\.integrator\.kind", r"integrator"),
    (r"options\.integrator\.max_depth", r"unlimited path depth|integrator"),
    (r"options\.sampler\.kind", r"sampler '\w+' written as"),
    (r"options\.filter", r"pixel filter"),
    (r"\.one_sided", r"one-sided material"),
    (r"roughness\.distribution", r"Beckmann roughness"),
    (r"materials\['[^']+__\w+'\]: only in second|shapes\[\d+\]\.material: '[^']+' != '[^']+__\w+'", r"copied as"),
    (r"shapes\[\d+\]: (Sphere|Disk|Rectangle|Cube) [\s\S]* != TriangleMesh", r"triangle mesh|Rectangle|Cube"),
    (r"\.(eta|k)\b", r"written as RGB"),
    (r"\.encoding", r"gamma 2.2"),
    (r"lights\[\d+\]\.(scale|irradiance|intensity|radiance)", r"folded into its colour"),
    (r"lights\[\d+\]\.transform", r"rotation about"),
    (r"shapes\[\d+\]\.name", r"unnamed shapes are named"),
    (r"\.filename", r"copied as"),
    (r"lights\[\d+\]\.filename", r"rows resampled"),  # Mitsuba 3 rows centred (passes/envmap.py): a new EXR
    (r"media\['[^']+'\]\.(sigma_a|sigma_s|scale|emission)", r"folded into its coefficients"),
    (r"shapes: length|groups\[|instances: length", r"instances expanded into objects"),
]

@pytest.mark.parametrize("row", corpus_params("mitsuba-3"))
def test_mitsuba3_through_luxcore_loses_only_what_it_reports(row, tmp_path):
    try:
        scene = sceneport.read(entry_path(row))
    except sceneport.SceneError as e:
        pytest.skip(f"the Mitsuba reader does not read this scene: {e}")
    middle = sceneport.write(scene, tmp_path / "mid", "luxcore")
    converted = sceneport.read(middle.main_file, "luxcore")
    assert [str(d) for d in converted.diagnostics if d.code == "unused-parameter"] == []
    back = sceneport.write(converted, tmp_path / "back", "mitsuba-3")
    final = sceneport.read(back.main_file, "mitsuba-3")
    messages = [d.message for d in middle.diagnostics] + [d.message for d in back.diagnostics]
    unexplained = []
    for difference in diff(scene, final):
        reasons = [why for field, why in EXPLAINED if re.search(field, difference)]
        if not reasons or not any(re.search(r, m) for r in reasons for m in messages):
            unexplained.append(difference)
    assert unexplained == [], f"not announced by the writers: {unexplained[:5]}; messages: {messages}"


_MITSUBA_RENDER = r"""
import sys, numpy as np
import mitsuba as mi
mi.set_variant("scalar_rgb")
scene = mi.load_file(sys.argv[1])
img = np.asarray(mi.render(scene, spp=int(sys.argv[3]), seed=int(sys.argv[4])), dtype=np.float32)
np.save(sys.argv[2], img[..., :3])
"""


def render_mitsuba(xml, out_npy, spp, seed=0) -> np.ndarray:
    p = subprocess.run([sys.executable, "-c", _MITSUBA_RENDER, str(xml), str(out_npy), str(spp), str(seed)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    return np.load(out_npy)


LUXCORE_TO_MITSUBA_GAPS: dict[str, str] = {
    # (luxcore/media__media: Mitsuba was 21% brighter in the mean of the
    # clamped 16-spp images, 0.144 vs 0.118. Not a conversion error: LuxCore's
    # estimate is the noisier one and clamping takes more from it. Unclamped
    # means agree within 1.5% at 64 and 1024 spp (0.1415 vs 0.1398, 0.1408 vs
    # 0.1387); the clamped ones only close slowly (0.120 vs 0.131 at 256 spp).
    # Media checked by rendering in test_luxcore_media.py.)
    # (luxcore/simple-mat__simple-mat: Mitsuba 8% brighter clamped at 16 spp,
    # mostly the same clamping effect: unclamped and away from the emitters
    # Mitsuba is 1% darker at 16 spp, 4.6% darker at 1024 spp. Its mix of null
    # and a matte by the png's alpha is converted as LuxCore defines it;
    # LuxCore renders that mix darker than its definition where alpha is
    # between 0 and 1: test_alpha_channel_mix_amount_half_renders_like_luxcore.)
}


def luxcore_rows():
    out = []
    for p in corpus_params("luxcore"):
        row = p.values[0]
        marks = list(p.marks)
        if row is not None and row["path"] in LUXCORE_TO_MITSUBA_GAPS:
            marks.append(pytest.mark.xfail(reason=LUXCORE_TO_MITSUBA_GAPS[row["path"]], strict=False))
        out.append(pytest.param(row, marks=marks, id=p.id))
    return out


def emitters_seen(scene, tmp_path) -> np.ndarray:
    """Where an emitter is seen directly (Mitsuba with max_depth 1 shows
    nothing else), widened by a pixel for the pixel filter and LuxCore's
    one-row shift; rows as in `align_to_pbrt`'s second image."""
    s = small(scene, WIDTH, 4)
    s.options.integrator.max_depth = 0
    out = sceneport.write(s, tmp_path / "mi-emitters", "mitsuba-3")
    lit = render_mitsuba(out.main_file, tmp_path / "emitters.npy", 4).max(-1) > 0
    grown = lit.copy()
    grown[1:] |= lit[:-1]
    grown[:-1] |= lit[1:]
    grown[:, 1:] |= lit[:, :-1]
    grown[:, :-1] |= lit[:, 1:]
    return grown[:-1]


@pytest.mark.render
@pytest.mark.parametrize("row", luxcore_rows())
def test_luxcore_scene_in_mitsuba3_renders_like_luxcore(row, tmp_path):
    if importlib.util.find_spec("mitsuba") is None:
        pytest.skip("mitsuba not installed")
    require_pyluxcore()
    scene = small(sceneport.read(entry_path(row)), WIDTH, SPP)
    # LuxCore's variance clamping darkens by design; Mitsuba has none
    scene.options.params.pop("luxcore:path.clamping.variance.maxvalue", None)
    # LuxCore's single scattering (its media default, announced by the reader)
    # has no Mitsuba equivalent: both render multiple scattering
    for medium in scene.media.values():
        medium.single_scattering = False
    lux_a, _ = render_luxcore(scene, tmp_path / "lux-a", WIDTH, SPP, seed=1)
    lux_b, _ = render_luxcore(scene, tmp_path / "lux-b", WIDTH, SPP, seed=2)
    out = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    mi_img = render_mitsuba(out.main_file, tmp_path / "mi.npy", SPP)
    assert mi_img.shape == lux_a.shape
    c = lambda a: np.minimum(a, 1.0)  # noqa: E731 (visible emitters saturate, as on a display)
    noise = mean_abs_diff(c(lux_a), c(lux_b))
    err = mean_abs_diff(*align_to_pbrt(c(lux_a), c(mi_img)))
    print(f"{row['path']}: err {err:.4f} noise {noise:.4f} ({err / max(noise, 1e-9):.2f}x); "
          f"mean LuxCore {c(lux_a).mean((0, 1)).round(4)} Mitsuba {c(mi_img).mean((0, 1)).round(4)}")
    assert err <= 2.5 * noise + 3e-3
    # brightness: the mean luminance, within 5%, or 15% where the Mitsuba
    # writer announced an approximation (e.g. LuxCore glossy2 as roughplastic).
    # Unclamped, over the pixels that see no emitter: the mean of a clamped
    # image depends on the noise, and LuxCore's is the noisier (media__media:
    # clamped means 0.118 vs 0.144 at 16 spp, 0.120 vs 0.131 at 256 spp, while
    # the unclamped means agree within 1.5% at 64 and 1024 spp)
    no_emitter = ~emitters_seen(scene, tmp_path)
    lum = lambda a: float((a[no_emitter] @ [0.2126, 0.7152, 0.0722]).mean())  # noqa: E731
    # Caustics make that mean noisy: the two LuxCore seeds say by how much.
    lux_al, mi_al = align_to_pbrt(lux_a, mi_img)
    shift = abs(lum(mi_al) - lum(lux_al)) / lum(lux_al)
    seed_shift = abs(lum(align_to_pbrt(lux_b, mi_img)[0]) - lum(lux_al)) / lum(lux_al)
    approximated = [d.message for d in out.diagnostics if d.code == "approximated" and d.severity == "warning"]
    print(f"  mean shift {shift:.3f} (seed to seed {seed_shift:.3f}); approximations: {approximated}")
    assert shift <= (0.15 if approximated else 0.05) + 2 * seed_shift


# A card whose material is LuxCore's mix of `null` and a textured matte, the
# amount being the alpha channel of an RGBA png (as luxcore/simple-mat), in
# front of a grey wall: three bands of alpha 0, 128 and 255.
_ALPHA_SCN = """scene.camera.lookat.orig = 0 -5 1
scene.camera.lookat.target = 0 0 1
scene.camera.up = 0 0 1
scene.camera.fieldofview = 40
scene.textures.col.type = imagemap
scene.textures.col.file = rgba.png
scene.textures.alp.type = imagemap
scene.textures.alp.file = rgba.png
scene.textures.alp.channel = alpha
scene.materials.nullmat.type = null
scene.materials.tex.type = matte
scene.materials.tex.kd = col
scene.materials.mix.type = mix
scene.materials.mix.amount = alp
scene.materials.mix.material1 = nullmat
scene.materials.mix.material2 = tex
scene.materials.wall.type = matte
scene.materials.wall.kd = 0.5 0.5 0.5
scene.materials.light.type = matte
scene.materials.light.kd = 0 0 0
scene.materials.light.emission = 5 5 5
scene.shapes.card.type = inlinedmesh
scene.shapes.card.vertices = -1 0 0  1 0 0  1 0 2  -1 0 2
scene.shapes.card.faces = 0 1 2  0 2 3
scene.shapes.card.uvs = 0 1  1 1  1 0  0 0
scene.objects.card.shape = card
scene.objects.card.material = mix
scene.shapes.wall.type = inlinedmesh
scene.shapes.wall.vertices = -4 2 -3  4 2 -3  4 2 5  -4 2 5
scene.shapes.wall.faces = 0 1 2  0 2 3
scene.objects.wall.shape = wall
scene.objects.wall.material = wall
scene.shapes.light.type = inlinedmesh
scene.shapes.light.vertices = -1.5 -3 3.5  1.5 -3 3.5  1.5 -2 3.5  -1.5 -2 3.5
scene.shapes.light.faces = 0 2 1  0 3 2
scene.objects.light.shape = light
scene.objects.light.material = light
"""


def _alpha_bands(tmp_path, spp=64):
    """Mean red of the middle of each alpha band (0, 128, 255), LuxCore and
    Mitsuba 3, rendered from the same LuxCore file."""
    from PIL import Image
    if importlib.util.find_spec("mitsuba") is None:
        pytest.skip("mitsuba not installed")
    lux = require_pyluxcore()
    rgba = np.zeros((6, 6, 4), np.uint8)
    rgba[..., :3] = (200, 100, 50)
    rgba[..., 3] = [0, 0, 128, 128, 255, 255]
    Image.fromarray(rgba, "RGBA").save(tmp_path / "rgba.png")
    (tmp_path / "a.scn").write_text(_ALPHA_SCN)
    (tmp_path / "a.cfg").write_text("scene.file = a.scn\nfilm.width = 32\nfilm.height = 24\n"
                                    + "".join(f"path.pathdepth.{k} = 8\n" for k in ("total", "diffuse", "glossy",
                                                                                   "specular")))
    lux_img = lux.render(str(tmp_path / "a.cfg"), spp=spp, seed=1).image
    out = sceneport.write(sceneport.read(tmp_path / "a.cfg"), tmp_path / "mi", "mitsuba-3")
    mi_img = render_mitsuba(out.main_file, tmp_path / "mi.npy", spp)
    a, b = align_to_pbrt(lux_img, mi_img)
    # the card spans columns 7-24 at rows 3-20: two columns in the middle of each band
    bands = [(9, 11), (15, 17), (21, 23)]
    return ([float(a[5:18, c0:c1, 0].mean()) for c0, c1 in bands],
            [float(b[5:18, c0:c1, 0].mean()) for c0, c1 in bands])


@pytest.mark.render
def test_alpha_channel_mix_amount_ends_render_like_luxcore(tmp_path):
    """LuxCore reads a float texture's `channel alpha` as the stored alpha
    byte / 255, without its gamma (slg/imagemap/imagemap.h: the u_char
    4-channel ReverseGammaCorrection skips c[3]; imagemap.cpp SelectChannel
    picks it after), and `mix` amount weights material2
    (slg/materials/mixmat.cpp): the cut-out (alpha 0) shows the wall, alpha
    255 the card, as in the Mitsuba 3 conversion (blendbsdf weight = alpha).
    Measured (64 spp, red, alpha 0 / 0.5 / 1): LuxCore 0.0312, 0.0395,
    0.0957; Mitsuba 0.0310, 0.0656, 0.0962. With the wall at 0.031 behind,
    LuxCore's half-alpha card reflects 0.048, Mitsuba's 0.100: alpha^2 against
    alpha (the next test)."""
    lux, mi = _alpha_bands(tmp_path)
    print("LuxCore", np.round(lux, 4), "Mitsuba", np.round(mi, 4))
    assert lux[2] > 1.5 * lux[0]  # the card shows where alpha is 1, the wall where it is 0
    assert abs(lux[0] / mi[0] - 1) <= 0.08 and abs(lux[2] / mi[2] - 1) <= 0.08
    # the reader says that LuxCore renders alpha between 0 and 1 darker (next test)
    said = [d for d in sceneport.read(tmp_path / "a.cfg").diagnostics if "mix with null darker" in d.message]
    assert len(said) == 1


@pytest.mark.render
@pytest.mark.xfail(strict=False, reason="LuxCore's own bias: where alpha is 0.5 it lights the card as alpha^2 "
                   "(it passes through with probability 1 - alpha, then its light sampling evaluates the whole mix, "
                   "alpha x matte, again: slg/scene/scene.cpp Intersect, slg/materials/mixmat.cpp Evaluate; its "
                   "bsdf sampling, which reuses the pass-through number, picks the matte always and is not "
                   "darkened): red 0.040 vs Mitsuba 0.066 (alpha x matte, the mix's definition)")
def test_alpha_channel_mix_amount_half_renders_like_luxcore(tmp_path):
    lux, mi = _alpha_bands(tmp_path)
    print("LuxCore", np.round(lux, 4), "Mitsuba", np.round(mi, 4))
    assert abs(lux[1] / mi[1] - 1) <= 0.08


@pytest.mark.render
def test_tungsten_cornell_box_lights_alike_in_luxcore_and_mitsuba(tmp_path):
    """tungsten/cornell-box converted to LuxCore rendered 7-9% darker than
    converted to Mitsuba 3 in docs/verify (clamped means). All of it is the
    light's own pixels: the light is a quad on the ceiling seen almost
    edge-on (under a pixel row high at 48 px), which LuxCore (box filter
    0.5, forced by verify/luxcore.py) draws
    in one row and Mitsuba (the scene's tent filter) spreads over three,
    and clamping at 1 keeps more of the spread one. Away from the light the
    emission agrees: measured (48 px, 64 spp) 0.994 clamped and unclamped,
    1.001 at 256 spp."""
    if importlib.util.find_spec("mitsuba") is None:
        pytest.skip("mitsuba not installed")
    require_pyluxcore()
    rows = [r for r in corpus_entries("tungsten") if r["path"] == "tungsten/cornell-box"]
    if not rows:
        pytest.skip(f"tungsten/cornell-box not found in the corpus at {CORPUS}")
    scene = small(sceneport.read(entry_path(rows[0])), WIDTH, SPP)
    lux_a, _ = render_luxcore(scene, tmp_path / "lux-a", WIDTH, SPP, seed=1)
    lux_b, _ = render_luxcore(scene, tmp_path / "lux-b", WIDTH, SPP, seed=2)
    out = sceneport.write(scene, tmp_path / "mi", "mitsuba-3")
    mi_img = render_mitsuba(out.main_file, tmp_path / "mi.npy", SPP)
    no_emitter = ~emitters_seen(scene, tmp_path)
    assert no_emitter.mean() > 0.9
    lum = lambda a: float((np.minimum(a, 1.0)[no_emitter] @ [0.2126, 0.7152, 0.0722]).mean())  # noqa: E731
    lux_al, mi_al = align_to_pbrt(lux_a, mi_img)
    seed_shift = abs(lum(align_to_pbrt(lux_b, mi_img)[0]) / lum(lux_al) - 1)
    print(f"away from the light: LuxCore {lum(lux_al):.4f} Mitsuba {lum(mi_al):.4f} (seeds {seed_shift:.3f})")
    assert abs(lum(mi_al) / lum(lux_al) - 1) <= 0.03 + 2 * seed_shift


_POWERED = {
    "area": """scene.materials.l.type = matte
scene.materials.l.kd = 0 0 0
scene.materials.l.emission = 1 0.5 0.25
scene.materials.l.emission.gain = 2 2 2
scene.materials.l.emission.power = 50
scene.materials.l.emission.efficiency = 1
scene.shapes.q.type = inlinedmesh
scene.shapes.q.vertices = 0.5 -0.1 1  0.7 -0.1 1  0.7 0.1 1  0.5 0.1 1
scene.shapes.q.faces = 0 2 1  0 3 2
scene.objects.q.shape = q
scene.objects.q.material = l
""",
    "point": """scene.lights.l.type = point
scene.lights.l.position = 0.6 0 1
scene.lights.l.color = 1 0.5 0.25
scene.lights.l.gain = 2 2 2
scene.lights.l.power = 50
scene.lights.l.efficiency = 1
""",
    "spot": """scene.lights.l.type = spot
scene.lights.l.position = 0.6 0 1
scene.lights.l.target = 0 0 0
scene.lights.l.coneangle = 40
scene.lights.l.conedeltaangle = 5
scene.lights.l.color = 1 0.5 0.25
scene.lights.l.gain = 2 2 2
scene.lights.l.power = 50
scene.lights.l.efficiency = 1
""",
}


@pytest.mark.render
@pytest.mark.parametrize("kind", sorted(_POWERED))
def test_power_specified_luxcore_light_keeps_its_brightness(kind, tmp_path):
    """A LuxCore emitter given by power emits colour*gain*P*eff/(Y(colour)*k)
    (slg/materials/material.cpp, slg/lights/pointlight.cpp, spotlight.cpp);
    pbrt-v4's (canonical) power has no 1/Y. Before, the gain was lost
    (LuxCore -> LuxCore 0.5x) and Mitsuba was 0.047x (point), 0.57x (spot),
    0.59x (area). Measured now (16 px, 64 spp): LuxCore rewritten within
    0.1%, Mitsuba +0.3% (point), -4% (spot: its linear falloff), +0.4% (area)."""
    from test_luxcore_helpers import GREY_PLANE_SCN
    if importlib.util.find_spec("mitsuba") is None:
        pytest.skip("mitsuba not installed")
    lux = require_pyluxcore()
    (tmp_path / "p.scn").write_text(GREY_PLANE_SCN + _POWERED[kind])
    (tmp_path / "p.cfg").write_text("scene.file = p.scn\nfilm.width = 16\nfilm.height = 16\n")
    original = lux.render(str(tmp_path / "p.cfg"), spp=64, seed=1).image.mean()
    scene = sceneport.read(tmp_path / "p.cfg")
    scene.options.sampler.spp = 64
    rewritten = lux.render(sceneport.write(scene, tmp_path / "lux", "luxcore").main_file, spp=64, seed=1).image.mean()
    mi = render_mitsuba(sceneport.write(scene, tmp_path / "mi", "mitsuba-3").main_file, tmp_path / "mi.npy", 64).mean()
    print(f"{kind}: LuxCore {original:.4f}, rewritten {rewritten:.4f}, Mitsuba {mi:.4f}")
    assert abs(rewritten / original - 1) <= 0.02
    assert abs(mi / original - 1) <= (0.08 if kind == "spot" else 0.03)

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
from conftest import corpus_params, entry_path
from test_luxcore_helpers import align_to_pbrt, mean_abs_diff, render_luxcore, require_pyluxcore, small
from modeldiff import diff

WIDTH, SPP = 48, 16

# (difference, the diagnostic of the LuxCore write that announces it)
EXPLAINED = [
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
    messages = [d.message for d in middle.diagnostics]
    unexplained = []
    for difference in diff(scene, final):
        reasons = [why for field, why in EXPLAINED if re.search(field, difference)]
        if not reasons or not any(re.search(r, m) for r in reasons for m in messages):
            unexplained.append(difference)
    assert unexplained == [], f"not announced by the LuxCore write: {unexplained[:5]}; messages: {messages}"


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


LUXCORE_TO_MITSUBA_GAPS = {
    # Was 2.1x noise, Mitsuba 2x brighter: LuxCore scattered once only
    # (multiscattering 0, its default; slg/volumes/homogenous.cpp), now
    # rendered multiply on both sides. Measured after (48 px, 16 spp): 0.95x
    # noise, Mitsuba still 21% brighter (mean 0.144 vs 0.118): not understood
    # yet (path depth counting of volume events is a suspect).
    "luxcore/media__media": "0.95x noise but Mitsuba 21% brighter (mean 0.144 vs 0.118) once both scatter "
                            "multiply; the rest is not understood yet",
    # The mix amount is the alpha channel of rgba.png (channel "alpha"), now
    # written for Mitsuba as a grey linear file of that channel. Measured
    # (48 px, 16 spp, mean luminance): LuxCore 0.1545; Mitsuba with the alpha
    # 0.167, with amount 1 everywhere 0.158, with 1 - alpha 0.165, with the
    # colour's mean 0.160. Premultiplying the colour by alpha changes nothing.
    # How LuxCore reads that channel is not found yet.
    "luxcore/simple-mat__simple-mat": "mix amount from the image's alpha channel: Mitsuba 8% brighter than "
                                      "LuxCore (0.167 vs 0.1545 mean luminance); LuxCore's reading of the "
                                      "alpha channel is not understood yet",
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
    # writer announced an approximation (e.g. LuxCore glossy2 as roughplastic)
    lum = lambda a: float((c(a).reshape(-1, 3) @ [0.2126, 0.7152, 0.0722]).mean())  # noqa: E731
    shift = abs(lum(mi_img) - lum(lux_a)) / lum(lux_a)
    approximated = [d.message for d in out.diagnostics if d.code == "approximated" and d.severity == "warning"]
    print(f"  mean shift {shift:.3f}; approximations: {approximated}")
    assert shift <= (0.15 if approximated else 0.05)

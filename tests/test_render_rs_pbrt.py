"""Rendering with rs_pbrt (a pbrt-v3 port): conversions look like their sources.

Bounds are set from the noise: rs_pbrt has no seed, so the noise level of a
comparison is measured as the difference between two unbiased samplers
(halton and independent) on the same scene at the same resolution and spp
(`renderers.noise_floor`). A conversion that is right differs from the
original by about that much; a wrong one (a mirrored camera, a lost light,
a wrong roughness remap) by many times more.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_params, entry_path
from renderers import (express_reverse_orientation_for_rs_pbrt, mean_abs_diff, mean_rgb, read_png_linear,
                       render_rs_pbrt, require_rs_pbrt)

pytestmark = pytest.mark.render

WIDTH, SPP = 40, 16


def small(scene, width=WIDTH, spp=SPP, sampler="halton", height=None):
    """A copy of `scene` with a small film and few samples."""
    s = copy.copy(scene)
    s.options = copy.deepcopy(scene.options)
    f = s.options.film
    if height is None:
        height = max(1, round(width * f.height / f.width))
    f.width, f.height, f.crop = width, height, None
    s.options.sampler.kind, s.options.sampler.spp = sampler, spp
    return s


def render_v3(scene, workdir: Path, **kw) -> np.ndarray:
    # rs_pbrt ignores ReverseOrientation on disks, spheres and cylinders
    # (killeroo-gold's downward disk light then shines up: 20x too dark).
    scene = express_reverse_orientation_for_rs_pbrt(scene)
    out = sceneport.write(small(scene, **kw), workdir, "pbrt-v3", force=True, renderer="rs_pbrt")
    return render_rs_pbrt(Path(out.main_file), workdir)


def noise(scene, workdir: Path, **kw) -> float:
    a = render_v3(scene, workdir / "halton", sampler="halton", **kw)
    # halton vs independent: halton vs sobol was measured to understate the
    # noise (docs/rs_pbrt-notes.md).
    b = render_v3(scene, workdir / "independent", sampler="independent", **kw)
    return mean_abs_diff(a, b)


@pytest.mark.parametrize("row", corpus_params("pbrt-v3"))
def test_v3_to_v4_and_back_renders_like_the_original(row, tmp_path):
    require_rs_pbrt()
    original = sceneport.read(entry_path(row))
    v4 = sceneport.write(original, tmp_path / "v4", "pbrt-v4")
    back = sceneport.read(sceneport.write(sceneport.read(v4.main_file), tmp_path / "v3", "pbrt-v3", renderer="rs_pbrt").main_file)
    reported = [d.message for d in v4.diagnostics if d.code in ("approximated", "dropped")]

    img_orig = render_v3(original, tmp_path / "r-orig")
    img_back = render_v3(back, tmp_path / "r-back")
    floor = noise(original, tmp_path / "noise")
    err = mean_abs_diff(img_back, img_orig)
    ratio = float(np.abs(mean_rgb(img_back) - mean_rgb(img_orig)).max() / max(mean_rgb(img_orig).max(), 1e-3))
    print(f"{row['path']}: mean abs diff {err:.5f}, noise {floor:.5f}, mean shift {ratio:.3f}, "
          f"approximations: {reported}")
    if img_orig.mean() < 0.002:
        pytest.skip(f"{row['path']} renders black in rs_pbrt's 8-bit output at this size: nothing to compare")
    if not reported:
        assert err <= 2 * floor + 1e-3
    else:
        # What pbrt-v4 cannot hold (plastic's Ks scale, direct lighting) changes
        # the look; it must stay a local change of the same scene.
        assert err <= 6 * floor + 0.01
        assert ratio < 0.25


REFERENCED = [r for r in corpus_params("pbrt-v4")
              if r.values[0] is not None and (CORPUS / r.values[0]["path"] / "reference" / "pbrt-v4.png").exists()]


# Known gaps, measured (mean rgb of the rs_pbrt render vs the reference); each
# is an open item of issue 2's note. Not strict: a fix turns them green.
KNOWN_GAPS = {
    "bitterli/volumetric-caustic.pbrt-v4": "caustics through a medium are too noisy at 16 spp for the mean "
                                           "to settle (measured -15% in red)",
}


def _with_gaps(params):
    out = []
    for p in params:
        row = p.values[0]
        if row is not None and row["path"] in KNOWN_GAPS:
            p = pytest.param(row, id=p.id, marks=pytest.mark.xfail(reason=KNOWN_GAPS[row["path"]], strict=False))
        out.append(p)
    return out


@pytest.mark.parametrize("row", _with_gaps(REFERENCED or corpus_params("pbrt-v4")))
def test_v4_to_v3_matches_the_pbrt_v4_reference(row, tmp_path):
    require_rs_pbrt()
    ref_png = CORPUS / row["path"] / "reference" / "pbrt-v4.png"
    ref = read_png_linear(ref_png)
    h, w = ref.shape[:2]
    scene = sceneport.read(entry_path(row))
    if scene.media and scene.options.integrator.kind == "bdpt":
        # rs_pbrt's bdpt is biased in media (a colour shift of about 20%,
        # FORMAT-FACTS.md); its volpath is the unbiased reference here.
        scene.options.integrator.kind = "volpath"
    spp = 16
    img = render_v3(scene, tmp_path / "r", width=w, height=h, spp=spp)
    floor = noise(scene, tmp_path / "noise", width=w, height=h, spp=spp)
    err = mean_abs_diff(img, ref)
    shift = np.abs(mean_rgb(img) - mean_rgb(ref))
    print(f"{row['path']}: mean abs diff to reference {err:.4f}, noise at {spp} spp {floor:.4f}, "
          f"mean rgb {mean_rgb(img).round(3)} vs {mean_rgb(ref).round(3)}")
    assert img.shape == ref.shape
    # The reference has 512+ spp, so its own noise is small: the noise of the
    # comparison is that of our 16-spp render (about `floor`/sqrt(2)). RGB
    # rendering against pbrt-v4's spectral one and the 8-bit clamped PNGs add
    # a small bias, allowed as 0.02 in linear units.
    assert err <= 2 * floor + 0.02
    assert float(shift.max()) <= 0.1 * float(mean_rgb(ref).max()) + 0.01

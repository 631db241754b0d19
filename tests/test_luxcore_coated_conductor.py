"""pbrt-v4's coated conductor in LuxCore: LuxCore has no dielectric layer
over a metal, so the writer gives metal2 the whole smooth stack's
normal-incidence reflectance (as the Mitsuba 3 writer does). Checked against
the analytic layered stack (tests/test_mitsuba_gaps.py `_coated_stack`)."""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from test_luxcore_helpers import require_pyluxcore
from sceneport.formats.pbrt.spectra_data import METAL_RGB
from test_mitsuba_gaps import _coated_stack, _fresnel_conductor


N_PX = 32


def _render_sphere(lux, folder, material: str):
    """LuxCore's render of a smooth sphere of `material` (pbrt-v4 syntax)
    under a white sky, seen orthographically, and the conversion's result."""
    folder.mkdir()
    src = folder / "scene.pbrt"
    src.write_text(f"""LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic"
Film "rgb" "integer xresolution" [ {N_PX} ] "integer yresolution" [ {N_PX} ]
PixelFilter "box"
Sampler "independent" "integer pixelsamples" [ 64 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material {material}
Shape "sphere" "float radius" [ 1 ]
""")
    result = sceneport.write(sceneport.read(src), folder / "out", "luxcore")
    return lux.render(result.main_file, spp=64, seed=1).image[..., :3], result


def _relative_error(img, reflectance) -> float:
    """Per-pixel mean abs relative difference from `reflectance(mu)` (one
    channel's function of the view cosine) over the sphere's inner disk."""
    c = (np.arange(N_PX) + 0.5) / N_PX * 2 - 1
    x, y = np.meshgrid(c, c)
    # 0.85, not 0.9: LuxCore's image sits one pixel lower (FORMAT-FACTS.md)
    inside = x ** 2 + y ** 2 < 0.85 ** 2
    mu = np.sqrt(1 - (x ** 2 + y ** 2)[inside])
    want = np.stack([reflectance(mu, i) for i in range(3)], -1)
    return float(np.abs(img[inside] - want).mean() / want.mean())


@pytest.mark.render
@pytest.mark.parametrize("metal, eta_k", [
    ("Au", '"spectrum {p}eta" "metal-Au-eta" "spectrum {p}k" "metal-Au-k"'),
    ("Cu", '"spectrum {p}eta" "metal-Cu-eta" "spectrum {p}k" "metal-Cu-k"'),  # pbrt-v4's default conductor
])
def test_coated_conductor_sphere_under_a_white_sky_matches_the_layered_stack(tmp_path, metal, eta_k):
    """The converted coated sphere shows at each pixel the stack's reflectance
    at that pixel's view angle, up to LuxCore's own metal2 error: LuxCore's
    bare metal2 is itself 4% off the exact conductor Fresnel here (measured
    with the uncoated sphere in this test), so the coated one must be within
    that plus 3%, and closer than the old conversion (metal2 without its coat,
    which the bare sphere renders). Measured: Au 6.5% (LuxCore's bare Au 4.0%
    off its own Fresnel), Cu 5.1% (3.2%); the old conversion 12.9% / 14.5%."""
    lux = require_pyluxcore()
    n, k = (np.array(v) for v in METAL_RGB[metal])
    bare_img, _ = _render_sphere(lux, tmp_path / "bare", '"conductor" ' + eta_k.format(p=""))
    own = _relative_error(bare_img, lambda mu, i: _fresnel_conductor(mu, n[i], k[i]))
    img, result = _render_sphere(lux, tmp_path / "coated", '"coatedconductor" ' + eta_k.format(p="conductor."))
    assert any("coated stack" in d.message for d in result.diagnostics), [d.message for d in result.diagnostics]
    err = _relative_error(img, lambda mu, i: _coated_stack(mu, n[i], k[i]))
    # the old conversion: the uncoated metal2, which the bare sphere renders
    old = _relative_error(bare_img, lambda mu, i: _coated_stack(mu, n[i], k[i]))
    print(f"coated {metal} in LuxCore: {err:.4f} off the stack; LuxCore's bare metal2 {own:.4f} off its Fresnel, "
          f"the uncoated metal2 {old:.4f} off the stack")
    assert err < own + 0.03, (err, own)
    assert err < old, (err, old)

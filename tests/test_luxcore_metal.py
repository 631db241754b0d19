"""Metals given in pbrt-v4 (named eta/k spectra, or RGB eta/k) render in
LuxCore with the colour they have in a Fresnel-conductor renderer.

The reference is Mitsuba 3 (scalar_rgb) rendering the same sphere under the
same uniform white sky with its own conductor presets (Au, Cu, Al): Mitsuba's
RGB conversion of the spectral tables is the one sceneport uses
(formats/pbrt/spectra_data.py), and its conductor is pbrt-v4's (exact
Fresnel, GGX). The centre of the sphere is compared: there the sky is seen
near normal incidence, so the colour is the metal's F0.
"""

from __future__ import annotations

import numpy as np
import pytest

import sceneport
from test_luxcore_helpers import render_luxcore, require_pyluxcore

SIZE, SPP = 32, 64
METALS = {"gold": "Au", "copper": "Cu", "aluminium": "Al"}

PBRT = """LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 24 ]
Film "rgb" "integer xresolution" [ {size} ] "integer yresolution" [ {size} ] "string filename" "m.exr"
Sampler "independent" "integer pixelsamples" [ {spp} ]
Integrator "path" "integer maxdepth" [ 5 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material "conductor" {params} "float roughness" [ {alpha} ] "bool remaproughness" false
Shape "sphere" "float radius" [ 1 ]
"""


def centre(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    return img[h // 2 - 4:h // 2 + 4, w // 2 - 4:w // 2 + 4].reshape(-1, 3).mean(axis=0)


_MITSUBA = r"""
import json, sys
import numpy as np
import mitsuba as mi
mi.set_variant("scalar_rgb")
metal, alpha, size, spp = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
bsdf = {"type": "conductor", "material": metal} if alpha == 0 else \
    {"type": "roughconductor", "material": metal, "distribution": "ggx", "alpha": alpha}
scene = mi.load_dict({
    "type": "scene", "integrator": {"type": "path", "max_depth": 6},
    "sensor": {"type": "perspective", "fov": 24, "fov_axis": "smaller",
               "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
               "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
               "sampler": {"type": "independent", "sample_count": spp}},
    "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [1, 1, 1]}},
    "ball": {"type": "sphere", "radius": 1.0, "bsdf": bsdf},
})
img = np.asarray(mi.render(scene), dtype=np.float64)
h, w = img.shape[:2]
print(json.dumps(img[h // 2 - 4:h // 2 + 4, w // 2 - 4:w // 2 + 4].reshape(-1, 3).mean(axis=0).tolist()))
"""


def mitsuba_centre(metal: str, alpha: float) -> np.ndarray:
    """Mitsuba's render, in a process of its own: Mitsuba 3.9 and pyluxcore
    2.11 in one process abort ("free(): invalid pointer", measured)."""
    import json
    import subprocess
    import sys
    import importlib.util
    if importlib.util.find_spec("mitsuba") is None:  # not imported here: see above
        pytest.skip("mitsuba not installed")
    p = subprocess.run([sys.executable, "-c", _MITSUBA, metal, str(alpha), str(SIZE), str(SPP)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return np.array(json.loads(p.stdout.strip().splitlines()[-1]))


CASES = [(name, alpha, form) for name in METALS for alpha in (0.0, 0.2) for form in ("named", "rgb")]


@pytest.mark.render
@pytest.mark.parametrize("name,alpha,form", CASES, ids=[f"{n}-a{a}-{f}" for n, a, f in CASES])
def test_metal_sphere_colour_in_luxcore(name, alpha, form, tmp_path):
    require_pyluxcore()
    from sceneport.formats.pbrt.spectra_data import METAL_RGB
    m = METALS[name]
    if form == "named":
        params = f'"spectrum eta" "metal-{m}-eta" "spectrum k" "metal-{m}-k"'
    else:
        eta, k = METAL_RGB[m]
        params = f'"rgb eta" [ {eta[0]} {eta[1]} {eta[2]} ] "rgb k" [ {k[0]} {k[1]} {k[2]} ]'
    src = tmp_path / "metal.pbrt"
    src.write_text(PBRT.format(size=SIZE, spp=SPP, params=params, alpha=alpha))
    scene = sceneport.read(src)
    img, r = render_luxcore(scene, tmp_path / "lux", SIZE, SPP)
    assert r.warnings() == []
    lux = centre(img)
    ref = mitsuba_centre(m, alpha)
    rel = np.abs(lux - ref) / ref
    print(f"{name} alpha {alpha} ({form}): LuxCore {lux.round(4)} Mitsuba {ref.round(4)} rel {rel.round(3)}")
    # the colour: every channel within 5% and the channel order of the metal kept
    assert rel.max() < 0.05
    assert list(np.argsort(lux)) == list(np.argsort(ref)) or np.ptp(ref) < 0.02

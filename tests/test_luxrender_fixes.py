"""LuxRender v1 reader fixes: the sky below the horizon, and a converted
corpus scene rendering in rs_pbrt without a negative radiance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sceneport
from sceneport.scene import lights as L

_SKY_LXS = """LookAt 0 0 1  0 1 1  0 0 1
Camera "perspective" "float fov" [40]
Film "fleximage" "integer xresolution" [8] "integer yresolution" [8]
WorldBegin
LightSource "{kind}" "vector sundir" [0 0.5 0.8]
WorldEnd
"""


def test_luxrender_skies_repeat_the_horizon_below_it(tmp_path):
    """lux lights/sky.cpp clamps the view angle at the horizon: below it the
    sky is the horizon's colour, not black (SkyLight.below_horizon)."""
    for kind in ("sky", "sunsky", "sky2", "sunsky2"):
        (tmp_path / f"{kind}.lxs").write_text(_SKY_LXS.format(kind=kind))
        scene = sceneport.read(str(tmp_path / f"{kind}.lxs"))
        skies = [lt for lt in scene.lights if isinstance(lt, L.SkyLight)]
        assert len(skies) == 1, kind
        assert skies[0].below_horizon == "horizon", kind


def test_fullcornell_converted_to_pbrt_v3_renders_in_rs_pbrt_without_negative_radiance(tmp_path):
    """Its green "substrate" takes Ks from a 1009x953 image; pbrt-v3 would
    Lanczos-resample it to powers of two, ringing above 1 and making
    FresnelBlend's (1 - Rs) negative: rs_pbrt panicked (path.rs:138) before
    the texture pass wrote such images already resized (passes/textures.py
    POW2_TARGETS)."""
    import pytest
    from conftest import CORPUS
    from renderers import render_rs_pbrt, require_rs_pbrt
    from test_luxcore_helpers import small
    require_rs_pbrt()
    src = CORPUS / "luxrender-testsuite/fullcornell-path/fullcornell-path.lxs"
    if not src.exists():
        pytest.skip(f"corpus scene not found: {src}")
    scene = sceneport.read(str(src))
    out = sceneport.write(small(scene, 16, 4), str(tmp_path / "pbrt"), "pbrt-v3", renderer="rs_pbrt")
    work = tmp_path / "work"
    work.mkdir()
    img = render_rs_pbrt(Path(out.main_file), work)  # raises with rs_pbrt's log on a panic
    assert np.isfinite(img).all() and img.mean() > 0

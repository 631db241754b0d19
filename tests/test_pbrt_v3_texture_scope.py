"""pbrt-v3 keeps named textures in the graphics state (api.cpp
pbrtAttributeEnd restores it), so a texture written inside AttributeBegin
for its own transform is gone after AttributeEnd: the writer scopes only the
CTM there."""

from __future__ import annotations

from pathlib import Path


import sceneport

FIXTURE = Path(__file__).parent / "fixtures" / "battery" / "planar-texture-v4.pbrt"


def test_texture_with_its_own_frame_survives_in_pbrt_v3(tmp_path):
    from renderers import render_rs_pbrt, require_rs_pbrt
    require_rs_pbrt()
    out = sceneport.convert(str(FIXTURE), str(tmp_path / "v3"), "pbrt-v3", renderer="rs_pbrt")
    text = open(out.main_file).read()
    assert "TransformBegin" in text and "AttributeBegin\n    Transform" not in text
    img = render_rs_pbrt(Path(out.main_file), tmp_path / "v3")
    log = (tmp_path / "v3" / "rs_pbrt.log").read_text()
    assert "Couldn't find" not in log
    red = (img[..., 0] > 2 * img[..., 2] + 0.05).mean()  # the quad shows the texture's red checks
    assert red > 0.2, red

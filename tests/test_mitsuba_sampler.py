"""A converted scene keeps its sample count in Mitsuba 3 (whose ldsampler
rounds up to a power of two and multijitter to a product near the square)."""

from __future__ import annotations

import pytest

import sceneport

mi = pytest.importorskip("mitsuba")


@pytest.mark.parametrize("spp", [16, 24, 32, 36])
@pytest.mark.parametrize("sampler", ["halton", "zsobol", "stratified"])
def test_mitsuba3_renders_the_sample_count_of_the_source(sampler, spp, tmp_path):
    mi.set_variant("scalar_rgb")
    counts = f'"integer pixelsamples" {spp}' if sampler != "stratified" else \
        f'"integer xsamples" {spp // 4} "integer ysamples" 4'
    (tmp_path / "s.pbrt").write_text(f'Sampler "{sampler}" {counts}\nCamera "perspective"\n'
                                     'Film "rgb" "integer xresolution" 8 "integer yresolution" 8\nWorldBegin\n'
                                     'Shape "sphere"\n')
    out = sceneport.convert(str(tmp_path / "s.pbrt"), str(tmp_path / "m3"), "mitsuba-3")
    assert mi.load_file(out.main_file).sensors()[0].sampler().sample_count() == spp

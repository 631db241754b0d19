"""Scenes that use many rarely seen features at once (written for these
tests: tests/fixtures/battery) convert to every format without a crash, and
each feature a target cannot hold is named in a diagnostic."""

from __future__ import annotations

from pathlib import Path

import pytest

import sceneport
from sceneport.formats import writable

BATTERY = Path(__file__).parent / "fixtures" / "battery"


@pytest.mark.parametrize("target", writable())
@pytest.mark.parametrize("source", ["pbrt-v4-features.pbrt", "mitsuba3-features.xml"])
def test_feature_battery_converts_and_reports_what_it_loses(source, target, tmp_path):
    result = sceneport.convert(str(BATTERY / source), str(tmp_path / "out"), target)
    assert Path(result.main_file).exists()
    said = " ".join(d.message for d in result.diagnostics)
    if source.startswith("pbrt") and target != "pbrt-v4":
        # pbrt-v4 only: the g-buffer film, the measured BSDF (Mitsuba 3 reads
        # the same RGL .bsdf files); the hair BSDF where the target has none
        hairless = target in ("mitsuba-0.6", "luxcore", "luxrender")
        for feature in ("gbuffer",) + (("material-1",) if target != "mitsuba-3" else ()) + \
                (("material-2",) if hairless else ()):
            assert feature in said, f"{target}: nothing said about {feature}: {said}"
        if target != "pbrt-v3":  # pbrt-v3 has goniometric lights too
            assert "Goniometric" in said or "gonio.exr" in said, said
    if source.startswith("mitsuba"):
        assert "'aov'" in said and "pplastic" in said


def test_mitsuba_merge_shape_keeps_its_shapes():
    scene = sceneport.read(str(BATTERY / "mitsuba3-features.xml"))
    kinds = sorted(type(s).__name__ for s in scene.shapes)
    assert kinds.count("Sphere") == 2 and "Cube" in kinds  # the merged sphere and cube, and the emitter sphere
    assert scene.options.integrator.kind == "path" and scene.options.integrator.max_depth == 5  # prb, max_depth 6

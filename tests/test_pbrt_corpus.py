"""Every pbrt scene of the corpus reads, and survives write -> read."""

from __future__ import annotations

import re

import pytest

import sceneport
from conftest import corpus_params, entry_path
from modeldiff import diff

PBRT = ("pbrt-v3", "pbrt-v4")


@pytest.mark.parametrize("row", corpus_params(*PBRT))
def test_reads_without_error_or_unused_parameter(row):
    scene = sceneport.read(entry_path(row))
    assert scene.source_format == row["format"], "version detected from the content"
    unused = [str(d) for d in scene.diagnostics if d.code == "unused-parameter"]
    assert unused == []
    assert scene.shapes or scene.instances


@pytest.mark.parametrize("row", corpus_params(*PBRT))
def test_same_version_round_trip_is_exact(row, tmp_path):
    scene = sceneport.read(entry_path(row))
    result = sceneport.write(scene, tmp_path / "out", row["format"])
    again = sceneport.read(result.main_file, row["format"])
    assert diff(scene, again) == []
    assert not [d for d in again.diagnostics if d.code == "unused-parameter"]


# What a difference after v3 -> v4 -> v3 (or v4 -> v3 -> v4) may be, and the
# diagnostic of the middle write that must announce it.
EXPLAINED = [
    (r"\.specular|\.thickness|\.model", r"coateddiffuse has no specular scale|coated diffuse is written as pbrt-v3 (plastic|uber)"),
    # pbrt-v3 has no coupled coat: its Kd is the base's albedo as seen through the coat.
    (r"\.diffuse", r"coated diffuse is written as pbrt-v3 uber .* attenuated by the coat"),
    (r"options\.integrator\.(kind|max_depth)", r"direct lighting written as pbrt-v4 path|is not in pbrt-v[34]"),
    (r"materials\[.*\]", r"written as a mix of diffuse and coateddiffuse"),
    (r"lights\[\d+\]\.falloff", r"spot falloff"),
    (r"lights\[\d+\]\.(cone_angle|cone_delta)", r"of the closest cone"),
    (r"textures\[.*\]\.filter", r"filters with EWA"),
    (r"materials\['[^']+'\]: Unknown", r"has no pbrt-v4 equivalent; written as diffuse"),
    (r"lights\[\d+\]\.filename", r"resampled from equirect to equal-area"),
]


@pytest.mark.parametrize("row", corpus_params(*PBRT))
def test_cross_version_round_trip_loses_only_what_it_reports(row, tmp_path):
    src = row["format"]
    other = "pbrt-v4" if src == "pbrt-v3" else "pbrt-v3"
    scene = sceneport.read(entry_path(row))
    middle = sceneport.write(scene, tmp_path / "mid", other)
    converted = sceneport.read(middle.main_file, other)
    assert converted.source_format == other
    back = sceneport.write(converted, tmp_path / "back", src)
    final = sceneport.read(back.main_file, src)
    messages = [d.message for d in middle.diagnostics]
    for difference in diff(scene, final):
        reasons = [why for field, why in EXPLAINED if re.search(field, difference)]
        assert reasons, f"unexplained difference: {difference}"
        assert any(re.search(r, m) for r in reasons for m in messages), \
            f"{difference} is not announced by a diagnostic: {messages}"

"""Every corpus scene, of every format, converted to LuxCore loads and renders
in pyluxcore without an error or a LuxCore warning.

Tiny renders (16 px wide, 4 spp, in a child process: `luxcore_process`) to
keep CI fast: this checks that LuxCore accepts what the writer wrote (names,
value counts, files), not how the picture looks (tests/test_luxcore_render.py
compares pictures). Measured: about 0.6 s a scene, 3.5 s for the largest
(pbrt-v3-scenes/teapot-area-light).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

import sceneport
from conftest import CORPUS, corpus_params, entry_path
from test_luxcore_helpers import render_luxcore, require_pyluxcore

pytestmark = pytest.mark.render

WIDTH, SPP = 16, 4

# Scenes whose source leaves a `$name` to the command line (Mitsuba's -D)
DEFINES = {"mitsuba-data/sensor_thinlens": {"spp": str(SPP)}}

# Scenes black in their own renderer too, at any size
BLACK = {
    "pbrt-egsr/spheres": "a sphere of radius 1 about 450 units from the camera and 140 from the point light",
}


def _all_formats() -> list[str]:
    index = CORPUS / "INDEX.tsv"
    if not index.exists():
        return []
    with open(index, newline="", encoding="utf-8") as f:
        return sorted({r["format"] for r in csv.DictReader(f, delimiter="\t")})


@pytest.mark.parametrize("row", corpus_params(*_all_formats()) if _all_formats() else corpus_params("luxrender-v1"))
def test_corpus_scene_converted_to_luxcore_renders(row, tmp_path):
    require_pyluxcore()
    scene = sceneport.read(entry_path(row), defines=DEFINES.get(row["path"]))
    image, run = render_luxcore(scene, tmp_path / "lux", WIDTH, SPP)
    assert run.warnings() == [], run.warnings()
    # -1e-6: LuxCore's fresnelcolor of a channel exactly 0 or 1 (26path's
    # shinymetal Kr 1 1 0) leaves float noise of -3e-10 (measured)
    assert image.shape[1] == WIDTH and np.all(np.isfinite(image)) and image.min() >= -1e-6
    if row["path"] not in BLACK:
        assert image.mean() > 0, "black render"

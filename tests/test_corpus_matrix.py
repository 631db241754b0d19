"""Every corpus scene, of every format, converts to every writable format:
no crash, and a failure is a located `SceneError` only where the scene
itself asks for something (a Mitsuba `$name` without a default)."""

from __future__ import annotations

import pytest

import sceneport
from sceneport.diagnostics import SceneError
from sceneport.formats import writable

from conftest import corpus_params, entry_path

FORMATS = ("pbrt-v3", "pbrt-v4", "mitsuba-0.6", "mitsuba-3", "luxrender-v1", "luxcore", "tungsten", "gltf")
# Values the scene's own renderer is given on its command line.
DEFINES = {"mitsuba-data/sensor_thinlens": {"spp": "4"}}


@pytest.mark.parametrize("row", corpus_params(*FORMATS))
def test_corpus_scene_converts_to_every_format(row, tmp_path):
    scene = sceneport.read(str(entry_path(row)), defines=DEFINES.get(row["path"]))
    assert scene.source_format, row["path"]
    failures = []
    for target in writable():
        try:
            result = sceneport.write(scene, str(tmp_path / target), target)
        except SceneError as e:
            failures.append(f"{target}: {e}")
            continue
        assert (tmp_path / target / result.main_file).is_file()
    assert not failures, "\n".join(failures)

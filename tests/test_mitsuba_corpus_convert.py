"""Every Mitsuba corpus scene (INDEX.tsv formats mitsuba-0.6 and mitsuba-3)
converts to every writable format without an exception, and each
Mitsuba 3 output loads in Mitsuba 3 (`mi.load_file` only: no render, so
that CI stays fast)."""

from __future__ import annotations

import functools
import os
import subprocess
import sys

import pytest

import sceneport
from conftest import corpus_params, entry_path
from test_mitsuba_read import DEFINES  # scenes Mitsuba itself loads only with -D

TARGETS = sceneport.formats.writable()

# Mitsuba 3 loads in a child process: a scene Mitsuba refuses can also abort
# (a C++ assertion), which must fail one test, not the run.
_LOAD = r"""
import sys
import mitsuba as mi
mi.set_variant("scalar_rgb")
mi.load_file(sys.argv[1])
"""


@functools.lru_cache(maxsize=2)
def _read(path: str, corpus_path: str):
    defines = DEFINES.get(corpus_path)
    return sceneport.read(path, defines=dict(defines) if defines else None)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("row", corpus_params("mitsuba-0.6", "mitsuba-3"))
def test_mitsuba_corpus_scene_converts(row, target, tmp_path):
    scene = _read(str(entry_path(row)), row["path"])  # writers work on copies: the scene read once is not changed
    out = sceneport.write(scene, tmp_path / "out", target)
    assert os.path.isfile(out.main_file) and out.files  # committed into the output folder
    if target == "mitsuba-3":
        pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed: pip install mitsuba")
        p = subprocess.run([sys.executable, "-c", _LOAD, str(out.main_file)], capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]

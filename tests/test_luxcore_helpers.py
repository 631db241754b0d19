"""Helpers for the LuxCore render tests (no tests here: imported by test_luxcore_*.py)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import sceneport


# A grey plane (kd 0.5) seen from straight above, 10 degrees of view: the
# scene of the light tests, which add their light's properties after it.
GREY_PLANE_SCN = """scene.camera.lookat.orig = 0 0 5
scene.camera.lookat.target = 0 0 0
scene.camera.up = 0 1 0
scene.camera.fieldofview = 10
scene.materials.m.type = matte
scene.materials.m.kd = 0.5 0.5 0.5
scene.shapes.p.type = inlinedmesh
scene.shapes.p.vertices = -50 -50 0  50 -50 0  50 50 0  -50 50 0
scene.shapes.p.faces = 0 1 2  0 2 3
scene.objects.p.shape = p
scene.objects.p.material = m
"""


def require_pyluxcore():
    """Skip when pyluxcore is missing; returns `luxcore_process`, whose
    `render` runs LuxCore in a child process. pyluxcore is never imported
    into the test process: its tbbmalloc proxy replaces malloc, and every
    later OpenEXR, numpy, Mitsuba or FLIP call may then abort pytest
    ("free(): invalid pointer", verify/luxcore_process.py)."""
    from sceneport.verify import luxcore_process
    why = luxcore_process.unavailable()
    if why:
        pytest.skip(why)
    return luxcore_process


def small(scene, width: int, spp: int):
    s = copy.copy(scene)
    s.options = copy.deepcopy(scene.options)
    f = s.options.film
    f.height, f.width, f.crop = max(1, round(width * f.height / f.width)), width, None
    s.options.sampler.spp = spp
    return s


def render_luxcore(scene, workdir: Path, width: int = 48, spp: int = 16, seed: int = 1):
    """Write `scene` as LuxCore into workdir and render it; returns (image, LuxRender)."""
    lux = require_pyluxcore()
    out = sceneport.write(small(scene, width, spp), workdir, "luxcore", force=True)
    r = lux.render(out.main_file, spp=spp, seed=seed)
    return r.image, r


def downsample(img: np.ndarray, width: int, height: int) -> np.ndarray:
    """Box-filter a float image to width x height (the reference at the render size)."""
    chans = [np.asarray(Image.fromarray(np.ascontiguousarray(img[..., c], dtype=np.float32), "F")
                        .resize((width, height), Image.BOX)) for c in range(3)]
    return np.stack(chans, -1)


def mean_abs_diff(a, b) -> float:
    return float(np.mean(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64))))


def align_to_pbrt(lux: np.ndarray, other: np.ndarray):
    """LuxCore's image sits one pixel lower than pbrt's and Mitsuba's
    (FORMAT-FACTS "Renderers as references"): compare LuxCore's rows 1.. with
    the other's rows ..-1."""
    return lux[1:], other[:-1]

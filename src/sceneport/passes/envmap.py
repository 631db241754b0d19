"""Environment maps whose rows a target reads differently.

`center_rows`: an equirect map written for Mitsuba 3 (`rows == "poles"`, see
`scene.lights.EnvironmentLight`) becomes an in-memory map with pbrt's row
placement, for the writers of every target that reads rows at their centres
(pbrt, LuxCore, LuxRender, Tungsten). Without it, a bright spot 12° from the
pole renders 1.12x too bright there (tests/test_render_envmap.py).
"""

from __future__ import annotations

import copy
import dataclasses
import os

import numpy as np

from ..diagnostics import Diagnostics
from ..scene import Scene
from ..scene import lights as L


def center_rows(scene: Scene, diagnostics: Diagnostics, target: str = "") -> Scene:
    """The scene (a shallow copy when anything changes) with every "poles"
    environment map resampled to "centers"."""
    if not any(isinstance(x, L.EnvironmentLight) and x.rows == "poles" and x.filename for x in scene.lights):
        return scene
    from ..assets.envmap import mitsuba3_to_equirect
    from ..assets.images import read_image
    from .textures import EIGHT_BIT_EXTS, decode
    out = copy.copy(scene)
    out.lights = []
    for light in scene.lights:
        if not (isinstance(light, L.EnvironmentLight) and light.rows == "poles" and light.filename):
            out.lights.append(light)
            continue
        src = light.filename if os.path.isabs(light.filename) else os.path.join(scene.base_dir, light.filename)
        if not os.path.exists(src):  # the writer reports the missing file
            out.lights.append(light)
            continue
        img = read_image(src)
        if os.path.splitext(src)[1].lower() in EIGHT_BIT_EXTS:
            img = decode(img, light.encoding)
        image = mitsuba3_to_equirect(np.asarray(img, np.float32))
        stem = os.path.splitext(os.path.basename(light.filename))[0]
        out.lights.append(dataclasses.replace(light, filename=None, image=image, rows="centers",
                                              encoding="linear", image_name=stem))
        diagnostics.add("asset", f"environment map '{light.filename}': rows resampled from Mitsuba 3's "
                        "placement (first and last rows on the poles) to row centres",
                        severity="note", formats=(scene.source_format, target))
    return out

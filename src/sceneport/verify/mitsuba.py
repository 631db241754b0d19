"""Render a Mitsuba 3 scene file with the `mitsuba` package.

Used by tests and by `sceneport verify`. The film is resized after loading
(``sensor.film.size`` through `mi.traverse`, which the sensor picks up in its
``parameters_changed``), so that any Mitsuba 3 file renders at a chosen size
without editing it or its includes; the sample count and seed go to
`mi.render`. Mitsuba 3 itself decides the integrator (unless the caller
overrides it), filter and everything else in the file.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass

import numpy as np

DEFAULT_VARIANT = "scalar_rgb"
_lock = threading.Lock()  # Mitsuba's variant and file resolver are process-wide


class MitsubaUnavailable(RuntimeError):
    """The `mitsuba` package (Mitsuba 3) is not installed."""


@dataclass
class Render:
    image: np.ndarray  # float32 (height, width, 3), linear RGB
    seconds: float  # load + render wall time


def _mitsuba(variant: str):
    try:
        import mitsuba as mi
    except ImportError as e:  # pragma: no cover - depends on the machine
        raise MitsubaUnavailable("Mitsuba 3 is not installed: pip install mitsuba") from e
    if mi.variant() != variant:
        mi.set_variant(variant)
    return mi


def render_mitsuba(path, width: int | None = None, spp: int = 16, seed: int = 0,
                   variant: str = DEFAULT_VARIANT, threads: int = 2, height: int | None = None,
                   defines: dict[str, str] | None = None,
                   integrator: dict | None = None) -> Render:
    """Render the Mitsuba 3 XML `path`: `width` pixels wide and `height` high
    (None: the file's aspect ratio kept; no width: the file's own size), `spp`
    samples per pixel, `seed`. The field of view is the file's: Mitsuba
    recomputes it for the new aspect ratio along its `fov_axis`. `threads`
    above 1 lets Mitsuba load the file in parallel (rendering uses Mitsuba's
    own thread pool). `defines` are the file's `$name` values (Mitsuba's -D).
    `integrator`, a Mitsuba dict such as ``{"type": "ptracer", "max_depth": 6}``,
    replaces the file's integrator for this render (e.g. light tracing for
    caustics from a delta light, or an `aov` render).
    Returns the linear RGB image and the time it took. Mitsuba's own errors
    (unknown plugin, unused property, missing file) propagate as they are."""
    path = os.fspath(path)
    with _lock:
        mi = _mitsuba(variant)
        t0 = time.perf_counter()
        scene = mi.load_file(path, parallel=threads > 1, **(defines or {}))
        sensor = scene.sensors()[0]
        if width is not None:
            w0, h0 = (int(x) for x in sensor.film().size())
            if height is None:
                height = max(1, round(width * h0 / w0))
            params = mi.traverse(sensor)
            params["film.size"] = mi.ScalarVector2u(width, height)
            params["film.crop_size"] = mi.ScalarVector2u(width, height)
            params["film.crop_offset"] = mi.ScalarPoint2u(0, 0)
            params.update()
        override = mi.load_dict(integrator) if integrator is not None else None
        img = mi.render(scene, sensor=sensor, spp=spp, seed=seed, integrator=override)
        arr = np.array(img, dtype=np.float32)
        seconds = time.perf_counter() - t0
    if arr.ndim == 2:
        arr = arr[..., None]
    if arr.shape[-1] == 1:
        arr = np.repeat(arr, 3, axis=-1)
    return Render(np.ascontiguousarray(arr[..., :3]), seconds)


# The name `sceneport.verify.run` calls.
render = render_mitsuba

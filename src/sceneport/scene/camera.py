"""Render options: camera, film, pixel filter, sampler, integrator.

Camera frame (canonical, pbrt's): the camera looks down camera-space +z,
+y is image up and +x is image RIGHT. `Camera.transform` is camera-to-world.
Mitsuba's, LuxCore's and LuxRender's cameras have +x image left; their
readers and writers apply the mirror.

Field of view: `fov` in degrees along `fov_axis`, one of ``"x"``, ``"y"``,
``"smaller"``, ``"larger"``, ``"diagonal"``. Convert between axes with
`fov_along` (``2 atan(tan(f/2) ratio)``), never linearly.
"""

from __future__ import annotations

import math
from dataclasses import field

import numpy as np

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)

# The largest thin-lens focus distance writers write: as good as infinity, and
# far from where the renderers' float arithmetic overflows (Mitsuba 3 and
# LuxCore give NaN rays from about 1e19-1e20; LuxRender v1's default is 1e30).
FOCUS_AT_INFINITY = 1e15


@dataclass
class Camera:
    """`projection`: ``"perspective"`` (a thin lens when `lens_radius` > 0),
    ``"orthographic"``, ``"spherical"`` (equirect panorama), ``"realistic"``
    (pbrt lens file, kept in `params`)."""

    projection: str = "perspective"
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))
    fov: float = 90.0
    fov_axis: str = "smaller"
    lens_radius: float = 0.0
    focus_distance: float = 1e6
    screen_window: tuple[float, float, float, float] | None = None  # pbrt's, in the canonical frame
    frame_aspect_ratio: float | None = None
    shutter_open: float = 0.0
    shutter_close: float = 1.0
    near_clip: float | None = None
    far_clip: float | None = None
    medium: str | None = None
    name: str = ""
    transform_end: np.ndarray | None = None  # camera-to-world at transform_times[1]
    params: dict = field(default_factory=dict)  # source-format extras (namespaced)

    def fov_along(self, axis: str, width: int, height: int) -> float:
        """This camera's field of view along another axis of a w x h image."""
        return convert_fov(self.fov, self.fov_axis, axis, width, height)


def _axis_length(axis: str, width: float, height: float) -> float:
    if axis == "x":
        return width
    if axis == "y":
        return height
    if axis == "smaller":
        return min(width, height)
    if axis == "larger":
        return max(width, height)
    if axis == "diagonal":
        return math.hypot(width, height)
    raise ValueError(f"unknown fov axis {axis!r}")


def convert_fov(fov: float, from_axis: str, to_axis: str, width: int, height: int) -> float:
    if from_axis == to_axis:
        return fov
    ratio = _axis_length(to_axis, width, height) / _axis_length(from_axis, width, height)
    return math.degrees(2 * math.atan(math.tan(math.radians(fov) / 2) * ratio))


@dataclass
class Film:
    """`exposure` multiplies every pixel value (pbrt-v3 film ``scale``;
    pbrt-v4 ``iso/100 * (shutterclose - shutteropen)``). `crop` is
    (x0, x1, y0, y1) in [0, 1]; `filename` the output the scene asked for."""

    width: int = 640
    height: int = 480
    crop: tuple[float, float, float, float] | None = None
    filename: str | None = None
    exposure: float = 1.0
    kind: str = "rgb"  # rgb, gbuffer, spectral (pbrt-v4); hdr / ldr (Mitsuba)
    diagonal_mm: float = 35.0
    white_balance: float = 0.0
    sensor: str = "cie1931"
    max_component_value: float = math.inf
    params: dict = field(default_factory=dict)


@dataclass
class PixelFilter:
    """`kind`: box, gaussian, mitchell, lanczos (pbrt sinc), triangle.
    `radius` (x, y) in pixels: the half-width of the support. Gaussian
    `sigma` in pixels; mitchell `b`, `c`; lanczos `tau`."""

    kind: str = "gaussian"
    radius: tuple[float, float] = (1.5, 1.5)
    sigma: float = 0.5
    b: float = 1.0 / 3.0
    c: float = 1.0 / 3.0
    tau: float = 3.0


@dataclass
class Sampler:
    """`kind` in pbrt-v4 vocabulary: independent, stratified, halton, sobol,
    zsobol, paddedsobol, pmj02bn. `spp` samples per pixel."""

    kind: str = "zsobol"
    spp: int = 16
    seed: int | None = None
    jitter: bool = True
    params: dict = field(default_factory=dict)


@dataclass
class Integrator:
    """`kind`: path, volpath, bdpt, mlt, sppm, direct (path with depth 1),
    ao, whitted, lightpath, ... `max_depth` is pbrt's count: bounces, so 1 is
    direct lighting only (Mitsuba's ``max_depth`` counts path vertices and is
    this plus 1; -1 is unlimited)."""

    kind: str = "volpath"
    max_depth: int = 5
    params: dict = field(default_factory=dict)


@dataclass
class RenderOptions:
    camera: Camera = field(default_factory=Camera)
    film: Film = field(default_factory=Film)
    filter: PixelFilter = field(default_factory=PixelFilter)
    sampler: Sampler = field(default_factory=Sampler)
    integrator: Integrator = field(default_factory=Integrator)
    transform_times: tuple[float, float] = (0.0, 1.0)
    params: dict = field(default_factory=dict)  # renderer-specific, namespaced ("pbrt:accelerator")

"""Lights.

Conventions:
- `transform` is light-to-world (4x4, column vectors). Positions and
  directions given as light parameters (pbrt ``from``/``to``) are folded into
  it by the reader: a point or spot light sits at the light-space origin, a
  spot light and a distant light point down light-space +z (distant lights
  send light *toward* +z, i.e. photons travel along +z).
- Quantities: `intensity` (W/sr-like) for point, spot, goniometric and
  projection lights; `irradiance` for distant and sun lights; `radiance` for
  area emission and environments. `scale` multiplies them.
- `power`, when not None, is what the source gave instead of a magnitude
  (pbrt-v4 ``power``, LuxCore ``power``): total emitted power for point/spot/
  area lights, illuminance for distant/infinite. Writers that take power
  write it; others resolve it with the shape's area (see `passes`).
- Spectral values follow pbrt-v4: a non-RGB spectrum (blackbody, named) of a
  light is understood as normalised to luminance 1 before `scale`; RGB values
  are taken as they are.
- Environment maps: `mapping` is ``"equirect"`` or ``"equal-area"``
  (pbrt-v4's square octahedral map). The canonical light space is pbrt's:
  +z is up, and the equirect pixel (u, v) looks along
  ``(sin(v*pi)*cos(phi), sin(v*pi)*sin(phi), cos(v*pi))`` with ``phi = 2*pi*u``
  (u to the right, v down from the top row). Readers of other orientations
  fold the difference into `transform`.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any

import numpy as np

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .spectra import Spectrum


def _identity() -> np.ndarray:
    return np.eye(4)


@dataclass
class Light:
    name: str = ""
    transform: np.ndarray = field(default_factory=_identity)
    scale: float = 1.0
    power: float | None = None
    medium: str | None = None  # the medium the light sits in (pbrt outside medium)


@dataclass
class PointLight(Light):
    intensity: Spectrum = 1.0
    radius: float = 0.0  # a sphere light radius for renderers with one (LuxCore)


@dataclass
class SpotLight(Light):
    """Cone about light-space +z. `cone_angle` is the total half-angle (deg)
    where light reaches 0; `cone_delta` the width of the falloff band (deg), so
    full intensity inside ``cone_angle - cone_delta``. `falloff` names the
    profile across the band: ``"smoothstep"`` (pbrt-v4), ``"quartic"``
    (pbrt-v3), ``"linear"`` (Mitsuba)."""

    intensity: Spectrum = 1.0
    cone_angle: float = 30.0
    cone_delta: float = 5.0
    falloff: str = "smoothstep"


@dataclass
class DistantLight(Light):
    """Parallel light travelling along light-space +z."""

    irradiance: Spectrum = 1.0


@dataclass
class GoniometricLight(Light):
    intensity: Spectrum = 1.0
    filename: str = ""


@dataclass
class ProjectionLight(Light):
    """Projects `filename` along light-space +z with field of view `fov`.

    pbrt's definition (pbrt-v3 lights/projection.cpp): `fov` spans the
    shorter image axis; the image's top row is at light-space -y, its left
    column at -x; the intensity toward a texel is ``intensity * scale *
    image``. `image`, when not None, is that image in memory ((h, w, 3)
    linear float, row 0 at the top) and replaces `filename` (a reader that
    had to convert the file, e.g. Mitsuba's projector, passes/projector.py)."""

    intensity: Spectrum = 1.0
    filename: str = ""
    fov: float = 45.0
    image: Any = None


@dataclass
class EnvironmentLight(Light):
    """Light from infinitely far: a constant `radiance`, or an image
    `filename` (times `radiance`) with its `mapping`. `portal` (world-space
    quad corners) as in pbrt-v4. `encoding` is the image's transfer function
    when it is an 8-bit file."""

    radiance: Spectrum = 1.0
    filename: str | None = None
    mapping: str = "equirect"
    # Where an equirect file's rows sit: "centers" (pbrt, LuxCore: row j at
    # theta = pi (j + 0.5)/h) or "poles" (Mitsuba 3 envmap: theta = pi j/(h-1),
    # the first and last rows on the poles). passes/envmap.py `center_rows`
    # resamples "poles" maps for the targets that read "centers".
    rows: str = "centers"
    image_name: str | None = None  # a file stem for `image`
    encoding: str = "linear"
    portal: Any = None
    illuminance: float | None = None
    # An in-memory image (float32 (h, w, 3), linear, row 0 the top row, in
    # `mapping`) used when `filename` is None: a baked sky (passes/sky.py).
    # The writer saves it into the output folder in a format its target reads.
    image: Any = None


@dataclass
class SunLight(Light):
    """The sun as seen through the atmosphere. `direction` points toward the
    sun, world space. `model` is ``"hosek-wilkie"`` (Mitsuba 3),
    ``"preetham"`` (Mitsuba 0.6, LuxRender, LuxCore), with `turbidity`, and a relative
    `size` of its disk. Units (sun and sky): the model's radiance as Mitsuba
    gives it, the y-bar weighted mean of the spectral radiance in
    W m^-2 sr^-1 nm^-1 as RGB, times `scale`; photometric films (LuxRender
    v1, LuxCore) put about 72983 into `scale` (assets/sky.py, Units)."""

    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    turbidity: float = 2.2
    size: float = 1.0
    model: str = "hosek-wilkie"
    params: dict = field(default_factory=dict)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)  # world up of the sky it belongs to


@dataclass
class SkyLight(Light):
    """An analytic sky: `model` (``"hosek-wilkie"``, ``"preetham"``), sun
    `direction` (toward the sun, world), `turbidity`, `albedo` of the ground,
    and `up` (world)."""

    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    turbidity: float = 2.2
    albedo: Spectrum = 0.0
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    model: str = "hosek-wilkie"
    params: dict = field(default_factory=dict)
    # What the sky gives below the horizon: "black" (Mitsuba 3 sunsky) or
    # "horizon" (LuxCore sky2 without ground: the model with cos(theta)
    # clamped to 0, measured; see assets/sky.py).
    below_horizon: str = "black"


@dataclass
class UnknownLight(Light):
    type: str = ""
    source_format: str = ""
    params: dict = field(default_factory=dict)


@dataclass
class AreaEmission:
    """Emission attached to a shape: `radiance` times `scale`, from the side
    the shape's normals face (geometric normal, flipped by
    `Shape.reverse_orientation` and by a handedness-swapping transform),
    both sides when `two_sided`. `power` as for `Light`; `filename` an image
    of radiance over the shape's uv (pbrt-v4)."""

    radiance: Spectrum = 1.0
    scale: float = 1.0
    two_sided: bool = False
    power: float | None = None
    filename: str | None = None

"""Mitsuba 0.6's sun and sky against the canonical units (assets/sky.py,
Units: Mitsuba 3's ``sunsky`` for Hosek-Wilkie, the y-bar weighted mean
spectral radiance for the Preetham sun), from 0.6's sources (mitsuba-
renderer/mitsuba; Mitsuba 0.6 is not installed here, so these are derived,
and tests/test_mitsuba_sky.py recomputes them from 0.6's formulas):

- 0.6 ``sky`` (src/emitters/sky.cpp, RGB build) is Hosek-Wilkie on the
  published RGB data set: ``arhosek_tristim_skymodel_radiance(...) /
  106.856980 * scale``. Mitsuba 3 (include/mitsuba/render/sunsky.h) gives
  the same data ``* sky_scale * MI_CIE_Y_NORMALIZATION`` (1/106.75026). So
  a 0.6 sky of ``scale`` s is the canonical sky of scale
  ``s * 106.75026 / 106.856980``. Defaults: turbidity 3, albedo 0.2
  (sky.cpp; its doc says 0.15), black below the horizon unless ``extend``.
- 0.6 ``sun`` (src/emitters/sun.cpp, sunsky/sunmodel.h
  ``computeSunRadiance``) is Preetham's: the solar table in W m^-2 sr^-1
  nm^-1 through the same transmittances as LuxRender v1's sun (Kasten's
  optical mass written in degrees, 0.15 (93.885 - theta)^-1.253, which is
  LuxRender's 0.00094 (1.6386 - theta)^-1.253 in radians),
  ``fromContinuousSpectrum``: the y-bar weighted mean (RGB build), times
  ``scale``, over a disk of half angle 0.5358/2 degrees (``SUN_APP_RADIUS``,
  solid angle 2 pi (1 - cos)), whose irradiance is radiance x solid angle
  (sun.cpp ``getElement``: directional ``irradiance = m_radiance *
  m_solidAngle``). The canonical Preetham sun is LuxRender's disk
  (sin(half angle) = 695500/149600000, `preetham_sun_irradiance`), so a 0.6
  sun of ``scale`` s is the canonical sun of scale
  ``s * solid_angle_06 / solid_angle_luxrender`` (1.0116).
- 0.6 ``sunsky`` (src/emitters/sunsky.cpp): ``sunScale`` and ``skyScale``
  default to ``scale`` and replace it.
- Not derived: the spectral builds of 0.6 (SPECTRUM_SAMPLES != 3), which
  bin the spectrum instead of projecting it to RGB.
"""

from __future__ import annotations

import math

from ...assets.sky import LUXRENDER_SUN_SIN_HALF_ANGLE

# canonical sky scale = 0.6 sky scale x this
SKY06_TO_CANONICAL = 106.7502593994140625 / 106.856980
# canonical sun scale = 0.6 sun scale x this: the same radiance over 0.6's disk
SUN06_SOLID_ANGLE = 2 * math.pi * (1 - math.cos(math.radians(0.5358 * 0.5)))
SUN06_TO_CANONICAL = SUN06_SOLID_ANGLE / (math.pi * LUXRENDER_SUN_SIN_HALF_ANGLE ** 2)

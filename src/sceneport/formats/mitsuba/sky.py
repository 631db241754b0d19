"""Mitsuba 0.6's sun and sky against the canonical units (Mitsuba 3's
``sunsky``, assets/sky.py), as far as the sources tell: Mitsuba 0.6 is not
installed here, so these ratios are derived from its code, not measured.

- 0.6 ``sky`` is Hosek-Wilkie on the same RGB data set (mitsuba src/emitters/
  sky.cpp, RGB build: ``arhosek_tristim_skymodel_radiance(...) / 106.856980``);
  Mitsuba 3 divides the same radiance by 106.75026 (sunsky.h,
  ``MI_CIE_Y_NORMALIZATION``). So a 0.6 sky of scale 1 is the canonical sky
  times 106.75026 / 106.856980.
- 0.6 ``sun`` is Preetham's (src/emitters/sunsky/sunmodel.h
  ``computeSunRadiance``: the same solar table and transmittances as
  LuxRender v1's sun, whose units are canonical for Preetham suns; its
  y-bar weighted mean is what ``fromContinuousSpectrum`` gives an RGB
  build), over a disk of half angle 0.5358/2 degrees (sun.cpp
  ``SUN_APP_RADIUS``, solid angle 2 pi (1 - cos)); LuxRender's disk has
  sin(half angle) = 695500/149600000 (pi sin^2). The irradiance, which is
  what the canonical sun is, differs by the ratio of the two solid angles.
  Kasten's optical mass is written in degrees in 0.6 and in radians in
  LuxRender (the same formula up to rounding of its constant): not folded.
- Not measured: the spectral builds of 0.6 (SPECTRUM_SAMPLES != 3).
"""

from __future__ import annotations

import math

from ...assets.sky import LUXRENDER_SUN_SIN_HALF_ANGLE

# canonical radiance = 0.6 sky radiance x this (scale 1)
SKY06_TO_CANONICAL = 106.856980 / 106.75026
# canonical irradiance = 0.6 sun irradiance x this (scale 1)
_SUN06_SOLID_ANGLE = 2 * math.pi * (1 - math.cos(math.radians(0.5358 * 0.5)))
SUN06_TO_CANONICAL = math.pi * LUXRENDER_SUN_SIN_HALF_ANGLE ** 2 / _SUN06_SOLID_ANGLE

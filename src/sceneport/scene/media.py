"""Participating media.

Coefficients are per unit of scene length, multiplied by `scale`
(pbrt ``scale``, Mitsuba ``scale``). The phase function is Henyey-Greenstein
with asymmetry `g` (0 is isotropic). A `preset` names a measured medium
(pbrt's ``GetMediumScatteringProperties`` names) in place of the coefficients.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any

import numpy as np

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)
from .spectra import Spectrum


@dataclass
class Medium:
    name: str = ""
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))  # medium-to-world
    sigma_a: Spectrum = 1.0
    sigma_s: Spectrum = 1.0
    scale: float = 1.0
    g: float = 0.0
    emission: Spectrum = 0.0  # Le
    emission_scale: float = 1.0
    preset: str | None = None
    # only the first scattering event of a path scatters, later ones only
    # attenuate (LuxCore homogeneous `multiscattering` false, its default:
    # slg/volumes/homogenous.cpp); pbrt and Mitsuba always scatter multiply
    single_scattering: bool = False


@dataclass
class HomogeneousMedium(Medium):
    pass


@dataclass
class GridMedium(Medium):
    """Density on a regular grid spanning the box `p0`-`p1` of medium space;
    `density` is (nz, ny, nx) with x varying fastest in memory, as pbrt
    writes it; the coefficients are multiplied by it. Sample (x, y, z) sits
    at the cell centre p0 + ((x, y, z) + 0.5) / (nx, ny, nz) * (p1 - p0),
    looked up trilinearly (pbrt's SampledGrid, Mitsuba 3's gridvolume);
    readers of corner-sampled grids (Mitsuba 0.6, LuxCore) convert
    (formats/mitsuba/read.py, formats/luxcore/densitygrid.py)."""

    density: Any = None
    p0: tuple[float, float, float] = (0.0, 0.0, 0.0)
    p1: tuple[float, float, float] = (1.0, 1.0, 1.0)
    filename: str | None = None  # a volume file (Mitsuba .vol, OpenVDB)


@dataclass
class UnknownMedium(Medium):
    type: str = ""
    source_format: str = ""
    params: dict = field(default_factory=dict)

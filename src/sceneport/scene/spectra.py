"""Colours and spectra.

Canonical colour: linear RGB with sRGB (Rec.709) primaries and D65 white, or a
spectrum. A plain float is a constant (grey) value. sRGB-encoded inputs are
linearised by the reader that sees them; nothing here is gamma-encoded.

Named spectra use pbrt-v4's vocabulary (``metal-Au-eta``, ``glass-BK7``,
``stdillum-D65``, ...) because it is the most explicit; readers of other
formats map their presets to it and writers map it back to their own presets.
"""

from __future__ import annotations

import math
from typing import Union

import numpy as np

from .modelclass import dataclass  # dataclasses.dataclass, cheaper to create (see modelclass.py)


@dataclass(frozen=True)
class RGB:
    """Linear RGB, sRGB primaries. Values may exceed 1 (emission, eta, k)."""

    r: float
    g: float
    b: float

    def luminance(self) -> float:
        return 0.2126 * self.r + 0.7152 * self.g + 0.0722 * self.b

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.r, self.g, self.b)

    def scaled(self, s: float) -> "RGB":
        return RGB(self.r * s, self.g * s, self.b * s)


@dataclass(frozen=True)
class NamedSpectrum:
    """A spectrum known by name, in pbrt-v4 vocabulary (see module doc)."""

    name: str


@dataclass(frozen=True)
class Blackbody:
    """Emission of a black body at `kelvin`.

    `normalization` says how the source renderer scaled it, so that a writer
    for the same convention is exact and others convert:
    ``"luminance"``: luminance 1 (pbrt-v4 lights); ``"peak"``: maximum 1 over
    the visible range (pbrt-v3 ``blackbody [T s]``); ``"none"``: Planck's law
    in W/(m^2 sr nm) (Mitsuba).
    """

    kelvin: float
    normalization: str = "luminance"


@dataclass(frozen=True)
class SampledSpectrum:
    """Tabulated (wavelength nm, value) pairs, e.g. from an .spd file."""

    wavelengths: tuple[float, ...]
    values: tuple[float, ...]
    source_file: str | None = None  # kept so a writer can reference or copy it


Spectrum = Union[float, RGB, NamedSpectrum, Blackbody, SampledSpectrum]


def is_spectral(value: object) -> bool:
    return isinstance(value, (NamedSpectrum, Blackbody, SampledSpectrum))


# --- blackbody helpers -----------------------------------------------------

_C = 299792458.0
_H = 6.62606957e-34
_KB = 1.3806488e-23


def planck(wavelength_nm: np.ndarray, kelvin: float) -> np.ndarray:
    """Planck's law, W/(m^2 sr m), at wavelengths in nm."""
    lam = np.asarray(wavelength_nm, dtype=np.float64) * 1e-9
    return (2 * _H * _C * _C) / (lam ** 5 * (np.exp((_H * _C) / (lam * _KB * kelvin)) - 1))


def _cie_y(lam: np.ndarray) -> np.ndarray:
    """CIE 1931 y-bar, the multi-lobe Gaussian fit of Wyman, Sloan and Shirley
    (JCGT 2013), accurate to about 1% of the tabulated curve: enough for the
    ratio of two normalisations of the same black body."""
    t1 = (lam - 568.8) * np.where(lam < 568.8, 0.0213, 0.0247)
    t2 = (lam - 530.9) * np.where(lam < 530.9, 0.0613, 0.0322)
    return 0.821 * np.exp(-0.5 * t1 * t1) + 0.286 * np.exp(-0.5 * t2 * t2)


def blackbody_peak_over_luminance(kelvin: float) -> float:
    """Ratio between a peak-normalised and a luminance-normalised black body:
    multiply a ``"peak"`` blackbody by this to get the ``"luminance"`` scale."""
    lam = np.arange(360.0, 831.0, 1.0)
    b = planck(lam, kelvin)
    lam_max = 2.8977721e-3 / kelvin * 1e9  # Wien's displacement law
    peak = float(planck(np.array([lam_max]), kelvin)[0])
    y = _cie_y(lam)
    lum = float(np.sum(b / peak * y) / np.sum(y))
    return lum if lum > 0 else 1.0


def wyman_xyz(lam: np.ndarray) -> np.ndarray:
    """CIE 1931 x-bar, y-bar, z-bar at `lam` (nm), shape (..., 3): the
    multi-lobe Gaussian fits of Wyman, Sloan and Shirley (JCGT 2013)."""
    def g(x, mu, s1, s2):
        s = np.where(x < mu, s1, s2)
        return np.exp(-0.5 * ((x - mu) / s) ** 2)
    x = 1.056 * g(lam, 599.8, 37.9, 31.0) + 0.362 * g(lam, 442.0, 16.0, 26.7) - 0.065 * g(lam, 501.1, 20.4, 26.2)
    y = 0.821 * g(lam, 568.8, 46.9, 40.5) + 0.286 * g(lam, 530.9, 16.3, 31.1)
    z = 1.217 * g(lam, 437.0, 11.8, 36.0) + 0.681 * g(lam, 459.0, 26.0, 13.8)
    return np.stack([x, y, z], axis=-1)


def blackbody_rgb(kelvin: float) -> RGB:
    """Approximate linear-sRGB chromaticity of a black body, luminance 1.

    Used only when a target has no blackbody; from the CIE 1931 fit above.
    """
    lam = np.arange(360.0, 831.0, 1.0)
    b = planck(lam, kelvin)
    xb, yb, zb = wyman_xyz(lam).T
    X, Y, Z = (float(np.sum(b * c)) for c in (xb, yb, zb))
    X, Z = X / Y, Z / Y
    r = 3.2404542 * X - 1.5371385 - 0.4985314 * Z
    gg = -0.9692660 * X + 1.8760108 + 0.0415560 * Z
    bb = 0.0556434 * X - 0.2040259 + 1.0572252 * Z
    return RGB(max(r, 0.0), max(gg, 0.0), max(bb, 0.0))


def srgb_to_linear(c: float) -> float:
    """The sRGB transfer function, inverted (IEC 61966-2-1)."""
    return c / 12.92 if c <= 0.04045 else math.pow((c + 0.055) / 1.055, 2.4)


def linear_to_srgb(c: float) -> float:
    return c * 12.92 if c <= 0.0031308 else 1.055 * math.pow(c, 1 / 2.4) - 0.055


def sampled_luminance(s: SampledSpectrum) -> float:
    """Luminance (CIE Y, normalised so that a constant 1 has Y = 1) of a
    tabulated spectrum, linearly interpolated; pbrt-v4 divides light spectra
    by this."""
    lam = np.arange(360.0, 831.0, 1.0)
    vals = np.interp(lam, np.asarray(s.wavelengths), np.asarray(s.values), left=0.0, right=0.0)
    y = _cie_y(lam)
    return float(np.sum(vals * y) / np.sum(y))

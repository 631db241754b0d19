"""Named spectra across renderers, measured eta/k turned into RGB, blackbody
normalisation.

Builds on `sceneport.scene.spectra` (the value types, Planck's law) and
`sceneport.formats.pbrt.spectra_data` (pbrt-v4's names, `METAL_RGB`,
`GLASS_ETA`); nothing here repeats them.

Presets. `data/presets.tsv` maps each canonical name (pbrt-v4 vocabulary,
``metal-Au`` for the pair ``metal-Au-eta``/``metal-Au-k``, ``glass-BK7``) to
the preset of pbrt-v4, Mitsuba (conductor ``material``, dielectric
``int_ior``), LuxCore (``metal2`` ``preset``, slg/materials/metal2.cpp
parsing in slg/scene/parsematerials.cpp) and LuxRender v1 (``metal``
``name``, lux materials/metal.cpp). `preset_for` answers "what does this
target call it", `canonical_name` the other way.

eta/k to RGB. Measured tables: the mitsuba wheel's ``data/ior/<M>.eta.spd``
and ``.k.spd`` (luxpop.com data, wavelengths in nm). `spectrum_to_rgb`
(kind ``ior``) does what Mitsuba 3's RGB variants do with their conductor presets
(mitsuba3 src/core/spectrum.cpp ``spectrum_list_to_srgb``, bounded false,
no illuminant): the table, linearly interpolated, weighted by the CIE 1931
2-degree colour matching functions over 360-830 nm, scaled so that a
constant 1 has Y = 1, then XYZ to linear sRGB (Rec. 709, no white-point
adaptation). An equal-energy weighting of a reflectance-like quantity is an
approximation (eta and k are not colours); writers say so. Reflectances
are converted under D65 instead (kind ``reflectance``), emission spectra
like eta/k (kind ``emission``): the one conversion of the project, see
`spectrum_to_rgb`.

Colour matching functions: Mitsuba's own tabulated CIE 1931 2-degree curves
(``mitsuba.scalar_rgb.cie1931_xyz``, 1 nm, read once) when mitsuba is
installed, else the multi-lobe Gaussian fit of Wyman, Sloan and Shirley (JCGT
2013), within about 1% of the table (measured in tests/test_spectra.py).

Blackbody. Each renderer's normalisation of a ``blackbody`` emitter
(`BLACKBODY_NORMALIZATION`): pbrt-v4 lights divide by the luminance
(src/pbrt/lights.cpp ``LookupSpectrum``/``SpectrumToPhotometric``); pbrt-v3
``blackbody [T s]`` divides by the peak over the visible range
(src/core/spectrum.cpp ``BlackbodyNormalized``); Mitsuba 3's ``blackbody``
(spectral variants only) is Planck's law in W m^-2 sr^-1 nm^-1
(src/textures/blackbody.cpp). LuxCore's is not settled here yet.
"""

from __future__ import annotations

import math
import os
from functools import lru_cache

import numpy as np

from ..diagnostics import SceneError, SourceLoc
from ..formats.pbrt.spectra_data import GLASS_ETA, METAL_RGB
from ..scene.spectra import RGB, blackbody_peak_over_luminance, planck, wyman_xyz
from .data import HERE as DATA_DIR
from .data import mitsuba_data_dir

__all__ = ["cie_xyz", "rgb_matching", "spectrum_to_rgb", "SPECTRUM_KINDS", "read_spd", "measured_eta_k",
           "metal_rgb", "normal_reflectance", "preset_for", "canonical_name", "presets",
           "blackbody_factor", "BLACKBODY_NORMALIZATION", "XYZ_TO_SRGB"]

# XYZ -> linear sRGB (Rec. 709 primaries, D65), as Mitsuba's xyz_to_srgb
# (mitsuba3 include/mitsuba/core/spectrum.h).
XYZ_TO_SRGB = np.array([[3.240479, -1.537150, -0.498535],
                        [-0.969256, 1.875991, 0.041556],
                        [0.055648, -0.204043, 1.057311]])

CIE_MIN, CIE_MAX = 360.0, 830.0


# ---------------------------------------------------------------- CIE curves

@lru_cache(maxsize=1)
def _cie_table() -> tuple[np.ndarray, np.ndarray, str]:
    lam = np.arange(CIE_MIN, CIE_MAX + 0.5, 1.0)
    if mitsuba_data_dir() is not None:
        try:
            import mitsuba
            f = mitsuba.scalar_rgb.cie1931_xyz  # no set_variant: leaves mitsuba's state alone
            return lam, np.array([list(f(float(v))) for v in lam], dtype=np.float64), "mitsuba CIE 1931 table"
        except Exception:  # a broken mitsuba install: fall back to the fit
            pass
    return lam, wyman_xyz(lam), "Wyman-Sloan-Shirley fit"


def cie_source() -> str:
    """Which colour matching functions are in use (see the module doc)."""
    return _cie_table()[2]


def cie_xyz(wavelengths) -> np.ndarray:
    """CIE 1931 2-degree x-bar, y-bar, z-bar at `wavelengths` (nm), shape
    (..., 3); zero outside 360-830 nm."""
    lam, table, _ = _cie_table()
    w = np.asarray(wavelengths, dtype=np.float64)
    out = np.stack([np.interp(w, lam, table[:, i], left=0.0, right=0.0) for i in range(3)], axis=-1)
    return out


def rgb_matching(wavelengths) -> np.ndarray:
    """The linear sRGB colour matching functions (XYZ_TO_SRGB applied to the
    CIE curves; Mitsuba's ``linear_rgb_rec``), shape (..., 3)."""
    return cie_xyz(wavelengths) @ XYZ_TO_SRGB.T


@lru_cache(maxsize=1)
def _d65_table() -> tuple[np.ndarray, np.ndarray, str]:
    """The CIE D65 illuminant, relative: Mitsuba's table
    (``mitsuba.scalar_rgb.cie_d65``) when mitsuba is installed, else Planck's
    law at D65's correlated colour temperature, 6504 K (its chromaticity is
    off D65's by 0.005 in y; `spectrum_to_rgb` divides by the illuminant's own
    RGB, so a grey still stays grey)."""
    lam = np.arange(CIE_MIN, CIE_MAX + 0.5, 1.0)
    if mitsuba_data_dir() is not None:
        try:
            import mitsuba
            f = mitsuba.scalar_rgb.cie_d65  # no set_variant: leaves mitsuba's state alone
            return lam, np.array([float(f(float(v))) for v in lam]), "mitsuba CIE D65 table"
        except Exception:  # a broken mitsuba install: fall back to Planck
            pass
    return lam, planck(lam, 6504.0), "Planck 6504 K"


# What a tabulated spectrum stands for decides its RGB (`spectrum_to_rgb`):
SPECTRUM_KINDS = ("reflectance", "emission", "ior")


def spectrum_to_rgb(wavelengths, values, kind: str = "ior", samples: int = 1000) -> tuple[float, float, float]:
    """Linear sRGB of a tabulated spectrum. The table is interpolated
    linearly and held constant past its ends.

    - ``reflectance`` (albedos, reflectances, transmittances, medium
      coefficients): the colour under D65, the white of sRGB, divided by
      D65's own: a constant c gives (c, c, c). Mitsuba 3's RGB variants do
      this with every non-emitter spectrum (mitsuba3 src/core/properties.cpp:
      ``spectrum_list_to_srgb(..., d65 = !emitter)``), and pbrt-v4 renders a
      reflectance under its RGB lights, which are the colour space's D65
      illuminant times the RGB (pbrt-v4 util/spectrum.h
      ``RGBIlluminantSpectrum``): the same colour.
    - ``emission`` (a light's spectrum): equal-energy weighted, a constant 1
      giving Y = 1 (properties.cpp: emitters have ``d65`` false; pbrt-v4
      converts light spectra the same way before its luminance
      normalisation): a D65-shaped spectrum gives white.
    - ``ior`` (eta, k): as ``emission``: what Mitsuba 3's RGB variants do to
      their conductor presets (mitsuba3 include/mitsuba/render/ior.h:
      ``spectrum_list_to_srgb(..., false, false)``), so that RGB eta/k
      written for another renderer render as Mitsuba 3 renders the preset.
      Measured against the spectral Fresnel reflectance under D65 (F0 per
      channel, tests/test_spectra.py): within 0.055 for Au, 0.028 for Cu,
      0.015 for Al, 0.053 for Cr.
    """
    if kind not in SPECTRUM_KINDS:
        raise ValueError(f"unknown spectrum kind '{kind}' (one of {', '.join(SPECTRUM_KINDS)})")
    lam = np.linspace(CIE_MIN, CIE_MAX, samples)
    v = np.interp(lam, np.asarray(wavelengths, float), np.asarray(values, float))
    cmf = cie_xyz(lam)
    if kind == "reflectance":
        d_lam, d_val, _ = _d65_table()
        cmf = cmf * np.interp(lam, d_lam, d_val)[:, None]
        white = XYZ_TO_SRGB @ cmf.sum(axis=0)
        return tuple(float(c) for c in (XYZ_TO_SRGB @ (cmf * v[:, None]).sum(axis=0)) / white)
    xyz = (cmf * v[:, None]).sum(axis=0) / cmf[:, 1].sum()
    rgb = XYZ_TO_SRGB @ xyz
    return tuple(float(c) for c in rgb)


# ---------------------------------------------------------------- data files

def read_spd(path: str) -> tuple[np.ndarray, np.ndarray]:
    """A two-column spectrum file (wavelength nm, value), ``#`` comments."""
    waves, vals = [], []
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            for no, line in enumerate(fh, 1):
                text = line.split("#", 1)[0].strip()
                if not text:
                    continue
                parts = text.split()
                try:
                    w, v = float(parts[0]), float(parts[1])
                except (ValueError, IndexError):
                    raise SceneError("expected 'wavelength value'", SourceLoc(path, no, 1)) from None
                waves.append(w)
                vals.append(v)
    except OSError as e:
        raise SceneError(f"cannot read spectrum file: {e.strerror}", SourceLoc(path)) from None
    if len(waves) < 2:
        raise SceneError("a spectrum file needs at least two samples", SourceLoc(path))
    order = np.argsort(waves, kind="stable")
    return np.asarray(waves)[order], np.asarray(vals)[order]


def measured_eta_k(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wavelengths nm, eta, k) of a conductor table shipped by the mitsuba
    wheel (`name` as in ``presets.tsv``'s measured column, e.g. ``Au``), on
    the eta table's wavelengths."""
    d = mitsuba_data_dir()
    if d is None:
        raise SceneError(f"measured data for '{name}' needs the 'mitsuba' package (pip install mitsuba)")
    pe, pk = os.path.join(d, "ior", f"{name}.eta.spd"), os.path.join(d, "ior", f"{name}.k.spd")
    if not (os.path.isfile(pe) and os.path.isfile(pk)):
        raise SceneError(f"no measured eta/k table for '{name}' in mitsuba/data/ior")
    we, eta = read_spd(pe)
    wk, k = read_spd(pk)
    return we, eta, np.interp(we, wk, k)


# -------------------------------------------------------------------- presets

@lru_cache(maxsize=1)
def presets() -> list[dict]:
    """The rows of data/presets.tsv ("-" becomes None)."""
    rows = []
    cols = None
    with open(os.path.join(DATA_DIR, "presets.tsv"), encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("# canonical"):
                cols = line[2:].rstrip("\n").split("\t")
                continue
            if line.startswith("#") or not line.strip():
                continue
            vals = [None if v == "-" else v for v in line.rstrip("\n").split("\t")]
            rows.append(dict(zip(cols, vals)))
    return rows


_FORMAT_COLUMN = {"pbrt-v4": "pbrt-v4", "mitsuba-3": "mitsuba", "mitsuba-0.6": "mitsuba",
                  "luxcore": "luxcore", "luxrender": "luxrender"}


def canonical_name(name: str) -> str | None:
    """The canonical name of a preset given in any renderer's vocabulary
    (``Au``, ``gold``, ``metal-Au``, ``metal-Au-eta``, ``bk7``...), or None."""
    n = name.strip()
    if n.startswith("metal-") and n.endswith(("-eta", "-k")):
        n = n.rsplit("-", 1)[0]
    low = n.lower()
    for row in presets():
        if any(v is not None and v.lower() == low
               for key, v in row.items() if key not in ("kind",)):
            return row["canonical"]
    return None


def preset_for(name: str, target_format: str) -> str | None:
    """What `target_format` calls the preset `name` (any vocabulary), or None
    when the target has no such preset (the writer then uses RGB or a
    spectrum and says so)."""
    col = _FORMAT_COLUMN.get(target_format)
    canon = canonical_name(name)
    if col is None or canon is None:
        return None
    row = next(r for r in presets() if r["canonical"] == canon)
    return row[col]


@lru_cache(maxsize=None)
def metal_rgb(name: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(eta RGB, k RGB) of a named metal (any vocabulary), for RGB-only
    targets: pbrt's `METAL_RGB` where it has the metal (computed the same
    way), else integrated here from the measured table."""
    canon = canonical_name(name)
    if canon is None or not canon.startswith("metal-"):
        raise SceneError(f"unknown metal '{name}'")
    short = canon[len("metal-"):]
    if short in METAL_RGB:
        return METAL_RGB[short]
    row = next(r for r in presets() if r["canonical"] == canon)
    if row["measured"] is None:
        raise SceneError(f"no measured eta/k data for '{name}'")
    w, eta, k = measured_eta_k(row["measured"])
    return spectrum_to_rgb(w, eta, "ior"), spectrum_to_rgb(w, k, "ior")


def glass_eta(name: str) -> float | None:
    canon = canonical_name(name)
    return GLASS_ETA.get(canon) if canon else None


def normal_reflectance(eta, k) -> np.ndarray:
    """Fresnel reflectance at normal incidence of a conductor in air,
    ``((n - 1)^2 + k^2) / ((n + 1)^2 + k^2)``, per channel."""
    n = np.asarray(eta, dtype=np.float64)
    kk = np.asarray(k, dtype=np.float64)
    return ((n - 1) ** 2 + kk ** 2) / ((n + 1) ** 2 + kk ** 2)


def conductor_k_for_reflectance(r):
    """The k that gives a conductor of index 1 the normal-incidence
    reflectance `r` (a number or RGB): R = k^2 / (4 + k^2)."""
    def one(x):
        x = min(max(float(x), 0.0), 0.9999)
        return 2 * math.sqrt(x) / math.sqrt(1 - x)
    if isinstance(r, (int, float)):
        return one(r)
    return RGB(one(r.r), one(r.g), one(r.b))


def coated_conductor_k(eta: RGB, k: RGB, coat: float, crossing: float) -> RGB:
    """Per channel, the k that gives a conductor of index `eta` in air the
    normal-incidence reflectance of the same conductor under a smooth coat of
    index `coat` (the adding equation of two smooth interfaces: R = r + (1 -
    r)^2 R_m A^2 / (1 - r R_m A^2), r the coat's Fresnel, R_m the metal's
    against index `coat`, A = `crossing` the transmittance of one crossing of
    the layer). When even k = 0 is too bright for that eta (k^2 < 0), k = 0
    is written, the closest that eta gets."""
    n, kk = np.array(eta.as_tuple()), np.array(k.as_tuple())
    r = ((coat - 1) / (coat + 1)) ** 2
    r_m = normal_reflectance(n / coat, kk / coat)
    a2 = crossing * crossing
    total = r + (1 - r) ** 2 * r_m * a2 / (1 - r * r_m * a2)
    k2 = (total * (n + 1) ** 2 - (n - 1) ** 2) / (1 - total)
    return RGB(*(float(x) for x in np.sqrt(np.maximum(k2, 0.0))))


# ------------------------------------------------------------------ blackbody

# How each renderer scales a blackbody emitter (see the module doc and
# `sceneport.scene.spectra.Blackbody`). LuxCore is absent until measured.
BLACKBODY_NORMALIZATION = {"pbrt-v4": "luminance", "pbrt-v3": "peak",
                           "mitsuba-3": "none", "mitsuba-0.6": "none"}


def _planck_luminance(kelvin: float) -> float:
    """Luminance (constant 1 -> 1) of Planck's law in W m^-2 sr^-1 nm^-1."""
    lam = np.arange(CIE_MIN, CIE_MAX + 0.5, 1.0)
    b = planck(lam, kelvin) * 1e-9  # per nm
    y = cie_xyz(lam)[:, 1]
    return float(np.sum(b * y) / np.sum(y))


def blackbody_factor(kelvin: float, source: str, target: str) -> float:
    """Multiply a blackbody emitter normalised as `source` (``luminance``,
    ``peak``, ``none``) by this to get the same emission normalised as
    `target`."""
    def to_luminance(norm: str) -> float:
        if norm == "luminance":
            return 1.0
        if norm == "peak":
            return blackbody_peak_over_luminance(kelvin)
        if norm == "none":
            return _planck_luminance(kelvin)
        raise ValueError(f"unknown blackbody normalisation '{norm}'")
    return to_luminance(source) / to_luminance(target)


"""Named spectra across renderers and measured eta/k turned into RGB."""

from __future__ import annotations

import numpy as np
import pytest

from sceneport.assets import spectra as SP
from sceneport.diagnostics import SceneError
from sceneport.scene.spectra import planck


def test_gold_reflectance_from_measured_eta_k_is_yellow_and_matches_published_f0():
    """Gold's eta/k (the measured table the mitsuba wheel ships), integrated
    to RGB, gives a normal-incidence reflectance that is yellow and matches
    the published linear-sRGB F0 of gold, (1.000, 0.782, 0.344) (Real-Time
    Rendering, 4th ed., table 9.2), within 0.05 per channel."""
    w, eta, k = SP.measured_eta_k("Au")
    eta_rgb, k_rgb = SP.spectrum_to_rgb(w, eta), SP.spectrum_to_rgb(w, k)
    f0 = SP.normal_reflectance(eta_rgb, k_rgb)
    assert f0[0] > f0[1] > f0[2] and f0[2] < 0.5 * f0[0], f0
    assert np.allclose(f0, (1.000, 0.782, 0.344), atol=0.05), f0


def test_silver_and_aluminium_are_near_neutral_copper_is_red():
    for name in ("Ag", "Al"):
        f0 = SP.normal_reflectance(*SP.metal_rgb(name))
        assert f0.max() - f0.min() < 0.1 and f0.min() > 0.85, (name, f0)
    f0 = SP.normal_reflectance(*SP.metal_rgb("copper"))
    assert f0[0] > f0[1] > f0[2], f0


@pytest.mark.parametrize("metal", ["Au", "Ag", "Al", "Cu", "Cr", "W", "TiN"])
def test_rgb_eta_k_equal_mitsuba_3_own_conductor_presets(metal):
    """Mitsuba 3's RGB variant converts its conductor presets itself: our
    integration of the same tables gives its numbers."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    params = mi.traverse(mi.load_dict({"type": "conductor", "material": metal}))
    ref_eta, ref_k = np.array(params["eta.value"]), np.array(params["k.value"])
    w, eta, k = SP.measured_eta_k(metal)
    assert np.allclose(SP.spectrum_to_rgb(w, eta), ref_eta, rtol=2e-3, atol=1e-4)
    assert np.allclose(SP.spectrum_to_rgb(w, k), ref_k, rtol=2e-3, atol=1e-4)
    assert np.allclose(SP.metal_rgb(metal), (ref_eta, ref_k), rtol=2e-3, atol=1e-4)


def test_luxcore_gold_preset_is_close_to_the_integrated_table():
    """LuxCore's metal2 'gold' preset k (slg parsematerials.cpp:
    4.03165 2.39416 1.61967) comes from the same luxpop data by another
    integration: within 2%."""
    _, k = SP.metal_rgb("gold")
    assert np.allclose(k, (4.03165, 2.39416, 1.61967), rtol=0.02)


def test_preset_names_across_formats():
    assert SP.preset_for("gold", "mitsuba-3") == "Au"
    assert SP.preset_for("Au", "luxcore") == "gold"
    assert SP.preset_for("metal-Cu-eta", "luxrender") == "copper"
    assert SP.preset_for("a-C", "luxcore") == "amorphous carbon"
    assert SP.preset_for("Cu", "pbrt-v4") == "metal-Cu"
    assert SP.preset_for("bk7", "pbrt-v4") == "glass-BK7"
    assert SP.preset_for("metal-CuZn", "mitsuba-3") is None  # Mitsuba has no brass
    assert SP.preset_for("Cr", "pbrt-v4") is None  # pbrt-v4 has no chromium
    assert SP.preset_for("unobtainium", "mitsuba-3") is None
    # every name of every row leads back to its row
    for row in SP.presets():
        for col in ("pbrt-v4", "mitsuba", "luxcore", "luxrender"):
            if row[col]:
                assert SP.canonical_name(row[col]) == row["canonical"], (row, col)


def test_metal_rgb_for_a_metal_outside_pbrt_comes_from_the_measured_table():
    eta, k = SP.metal_rgb("W")
    assert all(v > 0 for v in eta + k)
    with pytest.raises(SceneError, match="unknown metal"):
        SP.metal_rgb("glass-BK7")


def test_constant_spectrum_has_luminance_one():
    rgb = np.array(SP.spectrum_to_rgb([300.0, 900.0], [1.0, 1.0]))
    y = 0.212671 * rgb[0] + 0.715160 * rgb[1] + 0.072169 * rgb[2]
    assert abs(y - 1.0) < 1e-3


def test_cie_fit_is_within_two_percent_of_the_table():
    lam = np.arange(360.0, 831.0)
    table = SP.cie_xyz(lam)
    fit = SP.wyman_xyz(lam)  # the fit, as assets.spectra imports it from scene.spectra
    assert SP.cie_source() in ("mitsuba CIE 1931 table", "Wyman-Sloan-Shirley fit")
    ratio = fit.sum(axis=0) / table.sum(axis=0)
    assert np.all(np.abs(ratio - 1) < 0.02), ratio


def test_blackbody_normalisations_convert_between_renderers():
    t = 5500.0
    lam = np.arange(360.0, 831.0)
    y = SP.cie_xyz(lam)[:, 1]
    b = planck(lam, t) * 1e-9  # Mitsuba's units: W m^-2 sr^-1 nm^-1
    lum_none = np.sum(b * y) / np.sum(y)
    # a Mitsuba blackbody of scale 1 emits lum_none; pbrt-v4 divides its
    # blackbody by the luminance, so the same emission needs scale lum_none
    f = SP.blackbody_factor(t, SP.BLACKBODY_NORMALIZATION["mitsuba-3"], SP.BLACKBODY_NORMALIZATION["pbrt-v4"])
    assert abs(f / lum_none - 1) < 1e-9
    # pbrt-v3's peak-normalised blackbody: its luminance is that of b / max(b)
    g = SP.blackbody_factor(t, "peak", "luminance")
    lam_max = 2.8977721e-3 / t * 1e9
    peak = planck(np.array([lam_max]), t)[0] * 1e-9
    assert abs(g - lum_none / peak) / g < 0.02  # the peak helper uses the CIE fit
    assert abs(SP.blackbody_factor(t, "none", "peak") - peak) / peak < 0.02
    assert abs(SP.blackbody_factor(t, "none", "peak") * SP.blackbody_factor(t, "peak", "none") - 1) < 1e-12


def test_spd_errors_are_located(tmp_path):
    p = tmp_path / "bad.spd"
    p.write_text("400 1\n# comment\n500 x\n")
    with pytest.raises(SceneError) as e:
        SP.read_spd(str(p))
    assert str(e.value).startswith(f"{p}:3:1: error:")

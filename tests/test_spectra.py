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


# CIE D65, 380-780 nm every 10 nm (CIE 15:2004 table T.1, relative to 100 at 560 nm)
D65_10NM = [49.98, 54.65, 82.75, 91.49, 93.43, 86.68, 104.86, 117.01, 117.81, 114.86, 115.92, 108.81, 109.35,
            107.80, 104.79, 107.69, 104.41, 104.05, 100.00, 96.33, 95.79, 88.69, 90.01, 89.60, 87.70, 83.29,
            83.70, 80.03, 80.21, 82.28, 78.28, 69.72, 71.61, 74.35, 61.60, 69.89, 75.09, 63.59, 46.42, 66.81,
            63.38]


def test_a_constant_reflectance_of_one_half_is_one_half_grey():
    """A reflectance is its colour under D65, sRGB's white: a flat 0.5 stays
    0.5 in every channel (the equal-energy weighting that suits emission
    would make it pink: 0.60 0.47 0.45)."""
    rgb = SP.spectrum_to_rgb([300.0, 900.0], [0.5, 0.5], "reflectance")
    assert np.allclose(rgb, 0.5, atol=2e-3), rgb
    assert not np.allclose(SP.spectrum_to_rgb([300.0, 900.0], [0.5, 0.5], "emission"), 0.5, atol=0.02)


def test_the_d65_illuminant_as_emission_is_white():
    lam = np.arange(380.0, 781.0, 10.0)
    rgb = np.array(SP.spectrum_to_rgb(lam, D65_10NM, "emission"))
    assert np.allclose(rgb / rgb.mean(), 1.0, atol=5e-3), rgb
    y = 0.212671 * rgb[0] + 0.715160 * rgb[1] + 0.072169 * rgb[2]
    assert abs(y / 100.0 - 1.0) < 0.02  # its luminance: D65 is about 100 over the visible range


def test_spectra_become_the_rgb_mitsuba_3_rgb_variants_give_them():
    """Mitsuba 3 (scalar_rgb) converts a reflectance spectrum under D65 and
    an emitter's without it (mitsuba3 src/core/properties.cpp): ours agree
    within 0.3%."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    lam = np.arange(360.0, 831.0, 10.0)
    vals = 0.1 + 0.8 * np.exp(-((lam - 600.0) / 60.0) ** 2)  # an orange
    pairs = [(float(a), float(b)) for a, b in zip(lam, vals)]
    refl = mi.traverse(mi.load_dict({"type": "diffuse", "reflectance": {"type": "spectrum", "value": pairs}}))
    emit = mi.traverse(mi.load_dict({"type": "constant", "radiance": {"type": "spectrum", "value": pairs}}))
    assert np.allclose(SP.spectrum_to_rgb(lam, vals, "reflectance"), np.array(refl["reflectance.value"]),
                       rtol=3e-3, atol=1e-4)
    assert np.allclose(SP.spectrum_to_rgb(lam, vals, "emission"), np.array(emit["radiance.value"]),
                       rtol=3e-3, atol=1e-4)


@pytest.mark.parametrize("metal, bound", [("Au", 0.06), ("Cu", 0.03), ("Al", 0.02), ("Ag", 0.01), ("Cr", 0.06)])
def test_rgb_eta_k_give_about_the_spectral_reflectance_of_the_metal(metal, bound):
    """eta/k converted as Mitsuba 3 converts its presets (kind ``ior``) give
    an F0 near the metal's spectral F0 seen under D65 (what pbrt-v4 renders):
    measured 0.055 (Au), 0.028 (Cu), 0.015 (Al), 0.009 (Ag), 0.053 (Cr) at
    most per channel. Converting eta and k under D65 instead would be closer
    (0.047, 0.010, 0.001, 0.001, 0.003) but no longer what Mitsuba 3 renders."""
    w, eta, k = SP.measured_eta_k(metal)
    spectral_f0 = SP.spectrum_to_rgb(w, SP.normal_reflectance(eta, k), "reflectance")
    rgb_f0 = SP.normal_reflectance(SP.spectrum_to_rgb(w, eta, "ior"), SP.spectrum_to_rgb(w, k, "ior"))
    assert np.abs(rgb_f0 - spectral_f0).max() <= bound, (rgb_f0, spectral_f0)


def test_an_unknown_spectrum_kind_is_refused():
    with pytest.raises(ValueError, match="unknown spectrum kind"):
        SP.spectrum_to_rgb([400.0, 700.0], [1.0, 1.0], "albedo")


def test_luxcore_writer_converts_a_reflectance_and_an_emission_spectrum_by_their_kind(tmp_path):
    """pbrt-v4 spectra written for LuxCore (RGB only): a flat reflectance of
    0.5 becomes kd 0.5 grey, a D65-shaped emission becomes white of
    luminance 1."""
    import re
    import sceneport
    d65 = " ".join(f"{lam} {v}" for lam, v in zip(range(380, 781, 10), D65_10NM))
    (tmp_path / "s.pbrt").write_text(f"""LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" 30
Film "rgb" "integer xresolution" 8 "integer yresolution" 8 "string filename" "s.exr"
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "spectrum L" [ {d65} ]
  Shape "trianglemesh" "point3 P" [-1 -1 2  1 -1 2  1 1 2  -1 1 2] "integer indices" [0 2 1 0 3 2]
AttributeEnd
Material "diffuse" "spectrum reflectance" [ 300 0.5 900 0.5 ]
Shape "trianglemesh" "point3 P" [-5 -5 0  5 -5 0  5 5 0  -5 5 0] "integer indices" [0 1 2 0 2 3]
""")
    out = sceneport.write(sceneport.read(tmp_path / "s.pbrt"), tmp_path / "lux", "luxcore")
    scn = (tmp_path / "lux" / "s.scn").read_text()
    kd = [float(x) for x in re.search(r"\.kd = ([\d. ]+)\n", scn).group(1).split()]
    assert np.allclose(kd, 0.5, atol=2e-3), kd
    emission = [float(x) for x in re.search(r"\.emission = ([\d. e+-]+)\n", scn).group(1).split()]
    # at luminance 1, as pbrt-v4 takes a light's spectrum (its lights.cpp)
    assert np.allclose(emission, 1.0, atol=5e-3), emission
    assert any("sampled spectrum written as RGB" in d.message for d in out.diagnostics)

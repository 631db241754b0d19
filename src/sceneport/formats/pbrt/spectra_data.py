"""pbrt's built-in names and their RGB approximations.

`NAMED_SPECTRA` is pbrt-v4's list of named spectra (src/pbrt/util/spectrum.cpp).
`METAL_RGB` gives, for the metals among them, an RGB eta and k for renderers
that take neither names nor tabulated spectra. Spectral data: for Ag, Al, Au
and Cu the tables Mitsuba 3 (3.9.1) ships as mitsuba/data/ior/<M>.eta.spd and
<M>.k.spd (luxpop.com data; the same numbers as pbrt-v4's Ag/Al/Au/Cu tables);
Mitsuba has no brass table, so CuZn uses pbrt-v4's own CuZn_eta / CuZn_k
tables (src/pbrt/util/spectrum.cpp). Conversion: the one Mitsuba 3's RGB
variants apply to their conductor presets (spectrum_list_to_srgb with
bounded=False, d65=False): the table, linearly interpolated, is sampled at
1000 evenly spaced wavelengths over 360-830 nm, weighted by the CIE 1931
2-degree colour matching functions with no illuminant (equal energy), scaled
so that a constant spectrum of 1 has Y = 1, and the XYZ is taken to linear
sRGB (Rec. 709 primaries) with the standard matrix, without white-point
adaptation. Ag, Al, Au and Cu thus match Mitsuba's scalar_rgb conductor
presets to within 1e-6 before rounding to 4 decimals. These approximate a
spectral quantity (a D65-weighted conversion would give visibly different
numbers), and writers say so when they use them.
"""

NAMED_SPECTRA = {
    *(f"metal-{m}-{p}" for m in ("Ag", "Al", "Au", "Cu", "CuZn", "MgO", "TiO2") for p in ("eta", "k")),
    *(f"glass-{g}" for g in ("BK7", "BAF10", "FK51A", "LASF9", "F5", "F10", "F11")),
    "stdillum-A", "stdillum-D50", "stdillum-D65", "stdillum-F1", "stdillum-F2", "stdillum-F3",
    "stdillum-F4", "stdillum-F5", "stdillum-F6", "stdillum-F7", "stdillum-F8", "stdillum-F9",
    "stdillum-F10", "stdillum-F11", "stdillum-F12", "illum-acesD60",
    "canon_eos_100d_r", "canon_eos_100d_g", "canon_eos_100d_b",
}

# Approximate refractive index of the named glasses at 550 nm (Sellmeier data
# of the Schott and Ohara catalogues), for writers that need a single eta.
GLASS_ETA = {
    "glass-BK7": 1.5185, "glass-BAF10": 1.6700, "glass-FK51A": 1.4866, "glass-LASF9": 1.8503,
    "glass-F5": 1.6034, "glass-F10": 1.6161, "glass-F11": 1.6212,
}

# (eta rgb, k rgb) per metal; see the module doc for how they were obtained.
METAL_RGB = {
    "Ag": ((0.1553, 0.1167, 0.1384), (4.8284, 3.1222, 2.1469)),
    "Al": ((1.6575, 0.8804, 0.5212), (9.2238, 6.2695, 4.8370)),
    "Au": ((0.1430, 0.3753, 1.4420), (3.9830, 2.3856, 1.6034)),
    "Cu": ((0.2010, 0.9237, 1.1022), (3.9133, 2.4530, 2.1421)),
    "CuZn": ((0.5197, 0.4886, 1.0420), (4.3305, 2.5481, 1.5922)),
}

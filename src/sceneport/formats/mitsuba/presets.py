"""Mitsuba's named data: index-of-refraction presets, conductor presets, and
the plugin names each version knows (so that an unknown name is an error and
a known one without canonical meaning is kept as unknown)."""

from __future__ import annotations

# mitsuba3 include/mitsuba/render/ior.h (the same table as 0.6's libcore/ior.cpp).
IOR = {
    "vacuum": 1.0, "helium": 1.000036, "hydrogen": 1.000132, "air": 1.000277,
    "carbon dioxide": 1.00045, "water": 1.3330, "acetone": 1.36, "ethanol": 1.361,
    "carbon tetrachloride": 1.461, "glycerol": 1.4729, "benzene": 1.501, "silicone oil": 1.52045,
    "bromine": 1.661, "water ice": 1.31, "fused quartz": 1.458, "pyrex": 1.470,
    "acrylic glass": 1.49, "polypropylene": 1.49, "bk7": 1.5046, "sodium chloride": 1.544,
    "amber": 1.55, "pet": 1.5750, "diamond": 2.419,
}

# Conductor presets (mitsuba3 resources/data/ior/*.spd; 0.6 data/ior). The
# canonical names follow pbrt-v4 (`metal-Cu-eta`); the ones pbrt-v4 does not
# have keep the same pattern with Mitsuba's name, so a Mitsuba writer gets its
# preset back and others know what is meant.
CONDUCTORS = ("a-C", "Ag", "Al", "AlAs", "AlAs_palik", "AlSb", "AlSb_palik", "Au", "Au_palik", "Be",
              "Be_palik", "Cr", "CsI", "CsI_palik", "Cu", "Cu_palik", "Cu2O", "Cu2O_palik", "CuO",
              "CuO_palik", "d-C", "d-C_palik", "Hg", "Hg_palik", "HgTe", "HgTe_palik", "Ir", "Ir_palik",
              "K", "K_palik", "Li", "Li_palik", "MgO", "MgO_palik", "Mo", "Mo_palik", "Na_palik", "Nb",
              "Nb_palik", "Ni_palik", "Rh", "Rh_palik", "Se", "Se_palik", "SiC", "SiC_palik", "SnTe",
              "SnTe_palik", "Ta", "Ta_palik", "Te", "Te_palik", "ThF4", "ThF4_palik", "TiC", "TiC_palik",
              "TiN", "TiN_palik", "TiO2", "TiO2_palik", "VC", "VC_palik", "V_palik", "VN", "VN_palik", "W",
              "W_palik", "CuZn")


def conductor_names(material: str) -> tuple[str, str]:
    return f"metal-{material}-eta", f"metal-{material}-k"


# Plugin names per tag, Mitsuba 3 (src/*/*.cpp) and 0.6 (src/*/*.cpp): the
# union, since one reader serves both.
KNOWN = {
    "bsdf": {"diffuse", "roughdiffuse", "dielectric", "thindielectric", "roughdielectric", "conductor",
             "roughconductor", "plastic", "roughplastic", "coating", "roughcoating", "bumpmap", "normalmap",
             "blendbsdf", "mixturebsdf", "mask", "twosided", "difftrans", "principled", "principledthin",
             "null", "phong", "ward", "hk", "irawan", "dipole", "measured", "measured_polarized", "hair",
             "polarizer", "retarder", "circular", "pplastic", "sssbsdf", "bsdf_wrapper"},
    "texture": {"bitmap", "checkerboard", "scale", "gridtexture", "curvature", "vertexcolors", "wireframe",
                "mesh_attribute", "volume", "bitmap_ctx"},
    "emitter": {"area", "point", "spot", "directional", "directionalarea", "constant", "envmap", "sun", "sky",
                "sunsky", "timed_sunsky", "projector", "collimated", "spot"},
    "shape": {"obj", "ply", "serialized", "sphere", "disk", "rectangle", "cube", "cylinder", "shapegroup",
              "instance", "hair", "heightfield", "bsplinecurve", "linearcurve", "merge", "sdfgrid",
              "ellipsoids", "ellipsoidsmesh"},
    "sensor": {"perspective", "thinlens", "orthographic", "telecentric", "spherical", "irradiancemeter",
               "radiancemeter", "fluencemeter", "perspective_rdist", "distant", "batch"},
    "film": {"hdrfilm", "ldrfilm", "mfilm", "tiledhdrfilm", "specfilm"},
    "rfilter": {"box", "tent", "gaussian", "mitchell", "catmullrom", "lanczos"},
    "sampler": {"independent", "stratified", "multijitter", "orthogonal", "ldsampler", "halton", "hammersley",
                "sobol"},
    "integrator": {"path", "volpath", "volpathmis", "direct", "bdpt", "ptracer", "photonmapper", "ppm", "sppm",
                   "pssmlt", "mlt", "erpt", "vpl", "ao", "aov", "moment", "depth", "stokes", "field",
                   "volpath_simple", "volpath_mis", "prbvolpath", "prb", "prb_basic", "direct_projective",
                   "prb_projective", "multichannel", "irrcache", "adaptive"},
    "medium": {"homogeneous", "heterogeneous"},
    "phase": {"isotropic", "hg", "rayleigh", "blendphase", "tabphase", "sggx", "kkay", "microflake", "mixturephase"},
    "volume": {"constvolume", "gridvolume", "const", "grid", "hgridvolume", "volcache"},
    "spectrum": {"blackbody", "d65", "uniform", "srgb", "regular", "irregular", "rawconstant"},
    "subsurface": {"dipole", "singlescatter"},
}

"""pbrt-v3 and pbrt-v4 reader: directives lowered to the canonical Scene.

Each version's own defaults and semantics are applied here (pbrt-v3 from
src/materials/*.cpp, src/core/api.cpp; pbrt-v4 from src/pbrt/materials.cpp,
lights.cpp, scene.cpp): roughness remaps, material and light defaults, mix
order, light scale/power, film exposure. Every parameter is either looked up
or reported as unused with its location.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace

import numpy as np

from ...diagnostics import Diagnostics, SceneError
from ...scene import camera as cam
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.scene import Scene
from ...scene.spectra import (RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_peak_over_luminance,
                               sampled_luminance)
from . import transforms as X
from .parser import V3_ONLY_TYPES, V4_ONLY_DIRECTIVES, V4_ONLY_TYPES, Directive, Param, ParamSet, Parser
from .scene_api import DirectiveReader, keep_rest, paused_gc, plain, quadric, report_unused, tri_indices, window
from .spectra_data import NAMED_SPECTRA

V4_MATERIALS = {"diffuse", "coateddiffuse", "coatedconductor", "conductor", "dielectric",
                "thindielectric", "diffusetransmission", "interface", "measured"}
V3_MATERIALS = {"matte", "plastic", "metal", "glass", "mirror", "uber", "substrate", "translucent",
                "disney", "fourier", "kdsubsurface"}
V4_NAMES = {"Film": {"rgb", "gbuffer", "spectral"}, "Sampler": {"zsobol", "paddedsobol", "pmj02bn", "independent"},
            "Integrator": {"simplepath", "lightpath", "randomwalk", "simplevolpath"},
            "Shape": {"bilinearmesh"}}
V3_NAMES = {"Film": {"image"}, "Sampler": {"lowdiscrepancy", "02sequence", "random", "maxmindist"},
            "Integrator": {"directlighting", "whitted"},
            "Shape": {"cone", "paraboloid", "hyperboloid", "heightfield", "nurbs"},
            "AreaLightSource": {"area"}}


def detect_version(directives: list[Directive]) -> str:
    """'pbrt-v4' or 'pbrt-v3' from what only one version has."""
    v3 = v4 = 0
    has_world_end = False
    for d in directives:  # once per directive: kept lean for files of many statements
        name, args = d.name, d.args
        if name in V4_ONLY_DIRECTIVES:
            v4 += 3
        elif name == "WorldEnd":
            has_world_end = True
        elif name == "Texture" and len(args) > 1:
            v4 += args[1] == "spectrum"
            v3 += args[1] == "color"
        mtype = None
        if args:
            a0 = args[0]
            if isinstance(a0, str):
                v4 += a0 in V4_NAMES.get(name, ())
                v3 += a0 in V3_NAMES.get(name, ())
                if name == "Material":
                    mtype = a0
        for p in d.params.params:
            if p.type in V4_ONLY_TYPES:
                v4 += 1
            elif p.type in V3_ONLY_TYPES:
                v3 += 1
            if name == "MakeNamedMaterial" and p.name == "type" and p.type == "string":
                mtype = p.values[0]
        if mtype is not None:
            v4 += mtype in V4_MATERIALS
            v3 += mtype in V3_MATERIALS
    if v4 > v3:
        return "pbrt-v4"
    if v3 > v4:
        return "pbrt-v3"
    return "pbrt-v3" if has_world_end else "pbrt-v4"


# --- roughness ---------------------------------------------------------------

def v3_roughness_to_alpha(r: float) -> float:
    """pbrt-v3 TrowbridgeReitzDistribution::RoughnessToAlpha (core/microfacet.h)."""
    x = math.log(max(r, 1e-3))
    return 1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x ** 3 + 0.000640711 * x ** 4


def v4_roughness_to_alpha(r: float) -> float:
    """pbrt-v4 TrowbridgeReitzDistribution::RoughnessToAlpha (util/scattering.h)."""
    return math.sqrt(max(r, 0.0))


def v3_alpha_to_roughness(alpha: float) -> float:
    """The inverse of the v3 polynomial (monotonic on [1e-3, 1]), by bisection."""
    lo, hi = 1e-3, 1.0
    if alpha <= v3_roughness_to_alpha(lo):
        return lo
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if v3_roughness_to_alpha(mid) < alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass
class _GState:
    ctm: list  # [start, end] transforms
    active: tuple = (True, True)
    reverse: bool = False
    material: str | None = None
    area_light: tuple | None = None  # (type, ParamSet, Directive)
    inside: str | None = None
    outside: str | None = None
    attributes: dict = field(default_factory=dict)  # v4 Attribute: target -> ParamSet
    color_space: str = "srgb"

    def copy(self) -> "_GState":
        # The CTM arrays are never changed in place (_apply and _set replace
        # them), so a copy of the list is a copy of the state.
        return _GState(list(self.ctm), self.active, self.reverse, self.material, self.area_light, self.inside,
                       self.outside, dict(self.attributes), self.color_space)


class _Reader(DirectiveReader):
    def __init__(self, path: str, version: str, diags: Diagnostics):
        super().__init__(path, diags)
        self.v4 = version == "pbrt-v4"
        self.version = version
        self.format_name = version
        self.scene = Scene(base_dir=os.path.dirname(os.path.abspath(path)), source_format=version)
        self._version_defaults()
        identity = np.eye(4)
        self.gs = _GState(ctm=[identity, identity])  # one array while there is no motion (_apply)
        self.spd_cache: dict[str, SampledSpectrum] = {}
        self._curve_run: dict | None = None  # the curves being gathered into one Curves (_curve)
        self.realistic_loc = None  # where a realistic Camera was, for its thin-lens equivalent (_finish)
        self.integrator_loc = None  # where the Integrator was, for the media warning (_finish)

    def _version_defaults(self):
        """What each version renders with when a directive is absent
        (pbrt-v3 api.cpp RenderOptions; pbrt-v4 scene.cpp)."""
        o = self.scene.options
        if self.v4:
            o.film = cam.Film(width=1280, height=720)
            o.filter = cam.PixelFilter("gaussian", (1.5, 1.5), sigma=0.5)
            o.sampler = cam.Sampler("zsobol", 16)
            o.integrator = cam.Integrator("volpath", 5)
        else:
            o.film = cam.Film(width=640, height=480)
            o.filter = cam.PixelFilter("box", (0.5, 0.5))
            o.sampler = cam.Sampler("halton", 16)
            o.integrator = cam.Integrator("path", 5)
        o.camera = cam.Camera(fov=90.0, fov_axis="smaller")

    # ----------------------------------------------------------------- helpers

    def _apply(self, m: np.ndarray):
        ctm = self.gs.ctm
        if ctm[0] is ctm[1] and self.gs.active == (True, True):  # no motion: one product, shared
            ctm[0] = ctm[1] = ctm[0] @ m
            return
        for i in (0, 1):
            if self.gs.active[i]:
                ctm[i] = ctm[i] @ m

    def _set(self, m: np.ndarray):
        if self.gs.active == (True, True):
            self.gs.ctm[0] = self.gs.ctm[1] = m.copy()  # shared: never changed in place
            return
        for i in (0, 1):
            if self.gs.active[i]:
                self.gs.ctm[i] = m.copy()

    # --------------------------------------------------------------- spectra

    def spectrum(self, p: Param, light: bool = False):
        """A spectrum-valued parameter as a canonical value and a scale factor
        (v3 ``blackbody [T s]`` carries its own scale)."""
        v, s = self._spectrum(p, light)
        if light and not self.v4:
            # Canonical light spectra are luminance-normalised (lights.py);
            # pbrt-v3 uses them as given, so the luminance moves into the scale.
            if isinstance(v, Blackbody):
                return Blackbody(v.kelvin, "luminance"), s * blackbody_peak_over_luminance(v.kelvin)
            if isinstance(v, SampledSpectrum):
                return v, s * sampled_luminance(v)
        return v, s

    def _spectrum(self, p: Param, light: bool = False):
        v = p.values
        if p.type in ("rgb", "color"):
            if len(v) != 3:
                raise SceneError(f"parameter {p.decl}: expected 3 values, got {len(v)}", p.loc)
            return RGB(float(v[0]), float(v[1]), float(v[2])), 1.0
        if p.type == "xyz":
            x, y, z = (float(a) for a in v[:3])
            return RGB(3.2404542 * x - 1.5371385 * y - 0.4985314 * z,
                       -0.9692660 * x + 1.8760108 * y + 0.0415560 * z,
                       0.0556434 * x - 0.2040259 * y + 1.0572252 * z), 1.0
        if p.type == "float":
            if len(v) != 1:
                raise SceneError(f"parameter {p.decl}: expected one value, got {len(v)}", p.loc)
            return float(v[0]), 1.0
        if p.type == "blackbody":
            if self.v4:
                if len(v) != 1:
                    raise SceneError(f"parameter {p.decl}: pbrt-v4 blackbody takes one temperature, got {len(v)} values", p.loc)
                return Blackbody(float(v[0]), "luminance" if light else "peak"), 1.0
            if len(v) == 1:
                return Blackbody(float(v[0]), "peak"), 1.0
            if len(v) != 2:
                raise SceneError(f"parameter {p.decl}: pbrt-v3 blackbody takes [temperature scale], got {len(v)} values", p.loc)
            return Blackbody(float(v[0]), "peak"), float(v[1])
        if p.type == "spectrum":
            if len(v) and isinstance(v[0], str):
                if len(v) != 1:
                    raise SceneError(f"parameter {p.decl}: expected one file or spectrum name", p.loc)
                name = v[0]
                if name in NAMED_SPECTRA and not os.path.exists(self._resolve(name)):
                    if not self.v4:
                        self.warn("approximated", f"named spectrum '{name}' is a pbrt-v4 name; read as such", p.loc)
                    return NamedSpectrum(name), 1.0
                return self._spd(name, p), 1.0
            a = np.asarray(v, dtype=np.float64)
            if a.size % 2 or a.size == 0:
                raise SceneError(f"parameter {p.decl}: expected (wavelength, value) pairs, got {a.size} values", p.loc)
            return SampledSpectrum(tuple(a[0::2].tolist()), tuple(a[1::2].tolist())), 1.0
        raise SceneError(f"parameter {p.decl}: expected a spectrum (rgb, spectrum, blackbody)", p.loc)

    def _spd(self, name: str, p: Param) -> SampledSpectrum:
        full = self._resolve(name)
        if full in self.spd_cache:
            return self.spd_cache[full]
        try:
            with open(full, encoding="utf-8") as f:
                nums = [float(t) for line in f for t in line.split("#", 1)[0].split()]
        except OSError:
            raise SceneError(f"parameter {p.decl}: spectrum file not found: '{name}'", p.loc) from None
        except ValueError:
            raise SceneError(f"parameter {p.decl}: '{name}' is not a spectrum file of numbers", p.loc) from None
        if len(nums) % 2 or not nums:
            raise SceneError(f"parameter {p.decl}: '{name}' needs (wavelength, value) pairs", p.loc)
        s = SampledSpectrum(tuple(nums[0::2]), tuple(nums[1::2]), source_file=name)
        self.spd_cache[full] = s
        self.scene.source_files.append(full)
        return s

    def tex_key(self, name: str, kind: str, p: Param | None) -> str:
        key = self.tex_keys.get((kind, name))
        if key is None:
            loc = p.loc if p is not None else None
            raise SceneError(f"undefined {kind} texture '{name}'", loc)
        return key

    colour_types = ("rgb", "color", "spectrum", "blackbody", "xyz", "texture", "float")

    def _colour_value(self, p: Param):
        v, s = self.spectrum(p)
        if s != 1.0:
            v = v.scaled(s) if isinstance(v, RGB) else v
        return v

    def roughness(self, ps: ParamSet, default_r: float, remap_default=True, zero_is_smooth=False) -> M.Roughness:
        """The material's microfacet roughness as alphas. pbrt-v3 remaps an
        exact 0 to alpha 0.0474 (microfacet.h RoughnessToAlpha clamps to
        1e-3 first) except where the material tests for 0 before remapping
        and then goes specular (`zero_is_smooth`: glass.cpp, subsurface.cpp,
        kdsubsurface.cpp); metal, plastic, uber, substrate and translucent stay
        microfacet. pbrt-v4's sqrt remap keeps 0 smooth."""
        r = self.value(ps, "roughness", None, "float")
        u = self.value(ps, "uroughness", None, "float")
        v = self.value(ps, "vroughness", None, "float")
        u = r if u is None else u
        v = r if v is None else v
        u = default_r if u is None else u
        v = default_r if v is None else v
        remap = ps.bool("remaproughness", remap_default)
        if not remap:
            return M.Roughness(u, v)
        f = v4_roughness_to_alpha if self.v4 else v3_roughness_to_alpha
        if isinstance(u, T.TextureRef) or isinstance(v, T.TextureRef):
            return M.Roughness(u, v, remap=self.version)
        if self.v4 or (zero_is_smooth and u == 0 and v == 0):
            return M.Roughness(0.0 if u == 0 else f(u), 0.0 if v == 0 else f(v))
        return M.Roughness(f(u), f(v))

    # -------------------------------------------------------------- materials

    def material(self, mtype: str, ps: ParamSet, name: str, d: Directive) -> M.Material:
        v = self.value
        bump = v(ps, "displacement" if self.v4 else "bumpmap", None, "float")
        if self.v4 and not ps.has("displacement") and ps.has("bumpmap"):
            bump = v(ps, "bumpmap", None, "float")
        normal_map = ps.string("normalmap") if self.v4 else None
        if normal_map:
            self.scene.source_files.append(self._resolve(normal_map))
        base = dict(name=name, bump=bump, normal_map=normal_map)
        if mtype in ("diffuse", "matte"):
            return M.Diffuse(**base, reflectance=v(ps, "reflectance" if self.v4 else "Kd", 0.5),
                             sigma=v(ps, "sigma", 0.0, "float") if not self.v4 else 0.0)
        if mtype == "coateddiffuse":
            return M.CoatedDiffuse(**base, diffuse=v(ps, "reflectance", 0.5), specular=1.0,
                                   eta=self._eta(ps, 1.5), roughness=self.roughness(ps, 0.0),
                                   thickness=v(ps, "thickness", 0.01, "float"), albedo=v(ps, "albedo", 0.0),
                                   g=v(ps, "g", 0.0, "float"), model="layered",
                                   max_depth=ps.int("maxdepth", 10), n_samples=ps.int("nsamples", 1))
        if mtype == "plastic":
            return M.CoatedDiffuse(**base, diffuse=v(ps, "Kd", 0.25), specular=v(ps, "Ks", 0.25), eta=1.5,
                                   roughness=self.roughness(ps, 0.1), thickness=0.0, model="pbrt-v3-plastic")
        if mtype == "substrate":
            # FresnelBlend's Rs (Ks) is the coat's normal-incidence reflectance:
            # canonically an eta with a specular ratio (luxcore/semantics.py coat_from_ks)
            from ..luxcore.semantics import coat_from_ks
            ks = v(ps, "Ks", 0.5)
            eta, spec = coat_from_ks(ks) if isinstance(ks, (int, float, RGB)) else (1.5, ks)
            return M.CoatedDiffuse(**base, diffuse=v(ps, "Kd", 0.5), specular=spec, eta=eta,
                                   roughness=self.roughness(ps, 0.1), thickness=0.0, model="ashikhmin-shirley")
        if mtype == "uber":
            kr, kt, opacity = v(ps, "Kr", 0.0), v(ps, "Kt", 0.0), v(ps, "opacity", 1.0)
            if kr == 0.0 and kt == 0.0 and opacity == 1.0 or (kr == RGB(0, 0, 0) and kt in (0.0, RGB(0, 0, 0))):
                # uber's coat Fresnel is FresnelDielectric(1, eta) (materials/uber.cpp),
                # plastic's FresnelDielectric(1.5, 1): not the same lobe.
                return M.CoatedDiffuse(**base, diffuse=v(ps, "Kd", 0.25), specular=v(ps, "Ks", 0.25),
                                       eta=self._eta(ps, 1.5), roughness=self.roughness(ps, 0.1),
                                       thickness=0.0, model="pbrt-v3-uber")
            return self._unknown(mtype, ps, base, d, extra={"Kr": kr, "Kt": kt, "opacity": opacity})
        if mtype in ("conductor", "metal"):
            refl = v(ps, "reflectance", None) if self.v4 else None
            eta = k = None
            if refl is None:
                prefix = "metal-Cu"
                eta = v(ps, "eta", NamedSpectrum(f"{prefix}-eta"))
                k = v(ps, "k", NamedSpectrum(f"{prefix}-k"))
            return M.Conductor(**base, eta=eta, k=k, reflectance=refl,
                               roughness=self.roughness(ps, 0.0 if self.v4 else 0.01))
        if mtype == "mirror":
            return M.Conductor(**base, reflectance=v(ps, "Kr", 0.9), roughness=M.Roughness())
        if mtype == "dielectric" or mtype == "thindielectric":
            return M.Dielectric(**base, eta=self._eta(ps, 1.5),
                                roughness=self.roughness(ps, 0.0) if mtype == "dielectric" else M.Roughness(),
                                thin=mtype == "thindielectric")
        if mtype == "glass":
            return M.Dielectric(**base, eta=self._eta(ps, 1.5), roughness=self.roughness(ps, 0.0, zero_is_smooth=True),
                                reflectance=v(ps, "Kr", 1.0), transmittance=v(ps, "Kt", 1.0))
        if mtype == "diffusetransmission":
            return M.DiffuseTransmission(**base, reflectance=v(ps, "reflectance", 0.25),
                                         transmittance=v(ps, "transmittance", 0.25), scale=v(ps, "scale", 1.0, "float"))
        if mtype == "translucent":
            ks = v(ps, "Ks", 0.25)
            if ks not in (0.0, RGB(0, 0, 0)):
                return self._unknown(mtype, ps, base, d)
            kd, refl, trans = v(ps, "Kd", 0.25), v(ps, "reflect", 0.5), v(ps, "transmit", 0.5)
            self.roughness(ps, 0.1)  # no specular lobe: roughness has no effect
            r, t = _mul(kd, refl), _mul(kd, trans)
            if r is None or t is None:
                self.warn("approximated", "translucent: the product of textured Kd and reflect/transmit cannot be "
                          "formed; the textured factor is used alone", d.loc)
            return M.DiffuseTransmission(**base, reflectance=_mul_or_texture(kd, refl, r),
                                         transmittance=_mul_or_texture(kd, trans, t))
        if mtype == "coatedconductor":
            refl = v(ps, "reflectance", None)
            ceta = ck = None
            if refl is None:
                ceta = v(ps, "conductor.eta", NamedSpectrum("metal-Cu-eta"))
                ck = v(ps, "conductor.k", NamedSpectrum("metal-Cu-k"))
            return M.CoatedConductor(**base, conductor_eta=ceta, conductor_k=ck, reflectance=refl,
                                     conductor_roughness=self._prefixed_roughness(ps, "conductor."),
                                     interface_eta=self._eta(ps, 1.5, "interface.eta"),
                                     interface_roughness=self._prefixed_roughness(ps, "interface."),
                                     thickness=v(ps, "thickness", 0.01, "float"), albedo=v(ps, "albedo", 0.0),
                                     g=v(ps, "g", 0.0, "float"), max_depth=ps.int("maxdepth", 10),
                                     n_samples=ps.int("nsamples", 1))
        if mtype in ("interface", "", "none"):
            return M.Interface(**base)
        if mtype == "mix":
            # v3's amount is a spectrum texture (mixmat.cpp), v4's a float one.
            amount = v(ps, "amount", 0.5, "float" if self.v4 else "spectrum")
            if self.v4:
                names = ps.strings("materials")
                if names is None or len(names) != 2:
                    raise SceneError("mix: \"string materials\" must name two materials", d.loc)
                return M.Mix(**base, materials=(names[0], names[1]), amount=amount, stochastic=True)
            m1 = ps.string("namedmaterial1")
            m2 = ps.string("namedmaterial2")
            if m1 is None or m2 is None:
                raise SceneError("mix: needs \"string namedmaterial1\" and \"string namedmaterial2\"", d.loc)
            # v3 weights namedmaterial1 by amount; canonical amount weights materials[1].
            return M.Mix(**base, materials=(m2, m1), amount=amount)
        if mtype == "disney":
            return M.Principled(**base, base_color=v(ps, "color", 0.5), metallic=v(ps, "metallic", 0.0, "float"),
                                roughness=v(ps, "roughness", 0.5, "float"), specular_tint=v(ps, "speculartint", 0.0, "float"),
                                anisotropic=v(ps, "anisotropic", 0.0, "float"), sheen=v(ps, "sheen", 0.0, "float"),
                                sheen_tint=v(ps, "sheentint", 0.5, "float"), clearcoat=v(ps, "clearcoat", 0.0, "float"),
                                clearcoat_gloss=v(ps, "clearcoatgloss", 1.0, "float"), eta=v(ps, "eta", 1.5, "float"),
                                spec_trans=v(ps, "spectrans", 0.0, "float"), diff_trans=v(ps, "difftrans", 1.0, "float"),
                                flatness=v(ps, "flatness", 0.0, "float"), thin=ps.bool("thin", False),
                                scatter_distance=v(ps, "scatterdistance", 0.0))
        if mtype == "hair":
            return self._hair(ps, base, d)
        if mtype == "measured":
            fn = ps.string("filename", "")
            return M.Measured(**base, filename=fn)
        if mtype in ("subsurface", "kdsubsurface"):
            mfp = v(ps, "mfp", None)
            refl = v(ps, "reflectance" if self.v4 else "Kd", None)
            return M.Subsurface(**base, eta=self._eta(ps, 1.33), sigma_a=v(ps, "sigma_a", None),
                                sigma_s=v(ps, "sigma_s", None), reflectance=refl, mfp=mfp,
                                preset=ps.string("name"), scale=v(ps, "scale", 1.0, "float"),
                                g=v(ps, "g", 0.0, "float"), roughness=self.roughness(ps, 0.0, zero_is_smooth=True))
        return self._unknown(mtype, ps, base, d)

    def _hair(self, ps: ParamSet, base: dict, d: Directive) -> M.Hair:
        """pbrt-v3 src/materials/hair.cpp CreateHairMaterial, pbrt-v4
        materials.cpp HairMaterial::Create: absorption from sigma_a, else
        the colour (v3 "color", v4 "reflectance" or "color"), else melanin
        (a missing concentration is 0); with none, melanin 1.3/0. Later
        ones are ignored with a warning, as pbrt does."""
        v = self.value
        sigma_a = v(ps, "sigma_a", None)
        refl = v(ps, "reflectance", None) if self.v4 else None
        colour = v(ps, "color", None)
        refl = colour if refl is None else refl
        eu, pheo = v(ps, "eumelanin", None, "float"), v(ps, "pheomelanin", None, "float")
        given = [k for k, x in (("sigma_a", sigma_a), ("reflectance", refl), ("melanin", eu if eu is not None
                                                                               else pheo)) if x is not None]
        for k in given[1:]:
            self.warn("unused-parameter", f"hair: \"{k}\" ignored since \"{given[0]}\" was given (pbrt's "
                      "precedence)", d.loc)
        h = M.Hair(**base, eta=v(ps, "eta", 1.55, "float"), beta_m=v(ps, "beta_m", 0.3, "float"),
                   beta_n=v(ps, "beta_n", 0.3, "float"), alpha=v(ps, "alpha", 2.0, "float"))
        if sigma_a is not None:
            h.sigma_a = sigma_a
        elif refl is not None:
            h.reflectance = refl
        elif eu is not None or pheo is not None:
            h.eumelanin = 0.0 if eu is None else eu
            h.pheomelanin = 0.0 if pheo is None else pheo
        return h

    def _eta(self, ps: ParamSet, default, name="eta"):
        p = ps.find(name, ("float", "spectrum", "texture"))
        if p is None and name == "eta" and not self.v4:
            p = ps.find("index", ("float",))  # pbrt-v3's older name
        if p is None:
            return default
        if p.type == "texture":
            return T.TextureRef(self.tex_key(p.values[0], "float", p))
        if p.type == "float":
            return float(p.values[0])
        return self.spectrum(p)[0]

    def _prefixed_roughness(self, ps: ParamSet, prefix: str) -> M.Roughness:
        sub = ParamSet([replace(p, name=p.name[len(prefix):]) for p in ps if p.name.startswith(prefix)
                        and p.name[len(prefix):] in ("roughness", "uroughness", "vroughness")])
        r = self.roughness(ParamSet(sub.params + [p for p in ps if p.name == "remaproughness"]), 0.0)
        for p in ps:
            if p.name.startswith(prefix) and p.name[len(prefix):] in ("roughness", "uroughness", "vroughness"):
                p.looked_up = True
        return r

    def _unknown(self, mtype, ps: ParamSet, base, d, extra=None) -> M.Unknown:
        self.warn("unknown-type", f"material '{mtype}' has no canonical family; kept as unknown "
                  "(other formats will approximate or drop it)", d.loc, "note")
        params = {}
        for p in ps:
            p.looked_up = True
            if p.name == "type" and p.type == "string":
                continue  # MakeNamedMaterial's type, not a parameter of the material
            params[f"{p.type} {p.name}"] = plain(p.values)
        return M.Unknown(**base, type=mtype, source_format=self.version, params=params)

    # --------------------------------------------------------------- textures

    def texture(self, d: Directive):
        name, kind, cls = d.args
        ps = d.params
        if kind == "color":
            kind = "spectrum"
        if kind not in ("float", "spectrum"):
            raise SceneError(f"Texture \"{name}\": type must be \"float\" or \"spectrum\", got \"{d.args[1]}\"", d.loc)
        key = name if not any(k[1] == name for k in self.tex_keys) and name not in self.scene.textures \
            else (name if (kind, name) in self.tex_keys else f"{name}@{kind}")
        v = lambda n, dflt, k=kind: self.value(ps, n, dflt, k)  # noqa: E731
        mapping = self._mapping(ps)
        if cls == "imagemap":
            fn = ps.string("filename")
            if fn is None:
                raise SceneError(f"Texture \"{name}\": imagemap needs \"string filename\"", d.loc)
            full = self._resolve(fn)
            if not os.path.exists(full):
                self.warn("missing-file", f"image texture file not found: '{fn}'", d.loc)
            else:
                self.scene.source_files.append(full)
            ext = os.path.splitext(fn)[1].lower()
            if self.v4:
                enc = ps.string("encoding", "sRGB" if ext in (".png", ".jpg", ".jpeg", ".tga", ".bmp") else "linear")
                encoding = {"sRGB": "srgb", "linear": "linear"}.get(enc, enc)
                filt = ps.string("filter", "bilinear")
            else:
                gamma = ps.bool("gamma", ext in (".png", ".tga"))
                encoding = "srgb" if gamma else "linear"
                filt = "trilinear" if ps.bool("trilinear", False) else "ewa"
            tex = T.ImageTexture(key, kind, filename=fn, encoding=encoding, mapping=mapping, filter=filt,
                                 wrap=ps.string("wrap", "repeat"), scale=ps.float("scale", 1.0),
                                 invert=ps.bool("invert", False), max_anisotropy=ps.float("maxanisotropy", 8.0))
        elif cls == "checkerboard":
            tex = T.CheckerboardTexture(key, kind, tex1=v("tex1", 1.0), tex2=v("tex2", 0.0), mapping=mapping,
                                        dimension=ps.int("dimension", 2))
            if tex.dimension == 3:  # a solid texture: world-to-texture as for fbm (passes/procedural.py)
                from ...passes import procedural as proc
                tex.mapping = proc.solid_mapping(np.linalg.inv(self.gs.ctm[0]) if self.v4 else self.gs.ctm[0])
            aamode = None if self.v4 else ps.find("aamode", ("string",))
            if aamode is not None:
                self.warn("dropped", f"checkerboard \"aamode\" {aamode.values[0]} (pbrt-v3's antialiasing "
                          "choice) is not kept; targets filter the texture their own way", aamode.loc, "note")
        elif cls == "scale":
            if self.v4:
                tex = T.ScaleTexture(key, kind, tex=v("tex", 1.0), scale=v("scale", 1.0, "float"))
            else:
                tex = T.ScaleTexture(key, kind, tex=v("tex1", 1.0), scale=v("tex2", 1.0))
        elif cls == "mix":
            tex = T.MixTexture(key, kind, tex1=v("tex1", 0.0), tex2=v("tex2", 1.0), amount=v("amount", 0.5, "float"))
        elif cls == "constant":
            tex = T.ConstantTexture(key, kind, value=v("value", 1.0))
        else:
            # procedural textures: known ones keep parsed values under their pbrt
            # names (passes/procedural.py translates them); the rest verbatim
            from ...passes import procedural as proc
            spec = proc.spec_of(self.version, cls)
            params = {}
            for sp in spec.params if spec is not None else ():
                pname = proc.param_name(sp, self.version)
                if sp.kind == "int":
                    params[pname] = ps.int(pname, proc.param_default(sp, self.version))
                elif sp.kind == "float":
                    params[pname] = ps.float(pname, proc.param_default(sp, self.version))
                else:
                    params[pname] = v(pname, proc.param_default(sp, self.version))
            if spec is not None and spec.solid:
                # v3 gives the CTM itself to IdentityMapping3D as world-to-texture
                # (api.cpp pbrtTexture); v4 its inverse (textures.cpp TextureMapping3D::Create)
                ctm = self.gs.ctm[0]
                mapping = proc.solid_mapping(np.linalg.inv(ctm) if self.v4 else ctm)
            params.update(keep_rest(ps))
            tex = T.ProceduralTexture(key, kind, type=cls, source_format=self.version, params=params, mapping=mapping)
        self.tex_keys[(kind, name)] = key
        self.scene.textures[key] = tex

    def _mapping(self, ps: ParamSet) -> T.UVMapping:
        kind = ps.string("mapping", "uv")
        m = T.UVMapping(kind=kind, su=ps.float("uscale", 1.0), sv=ps.float("vscale", 1.0),
                        du=ps.float("udelta", 0.0), dv=ps.float("vdelta", 0.0))
        if kind == "planar":
            v1 = ps.vectors("v1", ("vector3", "vector"), 3)
            v2 = ps.vectors("v2", ("vector3", "vector"), 3)
            if v1 is not None:
                m.v1 = tuple(v1[0])
            if v2 is not None:
                m.v2 = tuple(v2[0])
        if kind != "uv":
            m.transform = np.linalg.inv(self.gs.ctm[0])
        return m

    # ----------------------------------------------------------------- lights

    def light(self, d: Directive):
        ltype = d.args[0]
        ps = self._with_attributes(d.params, "light")
        m = self.gs.ctm[0].copy()
        sc, sc_factor = self._light_scale(ps)

        def spec(name, default=1.0):
            p = ps.find(name, ("rgb", "color", "spectrum", "blackbody", "xyz"))
            if p is None:
                return default, 1.0
            return self.spectrum(p, light=True)

        common = dict(medium=self.gs.outside)
        if ltype == "point":
            i, s = spec("I")
            frm = ps.point3("from", np.zeros(3))
            light = L.PointLight(transform=m @ X.translate(*frm), intensity=self._tint(i, sc_factor),
                                 scale=sc * s, power=self._power(ps), **common)
        elif ltype == "spot":
            i, s = spec("I")
            frm = ps.point3("from", np.zeros(3))
            to = ps.point3("to", np.array([0.0, 0.0, 1.0]))
            light = L.SpotLight(transform=m @ X.translate(*frm) @ X.rotate_z_to(to - frm),
                                intensity=self._tint(i, sc_factor), scale=sc * s, power=self._power(ps),
                                cone_angle=ps.float("coneangle", 30.0), cone_delta=ps.float("conedeltaangle", 5.0),
                                falloff="smoothstep" if self.v4 else "quartic", **common)
        elif ltype == "distant":
            e, s = spec("L")
            frm = ps.point3("from", np.zeros(3))
            to = ps.point3("to", np.array([0.0, 0.0, 1.0]))
            power = ps.float("illuminance") if self.v4 else None
            light = L.DistantLight(transform=m @ X.rotate_z_to(to - frm), irradiance=self._tint(e, sc_factor),
                                   scale=sc * s, power=power if power and power > 0 else None, **common)
        elif ltype == "infinite":
            fn = ps.string("filename" if self.v4 else "mapname")
            if fn is None and self.v4 and ps.has("mapname"):
                fn = ps.string("mapname")
            e, s = spec("L")
            if fn:
                full = self._resolve(fn)
                if not os.path.exists(full):
                    self.warn("missing-file", f"environment map not found: '{fn}'", d.loc)
                else:
                    self.scene.source_files.append(full)
                    if self.v4:
                        # pbrt-v4 lights.cpp: ErrorExit on a map that is not square
                        # (every writer would otherwise fail converting it)
                        from ...assets.images import image_size
                        size = image_size(full)
                        if size is not None and size[0] != size[1]:
                            raise SceneError(f"infinite light: '{fn}': image resolution {size} is non-square; "
                                             "pbrt-v4 needs an equal-area (square) environment map", d.loc)
            portal = ps.vectors("portal", ("point3",), 3) if self.v4 else None
            illum = ps.float("illuminance") if self.v4 else None
            light = L.EnvironmentLight(transform=m, radiance=self._tint(e, sc_factor), scale=sc * s,
                                       filename=fn, mapping=("equal-area" if self.v4 else "equirect") if fn else "equirect",
                                       portal=portal, illuminance=illum if illum and illum > 0 else None, **common)
        elif ltype == "goniometric":
            i, s = spec("I")
            light = L.GoniometricLight(transform=m, intensity=self._tint(i, sc_factor), scale=sc * s,
                                       filename=ps.string("filename" if self.v4 else "mapname", ""),
                                       power=self._power(ps), **common)
        elif ltype == "projection":
            i, s = spec("I") if not self.v4 else (1.0, 1.0)
            light = L.ProjectionLight(transform=m, intensity=self._tint(i, sc_factor), scale=sc * s,
                                      filename=ps.string("filename" if self.v4 else "mapname", ""),
                                      fov=ps.float("fov", 90.0 if self.v4 else 45.0), power=self._power(ps), **common)
        else:
            params = {}
            for p in ps:
                p.looked_up = True
                params[f"{p.type} {p.name}"] = plain(p.values)
            self.warn("unknown-type", f"light '{ltype}' is unknown; kept as unknown", d.loc)
            light = L.UnknownLight(transform=m, type=ltype, source_format=self.version, params=params, **common)
        if not self.v4:
            self._drop_nsamples(ps, d)
        if self.current_group is not None:
            self.warn("dropped", "a light inside ObjectBegin/ObjectEnd is ignored by pbrt", d.loc)
            return
        self.scene.lights.append(light)

    def _light_scale(self, ps: ParamSet):
        """Returns (float scale, rgb factor): v3 allows an RGB `scale`."""
        p = ps.find("scale", ("float", "rgb", "color", "spectrum"))
        if p is None:
            return 1.0, None
        if p.type == "float":
            return float(p.values[0]), None
        if self.v4:
            raise SceneError(f"parameter {p.decl}: pbrt-v4 light scale must be a float", p.loc)
        v, _ = self.spectrum(p)
        if isinstance(v, RGB):
            if v.r == v.g == v.b:
                return v.r, None
            return 1.0, v
        if isinstance(v, float):
            return v, None
        self.warn("approximated", "a spectral light scale is kept as 1", p.loc)
        return 1.0, None

    def _tint(self, value, factor):
        """A light's spectrum times a v3 RGB `scale` (None: no factor)."""
        if factor is None:
            return value
        product = _mul(value, factor)
        if product is None:
            self.warn("dropped", f"an RGB light scale {factor.as_tuple()} on a {type(value).__name__} spectrum "
                      "cannot be formed; it is not applied", None)
            return value
        return product

    def _power(self, ps: ParamSet):
        if not self.v4:
            return None
        pw = ps.float("power")
        return pw if pw is not None and pw > 0 else None

    def _drop_nsamples(self, ps: ParamSet, d: Directive):
        for name in ("nsamples", "samples"):  # infinite lights took either name
            p = ps.find(name, ("integer",))
            if p is not None:
                self.warn("dropped", f"\"integer {name}\" is a pbrt-v3 light-sampling hint that the model does not "
                          "keep", p.loc, "note")

    def area_light(self, d: Directive, ps: ParamSet) -> L.AreaEmission:
        atype = d.args[0]
        if atype not in ("diffuse", "area"):
            raise SceneError(f"AreaLightSource: unknown type \"{atype}\" (pbrt has \"diffuse\")", d.loc)
        if atype == "area":
            self.warn("deprecated", "area light type \"area\" is the old name of \"diffuse\"", d.loc, "note")
        sc, sc_factor = self._light_scale(ps)
        p = ps.find("L", ("rgb", "color", "spectrum", "blackbody", "xyz"))
        le, s = (1.0, 1.0) if p is None else self.spectrum(p, light=True)
        fn = ps.string("filename") if self.v4 else None
        if not self.v4:
            self._drop_nsamples(ps, d)
        return L.AreaEmission(radiance=self._tint(le, sc_factor), scale=sc * s, two_sided=ps.bool("twosided", False),
                              power=self._power(ps), filename=fn)

    # ----------------------------------------------------------------- shapes

    def shape(self, d: Directive):
        stype = d.args[0]
        ps = self._with_attributes(d.params, "shape")
        m0, m1 = self._transforms()
        common = dict(transform=m0, transform_end=m1, material=self.gs.material,
                      reverse_orientation=self.gs.reverse)
        if self.gs.inside is not None or self.gs.outside is not None:
            common["media"] = S.MediumInterface(self.gs.inside, self.gs.outside)
        if self.gs.area_light is not None:
            ad = self.gs.area_light
            if self.current_group is not None:
                self.warn("dropped", "pbrt does not support area lights inside object instances; the emission is ignored",
                          d.loc)
            else:
                common["emission"] = self.area_light(ad[2], ad[1])
        alpha = self.value(ps, "alpha", None, "float")
        if alpha is not None and alpha != 1.0:
            common["alpha"] = alpha
        if not self.v4:
            self.value(ps, "shadowalpha", None, "float")
        if stype in ("sphere", "disk", "cylinder"):
            shape = quadric(stype, ps, common)
        elif stype == "trianglemesh":
            shape = S.TriangleMesh(**common, mesh=self._inline_mesh(ps, d))
        elif stype == "plymesh":
            fn = ps.string("filename")
            if fn is None:
                raise SceneError("plymesh: needs \"string filename\"", d.loc)
            shape = S.TriangleMesh(**common, mesh=self._ply_mesh(fn, d.loc))
            if self.v4:
                disp = self.value(ps, "displacement", None, "float")
                if disp is not None:
                    self.warn("dropped", "plymesh displacement is not kept by the model", d.loc)
                    ps.float("edgelength")
        elif stype == "loopsubdiv":
            idx = ps.ints("indices")
            pts = ps.vectors("P", ("point3", "point"), 3)
            if idx is None or pts is None:
                raise SceneError("loopsubdiv: needs \"integer indices\" and \"point P\"", d.loc)
            shape = S.SubdivisionSurface(**common, mesh=S.MeshData(pts, tri_indices(idx, len(pts), d)),
                                         levels=_first(ps.int("levels"), None if self.v4 else ps.int("nlevels"), 3))
        elif stype == "bilinearmesh" and self.v4:
            shape = S.TriangleMesh(**common, mesh=self._bilinear_mesh(ps, d))
        elif stype == "curve":
            shape = self._curve(ps, d, common)
            if shape is None:  # appended to the Curves of the previous statement
                return
        else:
            params = keep_rest(ps)
            self.warn("unknown-type", f"shape '{stype}' has no canonical type; kept as unknown", d.loc)
            shape = S.UnknownShape(**common, type=stype, source_format=self.version, params=params)
        if self.current_group is not None:
            self.current_group.shapes.append(shape)
        else:
            self.scene.shapes.append(shape)

    def _bilinear_mesh(self, ps: ParamSet, d: Directive) -> S.MeshData:
        """pbrt-v4 `bilinearmesh` (shapes.cpp BilinearPatch::CreateMesh) as
        triangles: exact for planar patches (passes/bilinear.py)."""
        from ...passes.bilinear import triangulate
        pts = ps.vectors("P", ("point3",), 3)
        if pts is None:
            raise SceneError("bilinearmesh: needs \"point3 P\"", d.loc)
        idx = ps.ints("indices")
        if idx is None:
            if len(pts) != 4:
                raise SceneError("bilinearmesh: needs \"integer indices\" (4 per patch) unless P has 4 points", d.loc)
            idx = np.arange(4)
        if len(idx) % 4:
            raise SceneError(f"bilinearmesh: {len(idx)} indices is not a multiple of 4", ps.find("indices").loc)
        if len(idx) and (idx.min() < 0 or idx.max() >= len(pts)):
            raise SceneError(f"bilinearmesh: an index is outside the {len(pts)} points of P", ps.find("indices").loc)
        uv = ps.vectors("uv", ("point2",), 2)
        normals = ps.vectors("N", ("normal", "normal3"), 3)
        for arr, name in ((uv, "uv"), (normals, "N")):
            if arr is not None and len(arr) != len(pts):
                raise SceneError(f"bilinearmesh: {len(arr)} \"{name}\" values for {len(pts)} points",
                                 ps.find(name).loc)
        faces = ps.ints("faceIndices")
        if faces is not None:
            self.warn("dropped", "bilinearmesh faceIndices (for ptex) are not kept", ps.find("faceIndices").loc)
        mesh, curved = triangulate(pts, idx, uv, normals)
        self.warn("approximated", f"bilinearmesh read as a triangle mesh ({len(idx) // 4} patches; "
                  + (f"{curved} non-planar ones tessellated into 8x8 grids" if curved else "all planar: exact")
                  + "); pbrt-v4 output writes it as trianglemesh", d.loc, "note")
        return mesh

    def _curve(self, ps: ParamSet, d: Directive, common: dict) -> S.Curves | None:
        """One pbrt `curve`, checked as pbrt-v4 shapes.cpp Curve::Create checks
        it. Consecutive curves with the same attributes (a hair file: thousands
        of them) are gathered into one Curves with `curve_offsets`; their arrays
        are joined once, in _flush_curves."""
        from ...assets import curves as curves_io  # scenes with curves only (start-up time)
        pts = ps.vectors("P", ("point3", "point"), 3)
        if pts is None:
            raise SceneError("curve: needs \"point3 P\"", d.loc)
        w = ps.float("width", 1.0)
        w0, w1 = ps.float("width0", w), ps.float("width1", w)
        basis, degree = ps.string("basis", "bezier"), ps.int("degree", 3)
        ctype = ps.string("type", "flat")
        if ctype not in ("flat", "cylinder", "ribbon"):
            self.warn("invalid-value", f"curve type \"{ctype}\" is unknown; pbrt uses \"cylinder\"", d.loc)
            ctype = "cylinder"
        try:
            nseg = curves_io.segment_count(len(pts), basis, degree)
        except ValueError as e:
            raise SceneError(f"curve: {e}", d.loc) from None
        normals = ps.vectors("N", ("normal3", "normal"), 3)
        if ctype == "ribbon" and (normals is None or len(normals) != nseg + 1):
            raise SceneError(f"curve: a ribbon needs {nseg + 1} normals \"N\" (one per segment end)", d.loc)
        if ctype != "ribbon" and normals is not None:
            self.warn("unused-parameter", "curve normals are only used by \"ribbon\" curves (pbrt ignores them)",
                      d.loc)
            normals = None
        split = ps.int("splitdepth", 3)
        target = self.current_group.shapes if self.current_group is not None else self.scene.shapes
        run = self._curve_run
        if (run is not None and target and target[-1] is run["shape"] and common.get("emission") is None
                and common.get("alpha") is None and run["key"] == (basis, degree, ctype, split)):
            prev = run["shape"]
            same = (_same_matrix(prev.transform, common["transform"]) and prev.material == common["material"]
                    and prev.reverse_orientation == common["reverse_orientation"]
                    and prev.media == common.get("media")
                    and _same_matrix(prev.transform_end, common["transform_end"]))
            if same:
                run["points"].append(pts)
                run["widths"].append((w0, w1))
                if normals is not None:
                    run["normals"].append(normals)
                return None
        self._flush_curves()
        shape = S.Curves(**common, points=pts, basis=basis, degree=degree, curve_type=ctype, width0=w0, width1=w1,
                         normals=normals, split_depth=split)
        if shape.emission is None and shape.alpha is None:
            self._curve_run = {"shape": shape, "key": (basis, degree, ctype, split), "points": [pts],
                               "widths": [(w0, w1)], "normals": [normals] if normals is not None else []}
        return shape

    def _flush_curves(self):
        """Join the gathered curves of the current run into its Curves."""
        run = self._curve_run
        self._curve_run = None
        if run is None or len(run["points"]) == 1:
            return
        from ...assets import curves as curves_io
        c = run["shape"]
        counts = np.fromiter((len(p) for p in run["points"]), dtype=np.int64, count=len(run["points"]))
        c.points = np.concatenate(run["points"])
        c.curve_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        if run["normals"]:
            c.normals = np.concatenate(run["normals"])
        w = np.asarray(run["widths"], dtype=np.float64)
        if (w == w[0]).all():
            c.width0, c.width1 = float(w[0, 0]), float(w[0, 1])
        else:  # per-curve width0/width1, put exactly on the control points
            c.widths = curves_io.greville_widths(c.curve_offsets, c.basis, c.degree, w[:, 0], w[:, 1])
            c.width0, c.width1 = float(w[0, 0]), float(w[0, 1])

    def _inline_mesh(self, ps: ParamSet, d: Directive) -> S.MeshData:
        pts = ps.vectors("P", ("point3", "point"), 3)
        if pts is None:
            raise SceneError("trianglemesh: needs \"point3 P\"", d.loc)
        idx = ps.ints("indices")
        if idx is None:
            if len(pts) != 3:
                raise SceneError("trianglemesh: \"integer indices\" is required unless P has exactly 3 points", d.loc)
            idx = np.arange(3)
        indices = tri_indices(idx, len(pts), d)
        normals = ps.vectors("N", ("normal3", "normal"), 3)
        uv = None
        for name in ("uv", "st"):
            p = ps.find(name, ("float", "point2"))
            if p is not None:
                a = np.asarray(p.values, dtype=np.float64)
                if a.size % 2:
                    raise SceneError(f"parameter {p.decl}: odd number of values", p.loc)
                uv = a.reshape(-1, 2)
                break
        tangents = ps.vectors("S", ("vector3", "vector"), 3)
        face_ids = ps.ints("faceIndices")
        for arr, what in ((normals, "N"), (uv, "uv"), (tangents, "S")):
            if arr is not None and len(arr) != len(pts):
                raise SceneError(f"trianglemesh: {what} has {len(arr)} entries for {len(pts)} points", d.loc)
        if face_ids is not None and len(face_ids) != len(indices):
            raise SceneError(f"trianglemesh: faceIndices has {len(face_ids)} entries for {len(indices)} triangles", d.loc)
        return S.MeshData(pts, indices, normals, uv, tangents, face_ids)

    def _with_attributes(self, ps: ParamSet, target: str) -> ParamSet:
        extra = self.gs.attributes.get(target)
        return ps.extend_defaults(extra) if extra else ps

    def _params(self, d: Directive, target: str) -> ParamSet:
        return self._with_attributes(d.params, target)

    # ------------------------------------------------------------ render opts

    def camera(self, d: Directive):
        ps = d.params
        world_to_camera = self.gs.ctm[0]
        try:
            cam_to_world = np.linalg.inv(world_to_camera)
        except np.linalg.LinAlgError:
            raise SceneError("Camera: the current transform is singular", d.loc) from None
        end = None
        if not np.array_equal(self.gs.ctm[0], self.gs.ctm[1]):
            end = np.linalg.inv(self.gs.ctm[1])
        self.named_cs["camera"] = [cam_to_world.copy(), (end if end is not None else cam_to_world).copy()]
        ctype = d.args[0]
        c = cam.Camera(transform=cam_to_world, transform_end=end, medium=self.gs.outside)
        c.shutter_open = ps.float("shutteropen", 0.0)
        c.shutter_close = ps.float("shutterclose", 1.0)
        sw = window(ps, "screenwindow", "Camera", d.loc)
        if sw is not None:
            c.screen_window = sw
        c.frame_aspect_ratio = ps.float("frameaspectratio")
        if ctype in ("perspective", "orthographic", "realistic"):
            c.projection = ctype
            c.lens_radius = ps.float("lensradius", 0.0)
            c.focus_distance = ps.float("focaldistance", 1e6)
            if ctype == "perspective":
                fov = ps.float("fov", 90.0)
                half = ps.float("halffov")
                if half is not None and not ps.has("fov"):
                    fov = 2 * half
                c.fov, c.fov_axis = fov, "smaller"
            elif ctype == "realistic":
                c.params.update(keep_rest(ps, "pbrt:"))
                self.realistic_loc = d.loc
        elif ctype in ("environment", "spherical"):
            c.projection = "spherical"
            mapping = ps.string("mapping", "equalarea") if self.v4 else "equirectangular"
            c.params["mapping"] = "equirect" if mapping == "equirectangular" else "equal-area"
        else:
            raise SceneError(f"Camera: unknown type \"{ctype}\"", d.loc)
        self.scene.options.camera = c

    def film(self, d: Directive):
        ps = d.params
        ftype = d.args[0]
        f = cam.Film(kind="rgb" if ftype in ("image", "rgb") else ftype)
        if ftype not in ("image", "rgb", "gbuffer", "spectral"):
            raise SceneError(f"Film: unknown type \"{ftype}\"", d.loc)
        f.width = ps.int("xresolution", 1280 if self.v4 else 640)
        f.height = ps.int("yresolution", 720 if self.v4 else 480)
        cw = window(ps, "cropwindow", "Film", d.loc)
        if cw is not None:
            f.crop = cw
        f.filename = ps.string("filename")
        f.diagonal_mm = ps.float("diagonal", 35.0)
        if self.v4:
            f.exposure = ps.float("iso", 100.0) / 100.0  # times the shutter interval, applied at WorldBegin
            f.white_balance = ps.float("whitebalance", 0.0)
            f.sensor = ps.string("sensor", "cie1931")
            f.max_component_value = ps.float("maxcomponentvalue", math.inf)
            for name in ("savefp16",):
                val = ps.bool(name)
                if val is not None:
                    f.params[f"pbrt-v4:{name}"] = val
            pb = ps.ints("pixelbounds")
            if pb is not None:
                f.params["pbrt-v4:pixelbounds"] = [int(x) for x in pb]
            if ftype == "spectral":
                for n in ("nbuckets", "lambdamin", "lambdamax"):
                    p = ps.find(n)
                    if p is not None:
                        f.params[f"pbrt-v4:{p.type} {n}"] = plain(p.values)
            if ftype == "gbuffer":
                cs = ps.string("coordinatesystem")
                if cs:
                    f.params["pbrt-v4:coordinatesystem"] = cs
        else:
            f.exposure = ps.float("scale", 1.0)
            f.max_component_value = ps.float("maxsampleluminance", math.inf)
        self.scene.options.film = f

    def pixel_filter(self, d: Directive):
        ps = d.params
        kind = d.args[0]
        kind_c = "lanczos" if kind == "sinc" else kind
        defaults = {"box": 0.5, "gaussian": 1.5 if self.v4 else 2.0, "mitchell": 2.0, "sinc": 4.0, "triangle": 2.0}
        if kind not in defaults:
            raise SceneError(f"PixelFilter: unknown type \"{kind}\"", d.loc)
        rx, ry = ("xradius", "yradius") if self.v4 else ("xwidth", "ywidth")
        f = cam.PixelFilter(kind=kind_c, radius=(ps.float(rx, defaults[kind]), ps.float(ry, defaults[kind])))
        if kind == "gaussian":
            if self.v4:
                f.sigma = ps.float("sigma", 0.5)
            else:
                f.sigma = 1.0 / math.sqrt(2.0 * ps.float("alpha", 2.0))
        elif kind == "mitchell":
            f.b, f.c = ps.float("B", 1 / 3), ps.float("C", 1 / 3)
        elif kind == "sinc":
            f.tau = ps.float("tau", 3.0)
        self.scene.options.filter = f

    def sampler(self, d: Directive):
        ps = d.params
        kind = d.args[0]
        names = {"lowdiscrepancy": "paddedsobol", "02sequence": "paddedsobol", "random": "independent"}
        known = {"halton", "sobol", "stratified", "zsobol", "paddedsobol", "pmj02bn", "independent", "maxmindist"}
        k = names.get(kind, kind)
        if k not in known:
            raise SceneError(f"Sampler: unknown type \"{kind}\"", d.loc)
        s = cam.Sampler(kind=k)
        if k == "stratified":
            xs, ys = ps.int("xsamples", 4 if self.v4 else 2), ps.int("ysamples", 4 if self.v4 else 2)
            s.spp = xs * ys
            s.params["stratified:xsamples"], s.params["stratified:ysamples"] = xs, ys
            s.jitter = ps.bool("jitter", True)
            if not self.v4:
                dims = ps.int("dimensions")
                if dims is not None:
                    s.params["pbrt-v3:dimensions"] = dims
        else:
            s.spp = ps.int("pixelsamples", 16 if self.v4 or k != "independent" else 4)
            if not self.v4 and kind in ("lowdiscrepancy", "02sequence", "sobol", "halton", "maxmindist"):
                dims = ps.int("dimensions")
                if dims is not None:
                    s.params["pbrt-v3:dimensions"] = dims
        if self.v4:
            s.seed = ps.int("seed")
            rnd = ps.string("randomization")
            if rnd:
                s.params["pbrt-v4:randomization"] = rnd
        if k == "maxmindist":
            s.params["pbrt-v3:maxmindist"] = True
        self.scene.options.sampler = s

    def integrator(self, d: Directive):
        ps = d.params
        kind = d.args[0]
        i = cam.Integrator(kind=kind, max_depth=ps.int("maxdepth", 5))
        # The integrators each version creates (pbrt-v3 core/api.cpp
        # MakeIntegrator, pbrt-v4 cpu/integrators.cpp Integrator::Create).
        known = ({"path", "volpath", "bdpt", "mlt", "sppm", "ambientocclusion", "simplepath", "lightpath",
                  "simplevolpath", "randomwalk", "function"} if self.v4 else
                 {"path", "volpath", "bdpt", "mlt", "sppm", "ambientocclusion", "whitted", "directlighting"})
        if kind not in known:
            self.warn("unknown-type", f"integrator '{kind}' is not one of {self.version}'s; kept by name "
                      "(writers choose their path tracer)", d.loc)
        if kind == "ambientocclusion":
            i.kind = "ao"  # the canonical name (scene/camera.py Integrator)
        self.integrator_loc = d.loc
        if kind == "directlighting":
            i.kind = "direct"
            strat = ps.string("strategy")
            if strat:
                i.params["pbrt-v3:strategy"] = strat
        i.params.update(keep_rest(ps, "pbrt:"))
        self.scene.options.integrator = i

    def accelerator(self, d: Directive):
        params = {}
        for p in d.params:
            p.looked_up = True
            params[f"{p.type} {p.name}"] = plain(p.values)
        self.scene.options.params["pbrt:accelerator"] = (d.args[0], params)

    def medium(self, d: Directive):
        name = d.args[0]
        ps = self._with_attributes(d.params, "medium")
        mtype = ps.string("type")
        if mtype is None:
            raise SceneError(f"MakeNamedMedium \"{name}\": needs \"string type\"", d.loc)
        v4 = self.v4

        def sp(n, default):
            p = ps.find(n, ("rgb", "color", "spectrum", "blackbody", "xyz", "float"))
            return default if p is None else self.spectrum(p)[0]

        preset = ps.string("preset")
        common = dict(name=name, transform=self.gs.ctm[0].copy(),
                      sigma_a=sp("sigma_a", 1.0 if v4 else RGB(.0011, .0024, .014)),
                      sigma_s=sp("sigma_s", 1.0 if v4 else RGB(2.55, 3.21, 3.77)),
                      scale=ps.float("scale", 1.0), g=ps.float("g", 0.0), preset=preset)
        if v4:
            common["emission"] = sp("Le", 0.0)
            common["emission_scale"] = ps.float("Lescale", 1.0)
        if mtype == "homogeneous":
            med = MD.HomogeneousMedium(**common)
        elif mtype in ("heterogeneous", "uniformgrid"):
            nx, ny, nz = ps.int("nx", 1), ps.int("ny", 1), ps.int("nz", 1)
            dens = ps.floats("density")
            if dens is None or len(dens) != nx * ny * nz:
                raise SceneError(f"MakeNamedMedium \"{name}\": density needs nx*ny*nz = {nx * ny * nz} values", d.loc)
            med = MD.GridMedium(**common, density=dens.reshape(nz, ny, nx),
                                p0=tuple(ps.point3("p0", np.zeros(3))), p1=tuple(ps.point3("p1", np.ones(3))))
        else:
            params = keep_rest(ps)
            self.warn("unknown-type", f"medium type '{mtype}' is kept as unknown", d.loc)
            med = MD.UnknownMedium(**common, type=mtype, source_format=self.version, params=params)
        self.scene.media[name] = med

    # ----------------------------------------------------------- the driver

    def _realistic_as_thin_lens(self):
        """Field of view, lens radius and focus distance of the thin lens
        other renderers get for a realistic camera (formats/pbrt/lens.py);
        pbrt writers keep the lens file."""
        from . import lens
        opts = self.scene.options
        c, loc = opts.camera, self.realistic_loc
        name = (c.params.get("pbrt:string lensfile") or [""])[0]
        aperture = (c.params.get("pbrt:float aperturediameter") or [1.0])[0]
        focus = (c.params.get("pbrt:float focusdistance") or [10.0])[0]
        path = name if os.path.isabs(name) else os.path.join(self.scene.base_dir, name)
        try:
            rows = lens.read_lens_file(path)
            eq = lens.thin_lens_equivalent(rows, opts.film.diagonal_mm, opts.film.width, opts.film.height,
                                           float(focus), float(aperture))
        except (OSError, ValueError) as e:
            self.warn("approximated", f"realistic camera: lens file '{name}': {e}; other renderers get a "
                      f"{c.fov:g} degree pinhole", loc)
            return
        c.fov, c.fov_axis = eq["fov"], "smaller"
        c.lens_radius, c.focus_distance = eq["lens_radius"], eq["focus_distance"]
        self.warn("approximated", f"realistic camera: lens '{name}' (effective focal length "
                  f"{eq['focal_length_mm']:.4g} mm) is a thin lens of {eq['fov']:.4g} degrees and radius "
                  f"{eq['lens_radius']:.4g} for other renderers", loc, "note")

    def _finish(self):
        if self.realistic_loc is not None and self.scene.options.camera.projection == "realistic":
            self._realistic_as_thin_lens()
        self._flush_curves()
        opts = self.scene.options
        if self.scene.media and opts.integrator.kind not in ("volpath", "simplevolpath", "bdpt", "mlt"):
            # pbrt renders no media with the other integrators and says so
            # (pbrt-v3 core/api.cpp, pbrt-v4 cpu/render.cpp); targets that
            # always trace media (LuxCore, Mitsuba's volpath) will show them.
            self.warn("deprecated", f"the scene has media but pbrt's '{opts.integrator.kind}' integrator ignores "
                      "them; they are kept, and targets that render media will show them",
                      self.integrator_loc)
        if self.v4:
            c = opts.camera
            opts.film.exposure *= (c.shutter_close - c.shutter_open)

    def _d_Import(self, d):
        pass

    def _d_WorldEnd(self, d):
        if self.v4:
            self.warn("deprecated", "WorldEnd is not part of pbrt-v4", d.loc, "note")

    def _d_TransformBegin(self, d):
        if self.v4:
            self.warn("deprecated", "TransformBegin is deprecated in pbrt-v4; read as in pbrt-v3", d.loc, "note")
        super()._d_TransformBegin(d)

    def _d_Identity(self, d):
        self._set(np.eye(4))

    def _d_Transform(self, d):
        self._set(X.from_pbrt_matrix(d.args[0]))

    def _d_CoordSysTransform(self, d):
        cs = self.named_cs.get(d.args[0])
        if cs is None:
            self.warn("undefined-reference", f"coordinate system \"{d.args[0]}\" is not defined; ignored", d.loc)
            return
        for i in (0, 1):
            if self.gs.active[i]:
                self.gs.ctm[i] = cs[i].copy()

    def _d_ActiveTransform(self, d):
        a = d.args[0]
        modes = {"StartTime": (True, False), "EndTime": (False, True), "All": (True, True)}
        if a not in modes:
            raise SceneError(f"ActiveTransform: expected StartTime, EndTime or All, found '{a}'", d.loc)
        self.gs.active = modes[a]

    def _d_TransformTimes(self, d):
        self.scene.options.transform_times = (float(d.args[0]), float(d.args[1]))

    def _d_ColorSpace(self, d):
        self.gs.color_space = d.args[0]
        if d.args[0].lower() != "srgb":
            self.warn("approximated", f"color space \"{d.args[0]}\": RGB values are read as sRGB", d.loc)
        self.scene.options.params["pbrt-v4:colorspace"] = d.args[0]

    def _d_Option(self, d):
        for p in d.params:
            p.looked_up = True
            self.scene.options.params[f"pbrt-v4:option:{p.type} {p.name}"] = plain(p.values)

    def _d_Attribute(self, d):
        target = d.args[0]
        if target not in ("shape", "light", "material", "medium", "texture"):
            raise SceneError(f"Attribute: unknown target \"{target}\"", d.loc)
        prev = self.gs.attributes.get(target)
        self.gs.attributes[target] = ParamSet(list(d.params.params) + (prev.params if prev else []))

    def _d_Integrator(self, d):
        self._render_option(d)
        self.integrator(d)

    def _d_Accelerator(self, d):
        self._render_option(d)
        self.accelerator(d)

    def _d_MakeNamedMedium(self, d):
        self.medium(d)

    def _d_MediumInterface(self, d):
        inside = d.args[0]
        outside = d.args[1] if len(d.args) > 1 else inside
        for n in (inside, outside):
            if n and n not in self.scene.media:
                self.warn("undefined-reference", f"medium \"{n}\" is not defined (yet)", d.loc)
        self.gs.inside = inside or None
        self.gs.outside = outside or None

    def _d_AreaLightSource(self, d):
        self.gs.area_light = (d.args[0], self._params(d, "light"), d)


def _same_matrix(a, b) -> bool:
    """Equal 4x4 float64 matrices, or both None (bytes: cheap enough to run
    once per curve of a hair file)."""
    if a is None or b is None:
        return a is None and b is None
    return a.tobytes() == b.tobytes()


def _first(*values):
    return next(v for v in values if v is not None)


def _mul(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a * b
    if isinstance(a, RGB) and isinstance(b, (int, float)):
        return a.scaled(b)
    if isinstance(b, RGB) and isinstance(a, (int, float)):
        return b.scaled(a)
    if isinstance(a, RGB) and isinstance(b, RGB):
        return RGB(a.r * b.r, a.g * b.g, a.b * b.b)
    if _is_one(a):
        return b
    if _is_one(b):
        return a
    return None  # a texture times a value other than 1: not a value


def _is_one(v) -> bool:
    return (isinstance(v, (int, float)) and v == 1.0) or v == RGB(1.0, 1.0, 1.0)


def _mul_or_texture(a, b, product):
    if product is not None:
        return product
    return a if isinstance(a, T.TextureRef) else b


def read(path: str, version: str | None = None, diagnostics: Diagnostics | None = None) -> Scene:
    """Read a pbrt file (and its includes). `version` is 'pbrt-v3' or
    'pbrt-v4'; None detects it from the content."""
    diags = diagnostics if diagnostics is not None else Diagnostics()
    parser = Parser(path)
    with paused_gc():
        directives = list(parser.directives())
        if version is None:
            version = detect_version(directives)
        reader = _Reader(path, version, diags)
        scene = reader.run(directives)
    scene.source_files[:0] = parser.files
    report_unused(parser, diags, version, version)
    scene.diagnostics = diags
    return scene

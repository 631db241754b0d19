"""pbrt-v3 and pbrt-v4 writer.

Output is what each renderer's own parser loads: v4 files use v4 names and
parameter types, attribute blocks only and no WorldEnd; v3 files use v3
names. Roughness is written as alpha with ``remaproughness false`` so that no
remap is involved. Meshes above `INLINE_LIMIT` vertices go to binary PLY files
next to the scene file; PLY meshes of the source are copied. Whatever the
target cannot hold is reported as a diagnostic.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ...diagnostics import Diagnostics, SceneError
from ...output import Output
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.camera import convert_fov
from ...scene.scene import Scene
from ...scene.spectra import (RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_peak_over_luminance,
                               sampled_luminance)
from ..asset_copy import copy_asset
from .spectra_data import GLASS_ETA, METAL_RGB, NAMED_SPECTRA
from .transforms import is_identity, to_pbrt_matrix

INLINE_LIMIT = 4096  # vertices; larger meshes are written as binary PLY


def fmt(x: float) -> str:
    """Shortest text that reads back as the same float32-precision value."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return format(x, ".9g")


def fmt_list(values) -> str:
    return " ".join(fmt(float(v)) for v in values)


def fmt_array(a: np.ndarray) -> str:
    a = np.asarray(a).reshape(-1)
    if a.dtype.kind in "iu":
        return " ".join(map(str, a.tolist()))
    return " ".join(format(v, ".9g") for v in a.tolist())


def fmt_bool(value: bool, v4: bool) -> str:
    """pbrt-v4 writes bools bare; pbrt-v3 (and rs_pbrt) want them quoted."""
    word = "true" if value else "false"
    return word if v4 else f'"{word}"'


class _Writer:
    def __init__(self, scene: Scene, out: Output, version: str, diags: Diagnostics, main_name: str):
        self.scene = scene
        self.out = out
        self.v4 = version == "pbrt-v4"
        self.version = version
        # The image-file vocabulary of the target (passes/textures.py): rs_pbrt
        # reads pbrt-v3 with .hdr environment maps only.
        self.image_target = "pbrt-v3/rs_pbrt" if not self.v4 and out.renderer == "rs_pbrt" else version
        self.diags = diags
        self.lines: list[str] = []
        self.main_name = main_name
        self.mesh_files: dict[int, str] = {}
        self.meshes_seen: dict[int, object] = {}
        self.asset_files: dict[str, str] = {}
        self.same_family = scene.source_format in ("pbrt-v3", "pbrt-v4")
        self.same_version = scene.source_format == version
        self.mesh_count = 0

    def note(self, code: str, message: str, severity: str = "warning"):
        self.diags.add(code, message, None, severity, (self.scene.source_format, self.version))

    def emit(self, line: str, indent: int = 0):
        self.lines.append("    " * indent + line)

    # --------------------------------------------------------------- values

    def spectrum(self, name: str, value, *, light: bool = False, kind: str = "spectrum") -> tuple[str, float]:
        """`"type name" [values]` for a value, and a scale factor the caller
        must apply (blackbody normalisation differences)."""
        if isinstance(value, T.TextureRef):
            if kind == "float":  # a colour texture used as a float has a float twin (float_twins)
                return f'"texture {name}" "{getattr(self, "floats", {}).get(value.name, value.name)}"', 1.0
            return f'"texture {name}" "{value.name}"', 1.0
        if isinstance(value, (int, float)):
            if kind == "float":
                return f'"float {name}" [ {fmt(value)} ]', 1.0
            return f'"rgb {name}" [ {fmt(value)} {fmt(value)} {fmt(value)} ]', 1.0
        if isinstance(value, RGB):
            if kind == "float":  # pbrt refuses an rgb where it takes a float (a float twin's values)
                if not value.r == value.g == value.b:
                    self.note("approximated", f"'{name}': colour {value.as_tuple()} written as its luminance "
                              "where pbrt takes a float")
                return f'"float {name}" [ {fmt(value.luminance())} ]', 1.0
            return f'"rgb {name}" [ {fmt_list(value.as_tuple())} ]', 1.0
        if isinstance(value, Blackbody):
            return self._blackbody(name, value, light)
        if isinstance(value, SampledSpectrum):
            # pbrt-v3 lights use a spectrum as given; canonical ones are luminance 1.
            factor = 1.0 / max(sampled_luminance(value), 1e-12) if light and not self.v4 else 1.0
            if value.source_file:
                return f'"spectrum {name}" "{self.spd_file(value)}"', factor
            if self.out.renderer == "rs_pbrt":
                # rs_pbrt's parser drops an inline spectrum and every parameter
                # after it without a word (tests/renderers.py): RGB instead
                from ...assets.spectra import spectrum_to_rgb
                kind = "emission" if light else ("ior" if name in ("eta", "k") else "reflectance")
                rgb = spectrum_to_rgb(value.wavelengths, value.values, kind)
                self.note("approximated", f"rs_pbrt reads no inline spectrum: '{name}' written as RGB "
                          f"{tuple(round(c, 4) for c in rgb)}")
                return f'"rgb {name}" [ {fmt_list(rgb)} ]', factor
            pairs = [x for pair in zip(value.wavelengths, value.values) for x in pair]
            return f'"spectrum {name}" [ {fmt_list(pairs)} ]', factor
        if isinstance(value, NamedSpectrum):
            # pbrt-v4 fails on a name it does not have (src/pbrt/util/spectrum.cpp),
            # e.g. Mitsuba's conductor presets beyond pbrt's seven metals
            if self.v4 and value.name in NAMED_SPECTRA:
                return f'"spectrum {name}" "{value.name}"', 1.0
            version = "pbrt-v4" if self.v4 else "pbrt-v3"
            rgb = named_to_rgb(value.name)
            if rgb is None:
                self.note("dropped", f"named spectrum '{value.name}' has no {version} equivalent; written as 1")
                return f'"rgb {name}" [ 1 1 1 ]', 1.0
            self.note("approximated", f"{version} does not have the named spectrum '{value.name}': written as RGB {rgb}")
            return f'"rgb {name}" [ {fmt_list(rgb)} ]', 1.0
        raise SceneError(f"cannot write a value of type {type(value).__name__} for '{name}'")

    def spd_file(self, s: SampledSpectrum) -> str:
        """The spectrum as an .spd file in the output (copied from its source,
        or written from the values when the source file is gone)."""
        src = s.source_file if os.path.isabs(s.source_file) else os.path.join(self.scene.base_dir, s.source_file)
        if os.path.exists(src):
            return self.asset(s.source_file)
        if s.source_file in self.asset_files:
            return self.asset_files[s.source_file]
        rel = self.out.unique(os.path.join("spds", os.path.basename(s.source_file)))
        self.out.write_text(rel, "".join(f"{fmt(w)} {fmt(v)}\n" for w, v in zip(s.wavelengths, s.values)))
        self.asset_files[s.source_file] = rel
        return rel

    def _blackbody(self, name: str, bb: Blackbody, light: bool) -> tuple[str, float]:
        if self.v4:
            # v4 lights normalise a blackbody to luminance 1, materials to peak 1.
            want = "luminance" if light else "peak"
            factor = _bb_factor(bb, want)
            return f'"blackbody {name}" [ {fmt(bb.kelvin)} ]', factor
        factor = _bb_factor(bb, "peak")
        return f'"blackbody {name}" [ {fmt(bb.kelvin)} {fmt(factor)} ]', 1.0

    def roughness(self, r: M.Roughness, names=("uroughness", "vroughness"), iso_name: str | None = None) -> list[str]:
        out = []
        remap = None
        for comp in (r.alpha_u, r.alpha_v):
            if isinstance(comp, T.TextureRef):
                remap = r.remap
        if r.distribution != "ggx":
            self.note("approximated", f"{r.distribution} microfacet roughness written for pbrt's GGX (same alpha)")
        if iso_name and r.alpha_u == r.alpha_v:
            out.append(self.spectrum(iso_name, r.alpha_u, kind="float")[0])
        else:
            if iso_name and names is None:
                a = r.alpha_u if isinstance(r.alpha_u, T.TextureRef) else 0.5 * (r.alpha_u + r.alpha_v)
                self.note("approximated", "anisotropic roughness averaged: the pbrt-v3 material is isotropic")
                out.append(self.spectrum(iso_name, a, kind="float")[0])
            else:
                out.append(self.spectrum(names[0], r.alpha_u, kind="float")[0])
                out.append(self.spectrum(names[1], r.alpha_v, kind="float")[0])
        if remap is not None:
            if remap != self.version:
                self.note("approximated", f"a roughness texture meant for {remap}'s remap is used with {self.version}'s")
            out.append(f'"bool remaproughness" {fmt_bool(True, self.v4)}')
        else:
            out.append(f'"bool remaproughness" {fmt_bool(False, self.v4)}')
        return out

    # ------------------------------------------------------------ materials

    def material(self, m: M.Material, refs: dict[str, str]) -> tuple[str, list[str]]:
        """(pbrt type, parameter strings) for a material."""
        v = self.spectrum
        ps: list[str] = []
        v4 = self.v4
        if m.bump is not None:
            ps.append(v("displacement" if v4 else "bumpmap", m.bump, kind="float")[0])
        if m.normal_map:
            if v4:
                ps.append(f'"string normalmap" "{self.asset(m.normal_map)}"')
            else:
                self.note("dropped", f"material '{m.name}': pbrt-v3 has no normal maps")
        if isinstance(m, M.Diffuse):
            if v4:
                if m.sigma not in (0, 0.0):
                    self.note("approximated", f"material '{m.name}': pbrt-v4 has no Oren-Nayar; sigma dropped")
                return "diffuse", ps + [v("reflectance", m.reflectance)[0]]
            ps.append(v("Kd", m.reflectance)[0])
            if m.sigma not in (0, 0.0):
                ps.append(v("sigma", m.sigma, kind="float")[0])
            return "matte", ps
        if isinstance(m, M.Dielectric):
            eta = m.eta
            if not _is_one(m.reflectance) or not _is_one(m.transmittance):
                if v4:
                    self.note("approximated", f"material '{m.name}': pbrt-v4 dielectric has no Kr/Kt scales; dropped")
            if v4:
                ps.append(self._eta("eta", eta))
                if m.thin:
                    return "thindielectric", ps
                return "dielectric", ps + self.roughness(m.roughness)
            if isinstance(eta, (NamedSpectrum, SampledSpectrum)):
                e = GLASS_ETA.get(eta.name, 1.5) if isinstance(eta, NamedSpectrum) else _mean_in_visible(eta)
                self.note("approximated", f"material '{m.name}': pbrt-v3 glass takes a single eta; {fmt(e)} written")
                eta = e
            ps.append(v("eta", eta, kind="float")[0])
            if not _is_one(m.reflectance):
                ps.append(v("Kr", m.reflectance)[0])
            if not _is_one(m.transmittance):
                ps.append(v("Kt", m.transmittance)[0])
            if m.thin:
                self.note("approximated", f"material '{m.name}': pbrt-v3 has no thin dielectric; written as glass")
            return "glass", ps + self.roughness(m.roughness)
        if isinstance(m, M.Conductor):
            if m.reflectance is not None:
                if v4:
                    return "conductor", ps + [v("reflectance", m.reflectance)[0]] + self.roughness(m.roughness)
                if m.roughness.is_smooth:
                    return "mirror", ps + [v("Kr", m.reflectance)[0]]
                eta_k = _reflectance_to_eta_k(m.reflectance)
                if eta_k is None:
                    self.note("approximated", f"material '{m.name}': a textured conductor reflectance is written as a mirror")
                    return "mirror", ps + [v("Kr", m.reflectance)[0]]
                ps += [v("eta", eta_k[0])[0], v("k", eta_k[1])[0]]
                return "metal", ps + self.roughness(m.roughness, iso_name=None)
            default_cu = (isinstance(m.eta, NamedSpectrum) and m.eta.name == "metal-Cu-eta"
                          and isinstance(m.k, NamedSpectrum) and m.k.name == "metal-Cu-k")
            if not default_cu:
                ps += [v("eta", m.eta)[0], v("k", m.k)[0]]
            return ("conductor" if v4 else "metal"), ps + self.roughness(m.roughness)
        if isinstance(m, M.CoatedDiffuse):
            if v4:
                if not _is_one(m.specular):
                    self.note("approximated", f"material '{m.name}': pbrt-v4 coateddiffuse has no specular scale "
                              f"(Ks); the coat is a physical dielectric", "note")
                # another model's albedo: the reflectance that gives it in pbrt-v4's
                # layers (passes/coated.py), the inverse of the other writers' rule
                from ...passes import coated
                reflectance, why = coated.written_diffuse(m, "layered")
                if why:
                    self.note("approximated", f"material '{m.name}': written as coateddiffuse; {why}", "note")
                ps += [v("reflectance", reflectance)[0], self._eta("eta", m.eta)]
                ps += self.roughness(m.roughness)
                ps.append(v("thickness", m.thickness if m.model == "layered" else 0.01, kind="float")[0])
                if not _is_zero(m.albedo):
                    ps.append(v("albedo", m.albedo)[0])
                if not _is_zero(m.g):
                    ps.append(v("g", m.g, kind="float")[0])
                if m.max_depth != 10:
                    ps.append(f'"integer maxdepth" [ {m.max_depth} ]')
                if m.n_samples != 1:
                    ps.append(f'"integer nsamples" [ {m.n_samples} ]')
                return "coateddiffuse", ps
            if m.model == "ashikhmin-shirley":
                from ..luxcore.semantics import ks_from_coat
                ks = ks_from_coat(m.eta, m.specular) if isinstance(m.eta, (int, float)) and \
                    isinstance(m.specular, (int, float, RGB)) else m.specular
                return "substrate", ps + [v("Kd", m.diffuse)[0], v("Ks", ks)[0]] + self.roughness(m.roughness)
            if m.model == "pbrt-v3-uber":
                ps += [v("Kd", m.diffuse)[0], v("Ks", m.specular)[0], self._uber_eta(m)]
                return "uber", ps + self.roughness(m.roughness)
            if m.model != "pbrt-v3-plastic":
                # A physical coat (pbrt-v4 layered, Mitsuba plastic) goes to uber, not
                # plastic: plastic's coat Fresnel is FresnelDielectric(1.5, 1)
                # (pbrt-v3 materials/plastic.cpp), i.e. light leaving the glass, which
                # reflects totally beyond 41.8 degrees (measured: veach-mis's grazing
                # plates 1.5x too bright); uber's is FresnelDielectric(1, eta)
                # (materials/uber.cpp), the coat's real interface, and uber takes eta.
                # Both add Kd / pi unattenuated, so Kd is the coat-attenuated albedo.
                diffuse = _coat_attenuated_diffuse(m)
                how = ("Kd attenuated by the coat (its albedo at normal incidence)" if diffuse is not m.diffuse
                       else "a textured Kd not attenuated by the coat (too bright by the coat's loss)")
                self.note("approximated", f"material '{m.name}': a layered coated diffuse is written as "
                          f"pbrt-v3 uber (diffuse + coat reflection, no coupling) with {how}")
                if not (_is_zero(m.albedo) and _is_zero(m.g)):
                    self.note("dropped", f"material '{m.name}': pbrt-v3 has no scattering medium inside a coat "
                              "(coateddiffuse albedo, g)")
                ps += [v("Kd", diffuse)[0], v("Ks", m.specular)[0], self._uber_eta(m)]
                return "uber", ps + self.roughness(m.roughness)
            if not (isinstance(m.eta, (int, float)) and abs(m.eta - 1.5) < 1e-6):
                self.note("approximated", f"material '{m.name}': pbrt-v3 plastic has a fixed eta of 1.5")
            ps += [v("Kd", m.diffuse)[0], v("Ks", m.specular)[0]]
            return "plastic", ps + self.roughness(m.roughness, names=None, iso_name="roughness")
        if isinstance(m, M.CoatedConductor):
            if v4:
                if m.reflectance is not None:
                    ps.append(v("reflectance", m.reflectance)[0])
                else:
                    ps += [v("conductor.eta", m.conductor_eta)[0], v("conductor.k", m.conductor_k)[0]]
                ps += [_prefixed(p, "conductor.") for p in self.roughness(m.conductor_roughness)[:-1]]
                ps += [_prefixed(p, "interface.") for p in self.roughness(m.interface_roughness)]
                ps += [self._eta("interface.eta", m.interface_eta), v("thickness", m.thickness, kind="float")[0]]
                return "coatedconductor", ps
            self.note("approximated", f"material '{m.name}': pbrt-v3 has no coated conductor; written as metal")
            if m.reflectance is not None:
                return "mirror", ps + [v("Kr", m.reflectance)[0]]
            ps += [v("eta", m.conductor_eta)[0], v("k", m.conductor_k)[0]]
            return "metal", ps + self.roughness(m.conductor_roughness)
        if isinstance(m, M.DiffuseTransmission):
            if v4:
                ps += [v("reflectance", m.reflectance)[0], v("transmittance", m.transmittance)[0]]
                if not _is_one(m.scale):
                    ps.append(v("scale", m.scale, kind="float")[0])
                return "diffusetransmission", ps
            if isinstance(m.scale, T.TextureRef):
                self.note("approximated", f"material '{m.name}': a textured transmission scale is dropped for pbrt-v3")
            ps += [v("Kd", m.scale if not isinstance(m.scale, T.TextureRef) else 1.0)[0], '"rgb Ks" [ 0 0 0 ]',
                   v("reflect", m.reflectance)[0], v("transmit", m.transmittance)[0]]
            return "translucent", ps
        if isinstance(m, M.Mix):
            a, b = (refs.get(n, n) for n in m.materials)
            amount = self.as_float(m.amount, f"material '{m.name}': pbrt-v4 mix amount") if v4 else m.amount
            if not v4 and isinstance(amount, T.TextureRef) and amount.name in getattr(self, "twins", {}):
                amount = T.TextureRef(self.twins[amount.name])
            ps.append(v("amount", amount, kind="float" if v4 else "spectrum")[0])
            if v4:
                return "mix", ps + [f'"string materials" [ "{a}" "{b}" ]']
            return "mix", ps + [f'"string namedmaterial1" "{b}"', f'"string namedmaterial2" "{a}"']
        if isinstance(m, M.Interface):
            return ("interface" if v4 else "none"), ps
        if isinstance(m, M.Principled):
            if not v4:
                closer = self._principled_as_v3(m)
                if closer is not None:
                    return self.material(closer, refs)
                self._note_v3_disney(m)
                return "disney", ps + self._principled_v3(m)
            self.note("approximated", f"material '{m.name}': pbrt-v4 has no principled BSDF; written as "
                      + ("conductor" if _num(m.metallic) >= 0.5 else "coateddiffuse"))
            alpha = _num(m.roughness) ** 2
            if _num(m.metallic) >= 0.5:
                return "conductor", ps + [v("reflectance", m.base_color)[0]] + self.roughness(M.Roughness(alpha, alpha))
            return "coateddiffuse", ps + [v("reflectance", m.base_color)[0]] + self.roughness(M.Roughness(alpha, alpha))
        if isinstance(m, M.Subsurface):
            if m.preset:
                ps.append(f'"string name" "{m.preset}"')
            for name, val in (("sigma_a", m.sigma_a), ("sigma_s", m.sigma_s), ("mfp", m.mfp)):
                if val is not None:
                    ps.append(v(name, val)[0])
            if m.reflectance is not None:
                ps.append(v("reflectance" if v4 else "Kd", m.reflectance)[0])
            ps += [self._eta("eta", m.eta), v("scale", m.scale, kind="float")[0], v("g", m.g, kind="float")[0]]
            ps += self.roughness(m.roughness)
            kind = "subsurface" if v4 or m.reflectance is None else "kdsubsurface"
            return kind, ps
        if isinstance(m, M.Hair):
            # pbrt-v3 hair.cpp reads "color", pbrt-v4 "reflectance" (and "color")
            if m.sigma_a is not None:
                ps.append(v("sigma_a", m.sigma_a)[0])
            elif m.reflectance is not None:
                ps.append(v("reflectance" if v4 else "color", m.reflectance)[0])
            else:
                ps += [v("eumelanin", m.eumelanin, kind="float")[0], v("pheomelanin", m.pheomelanin, kind="float")[0]]
            for key in ("eta", "beta_m", "beta_n", "alpha"):
                ps.append(v(key, getattr(m, key), kind="float")[0])
            return "hair", ps
        if isinstance(m, M.Measured):
            if v4:
                return "measured", ps + [f'"string filename" "{self.asset(m.filename)}"']
            self.note("approximated", f"material '{m.name}': pbrt-v3 cannot read pbrt-v4 measured BSDFs; diffuse written")
            return "matte", ps
        if isinstance(m, M.Unknown):
            if m.source_format == self.version:
                return m.type, ps + [self.raw_param(k, val) for k, val in m.params.items()]
            if m.source_format in ("pbrt-v3", "pbrt-v4") and m.type == "uber" and not v4:
                return m.type, ps + [self.raw_param(k, val) for k, val in m.params.items()]
            kd = _unknown_colour(m)
            self.note("approximated", f"material '{m.name}' ({m.source_format} '{m.type}') has no {self.version} "
                      f"equivalent; written as diffuse")
            return ("diffuse" if v4 else "matte"), ps + [v("reflectance" if v4 else "Kd", kd)[0]]
        raise SceneError(f"material '{m.name}': no pbrt writer for {type(m).__name__}")

    def _uber_eta(self, m: M.CoatedDiffuse) -> str:
        """pbrt-v3 uber's eta is a float texture (materials/uber.cpp)."""
        if isinstance(m.eta, (int, float, T.TextureRef)):
            return self.spectrum("eta", m.eta, kind="float")[0]
        e = _scalar_eta(m.eta)
        self.note("approximated", f"material '{m.name}': pbrt-v3 uber takes a single eta; {fmt(e)} written")
        return f'"float eta" [ {fmt(e)} ]'

    def _eta(self, name: str, eta) -> str:
        if isinstance(eta, (int, float)) or isinstance(eta, T.TextureRef):
            return self.spectrum(name, eta, kind="float")[0]
        return self.spectrum(name, eta)[0]

    def _principled_as_v3(self, m: M.Principled) -> M.Material | None:
        """A glTF or Burley principled material as the pbrt-v3 material
        nearest its BRDF, or None to keep disney (always for a pbrt-v3
        scene's own disney). pbrt-v3's disney is Burley's diffuse and
        retro-reflection with its specular lobe multiplied by the base colour
        (materials/disney.cpp MicrofacetReflection(c, ...)): measured
        directional albedo against glTF's 0.73-1.01x for base (0.5, 0.3, 0.2)
        and roughness 0.5, 0.3-0.6x for base 0.05; against Burley's (Mitsuba
        3 principled) 0.17-1.0x; metals come out times their colour once
        more. uber (materials/uber.cpp: Lambert Kd plus GGX with
        FresnelDielectric(1, eta) and pbrt's height-correlated G) with Kd =
        base colour and Ks = 1: 1.04-1.10x of glTF's in every channel
        (Lambert without glTF's 1 - F weight), 0.85-1.08x of Burley's (no
        retro-reflection); metal with the base colour as its normal
        reflectance matches the Schlick metal at normal incidence
        (tests/test_principled_agreement.py). Needs a constant roughness
        (alpha = r^2 has no pbrt-v3 remap) and none of Burley's extras."""
        if self.scene.source_format.startswith("pbrt"):
            return None
        if not isinstance(m.roughness, (int, float)) or not isinstance(m.metallic, (int, float)):
            return None
        extras = (m.specular_tint, m.anisotropic, m.sheen, m.clearcoat, m.spec_trans, m.diff_trans, m.flatness)
        if m.thin or not all(_is_zero(x) for x in extras) or m.specular != 0.5:
            return None
        alpha = max(1e-3, float(m.roughness) ** 2)
        source = "glTF" if m.model == "gltf" else "principled"
        common = dict(name=m.name, bump=m.bump, one_sided=m.one_sided)  # normal_map: dropped, noted already
        if m.metallic == 0:
            self.note("approximated", f"material '{m.name}': a {source} dielectric is written as uber (Lambert plus "
                      "GGX with dielectric Fresnel): " + ("4-10% brighter than glTF's (1 - F)-weighted Lambert"
                      if m.model == "gltf" else "no retro-reflection (up to 15% darker at grazing views)"), "note")
            return M.CoatedDiffuse(diffuse=m.base_color, specular=1.0, eta=m.eta, model="pbrt-v3-uber",
                                   roughness=M.Roughness(alpha, alpha), **common)
        if m.metallic == 1 and isinstance(m.base_color, (int, float, RGB)):
            self.note("approximated", f"material '{m.name}': a {source} metal is written as metal with the base "
                      "colour as its normal reflectance (Fresnel of a complex IOR instead of Schlick's)", "note")
            return M.Conductor(reflectance=m.base_color, roughness=M.Roughness(alpha, alpha), **common)
        if m.metallic == 1:
            # A textured reflectance has no eta/k; uber's FresnelDielectric(1,
            # eta) is 0.996 at every angle for eta 1000, so Ks = base colour is
            # the metal at normal incidence (without Schlick's rise to 1 at
            # grazing angles).
            self.note("approximated", f"material '{m.name}': a textured {source} metal is written as uber with Ks = "
                      "base colour and a Fresnel of about 1 (no brightening at grazing angles)", "note")
            return M.CoatedDiffuse(diffuse=0.0, specular=m.base_color, eta=1000.0, model="pbrt-v3-uber",
                                   roughness=M.Roughness(alpha, alpha), **common)
        return None

    def _note_v3_disney(self, m: M.Principled) -> None:
        """pbrt-v3's disney is not Burley's (nor Mitsuba's) principled:
        disney.cpp multiplies the specular lobe by the base colour and takes
        the metallic Schlick F0 as mix(R0(eta), c, metallic); a pbrt-v3 scene
        keeps its own meaning."""
        if self.scene.source_format.startswith("pbrt") or _is_one(m.base_color):
            return
        src = "glTF's metallic-roughness BRDF" if m.model == "gltf" else "Burley's principled BSDF"
        self.note("approximated", f"material '{m.name}': {src} written as pbrt-v3 disney, whose specular lobe "
                  "is multiplied by the base colour (pbrt-v3 materials/disney.cpp): darker highlights for "
                  "coloured and dark bases", "note")

    def _principled_v3(self, m: M.Principled) -> list[str]:
        v = self.spectrum
        fl = lambda n, x: v(n, x, kind="float")[0]  # noqa: E731
        return [v("color", m.base_color)[0], fl("metallic", m.metallic), fl("roughness", m.roughness),
                fl("speculartint", m.specular_tint), fl("anisotropic", m.anisotropic), fl("sheen", m.sheen),
                fl("sheentint", m.sheen_tint), fl("clearcoat", m.clearcoat), fl("clearcoatgloss", m.clearcoat_gloss),
                fl("eta", m.eta), fl("spectrans", m.spec_trans), fl("difftrans", m.diff_trans),
                fl("flatness", m.flatness), f'"bool thin" {fmt_bool(m.thin, False)}']

    # -------------------------------------------------------------- textures

    def float_twin(self, ref) -> None:
        """pbrt takes a float texture where a colour texture is used as a
        float (a shape's alpha, a bump, a mix amount, v4's scale; LuxCore
        scenes/bake and scenes/bump use colour ones) and refuses the other
        type ("undefined float texture"): such a texture gets a float twin,
        `<name>-float` (and so do the colour textures it refers to), that
        `spectrum` writes for a float use. Called before the first use."""
        import dataclasses
        t = self.scene.textures.get(ref.name) if isinstance(ref, T.TextureRef) else None
        if t is None or t.kind == "float" or ref.name in self.floats:
            return
        for attr in ("tex", "scale", "tex1", "tex2", "amount"):
            self.float_twin(getattr(t, attr, None))
        self.floats[ref.name] = f"{ref.name}-float"
        self.texture(dataclasses.replace(t, name=self.floats[ref.name], kind="float"))

    def spectrum_twins(self) -> None:
        """pbrt-v3's mix `amount` is a spectrum texture (materials/mixmat.cpp
        `Texture<Spectrum>`; rs_pbrt refuses a float one): a float texture used
        there gets a colour twin, `<name>-color`, that the mix refers to."""
        import dataclasses
        self.twins: dict[str, str] = {}
        for m in self.scene.materials.values():
            ref = m.amount if isinstance(m, M.Mix) else None
            t = self.scene.textures.get(ref.name) if isinstance(ref, T.TextureRef) else None
            if t is None or t.kind != "float" or ref.name in self.twins:
                continue
            twin = f"{ref.name}-color"
            self.texture(dataclasses.replace(t, name=twin, kind="spectrum"))
            self.twins[ref.name] = twin

    def texture(self, t: T.Texture) -> None:
        v = self.spectrum
        kind = "float" if t.kind == "float" else ("spectrum" if self.v4 else "color")
        ps: list[str] = []
        mapping = getattr(t, "mapping", None)
        if mapping is not None:
            ps += self._mapping(mapping)
        if isinstance(t, T.ImageTexture):
            cls = "imagemap"
            # file type and encoding made exact for this target (passes/textures.py)
            from ...passes.textures import image_texture_for_target
            t = image_texture_for_target(t, self.image_target, self.out, self.diags, self.scene.base_dir,
                                         self.asset_files)
            ps.insert(0, f'"string filename" "{t.filename}"')
            if self.v4:
                enc = {"srgb": "sRGB", "linear": "linear"}.get(t.encoding, t.encoding)
                ps.append(f'"string encoding" "{enc}"')
                filt = t.filter if t.filter in ("point", "bilinear", "trilinear", "ewa") else "bilinear"
                if filt != "bilinear":
                    ps.append(f'"string filter" "{filt}"')
            else:
                if t.encoding.startswith("gamma"):
                    self.note("approximated", f"texture '{t.name}': pbrt-v3 decodes 8-bit images with sRGB, "
                              f"not '{t.encoding}'")
                ps.append(f'"bool gamma" {fmt_bool(t.encoding != "linear", False)}')
                if t.filter == "trilinear":
                    ps.append(f'"bool trilinear" {fmt_bool(True, False)}')
                elif t.filter != "ewa":
                    self.note("approximated", f"texture '{t.name}': pbrt-v3 filters with EWA or trilinear; "
                              f"'{t.filter}' written as EWA", "note")
            if t.wrap != "repeat":
                ps.append(f'"string wrap" "{t.wrap}"')
            if t.scale != 1.0:
                ps.append(f'"float scale" [ {fmt(t.scale)} ]')
            if t.invert:
                ps.append(f'"bool invert" {fmt_bool(True, self.v4)}')
            if t.max_anisotropy != 8.0:
                ps.append(f'"float maxanisotropy" [ {fmt(t.max_anisotropy)} ]')
        elif isinstance(t, T.CheckerboardTexture):
            cls = "checkerboard"
            ps += [v("tex1", t.tex1, kind=t.kind)[0], v("tex2", t.tex2, kind=t.kind)[0]]
            if t.dimension != 2:
                ps.append(f'"integer dimension" [ {t.dimension} ]')
            if t.dimension == 3 and t.mapping.kind == "3d":
                self.solid_texture_lines(t, kind, cls, ps, t.mapping)
                return
        elif isinstance(t, T.ScaleTexture):
            cls = "scale"
            if self.v4:
                sc = t.scale
                if not isinstance(sc, (int, float, T.TextureRef)):
                    if isinstance(sc, RGB) and t.kind != "float":
                        # v4's scale is a float texture: fold an RGB factor into tex when it is a value.
                        if isinstance(t.tex, RGB) or isinstance(t.tex, (int, float)):
                            ps += [v("tex", _mul_rgb(t.tex, sc), kind=t.kind)[0], '"float scale" [ 1 ]']
                            self.texture_line(t, kind, cls, ps)
                            return
                    self.note("approximated", f"texture '{t.name}': pbrt-v4 scale takes a float; luminance used")
                    sc = sc.luminance() if isinstance(sc, RGB) else 1.0
                ps += [v("tex", t.tex, kind=t.kind)[0], v("scale", sc, kind="float")[0]]
            else:
                ps += [v("tex1", t.tex, kind=t.kind)[0], v("tex2", t.scale, kind=t.kind)[0]]
        elif isinstance(t, T.MixTexture):
            cls = "mix"
            ps += [v("tex1", t.tex1, kind=t.kind)[0], v("tex2", t.tex2, kind=t.kind)[0],
                   v("amount", t.amount, kind="float")[0]]
        elif isinstance(t, T.ConstantTexture):
            cls = "constant"
            ps.append(v("value", t.value, kind=t.kind)[0])
        elif isinstance(t, T.ProceduralTexture):
            self.procedural(t, kind)
            return
        else:
            raise SceneError(f"texture '{t.name}': no pbrt writer for {type(t).__name__}")
        self.texture_line(t, kind, cls, ps)

    def procedural(self, t: T.ProceduralTexture, kind: str) -> None:
        """A procedural texture through the table of passes/procedural.py."""
        from ...passes import procedural as proc
        tr = proc.translate(t, self.version)
        if tr is None:
            fb = proc.fallback(t, self.version)
            if fb is not None:
                self.note(fb[1], f"texture '{t.name}': {fb[2]}")
                self.texture(fb[0])
                return
            self.note("approximated", f"texture '{t.name}': {t.source_format} procedural '{t.type}' has no "
                      f"{self.version} equivalent; written as a constant 0.5")
            self.texture_line(t, kind, "constant", [self.spectrum("value", 0.5, kind=t.kind)[0]])
            return
        cls, params, mapping = tr
        spec = proc.spec_of(self.version, cls)
        kinds = {p.canon: p.kind for p in spec.params} if spec is not None else {}
        ps = []
        for name, val in params.items():
            if " " in name:  # kept verbatim: "type name"
                ps.append(self.raw_param(name, val))
            elif kinds.get(name) == "int":
                ps.append(f'"integer {name}" [ {int(val)} ]')
            elif kinds.get(name) == "float":
                ps.append(f'"float {name}" [ {fmt(float(val))} ]')
            else:
                ps.append(self.spectrum(name, val, kind=t.kind)[0])
        if spec is not None and spec.solid:
            if mapping.kind != "3d":
                self.note("approximated", f"texture '{t.name}': a solid texture mapped by {t.source_format} "
                          f"'{mapping.kind}' is written in world space")
            self.solid_texture_lines(t, kind, cls, ps, mapping)
            return
        self.texture_line(t, kind, cls, self._mapping(mapping) + ps)

    def solid_texture_lines(self, t, kind: str, cls: str, ps: list[str], mapping: T.UVMapping) -> None:
        """A solid texture inside its own CTM: pbrt-v3 uses the CTM as
        world-to-texture, pbrt-v4 its inverse (passes/procedural.py)."""
        from ...passes import procedural as proc
        w2t = proc.solid_w2t(mapping)
        ctm = np.linalg.inv(w2t) if self.v4 else w2t
        if not is_identity(ctm):
            # pbrt-v3's AttributeEnd would forget the texture (textures are graphics
            # state, api.cpp); v4 keeps textures and rejects TransformBegin in the world
            begin, end = ("AttributeBegin", "AttributeEnd") if self.v4 else ("TransformBegin", "TransformEnd")
            self.emit(begin)
            self.emit(f"Transform [ {fmt_list(to_pbrt_matrix(ctm))} ]", 1)
            self.emit(f'Texture "{t.name}" "{kind}" "{cls}"', 1)
            for p in ps:
                self.emit(p, 2)
            self.emit(end)
        else:
            self.emit(f'Texture "{t.name}" "{kind}" "{cls}"')
            for p in ps:
                self.emit(p, 1)

    def texture_line(self, t, kind, cls, ps):
        # 3D mappings are relative to the CTM at the Texture directive.
        m = getattr(t, "mapping", None)
        frame = m.transform if m is not None and m.kind != "uv" and not is_identity(m.transform) else None
        # pbrt-v3 keeps named textures in the graphics state, so AttributeEnd
        # would drop this one (api.cpp pbrtAttributeEnd): only the CTM is scoped
        begin, end = ("AttributeBegin", "AttributeEnd") if self.v4 else ("TransformBegin", "TransformEnd")
        if frame is not None:
            self.emit(begin)
            self.emit(f"Transform [ {fmt_list(to_pbrt_matrix(np.linalg.inv(frame)))} ]", 1)
        self.emit(f'Texture "{t.name}" "{kind}" "{cls}"', 1 if frame is not None else 0)
        for p in ps:
            self.emit(p, 2 if frame is not None else 1)
        if frame is not None:
            self.emit(end)

    def _mapping(self, m: T.UVMapping) -> list[str]:
        if m.kind in ("3d", "uv3d", "local3d"):
            return []  # a solid texture's mapping is its CTM (solid_texture_lines)
        ps = []
        if m.kind != "uv":
            ps.append(f'"string mapping" "{m.kind}"')
        if m.su != 1.0:
            ps.append(f'"float uscale" [ {fmt(m.su)} ]')
        if m.sv != 1.0:
            ps.append(f'"float vscale" [ {fmt(m.sv)} ]')
        if m.du != 0.0:
            ps.append(f'"float udelta" [ {fmt(m.du)} ]')
        if m.dv != 0.0:
            ps.append(f'"float vdelta" [ {fmt(m.dv)} ]')
        if m.kind == "planar":
            vt = "vector3" if self.v4 else "vector"
            ps += [f'"{vt} v1" [ {fmt_list(m.v1)} ]', f'"{vt} v2" [ {fmt_list(m.v2)} ]']
        return ps

    # ----------------------------------------------------------------- assets

    def asset(self, filename: str) -> str:
        """Copy a file the scene refers to into the output folder; returns the
        name to write. Relative names inside the scene folder keep their path."""
        return copy_asset(self.out, self.scene.base_dir, filename, self.asset_files, self.note)

    def mesh_params(self, mesh: S.MeshData) -> list[str]:
        key = id(mesh)
        self.meshes_seen.setdefault(id(mesh), mesh)  # alive while keyed by id: ids are reused
        if key in self.mesh_files:
            return [f'"string filename" "{self.mesh_files[key]}"']
        # A PLY file is copied when its uvs are in pbrt's convention (v up, the
        # canonical one: source_format "ply") or it has none. Mitsuba's PLY
        # ("mitsuba-ply") and LuxCore's ("luxcore-ply") store v = 0 at the image
        # top (FORMAT-FACTS "Image textures"): re-encoded from canonical arrays.
        from_ply = bool(mesh.source_file) and (mesh.source_format or "").endswith("ply")
        if from_ply and not mesh.loaded and (mesh.source_format == "ply" or not _ply_has_uvs(mesh.source_file)):
            rel = self.asset(mesh.source_file)
            self.mesh_files[key] = rel
            return [f'"string filename" "{rel}"']
        mesh.load()
        if len(mesh.positions) > INLINE_LIMIT or from_ply:
            from ...assets.ply import write_ply
            stem = os.path.splitext(os.path.basename(mesh.source_file))[0] if mesh.source_file else "mesh"
            self.mesh_count += 1
            rel = self.out.unique(f"meshes/{stem}.ply" if mesh.source_file else f"meshes/mesh-{self.mesh_count:04d}.ply")
            write_ply(self.out.path(rel), mesh.positions, mesh.indices, normals=mesh.normals, uvs=mesh.uvs,
                      face_ids=mesh.face_ids)
            self.mesh_files[key] = rel
            return [f'"string filename" "{rel}"']
        return self.inline_mesh(mesh)

    def inline_mesh(self, mesh: S.MeshData) -> list[str]:
        pt = "point3" if self.v4 else "point"
        nt = "normal" if self.v4 else "normal"
        out = [f'"integer indices" [ {fmt_array(mesh.indices)} ]', f'"{pt} P" [ {fmt_array(mesh.positions)} ]']
        if mesh.normals is not None:
            out.append(f'"{nt} N" [ {fmt_array(mesh.normals)} ]')
        if mesh.uvs is not None:
            out.append(f'"point2 uv" [ {fmt_array(mesh.uvs)} ]' if self.v4 else f'"float uv" [ {fmt_array(mesh.uvs)} ]')
        if mesh.tangents is not None:
            out.append(f'"{"vector3" if self.v4 else "vector"} S" [ {fmt_array(mesh.tangents)} ]')
        if mesh.face_ids is not None:
            out.append(f'"integer faceIndices" [ {fmt_array(mesh.face_ids)} ]')
        return out

    # ----------------------------------------------------------------- shapes

    def shape(self, s: S.Shape, refs: dict[str, str], indent: int) -> None:
        e = lambda line: self.emit(line, indent + 1)  # noqa: E731
        self.emit("AttributeBegin", indent)
        if s.media is not None:
            e(f'MediumInterface "{s.media.inside or ""}" "{s.media.outside or ""}"')
        if s.material is not None:
            e(f'NamedMaterial "{refs.get(s.material, s.material)}"')
        if s.emission is not None:
            self.area_light(s, e)
        self.transform(s.transform, s.transform_end, e)
        if s.reverse_orientation:
            e("ReverseOrientation")
        if isinstance(s, S.Curves):  # one `curve` statement per curve (or per segment)
            alpha = [self.spectrum("alpha", s.alpha, kind="float")[0]] if s.alpha is not None else []
            for line in self.curve_statements(s):
                e(line + (" " + " ".join(alpha) if alpha else ""))
            self.emit("AttributeEnd", indent)
            return
        stype, ps = self.shape_params(s)
        if s.alpha is not None:
            ps.append(self.spectrum("alpha", s.alpha, kind="float")[0])
        e(f'Shape "{stype}"')
        for p in ps:
            self.emit(p, indent + 2)
        self.emit("AttributeEnd", indent)

    def curve_statements(self, s: S.Curves) -> list[str]:
        """`Shape "curve"` lines for canonical curves. A curve whose width is
        linear along it (pbrt's width0 -> width1) is written in its own basis;
        otherwise, and always for rs_pbrt (its create_curve_shape takes 4
        Bezier points only), each segment becomes a cubic Bezier curve (pbrt-v4
        shapes.cpp Curve::Create does the same split) with the segment's end
        widths."""
        from ...assets import curves as curves_io  # scenes with curves only (start-up time)
        pt = "point3" if self.v4 else "point"
        offsets = curves_io.offsets_of(s.points, s.curve_offsets)
        pts = np.asarray(s.points, np.float64)
        widths = curves_io.point_widths(s)
        w0, w1, linear = curves_io.end_widths(pts, widths, offsets, s.basis, s.degree)
        nseg = curves_io.segment_counts(np.diff(offsets), s.basis, s.degree)
        extra = ""
        if s.curve_type != "flat":
            extra += f' "string type" "{s.curve_type}"'
        if s.split_depth != 3:
            extra += f' "integer splitdepth" [ {s.split_depth} ]'
        normals = None if s.normals is None else np.asarray(s.normals, np.float64)
        nstart = np.concatenate([[0], np.cumsum(nseg + 1)])
        split = ~linear if self.out.renderer != "rs_pbrt" else np.ones(len(nseg), dtype=bool)
        if (~linear).any():
            self.note("approximated", f"curves '{s.name}': pbrt widths are linear along a curve; "
                      f"{int((~linear).sum())} curve(s) with other widths are written one curve per segment "
                      "with the widths at the segment ends")
        head = ("" if (s.basis, s.degree) == ("bezier", 3)
                else f' "string basis" "{s.basis}" "integer degree" [ {s.degree} ]')
        segs = first = None
        if split.any():
            segs, _, _ = curves_io.bezier_segments(np.column_stack([pts, widths]), offsets, s.basis, s.degree)
            first = np.concatenate([[0], np.cumsum(nseg)[:-1]])
        lines = []
        for i in range(len(nseg)):
            if not split[i]:
                line = (f'Shape "curve" "{pt} P" [ {fmt_array(pts[offsets[i]:offsets[i + 1]])} ]{head}'
                        f' "float width0" [ {fmt(float(w0[i]))} ] "float width1" [ {fmt(float(w1[i]))} ]{extra}')
                if normals is not None:
                    line += f' "normal N" [ {fmt_array(normals[nstart[i]:nstart[i + 1]])} ]'
                lines.append(line)
                continue
            for k in range(int(nseg[i])):
                seg = segs[first[i] + k]
                line = (f'Shape "curve" "{pt} P" [ {fmt_array(seg[:, :3])} ]'
                        f' "float width0" [ {fmt(float(seg[0, 3]))} ]'
                        f' "float width1" [ {fmt(float(seg[3, 3]))} ]{extra}')
                if normals is not None:
                    line += f' "normal N" [ {fmt_array(normals[nstart[i] + k:nstart[i] + k + 2])} ]'
                lines.append(line)
        return lines

    def transform(self, m0, m1, e):
        if m1 is not None and not np.array_equal(m0, m1):
            e("ActiveTransform StartTime")
            e(f"Transform [ {fmt_list(to_pbrt_matrix(m0))} ]")
            e("ActiveTransform EndTime")
            e(f"Transform [ {fmt_list(to_pbrt_matrix(m1))} ]")
            e("ActiveTransform All")
        elif not is_identity(m0):
            e(f"Transform [ {fmt_list(to_pbrt_matrix(m0))} ]")

    def shape_params(self, s: S.Shape) -> tuple[str, list[str]]:
        if isinstance(s, S.TriangleMesh):
            ps = self.mesh_params(s.mesh)
            return ("plymesh" if ps[0].startswith('"string filename"') else "trianglemesh"), ps
        if isinstance(s, S.Sphere):
            ps = [f'"float radius" [ {fmt(s.radius)} ]']
            if s.z_min is not None:
                ps.append(f'"float zmin" [ {fmt(s.z_min)} ]')
            if s.z_max is not None:
                ps.append(f'"float zmax" [ {fmt(s.z_max)} ]')
            if s.phi_max != 360.0:
                ps.append(f'"float phimax" [ {fmt(s.phi_max)} ]')
            return "sphere", ps
        if isinstance(s, S.Disk):
            ps = [f'"float radius" [ {fmt(s.radius)} ]']
            if s.height:
                ps.append(f'"float height" [ {fmt(s.height)} ]')
            if s.inner_radius:
                ps.append(f'"float innerradius" [ {fmt(s.inner_radius)} ]')
            if s.phi_max != 360.0:
                ps.append(f'"float phimax" [ {fmt(s.phi_max)} ]')
            return "disk", ps
        if isinstance(s, S.Cylinder):
            ps = [f'"float radius" [ {fmt(s.radius)} ]', f'"float zmin" [ {fmt(s.z_min)} ]',
                  f'"float zmax" [ {fmt(s.z_max)} ]']
            if s.phi_max != 360.0:
                ps.append(f'"float phimax" [ {fmt(s.phi_max)} ]')
            return "cylinder", ps
        if isinstance(s, (S.Rectangle, S.Cube)):
            return "trianglemesh", self.inline_mesh(primitive_mesh(s))
        if isinstance(s, S.SubdivisionSurface):
            pt = "point3" if self.v4 else "point"
            return "loopsubdiv", [f'"integer levels" [ {s.levels} ]', f'"integer indices" [ {fmt_array(s.mesh.indices)} ]',
                                  f'"{pt} P" [ {fmt_array(s.mesh.positions)} ]']
        if isinstance(s, S.UnknownShape):
            if s.source_format in ("pbrt-v3", "pbrt-v4") and (s.source_format == self.version or not self.v4):
                return s.type, [self.raw_param(k, val) for k, val in s.params.items()]
            self.note("dropped", f"shape '{s.type}' of {s.source_format} has no {self.version} equivalent")
            return "sphere", ['"float radius" [ 0 ]']
        raise SceneError(f"no pbrt writer for shape {type(s).__name__}")

    def area_light(self, s: S.Shape, e) -> None:
        em = s.emission
        ps = []
        scale = em.scale
        radiance = em.radiance
        if isinstance(radiance, T.TextureRef):
            # pbrt's diffuse area light takes a spectrum (v4: or an image
            # "filename"), never a texture (lights.cpp DiffuseAreaLight::Create)
            tex = self.scene.textures.get(radiance.name)
            if isinstance(tex, T.ConstantTexture):
                radiance = tex.value
            else:
                self.note("dropped", f"area light: pbrt takes no textured emission; texture '{radiance.name}' "
                          "written as 1")
                radiance = 1.0
        le, f = self.spectrum("L", radiance, light=True)
        scale *= f
        ps.append(le)
        if em.two_sided:
            ps.append(f'"bool twosided" {fmt_bool(True, self.v4)}')
        if em.power is not None:
            if self.v4:
                ps.append(f'"float power" [ {fmt(em.power)} ]')
            else:
                from ...passes.power import area_power_scale
                scale *= area_power_scale(s, em)
                self.note("approximated", "area light power resolved into a radiance scale for pbrt-v3", "note")
        if scale != 1.0:
            ps.append(f'"float scale" [ {fmt(scale)} ]' if self.v4 else f'"rgb scale" [ {fmt(scale)} {fmt(scale)} {fmt(scale)} ]')
        if em.filename:
            if self.v4:
                ps.append(f'"string filename" "{self.asset(em.filename)}"')
            else:
                self.note("dropped", "pbrt-v3 area lights cannot take an image")
        e('AreaLightSource "diffuse"')
        for p in ps:
            e("    " + p)

    # ----------------------------------------------------------------- lights

    def light(self, light: L.Light) -> None:
        self.emit("AttributeBegin")
        e = lambda line: self.emit(line, 1)  # noqa: E731
        if light.medium:
            e(f'MediumInterface "{light.medium}" "{light.medium}"')
        self.transform(light.transform, None, e)
        ps: list[str] = []
        scale = light.scale
        pt = "point3" if self.v4 else "point"
        power = light.power
        if isinstance(light, L.PointLight):
            ltype = "point"
            s, f = self.spectrum("I", light.intensity, light=True)
            ps.append(s)
            scale *= f
            if light.radius:
                self.note("approximated", "pbrt point lights have no radius; written as a point")
        elif isinstance(light, L.SpotLight):
            ltype = "spot"
            s, f = self.spectrum("I", light.intensity, light=True)
            cone, delta = light.cone_angle, light.cone_delta
            want = "smoothstep" if self.v4 else "quartic"
            if light.falloff != want and delta > 0:
                # the cone of pbrt's own profile closest to the source's (passes/spot_profile.py)
                from ...passes.spot_profile import cone_fit
                cone, delta, residual = cone_fit(light.falloff, cone, delta, want, keep_power=True)
                self.note("approximated", f"spot falloff: {light.falloff} profile written as {self.version}'s {want} "
                          f"of the closest cone: cone {fmt(light.cone_angle)}, delta {fmt(light.cone_delta)} -> "
                          f"{fmt(cone)}, {fmt(delta)} (the same power, {residual:.1%} rms off)", "note")
            ps += [s, f'"{pt} from" [ 0 0 0 ]', f'"{pt} to" [ 0 0 1 ]',
                   f'"float coneangle" [ {fmt(cone)} ]', f'"float conedeltaangle" [ {fmt(delta)} ]']
            scale *= f
        elif isinstance(light, L.DistantLight):
            ltype = "distant"
            s, f = self.spectrum("L", light.irradiance, light=True)
            ps += [s, f'"{pt} from" [ 0 0 0 ]', f'"{pt} to" [ 0 0 1 ]']
            scale *= f
            if power is not None:
                if self.v4:
                    ps.append(f'"float illuminance" [ {fmt(power)} ]')
                else:
                    from ...passes.power import distant_illuminance_scale
                    scale *= distant_illuminance_scale(light)
                    self.note("approximated", "distant light illuminance resolved into a scale for pbrt-v3", "note")
                power = None
        elif isinstance(light, L.EnvironmentLight):
            ltype = "infinite"
            if light.filename or light.image is not None:
                fn = self.envmap(light)
                ps.append(f'"string {"filename" if self.v4 else "mapname"}" "{fn}"')
                if not _is_one(light.radiance):
                    if self.v4:
                        if isinstance(light.radiance, (int, float)):
                            scale *= light.radiance
                        else:
                            self.note("approximated", "pbrt-v4 cannot tint an image environment; the tint's luminance is used")
                            scale *= light.radiance.luminance() if isinstance(light.radiance, RGB) else 1.0
                    else:
                        ps.append(self.spectrum("L", light.radiance, light=True)[0])
            else:
                s, f = self.spectrum("L", light.radiance, light=True)
                ps.append(s)
                scale *= f
            if light.illuminance is not None:
                if self.v4:
                    ps.append(f'"float illuminance" [ {fmt(light.illuminance)} ]')
                else:
                    self.note("approximated", "environment illuminance target is not supported by pbrt-v3; ignored")
            if light.portal is not None:
                if self.v4:
                    ps.append(f'"point3 portal" [ {fmt_array(np.asarray(light.portal))} ]')
                else:
                    self.note("dropped", "pbrt-v3 has no light portals")
        elif isinstance(light, (L.GoniometricLight, L.ProjectionLight)):
            ltype = "goniometric" if isinstance(light, L.GoniometricLight) else "projection"
            if not (self.v4 and ltype == "projection"):
                s, f = self.spectrum("I", light.intensity, light=True)
                ps.append(s)
                scale *= f
            if getattr(light, "image", None) is not None:
                # an image a reader converted (passes/projector.py): pbrt-v3 and v4 read EXR
                from ...assets.images import write_image
                rel = self.out.unique(f"textures/{light.name or 'projection'}.exr")
                write_image(self.out.path(rel), np.asarray(light.image, dtype=np.float32))
                ps.append(f'"string {"filename" if self.v4 else "mapname"}" "{rel}"')
            else:
                ps.append(f'"string {"filename" if self.v4 else "mapname"}" "{self.asset(light.filename)}"')
            if ltype == "projection":
                ps.append(f'"float fov" [ {fmt(light.fov)} ]')
        elif isinstance(light, (L.SunLight, L.SkyLight)):
            self.note("dropped", f"{type(light).__name__}: pbrt has no sun or sky light (baking is not implemented yet)")
            self.emit("AttributeEnd")
            return
        elif isinstance(light, L.UnknownLight):
            if light.source_format == self.version:
                ltype = light.type
                ps += [self.raw_param(k, v) for k, v in light.params.items()]
            else:
                self.note("dropped", f"light '{light.type}' of {light.source_format} has no pbrt equivalent")
                self.emit("AttributeEnd")
                return
        else:
            raise SceneError(f"no pbrt writer for light {type(light).__name__}")
        if power is not None:
            if self.v4:
                ps.append(f'"float power" [ {fmt(power)} ]')
            else:
                from ...passes.power import light_power_scale
                scale *= light_power_scale(light)
                self.note("approximated", f"{ltype} light power resolved into a scale for pbrt-v3", "note")
        if scale != 1.0:
            ps.append(f'"float scale" [ {fmt(scale)} ]' if self.v4 else f'"rgb scale" [ {fmt(scale)} {fmt(scale)} {fmt(scale)} ]')
        e(f'LightSource "{ltype}"')
        for p in ps:
            self.emit(p, 2)
        self.emit("AttributeEnd")

    def envmap(self, light: L.EnvironmentLight) -> str:
        if light.image is not None:  # a baked sky (passes/sky.py): saved as this target reads it
            from ...passes.textures import env_map_for_target
            return env_map_for_target(light.image, light.mapping, self.image_target, self.out,
                                      light.image_name or "sky")
        want = "equal-area" if self.v4 else "equirect"
        if light.mapping == want:
            if not self.v4:  # a type pbrt-v3 (or rs_pbrt: only .hdr, FORMAT-FACTS) cannot read is re-encoded
                from ...passes.textures import env_file_for_target
                hdr = env_file_for_target(light.filename, light.mapping, self.image_target, self.out, self.diags,
                                          self.scene.base_dir, light.encoding)
                if hdr is not None:
                    return hdr[0]
            return self.asset(light.filename)
        from ...assets import envmap as EM
        from ...assets.images import read_image, write_image
        src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir, light.filename)
        if not os.path.exists(src):
            self.note("missing-file", f"environment map '{light.filename}' does not exist; not converted")
            return light.filename
        img = read_image(src)
        conv = EM.equirect_to_equal_area(img) if want == "equal-area" else EM.equal_area_to_equirect(img)
        stem = os.path.splitext(os.path.basename(light.filename))[0]
        from ...passes.textures import ENV_MAP_EXT
        ext = ENV_MAP_EXT[self.image_target]
        rel = self.out.unique(f"textures/{stem}-{'equalarea' if want == 'equal-area' else 'equirect'}{ext}")
        write_image(self.out.path(rel), conv)
        self.note("asset", f"environment map '{light.filename}' resampled from {light.mapping} to {want}: {rel}", "note")
        return rel

    # ---------------------------------------------------------- render opts

    def options(self) -> None:
        o = self.scene.options
        c, film = o.camera, o.film
        if self.scene.options.transform_times != (0.0, 1.0):
            self.emit(f"TransformTimes {fmt(o.transform_times[0])} {fmt(o.transform_times[1])}")
        if c.medium:
            for name, med in self.scene.media.items():
                self.medium(name, med, in_world=False)
            self.emit(f'MediumInterface "" "{c.medium}"')
        self.camera_transform(c)
        ps = []
        if c.projection == "perspective":
            ctype = "perspective"
            fov = convert_fov(c.fov, c.fov_axis, "smaller", film.width, film.height)
            ps.append(f'"float fov" [ {fmt(fov)} ]')
        elif c.projection == "orthographic":
            ctype = "orthographic"
        elif c.projection == "spherical":
            ctype = "spherical" if self.v4 else "environment"
            mapping = c.params.get("mapping", "equirect")
            if self.v4:
                ps.append(f'"string mapping" "{"equirectangular" if mapping == "equirect" else "equalarea"}"')
            elif mapping != "equirect":
                self.note("approximated", "pbrt-v3 environment camera is equirectangular; equal-area mapping changed")
        elif c.projection == "realistic":
            ctype = "realistic"
            for k, v in c.params.items():
                if k == "pbrt:string lensfile" and v:
                    v = [self.asset(str(v[0]))]  # the lens file goes with the scene
                if k.startswith("pbrt:"):
                    ps.append(self.raw_param(k[5:], v))
        else:
            raise SceneError(f"no pbrt camera for projection '{c.projection}'")
        # a realistic camera's lens and focus are its lens file's and its own
        # aperturediameter/focusdistance; lens_radius is the thin-lens
        # equivalent kept for other renderers (formats/pbrt/lens.py)
        if c.projection in ("perspective", "orthographic") and c.lens_radius > 0:
            ps += [f'"float lensradius" [ {fmt(c.lens_radius)} ]', f'"float focaldistance" [ {fmt(c.focus_distance)} ]']
        if c.screen_window is not None:
            ps.append(f'"float screenwindow" [ {fmt_list(c.screen_window)} ]')
        if c.frame_aspect_ratio is not None:
            ps.append(f'"float frameaspectratio" [ {fmt(c.frame_aspect_ratio)} ]')
        if (c.shutter_open, c.shutter_close) != (0.0, 1.0):
            ps += [f'"float shutteropen" [ {fmt(c.shutter_open)} ]', f'"float shutterclose" [ {fmt(c.shutter_close)} ]']
        if c.near_clip is not None or c.far_clip is not None:
            self.note("dropped", "pbrt cameras have no clipping planes", "note")
        self.directive("Camera", ctype, ps)
        self.film()
        self.filter()
        self.sampler()
        self.integrator()
        acc = o.params.get("pbrt:accelerator")
        if acc is not None:
            self.directive("Accelerator", acc[0], [self.raw_param(k, v) for k, v in acc[1].items()])
        for k, v in o.params.items():
            if k.startswith("pbrt-v4:option:"):
                if self.v4:
                    self.emit(f"Option {self.raw_param(k[len('pbrt-v4:option:'):], v)}")
                else:
                    self.note("dropped", f"pbrt-v4 Option {k[len('pbrt-v4:option:'):]} has no pbrt-v3 equivalent")
        cs = o.params.get("pbrt-v4:colorspace")
        if cs and self.v4:
            self.emit(f'ColorSpace "{cs}"')

    def camera_transform(self, c) -> None:
        m = np.asarray(c.transform, dtype=np.float64)
        r = m[:3, :3]
        orthonormal = np.allclose(r.T @ r, np.eye(3), atol=1e-9) and np.linalg.det(r) > 0
        if c.transform_end is not None and not np.array_equal(c.transform, c.transform_end):
            e = lambda line: self.emit(line)  # noqa: E731
            self.transform(np.linalg.inv(m), np.linalg.inv(c.transform_end), e)
            return
        if orthonormal and np.allclose(m[3], (0, 0, 0, 1)):
            eye, d, up = m[:3, 3], r[:, 2], r[:, 1]
            target = eye + d
            self.emit(f"LookAt {fmt_list(eye)}  {fmt_list(target)}  {fmt_list(up)}")
        else:
            self.emit(f"Transform [ {fmt_list(to_pbrt_matrix(np.linalg.inv(m)))} ]")

    def directive(self, name: str, type_: str, ps: list[str]) -> None:
        self.emit(f'{name} "{type_}"')
        for p in ps:
            self.emit(p, 1)

    def film(self) -> None:
        f = self.scene.options.film
        c = self.scene.options.camera
        ps = [f'"integer xresolution" [ {f.width} ]', f'"integer yresolution" [ {f.height} ]']
        if f.filename:
            ps.append(f'"string filename" "{f.filename}"')
        if f.crop is not None:
            ps.append(f'"float cropwindow" [ {fmt_list(f.crop)} ]')
        if f.diagonal_mm != 35.0:
            ps.append(f'"float diagonal" [ {fmt(f.diagonal_mm)} ]')
        if self.v4:
            ftype = f.kind if f.kind in ("rgb", "gbuffer", "spectral") else "rgb"
            shutter = c.shutter_close - c.shutter_open
            iso = 100.0 * f.exposure / shutter if shutter > 0 else 100.0 * f.exposure
            if abs(iso - 100.0) > 1e-9:
                ps.append(f'"float iso" [ {fmt(iso)} ]')
            if f.white_balance:
                ps.append(f'"float whitebalance" [ {fmt(f.white_balance)} ]')
            if f.sensor != "cie1931":
                ps.append(f'"string sensor" "{f.sensor}"')
            if math.isfinite(f.max_component_value):
                ps.append(f'"float maxcomponentvalue" [ {fmt(f.max_component_value)} ]')
            for k, v in f.params.items():
                if k == "pbrt-v4:savefp16":
                    ps.append(f'"bool savefp16" {fmt_bool(v, True)}')
                elif k == "pbrt-v4:pixelbounds":
                    ps.append(f'"integer pixelbounds" [ {" ".join(map(str, v))} ]')
                elif k.startswith("pbrt-v4:") and " " in k:
                    ps.append(self.raw_param(k[len("pbrt-v4:"):], v))
                elif k == "pbrt-v4:coordinatesystem":
                    ps.append(f'"string coordinatesystem" "{v}"')
        else:
            ftype = "image"
            if f.kind not in ("rgb",):
                self.note("approximated", f"pbrt-v3 has only the image film; '{f.kind}' film written as image")
            if f.exposure != 1.0:
                ps.append(f'"float scale" [ {fmt(f.exposure)} ]')
            if math.isfinite(f.max_component_value):
                ps.append(f'"float maxsampleluminance" [ {fmt(f.max_component_value)} ]')
            if f.white_balance or f.sensor != "cie1931":
                self.note("dropped", "pbrt-v3 film has no sensor or white balance")
            for k in f.params:
                self.note("dropped", f"film parameter {k} has no pbrt-v3 equivalent")
        self.directive("Film", ftype, ps)

    def filter(self) -> None:
        f = self.scene.options.filter
        kind = "sinc" if f.kind == "lanczos" else f.kind
        if kind not in ("box", "gaussian", "mitchell", "sinc", "triangle"):
            self.note("approximated", f"pixel filter '{f.kind}' written as gaussian")
            kind = "gaussian"
        rx, ry = ("xradius", "yradius") if self.v4 else ("xwidth", "ywidth")
        ps = [f'"float {rx}" [ {fmt(f.radius[0])} ]', f'"float {ry}" [ {fmt(f.radius[1])} ]']
        if kind == "gaussian":
            ps.append(f'"float sigma" [ {fmt(f.sigma)} ]' if self.v4 else f'"float alpha" [ {fmt(1 / (2 * f.sigma ** 2))} ]')
        elif kind == "mitchell":
            ps += [f'"float B" [ {fmt(f.b)} ]', f'"float C" [ {fmt(f.c)} ]']
        elif kind == "sinc":
            ps.append(f'"float tau" [ {fmt(f.tau)} ]')
        self.directive("PixelFilter", kind, ps)

    def sampler(self) -> None:
        s = self.scene.options.sampler
        kind = s.kind
        if self.v4:
            names = {"maxmindist": "pmj02bn"}
            kind = names.get(kind, kind)
        else:
            names = {"independent": "random", "paddedsobol": "lowdiscrepancy", "zsobol": "sobol", "pmj02bn": "maxmindist"}
            if kind in ("zsobol", "pmj02bn"):
                self.note("approximated", f"sampler '{kind}' is pbrt-v4 only; written as {names[kind]}", "note")
            kind = names.get(kind, kind)
        ps = []
        if kind == "stratified":
            xs = s.params.get("stratified:xsamples")
            ys = s.params.get("stratified:ysamples")
            if xs is None or ys is None or xs * ys != s.spp:
                xs = max(1, int(round(math.sqrt(s.spp))))
                ys = max(1, int(math.ceil(s.spp / xs)))
            ps += [f'"integer xsamples" [ {xs} ]', f'"integer ysamples" [ {ys} ]']
            if not s.jitter:
                ps.append(f'"bool jitter" {fmt_bool(False, self.v4)}')
        else:
            ps.append(f'"integer pixelsamples" [ {s.spp} ]')
        if self.v4 and s.seed is not None:
            ps.append(f'"integer seed" [ {s.seed} ]')
        elif s.seed is not None:
            self.note("dropped", f"sampler seed {s.seed}: pbrt-v3 samplers take no seed", "note")
        if self.v4 and "pbrt-v4:randomization" in s.params and kind in ("sobol", "paddedsobol", "zsobol", "halton"):
            ps.append(f'"string randomization" "{s.params["pbrt-v4:randomization"]}"')
        if not self.v4 and "pbrt-v3:dimensions" in s.params:
            ps.append(f'"integer dimensions" [ {s.params["pbrt-v3:dimensions"]} ]')
        self.directive("Sampler", kind, ps)

    def integrator(self) -> None:
        i = self.scene.options.integrator
        kind = i.kind
        depth = i.max_depth
        if depth < 0:
            # canonical -1 is unlimited (Mitsuba's default); pbrt has no such value:
            # pbrt-v3 path/volpath (src/integrators/path.cpp) and pbrt-v4 volpath
            # (cpu/integrators.cpp) stop when depth >= maxdepth, so -1 would
            # render only what the camera sees directly. Russian roulette ends paths.
            depth = 1024
            self.note("approximated", "unlimited path depth written as maxdepth 1024 (pbrt has no unlimited depth)",
                      "note")
        ps = [f'"integer maxdepth" [ {depth} ]']
        # pbrt-v3 core/api.cpp and pbrt-v4 both name it "ambientocclusion"
        # (the canonical "ao"); rs_pbrt accepts "ao" too, pbrt-v3 does not.
        kind = "ambientocclusion" if kind == "ao" else kind
        v3_kinds = {"path", "volpath", "bdpt", "mlt", "sppm", "whitted", "ambientocclusion"}
        v4_kinds = {"path", "volpath", "bdpt", "mlt", "sppm", "ambientocclusion", "lightpath", "randomwalk",
                    "simplepath", "simplevolpath"}
        if kind == "direct":
            if self.v4 and not _has_specular(self.scene):
                kind, ps = "path", ['"integer maxdepth" [ 1 ]']
                self.note("approximated", "direct lighting written as pbrt-v4 path with maxdepth 1 (as pbrt's --upgrade does)", "note")
            elif self.v4:
                # v3 directlighting follows mirror and glass bounces; maxdepth 1
                # would turn them black, so keep the depth and accept indirect light.
                kind = "path"
                self.note("approximated", f"direct lighting written as pbrt-v4 path with maxdepth {i.max_depth}: the "
                          "scene has specular surfaces that directlighting follows; indirect diffuse light is added")
            else:
                kind = "directlighting"
                strat = i.params.get("pbrt-v3:strategy")
                if strat:
                    ps.append(f'"string strategy" "{strat}"')
        elif self.v4 and kind not in v4_kinds:
            self.note("approximated", f"integrator '{kind}' is not in pbrt-v4; volpath written")
            kind = "volpath"
        elif not self.v4 and kind not in v3_kinds:
            alt = {"simplepath": "path", "simplevolpath": "volpath"}.get(kind, "path")
            self.note("approximated", f"integrator '{kind}' is not in pbrt-v3; {alt} written")
            kind = alt
        if kind == "volpath" and self.out.renderer == "rs_pbrt" and not self.scene.media:
            # Without media pbrt-v3's volpath is its path tracer (integrators/
            # volpath.cpp); rs_pbrt's volpath renders infinite light on diffuse
            # surfaces about 5x too dark (measured: a floor under an
            # environment map, 0.046 against 0.246 with path).
            self.note("approximated", "rs_pbrt: volpath without media written as path (the same estimator "
                      "in pbrt-v3; rs_pbrt's volpath darkens environment light)", "note")
            kind = "path"
        for k, v in i.params.items():
            if k == "pbrt-v3:strategy" and i.kind == "direct" and not self.v4:
                continue  # written above
            if not k.startswith("pbrt:"):
                self.note("dropped", f"integrator parameter {k} has no {self.version} equivalent", "note")
                continue
            if self.same_version:
                ps.append(self.raw_param(k[5:], v))
            else:
                self.note("dropped", f"integrator parameter {k[5:]} of {self.scene.source_format} not carried to {self.version}", "note")
        self.directive("Integrator", kind, ps)

    # ------------------------------------------------------------------ media

    def medium(self, name: str, m: MD.Medium, in_world: bool = True) -> None:
        ps = []
        if isinstance(m, MD.HomogeneousMedium):
            mtype = "homogeneous"
        elif isinstance(m, MD.GridMedium):
            mtype = "uniformgrid" if self.v4 else "heterogeneous"
            # a grid known only by its file (a Mitsuba .vol) is read: pbrt-v3
            # heterogeneous and pbrt-v4 uniformgrid hold their density inline
            from ...assets.volgrid import writable_density
            density = writable_density(m, self.scene, f"medium '{name}'", self.note, to_pbrt=True)
            if density is None:
                mtype = "homogeneous"
            else:
                d = np.asarray(density)
                nz, ny, nx = d.shape
                pt = "point3" if self.v4 else "point"
                ps += [f'"integer nx" [ {nx} ]', f'"integer ny" [ {ny} ]', f'"integer nz" [ {nz} ]',
                       f'"float density" [ {fmt_array(d)} ]', f'"{pt} p0" [ {fmt_list(m.p0)} ]',
                       f'"{pt} p1" [ {fmt_list(m.p1)} ]']
        elif isinstance(m, MD.UnknownMedium) and m.source_format == self.version:
            mtype = m.type
            params = dict(m.params)
            if isinstance(params.get("string filename"), list) and len(params["string filename"]) == 1:
                # pbrt-v4 nanovdb (media.cpp NanoVDBMedium::Create): the grid file is copied along
                params["string filename"] = [self.asset(params["string filename"][0])]
            ps += [self.raw_param(k, v) for k, v in params.items()]
        else:
            self.note("approximated", f"medium '{name}' of unknown type written as homogeneous")
            mtype = "homogeneous"
        if m.preset:
            ps.append(f'"string preset" "{m.preset}"')
        else:
            ps += [self.spectrum("sigma_a", m.sigma_a)[0], self.spectrum("sigma_s", m.sigma_s)[0]]
        if getattr(m, "single_scattering", False):  # LuxCore's multiscattering 0; pbrt's media always scatter multiply
            self.note("approximated", f"medium '{name}': single scattering written as pbrt's multiple scattering")
        if m.scale != 1.0:
            ps.append(f'"float scale" [ {fmt(m.scale)} ]')
        if m.g:
            ps.append(f'"float g" [ {fmt(m.g)} ]')
        if not _is_zero(m.emission):
            if self.v4:
                ps.append(self.spectrum("Le", m.emission, light=True)[0])
                if m.emission_scale != 1.0:
                    ps.append(f'"float Lescale" [ {fmt(m.emission_scale)} ]')
            else:
                self.note("dropped", f"medium '{name}': pbrt-v3 media do not emit")
        if in_world:
            self.emit("AttributeBegin")
        if not is_identity(m.transform) or not in_world:
            self.emit(f"Transform [ {fmt_list(to_pbrt_matrix(m.transform))} ]", 1 if in_world else 0)
        self.emit(f'MakeNamedMedium "{name}"', 1 if in_world else 0)
        for p in [f'"string type" "{mtype}"'] + ps:
            self.emit(p, 2 if in_world else 1)
        if in_world:
            self.emit("AttributeEnd")

    # ------------------------------------------------------------------ scene

    def run(self) -> str:
        sc = self.scene
        self.emit(f"# Converted by sceneport from {sc.source_format or 'the canonical model'} to {self.version}")
        self.options()
        self.emit("")
        self.emit("WorldBegin")
        if sc.options.camera.medium:
            self.emit('MediumInterface "" ""')
        self.emit("")
        self.floats: dict[str, str] = {}
        for t in sc.textures.values():
            uses = [getattr(t, "amount", None)] + ([t.scale] if self.v4 and isinstance(t, T.ScaleTexture) else [])
            for ref in uses:
                self.float_twin(ref)
            self.texture(t)
        for ref in [sh.alpha for sh in sc.all_shapes()] + [getattr(m, "bump", None) for m in sc.materials.values()] \
                + [m.amount for m in sc.materials.values() if self.v4 and isinstance(m, M.Mix)]:
            self.float_twin(ref)
        if not self.v4:
            self.spectrum_twins()
        refs = self.material_refs()
        for name in M.dependency_order(sc.materials):
            m = sc.materials[name]
            if isinstance(m, M.TwoSided):
                continue
            if self.v4 and isinstance(m, M.CoatedDiffuse) and not _is_one(m.specular) \
                    and isinstance(m.specular, (int, float, RGB)):
                self.coated_as_mix(name, m, refs)
                continue
            self.named_material(name, *self.material(m, refs))
        if not sc.options.camera.medium:
            for name, med in sc.media.items():
                self.medium(name, med)
        self.emit("")
        for light in sc.lights:
            self.light(light)
        for g in sc.groups.values():
            self.emit(f'ObjectBegin "{g.name}"')
            for s in g.shapes:
                if s.emission is not None:
                    self.note("dropped", f"object '{g.name}': pbrt does not support area lights in instances")
                    s = _without_emission(s)
                self.shape(s, refs, 1)
            self.emit("ObjectEnd")
        for s in sc.shapes:
            self.shape(s, refs, 0)
        for inst in sc.instances:
            self.emit("AttributeBegin")
            self.transform(inst.transform, inst.transform_end, lambda line: self.emit(line, 1))
            self.emit(f'ObjectInstance "{inst.group}"', 1)
            self.emit("AttributeEnd")
        if not self.v4:
            self.emit("WorldEnd")
        return "\n".join(self.lines) + "\n"

    def coated_as_mix(self, name: str, m: M.CoatedDiffuse, refs) -> None:
        """pbrt-v3 plastic with Ks < 1 for pbrt-v4, which has no specular
        scale: a mix of diffuse and coateddiffuse weighted by Ks keeps the
        specular lobe's strength (pbrt's own --upgrade drops Ks)."""
        ks = self.as_float(m.specular, f"material '{name}': pbrt-v4 mix amount (from Ks)")
        if ks > 1:
            self.note("approximated", f"material '{name}': Ks = {fmt(ks)} above 1 is written as a mix amount of 1")
        self.note("approximated", f"material '{name}': pbrt-v4 coateddiffuse has no specular scale (Ks); written as "
                  f"a mix of diffuse and coateddiffuse with amount Ks = {fmt(ks)}", "note")
        base = dict(name=name, bump=m.bump, normal_map=m.normal_map)
        parts = [(f"{name}.diffuse", M.Diffuse(**base, reflectance=m.diffuse))]
        if ks > 0:
            coated = M.CoatedDiffuse(**base, diffuse=m.diffuse, specular=1.0, eta=m.eta, roughness=m.roughness,
                                     thickness=m.thickness, model=m.model)
            parts.append((f"{name}.coated", coated))
        if ks <= 0:  # no specular lobe: plain diffuse, as pbrt's --upgrade does
            self.named_material(name, *self.material(parts[0][1], refs))
            return
        for part_name, part in parts:
            self.named_material(part_name, *self.material(part, refs))
        self.named_material(name, "mix", [f'"string materials" [ "{name}.diffuse" "{name}.coated" ]',
                                          f'"float amount" [ {fmt(min(ks, 1.0))} ]'])

    def raw_param(self, key: str, values) -> str:
        return _raw_param(key, values, self.v4)

    def named_material(self, name: str, mtype: str, ps: list[str]) -> None:
        self.emit(f'MakeNamedMaterial "{name}"')
        self.emit(f'"string type" "{mtype}"', 1)
        for p in ps:
            self.emit(p, 1)

    def as_float(self, value, what: str) -> float:
        """A float for a target slot that takes no colour: a grey colour as
        its value, any other colour as its mean (reported)."""
        if isinstance(value, RGB):
            if not value.r == value.g == value.b:
                self.note("approximated", f"{what} takes a float; the mean of {value.as_tuple()} is used")
            return (value.r + value.g + value.b) / 3
        return value

    def material_refs(self) -> dict[str, str]:
        """Two-sided wrappers resolve to what they wrap: pbrt shades both sides."""
        refs = {}
        for name, m in self.scene.materials.items():
            target = name
            seen = set()
            while isinstance(self.scene.materials.get(target), M.TwoSided) and target not in seen:
                seen.add(target)
                tw = self.scene.materials[target]
                if tw.back is not None and tw.back != tw.front:
                    self.note("approximated", f"material '{target}': a different back side is not possible in pbrt; "
                              "the front is used for both")
                target = tw.front
            if self.scene.materials.get(target) is not None and self.scene.materials[target].one_sided:
                self.note("approximated", f"material '{target}' is one-sided in the source; pbrt shades both sides", "note")
            refs[name] = target
        return refs




def _prefixed(param: str, prefix: str) -> str:
    """`"float uroughness" [..]` -> `"float conductor.uroughness" [..]` (any type,
    textures included; remaproughness is not prefixed)."""
    ptype, _, rest = param[1:].partition(" ")
    if rest.startswith("remaproughness"):
        return param
    return f'"{ptype} {prefix}{rest}'


def _has_specular(scene: Scene) -> bool:
    """Whether any material has a perfectly specular lobe (mirror, glass)."""
    for m in scene.materials.values():
        if isinstance(m, (M.Dielectric, M.Conductor)) and m.roughness.is_smooth:
            return True
    return False


def _ply_has_uvs(path: str) -> bool:
    """Whether a PLY file's vertices carry texture coordinates (any name
    assets/ply.py reads as uv); unreadable headers count as having them."""
    from ...assets.ply import read_ply_header
    try:
        header = read_ply_header(path)
    except Exception:  # noqa: BLE001 - then the file is re-encoded, which reports its own errors
        return True
    names = {q.get("name") for el in header.get("elements", []) if el.get("name") == "vertex"
             for q in el.get("properties", [])}
    return bool(names & {"u", "v", "s", "t", "texture_u", "texture_v", "texture_s", "texture_t"})


def _without_emission(s: S.Shape) -> S.Shape:
    import copy
    s2 = copy.copy(s)
    s2.emission = None
    return s2


def primitive_mesh(s: S.Shape) -> S.MeshData:
    """Rectangle and cube as triangle meshes (Mitsuba's definitions)."""
    if isinstance(s, S.Rectangle):
        p = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
        # The canonical rectangle's uv, ((x+1)/2, (1-y)/2) (scene/shapes.py: Mitsuba's, v counted up).
        return S.MeshData(p, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0.0, 0.0, 1.0], (4, 1)),
                          np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=np.float64))
    pos, idx, nrm, uv = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            base = len(pos)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append(n + a * u + b * v)
                nrm.append(n)
                uv.append(((a + 1) / 2, (b + 1) / 2))
            idx += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return S.MeshData(np.array(pos), np.array(idx), np.array(nrm), np.array(uv))


def named_to_rgb(name: str):
    if name.startswith("metal-"):
        # Mitsuba's preset names have hyphens too ("metal-a-C-eta")
        metal, _, part = name[len("metal-"):].rpartition("-")
        data = METAL_RGB.get(metal)
        if data:
            return data[0] if part == "eta" else data[1]
    if name in GLASS_ETA:
        e = GLASS_ETA[name]
        return (e, e, e)
    if name.startswith("stdillum-"):
        return (1.0, 1.0, 1.0)
    return None


def _bb_factor(bb: Blackbody, want: str) -> float:
    """Scale to turn `bb` as normalised into the `want` normalisation."""
    if bb.normalization == want:
        return 1.0
    ratio = blackbody_peak_over_luminance(bb.kelvin)  # luminance of a peak-1 blackbody
    if bb.normalization == "peak" and want == "luminance":
        return ratio
    if bb.normalization == "luminance" and want == "peak":
        return 1.0 / ratio
    return 1.0


def _reflectance_to_eta_k(r):
    """eta = 1 and k = 2 sqrt(r)/sqrt(1-r): the complex IOR with normal
    reflectance r (what pbrt-v4's conductor does with ``reflectance``)."""
    def one(x):
        x = min(max(float(x), 0.0), 0.9999)
        return 2 * math.sqrt(x) / math.sqrt(1 - x)
    if isinstance(r, (int, float)):
        return 1.0, one(r)
    if isinstance(r, RGB):
        return RGB(1, 1, 1), RGB(one(r.r), one(r.g), one(r.b))
    return None


def _scalar_eta(eta) -> float:
    """One index of refraction for a target that takes a float: a named glass
    by its pbrt-v4 value, a sampled one by its visible mean, a texture as 1.5."""
    if isinstance(eta, (int, float)):
        return float(eta)
    if isinstance(eta, NamedSpectrum):
        return GLASS_ETA.get(eta.name, 1.5)
    if isinstance(eta, SampledSpectrum):
        return _mean_in_visible(eta)
    return 1.5


def _fresnel_dielectric(cos_i: np.ndarray, eta: float) -> np.ndarray:
    """Unpolarised Fresnel reflectance entering a dielectric of relative
    index `eta` from outside (pbrt-v4 util/scattering.h FrDielectric)."""
    sin2_t = (1 - cos_i ** 2) / eta ** 2
    cos_t = np.sqrt(np.maximum(0.0, 1 - sin2_t))
    r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return (r_parl ** 2 + r_perp ** 2) / 2


def _coat_attenuated_diffuse(m: M.CoatedDiffuse):
    """The Lambertian albedo that a diffuse base `m.diffuse` under a smooth
    dielectric coat shows at normal incidence, for pbrt-v3 uber's Kd.

    pbrt-v4 coateddiffuse (materials.h, bxdfs.h LayeredBxDF) refracts light
    into the layer, bounces it between the base and the coat (total internal
    reflection included) and attenuates each pass through the layer by
    exp(-thickness/|cos|). Summing those bounces for a Lambertian base of
    albedo rho: A = (1 - F(0)) * rho' * (1 - r_i) / (1 - rho' * r_i), with r_i
    the coat's hemispherical reflectance seen from inside,
    1 - (1 - r_e) / eta^2 (r_e: the cosine-weighted mean of F from outside),
    and rho' = rho * exp(-4 thickness) (two diffuse passes of mean path
    2 thickness). Mitsuba's plastic (Mitsuba 3 src/bsdfs/plastic.cpp, with
    `nonlinear` false, the default) divides by 1 - r_i instead of
    1 - rho * r_i and has no layer: A = (1 - F(0)) * rho. pbrt-v3 uber
    (materials/uber.cpp) adds Kd / pi to the coat's reflection unattenuated,
    so Kd = A is the closest pbrt-v3 form; the angular shape of the coupling
    is not kept. A rough coat lets less of the base's light out (more so in
    Mitsuba): A is scaled by the rough/smooth ratio of the model's diffuse
    albedo (passes/coated.py; measured in tests/test_coated.py). A texture is
    returned unchanged (the factor depends on rho non-linearly)."""
    from ...passes import coated
    rho = m.diffuse
    if isinstance(rho, T.TextureRef) or not isinstance(rho, (int, float, RGB)):
        return rho
    eta = _scalar_eta(m.eta)
    thickness = float(m.thickness) if isinstance(m.thickness, (int, float)) else 0.01
    mu = (np.arange(256) + 0.5) / 256  # midpoint rule over cos theta
    r_e = float(np.sum(_fresnel_dielectric(mu, eta) * 2 * mu) / 256)
    r_i = 1 - (1 - r_e) / eta ** 2
    f0 = float(_fresnel_dielectric(np.array(1.0), eta))
    loss = math.exp(-4 * thickness)

    alpha = coated.coat_alpha(m.roughness)

    def rough(x: float) -> float:
        if alpha <= 0 or x <= 0:
            return 1.0
        return (coated.diffuse_albedo(m.model, x, eta, thickness, m.max_depth, alpha)
                / coated.diffuse_albedo(m.model, x, eta, thickness, m.max_depth))

    def albedo(x: float) -> float:
        if m.model == "mitsuba-plastic":
            return (1 - f0) * x * rough(x)
        return (1 - f0) * x * loss * (1 - r_i) / (1 - x * loss * r_i) * rough(x)

    if isinstance(rho, RGB):
        return RGB(albedo(rho.r), albedo(rho.g), albedo(rho.b))
    return albedo(float(rho))


def _is_one(v) -> bool:
    return (isinstance(v, (int, float)) and v == 1.0) or (isinstance(v, RGB) and v == RGB(1, 1, 1))


def _is_zero(v) -> bool:
    return (isinstance(v, (int, float)) and v == 0.0) or (isinstance(v, RGB) and v == RGB(0, 0, 0))


def _num(v, default=0.5) -> float:
    return float(v) if isinstance(v, (int, float)) else default


def _mul_rgb(a, b):
    if isinstance(a, (int, float)):
        a = RGB(a, a, a)
    return RGB(a.r * b.r, a.g * b.g, a.b * b.b)


def _mean_in_visible(s: SampledSpectrum) -> float:
    pairs = [(w, v) for w, v in zip(s.wavelengths, s.values) if 400 <= w <= 700]
    return sum(v for _, v in pairs) / len(pairs) if pairs else s.values[len(s.values) // 2]


def _unknown_colour(m: M.Unknown):
    for key, val in m.params.items():
        t, _, name = key.partition(" ")
        if name in ("Kd", "reflectance", "color", "diffuse_reflectance", "kd", "base_color") and t in ("rgb", "color"):
            if isinstance(val, RGB):  # Mitsuba's unknown plugins keep parsed colours
                return val
            if isinstance(val, (list, tuple)) and len(val) >= 3 and all(isinstance(x, (int, float)) for x in val[:3]):
                return RGB(*val[:3])
    return 0.5


def _raw_param(key: str, values, v4: bool = True) -> str:
    """A parameter kept in the source vocabulary: key is "type name"."""
    t = key.split()[0]
    if t in ("string", "texture") or (t == "spectrum" and values and isinstance(values[0], str)):
        return f'"{key}" [ {" ".join(chr(34) + str(v) + chr(34) for v in values)} ]'
    if t == "bool":
        return f'"{key}" [ {" ".join(fmt_bool(v, v4) for v in values)} ]'
    if t == "integer":
        return f'"{key}" [ {" ".join(str(int(v)) for v in values)} ]'
    return f'"{key}" [ {fmt_list(values)} ]'


def write(scene: Scene, out: Output, version: str, diagnostics: Diagnostics, main_name: str = "scene.pbrt") -> str:
    """Write `scene` as `main_name` into `out`; returns the main file's name."""
    if any(isinstance(x, (L.SunLight, L.SkyLight)) for x in scene.lights):
        # pbrt has no sun or sky light; the baking pass (and its sky model
        # tables) is imported only when a scene needs it: start-up time.
        from ...passes.sky import bake_sky_lights
        scene = bake_sky_lights(scene, diagnostics, target=version)
    from ...passes.envmap import center_rows
    scene = center_rows(scene, diagnostics, target=version)
    w = _Writer(scene, out, version, diagnostics, main_name)
    text = w.run()
    out.write_text(main_name, text)
    return main_name

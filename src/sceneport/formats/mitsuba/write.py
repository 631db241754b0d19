"""Mitsuba 0.6 and Mitsuba 3 writer.

One writer, two vocabularies: Mitsuba 3 output uses snake_case property names
and only plugins that Mitsuba 3 ships, writes no property the plugin does
not read (Mitsuba 3 makes an unused property an error) and always has an
integrator; 0.6 output uses camelCase names and 0.6 plugins
(mitsuba-renderer/mitsuba src/*). Whatever Mitsuba cannot express is reported
as `approximated`, `dropped` or `unsupported`.

Conventions applied here (see FORMAT-FACTS.md):
- camera: Mitsuba's camera +x is image left, so ``to_world = C . diag(-1, 1, 1)``
  for the canonical camera-to-world C; the fov axis is written as it is
  (``fov_axis``/``fovAxis`` take x, y, diagonal, smaller, larger).
- materials shade both sides unless `one_sided`: non-transmissive Mitsuba
  bsdfs are black from behind, so they are wrapped in ``twosided``.
- meshes go to binary PLY with v flipped (Mitsuba's PLY uv has v = 0 at the
  image's top row; the canonical uv has v = 0 at the bottom).
- environment maps: Mitsuba ``to_world = T . A`` (A below); pbrt-v4's
  equal-area maps are resampled to equirect.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os

import numpy as np

from ...diagnostics import Diagnostics, SceneError
from ...output import Output
from ..asset_copy import copy_asset
from ...scene import lights as L
from ...scene import materials as M
from ...scene import media as MD
from ...scene import shapes as S
from ...scene import textures as T
from ...scene.camera import FOCUS_AT_INFINITY
from ...scene.scene import Scene
from ...scene.spectra import (RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_peak_over_luminance,
                               blackbody_rgb, sampled_luminance)
from ..pbrt.spectra_data import GLASS_ETA, METAL_RGB

# Mitsuba light space -> canonical (pbrt) light space for environment maps
# (FORMAT-FACTS "Environment maps": p = (-m.z, m.x, m.y)); Mitsuba to_world = T . A.
ENV_A = np.array([[0, 0, -1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
CAMERA_MIRROR = np.diag([-1.0, 1.0, 1.0, 1.0])

# Conductor presets both versions know (mitsuba3 src/render/ior.h via
# complex_ior_from_file and resources/data/ior/*.spd; mitsuba 0.6 data/ior).
METAL_PRESETS = {"metal-Ag-eta": "Ag", "metal-Al-eta": "Al", "metal-Au-eta": "Au", "metal-Cu-eta": "Cu"}
# Dielectric presets (mitsuba3 include/mitsuba/render/ior.h, 0.6 src/bsdfs/ior.h).
GLASS_PRESETS = {"glass-BK7": "bk7"}

# snake_case -> camelCase names that the generic rule gets wrong for 0.6.
_CAMEL_EXCEPTIONS = {"int_ior": "intIOR", "ext_ior": "extIOR", "to_world": "toWorld"}


# xml.sax.saxutils would do, but it imports urllib and http (20 ms of start-up)
def escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def quoteattr(text: str) -> str:
    text = escape(text).replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;")
    return '"' + text.replace('"', "&quot;") + '"'


def fmt(x: float) -> str:
    x = float(x)
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return format(x, ".9g")


def fmt_list(values, sep: str = " ") -> str:
    return sep.join(fmt(v) for v in values)


class El:
    """A tiny XML element: tag, ordered attributes, children."""

    def __init__(self, tag: str, attrs: dict | None = None, children: list | None = None, comment: str | None = None):
        self.tag = tag
        self.attrs = dict(attrs or {})
        self.children = list(children or [])
        self.comment = comment

    def add(self, *children) -> "El":
        self.children.extend(c for c in children if c is not None)
        return self

    def render(self, indent: int = 0) -> list[str]:
        pad = "    " * indent
        lines = [f"{pad}<!-- {escape(self.comment)} -->"] if self.comment else []
        attrs = "".join(f" {k}={quoteattr(str(v))}" for k, v in self.attrs.items())
        if not self.children:
            return lines + [f"{pad}<{self.tag}{attrs}/>"]
        lines.append(f"{pad}<{self.tag}{attrs}>")
        for c in self.children:
            lines += c.render(indent + 1)
        lines.append(f"{pad}</{self.tag}>")
        return lines


def _is_one(v) -> bool:
    return (isinstance(v, (int, float)) and v == 1.0) or (isinstance(v, RGB) and v == RGB(1, 1, 1))


def _is_zero(v) -> bool:
    return (isinstance(v, (int, float)) and v == 0.0) or (isinstance(v, RGB) and v == RGB(0, 0, 0))


def _matrix(m) -> El:
    """Mitsuba's <matrix> lists the 16 values row by row."""
    return El("matrix", {"value": fmt_list(np.asarray(m, dtype=np.float64).reshape(-1))})


def _det3(m) -> float:
    return float(np.linalg.det(np.asarray(m, dtype=np.float64)[:3, :3]))


class _Writer:
    def __init__(self, scene: Scene, out: Output, version: str, diags: Diagnostics, main_name: str):
        if version not in ("mitsuba-0.6", "mitsuba-3"):
            raise SceneError(f"unknown Mitsuba version '{version}'")
        self.scene = scene
        self.out = out
        self.version = version
        self.v3 = version == "mitsuba-3"
        self.diags = diags
        self.main_name = main_name
        self.asset_files: dict[str, str] = {}
        self.mesh_files: dict[tuple, str] = {}
        self.meshes_seen: dict[int, object] = {}
        self.mesh_count = 0
        self.from_mitsuba = scene.source_format in ("mitsuba-0.6", "mitsuba-3")
        # Film exposure has no Mitsuba equivalent (but 0.6's ldrfilm
        # `exposure`, in stops); it is linear, so it is folded into every emitter.
        film = scene.options.film
        self.ldr_exposure = not self.v3 and film.kind == "ldr"
        self.exposure = 1.0 if self.ldr_exposure else film.exposure
        # Mitsuba has one id namespace; the model has one per kind. Materials
        # keep their names; a texture, medium or group whose name is taken
        # gets a prefix (reported).
        self.ids: dict[tuple[str, str], str] = {("material", n): n for n in scene.materials}
        taken = set(scene.materials)
        for kind, names in (("texture", scene.textures), ("medium", scene.media), ("group", scene.groups)):
            for n in names:
                new = n
                if new in taken:
                    new = f"{kind}-{n}"
                    while new in taken:
                        new += "-"
                    self.note("approximated", f"{kind} '{n}' is written with id '{new}': Mitsuba has one id "
                              "namespace for every kind", "note")
                taken.add(new)
                self.ids[(kind, n)] = new
        self.shape_ids: set[str] = set(taken)

    # ------------------------------------------------------------- basics

    def note(self, code: str, message: str, severity: str = "warning") -> None:
        self.diags.add(code, message, None, severity, (self.scene.source_format, self.version))

    def name(self, snake: str) -> str:
        """A property name in the target's vocabulary."""
        if self.v3:
            return snake
        if snake in _CAMEL_EXCEPTIONS:
            return _CAMEL_EXCEPTIONS[snake]
        head, *rest = snake.split("_")
        return head + "".join(w[:1].upper() + w[1:] for w in rest)

    def prop(self, tag: str, name: str, value) -> El:
        if tag == "boolean":
            value = "true" if value else "false"
        elif tag == "integer":
            value = str(int(value))
        elif tag == "float":
            value = fmt(value)
        return El(tag, {"name": self.name(name), "value": value})

    def transform(self, name: str, m) -> El:
        return El("transform", {"name": self.name(name)}, [_matrix(m)])

    def plugin(self, tag: str, type_: str, id_: str | None = None) -> El:
        attrs = {"type": type_}
        if id_ is not None:
            attrs["id"] = id_
        return El(tag, attrs)

    # ------------------------------------------------------------- values

    def resolve(self, value):
        """Follow constant and (for Mitsuba 3) scale textures to what can be
        written: a plain value or a TextureRef of a texture that is written."""
        seen = set()
        while isinstance(value, T.TextureRef) and value.name not in seen:
            seen.add(value.name)
            t = self.scene.textures.get(value.name)
            if t is None:
                self.note("undefined-reference", f"texture '{value.name}' is not defined; 0.5 written")
                return 0.5
            if isinstance(t, T.ConstantTexture):
                value = t.value
            elif isinstance(t, T.ScaleTexture) and self.v3:
                if isinstance(t.scale, (int, float, RGB)) and isinstance(self.resolve(t.tex), (int, float, RGB)):
                    return _mul(self.resolve(t.tex), t.scale)
                if self._bakeable(t):
                    return value  # written as a baked bitmap of its own (texture())
                self.note("approximated", f"texture '{t.name}': Mitsuba 3 has no scale texture; "
                          "the scaled texture is written without its factor")
                value = t.tex
            elif isinstance(t, T.MixTexture):
                self.note("approximated", f"texture '{t.name}': Mitsuba has no mix texture; "
                          "the texture with the larger weight is written")
                a = t.amount if isinstance(t.amount, (int, float)) else 0.5
                value = t.tex2 if a >= 0.5 else t.tex1
            elif isinstance(t, T.ProceduralTexture):
                from ...passes.procedural import bake_planar, fallback
                if bake_planar(t, 2) is not None:
                    return value  # a uv-mapped procedural: baked into a bitmap of its own (texture())
                fb = fallback(t, "mitsuba-3" if self.v3 else "mitsuba-0.6")
                if fb is not None and isinstance(fb[0], (T.ConstantTexture, T.MixTexture)):
                    self.note(fb[1], f"texture '{t.name}': {fb[2]}")
                    if isinstance(fb[0], T.ConstantTexture):
                        return fb[0].value  # a solid noise's mean
                    value = fb[0].tex2  # directionmix: an even mix, written as its second texture below
                    self.note("approximated", f"texture '{t.name}': Mitsuba has no mix texture; one side written")
                    continue
                self.note("approximated", f"texture '{t.name}': procedural '{t.type}' of {t.source_format} "
                          "has no Mitsuba equivalent; written as 0.5")
                return 0.5
            else:
                return value
        return value

    def value(self, name: str, value, *, float_only: bool = False) -> El:
        """A property element for a colour/float/texture value."""
        value = self.resolve(value)
        if isinstance(value, T.TextureRef):
            return El("ref", {"name": self.name(name), "id": self.uid("texture", value.name)})
        if isinstance(value, (int, float)):
            return self.prop("float", name, value)
        if isinstance(value, RGB):
            if float_only:
                if not value.r == value.g == value.b:
                    self.note("approximated", f"'{name}' takes a float in Mitsuba; the mean of "
                              f"{value.as_tuple()} is written")
                return self.prop("float", name, (value.r + value.g + value.b) / 3)
            return El("rgb", {"name": self.name(name), "value": fmt_list(value.as_tuple(), ", ")})
        if isinstance(value, SampledSpectrum):
            pairs = ", ".join(f"{fmt(w)}:{fmt(v)}" for w, v in zip(value.wavelengths, value.values))
            return El("spectrum", {"name": self.name(name), "value": pairs})
        if isinstance(value, Blackbody):
            rgb = blackbody_rgb(value.kelvin)  # luminance 1
            factor = 1.0
            if value.normalization == "peak":
                factor = blackbody_peak_over_luminance(value.kelvin)
            elif value.normalization == "none":
                self.note("approximated", f"an absolute (Planck) blackbody of {fmt(value.kelvin)} K is written "
                          "with luminance 1")
            self.note("approximated", f"blackbody {fmt(value.kelvin)} K written as its RGB colour "
                      f"(luminance {fmt(factor)}): the RGB variants of Mitsuba have no blackbody spectrum", "note")
            return self.value(name, rgb.scaled(factor), float_only=float_only)
        if isinstance(value, NamedSpectrum):
            rgb = _named_rgb(value.name)
            if rgb is None:
                self.note("dropped", f"named spectrum '{value.name}' has no Mitsuba equivalent; 1 written")
                rgb = RGB(1, 1, 1)
            else:
                self.note("approximated", f"named spectrum '{value.name}' written as RGB {rgb.as_tuple()}")
            return self.value(name, rgb, float_only=float_only)
        raise SceneError(f"cannot write a value of type {type(value).__name__} for '{name}'")

    def emission(self, name: str, value, scale: float) -> El:
        """An emitted quantity times `scale`. Canonical light spectra follow
        pbrt-v4 (scene/lights.py): a non-RGB spectrum is normalised to
        luminance 1 before the scale; Mitsuba takes spectra as they are, so
        the normalisation is applied here. Mitsuba's area, point and spot
        emitters have no scale (mitsuba3 src/emitters/area.cpp, point.cpp,
        spot.cpp): it is folded into the value."""
        value = self.resolve(value)
        if isinstance(value, (int, float, RGB)):
            return self.value(name, _mul(value, scale))
        if isinstance(value, SampledSpectrum):
            factor = scale / max(sampled_luminance(value), 1e-12)
            return self.value(name, SampledSpectrum(value.wavelengths, tuple(v * factor for v in value.values)))
        if isinstance(value, Blackbody):
            factor = scale * (blackbody_peak_over_luminance(value.kelvin) if value.normalization == "peak" else 1.0)
            if value.normalization == "none":
                self.note("approximated", f"an absolute (Planck) blackbody of {fmt(value.kelvin)} K is written "
                          "with luminance 1")
            self.note("approximated", f"blackbody {fmt(value.kelvin)} K written as its RGB colour: the RGB "
                      "variants of Mitsuba have no blackbody spectrum", "note")
            return self.value(name, _mul(blackbody_rgb(value.kelvin), factor))
        if isinstance(value, NamedSpectrum):
            rgb = _named_rgb(value.name) or RGB(1, 1, 1)
            self.note("approximated", f"named spectrum '{value.name}' of a light written as RGB {rgb.as_tuple()}")
            return self.value(name, _mul(rgb, scale))
        if scale != 1.0:
            self.note("dropped", f"an emission scale of {fmt(scale)} cannot be applied to a textured emission")
        return self.value(name, value)

    # ----------------------------------------------------------- roughness

    def roughness(self, el: El, r: M.Roughness, what: str, *, textures_ok: bool = True,
                  anisotropic_ok: bool = True) -> None:
        dist = r.distribution if r.distribution in ("ggx", "beckmann") else "ggx"
        if dist != r.distribution:
            self.note("approximated", f"{what}: '{r.distribution}' microfacets written as ggx")
        el.add(self.prop("string", "distribution", dist))
        if r.remap is not None:
            self.note("approximated", f"{what}: a roughness texture meant for {r.remap}'s remap is used as alpha "
                      "(Mitsuba takes alpha)")
        au, av = r.alpha_u, r.alpha_v
        if not textures_ok and (isinstance(au, T.TextureRef) or isinstance(av, T.TextureRef)):
            self.note("approximated", f"{what}: this Mitsuba plugin takes a constant alpha; 0.1 written for the texture")
            au = 0.1 if isinstance(au, T.TextureRef) else au
            av = 0.1 if isinstance(av, T.TextureRef) else av
        if au == av:
            el.add(self.value("alpha", au, float_only=True))
        elif anisotropic_ok:
            el.add(self.value("alpha_u", au, float_only=True), self.value("alpha_v", av, float_only=True))
        elif isinstance(au, T.TextureRef) or isinstance(av, T.TextureRef):
            self.note("approximated", f"{what}: anisotropic roughness textures: the u texture is used for both")
            el.add(self.value("alpha", au, float_only=True))
        else:
            mean = 0.5 * (au + av)
            self.note("approximated", f"{what}: anisotropic roughness ({fmt(au)}, {fmt(av)}) averaged to {fmt(mean)}")
            el.add(self.value("alpha", mean, float_only=True))

    # ----------------------------------------------------------- materials

    def bsdf(self, m: M.Material, id_: str | None) -> El:
        """The bsdf element of `m` (with `id_`), wrapped as the model says."""
        inner, transmissive = self.bsdf_core(m)
        el = inner
        if m.bump is not None or m.normal_map:
            el = self.bump_wrapper(m, inner)
        if not transmissive and not m.one_sided and not isinstance(m, (M.TwoSided, M.Mix)):
            el = self.plugin("bsdf", "twosided").add(el)
        if id_ is not None:
            el.attrs = {"type": el.attrs["type"], "id": id_}
        return el

    def bump_wrapper(self, m: M.Material, inner: El) -> El:
        if m.normal_map:
            if m.bump is not None:
                self.note("dropped", f"material '{m.name}': both a bump and a normal map; the bump is dropped")
            if not self.v3:
                self.note("dropped", f"material '{m.name}': Mitsuba 0.6 has no normal maps")
                return inner
            tex = self.plugin("texture", "bitmap").add(self.prop("string", "filename", self.asset(m.normal_map)),
                                                       self.prop("boolean", "raw", True))
            tex.attrs["name"] = "normalmap"
            return self.plugin("bsdf", "normalmap").add(tex, inner)
        bump = self.resolve(m.bump)
        if not isinstance(bump, T.TextureRef):
            self.note("dropped", f"material '{m.name}': a constant bump has no effect; not written", "note")
            return inner
        el = self.plugin("bsdf", "bumpmap").add(El("ref", {"id": self.uid("texture", bump.name)}), inner)
        if self.v3:
            el.add(self.prop("float", "scale", 1.0))
        return el

    def bsdf_core(self, m: M.Material) -> tuple[El, bool]:
        """(element, transmissive) for the material itself, no wrappers."""
        v = self.value
        what = f"material '{m.name}'"
        if isinstance(m, M.Diffuse):
            sigma = self.resolve(m.sigma)
            if _is_zero(sigma):
                return self.plugin("bsdf", "diffuse").add(v("reflectance", m.reflectance)), False
            if self.v3:
                self.note("approximated", f"{what}: Mitsuba 3 has no Oren-Nayar (roughdiffuse); written as diffuse")
                return self.plugin("bsdf", "diffuse").add(v("reflectance", m.reflectance)), False
            # mitsuba 0.6 src/bsdfs/roughdiffuse.cpp: Oren-Nayar's sigma (radians) is alpha / sqrt(2).
            el = self.plugin("bsdf", "roughdiffuse").add(v("reflectance", m.reflectance))
            if isinstance(sigma, (int, float)):
                el.add(self.prop("float", "alpha", math.sqrt(2) * math.radians(sigma)))
            else:
                self.note("approximated", f"{what}: a textured Oren-Nayar sigma is written as 20 degrees")
                el.add(self.prop("float", "alpha", math.sqrt(2) * math.radians(20.0)))
            return el, False
        if isinstance(m, M.Dielectric):
            smooth = m.roughness.is_smooth
            kind = "thindielectric" if m.thin else ("dielectric" if smooth else "roughdielectric")
            el = self.plugin("bsdf", kind)
            el.add(self.ior("int_ior", m.eta, what), self.prop("float", "ext_ior", 1.0))
            if m.thin and not smooth:
                self.note("approximated", f"{what}: Mitsuba's thin dielectric is smooth; roughness dropped")
            if not m.thin and not smooth:
                self.roughness(el, m.roughness, what)
            if not _is_one(m.reflectance):
                el.add(v("specular_reflectance", m.reflectance))
            if not _is_one(m.transmittance):
                el.add(v("specular_transmittance", m.transmittance))
            return el, True
        if isinstance(m, M.Conductor):
            el = self.plugin("bsdf", "conductor" if m.roughness.is_smooth else "roughconductor")
            self.conductor_ior(el, m.eta, m.k, m.reflectance, what)
            if not m.roughness.is_smooth:
                self.roughness(el, m.roughness, what)
            return el, False
        if isinstance(m, M.CoatedDiffuse):
            if m.model in ("pbrt-v3-plastic", "pbrt-v3-uber"):
                el = self.pbrt_v3_plastic(m)
                if el is not None:
                    return el, False
            smooth = m.roughness.is_smooth
            el = self.plugin("bsdf", "plastic" if smooth else "roughplastic")
            # Mitsuba's diffuse albedo is not the source model's (passes/coated.py):
            # the reflectance that gives the source's albedo is written.
            from ...passes import coated
            diffuse, why = coated.written_diffuse(m, "mitsuba-plastic")
            if why:
                self.note("approximated", f"{what}: written as Mitsuba's {'plastic' if smooth else 'roughplastic'}; "
                          f"{why}", "note")
            el.add(v("diffuse_reflectance", diffuse), self.ior("int_ior", m.eta, what),
                   self.prop("float", "ext_ior", 1.0))
            if not _is_one(m.specular):
                el.add(v("specular_reflectance", m.specular))
            if not smooth:
                self.roughness(el, m.roughness, what, textures_ok=not self.v3, anisotropic_ok=False)
            for fld in ("albedo", "g"):
                if not _is_zero(getattr(m, fld)):
                    self.note("dropped", f"{what}: the coat's medium {fld} has no Mitsuba equivalent")
            return el, False
        if isinstance(m, M.CoatedConductor) and not self.v3:
            # 0.6 src/bsdfs/coating.cpp, roughcoating.cpp: a dielectric layer
            # (intIOR, extIOR, thickness, sigmaA) over a nested bsdf, by an
            # adding-equation approximation (pbrt-v4 simulates the layers).
            rough = not m.interface_roughness.is_smooth
            self.note("approximated", f"{what}: a coated conductor is written as Mitsuba 0.6 "
                      f"{'rough' if rough else ''}coating over a conductor (0.6 approximates the layer)")
            el = self.plugin("bsdf", "roughcoating" if rough else "coating")
            el.add(self.ior("int_ior", m.interface_eta, what), self.prop("float", "ext_ior", 1.0))
            if not isinstance(self.resolve(m.thickness), (int, float)):
                self.note("approximated", f"{what}: a textured coat thickness is written as 1")
            el.add(self.prop("float", "thickness", self.resolve(m.thickness)
                             if isinstance(self.resolve(m.thickness), (int, float)) else 1.0))
            if self.scene.source_format == "pbrt-v4" and isinstance(self.resolve(m.thickness), (int, float)):
                # pbrt-v4 attenuates each crossing by exp(-thickness/|cos|) (bxdfs.h
                # LayeredBxDF Tr); 0.6 by exp(-sigmaA thickness (1/|cos_i| + 1/|cos_o|)):
                # the same with sigmaA 1.
                el.add(self.value("sigma_a", 1.0))
            if rough:
                self.roughness(el, m.interface_roughness, what, textures_ok=True, anisotropic_ok=False)
            for fld in ("albedo", "g"):
                if not _is_zero(getattr(m, fld)):
                    self.note("dropped", f"{what}: the coat's medium {fld} has no Mitsuba equivalent")
            base = M.Conductor(name=m.name, eta=m.conductor_eta, k=m.conductor_k, reflectance=m.reflectance,
                               roughness=m.conductor_roughness)
            el.add(self.bsdf_core(base)[0])
            return el, False
        if isinstance(m, M.CoatedConductor):
            return self.coated_conductor_v3(m), False
        if isinstance(m, M.DiffuseTransmission):
            return self.diffuse_transmission(m), True
        if isinstance(m, M.Mix):
            a, b = m.materials
            # blendbsdf: weight 1 selects the second nested bsdf, as the canonical amount does.
            el = self.plugin("bsdf", "blendbsdf").add(v("weight", m.amount, float_only=True))
            el.add(El("ref", {"id": self.ref(a)}), El("ref", {"id": self.ref(b)}))
            return el, True
        if isinstance(m, M.TwoSided):
            el = self.plugin("bsdf", "twosided").add(El("ref", {"id": self.ref(m.front)}))
            if m.back is not None and m.back != m.front:
                el.add(El("ref", {"id": self.ref(m.back)}))
            return el, True
        if isinstance(m, M.Interface):
            return self.plugin("bsdf", "null"), True
        if isinstance(m, M.Principled):
            if self.v3:
                el = self.plugin("bsdf", "principled")
                for name, val, default in (("base_color", m.base_color, 0.5), ("metallic", m.metallic, 0.0),
                                           ("roughness", m.roughness, 0.5),
                                           ("spec_tint", m.specular_tint, 0.0), ("anisotropic", m.anisotropic, 0.0),
                                           ("sheen", m.sheen, 0.0), ("sheen_tint", m.sheen_tint, 0.0),
                                           ("clearcoat", m.clearcoat, 0.0), ("clearcoat_gloss", m.clearcoat_gloss, 0.0),
                                           ("spec_trans", m.spec_trans, 0.0)):
                    el.add(v(name, val, float_only=name != "base_color"))
                # mitsuba3 principled.cpp takes eta or specular, not both; eta is the model's.
                el.add(self.prop("float", "eta", m.eta if isinstance(m.eta, (int, float)) else 1.5))
                if not _is_zero(m.diff_trans) or not _is_zero(m.flatness) or m.thin:
                    self.note("approximated", f"{what}: principled thin/flatness/diff_trans are not written "
                              "(Mitsuba 3 has them only in principledthin)")
                if m.model == "gltf" and not (isinstance(m.metallic, (int, float)) and m.metallic >= 1):
                    # Mitsuba 3's principled is Burley's (src/bsdfs/principled.cpp);
                    # no Mitsuba 3 BSDF is glTF's Lambert + Fresnel-weighted GGX
                    # (roughplastic adds internal scattering and 1/eta^2: 0.3-0.97x).
                    # Measured against glTF's albedo: 1.03-1.10x, up to 1.24x at
                    # grazing views for roughness 0.9 (tests/test_principled_agreement.py).
                    self.note("approximated", f"{what}: glTF's metallic-roughness dielectric written as Burley's "
                              "principled (Fresnel-modified diffuse with retro-reflection): 3-10% brighter", "note")
                return el, not _is_zero(m.spec_trans)
            self.note("approximated", f"{what}: Mitsuba 0.6 has no principled BSDF; written as roughplastic")
            alpha = float(m.roughness) ** 2 if isinstance(m.roughness, (int, float)) else 0.25
            return self.bsdf_core(M.CoatedDiffuse(name=m.name, diffuse=m.base_color,
                                                  roughness=M.Roughness(alpha, alpha), model="mitsuba-plastic"))
        if isinstance(m, M.Hair):
            return self.hair(m)
        if isinstance(m, M.Measured) and self.v3:
            return self.plugin("bsdf", "measured").add(self.prop("string", "filename", self.asset(m.filename))), False
        if isinstance(m, M.Subsurface):
            self.note("approximated", f"{what}: subsurface scattering is written as a dielectric boundary only")
            eta = m.eta if isinstance(m.eta, (int, float)) else 1.33
            return self.bsdf_core(M.Dielectric(name=m.name, eta=eta, roughness=m.roughness))
        kind = m.type if isinstance(m, M.Unknown) else type(m).__name__
        src = m.source_format if isinstance(m, M.Unknown) else ""
        self.note("approximated", f"{what} ({src} '{kind}') has no {self.version} equivalent; written as diffuse")
        return self.plugin("bsdf", "diffuse").add(self.prop("float", "reflectance", 0.5)), False

    def coated_conductor_v3(self, m: M.CoatedConductor) -> El:
        """Mitsuba 3 has no coating plugin (mitsuba3 src/bsdfs/): the coated
        conductor becomes a conductor whose normal-incidence reflectance is
        the whole stack's (`coated_conductor_k`: same eta, k solved), with
        the conductor's roughness. Measured against the smooth layered stack
        (the adding equation pbrt-v4's LayeredBxDF sums, bxdfs.h) on a
        sphere under a white sky, gold, copper, silver, aluminium: within
        0.4-1% per pixel, where the bare conductor is 4-11% too bright and
        principled (metallic + clearcoat) 7-15% (tests/test_mitsuba_gaps.py).
        Lost: the coat's own highlight shape (its roughness) and a
        scattering medium in the layer."""
        from ...assets.spectra import coated_conductor_k, conductor_k_for_reflectance
        what = f"material '{m.name}'"
        if m.reflectance is not None:
            r = self.resolve(m.reflectance)
            eta, k = ((RGB(1, 1, 1), _rgb_of(conductor_k_for_reflectance(r))) if isinstance(r, (int, float, RGB))
                      else (None, None))
        else:
            eta, k = (self._metal_rgb(self.resolve(x), part, what)
                      for x, part in ((m.conductor_eta, "eta"), (m.conductor_k, "k")))
        coat = self.resolve(m.interface_eta)
        thickness = self.resolve(m.thickness)
        base = M.Conductor(name=m.name, roughness=m.conductor_roughness)
        if eta is None or k is None or not isinstance(coat, (int, float)) or not isinstance(thickness, (int, float)):
            self.note("approximated", f"{what}: Mitsuba 3 has no coating; a coated conductor with textured or "
                      "spectral parameters is written as its conductor without its coat")
            base.eta, base.k, base.reflectance = m.conductor_eta, m.conductor_k, m.reflectance
            return self.bsdf_core(base)[0]
        # pbrt-v4 attenuates each crossing of the layer by exp(-thickness/|cos|)
        # even without a medium (bxdfs.h LayeredBxDF Tr); other sources' thickness
        # (Mitsuba 0.6 coating) only scales an absorption the model does not hold.
        crossing = math.exp(-float(thickness)) if self.scene.source_format == "pbrt-v4" else 1.0
        base.eta, base.k = eta, coated_conductor_k(eta, k, float(coat), crossing)
        self.note("approximated", f"{what}: Mitsuba 3 has no coating; the coated conductor is written as a "
                  "conductor with the coated stack's normal-incidence reflectance (k "
                  f"{tuple(round(c, 4) for c in base.k.as_tuple())}); the coat's own highlight"
                  f"{' and its roughness' if not m.interface_roughness.is_smooth else ''} are lost")
        for fld in ("albedo", "g"):
            if not _is_zero(getattr(m, fld)):
                self.note("dropped", f"{what}: the coat's medium {fld} has no Mitsuba equivalent")
        return self.bsdf_core(base)[0]

    def _metal_rgb(self, value, part: str, what: str) -> RGB | None:
        """An eta or k as RGB (named metals through their RGB values); None for a texture."""
        if isinstance(value, NamedSpectrum):
            metal = value.name.split("-")[1] if value.name.startswith("metal-") else None
            data = METAL_RGB.get(metal) if metal else None
            return RGB(*data[0 if part == "eta" else 1]) if data else None
        if value is None:
            return _rgb_of(0.0 if part == "eta" else 1.0)
        return _rgb_of(value)

    def diffuse_transmission(self, m: M.DiffuseTransmission) -> El:
        """Lambertian reflection R plus Lambertian transmission T, both sides.

        Mitsuba 3 has no difftrans, but principledthin (mitsuba3
        src/bsdfs/principledthin.cpp) without spec_trans and with diff_trans
        2 is exactly Lambertian transmission of base_color, on both sides
        (its reflection lobe, Burley's diffuse, is off at diff_trans 2; used
        for reflection it renders 24% darker than pbrt's Lambertian with a
        light at grazing, measured). So: blendbsdf ((1 - weight) first +
        weight second, mitsuba3 src/bsdfs/blendbsdf.cpp) of a two-sided
        diffuse and that principledthin, both of colour R + T, weight
        T / (R + T): exact when the split is the same in every channel
        (blendbsdf's weight is a float). Mitsuba 0.6: the same blend with
        difftrans (0.6 src/bsdfs/blend.cpp, difftrans.cpp)."""
        what = f"material '{m.name}'"
        r = self.resolve(_mul_values(m.reflectance, m.scale))
        t = self.resolve(_mul_values(m.transmittance, m.scale))
        constant = isinstance(r, (int, float, RGB)) and isinstance(t, (int, float, RGB))
        if constant:
            rr, tt = _rgb_of(r), _rgb_of(t)
            total = RGB(rr.r + tt.r, rr.g + tt.g, rr.b + tt.b)
            sum_all = sum(total.as_tuple())
            split = sum(tt.as_tuple()) / sum_all if sum_all > 0 else 0.0
            per_channel = [b / a if a > 0 else split for a, b in zip(total.as_tuple(), tt.as_tuple())]
            if max(per_channel) - min(per_channel) > 1e-6:
                self.note("approximated", f"{what}: the reflected/transmitted split differs by channel "
                          f"({', '.join(fmt(x) for x in per_channel)}); Mitsuba takes one split: {fmt(split)}")
            if max(total.as_tuple()) > 1:
                self.note("approximated", f"{what}: reflectance + transmittance {total.as_tuple()} above 1 is "
                          "clamped to 1 (Mitsuba's colours are reflectances)")
                total = RGB(*(min(c, 1.0) for c in total.as_tuple()))
            colour = total if not total.r == total.g == total.b else total.r
        else:
            # A texture: one of the two is written as the colour, an even split.
            colour = t if isinstance(t, T.TextureRef) else r
            split = 0.5
            self.note("approximated", f"{what}: textured reflectance/transmittance: '{getattr(colour, 'name', '')}' "
                      "is written as the colour of both lobes with an even split")
        if self.v3:
            self.note("approximated", f"{what}: Mitsuba 3 has no diffuse transmission plugin; written as a blend of "
                      "diffuse and principledthin (its Lambertian transmission lobe only)", "note")
            transmit = self.plugin("bsdf", "principledthin").add(
                self.value("base_color", colour), self.prop("float", "diff_trans", 2.0))
        else:
            transmit = self.plugin("bsdf", "difftrans").add(self.value("transmittance", colour))
        reflect = self.plugin("bsdf", "twosided").add(self.plugin("bsdf", "diffuse").add(
            self.value("reflectance", colour)))
        if split >= 1.0:
            return transmit
        return self.plugin("bsdf", "blendbsdf").add(self.prop("float", "weight", split), reflect, transmit)

    def hair(self, m: M.Hair) -> tuple[El, bool]:
        """Mitsuba 3 hair (src/bsdfs/hair.cpp, pbrt's model; names in
        formats/mitsuba/bsdfs.py `hair`); it transmits (TT lobe), so it is
        never wrapped in twosided. Mitsuba 0.6 has no hair bsdf (its `hair`
        is a shape): a diffuse of the fibre's colour."""
        from ..hair import as_diffuse, constant_sigma_a
        what = f"material '{m.name}'"
        if not self.v3:
            d = as_diffuse(m)
            self.note("approximated", f"{what}: Mitsuba 0.6 has no hair bsdf; written as a diffuse of the "
                      f"fibre's colour {d.reflectance.as_tuple()}")
            return self.bsdf_core(d)
        el = self.plugin("bsdf", "hair")
        melanin = [self.resolve(x) for x in (m.eumelanin, m.pheomelanin)]
        if m.sigma_a is None and m.reflectance is None and all(isinstance(x, (int, float)) for x in melanin):
            el.add(self.prop("float", "eumelanin", melanin[0]), self.prop("float", "pheomelanin", melanin[1]))
        elif m.sigma_a is not None:  # a colour, spectrum or texture, per unit radius as pbrt's
            el.add(self.value("sigma_a", m.sigma_a))
        else:
            # pbrt turns a colour into sigma_a with the same fit (hair.cpp SigmaAFromReflectance)
            sa = constant_sigma_a(m)
            if sa is None:
                self.note("approximated", f"{what}: a textured hair colour or melanin is written as pbrt's "
                          "default absorption (eumelanin 1.3)")
                el.add(self.prop("float", "eumelanin", 1.3), self.prop("float", "pheomelanin", 0.0))
            else:
                el.add(self.value("sigma_a", sa))
        # hair.cpp: eta = int_ior / ext_ior; ext_ior defaults to air (1.000277)
        eta = self.resolve(m.eta)
        if not isinstance(eta, (int, float)):
            self.note("approximated", f"{what}: a textured hair eta is written as 1.55")
            eta = 1.55
        el.add(self.prop("float", "int_ior", eta), self.prop("float", "ext_ior", 1.0))
        for key, mi_name, default in (("beta_m", "longitudinal_roughness", 0.3),
                                      ("beta_n", "azimuthal_roughness", 0.3), ("alpha", "scale_tilt", 2.0)):
            x = self.resolve(getattr(m, key))
            if not isinstance(x, (int, float)):
                self.note("approximated", f"{what}: Mitsuba 3 takes a float {mi_name}; textured {key} written "
                          f"as {default}")
                x = default
            if key != "alpha" and not 0.0 <= x <= 1.0:
                self.note("approximated", f"{what}: {key} {x} clamped to [0, 1] (Mitsuba 3 rejects it)")
                x = min(max(x, 0.0), 1.0)
            el.add(self.prop("float", mi_name, x))
        return el, True

    def pbrt_v3_plastic(self, m: M.CoatedDiffuse) -> El | None:
        """pbrt-v3 plastic (and uber's plastic part) written exactly: Kd
        Lambert plus Ks times a Fresnel-weighted GGX lobe, uncoupled (pbrt-v3
        src/materials/plastic.cpp, uber.cpp), as a blendbsdf of a diffuse and
        a k-0 conductor whose Fresnel is pbrt's (passes/coated.py
        pbrt_v3_blend). Mitsuba's own plastic couples the lobes (about 0.45x
        the diffuse for eta 1.5) and has no total internal reflection.
        Measured against rs_pbrt (tests/test_pbrt_v3_plastic.py): within
        1-2x the noise where roughplastic is 11-108x off. None when a part
        cannot be written (a textured Kd or Ks that is not an image file,
        which Mitsuba 3 cannot scale; a textured uber eta): the caller then
        writes a roughplastic of the same diffuse albedo."""
        from ...passes import coated
        what = f"material '{m.name}'"
        kd, ks = self.resolve(m.diffuse), self.resolve(m.specular)
        kd_max, ks_max = self._peak(kd), self._peak(ks)
        if kd_max is None or ks_max is None:
            return None
        if ks_max <= 0:
            return self.plugin("bsdf", "diffuse").add(self.value("reflectance", kd))
        blend = coated.pbrt_v3_blend(m, max(kd_max, 1e-9), ks_max)
        if blend is None:
            return None
        unbounded: list[bool] = []
        spec_r = self._scaled_reflectance("specular_reflectance", ks, 1.0 if kd_max <= 0 else blend.specular_scale,
                                          f"{m.name}-Ks", unbounded)
        diffuse_r = self._scaled_reflectance("reflectance", kd, blend.diffuse_scale, f"{m.name}-Kd", unbounded)
        if spec_r is None or diffuse_r is None:
            return None
        spec = self.plugin("bsdf", "roughconductor")
        spec.add(self.prop("float", "eta", blend.fresnel_eta), self.prop("float", "k", 0.0))
        self.roughness(spec, coated.pbrt_v3_alpha(m.roughness), what)
        spec.add(spec_r)
        diffuse = self.plugin("bsdf", "diffuse").add(diffuse_r)
        if unbounded and not self.v3:
            # 0.6 librender/bsdf.cpp ensureEnergyConservation scales a
            # reflectance above 1 down; the blend's sum is pbrt's Kd + Ks lobe.
            for el in (diffuse, spec):
                el.add(self.prop("boolean", "ensure_energy_conservation", False))
        if kd_max <= 0:
            return spec
        # Not pbrt's: Mitsuba's shadowing is G1(wi) G1(wo) (mitsuba3
        # include/mitsuba/render/microfacet.h G), pbrt-v3's the height-correlated
        # 1 / (1 + L(wo) + L(wi)): a rough coat's rim 2-4% darker (measured).
        self.note("approximated", f"{what}: {m.model} written as a blend of diffuse and "
                  f"rough conductor (weight {fmt(blend.weight)}, k 0, eta "
                  f"{fmt(blend.fresnel_eta)}: pbrt-v3's Fresnel), its uncoupled sum (Mitsuba's uncorrelated "
                  "shadowing)", "note")
        return self.plugin("bsdf", "blendbsdf").add(self.prop("float", "weight", blend.weight), diffuse, spec)

    def _peak(self, value) -> float | None:
        """The largest channel of a resolved Kd/Ks (for a texture this writer
        can scale: 1, times a constant scale); None when it cannot be scaled."""
        if isinstance(value, (int, float, RGB)):
            return max(_rgb_of(value).as_tuple())
        if isinstance(value, T.TextureRef) and not self.v3:
            return 1.0  # 0.6 scale.cpp scales any texture
        if isinstance(value, T.TextureRef) and (image := self._scaled_image(value)) is not None:
            return max(_rgb_of(image[1]).as_tuple())
        return None

    def _scaled_image(self, ref: T.TextureRef):
        """(image texture ref, constant factor) of an image or a bakeable
        constant times an image (Mitsuba 3); None otherwise."""
        t = self.scene.textures.get(ref.name)
        if isinstance(t, T.ImageTexture):
            return ref, 1.0
        if isinstance(t, T.ScaleTexture) and self._bakeable(t):
            return self.resolve(t.tex), t.scale
        return None

    def _scaled_reflectance(self, name: str, value, factor: float, hint: str, unbounded: list) -> El | None:
        """`value` (a resolved constant or image texture) times `factor` as
        the property `name`, nested. Mitsuba 3 takes a float as an unbounded
        uniform spectrum but rejects an <rgb> reflectance above 1
        (mitsuba3 src/spectra/srgb.cpp): such a colour goes through an srgb
        spectrum with `unbounded`. An image is baked scaled (Mitsuba 3 has
        no scale texture) or wrapped in 0.6's scale texture. Appends to
        `unbounded` when a value can exceed 1."""
        if isinstance(value, (int, float, RGB)):
            v = _mul(value, factor)
            peak = max(_rgb_of(v).as_tuple())
            if peak > 1 + 1e-6:
                unbounded.append(True)
            elif isinstance(v, RGB):  # the peak channel is 1 up to rounding
                v = RGB(*(min(c, 1.0) for c in v.as_tuple()))
            else:
                v = min(v, 1.0)
            if isinstance(v, RGB) and v.r == v.g == v.b:
                v = v.r  # a float is an unbounded uniform spectrum (mitsuba3 core/properties.cpp)
            if peak <= 1 + 1e-6 or isinstance(v, (int, float)) or not self.v3:
                return self.value(name, v)
            return El("spectrum", {"type": "srgb", "name": self.name(name)},
                      [El("rgb", {"name": "color", "value": fmt_list(v.as_tuple(), ", ")}),
                       self.prop("boolean", "unbounded", True)])
        unbounded.append(True)
        if self.v3:
            image, own = self._scaled_image(value) or (value, 1.0)
            scaled = T.ScaleTexture(hint, "spectrum", tex=image, scale=_mul(own, factor))
            if not self._bakeable(scaled):
                return None
            el = self.baked_scale(scaled)
            el.attrs = {"type": el.attrs["type"], "name": self.name(name)}
            return el
        el = self.plugin("texture", "scale").add(self.prop("float", "scale", factor),
                                                 El("ref", {"id": self.uid("texture", value.name)}))
        el.attrs["name"] = self.name(name)
        return el

    def ior(self, name: str, eta, what: str) -> El:
        eta = self.resolve(eta)
        if isinstance(eta, NamedSpectrum) and eta.name in GLASS_PRESETS:
            return self.prop("string", name, GLASS_PRESETS[eta.name])
        if isinstance(eta, (int, float)):
            return self.prop("float", name, eta)
        if isinstance(eta, NamedSpectrum) and eta.name in GLASS_ETA:
            e = GLASS_ETA[eta.name]
        elif isinstance(eta, SampledSpectrum):
            e = float(np.interp(550.0, eta.wavelengths, eta.values))
        elif isinstance(eta, RGB):
            e = eta.g
        else:
            e = 1.5
        self.note("approximated", f"{what}: Mitsuba takes a single index of refraction; {fmt(e)} written "
                  "(no dispersion)")
        return self.prop("float", name, e)

    def conductor_ior(self, el: El, eta, k, reflectance, what: str) -> None:
        if reflectance is not None:
            r = self.resolve(reflectance)
            if isinstance(r, (int, float, RGB)) and self.scene.source_format != "pbrt-v4":
                # A reflectance without Fresnel falloff (pbrt-v3 mirror: FresnelNoOp
                # times Kr; Mitsuba conductor 'none' times specular_reflectance).
                el.add(self.prop("string", "material", "none"))
                if not _is_one(r):
                    el.add(self.value("specular_reflectance", r))
                return
            if isinstance(r, (int, float, RGB)):
                # pbrt-v4 conductor "reflectance": eta = 1, k = 2 sqrt(r) / sqrt(1 - r)
                # (src/pbrt/materials.h ConductorMaterial), written as that IOR.
                self.note("approximated", f"{what}: pbrt-v4's reflectance is written as the complex IOR that has it "
                          "at normal incidence (eta 1, k = 2 sqrt(r) / sqrt(1 - r))", "note")
                from ...assets.spectra import conductor_k_for_reflectance
                el.add(self.value("eta", 1.0 if isinstance(r, (int, float)) else RGB(1, 1, 1)),
                       self.value("k", conductor_k_for_reflectance(r)))
                return
            self.note("approximated", f"{what}: a textured reflectance is written as a mirror tinted by it")
            el.add(self.prop("string", "material", "none"), self.value("specular_reflectance", r))
            return
        eta, k = self.resolve(eta), self.resolve(k)
        if eta is None and k is None:
            # No IOR at all: Mitsuba 3's own default (a perfect mirror).
            el.add(self.prop("string", "material", "none"))
            return
        if (isinstance(eta, NamedSpectrum) and isinstance(k, NamedSpectrum)
                and eta.name in METAL_PRESETS and k.name == eta.name[:-3] + "k"):
            el.add(self.prop("string", "material", METAL_PRESETS[eta.name]))
            return
        for part, val in (("eta", eta), ("k", k)):
            if isinstance(val, NamedSpectrum):
                metal = val.name.split("-")[1] if val.name.startswith("metal-") else None
                rgb = METAL_RGB.get(metal) if metal else None
                if rgb is None:
                    self.note("approximated", f"{what}: named spectrum '{val.name}' unknown to Mitsuba; 1 written")
                    val = 1.0
                else:
                    val = RGB(*rgb[0 if part == "eta" else 1])
                    self.note("approximated", f"{what}: '{metal}' has no Mitsuba preset; {part} written as RGB "
                              f"{val.as_tuple()}")
            elif val is None:
                val = 0.0 if part == "eta" else 1.0
            # Mitsuba 3 reads eta/k as unbounded textures (roughconductor.cpp
            # get_unbounded_texture), so RGB above 1 is kept as it is.
            el.add(self.value(part, val))

    def uid(self, kind: str, name: str) -> str:
        """The Mitsuba id of the model's `kind` named `name`."""
        return self.ids.get((kind, name), name)

    def ref(self, material: str) -> str:
        if material not in self.scene.materials:
            self.note("undefined-reference", f"material '{material}' is not defined")
        return material

    # ------------------------------------------------------------ textures

    def texture(self, t: T.Texture) -> El | None:
        what = f"texture '{t.name}'"
        if isinstance(t, T.ImageTexture):
            el = self.plugin("texture", "bitmap", self.uid("texture", t.name))
            # file type and encoding made exact for this target (passes/textures.py)
            from ...passes.textures import image_texture_for_target
            t = image_texture_for_target(t, self.version, self.out, self.diags, self.scene.base_dir, self.asset_files)
            el.add(self.prop("string", "filename", t.filename))
            ext = os.path.splitext(t.filename)[1].lower()
            eight_bit = ext in (".png", ".jpg", ".jpeg", ".tga", ".bmp")
            if t.encoding == "linear" and eight_bit:
                if self.v3:
                    el.add(self.prop("boolean", "raw", True))
                else:
                    el.add(self.prop("float", "gamma", 1.0))
            elif t.encoding == "srgb" and not eight_bit:
                self.note("approximated", f"{what}: Mitsuba reads float images as linear; the sRGB encoding is ignored")
            elif t.encoding.startswith("gamma"):
                g = float(t.encoding.split()[1])
                if self.v3:
                    self.note("approximated", f"{what}: Mitsuba 3 decodes 8-bit images with sRGB, not gamma {fmt(g)}")
                else:
                    el.add(self.prop("float", "gamma", g))
            filt = {"point": "nearest"}.get(t.filter, "bilinear")
            if not self.v3:
                filt = {"point": "nearest", "bilinear": "trilinear", "trilinear": "trilinear"}.get(t.filter, "ewa")
            if filt != ("bilinear" if self.v3 else "ewa"):
                el.add(self.prop("string", "filter_type", filt))
            wrap = {"repeat": "repeat", "clamp": "clamp", "black": "zero" if not self.v3 else "clamp"}.get(t.wrap, "repeat")
            if t.wrap == "black" and self.v3:
                self.note("approximated", f"{what}: Mitsuba 3 has no black wrap mode; clamp written")
            if wrap != "repeat":
                el.add(self.prop("string", "wrap_mode", wrap))
            if not self.v3 and t.max_anisotropy != 20.0:
                el.add(self.prop("float", "max_anisotropy", t.max_anisotropy))  # 0.6 bitmap.cpp, default 20
            if t.scale != 1.0 or t.invert:
                self.note("approximated", f"{what}: Mitsuba bitmaps have no scale or invert; dropped")
            self.uv_transform(el, t.mapping, what, checker=False)
            return el
        if isinstance(t, T.CheckerboardTexture):
            el = self.plugin("texture", "checkerboard", self.uid("texture", t.name))
            el.add(self.value("color0", t.tex1), self.value("color1", t.tex2))
            if t.dimension != 2:
                self.note("approximated", f"{what}: a 3D checkerboard is written as Mitsuba's 2D one")
            self.uv_transform(el, t.mapping, what, checker=True)
            return el
        if isinstance(t, T.ScaleTexture) and self.v3 and self._bakeable(t):
            return self.baked_scale(t)
        if isinstance(t, T.ProceduralTexture):
            return self.baked_procedural(t)
        if isinstance(t, T.ScaleTexture) and not self.v3:
            # mitsuba 0.6 src/textures/scale.cpp: a nested texture and a float `scale`.
            inner = self.resolve(t.tex)
            sc = self.resolve(t.scale)
            if not isinstance(sc, (int, float)):
                self.note("approximated", f"{what}: Mitsuba 0.6 scale takes a float; 1 written")
                sc = 1.0
            el = self.plugin("texture", "scale", self.uid("texture", t.name)).add(self.prop("float", "scale", sc))
            if isinstance(inner, T.TextureRef):
                el.add(El("ref", {"id": self.uid("texture", inner.name)}))
            else:
                el.add(self.value("value", inner))
            return el
        return None  # constants, mixes, procedurals: resolved at the place of use

    def baked_procedural(self, t: T.ProceduralTexture) -> El | None:
        """dots, bilerp, uv with constant parameters baked into an EXR over the
        uv square (passes/procedural.py); exact up to the bake's resolution."""
        from ...assets.images import write_image
        from ...passes.procedural import bake_planar
        img = bake_planar(t, 256)
        if img is None:
            return None  # resolved at the place of use (resolve())
        rel = self.out.unique(f"textures/{t.name}-baked.exr")
        write_image(self.out.path(rel), img)
        self.note("approximated", f"texture '{t.name}': {t.source_format} procedural '{t.type}' baked into {rel} "
                  "(256x256 over the uv square)", "note")
        self.asset_files[rel] = rel  # written inside the output folder already (as baked_scale)
        self.asset_files[("image-texture", rel, "linear")] = (rel, "linear")
        return self.texture(T.ImageTexture(t.name, t.kind, filename=rel, encoding="linear", filter="bilinear"))

    def _bakeable(self, t: T.ScaleTexture) -> bool:
        """A constant times an image: Mitsuba 3 has no scale texture, but the
        product can be written as a new image."""
        inner = self.resolve(t.tex)
        return (isinstance(t.scale, (int, float, RGB)) and isinstance(inner, T.TextureRef)
                and isinstance(self.scene.textures.get(inner.name), T.ImageTexture))

    def baked_scale(self, t: T.ScaleTexture) -> El:
        from ...assets.images import read_image, write_image
        from ...scene.spectra import srgb_to_linear
        img_tex = self.scene.textures[self.resolve(t.tex).name]
        src = img_tex.filename if os.path.isabs(img_tex.filename) else os.path.join(self.scene.base_dir,
                                                                                    img_tex.filename)
        if not os.path.exists(src):
            self.note("missing-file", f"texture '{t.name}': '{img_tex.filename}' does not exist; not baked")
            return self.texture(img_tex)
        img = read_image(src).astype(np.float64)
        eight_bit = os.path.splitext(src)[1].lower() in (".png", ".jpg", ".jpeg", ".tga", ".bmp")
        if img_tex.encoding == "srgb" and eight_bit:
            img = np.vectorize(srgb_to_linear)(img)
        elif img_tex.encoding.startswith("gamma") and eight_bit:
            img = img ** float(img_tex.encoding.split()[1])
        factor = np.asarray(_rgb_of(t.scale).as_tuple()) * img_tex.scale
        rel = self.out.unique(f"textures/{os.path.splitext(os.path.basename(src))[0]}-{t.name}.exr")
        write_image(self.out.path(rel), (img * factor).astype(np.float32))
        self.note("asset", f"texture '{t.name}' ({img_tex.name} times {fmt_list(factor)}) baked into {rel}: "
                  "Mitsuba 3 has no scale texture", "note")
        baked = T.ImageTexture(t.name, t.kind, filename=rel, encoding="linear", mapping=img_tex.mapping,
                               filter=img_tex.filter, wrap=img_tex.wrap)
        self.asset_files[rel] = rel
        # already written inside the output folder: image_texture_for_target
        # (passes/textures.py) must not look for it next to the input
        self.asset_files[("image-texture", rel, "linear")] = (rel, "linear")
        return self.texture(baked)

    def uv_transform(self, el: El, m: T.UVMapping, what: str, checker: bool) -> None:
        """The canonical uv' = (su u + du, sv v + dv) (v up) for Mitsuba, whose
        lookup is at to_uv(u, w) with w = 1 - v (v = 0 at the top row).
        Solved: t = (su u + du, 1 - sv - dv + sv w). A checkerboard has 2x2
        checks per unit square in Mitsuba (mitsuba3 src/textures/checkerboard.cpp;
        0.6 src/textures/checkerboard.cpp likewise) and one check per unit in
        pbrt, so t = (u'/2, 1/2 - v'/2) for it (the pattern is the same under
        t -> 1/2 - t)."""
        if m.kind != "uv":
            self.note("approximated", f"{what}: '{m.kind}' texture mapping written as uv")
        if checker:
            # t = (u'/2, 1/2 - v'/2) up to the pattern's symmetry, with positive
            # scales: the inverse of the reader's mapping (read.py uv_mapping).
            su, du, sv, dv = m.su / 2, m.du / 2, m.sv / 2, (1.0 - m.sv - m.dv) / 2
        else:
            su, du, sv, dv = m.su, m.du, m.sv, 1.0 - m.sv - m.dv
        if (su, du, sv, dv) == (1.0, 0.0, 1.0, 0.0):
            return
        if self.v3:
            # Scale then translate (uv' = S uv + d); a 9-value <matrix> is not
            # read as a 2D affine map by every consumer.
            el.add(El("transform", {"name": "to_uv"}, [
                El("scale", {"x": fmt(su), "y": fmt(sv)}), El("translate", {"x": fmt(du), "y": fmt(dv)})]))
        else:
            el.add(self.prop("float", "uscale", su), self.prop("float", "vscale", sv),
                   self.prop("float", "uoffset", du), self.prop("float", "voffset", dv))

    # -------------------------------------------------------------- assets

    def asset(self, filename: str) -> str:
        return copy_asset(self.out, self.scene.base_dir, filename, self.asset_files, self.note)

    def mesh_file(self, mesh: S.MeshData, turned=None, negate_normals: bool = False) -> str:
        """The PLY of `mesh` in the output (written once per variant), with the
        winding of the `turned` triangles (a bool per triangle, or None)
        turned and its normals negated when asked."""
        import hashlib
        key = (id(mesh), negate_normals, None if turned is None else hashlib.sha1(turned.tobytes()).hexdigest())
        self.meshes_seen.setdefault(id(mesh), mesh)  # alive while keyed by id: ids are reused
        if key in self.mesh_files:
            return self.mesh_files[key]
        if mesh.source_file and mesh.source_format in ("ply", "mitsuba-ply") and not mesh.loaded \
                and turned is None and not negate_normals and self._ply_copy_ok(mesh):
            rel = self.asset(mesh.source_file)
        else:
            from ...assets.ply import write_ply
            mesh.load()
            indices = mesh.indices
            if turned is not None:
                indices = np.where(turned[:, None], indices[:, ::-1], indices)
            normals = -mesh.normals if negate_normals and mesh.normals is not None else mesh.normals
            stem = os.path.splitext(os.path.basename(mesh.source_file))[0] if mesh.source_file else None
            self.mesh_count += 1
            rel = self.out.unique(f"meshes/{stem}.ply" if stem else f"meshes/mesh-{self.mesh_count:04d}.ply")
            # Mitsuba PLY: v = 0 is the top row (flipped block by block, no copy)
            write_ply(self.out.path(rel), mesh.positions, indices, normals=normals, uvs=mesh.uvs,
                      flip_v=mesh.uvs is not None)
            if mesh.tangents is not None:
                self.note("dropped", "mesh tangents are not written (Mitsuba computes its own)", "note")
        self.mesh_files[key] = rel
        return rel

    def _ply_copy_ok(self, mesh: S.MeshData) -> bool:
        """A source PLY can be copied when its uv convention is Mitsuba's
        (read by the Mitsuba reader without flip_tex_coords: "mitsuba-ply")
        or it has no uv at all."""
        if mesh.source_format == "mitsuba-ply":
            return True
        from ...assets.ply import read_ply_header
        src = mesh.source_file if os.path.isabs(mesh.source_file) else os.path.join(self.scene.base_dir, mesh.source_file)
        try:
            header = read_ply_header(src)
        except Exception:
            return False
        names = {p for el in header.get("elements", []) if el.get("name") == "vertex"
                 for p in (q.get("name") for q in el.get("properties", []))}
        return not names & {"u", "v", "s", "t", "texture_u", "texture_v", "texture_s", "texture_t"} and bool(names)

    # -------------------------------------------------------------- shapes

    def exact_primitive(self, s: S.TriangleMesh) -> S.Shape:
        """A mesh that is exactly a quad or a box as Mitsuba's rectangle or
        cube (what pbrt files hold for them, and what the pbrt writers make
        of Mitsuba's), else the mesh. Its uvs must be the primitive's only
        when something reads them."""
        mesh = s.mesh
        if self.from_mitsuba and mesh.source_file:
            return s  # a Mitsuba mesh file stays one: its author chose it over a primitive
        found, kind = None, None
        if mesh.indices is not None and len(mesh.indices) == 2:
            found, kind = exact_rectangle(mesh, ignore_uvs=not self.reads_uv(s)), S.Rectangle
        elif mesh.indices is not None and len(mesh.indices) == 12:
            found, kind = exact_box(mesh, ignore_uvs=not self.reads_uv(s)), S.Cube
        if found is None:
            return s
        what = f"shape '{s.name}'" if s.name else "a mesh"
        self.note("approximated", f"{what}: an exact {'quad' if kind is S.Rectangle else 'box'} is written as "
                  f"Mitsuba's {kind.__name__.lower()} (the same surface, its corners folded into to_world)", "note")
        return _as_primitive(s, kind, *found)

    def turned_triangles(self, s: S.Shape, m: np.ndarray) -> tuple[np.ndarray | None, bool]:
        """The triangles whose winding must turn in the file so that Mitsuba's
        face normal (the world-space cross product, mesh.cpp, which also picks
        the medium: interaction.h target_medium) is the canonical one: for a
        mesh without normals, pbrt's, turned by a handedness-swapping
        transform and by reverse_orientation (pbrt-v4 shapes.h Triangle);
        with normals, the side they face (pbrt turns the face normal toward
        the interpolated normal), triangle by triangle, which matters to
        Mitsuba 3 only for media. Returns the turned triangles (a bool per
        triangle, or None: none) and whether the media swap sides instead:
        when every triangle faces away (a mirrored mesh, or the part the
        reader split off: read.py split_by_winding), the file is written as
        it is, with interior and exterior exchanged.

        A turned triangle with vertex normals shades as before in Mitsuba 3
        (mitsuba3 v3.9.1 src/render/mesh.cpp compute_surface_interaction: the
        shading frame is the interpolated vertex normal, and with uvs dp_du
        and dp_dv solve the same system in either corner order; without uvs
        dp_du is an edge, p1 - p0, so only the tangent of an anisotropic
        bsdf's frame changes), and it emits as before: its area emitter
        takes the side of the shading normal (src/emitters/area.cpp eval:
        cos_theta(si.wi) in the shading frame; sample_direction and
        pdf_direction: ds.n, the interpolated vertex normal of mesh.cpp
        sample_position), which is pbrt's side too. Mitsuba 0.6 turns the
        geometric normal toward the interpolated one itself (0.6
        include/mitsuba/render/skdtree.h fillIntersectionRecord, "Ensure that
        the geometric & shading normals face the same direction"), as pbrt
        does: there nothing turns."""
        mesh = s.mesh
        if mesh.normals is None:
            return (np.ones(len(mesh.indices), bool) if s.reverse_orientation ^ (_det3(m) < 0) else None), False
        if s.media is None or not self.v3:
            return None, False
        from ...assets.normals import winding_sides
        normals = -mesh.normals if s.reverse_orientation else mesh.normals
        away, mixed = winding_sides(mesh.positions, mesh.indices, normals, m)
        if mixed.any():
            what = f"shape '{s.name}'" if s.name else "a mesh"
            self.note("approximated", f"{what}: {int(mixed.sum())} of {len(mixed)} triangles have vertex normals "
                      "on both sides of the face, so pbrt's medium side changes inside them; Mitsuba takes one "
                      "side per triangle: the side of the normals' sum is used")
        if away.all():
            return None, True
        return (away if away.any() else None), False

    def reads_uv(self, s: S.Shape) -> bool:
        """Whether the shape's look depends on its uvs: a texture in its
        material (through mixes and wrappers), its alpha or its emission."""
        if isinstance(s.alpha, T.TextureRef) or (s.emission is not None and s.emission.filename):
            return True
        todo, seen = [s.material], set()
        while todo:
            name = todo.pop()
            m = self.scene.materials.get(name) if name is not None else None
            if m is None or name in seen:
                continue
            seen.add(name)
            if isinstance(m, M.Unknown) or m.normal_map or _holds_texture(m):
                return True
            if isinstance(m, M.Mix):
                todo.extend(m.materials)
            elif isinstance(m, M.TwoSided):
                todo.extend([m.front, m.back])
        return False

    def shape(self, s: S.Shape, in_group: bool) -> El | None:
        what = f"shape '{s.name}'" if s.name else f"a {type(s).__name__}"
        if isinstance(s, S.TriangleMesh):
            s = self.exact_primitive(s)
        if isinstance(s, S.Cube) and s.reverse_orientation:
            # An inside-out cube needs flip_normals, which Mitsuba 3.9 cannot
            # merge with an unflipped mesh of the same bsdf (mesh.cpp
            # Mesh::merge checks has_flipped_normals, merge.cpp's key does
            # not): it is written as a mesh, its winding turned in the file.
            from ..pbrt.write import primitive_mesh
            s = dataclasses.replace(S.TriangleMesh(mesh=primitive_mesh(s)), **{
                f.name: getattr(s, f.name) for f in dataclasses.fields(S.Shape)})
            self.note("approximated", f"{what}: an inside-out cube is written as a mesh (its uv layout is "
                      "not Mitsuba's cube's)", "note")
        m = self.mid_shutter(s)
        flip = s.reverse_orientation
        swap_media = False
        if isinstance(s, S.SubdivisionSurface):
            # Mitsuba has no subdivision surfaces; the writer does not subdivide yet.
            self.note("approximated", f"{what}: a Loop subdivision surface ({s.levels} levels) is written as its "
                      "control mesh, not subdivided (smooth-shaded: Mitsuba's own vertex normals)")
        if isinstance(s, (S.TriangleMesh, S.SubdivisionSurface)):
            # No flip_normals on a mesh: Mitsuba 3.9 merges the meshes of one
            # bsdf (parser.cpp transform_merge_meshes, on by default) and
            # Mesh::merge() fails when their flip_normals differ ("the two
            # meshes are incompatible", measured on bitterli/cornell-box).
            # The file's winding and normals are turned instead
            # (turned_triangles), and reverse_orientation negates given vertex
            # normals, as pbrt-v4 does (mesh.cpp) and flip_normals does.
            turned, swap_media = self.turned_triangles(s, m)
            negate = flip and s.mesh.normals is not None
            el = self.plugin("shape", "ply").add(
                self.prop("string", "filename", self.mesh_file(s.mesh, turned=turned, negate_normals=negate)))
            flip = False
            if isinstance(s, S.TriangleMesh) and s.mesh.normals is None:
                # A mesh without normals is flat (canonical, pbrt); Mitsuba
                # would compute smooth ones (mesh.cpp recompute_vertex_normals).
                el.add(self.prop("boolean", "face_normals", True))
            el.add(self.transform("to_world", m))
        elif isinstance(s, S.Sphere):
            el = self.plugin("shape", "sphere").add(self.prop("float", "radius", s.radius))
            if s.z_min is not None or s.z_max is not None or s.phi_max != 360.0:
                self.note("approximated", f"{what}: a partial sphere (zmin/zmax/phimax) is written whole")
            el.add(self.transform("to_world", m))
        elif isinstance(s, S.Disk):
            if s.inner_radius or s.phi_max != 360.0:
                self.note("approximated", f"{what}: Mitsuba disks are full; inner radius and phimax dropped")
            local = np.diag([s.radius, s.radius, 1.0, 1.0])
            local[2, 3] = s.height
            if s.radius != 1.0 or s.height:
                self.note("approximated", f"{what}: the disk's radius and height are folded into to_world "
                          "(Mitsuba's disk has radius 1 at z = 0)", "note")
            el = self.plugin("shape", "disk").add(self.transform("to_world", m @ local))
        elif isinstance(s, S.Cylinder):
            self.note("approximated", f"{what}: written as Mitsuba's cylinder from p0 to p1", "note")
            if s.phi_max != 360.0:
                self.note("approximated", f"{what}: Mitsuba cylinders are full; phimax dropped")
            el = self.plugin("shape", "cylinder").add(
                El("point", {"name": "p0", "x": "0", "y": "0", "z": fmt(s.z_min)}),
                El("point", {"name": "p1", "x": "0", "y": "0", "z": fmt(s.z_max)}),
                self.prop("float", "radius", s.radius), self.transform("to_world", m))
        elif isinstance(s, S.Rectangle):
            # The canonical rectangle's uv is Mitsuba's (scene/shapes.py). A
            # reversed one is mirrored in z instead of flip_normals (see the
            # mesh case): same points and uv, vertex normals -z.
            if flip:
                m = m @ np.diag([1.0, 1.0, -1.0, 1.0])
                flip = False
            # Mitsuba 3's rectangle and cube are meshes whose vertex normals
            # are to_world applied to a Normal3f (rectangle.cpp, cube.cpp):
            # they emit on the canonical side, but under a mirroring to_world
            # their winding, which picks the medium (si.n), faces the other
            # way. Mitsuba 0.6's rectangle is analytic, its geometric normal
            # to_world applied to a Normal (0.6 src/shapes/rectangle.cpp): no
            # swap; its cube is a TriMesh, like Mitsuba 3's.
            swap_media = self.v3 and _det3(m) < 0
            el = self.plugin("shape", "rectangle").add(self.transform("to_world", m))
        elif isinstance(s, S.Cube):
            swap_media = _det3(m) < 0
            el = self.plugin("shape", "cube").add(self.transform("to_world", m))
        elif isinstance(s, S.Curves):
            el = self.curves(s, m, what)
        else:
            kind = s.type if isinstance(s, S.UnknownShape) else type(s).__name__
            self.note("dropped", f"{what}: '{kind}' has no {self.version} shape; not written")
            return None
        # Under a mirroring to_world, Mitsuba 3's rectangle, disk and cube keep
        # their emitting side, as pbrt (canonical) does: their normal is
        # to_world applied to a Normal3f (mitsuba3 src/shapes/rectangle.cpp,
        # disk.cpp). Its sphere turns inside out, like a mesh. Measured with
        # renders: tests/test_mitsuba_write.py test_mirrored_shape_keeps_its_emitting_side.
        if isinstance(s, S.Sphere) and _det3(m) < 0:
            flip = not flip
        if s.name and s.name not in self.shape_ids:
            self.shape_ids.add(s.name)
            el.attrs["id"] = s.name
        if flip:
            el.add(self.prop("boolean", "flip_normals", True))
        if s.transform_end is not None and not np.array_equal(s.transform_end, s.transform):
            self.note("approximated", f"{what}: motion blur is not written (Mitsuba 3 has no moving shapes); "
                      "the shape is written at its mid-shutter transform")
        material = s.material
        if material is not None:
            bsdf_ref = El("ref", {"id": self.ref(material)})
            if s.alpha is not None:
                alpha = self.resolve(s.alpha)
                bsdf_ref = self.plugin("bsdf", "mask").add(self.value("opacity", alpha), bsdf_ref)
            el.add(bsdf_ref)
        elif not self.from_mitsuba:
            # pbrt's default material is a two-sided diffuse 0.5.
            el.add(self.plugin("bsdf", "twosided").add(self.plugin("bsdf", "diffuse")))
        if s.emission is not None:
            if in_group:
                self.note("dropped", f"{what}: Mitsuba does not allow emitters in shape groups; emission dropped")
            else:
                el.add(self.area_emitter(s))
        if s.media is not None:
            inside, outside = (s.media.outside, s.media.inside) if swap_media else (s.media.inside, s.media.outside)
            if inside:
                el.add(El("ref", {"name": "interior", "id": self.uid("medium", inside)}))
            if outside:
                el.add(El("ref", {"name": "exterior", "id": self.uid("medium", outside)}))
        return el

    def mid_shutter(self, s: S.Shape | S.Instance) -> np.ndarray:
        """The shape's (or instance's) object-to-world at the middle of the shutter.

        Mitsuba 3.9 shapes have one static `to_world` (mitsuba3
        src/render/shape.cpp reads it as a plain transform; only sensors
        take shutter times, and their rays get a time no shape uses). The
        time average of a motion is closer to pbrt's blurred image than its
        start (measured: tests/test_render_gaps.py)."""
        m = np.asarray(s.transform, dtype=np.float64)
        if s.transform_end is None or np.array_equal(s.transform_end, s.transform):
            return m
        from ...passes.motion import interpolate_transform, mid_shutter_fraction
        c = self.scene.options.camera
        f = mid_shutter_fraction((c.shutter_open, c.shutter_close), self.scene.options.transform_times)
        return interpolate_transform(m, np.asarray(s.transform_end, dtype=np.float64), f)

    def curves(self, s: S.Curves, m: np.ndarray, what: str) -> El:
        """Mitsuba 3: `bsplinecurve`, uniform cubic b-splines with a radius per
        control point, and radii that to_world does not scale (mitsuba3
        src/shapes/bsplinecurve.cpp). Mitsuba 0.6: `hair`, straight segments
        with one world-space radius (mitsuba src/shapes/hair.cpp). Both are
        tubes: pbrt's flat and ribbon curves become cylinders."""
        from ...assets import curves as curves_io
        offsets = curves_io.offsets_of(s.points, s.curve_offsets)
        widths = curves_io.point_widths(s)
        scales = np.linalg.svd(np.asarray(m, np.float64)[:3, :3], compute_uv=False)
        scale = float(np.cbrt(np.prod(scales)))  # the radius of a unit tube after to_world, for a uniform scale
        if not np.allclose(scales, scales[0], rtol=1e-6):
            self.note("approximated", f"{what}: a non-uniform scale of curves; radii scaled by its mean {scale:.4g}")
        if s.curve_type != "cylinder":
            self.note("approximated", f"{what}: pbrt {s.curve_type} curves written as Mitsuba's tubes (same "
                      "silhouette, tube shading)")
        if s.normals is not None:
            self.note("dropped", f"{what}: ribbon normals are not written (Mitsuba curves are tubes)", "note")
        stem = (os.path.splitext(os.path.basename(s.name))[0] if s.name else "") or "curves"
        straight = curves_io.as_polylines(s.points, widths, offsets, s.basis, s.degree)
        if self.v3:
            if straight is not None:  # polylines (linearcurve or 0.6 hair read back): linearcurve.cpp
                kind, (pts, w, off) = "linearcurve", straight
            else:  # exact; one b-spline per segment unless the curves are cubic b-splines
                kind, (pts, w, off) = "bsplinecurve", curves_io.to_cubic_bspline(s.points, widths, offsets,
                                                                                 s.basis, s.degree)
            rel = self.out.unique(f"curves/{stem}.txt")
            curves_io.write_mitsuba_curves(self.out.path(rel), pts, 0.5 * w * scale, off)
            return self.plugin("shape", kind).add(self.prop("string", "filename", rel),
                                                  self.transform("to_world", m))
        if straight is not None:
            pts, w, off = straight
        else:
            pts, w, off = curves_io.to_polylines(s.points, widths, offsets, s.basis, s.degree)
            self.note("approximated", f"{what}: curves written as Mitsuba 0.6 hair: 8 straight segments per curve "
                      "segment")
        if np.ptp(w) > 1e-6 * max(float(np.max(np.abs(w))), 1e-12):
            self.note("approximated", f"{what}: Mitsuba 0.6 hair has one radius; the mean width "
                      f"{float(np.mean(w)):.4g} is used for widths from {float(np.min(w)):.4g} to "
                      f"{float(np.max(w)):.4g}")
        rel = self.out.unique(f"curves/{stem}.hair.txt")
        curves_io.write_mitsuba_hair(self.out.path(rel), pts, off)
        return self.plugin("shape", "hair").add(self.prop("string", "filename", rel),
                                                self.prop("float", "radius", 0.5 * float(np.mean(w)) * scale),
                                                self.transform("to_world", m))

    def area_emitter(self, s: S.Shape) -> El:
        e = s.emission
        scale = e.scale * self.exposure
        if e.power is not None:
            from ...passes.power import area_power_scale
            scale *= area_power_scale(s, e)
            self.note("approximated", "area light power resolved into radiance with the shape's area", "note")
        if e.two_sided:
            self.note("approximated", "Mitsuba area lights are one-sided; the two-sided emission is written "
                      "from the front side only")
        if e.filename:
            self.note("dropped", f"area light image '{e.filename}' is not written; its constant radiance is")
        if scale != 1.0:
            self.note("approximated", f"area light scale {fmt(scale)} folded into its radiance", "note")
        return self.plugin("emitter", "area").add(self.emission("radiance", e.radiance, scale))

    # -------------------------------------------------------------- lights

    def light(self, light: L.Light) -> El | None:
        scale = light.scale * self.exposure
        if scale != light.scale:
            self.note("approximated", f"film exposure {fmt(self.exposure)} folded into the light scales", "note")
        m = np.asarray(light.transform, dtype=np.float64)
        if light.medium:
            self.note("dropped", "Mitsuba emitters take the medium of their surroundings; the light's medium is not written", "note")
        if isinstance(light, (L.PointLight, L.SpotLight)):
            if light.power is not None:
                from ...passes.power import light_power_scale
                scale *= light_power_scale(light)
                self.note("approximated", "light power resolved into an intensity scale", "note")
            if scale != 1.0:
                self.note("approximated", f"light scale {fmt(scale)} folded into its intensity", "note")
            if isinstance(light, L.PointLight):
                el = self.plugin("emitter", "point")
                if light.radius:
                    self.note("approximated", "Mitsuba point lights have no radius")
            else:
                el = self.spot(light)
            return el.add(self.emission("intensity", light.intensity, scale),
                          self.transform("to_world", m))
        if isinstance(light, L.DistantLight):
            if light.power is not None:
                scale *= light.power
                self.note("approximated", "distant light illuminance resolved into an irradiance scale", "note")
            if scale != 1.0:
                self.note("approximated", f"light scale {fmt(scale)} folded into its irradiance", "note")
            # Mitsuba's directional emitter sends light along +z of to_world, as the model does.
            return self.plugin("emitter", "directional").add(
                self.emission("irradiance", light.irradiance, scale),
                self.transform("to_world", m))
        if isinstance(light, L.EnvironmentLight):
            if light.illuminance is not None:
                self.note("dropped", "an environment illuminance target is not written (Mitsuba has none)")
            if light.portal is not None:
                self.note("dropped", "Mitsuba has no light portals")
            if not light.filename and light.image is None:
                if scale != 1.0:
                    self.note("approximated", f"light scale {fmt(scale)} folded into its radiance", "note")
                return self.plugin("emitter", "constant").add(
                    self.emission("radiance", light.radiance, scale))
            el = self.plugin("emitter", "envmap").add(self.prop("string", "filename", self.envmap(light)))
            rad = self.resolve(light.radiance)
            if isinstance(rad, (int, float)):
                scale *= rad
            elif isinstance(rad, RGB):
                if not rad.r == rad.g == rad.b:
                    self.note("approximated", "Mitsuba cannot tint an environment map; the tint's luminance is used")
                scale *= rad.luminance()
            if not isinstance(rad, (int, float, RGB)):
                self.note("approximated", "a spectral tint of an environment map is dropped")
            elif not _is_one(rad):
                self.note("approximated", "the environment map's radiance factor is written as its scale", "note")
            if scale != 1.0:
                el.add(self.prop("float", "scale", scale))
            return el.add(self.transform("to_world", m @ ENV_A))
        if isinstance(light, _SunSky):
            return self.sunsky(light.sun, light.sky) if self.v3 else self.sunsky06(light.sun, light.sky)
        if isinstance(light, (L.SunLight, L.SkyLight)):
            if not self.v3:
                return self.sunsky06(light, None) if isinstance(light, L.SunLight) else self.sunsky06(None, light)
            if isinstance(light, L.SunLight):
                return self.sunsky(light, None)
            return self.sunsky(None, light)
        if isinstance(light, L.ProjectionLight) and self.v3:
            return self.projector(light, scale)
        if isinstance(light, L.GoniometricLight):
            point = self.goniometric_as_point(light)
            return None if point is None else self.light(point)
        kind = light.type if isinstance(light, L.UnknownLight) else type(light).__name__
        self.note("dropped", f"light '{kind}' has no {self.version} emitter; not written")
        return None

    def spot(self, light: L.SpotLight) -> El:
        """Mitsuba's spot (linear ramp in the angle) for any profile, exactly:
        a foreign profile as a radial `texture` with the ramp switched off
        (beam_width = cutoff_angle), passes/spot_profile.py."""
        from ...assets.images import write_image
        from ...passes import spot_profile
        el = self.plugin("emitter", "spot").add(self.prop("float", "cutoff_angle", light.cone_angle))
        if light.falloff == "linear" or light.cone_delta <= 0:  # Mitsuba's own ramp, or a hard edge
            return el.add(self.prop("float", "beam_width", max(light.cone_angle - light.cone_delta, 0.0)))
        size = spot_profile.texture_size(light.falloff, light.cone_angle, light.cone_delta)
        rel = self.out.unique(f"textures/{light.name or 'spot'}-{light.falloff}-profile.exr")
        write_image(self.out.path(rel), spot_profile.mitsuba_texture(light.falloff, light.cone_angle,
                                                                     light.cone_delta, size))
        self.note("asset", f"spot falloff: the {light.falloff} profile baked into {rel} ({size}x{size}, "
                  "Mitsuba's linear ramp switched off)", "note")
        # bitmap.cpp (both versions): EXR is read linear; clamp keeps the
        # lookup at the image edge (the cone's edge) from wrapping around
        bitmap = self.plugin("texture", "bitmap").add(self.prop("string", "filename", rel),
                                                      self.prop("string", "wrap_mode", "clamp"))
        if not self.v3:
            bitmap.add(self.prop("string", "filter_type", "bilinear"))  # 0.6 defaults to EWA
        bitmap.attrs["name"] = "texture"
        return el.add(self.prop("float", "beam_width", light.cone_angle), bitmap)

    def goniometric_as_point(self, light: L.GoniometricLight) -> L.PointLight | None:
        """Mitsuba has no goniometric emitter (mitsuba3 src/emitters/, 0.6
        src/emitters/): a point light of the map's mean intensity. pbrt-v3
        src/lights/goniometric.cpp: I(w) = I * scale * image(phi/2pi,
        theta/pi) about light-space +y, an equirect lookup (rows at their
        centres), so the mean over directions is the map's solid-angle-weighted
        mean (assets/envmap.py env_power / 4 pi); pbrt-v4 reads a square
        equal-area map, whose texels all weigh the same, as one channel
        (src/pbrt/lights.cpp GoniometricLight::Create). The total power is kept; its angular profile is lost. A
        power given instead of a magnitude is a point light's (total power)."""
        from ...assets.envmap import env_power
        from ...assets.images import read_image
        from ...passes.textures import EIGHT_BIT_EXTS, decode
        what = f"goniometric light '{light.name}'" if light.name else "a goniometric light"
        src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir, light.filename)
        if not light.filename or not os.path.exists(src):
            self.note("missing-file", f"{what}: image '{light.filename}' does not exist; not written")
            return None
        img = np.asarray(read_image(src), dtype=np.float64)
        if os.path.splitext(src)[1].lower() in EIGHT_BIT_EXTS:  # pbrt-v3 ReadImage decodes 8-bit sRGB
            img = decode(img, "srgb")
        img = img[..., None].repeat(3, -1) if img.ndim == 2 else img[..., :3]
        square = self.scene.source_format == "pbrt-v4" and img.shape[0] == img.shape[1]
        mean = env_power(img, "equal-area" if square else "equirect") / (4.0 * math.pi)
        if square:  # pbrt-v4 keeps one channel, the average of R, G and B (lights.cpp)
            mean = np.full(3, mean.mean())
        rgb = RGB(*(float(c) for c in mean))
        intensity, scale = self.resolve(light.intensity), light.scale
        if isinstance(intensity, (int, float, RGB)):
            intensity = _mul(intensity, rgb)
        else:
            scale *= rgb.luminance()
            if not rgb.r == rgb.g == rgb.b:
                self.note("approximated", f"{what}: the map's colour is dropped from a spectral intensity")
        self.note("approximated", f"{what} written as a point light of the map's mean intensity "
                  f"{tuple(round(c, 6) for c in rgb.as_tuple())} (times its intensity): the angular profile of "
                  f"'{light.filename}' is lost (Mitsuba has no goniometric emitter)")
        return L.PointLight(name=light.name, transform=light.transform, scale=scale, power=light.power,
                            medium=light.medium, intensity=intensity)

    def projector(self, light: L.ProjectionLight, scale: float) -> El | None:
        """A pbrt projection light as Mitsuba 3's projector, exactly: the
        image (times an RGB intensity) baked with pbrt's orientation and
        cos^3 falloff, and scale / pi (passes/projector.py)."""
        from ...assets.images import read_image, write_image
        from ...passes.projector import mitsuba_irradiance
        from ...scene.spectra import srgb_to_linear
        if light.power is not None:
            self.note("approximated", "projection light power is not resolved; its scale is written")
        intensity = self.resolve(light.intensity)
        if isinstance(intensity, (int, float)):
            scale, tint = scale * intensity, np.ones(3)
        elif isinstance(intensity, RGB):
            tint = np.asarray(intensity.as_tuple(), dtype=np.float64)
        else:
            self.note("approximated", "a spectral projection intensity is written as 1")
            tint = np.ones(3)
        if light.image is not None:  # converted by a reader (Mitsuba's own projector, read.py)
            img = np.asarray(light.image, dtype=np.float64)
            stem = light.name or "projection"
        elif light.filename:
            src = light.filename if os.path.isabs(light.filename) else os.path.join(self.scene.base_dir,
                                                                                    light.filename)
            if not os.path.exists(src):
                self.note("missing-file", f"projection image '{light.filename}' does not exist; not written")
                return None
            img = read_image(src).astype(np.float64)
            if os.path.splitext(src)[1].lower() in (".png", ".jpg", ".jpeg", ".tga", ".bmp"):
                img = np.vectorize(srgb_to_linear)(img)  # pbrt-v3 ReadImage decodes 8-bit sRGB
            stem = os.path.splitext(os.path.basename(src))[0]
        else:
            img = np.ones((64, 64, 3))  # pbrt without an image: 1 over the square window
            stem = light.name or "projection"
        rel = self.out.unique(f"textures/{stem}-projector.exr")
        write_image(self.out.path(rel), mitsuba_irradiance(img * tint, light.fov))
        self.note("asset", f"projection light baked into {rel} (pbrt's orientation and cos^3 falloff)", "note")
        bitmap = self.plugin("texture", "bitmap").add(self.prop("string", "filename", rel))
        bitmap.attrs["name"] = "irradiance"
        return self.plugin("emitter", "projector").add(
            bitmap, self.prop("float", "scale", scale / math.pi), self.prop("float", "fov", light.fov),
            self.prop("string", "fov_axis", "smaller"),
            self.transform("to_world", np.asarray(light.transform, dtype=np.float64) @ CAMERA_MIRROR))

    def sunsky(self, sun: L.SunLight | None, sky: L.SkyLight | None) -> El:
        """One Mitsuba 3 ``sunsky`` for a Hosek-Wilkie sun and/or sky (the
        canonical units are sunsky's, assets/sky.py; `_one_environment`
        pairs a sun and a sky of the same direction and turbidity).
        mitsuba3 include/mitsuba/render/sunsky.h: sun_scale and sky_scale
        default 1, turbidity 3, albedo a texture defaulting to 0.3;
        sun_direction is in world space (m_to_world.inverse() * sun_dir),
        the sky's up is +z of to_world."""
        first = sun or sky
        el = self.plugin("emitter", "sunsky")
        el.add(El("vector", {"name": "sun_direction", **dict(zip("xyz", map(fmt, first.direction)))}),
               self.prop("float", "turbidity", first.turbidity))
        el.add(self.prop("float", "sun_scale", sun.scale * self.exposure if sun else 0.0),
               self.prop("float", "sky_scale", sky.scale * self.exposure if sky else 0.0))
        # albedo matters to the sky only (sunsky.cpp: the sun's irradiance
        # table depends on turbidity and elevation alone)
        if sky is not None:
            el.add(self.value("albedo", sky.albedo))
            if sky.below_horizon != "black":
                self.note("approximated", f"the sky below the horizon ('{sky.below_horizon}') is written as "
                          "Mitsuba 3's black lower hemisphere")
        if sun is not None and sun.size != 1.0:
            self.note("approximated", f"sun size {fmt(sun.size)}: Mitsuba 3's sunsky disk keeps its default "
                      "aperture (its irradiance does not depend on it, sunsky.h get_area_ratio)", "note")
        self.sky_options(el, sun, sky, {"sun_aperture": "float", "complex_sun": "boolean"})
        up = np.asarray(first.up, dtype=np.float64)
        if not np.allclose(up / np.linalg.norm(up), (0.0, 0.0, 1.0), atol=1e-9):
            from ...assets.sky import sky_frame  # any rotation taking +z to up: the sky is symmetric about up
            el.add(self.transform("to_world", sky_frame(up)))
        if sun is None or sky is None:
            self.note("approximated", f"{'sun' if sky is None else 'sky'} alone written as a Mitsuba 3 sunsky with "
                      f"{'sky_scale' if sky is None else 'sun_scale'} 0", "note")
        return el

    def sky_options(self, el: El, sun, sky, known: dict) -> None:
        """The Mitsuba options a reader kept in `params` (read.py `sky`) that
        this plugin takes; the others are reported, not lost silently."""
        params = {**(sun.params if sun else {}), **(sky.params if sky else {})}
        for key in sorted(params):
            value = params[key]
            tag = known.get(key)
            if tag is None:
                self.note("dropped", f"sun/sky option '{key}' has no {self.version} {el.attrs['type']} equivalent")
                continue
            el.add(self.prop(tag, key, value))

    def sunsky06(self, sun: L.SunLight | None, sky: L.SkyLight | None) -> El:
        """Mitsuba 0.6: ``sunsky`` for a sun and a sky together (0.6 takes one
        environment emitter, and its ``sun`` with a disk is one: sun.cpp
        builds an envmap), else ``sun`` or ``sky``. 0.6's sky is Hosek-Wilkie
        (sky.cpp), its sun Preetham's (sunsky/sunmodel.h); units: sky.py.
        Frames: the 0.6 sky's up is +y of toWorld (sky.cpp); ``sunDirection``
        is in emitter space for sun and sky, in world space for sunsky
        (sunsky.cpp passes trafo.inverse() of it to its sky)."""
        from .sky import SKY06_TO_CANONICAL, SUN06_TO_CANONICAL
        first = sun or sky
        el = self.plugin("emitter", "sunsky" if sun and sky else ("sun" if sun else "sky"))
        up = np.asarray(first.up, dtype=np.float64)
        up = up / np.linalg.norm(up)
        to_world = np.eye(4)
        if not np.allclose(up, (0.0, 1.0, 0.0), atol=1e-9):
            from ...assets.sky import sky_frame
            y_to_z = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
            to_world = sky_frame(up) @ y_to_z
        d = np.asarray(first.direction, dtype=np.float64)
        if el.attrs["type"] != "sunsky":
            d = to_world[:3, :3].T @ d
        el.add(El("vector", {"name": self.name("sun_direction"), **dict(zip("xyz", map(fmt, d)))}),
               self.prop("float", "turbidity", first.turbidity))
        sun_scale = sun.scale * self.exposure / SUN06_TO_CANONICAL if sun else 0.0
        sky_scale = sky.scale * self.exposure / SKY06_TO_CANONICAL if sky else 0.0
        if sun and sky:
            el.add(self.prop("float", "sun_scale", sun_scale), self.prop("float", "sky_scale", sky_scale))
        else:
            el.add(self.prop("float", "scale", sun_scale if sun else sky_scale))
        if sky is not None:
            el.add(self.value("albedo", sky.albedo))
            if sky.model != "hosek-wilkie":
                self.note("approximated", f"{sky.model} sky written as Mitsuba 0.6's Hosek-Wilkie sky")
            if sky.below_horizon != "black":
                self.note("approximated", f"the sky below the horizon ('{sky.below_horizon}') is written as "
                          "Mitsuba 0.6's black lower hemisphere")
        if sun is not None and sun.model != "preetham":
            self.note("approximated", f"{sun.model} sun written as Mitsuba 0.6's Preetham sun")
        # 0.6 sun.cpp: resolution, sunRadiusScale, stretch; sky.cpp: resolution,
        # stretch, extend; sunsky.cpp reads all of them (its sky gets its props)
        known = {"resolution": "integer", "stretch": "float"}
        if sun is not None:
            known["sun_radius_scale"] = "float"
        if sky is not None:
            known["extend"] = "boolean"
        self.sky_options(el, sun, sky, known)
        if not np.allclose(to_world, np.eye(4)):
            el.add(self.transform("to_world", to_world))
        return el

    def envmap(self, light: L.EnvironmentLight) -> str:
        from ...assets import envmap as EM
        from ...assets.images import write_image
        from .envsum import canonical_equirect
        if light.filename is None and light.image is not None:  # a baked sky (passes/sky.py), canonical equirect
            conv = np.asarray(light.image, dtype=np.float32)
            if light.mapping != "equirect":
                conv = EM.equal_area_to_equirect(conv)
            if self.v3:
                conv = EM.equirect_to_mitsuba3(conv)
            rel = self.out.unique(f"textures/{_file_stem(light.image_name or 'sky')}.exr")
            write_image(self.out.path(rel), conv)
            return rel
        if light.mapping == "equirect" and light.rows == ("poles" if self.v3 else "centers"):
            return self.asset(light.filename)
        conv = canonical_equirect(light, self.scene.base_dir)  # linear: the EXR written below is linear
        if conv is None:
            self.note("missing-file", f"environment map '{light.filename}' does not exist; not converted")
            return light.filename
        if self.v3:  # Mitsuba 3 reads row j at theta = pi j/(h-1), pbrt at pi (j+0.5)/h (assets/envmap.py)
            conv = EM.equirect_to_mitsuba3(conv)
        stem = os.path.splitext(os.path.basename(light.filename))[0]
        rel = self.out.unique(f"textures/{stem}-{'mitsuba3' if self.v3 else 'equirect'}.exr")
        write_image(self.out.path(rel), conv)
        rows = " (rows placed as Mitsuba 3 reads them)" if self.v3 else ""
        self.note("asset", f"environment map '{light.filename}' resampled from {light.mapping} to equirect{rows}: {rel}",
                  "note")
        return rel

    # -------------------------------------------------------------- media

    def medium(self, name: str, m: MD.Medium) -> El:
        what = f"medium '{name}'"
        from ...assets.volgrid import medium_density
        grid = m if isinstance(m, MD.GridMedium) and medium_density(m, self.scene.base_dir)[0] is not None else None
        if isinstance(m, MD.GridMedium) and grid is None:
            self.note("dropped", f"{what}: its grid ('{m.filename}') cannot be read; written as homogeneous "
                      "with density 1")
        elif isinstance(m, MD.UnknownMedium):
            kind = "a VDB grid medium" if m.type == "nanovdb" else f"'{m.type}'"
            self.note("approximated", f"{what}: {kind} written as homogeneous (its density is lost)")
        if grid is not None:
            return self.grid_medium(name, grid)
        if m.preset:
            self.note("approximated", f"{what}: the measured preset '{m.preset}' is not written; its coefficients are")
        if not _is_zero(m.emission):
            self.note("dropped", f"{what}: emissive media are not written")
        if getattr(m, "single_scattering", False):  # LuxCore's multiscattering 0; Mitsuba's media scatter multiply
            self.note("approximated", f"{what}: single scattering written as Mitsuba's multiple scattering")
        el = self.plugin("medium", "homogeneous", self.uid("medium", name))
        sa, ss = _rgb_of(self.resolve(m.sigma_a)), _rgb_of(self.resolve(m.sigma_s))
        if sa is None or ss is None:
            self.note("approximated", f"{what}: spectral coefficients written as 1")
            sa, ss = sa or RGB(1, 1, 1), ss or RGB(1, 1, 1)
        # mitsuba3 src/media/homogeneous.cpp: sigma_t and albedo; 0.6 takes
        # them too (src/medium/materials.h lookupMaterial: sigmaA & sigmaS
        # *or* sigmaT & albedo), and Mitsuba 3 loads such a 0.6 file.
        st = RGB(sa.r + ss.r, sa.g + ss.g, sa.b + ss.b)
        alb = RGB(*(s / t if t > 0 else 0.0 for s, t in zip(ss.as_tuple(), st.as_tuple())))
        scale = m.scale
        if 0.0 in st.as_tuple() and max(st.as_tuple()) > 0:
            # A channel of zero extinction beside others makes Mitsuba 3's
            # volpath return NaN (a distance sampled in that channel is
            # infinite; its transmittance exp(-0 * inf); mitsuba3
            # src/render/medium.cpp sample_interaction): measured on a
            # LuxRender clear glass volume absorbing (0, 0.71, 0.76), 29% NaN
            # pixels. A millionth of the largest channel is not visible.
            tiny = 1e-6 * max(st.as_tuple())
            st = RGB(*(t if t > 0 else tiny for t in st.as_tuple()))
            self.note("approximated", f"{what}: a zero channel of sigma_t written as {tiny:.3g} "
                      "(Mitsuba 3's volpath gives NaN for a zero channel)", "note")
        # An <rgb> is read as a bounded reflectance (values in [0, 1]) by
        # Mitsuba 3's homogeneous medium; a <float> is not. A grey sigma_t
        # is written as a float, a coloured one above 1 as rgb / max with
        # the max moved into `scale`.
        if st.r == st.g == st.b:
            sigma_t = st.r
        elif max(st.as_tuple()) > 1.0:
            peak = max(st.as_tuple())
            sigma_t, scale = st.scaled(1.0 / peak), scale * peak
            self.note("approximated", f"{what}: sigma_t {st.as_tuple()} written as rgb / max with the max "
                      f"({fmt(peak)}) in scale (Mitsuba 3 bounds <rgb> to [0, 1] there)", "note")
        else:
            sigma_t = st
        el.add(self.value("albedo", alb.r if alb.r == alb.g == alb.b else alb), self.value("sigma_t", sigma_t))
        if scale != 1.0:
            el.add(self.prop("float", "scale", scale))
        self.phase(el, m)
        return el

    def phase(self, el: El, m: MD.Medium) -> None:
        if m.g:
            el.add(self.plugin("phase", "hg").add(self.prop("float", "g", m.g)))
        else:
            el.add(self.plugin("phase", "isotropic"))

    def grid_medium(self, name: str, m: MD.GridMedium) -> El:
        """A grid medium as `heterogeneous` with a `gridvolume` .vol file.

        Mitsuba 3 (src/media/heterogeneous.cpp): sigma_s = scale sigma_t albedo,
        sigma_t a volume; src/volumes/grid.cpp: the grid spans the unit cube
        of `to_world` (no use_grid_bbox), cell-centred like pbrt's grid.
        Mitsuba 0.6 (src/medium/heterogeneous.cpp): a scalar `density` volume
        (spectrally uniform extinction), an `albedo` volume, `scale`;
        src/volume/gridvolume.cpp reports a maximum of 1 to Woodcock tracking,
        so the density is written divided by its peak (the peak goes into
        `scale`), and its samples sit on the corners of the box min-max."""
        what = f"medium '{name}'"
        if m.preset:
            self.note("approximated", f"{what}: the measured preset '{m.preset}' is not written; its coefficients are")
        if not _is_zero(m.emission):
            self.note("dropped", f"{what}: emissive media are not written")
        if getattr(m, "single_scattering", False):
            self.note("approximated", f"{what}: single scattering written as Mitsuba's multiple scattering")
        sa, ss = _rgb_of(self.resolve(m.sigma_a)), _rgb_of(self.resolve(m.sigma_s))
        if sa is None or ss is None:
            self.note("approximated", f"{what}: spectral coefficients written as 1")
            sa, ss = sa or RGB(1, 1, 1), ss or RGB(1, 1, 1)
        st = RGB(sa.r + ss.r, sa.g + ss.g, sa.b + ss.b)
        alb = RGB(*(s / t if t > 0 else 0.0 for s, t in zip(ss.as_tuple(), st.as_tuple())))
        from ...assets.volgrid import writable_density
        density = np.asarray(writable_density(m, self.scene, what, self.note, to_pbrt=False), dtype=np.float32)
        peak_st = max(st.as_tuple())
        scale = m.scale * peak_st
        tint = None if st.r == st.g == st.b else tuple(c / peak_st for c in st.as_tuple())
        if tint is not None and not self.v3:
            self.note("approximated", f"{what}: Mitsuba 0.6 grid media have a grey extinction; sigma_t "
                      f"{st.as_tuple()} written as its maximum {fmt(peak_st)} with the albedo adjusted")
            alb = RGB(*(s / peak_st for s in ss.as_tuple())) if peak_st > 0 else alb
            tint = None
        el = self.plugin("medium", "heterogeneous", self.uid("medium", name))
        vol_name = "sigma_t" if self.v3 else "density"
        vol = self.plugin("volume", "gridvolume")
        vol.attrs["name"] = vol_name
        rel, factor, padded = self.vol_file(name, m, density, tint)
        vol.add(self.prop("string", "filename", rel))
        p0, p1 = np.asarray(m.p0, dtype=np.float64), np.asarray(m.p1, dtype=np.float64)
        world = np.asarray(m.transform, dtype=np.float64)
        if self.v3:
            box = np.diag([*(p1 - p0), 1.0])
            box[:3, 3] = p0
            vol.add(self.transform("to_world", world @ box))
        else:
            n = np.array(density.shape[::-1], dtype=np.float64)
            if padded:  # one cell more on each side (vol_file): samples from p0 - h/2 to p1 + h/2
                lo, hi = p0 - (p1 - p0) / n / 2, p1 + (p1 - p0) / n / 2
            else:
                lo, hi = p0 + (p1 - p0) / n / 2, p1 - (p1 - p0) / n / 2
            vol.add(El("point", {"name": "min", "x": fmt(lo[0]), "y": fmt(lo[1]), "z": fmt(lo[2])}),
                    El("point", {"name": "max", "x": fmt(hi[0]), "y": fmt(hi[1]), "z": fmt(hi[2])}))
            if not np.allclose(world, np.eye(4)):
                vol.add(self.transform("to_world", world))
        scale *= factor
        el.add(vol)
        if self.v3:
            el.add(self.value("albedo", alb.r if alb.r == alb.g == alb.b else alb))
        else:
            albedo = self.plugin("volume", "constvolume")
            albedo.attrs["name"] = "albedo"
            el.add(albedo.add(self.value("value", alb)))
        if scale != 1.0:
            el.add(self.prop("float", "scale", scale))
        self.phase(el, m)
        return el

    def vol_file(self, name: str, m: MD.GridMedium, density: np.ndarray, tint):
        """The .vol file of a grid medium in the output: (name, factor, padded),
        the file's values times `factor` being the density.

        A source .vol file is copied when it holds exactly what is needed (one
        float32 channel; for 0.6 a maximum of 1 and a box from 0.6 itself):
        factor 1. Otherwise a file is written (Mitsuba 3: the density, times
        `tint` as three channels for a coloured extinction; 0.6: the density
        over its peak, padded by one cell on each side with the border values
        so that its corner samples give the cell-centred lookup inside the
        box)."""
        from ...assets.volgrid import read_header, write_vol
        rel = self.out.unique(f"volumes/{_file_stem(name)}.vol")
        src = m.filename
        if src and tint is None and src.lower().endswith(".vol") and self.from_mitsuba:
            src_path = src if os.path.isabs(src) else os.path.join(self.scene.base_dir, src)
            try:
                h = read_header(src_path)
            except SceneError:
                h = None
            fits = h is not None and h["encoding"] == 1 and h["channels"] == 1 \
                and h["res"] == tuple(density.shape[::-1])
            if fits and (self.v3 or (self.scene.source_format == "mitsuba-0.6" and float(density.max()) <= 1.0)):
                self.out.copy(src_path, rel)
                self.note("asset", f"medium '{name}': grid file copied to {rel}", "note")
                return rel, 1.0, False
        if self.v3:
            data = density if tint is None else density[..., None] * np.asarray(tint, dtype=np.float32)
            write_vol(self.out.path(rel), data)
            return rel, 1.0, False
        peak = float(density.max()) if density.size else 0.0
        peak = peak if peak > 0 else 1.0
        write_vol(self.out.path(rel), np.pad(density / np.float32(peak), 1, mode="edge"))
        return rel, peak, True

    # ------------------------------------------------------ render options

    def windowed_fov(self, c, film) -> tuple[float, str]:
        """The x field of view of a pbrt perspective camera with a screen
        window: pbrt's fov spans screen coordinates -1..1 (cameras.cpp
        Perspective(fov)), the window gives the film's extent in those, so
        along x it sees 2 atan(tan(fov/2) (x1 - x0)/2). Exact when the window
        has the film's aspect and is centred; an off-centre window's shift
        and a window of another aspect (non-square pixels) are reported."""
        x0, x1, y0, y1 = c.screen_window
        t = math.tan(math.radians(c.fov) / 2)  # pbrt's fov: screen units, whatever the film
        fov_x = math.degrees(2 * math.atan(t * (x1 - x0) / 2))
        aspect = film.width / film.height
        if abs((x1 - x0) / (y1 - y0) - aspect) > 1e-4 * aspect:
            self.note("approximated", f"screen window {c.screen_window} does not have the film's aspect "
                      "(non-square pixels): written with its x extent")
        if abs(x0 + x1) > 1e-9 * (x1 - x0) or abs(y0 + y1) > 1e-9 * (y1 - y0):
            self.note("dropped", "the screen window's offset from the centre is not written (the field of "
                      "view is)")
        return fov_x, "x"

    def sensor(self) -> El:
        o = self.scene.options
        c, film = o.camera, o.film
        to_world = np.asarray(c.transform, dtype=np.float64) @ CAMERA_MIRROR
        if c.projection in ("perspective", "realistic"):
            if c.projection == "realistic":  # its thin-lens equivalent (formats/pbrt/lens.py)
                self.note("approximated", f"realistic camera written as a {c.fov:.4g} degree thin lens")
            el = self.plugin("sensor", "thinlens" if c.lens_radius > 0 else "perspective")
            fov, fov_axis = c.fov, c.fov_axis
            if c.screen_window is not None and c.projection == "perspective":
                fov, fov_axis = self.windowed_fov(c, film)
            el.add(self.prop("float", "fov", fov), self.prop("string", "fov_axis", fov_axis))
            if c.lens_radius > 0:
                focus = c.focus_distance
                if focus > FOCUS_AT_INFINITY:
                    # mitsuba3 src/sensors/thinlens.cpp squares the focus point in
                    # float: beyond ~1e19 every ray is NaN and the image black
                    # (LuxRender's default focaldistance is 1e30).
                    self.note("approximated", f"focus distance {focus:.3g} written as {FOCUS_AT_INFINITY:.0e} "
                              "(Mitsuba's thin lens overflows beyond about 1e19)", "note")
                    focus = FOCUS_AT_INFINITY
                el.add(self.prop("float", "aperture_radius", c.lens_radius),
                       self.prop("float", "focus_distance", focus))
            elif c.focus_distance != 1e6:
                # Mitsuba's projective cameras read focus_distance even without a lens (mitsuba3 sensor.h).
                el.add(self.prop("float", "focus_distance", c.focus_distance))
        elif c.projection == "orthographic":
            el = self.plugin("sensor", "orthographic")
            # Mitsuba's orthographic film spans [-1, 1] along x (mitsuba3
            # src/sensors/orthographic.cpp); pbrt's spans [-1, 1] along the
            # shorter axis: scale the frame by the aspect for a landscape film.
            aspect = film.width / film.height
            s = max(aspect, 1.0)
            if c.screen_window is not None:
                # pbrt's window [x0 x1 y0 y1] (canonical frame) is the film's
                # footprint: a scale and a shift of the frame, which Mitsuba's
                # orthographic to_world expresses exactly (y spans 1/aspect of x).
                x0, x1, y0, y1 = c.screen_window
                shift = np.eye(4)
                shift[:2, 3] = (x0 + x1) / 2, (y0 + y1) / 2
                scale = np.diag([(x1 - x0) / 2, (y1 - y0) / 2 * aspect, 1.0, 1.0])
                to_world = np.asarray(c.transform, dtype=np.float64) @ shift @ scale @ CAMERA_MIRROR
            else:
                to_world = to_world @ np.diag([s, s, 1.0, 1.0])
            if c.lens_radius > 0:
                self.note("dropped", "orthographic depth of field is not written")
        elif c.projection == "spherical" and not self.v3:
            el = self.plugin("sensor", "spherical")
        else:
            self.note("approximated", f"camera '{c.projection}' has no {self.version} sensor; written as perspective")
            el = self.plugin("sensor", "perspective").add(self.prop("float", "fov", 90.0),
                                                          self.prop("string", "fov_axis", "smaller"))
        ppo = c.params.get("mitsuba:principal_point_offset")
        if ppo is not None and self.v3 and c.projection == "perspective":
            el.add(self.prop("float", "principal_point_offset_x", ppo[0]),
                   self.prop("float", "principal_point_offset_y", ppo[1]))
        if c.screen_window is not None and c.projection not in ("orthographic", "perspective"):
            self.note("dropped", "a screen window is not written (Mitsuba sensors have none)")
        if c.frame_aspect_ratio is not None:
            self.note("dropped", "a frame aspect ratio is not written")
        if c.near_clip is not None:
            el.add(self.prop("float", "near_clip", c.near_clip))
        if c.far_clip is not None:
            el.add(self.prop("float", "far_clip", c.far_clip))
        if (c.shutter_open, c.shutter_close) != (0.0, 1.0) and c.transform_end is not None:
            self.note("dropped", "camera motion blur is not written")
        el.add(self.transform("to_world", to_world))
        el.add(self.sampler(), self.film())
        if c.medium:
            el.add(El("ref", {"id": self.uid("medium", c.medium)}))
        return el

    def film(self) -> El:
        f = self.scene.options.film
        if f.filename:
            self.note("dropped", f"output file name '{f.filename}': Mitsuba scene files name no output", "note")
        ldr = f.kind == "ldr" and not self.v3  # Mitsuba 3 has no ldrfilm
        if f.kind == "ldr" and self.v3:
            self.note("approximated", "an ldrfilm (tone-mapped 8-bit output) is written as hdrfilm", "note")
        el = self.plugin("film", "ldrfilm" if ldr else "hdrfilm").add(self.prop("integer", "width", f.width),
                                                self.prop("integer", "height", f.height))
        if f.crop is not None:
            x0, x1, y0, y1 = f.crop
            ox, oy = int(math.ceil(f.width * x0 - 0.5)), int(math.ceil(f.height * y0 - 0.5))
            ex, ey = int(math.ceil(f.width * x1 - 0.5)), int(math.ceil(f.height * y1 - 0.5))
            el.add(self.prop("integer", "crop_offset_x", ox), self.prop("integer", "crop_offset_y", oy),
                   self.prop("integer", "crop_width", max(ex - ox, 1)), self.prop("integer", "crop_height", max(ey - oy, 1)))
        # Output-encoding properties each film reads (mitsuba3 src/films/hdrfilm.cpp;
        # 0.6 src/films/hdrfilm.cpp, ldrfilm.cpp).
        film_props = {"pixel_format", "component_format", "file_format", "sample_border"} if self.v3 else \
            {"pixel_format", "component_format", "file_format", "banner", "high_quality_edges", "attach_log"} | \
            ({"gamma", "tonemap_method", "key", "burn"} if ldr else set())
        for key, val in sorted(f.params.items()):
            name = key[len("mitsuba:"):] if key.startswith("mitsuba:") else None
            if not self.v3 and name in film_props:
                tag = "boolean" if isinstance(val, bool) else "float" if isinstance(val, (int, float)) else "string"
                el.add(self.prop(tag, name, val))
            elif name == "file_format" and val not in ("openexr", "exr", "rgbe", "pfm") and not ldr:
                self.note("dropped", f"film output format '{val}' is not an hdrfilm format; not written", "note")
            elif name in film_props:
                el.add(self.prop("boolean" if isinstance(val, bool) else "string", name, val))
            else:
                self.note("dropped", f"film parameter {key} is not written", "note")
        if f.kind not in ("rgb", "hdr", "ldr"):
            self.note("approximated", f"a '{f.kind}' film is written as an RGB hdrfilm")
        if ldr and f.exposure != 1.0:
            el.add(self.prop("float", "exposure", math.log2(f.exposure)))
        el.add(self.rfilter())
        return el

    def rfilter(self) -> El:
        f = self.scene.options.filter
        if f.kind == "box":
            if f.radius != (0.5, 0.5):
                self.note("approximated", f"box filter radius {f.radius}: Mitsuba's box filter has radius 0.5", "note")
            return self.plugin("rfilter", "box")
        if f.kind == "triangle":
            el = self.plugin("rfilter", "tent")
            if f.radius[0] != f.radius[1]:
                self.note("approximated", "Mitsuba's tent filter is isotropic; the x radius is used", "note")
            return el.add(self.prop("float", "radius", f.radius[0]))
        if f.kind == "gaussian":
            # Mitsuba's gaussian is truncated at 4 standard deviations (mitsuba3 src/rfilters/gaussian.cpp).
            if abs(f.radius[0] - 4 * f.sigma) > 1e-6:
                self.note("approximated", f"gaussian filter radius {fmt(f.radius[0])}: Mitsuba truncates at 4 sigma",
                          "note")
            return self.plugin("rfilter", "gaussian").add(self.prop("float", "stddev", f.sigma))
        if f.kind == "mitchell":
            return self.plugin("rfilter", "mitchell").add(self.prop("float", "B", f.b), self.prop("float", "C", f.c))
        if f.kind == "lanczos":
            return self.plugin("rfilter", "lanczos").add(self.prop("integer", "lobes", max(1, round(f.tau))))
        self.note("approximated", f"pixel filter '{f.kind}' written as gaussian")
        return self.plugin("rfilter", "gaussian")

    def sampler(self) -> El:
        s = self.scene.options.sampler
        kind = s.kind
        original = s.params.get("mitsuba:sampler")
        known = {"independent", "stratified", "multijitter", "orthogonal", "ldsampler"} if self.v3 else \
            {"independent", "stratified", "ldsampler", "halton", "hammersley", "sobol"}
        if original in known:
            kind = original  # the Mitsuba source's own sampler
        if kind not in known:
            target = {"zsobol": "sobol", "paddedsobol": "sobol", "pmj02bn": "ldsampler"}.get(kind, kind)
            if target not in known:
                target = "independent" if kind == "random" else ("multijitter" if self.v3 else "ldsampler")
            self.note("approximated", f"sampler '{kind}' written as Mitsuba's '{target}'", "note")
            kind = target
        if self.v3 and kind in ("ldsampler", "multijitter", "stratified") and original != kind:
            # Mitsuba 3 rounds these counts up (measured: ldsampler 32 -> 64,
            # a power of 4; multijitter 32 -> 35; stratified to a square):
            # keep the source's count with the closest sampler that takes it
            n = s.spp
            square = math.isqrt(n) ** 2 == n
            fits = {"ldsampler": square and n & (n - 1) == 0, "multijitter": square, "stratified": square}
            if not fits[kind]:
                exact = "multijitter" if square else "independent"
                self.note("approximated", f"{n} samples: Mitsuba 3's {kind} would take more; written as {exact}",
                          "note")
                kind = exact
        el = self.plugin("sampler", kind).add(self.prop("integer", "sample_count", s.spp))
        if s.seed is not None:
            el.add(self.prop("integer", "seed", s.seed))
        if kind == "stratified" and self.v3 and not s.jitter:
            el.add(self.prop("boolean", "jitter", False))
        for k in sorted(s.params):
            if k == "mitsuba:dimension" and not self.v3 and kind in ("ldsampler", "stratified"):
                el.add(self.prop("integer", "dimension", s.params[k]))  # 0.6 src/samplers/ldsampler.cpp
            elif k != "mitsuba:sampler" and not k.startswith("stratified:"):
                self.note("dropped", f"sampler parameter {k} is not written", "note")
        return el

    def integrator(self) -> El:
        i = self.scene.options.integrator
        has_media = bool(self.scene.media)
        kinds = {"path", "volpath", "direct", "volpathmis", "ptracer", "aov"} if self.v3 else \
            {"path", "volpath", "volpath_simple", "direct", "bdpt", "ptracer", "photonmapper", "mlt", "pssmlt", "erpt"}
        kind = {"sppm": "sppm" if not self.v3 else "path", "mlt": "mlt" if not self.v3 else "path"}.get(i.kind, i.kind)
        if kind not in kinds:
            target = "volpath" if has_media else "path"
            self.note("approximated", f"integrator '{i.kind}' written as Mitsuba's '{target}'")
            kind = target
        elif kind == "path" and has_media:
            self.note("approximated", "the scene has media: integrator 'path' written as 'volpath'", "note")
            kind = "volpath"
        if kind == "direct" and _has_specular(self.scene):
            # pbrt-v3 directlighting follows mirror and glass bounces; Mitsuba's
            # direct integrator does not (mitsuba3 src/integrators/direct.cpp).
            self.note("approximated", f"direct lighting written as Mitsuba path with max_depth {i.max_depth + 1}: the "
                      "scene has specular surfaces that direct lighting follows; indirect diffuse light is added")
            kind = "volpath" if has_media else "path"
        el = self.plugin("integrator", kind)
        if kind == "direct":
            for k, val in sorted(i.params.items()):
                name = k[len("mitsuba:"):] if k.startswith("mitsuba:") else None
                if name in ("emitter_samples", "bsdf_samples", "shading_samples", "hide_emitters"):
                    el.add(self.prop("boolean" if isinstance(val, bool) else "integer", name, val))
                else:
                    self.note("dropped", f"integrator parameter {k} is not written", "note")
            return el
        # Mitsuba's max_depth counts path vertices: pbrt's bounces plus one (-1: unlimited).
        depth = -1 if i.max_depth < 0 else i.max_depth + 1
        el.add(self.prop("integer", "max_depth", depth))
        # Parameters each version's path/volpath reads (mitsuba3 src/integrators/path.cpp,
        # 0.6 src/integrators/path/path.cpp).
        known = {"rr_depth": "integer", "hide_emitters": "boolean"}
        if not self.v3:
            known["strict_normals"] = "boolean"
        for k, val in sorted(i.params.items()):
            name = k[len("mitsuba:"):] if k.startswith("mitsuba:") else None
            if name in known:
                el.add(self.prop(known[name], name, val))
            else:
                self.note("dropped", f"integrator parameter {k} is not written", "note")
        return el

    # --------------------------------------------------------------- scene

    def run(self) -> str:
        sc = self.scene
        root = El("scene", {"version": "3.0.0" if self.v3 else "0.6.0"})
        root.add(self.integrator(), self.sensor())
        for t in sc.textures.values():
            root.add(self.texture(t))
        for name in M.dependency_order(sc.materials):
            root.add(self.bsdf(sc.materials[name], name))
        for name, med in sc.media.items():
            root.add(self.medium(name, med))
        for light in sc.lights:
            root.add(self.light(light))
        for g in sc.groups.values():
            group = self.plugin("shape", "shapegroup", self.uid("group", g.name))
            for s in g.shapes:
                group.add(self.shape(s, True))
            root.add(group)
        for s in sc.shapes:
            root.add(self.shape(s, False))
        for inst in sc.instances:
            if inst.transform_end is not None and not np.array_equal(inst.transform, inst.transform_end):
                self.note("approximated", f"instance of '{inst.group}': motion blur is not written (Mitsuba 3 "
                          "has no moving shapes); the instance is written at its mid-shutter transform")
            root.add(self.plugin("shape", "instance").add(El("ref", {"id": self.uid("group", inst.group)}),
                                                         self.transform("to_world", self.mid_shutter(inst))))
        head = f"<!-- Converted by sceneport from {sc.source_format or 'the canonical model'} to {self.version} -->"
        return '<?xml version="1.0" encoding="utf-8"?>\n' + head + "\n" + "\n".join(root.render()) + "\n"


def exact_rectangle(mesh: S.MeshData, tol: float = 1e-6, ignore_uvs: bool = False):
    """(A, reversed) with mesh = A(canonical rectangle), when the mesh is
    exactly one: 4 vertices forming a parallelogram, 2 triangles split along a
    diagonal, both wound toward A's +z (reversed False) or both against it
    (True), flat normals on that side or none, uvs equal to the canonical
    rectangle's (scene/shapes.py) or none (any, with `ignore_uvs`), no
    tangents or face ids. None otherwise."""
    p, idx = mesh.positions, mesh.indices
    if p is None or idx is None or len(p) != 4 or len(idx) != 2 or mesh.tangents is not None \
            or mesh.face_ids is not None or sorted(set(np.asarray(idx).ravel().tolist())) != [0, 1, 2, 3]:
        return None
    p = np.asarray(p, dtype=np.float64)
    size = float(np.abs(p).max()) or 1.0
    shared = set(idx[0].tolist()) & set(idx[1].tolist())
    for o in range(4):
        for j in range(4):
            for k in range(4):
                rest = {0, 1, 2, 3} - {o, j, k}
                if len({o, j, k}) < 3 or len(rest) != 1:
                    continue
                corner = rest.pop()
                x, y = (p[j] - p[o]) / 2, (p[k] - p[o]) / 2
                n = np.cross(x, y)
                if np.linalg.norm(n) < 1e-12 * size * size or \
                        np.abs(p[o] + 2 * x + 2 * y - p[corner]).max() > tol * size:
                    continue
                if shared not in ({o, corner}, {j, k}):
                    continue  # two triangles over the same half
                sides = {bool(np.dot(np.cross(p[b] - p[a], p[c] - p[a]), n) > 0) for a, b, c in idx}
                if len(sides) != 1:
                    return None  # the two triangles face opposite ways
                facing = 1.0 if sides.pop() else -1.0  # -1: wound against +z, a reversed rectangle
                unit = n / np.linalg.norm(n)
                if mesh.normals is not None and np.abs(np.asarray(mesh.normals, dtype=np.float64)
                                                       / np.linalg.norm(mesh.normals, axis=1)[:, None]
                                                       - facing * unit).max() > tol:
                    continue
                if mesh.uvs is not None and not ignore_uvs:
                    # The canonical rectangle's uv at corner (x, y): ((x+1)/2, (1-y)/2).
                    uv = np.asarray(mesh.uvs, dtype=np.float64)
                    want = {o: (0, 1), j: (1, 1), k: (0, 0), corner: (1, 0)}
                    if any(np.abs(uv[i] - want[i]).max() > tol for i in range(4)):
                        continue
                a = np.eye(4)
                a[:3, 0], a[:3, 1], a[:3, 2], a[:3, 3] = x, y, unit, p[o] + x + y
                return a, facing < 0
    return None


def exact_box(mesh: S.MeshData, tol: float = 1e-6, ignore_uvs: bool = False):
    """(A, reversed) with mesh = A(canonical cube [-1,1]^3), when the mesh is
    exactly a box: 8 distinct corner positions of a parallelepiped, 12
    triangles, two per face split along a diagonal, all wound outward
    (reversed False) or all inward (True); no uvs (the cube's uv is not
    defined in the model; any, with `ignore_uvs`), normals none or flat per
    face on the side of the winding. None otherwise."""
    p, idx = mesh.positions, mesh.indices
    if p is None or idx is None or len(idx) != 12 or (mesh.uvs is not None and not ignore_uvs) \
            or mesh.tangents is not None or mesh.face_ids is not None:
        return None
    p = np.asarray(p, dtype=np.float64)
    idx = np.asarray(idx)
    size = float(np.abs(p).max()) or 1.0
    used = p[np.unique(idx)]
    _, first = np.unique(np.round(used / (tol * size)), axis=0, return_index=True)
    corners = used[np.sort(first)]  # distinct positions, as stored
    if len(corners) != 8:
        return None
    o = corners[0]
    d = corners[1:] - o
    from itertools import combinations
    for i, j, k in combinations(range(7), 3):
        a, b, c = d[i], d[j], d[k]
        if abs(np.linalg.det(np.column_stack([a, b, c]))) < 1e-9 * size ** 3:
            continue
        want = np.array([a, b, c, a + b, a + c, b + c, a + b + c])
        if not all(np.abs(want - q).max(axis=1).min() <= 4 * tol * size for q in d):
            continue
        local = np.eye(4)
        local[:3, 0], local[:3, 1], local[:3, 2], local[:3, 3] = a / 2, b / 2, c / 2, o + (a + b + c) / 2
        break
    else:
        return None
    inv = np.linalg.inv(local)
    q = (inv[:3, :3] @ p.T).T + inv[:3, 3]  # vertices in cube space
    if np.abs(np.abs(q) - 1).max() > 1e-5:
        return None
    faces: dict[tuple[int, int], list] = {}
    sides = []
    for tri in idx:
        t = q[tri]
        axis = [ax for ax in range(3) if np.ptp(t[:, ax]) < 1e-5]
        if len(axis) != 1:
            return None
        ax = axis[0]
        sign = int(np.sign(t[0, ax]))
        n = np.cross(p[tri[1]] - p[tri[0]], p[tri[2]] - p[tri[0]])  # the mesh's own side
        outward = inv[:3, :3].T @ (np.eye(3)[ax] * sign)  # the face's outward normal in mesh space
        sides.append(bool(np.dot(n, outward) > 0))
        faces.setdefault((ax, sign), []).append(t)
        if mesh.normals is not None:
            nn = np.asarray(mesh.normals, dtype=np.float64)[tri]
            nn = nn / np.linalg.norm(nn, axis=1)[:, None]
            facing = outward / np.linalg.norm(outward) * (1.0 if sides[-1] else -1.0)  # the winding's side
            if np.abs(nn - facing).max() > tol:
                return None
    if len(faces) != 6 or any(len(ts) != 2 for ts in faces.values()) or len(set(sides)) != 1:
        return None
    for t1, t2 in faces.values():
        shared = [v for v in t1 if np.abs(t2 - v).max(axis=1).min() < 1e-5]
        if len(shared) != 2 or abs(np.linalg.norm(shared[0] - shared[1]) - 2 * math.sqrt(2)) > 1e-5:
            return None  # the two triangles must split the face along a diagonal
    return local, not sides[0]


def _holds_texture(value) -> bool:
    """Whether a material (or any value inside it, e.g. a Roughness) refers to a texture."""
    if isinstance(value, T.TextureRef):
        return True
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return any(_holds_texture(getattr(value, f.name)) for f in dataclasses.fields(value))
    if isinstance(value, (list, tuple)):
        return any(_holds_texture(v) for v in value)
    return False


def _as_primitive(s: S.TriangleMesh, kind, local: np.ndarray, reverse: bool) -> S.Shape:
    end = None if s.transform_end is None else np.asarray(s.transform_end) @ local
    return kind(transform=np.asarray(s.transform) @ local, material=s.material, emission=s.emission,
                media=s.media, reverse_orientation=s.reverse_orientation ^ reverse, alpha=s.alpha, name=s.name,
                transform_end=end)




def _has_specular(scene: Scene) -> bool:
    """Whether any material has a perfectly specular lobe (mirror, glass)."""
    return any(isinstance(m, (M.Dielectric, M.Conductor)) and m.roughness.is_smooth for m in scene.materials.values())


def _mul(a, b):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a * b
    ra = a if isinstance(a, RGB) else RGB(a, a, a)
    rb = b if isinstance(b, RGB) else RGB(b, b, b)
    return RGB(ra.r * rb.r, ra.g * rb.g, ra.b * rb.b)


def _mul_values(a, b):
    if isinstance(b, (int, float)) and b == 1.0:
        return a
    if isinstance(a, (int, float, RGB)) and isinstance(b, (int, float, RGB)):
        return _mul(a, b)
    return a


def _file_stem(name: str) -> str:
    """`name` as a file name: letters, digits, '-', '_' and '.' kept."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name).strip(".") or "medium"


def _rgb_of(v):
    if isinstance(v, (int, float)):
        return RGB(v, v, v)
    if isinstance(v, RGB):
        return v
    return None


def _named_rgb(name: str) -> RGB | None:
    if name.startswith("metal-"):
        parts = name.split("-")
        data = METAL_RGB.get(parts[1])
        if data:
            return RGB(*(data[0] if parts[2] == "eta" else data[1]))
    if name in GLASS_ETA:
        return RGB(GLASS_ETA[name], GLASS_ETA[name], GLASS_ETA[name])
    if name.startswith("stdillum-") or name == "illum-acesD60":
        return RGB(1.0, 1.0, 1.0)  # illuminants are normalised to luminance 1; their colour is dropped
    return None


def write(scene: Scene, out: Output, version: str, diagnostics: Diagnostics, main_name: str = "scene.xml") -> str:
    """Write `scene` as `main_name` into `out`; returns the main file's name."""
    if version == "mitsuba-3" and any(isinstance(x, (L.SunLight, L.SkyLight)) and x.model == "preetham"
                                      for x in scene.lights):
        # Mitsuba 3's sunsky is Hosek-Wilkie: a Preetham sun and sky are baked
        # (an envmap and a directional light; passes/sky.py), Hosek-Wilkie stays sunsky.
        from ...passes.sky import bake_sky_lights
        scene = bake_sky_lights(scene, diagnostics, target=version, models=("preetham",))
    if (any(isinstance(x, L.EnvironmentLight) for x in scene.lights)
            and any(isinstance(x, (L.SunLight, L.SkyLight)) for x in scene.lights)):
        # A sky beside another environment: Mitsuba takes one environment
        # emitter, so the sky is baked into a map (and its sun into a
        # directional light) that `_one_environment` sums with the others.
        from ...passes.sky import bake_sky_lights
        diagnostics.add("approximated", "sun and sky baked into an environment map and a directional light, to be "
                        "summed with the scene's other environment light (Mitsuba takes one environment emitter)",
                        severity="note", formats=(scene.source_format, version))
        scene = bake_sky_lights(scene, diagnostics, target=version)
    scene = _one_environment(scene, diagnostics, version)
    w = _Writer(scene, out, version, diagnostics, main_name)
    text = w.run()
    out.write_text(main_name, text)
    return main_name


class _SunSky(L.Light):
    """A Hosek-Wilkie sun and sky written as one Mitsuba 3 ``sunsky``."""

    def __init__(self, sun: L.SunLight, sky: L.SkyLight):
        super().__init__(name=sky.name or sun.name)
        self.sun, self.sky = sun, sky


def _same_sky(sun: L.SunLight, sky: L.SkyLight, v3: bool) -> bool:
    return ((sun.model == sky.model == "hosek-wilkie" or not v3) and abs(sun.turbidity - sky.turbidity) < 1e-9
            and float(np.dot(_unit(sun.direction), _unit(sky.direction))) > 1 - 1e-9
            and float(np.dot(_unit(sun.up), _unit(sky.up))) > 1 - 1e-9)


def _unit(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / (np.linalg.norm(a) or 1.0)


def _index(items: list, item) -> int:
    """The position of `item` itself (lights hold numpy arrays: == is not usable)."""
    return next(i for i, x in enumerate(items) if x is item)


def _one_environment(scene: Scene, diagnostics: Diagnostics, version: str) -> Scene:
    """Mitsuba takes one environment emitter per scene (mitsuba3
    src/render/scene.cpp: "Only one environment emitter can be specified per
    scene"; mitsuba 0.6 src/librender/scene.cpp: "The scene may only contain
    one environment emitter"): envmap, constant, sun, sky and sunsky are all
    environments. A sun and a sky of the same direction, turbidity and up
    become one sunsky (Mitsuba 3: both Hosek-Wilkie; 0.6: any, written as its
    Preetham sun and Hosek-Wilkie sky);
    constant environments are summed (exact); an image map with constants or
    other maps becomes one baked map of their sum (envsum.py; `write` bakes
    a sky that sits beside another environment first, so it is summed too).
    Of what remains (a spectral tint, a power or illuminance target, a
    missing file) one is kept, the first in the order sunsky, image map,
    constant (the one that carries the scene's directional light; a
    ranking, not a measured power), and the others are reported dropped."""
    formats = (scene.source_format, version)
    v3 = version == "mitsuba-3"
    lights = list(scene.lights)
    suns = [x for x in lights if isinstance(x, L.SunLight) and (x.model == "hosek-wilkie" or not v3)]
    skies = [x for x in lights if isinstance(x, L.SkyLight) and (x.model == "hosek-wilkie" or not v3)]
    for sun in suns:
        sky = next((k for k in skies if _same_sky(sun, k, v3)), None)
        if sky is not None:
            skies.remove(sky)
            lights[_index(lights, sun)] = _SunSky(sun, sky)
            del lights[_index(lights, sky)]

    def is_env(x):
        return isinstance(x, (_SunSky, L.SunLight, L.SkyLight, L.EnvironmentLight))

    envs = [x for x in lights if is_env(x)]
    if len(envs) <= 1:
        if len(lights) == len(scene.lights) and all(a is b for a, b in zip(lights, scene.lights)):
            return scene
        out = copy.copy(scene)
        out.lights = lights
        return out
    from .envsum import sum_environments, summable  # several environments only (start-up time)
    constants = [x for x in envs if isinstance(x, L.EnvironmentLight) and not x.filename and x.image is None
                 and x.illuminance is None and x.power is None and isinstance(x.radiance, (int, float, RGB))]
    if len(constants) > 1:  # radiances add exactly
        total = RGB(0.0, 0.0, 0.0)
        for c in constants:
            r = c.radiance if isinstance(c.radiance, RGB) else RGB(c.radiance, c.radiance, c.radiance)
            total = RGB(total.r + r.r * c.scale, total.g + r.g * c.scale, total.b + r.b * c.scale)
        merged = copy.copy(constants[0])
        merged.radiance, merged.scale = total, 1.0
        lights[_index(lights, constants[0])] = merged
        for c in constants[1:]:
            del lights[_index(lights, c)]
        diagnostics.add("approximated", f"{len(constants)} constant environments summed into one (exact): "
                        "Mitsuba takes one environment emitter", severity="note", formats=formats)
        envs = [x for x in lights if is_env(x)]
    parts = [x for x in envs if summable(x)]
    if len(parts) > 1 and any(p.filename or p.image is not None for p in parts):
        # image + constant or image + image: one baked map of their sum (envsum.py)
        total, missing = sum_environments(parts, scene.base_dir)
        if total is not None:
            used = [p for p in parts if all(p is not m for m in missing)]
            lights[_index(lights, used[0])] = total
            for p in used[1:] + missing:
                del lights[_index(lights, p)]
            for p in missing:
                diagnostics.add("missing-file", f"environment map '{p.filename}' does not exist; not written",
                                formats=formats)
            names = ", ".join(f"'{p.name or ('image' if p.filename or p.image is not None else 'constant')}'"
                              for p in used)
            diagnostics.add("approximated", f"{len(used)} environment lights ({names}) baked into one equirect map "
                            f"of their sum ({total.image.shape[1]}x{total.image.shape[0]}, in the first map's frame, "
                            "each part's power kept): Mitsuba takes one environment emitter",
                            severity="note", formats=formats)
            envs = [x for x in lights if is_env(x)]

    def rank(x):
        if isinstance(x, (_SunSky, L.SunLight, L.SkyLight)):
            return 0
        return 1 if (x.filename or x.image is not None) else 2
    keep = min(envs, key=rank)  # min keeps the first of equal rank
    for x in envs:
        if x is not keep:
            del lights[_index(lights, x)]
            what = type(x.sky).__name__ + "+sun" if isinstance(x, _SunSky) else type(x).__name__
            diagnostics.add("dropped", f"environment light '{x.name or what}' ({what}) not written: Mitsuba takes "
                            f"one environment emitter per scene and '{keep.name or type(keep).__name__}' is kept",
                            formats=formats)
    out = copy.copy(scene)
    out.lights = lights
    return out

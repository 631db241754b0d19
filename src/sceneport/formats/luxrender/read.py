"""LuxRender v1 `.lxs` reader: directives -> the canonical Scene.

The syntax is pbrt's (see `syntax.py`); the semantics and defaults are
LuxRender v1's own, checked in its source (LuxRender/Lux on GitHub; file
names are given next to each fact). Whatever is not consumed is reported as
`unused-parameter` with its location, by the parser's `looked_up` flags.

Conventions applied here (see FORMAT-FACTS.md):
- Camera: LuxRender's LookAt (luxrays transform.cpp) builds camera +x as
  ``cross(dir, up)``, pbrt's as ``cross(up, dir)``; the raster mapping is
  pbrt's (core/camera.cpp). So the canonical camera-to-world is the inverse
  of the CTM built with LuxRender's LookAt, and a screen window mirrored in x
  or y is folded into the transform.
- Field of view: LuxRender v1's default screen window is +-1 along the
  shorter image axis (cameras/perspective.cpp), so `fov` is along the
  smaller axis (ParseLXS differs: FORMAT-FACTS).
- Roughness: `uroughness`/`vroughness` are kept as alphas (Schlick with
  r = u*v equals GGX with alpha^2 = r, so isotropic u = alpha).
- Image textures: v = 0 is the top row (as in LuxCore and ParseLXS); the
  flip to the canonical bottom-left origin goes into the uv mapping
  (``sv' = -sv, dv' = 1 - dv``). LuxRender v1: core/texture.cpp
  UVMapping2D::Map has no flip and core/imagereader.cpp none either (read,
  not rendered: there is no LuxRender v1 here).
- Light power: area, point and spot lights with ``power * efficacy > 0`` are
  scaled by ``P*eff / (k * Y(L))`` (lights/area.cpp: k = pi*A); the model's
  `power` is ``P*eff`` and the colour is divided by its luminance, so that
  the model's rule (passes/power.py: ``power / (k)``) gives the same light.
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
from ...scene.spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, blackbody_peak_over_luminance
from ..luxcore.semantics import coat_from_ks, constant_of, energy_conserving_transmittance
from ..pbrt import transforms as X
from ..pbrt.parser import Directive, Param, ParamSet
from ..pbrt.scene_api import (DirectiveReader, keep_rest, paused_gc, plain, quadric, report_unused, tri_indices,
                              window)
from ...passes import procedural as proc
from . import luxcore_materials as shared
from .syntax import LxsParser

FORMAT = "luxrender"

# LuxRender metal presets (materials/metal.cpp IORFromName) -> pbrt-v4 names.
METAL_PRESETS = {"aluminium": "Al", "silver": "Ag", "gold": "Au", "copper": "Cu"}
METAL_NAMES = {v: k for k, v in METAL_PRESETS.items()}

# Kept verbatim as `Unknown` materials, so that the .lxs writer writes them
# back; other targets report what they lose.
# imagemap "filtertype" (textures/imagemap.cpp) -> the model's filter names.
FILTERS = {"nearest": "point", "bilinear": "bilinear", "mipmap_trilinear": "trilinear", "mipmap_ewa": "ewa"}

KEPT_MATERIALS = {"shinymetal", "carpaint", "velvet", "cloth", "scatter", "layered", "glossytranslucent",
                  "glossycoating"}


def rgb_luminance(c: RGB) -> float:
    """LuxRender's RGBColor::Y() weights (core/color.h, sRGB primaries)."""
    return 0.212671 * c.r + 0.715160 * c.g + 0.072169 * c.b


def linear_tonemap_factor(params: dict) -> float:
    """The scale of LuxRender's linear tone map (tonemaps/lineartonemap.h:
    exposure / fstop^2 * sensitivity * 0.65 / 10 * (118/255)^gamma), from
    the fleximage parameters "linear_*" and "gamma"."""
    sens = float(params.get("linear_sensitivity", 100.0))
    exposure = float(params.get("linear_exposure", 1.0 / 1000.0))
    fstop = float(params.get("linear_fstop", 2.8))
    gamma = float(params.get("gamma", 2.2))
    return exposure / (fstop * fstop) * sens * 0.65 / 10.0 * (118.0 / 255.0) ** gamma


def lux_look_at(eye, target, up) -> np.ndarray:
    """LuxRender's LookAt (luxrays core/geometry/transform.cpp): world-to-
    camera with camera +x = cross(dir, up): pbrt's with x negated."""
    return np.diag([-1.0, 1.0, 1.0, 1.0]) @ X.look_at(eye, target, up)


@dataclass
class _GState:
    ctm: list
    reverse: bool = False
    material: str | None = None
    area_light: tuple | None = None  # (ParamSet, Directive)
    interior: str | None = None
    exterior: str | None = None
    light_group: str = "default"

    def copy(self) -> "_GState":
        return replace(self, ctm=[m.copy() for m in self.ctm])


@dataclass
class _Fresnel:
    """A LuxRender fresnel texture (textures/fresnelcolor.cpp, fresnelname.cpp)."""

    kind: str  # "color" (a reflectance), "metal" (a preset name), "ior" (a constant index)
    value: object = None
    params: dict = field(default_factory=dict)


class _Reader(DirectiveReader):
    format_name = FORMAT

    def __init__(self, path: str, diags: Diagnostics):
        super().__init__(path, diags)
        self.scene = Scene(base_dir=os.path.dirname(os.path.abspath(path)), source_format=FORMAT)
        o = self.scene.options
        # LuxRender v1 defaults when a directive is absent: fleximage 800x600
        # (film/fleximage.cpp), gaussian filter width 2 alpha 2, path maxdepth 16.
        o.film = cam.Film(width=800, height=600, filename="luxout")
        o.filter = cam.PixelFilter("gaussian", (2.0, 2.0), sigma=0.5)
        o.sampler = cam.Sampler("sobol", 16)
        o.integrator = cam.Integrator("path", 16)
        o.camera = cam.Camera(fov=90.0, fov_axis="smaller")
        self.gs = _GState(ctm=[np.eye(4), np.eye(4)])
        self.fresnel: dict[str, _Fresnel] = {}
        self.volume_ior: dict[str, float] = {}
        self.density_grids: dict[str, tuple] = {}  # densitygrid key -> (density, p0, p1, world_to_texture)
        self.motion: tuple[list, list, Directive] | None = None  # (times, transforms, directive)
        self.glass2_shapes: list[S.Shape] = []
        self.glass2_materials: set[str] = set()
        self.halt_spp = False  # Film "haltspp" decides the samples per pixel over the Sampler's

    # ---------------------------------------------------------------- helpers

    def _apply(self, m):
        if self.motion is not None:
            self.motion[1].append(m)
            return
        self.gs.ctm = [c @ m for c in self.gs.ctm]

    # LuxRender's camera frame is pbrt's mirrored (see the top of this module).
    _look_at = staticmethod(lux_look_at)

    def colour(self, p: Param):
        if p.type == "color":
            v = p.values
            if len(v) != 3:
                raise SceneError(f"parameter {p.decl}: expected 3 values, got {len(v)}", p.loc)
            return RGB(float(v[0]), float(v[1]), float(v[2]))
        if p.type == "float":
            if len(p.values) != 1:
                raise SceneError(f"parameter {p.decl}: expected one value, got {len(p.values)}", p.loc)
            return float(p.values[0])
        raise SceneError(f"parameter {p.decl}: expected a color", p.loc)

    def tex_key(self, name, kind, p):
        key = self.tex_keys.get((kind, name))
        if key is None:
            raise SceneError(f"undefined {'float' if kind == 'float' else 'color'} texture '{name}'", p.loc)
        return key

    colour_types = ("color", "texture", "float")

    def _colour_value(self, p: Param):
        return self.colour(p)

    def roughness(self, ps, default) -> M.Roughness:
        u = self.value(ps, "uroughness", default, "float")
        v = self.value(ps, "vroughness", default, "float")
        return M.Roughness(u, v, "ggx")

    def _named(self, ps: ParamSet, name: str, d: Directive) -> str:
        n = ps.string(name)
        if n is None:
            raise SceneError(f"material \"{d.args[0]}\": needs \"string {name}\"", d.loc)
        if n not in self.scene.materials:
            raise SceneError(f"material \"{n}\" (in \"string {name}\") is not defined", ps.find(name).loc)
        return n

    # -------------------------------------------------------------- materials

    def material(self, mtype: str, ps: ParamSet, name: str, d: Directive) -> M.Material:
        v = self.value
        base = dict(name=name, bump=v(ps, "bumpmap", None, "float"))
        ps.float("bumpmapsampledistance")  # numerical detail of LuxRender's bump (core/material.cpp)
        if mtype == "matte":  # materials/matte.cpp: Kd 0.9, sigma 0
            return M.Diffuse(**base, reflectance=v(ps, "Kd", RGB(0.9, 0.9, 0.9)), sigma=v(ps, "sigma", 0.0, "float"))
        if mtype in ("glossy", "glossy_lossy", "substrate", "plastic"):
            # materials/glossy2.cpp ("glossy") and glossy.cpp (its old names):
            # Kd, Ks 1, uroughness/vroughness 0.1; index > 0 replaces Ks by
            # the Fresnel reflectance of that index.
            if mtype != "glossy":
                # glossy.cpp is not glossy2.cpp: a FresnelBlend (Ashikhmin-Shirley, pbrt-v3's substrate) where
                # glossy2 has a Schlick coating; the model has one family for both, so .lxs output says glossy.
                self.warn("approximated", f"material \"{mtype}\" (LuxRender's older glossy, an Ashikhmin-Shirley "
                          "FresnelBlend) is read as the coated diffuse of pbrt's substrate; LuxRender output writes "
                          "it as glossy (Schlick coating)", d.loc, "note")
            ks = v(ps, "Ks", RGB(1.0, 1.0, 1.0))
            index = v(ps, "index", 0.0, "float")
            # Ks is the coat's normal-incidence reflectance (Schlick's F0); the
            # canonical coat is an eta with a specular ratio (luxcore/semantics.py
            # coat_from_ks: the LuxCore reader's convention, exact both ways)
            if isinstance(index, T.TextureRef):
                self.warn("approximated", "glossy \"index\" texture: read as index 1.5", d.loc)
                eta, ks = 1.5, 1.0
            elif index > 0:
                eta, ks = index, 1.0
            elif isinstance(ks, (int, float, RGB)):
                eta, ks = coat_from_ks(ks)
            else:
                eta = 1.5
                self.warn("approximated", "glossy: a textured Ks becomes a specular scale over index 1.5", d.loc)
            for absorb in ("d", "Ka"):
                p = ps.find(absorb, ("float", "color", "texture"))
                if p is not None and not (p.type != "texture" and np.all(np.asarray(p.values, dtype=float) == 0)):
                    self.warn("dropped", f"glossy absorption \"{absorb}\" is not kept by the model", p.loc)
            mb = ps.find("multibounce", ("bool",))
            if mb is not None and mb.values[0]:
                self.warn("dropped", "glossy \"multibounce\" is not kept by the model", mb.loc)
            ps.bool("separable")
            sigma = v(ps, "sigma", 0.0, "float")
            if sigma != 0.0:
                self.warn("dropped", "glossy Oren-Nayar \"sigma\" is not kept by the model", d.loc)
            return M.CoatedDiffuse(**base, diffuse=v(ps, "Kd", RGB(1.0, 1.0, 1.0)), specular=ks, eta=eta,
                                   roughness=self.roughness(ps, 0.1), thickness=0.0, model="ashikhmin-shirley")
        if mtype in ("glass", "roughglass", "glass2"):
            # glass.cpp / roughglass.cpp: Kr, Kt 1, index 1.5; roughglass
            # roughness 0.001; glass2 takes its index from the Interior volume.
            rough = self.roughness(ps, 0.001) if mtype == "roughglass" else M.Roughness()
            cauchy = v(ps, "cauchyb", 0.0, "float")
            if cauchy != 0.0:
                self.warn("approximated", "glass dispersion (\"cauchyb\") is not kept; index only", d.loc)
            self._thin_film(ps, d)
            ps.bool("dispersion")
            if mtype == "glass2":
                self.glass2_materials.add(name)
                return M.Dielectric(**base, eta=1.0, thin=ps.bool("architectural", False))
            return M.Dielectric(**base, eta=v(ps, "index", 1.5, "float"), roughness=rough,
                                thin=ps.bool("architectural", False),
                                reflectance=v(ps, "Kr", 1.0), transmittance=v(ps, "Kt", 1.0))
        if mtype == "mirror":  # mirror.cpp: Kr 1
            self._thin_film(ps, d)
            return M.Conductor(**base, reflectance=v(ps, "Kr", RGB(1.0, 1.0, 1.0)))
        if mtype == "metal":  # metal.cpp: "name" preset (default aluminium) or nk "filename"
            name_p = ps.find("filename", ("string",)) or ps.find("name", ("string",))
            metal = name_p.values[0] if name_p is not None else "aluminium"
            rough = self.roughness(ps, 0.1)
            if metal in METAL_PRESETS:
                el = METAL_PRESETS[metal]
                return M.Conductor(**base, eta=NamedSpectrum(f"metal-{el}-eta"), k=NamedSpectrum(f"metal-{el}-k"),
                                   roughness=rough)
            eta_k = self._nk_file(metal, name_p)
            if eta_k is None:
                self.warn("approximated", f"metal \"{metal}\" is neither a LuxRender preset nor a readable nk file; "
                          "LuxRender uses aluminium", name_p.loc if name_p else d.loc)
                return M.Conductor(**base, eta=NamedSpectrum("metal-Al-eta"), k=NamedSpectrum("metal-Al-k"),
                                   roughness=rough)
            return M.Conductor(**base, eta=eta_k[0], k=eta_k[1], roughness=rough)
        if mtype == "metal2":  # metal2.cpp: a fresnel texture (default a constant index 5)
            rough = self.roughness(ps, 0.1)
            p = ps.find("fresnel", ("texture", "float"))
            if p is None or p.type == "float":
                n = 5.0 if p is None else float(p.values[0])
                return M.Conductor(**base, eta=n, k=0.0, roughness=rough)
            fr = self.fresnel.get(p.values[0])
            if fr is None:
                raise SceneError(f"undefined fresnel texture '{p.values[0]}'", p.loc)
            if fr.kind == "color":
                return M.Conductor(**base, reflectance=fr.value, roughness=rough)
            if fr.kind == "metal":
                return M.Conductor(**base, eta=fr.value[0], k=fr.value[1], roughness=rough)
            return M.Conductor(**base, eta=fr.value, k=0.0, roughness=rough)
        if mtype == "mattetranslucent":  # mattetranslucent.cpp: Kr, Kt 1, sigma 0
            if v(ps, "sigma", 0.0, "float") != 0.0:
                self.warn("dropped", "mattetranslucent Oren-Nayar \"sigma\" is not kept by the model", d.loc)
            # MultiBSDF of Kr/pi reflection and Kt/pi transmission, both clamped to
            # [0, 1]; energyconserving (false) makes T = Kt (1 - Kr)
            kr, kt = v(ps, "Kr", RGB(1.0, 1.0, 1.0)), v(ps, "Kt", RGB(1.0, 1.0, 1.0))
            if ps.bool("energyconserving", False):
                t = energy_conserving_transmittance(constant_of(kr, self.scene.textures),
                                                    constant_of(kt, self.scene.textures))
                if t is None:
                    self.warn("approximated", "mattetranslucent \"energyconserving\" with a texture is not kept "
                              "(the transmittance is Kt, not Kt (1 - Kr))", d.loc)
                kt = kt if t is None else t
            return M.DiffuseTransmission(**base, reflectance=kr, transmittance=kt)
        if mtype == "mix":  # mixmaterial.cpp: amount (0.5) weights namedmaterial2
            a = self._named(ps, "namedmaterial1", d)
            b = self._named(ps, "namedmaterial2", d)
            return M.Mix(**base, materials=(a, b), amount=v(ps, "amount", 0.5, "float"))
        if mtype == "doubleside":  # doubleside.cpp
            front = self._named(ps, "frontnamedmaterial", d)
            back = self._named(ps, "backnamedmaterial", d) if ps.has("backnamedmaterial") else None
            ps.bool("usefrontforfront")
            ps.bool("usefrontforback")
            return M.TwoSided(**base, front=front, back=back)
        if mtype in ("null", "none", ""):
            return M.Interface(**base)
        if mtype in KEPT_MATERIALS:
            self._check_kept(mtype, ps, d)
        params = keep_rest(ps)
        if mtype not in KEPT_MATERIALS:
            self.warn("unknown-type", f"material \"{mtype}\" is not a LuxRender v1 material; kept as unknown", d.loc)
        return M.Unknown(**base, type=mtype, source_format=FORMAT, params=params)

    def _check_kept(self, mtype: str, ps: ParamSet, d: Directive) -> None:
        """A material kept in LuxRender's vocabulary: parameters its
        renderer source does not read are reported (and not kept), named
        materials must exist (materials/glossy2.cpp: "Base material for
        glossycoating is incorrect"; layeredmaterial.cpp)."""
        known = shared.luxrender_names(mtype)
        for p in ps:
            if not p.looked_up and p.name not in known:
                p.looked_up = True
                self.warn("unused-parameter", f"parameter {p.decl} is not used by LuxRender's {mtype} "
                          "(not kept)", p.loc)
        refs = (["basematerial"] if mtype == "glossycoating" else []) + \
            [f"namedmaterial{i}" for i in range(1, 5) if mtype == "layered" and ps.has(f"namedmaterial{i}")]
        for ref in refs:
            self._named(ps, ref, d)
            ps.find(ref, ("string",)).looked_up = False  # kept by keep_rest

    def _thin_film(self, ps, d):
        """glass.cpp, mirror.cpp, shinymetal.cpp: "film" (nm) and
        "filmindex" add thin-film interference, which the model has not."""
        if self.value(ps, "film", 0.0, "float") != 0.0:
            self.warn("dropped", "thin film (\"film\") is not kept by the model", d.loc)
        self.value(ps, "filmindex", None, "float")

    def _nk_file(self, name, p):
        """A LuxRender nk file: lines of ``wavelength n k`` (metal.cpp
        IORFromFile; '#' comments). None when it is not one."""
        full = self._resolve(name)
        if not os.path.exists(full):
            return None
        try:
            with open(full, encoding="utf-8") as f:
                rows = [ln.split("#", 1)[0].split() for ln in f]
            rows = [[float(x) for x in r] for r in rows if r]
        except (OSError, ValueError):
            return None
        if not rows or any(len(r) != 3 for r in rows):
            return None
        self.scene.source_files.append(full)
        wl = tuple(r[0] for r in rows)
        return (SampledSpectrum(wl, tuple(r[1] for r in rows)), SampledSpectrum(wl, tuple(r[2] for r in rows)))

    # --------------------------------------------------------------- textures

    def texture(self, d: Directive):
        name, kind, cls = d.args
        ps = d.params
        if kind == "fresnel":
            self._fresnel(name, cls, ps, d)
            return
        if kind == "color":
            kind = "spectrum"
        if kind not in ("float", "spectrum"):
            raise SceneError(f"Texture \"{name}\": type must be \"float\", \"color\" or \"fresnel\", got \"{d.args[1]}\"",
                             d.loc)
        key = name if not any(k[1] == name for k in self.tex_keys) else f"{name}@{kind}"
        v = lambda n, dflt, k=kind: self.value(ps, n, dflt, k)  # noqa: E731
        if cls == "imagemap":  # textures/imagemap.cpp: gamma 1, gain 1, filtertype bilinear
            fn = ps.string("filename")
            if fn is None:
                raise SceneError(f"Texture \"{name}\": imagemap needs \"string filename\"", d.loc)
            full = self._resolve(fn)
            if not os.path.exists(full):
                self.warn("missing-file", f"image texture file not found: '{fn}'", ps.find("filename").loc)
            else:
                self.scene.source_files.append(full)
            gamma = ps.float("gamma", 1.0)
            channel = ps.string("channel", "mean")
            if kind == "float" and channel != "mean":
                self.warn("approximated", f"imagemap channel \"{channel}\" is read as the mean", d.loc)
            ps.int("discardmipmaps")
            tex = T.ImageTexture(key, kind, filename=fn, encoding="linear" if gamma == 1.0 else f"gamma {gamma:g}",
                                 mapping=self._mapping(ps, flip_v=True),
                                 filter=FILTERS.get(ps.string("filtertype", "bilinear"), "bilinear"),
                                 wrap=ps.string("wrap", "repeat"), scale=ps.float("gain", 1.0),
                                 max_anisotropy=ps.float("maxanisotropy", 8.0))
        elif cls == "constant":
            tex = T.ConstantTexture(key, kind, value=v("value", 1.0))
        elif cls == "scale":  # textures/scale.cpp: tex1 * tex2
            tex = T.ScaleTexture(key, kind, tex=v("tex1", 1.0), scale=v("tex2", 1.0))
        elif cls == "mix":  # textures/mix.cpp: amount weights tex2
            tex = T.MixTexture(key, kind, tex1=v("tex1", 0.0), tex2=v("tex2", 1.0), amount=v("amount", 0.5, "float"))
        elif cls == "checkerboard":
            dim = ps.int("dimension", 2)
            tex = T.CheckerboardTexture(key, kind, tex1=v("tex1", 1.0), tex2=v("tex2", 0.0), dimension=dim,
                                        mapping=self._mapping(ps, flip_v=False))
            ps.string("aamode")
        elif cls == "blackbody":  # textures/blackbody.cpp; read as peak-normalised (not checked)
            tex = T.ConstantTexture(key, kind, value=Blackbody(ps.float("temperature", 6500.0), "peak"))
        elif cls == "densitygrid" and kind == "float":
            self.density_grids[key] = self._densitygrid(name, ps, d)
            tex = T.ProceduralTexture(key, kind, type=cls, source_format=FORMAT, params={})
        elif proc.spec_of(FORMAT, cls) is not None:
            tex = self._procedural(key, kind, cls, ps)
        else:
            params = keep_rest(ps)
            tex = T.ProceduralTexture(key, kind, type=cls, source_format=FORMAT, params=params)
        self.tex_keys[(kind, name)] = key
        self.scene.textures[key] = tex

    def _procedural(self, key: str, kind: str, cls: str, ps: ParamSet) -> T.ProceduralTexture:
        """fbm, marble, dots, ... with parsed values (passes/procedural.py)."""
        spec = proc.spec_of(FORMAT, cls)
        # marble's "float scale" and the mapping's "vector scale" share a name
        # (lux ParamSet looks up by type): the vectors are taken out first
        vecs = {}
        for name in ("scale", "rotate", "translate"):
            for p in ps.params:
                if p.name == name and p.type == "vector" and spec.solid:
                    p.looked_up = True
                    vecs[name] = [float(c) for c in p.values[:3]]
        ps = ParamSet([p for p in ps.params if not (p.looked_up and p.type == "vector" and p.name in vecs)])
        params = {}
        for sp in spec.params:
            name = proc.param_name(sp, FORMAT)
            if sp.kind == "int":
                params[name] = ps.int(name, proc.param_default(sp, FORMAT))
            elif sp.kind == "float":
                params[name] = ps.float(name, proc.param_default(sp, FORMAT))
            else:
                params[name] = self.value(ps, name, proc.param_default(sp, FORMAT), kind)
        if not spec.solid:
            mapping = self._mapping(ps, flip_v=False)
        else:
            # core/texture.cpp TextureMapping3D::Create: world-to-texture is the CTM
            # itself, then Apply3DTextureMappingOptions: S(1/scale) Rx Ry Rz T(-translate)
            w2t = self.gs.ctm[0].copy()
            if "scale" in vecs:
                w2t = w2t @ X.scale(*(1.0 / c for c in vecs["scale"]))
            for axis, angle in zip(np.eye(3), vecs.get("rotate", ())):
                w2t = w2t @ X.rotate(angle, *axis)
            if "translate" in vecs:
                w2t = w2t @ X.translate(*(-c for c in vecs["translate"]))
            mapping = proc.solid_mapping(w2t)
            coords = ps.string("coordinates", "global")
            mapping.kind = {"global": "3d", "local": "local3d", "uv": "uv3d"}.get(coords, "3d")
            if coords not in ("global", "local", "uv"):
                self.warn("approximated", f"texture \"{key}\": coordinates \"{coords}\" read as \"global\"",
                          ps.find("coordinates").loc)
        params.update(keep_rest(ps))
        return T.ProceduralTexture(key, kind, type=cls, source_format=FORMAT, params=params, mapping=mapping)

    def _fresnel(self, name, cls, ps, d):
        if cls == "fresnelcolor":  # textures/fresnelcolor.cpp: Kr 0.5
            self.fresnel[name] = _Fresnel("color", self.value(ps, "Kr", RGB(0.5, 0.5, 0.5)))
        elif cls in ("fresnelname", "preset"):
            p = ps.find("filename", ("string",)) or ps.find("name", ("string",))
            metal = p.values[0] if p is not None else "aluminium"
            if metal in METAL_PRESETS:
                el = METAL_PRESETS[metal]
                self.fresnel[name] = _Fresnel("metal", (NamedSpectrum(f"metal-{el}-eta"), NamedSpectrum(f"metal-{el}-k")))
            else:
                nk = self._nk_file(metal, p)
                if nk is None:
                    self.warn("approximated", f"fresnel \"{metal}\" unreadable; aluminium used", d.loc)
                    nk = (NamedSpectrum("metal-Al-eta"), NamedSpectrum("metal-Al-k"))
                self.fresnel[name] = _Fresnel("metal", nk)
        elif cls == "constant":
            self.fresnel[name] = _Fresnel("ior", ps.float("value", 1.5))
        else:
            self.warn("unsupported", f"fresnel texture \"{cls}\" is read as index 1.5", d.loc)
            for p in ps:
                p.looked_up = True
            self.fresnel[name] = _Fresnel("ior", 1.5)

    def _mapping(self, ps: ParamSet, flip_v: bool) -> T.UVMapping:
        kind = ps.string("mapping", "uv")
        su, sv = ps.float("uscale", 1.0), ps.float("vscale", 1.0)
        du, dv = ps.float("udelta", 0.0), ps.float("vdelta", 0.0)
        if kind == "uv" and flip_v:
            sv, dv = -sv, 1.0 - dv
        m = T.UVMapping(kind=kind, su=su, sv=sv, du=du, dv=dv)
        if kind == "planar":
            for axis in ("v1", "v2"):
                a = ps.vectors(axis, ("vector",), 3)
                if a is not None:
                    setattr(m, axis, tuple(float(x) for x in a[0]))
        if kind != "uv":
            m.transform = np.linalg.inv(self.gs.ctm[0])
        return m

    # ----------------------------------------------------------------- lights

    def _emitted(self, ps: ParamSet, default_power: float, default_eff: float, what: str):
        """(colour, scale, power) of a LuxRender light: L times gain, and
        P*eff when both are > 0 (the colour then divided by its Y)."""
        p = ps.find("L", ("color", "texture"))
        le, extra = RGB(1.0, 1.0, 1.0), 1.0
        if p is not None:
            if p.type == "color":
                le = self.colour(p)
            else:
                tex = self.scene.textures.get(self.tex_key(p.values[0], "spectrum", p))
                if isinstance(tex, T.ConstantTexture) and not isinstance(tex.value, T.TextureRef):
                    le = tex.value
                else:
                    self.warn("approximated", f"{what} \"L\" texture \"{p.values[0]}\" is not constant; white used", p.loc)
        if isinstance(le, Blackbody):  # canonical light spectra are luminance-normalised (lights.py)
            le, extra = Blackbody(le.kelvin, "luminance"), blackbody_peak_over_luminance(le.kelvin)
        gain = ps.float("gain", 1.0)
        power = ps.float("power", default_power) * ps.float("efficacy", default_eff)
        if power > 0:
            y = 1.0 if isinstance(le, Blackbody) else rgb_luminance(le) if isinstance(le, RGB) else float(le)
            if y > 0:
                le = le.scaled(1 / y) if isinstance(le, RGB) else (le if isinstance(le, Blackbody) else 1.0)
                return le, gain, power
        return le, gain * extra, None

    def _drop(self, ps: ParamSet, names: tuple, d: Directive):
        for n in names:
            p = ps.find(n)
            if p is not None:
                self.warn("dropped", f"{d.args[0]} light \"{n}\" is not kept by the model", p.loc)

    def light(self, d: Directive):
        ltype = d.args[0]
        ps = d.params
        m0 = self.gs.ctm[0].copy()
        ps.int("nsamples")  # a sampling hint, not a property of the light
        if ltype == "point":  # lights/pointlight.cpp: from, power/efficacy 0
            le, sc, pw = self._emitted(ps, 0.0, 0.0, "point light")
            frm = ps.point3("from", np.zeros(3)) if ps.has("from") else np.zeros(3)
            self._drop(ps, ("iesname", "mapname"), d)
            self.scene.lights.append(L.PointLight(transform=m0 @ X.translate(*frm), intensity=le, scale=sc, power=pw))
        elif ltype == "spot":  # lights/spot.cpp: cone 30, delta 5, from (0,0,0) to (0,0,1)
            le, sc, pw = self._emitted(ps, 0.0, 0.0, "spot light")
            frm = ps.point3("from", np.zeros(3)) if ps.has("from") else np.zeros(3)
            to = ps.point3("to", np.array([0.0, 0.0, 1.0])) if ps.has("to") else np.array([0.0, 0.0, 1.0])
            self.scene.lights.append(L.SpotLight(transform=m0 @ _frame_from(frm, to, d), intensity=le, scale=sc, power=pw,
                                                 cone_angle=ps.float("coneangle", 30.0),
                                                 cone_delta=ps.float("conedeltaangle", 5.0),
                                                 falloff="quartic"))  # spot.cpp keeps pbrt-v1's quartic falloff
        elif ltype == "distant":  # lights/distant.cpp: light travels from -> to
            le, sc, _ = self._emitted(ps, 0.0, 0.0, "distant light")
            frm = ps.point3("from", np.zeros(3)) if ps.has("from") else np.zeros(3)
            to = ps.point3("to", np.array([0.0, 0.0, 1.0])) if ps.has("to") else np.array([0.0, 0.0, 1.0])
            theta = ps.float("theta", 0.0)
            if theta:
                self.warn("approximated", "distant light \"theta\" (a cone of directions) is read as 0", d.loc)
            self.scene.lights.append(L.DistantLight(transform=m0 @ _frame_from(frm, to, d), irradiance=le, scale=sc))
        elif ltype in ("infinite", "infinitesample"):  # lights/infinite.cpp: gamma 1, gain 1
            p = ps.find("L", ("color",))
            le = self.colour(p) if p is not None else RGB(1.0, 1.0, 1.0)
            fn = ps.string("mapname")
            mapping = ps.string("mapping", "latlong")
            if fn and mapping != "latlong":
                self.warn("unsupported", f"infinite light mapping \"{mapping}\" is read as latlong", d.loc)
            if fn:
                full = self._resolve(fn)
                if os.path.exists(full):
                    self.scene.source_files.append(full)
                else:
                    self.warn("missing-file", f"environment map not found: '{fn}'", ps.find("mapname").loc)
            gamma = ps.float("gamma", 1.0)
            self.scene.lights.append(L.EnvironmentLight(transform=m0, radiance=le, scale=ps.float("gain", 1.0),
                                                        filename=fn or None, mapping="equirect",
                                                        encoding="linear" if gamma == 1.0 else f"gamma {gamma:g}"))
        elif ltype in ("sun", "sky", "sky2", "sunsky", "sunsky2"):
            self._sun_sky(ltype, ps, m0, d)
        else:
            params = keep_rest(ps)
            self.warn("unknown-type", f"light \"{ltype}\" has no canonical type; kept as unknown", d.loc)
            self.scene.lights.append(L.UnknownLight(transform=m0, type=ltype, source_format=FORMAT, params=params))

    def _sun_sky(self, ltype, ps, m0, d):
        """sun (lights/sun.cpp), sky (sky.cpp, Preetham), sky2 (sky2.cpp,
        Hosek-Wilkie); sunsky and sunsky2 make a sun and a sky from one
        parameter list (core/context.cpp). sundir points toward the sun."""
        # sun.cpp defaults sundir to (0,0,-1), sky.cpp and sky2.cpp to (0,0,1);
        # sunsky passes one list to both, so a missing sundir differs.
        p = ps.find("sundir", ("vector",))
        gain = ps.float("gain", 1.0)
        turb = ps.float("turbidity", 2.0)

        def world_dir(default):
            v = np.asarray(p.values[:3], dtype=float) if p is not None else np.asarray(default, dtype=float)
            w = m0[:3, :3] @ v
            n = np.linalg.norm(w)
            return tuple(float(x) for x in (w / n if n else w))

        # Units: LuxRender's film is photometric (683 x the CIE integrals), the
        # canonical sun and sky are y-bar weighted mean radiances: gain 1 is
        # scale PREETHAM_NITS_PER_UNIT for sun and sky, LUXCORE_SKY2_SCALE for
        # sky2's spectral Hosek-Wilkie model (assets/sky.py, Units).
        from ...assets.sky import LUXCORE_SKY2_SCALE, PREETHAM_NITS_PER_UNIT
        if ltype in ("sun", "sunsky", "sunsky2"):
            default_dir = (0, 0, -1)  # sun.cpp, also inside sunsky (which gives the sky (0,0,1))
            self.scene.lights.append(L.SunLight(transform=m0, scale=gain * PREETHAM_NITS_PER_UNIT,
                                                direction=world_dir(default_dir),
                                                turbidity=turb, size=ps.float("relsize", 1.0), model="preetham"))
        if ltype in ("sky", "sky2", "sunsky", "sunsky2"):
            extra = {}
            if ltype in ("sky", "sunsky"):
                for n in ("horizonbrightness", "horizonsize", "sunhalobrightness", "sunhalosize", "backscattering"):
                    val = ps.float(n)
                    if val is not None:
                        extra[f"luxrender:{n}"] = val
            model = "hosek-wilkie" if ltype in ("sky2", "sunsky2") else "preetham"
            up = m0[:3, :3] @ np.array([0.0, 0.0, 1.0])
            up = tuple(float(x) for x in up / (np.linalg.norm(up) or 1.0))
            # lux lights/sky.cpp and sky2.cpp clamp the view angle at the
            # horizon, so the sky below it repeats the horizon colour
            # (not black, unlike Mitsuba 3's sunsky).
            unit = LUXCORE_SKY2_SCALE if model == "hosek-wilkie" else PREETHAM_NITS_PER_UNIT
            self.scene.lights.append(L.SkyLight(transform=m0, scale=gain * unit, direction=world_dir((0, 0, 1)), turbidity=turb,
                                                up=up, model=model, params=extra, below_horizon="horizon"))

    def area_emission(self, ps: ParamSet, d: Directive) -> L.AreaEmission:
        if d.args[0] != "area":
            raise SceneError(f"AreaLightSource: unknown type \"{d.args[0]}\" (LuxRender has \"area\")", d.loc)
        ps.int("nsamples")
        # lights/area.cpp: power 100, efficacy 17 by default.
        le, sc, pw = self._emitted(ps, 100.0, 17.0, "area light")
        for n in ("iesname", "mapname"):
            p = ps.find(n, ("string",))
            if p is not None:
                self.warn("dropped", f"area light \"{n}\" (an emission profile) is not kept by the model", p.loc)
        return L.AreaEmission(radiance=le, scale=sc, power=pw)

    # ----------------------------------------------------------------- shapes

    def shape(self, d: Directive, portal=False):
        stype = d.args[0]
        ps = d.params
        m0, m1 = self._transforms()
        common = dict(transform=m0, transform_end=m1, material=self.gs.material or self._default_material(),
                      reverse_orientation=self.gs.reverse)
        if self.gs.interior is not None or self.gs.exterior is not None:
            common["media"] = S.MediumInterface(self.gs.interior, self.gs.exterior)
        if self.gs.area_light is not None and not portal:
            common["emission"] = self.area_emission(*self.gs.area_light)
        ps.string("name")
        if stype in ("sphere", "disk", "cylinder"):
            shape = quadric(stype, ps, common)
        elif stype in ("trianglemesh", "mesh"):
            shape = self._mesh(stype, ps, d, common)
        elif stype == "plymesh":
            fn = ps.string("filename")
            if fn is None:
                raise SceneError("plymesh: needs \"string filename\"", d.loc)
            mesh = self._ply_mesh(fn, ps.find("filename").loc)
            if ps.bool("smooth", False):
                self.warn("dropped", "plymesh \"smooth\" (computed vertex normals) is not kept", d.loc, "note")
            self._subdiv_params(ps, d)
            shape = S.TriangleMesh(**common, mesh=mesh)
        elif stype == "hairfile":
            shape = self._hairfile(ps, d, common)
        elif stype == "loopsubdiv":  # shapes/loopsubdiv.cpp: nlevels 3
            idx, pts = ps.ints("indices"), ps.vectors("P", ("point",), 3)
            if idx is None or pts is None:
                raise SceneError("loopsubdiv: needs \"integer indices\" and \"point P\"", d.loc)
            shape = S.SubdivisionSurface(**common, mesh=S.MeshData(pts, tri_indices(idx, len(pts), d)),
                                         levels=ps.int("nlevels", 3))
        else:
            params = keep_rest(ps)
            self.warn("unknown-type", f"shape \"{stype}\" has no canonical type; kept as unknown", d.loc)
            shape = S.UnknownShape(**common, type=stype, source_format=FORMAT, params=params)
        if portal:
            self.warn("dropped", "PortalShape (a sampling portal for the environment light) is not kept", d.loc, "note")
            return
        if shape.material in self.glass2_materials and shape.media is not None:
            self.glass2_shapes.append(shape)
        (self.current_group.shapes if self.current_group is not None else self.scene.shapes).append(shape)

    def _hairfile(self, ps: ParamSet, d: Directive, common: dict) -> S.Curves:
        """shapes/hairfile.cpp (facts in formats/luxrender/hairfile.py)."""
        from ...assets.curves import read_cyhair
        from .hairfile import MESHING, TESSELLATIONS, curves_from_hair
        fp = ps.find("filename", ("string",))
        if fp is None:
            raise SceneError("hairfile: needs \"string filename\"", d.loc)
        full = self._resolve(fp.values[0])
        if not os.path.exists(full):
            raise SceneError(f"hairfile: hair file not found: '{fp.values[0]}'", fp.loc)
        try:
            data = read_cyhair(full, f"hair file '{fp.values[0]}'")
        except SceneError as e:
            raise SceneError(e.message, fp.loc) from None
        self.scene.source_files.append(full)
        tess = ps.string("tesseltype", "ribbon")
        if tess not in TESSELLATIONS:
            self.warn("invalid-value", f"hairfile: tessellation type '{tess}' unknown; \"ribbon\" used (as "
                      "LuxRender does)", ps.find("tesseltype").loc)
            tess = "ribbon"
        for key, kind in MESHING.items():
            ps.find(key, (kind,))  # how finely or fast the same curves are meshed
        camera_pos = ps.find("camerapos", ("point",))
        if not tess.startswith("solid"):
            self.warn("approximated", "hairfile: ribbons (flat strips turned once towards \"camerapos\" or an "
                      "arbitrary axis) read as ray-facing flat curves", (camera_pos or d).loc)
        ps.float("gamma")  # decodes the file's colours, which are not kept (below)
        curves, coloured = curves_from_hair(data, tess, common)
        if coloured:
            self.warn("dropped", "hairfile: per-point colours and transparency of the strands are not kept", fp.loc)
        return curves

    def _default_material(self) -> str:
        """A shape without a material gets a default matte (core/context.cpp
        Shape: MakeMaterial("matte"), so Kd 0.9)."""
        name = "luxrender-default"
        if name not in self.scene.materials:
            self.scene.materials[name] = M.Diffuse(name=name, reflectance=RGB(0.9, 0.9, 0.9))
        return name

    def _mesh(self, stype, ps, d, common):
        """shapes/mesh.cpp: "triindices" (trianglemesh also "indices") and
        "quadindices" (split along 0-2), P, N, uv."""
        pts = ps.vectors("P", ("point",), 3)
        if pts is None:
            raise SceneError(f"{stype}: needs \"point P\"", d.loc)
        tris = ps.ints("triindices")
        if tris is None:
            tris = ps.ints("indices")
        quads = ps.ints("quadindices")
        parts = []
        if tris is not None:
            parts.append(tri_indices(tris, len(pts), d))
        if quads is not None:
            if quads.size % 4:
                raise SceneError(f"{stype}: {quads.size} quad indices is not a multiple of 4", d.loc)
            q = quads.reshape(-1, 4)
            parts.append(tri_indices(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).ravel(), len(pts), d))
        if not parts:
            if len(pts) != 3:
                raise SceneError(f"{stype}: needs \"integer indices\" (or triindices/quadindices)", d.loc)
            parts.append(np.arange(3).reshape(1, 3))
        normals = ps.vectors("N", ("normal",), 3)
        uv = None
        for n in ("uv", "st"):
            p = ps.find(n, ("float",))
            if p is not None:
                a = np.asarray(p.values, dtype=np.float64)
                if a.size != 2 * len(pts):
                    raise SceneError(f"parameter {p.decl}: {a.size} values for {len(pts)} points", p.loc)
                uv = a.reshape(-1, 2)
                break
        if normals is not None and len(normals) != len(pts):
            raise SceneError(f"{stype}: N has {len(normals)} entries for {len(pts)} points", d.loc)
        ps.string("acceltype")
        ps.string("tritype")
        ps.string("quadtype")
        ps.bool("generatetangents")
        levels = self._subdiv_params(ps, d)
        mesh = S.MeshData(pts, np.concatenate(parts), normals, uv)
        if levels:
            return S.SubdivisionSurface(**common, mesh=mesh, levels=levels)
        return S.TriangleMesh(**common, mesh=mesh)

    def _subdiv_params(self, ps, d) -> int:
        """The mesh subdivision of shapes/mesh.cpp (loop scheme); displacement
        maps are not kept."""
        levels = ps.int("nsubdivlevels", 0)
        scheme = ps.string("subdivscheme", "loop")
        if levels and scheme != "loop":
            self.warn("approximated", f"subdivision scheme \"{scheme}\" read as loop", d.loc)
        if ps.has("displacementmap"):
            self.warn("dropped", "mesh \"displacementmap\" is not kept by the model", ps.find("displacementmap").loc)
        for n in ("dmscale", "dmoffset"):
            ps.float(n)
        for n in ("dmnormalsmooth", "dmsharpboundary", "dmnormalsplit"):
            ps.bool(n)
        return levels

    # ------------------------------------------------------------ render opts

    def camera(self, d: Directive):
        ps = d.params
        ctype = d.args[0]
        try:
            cam_to_world = np.linalg.inv(self.gs.ctm[0])
        except np.linalg.LinAlgError:
            raise SceneError("Camera: the current transform is singular", d.loc) from None
        self.named_cs["camera"] = [self.gs.ctm[0].copy(), self.gs.ctm[1].copy()]
        c = cam.Camera(fov=90.0, fov_axis="smaller", medium=self.gs.exterior)
        c.shutter_open = ps.float("shutteropen", 0.0)
        c.shutter_close = ps.float("shutterclose", 1.0)
        c.near_clip = ps.float("hither")
        c.far_clip = ps.float("yon")
        sw = window(ps, "screenwindow", "Camera")
        if sw is not None:
            x0, x1, y0, y1 = sw
            # A mirrored window is a mirrored camera: fold it into the transform.
            if x0 > x1:
                cam_to_world = cam_to_world @ np.diag([-1.0, 1.0, 1.0, 1.0])
                x0, x1 = -x0, -x1
            if y0 > y1:
                cam_to_world = cam_to_world @ np.diag([1.0, -1.0, 1.0, 1.0])
                y0, y1 = -y0, -y1
            c.screen_window = (x0, x1, y0, y1)
        c.frame_aspect_ratio = ps.float("frameaspectratio")
        c.transform = cam_to_world
        if ctype in ("perspective", "orthographic"):
            c.projection = ctype
            c.lens_radius = ps.float("lensradius", 0.0)
            c.focus_distance = ps.float("focaldistance", 1e30)
            if ctype == "perspective":
                c.fov = ps.float("fov", 90.0)
            if ps.bool("autofocus", False):
                self.warn("dropped", "camera \"autofocus\" is not kept by the model", d.loc)
            for n in ("blades", "power"):
                ps.int(n)
            for n in ("distribution", "shutterdistribution"):
                ps.string(n)
        elif ctype == "environment":
            c.projection = "spherical"
            c.params["mapping"] = "equirect"
        elif ctype == "realistic":
            c.projection = "realistic"
            c.params.update(keep_rest(ps, "luxrender:"))
        else:
            raise SceneError(f"Camera: unknown type \"{ctype}\"", d.loc)
        self.scene.options.camera = c

    def film(self, d: Directive):
        ps = d.params
        f = self.scene.options.film
        if d.args[0] != "fleximage":
            self.warn("approximated", f"film \"{d.args[0]}\" read as fleximage", d.loc)
        f.width = ps.int("xresolution", 800)
        f.height = ps.int("yresolution", 600)
        f.filename = ps.string("filename", "luxout")
        crop = ps.floats("cropwindow")
        if crop is not None and len(crop) == 4:
            f.crop = tuple(float(x) for x in crop)
        spp = ps.int("haltspp")
        if spp is not None and spp > 0:
            self.scene.options.sampler.spp = spp
            self.halt_spp = True
        halttime = ps.int("halttime")
        if halttime:
            self.scene.options.params["luxrender:halttime"] = halttime
        # Tone mapping and display gamma: kept for the .lxs writer; the model's
        # film is linear, so other targets write linear pixel values.
        kernel = ps.string("tonemapkernel", "autolinear")
        kept = {"tonemapkernel": kernel}
        for p in ps:
            if p.name.startswith(kernel + "_") or p.name in ("gamma", "cameraresponse"):
                p.looked_up = True
                kept[p.name] = plain(p.values)[0] if len(p.values) == 1 else plain(p.values)
        for k, val in sorted(kept.items()):
            f.params[f"luxrender:{k}"] = val
        if kernel == "linear":
            f.exposure = linear_tonemap_factor(kept)
        if kernel != "linear":
            self.warn("approximated", f"tone mapping \"{kernel}\" is kept for LuxRender only; other targets get linear "
                      "values", ps.find("tonemapkernel").loc if ps.has("tonemapkernel") else d.loc, "note")

    def pixel_filter(self, d: Directive):
        # filters/*.cpp (pbrt-v1's): xwidth/ywidth are radii; box 0.5,
        # others 2, sinc 4; gaussian alpha 2; mitchell B = C = 1/3.
        ps = d.params
        kind = d.args[0]
        dflt = {"box": 0.5, "sinc": 4.0}.get(kind, 2.0)
        radius = (ps.float("xwidth", dflt), ps.float("ywidth", dflt))
        pf = cam.PixelFilter({"sinc": "lanczos"}.get(kind, kind), radius)
        if kind == "gaussian":
            pf.sigma = 1.0 / math.sqrt(2.0 * ps.float("alpha", 2.0))
        elif kind == "mitchell":
            pf.b, pf.c = ps.float("B", 1 / 3), ps.float("C", 1 / 3)
            if ps.bool("supersample", False):
                self.scene.options.params["luxrender:mitchell_supersample"] = True
        elif kind == "sinc":
            pf.tau = ps.float("tau", 3.0)
        elif kind not in ("box", "triangle"):
            self.warn("approximated", f"pixel filter \"{kind}\" read as gaussian", d.loc)
            pf.kind = "gaussian"
        self.scene.options.filter = pf

    def sampler(self, d: Directive):
        ps = d.params
        kind = d.args[0]
        s = self.scene.options.sampler
        s.kind = {"random": "independent", "lowdiscrepancy": "sobol", "sobol": "sobol"}.get(kind, "independent")
        if kind in ("metropolis", "erpt"):
            s.params["luxrender:sampler"] = kind
            s.params.update(keep_rest(ps, "luxrender:"))
            self.warn("approximated", f"sampler \"{kind}\" (Metropolis) is read as independent sampling", d.loc, "note")
        elif kind not in ("random", "lowdiscrepancy", "sobol"):
            self.warn("approximated", f"sampler \"{kind}\" read as independent", d.loc)
        n = ps.int("pixelsamples")
        xs, ys = ps.int("xsamples"), ps.int("ysamples")
        if n is None and (xs or ys):
            n = (xs or 1) * (ys or 1)
        if n is not None and not self.halt_spp:
            s.spp = n
        ps.string("pixelsampler")
        ps.bool("noiseaware")

    def integrator(self, d: Directive):
        ps = d.params
        kind = d.args[0]
        i = self.scene.options.integrator
        if kind == "path":  # integrators/path.cpp: maxdepth 16
            i.kind, i.max_depth = "path", ps.int("maxdepth", 16)
            ps.bool("includeenvironment")
            ps.string("lightstrategy")
            ps.string("rrstrategy")
        elif kind == "bidirectional":  # integrators/bidirectional.cpp: eyedepth, lightdepth 8
            i.kind, i.max_depth = "bdpt", ps.int("eyedepth", 8)
            ps.int("lightdepth")
            ps.string("lightstrategy")
        elif kind == "directlighting":  # integrators/directlighting.cpp: maxdepth 5
            i.kind, i.max_depth = "direct", ps.int("maxdepth", 5)
            ps.string("lightstrategy")
        else:
            i.kind = {"sppm": "sppm"}.get(kind, "path")
            i.params["luxrender:surfaceintegrator"] = kind
            i.params.update(keep_rest(ps, "luxrender:"))
            self.warn("approximated", f"surface integrator \"{kind}\" read as {i.kind}", d.loc, "note")

    def volume_integrator(self, d: Directive):
        ps = d.params
        i = self.scene.options.integrator
        i.params["luxrender:volumeintegrator"] = d.args[0]
        st = ps.float("stepsize")
        if st is not None:
            i.params["luxrender:volumeintegrator_stepsize"] = st
        if d.args[0] in ("single", "emission", "multi") and i.kind == "path":
            i.kind = "volpath"

    def volume(self, d: Directive):
        """MakeNamedVolume "name" "type": homogeneous (sigma_a, sigma_s, g
        colours), clear (absorption); both with a "fresnel" index that glass2
        uses (volumes/homogeneous.cpp, clear.cpp)."""
        name, vtype = d.args[0], d.args[1]
        ps = d.params
        fr = ps.find("fresnel", ("float", "texture"))
        if fr is not None:
            if fr.type == "float":
                self.volume_ior[name] = float(fr.values[0])
            else:
                t = self.fresnel.get(fr.values[0])
                self.volume_ior[name] = float(t.value) if t is not None and t.kind == "ior" else 1.5
                if t is None or t.kind != "ior":
                    self.warn("approximated", f"volume \"{name}\" fresnel texture read as index 1.5", fr.loc)
        else:
            self.volume_ior[name] = 1.0002926  # volumes: fresnel defaults to air's index

        def col(n, default):
            p = ps.find(n, ("color", "texture", "float"))
            if p is None:
                return default
            if p.type == "texture":
                t = self.scene.textures.get(self.tex_key(p.values[0], "spectrum", p))
                if isinstance(t, T.ConstantTexture):
                    return t.value
                self.warn("approximated", f"volume \"{n}\" texture is not constant; {default} used", p.loc)
                return default
            return self.colour(p)

        common = dict(name=name, transform=self.gs.ctm[0].copy())
        if vtype == "clear":
            med = MD.HomogeneousMedium(**common, sigma_a=col("absorption", 0.0), sigma_s=0.0)
        elif vtype == "homogeneous":
            g = col("g", 0.0)
            if isinstance(g, RGB):
                if not (g.r == g.g == g.b):
                    self.warn("approximated", "volume \"g\" per channel: the mean is used", d.loc)
                g = (g.r + g.g + g.b) / 3
            med = MD.HomogeneousMedium(**common, sigma_a=col("sigma_a", 1.0), sigma_s=col("sigma_s", 0.0), g=float(g))
        elif vtype == "heterogeneous" and self._grid_volume(name, ps, d, common):
            return
        else:
            params = keep_rest(ps)
            self.warn("unknown-type", f"volume \"{vtype}\" has no canonical type; kept as unknown", d.loc)
            med = MD.UnknownMedium(**common, type=vtype, source_format=FORMAT, params=params)
        self.scene.media[name] = med

    def _densitygrid(self, name: str, ps: ParamSet, d: Directive):
        """textures/densitygrid.h: nx ny nz, "float density" (x fastest),
        wrap; sample i at texture coordinate i / n like LuxCore's (see
        luxcore/densitygrid.py). The 3D mapping (core/texture.cpp
        TextureMapping3D::Create, pbrt-v1's convention): WorldToTexture is the
        CTM of the Texture statement itself, not its inverse, then times
        Scale(1 / scale), RotateX, RotateY, RotateZ (degrees) and
        Translate(-translate) of the mapping options. (pyluxcore's ParseLXS
        inverts the CTM, ignores these options and reads no densitygrid.)"""
        nx, ny, nz = ps.int("nx", 1), ps.int("ny", 1), ps.int("nz", 1)
        dens = ps.floats("density")
        if dens is None or len(dens) != nx * ny * nz:
            raise SceneError(f"Texture \"{name}\": densitygrid needs nx*ny*nz = {nx * ny * nz} \"float density\" values",
                             d.loc)
        coords = ps.string("coordinates", "global")
        if coords != "global":
            self.warn("approximated", f"Texture \"{name}\": densitygrid coordinates \"{coords}\" read as global", d.loc)
        wrap = ps.string("wrap", "repeat")
        if wrap != "clamp":  # canonical grids hold no value outside their box (canonical_grid)
            self.warn("approximated", f"Texture \"{name}\": wrap \"{wrap}\" outside the grid's box (texture space "
                      "0..1) is not kept", d.loc, "note")
        w2t = np.asarray(self.gs.ctm[0], dtype=np.float64).copy()
        opt = {k: ps.vectors(k, ("vector",), 3) for k in ("scale", "rotate", "translate")}
        if opt["scale"] is not None:
            w2t = w2t @ np.diag([*(1.0 / np.asarray(opt["scale"][0], dtype=np.float64)), 1.0])
        if opt["rotate"] is not None:
            for angle, axis in zip(opt["rotate"][0], np.eye(3)):
                w2t = w2t @ X.rotate(float(angle), *axis)
        if opt["translate"] is not None:
            w2t = w2t @ X.translate(*(-np.asarray(opt["translate"][0], dtype=np.float64)))
        from ..luxcore.densitygrid import canonical_grid
        density, p0, p1 = canonical_grid(np.asarray(dens, dtype=np.float32).reshape(nz, ny, nx), wrap)
        return density, p0, p1, w2t

    def _grid_volume(self, name: str, ps: ParamSet, d: Directive, common: dict) -> bool:
        """volumes/heterogeneous.cpp: sigma_a, sigma_s, g textures, "float
        stepsize" (1). A grid medium when sigma_a and sigma_s are constants or
        "mix" colour textures from 0 to a constant with a densitygrid as the
        amount (textures/mix.h: Lerp(amount, tex1, tex2), not clamped, so
        tex2 times the density); False (kept as unknown) otherwise. (A colour
        "scale" of a float texture does not work in LuxRender v1:
        textures/scale.h looks for a float texture named "tex1".)"""
        parts = {}
        for n in ("sigma_a", "sigma_s"):
            p = ps.find(n, ("color", "texture", "float"))
            if p is None or p.type != "texture":
                parts[n] = (None, 0.0 if p is None else self.colour(p), None)
                continue
            key = self.tex_keys.get(("spectrum", p.values[0]))
            tex = self.scene.textures.get(key)
            if not (isinstance(tex, T.MixTexture) and isinstance(tex.amount, T.TextureRef)
                    and tex.amount.name in self.density_grids and constant_zero(tex.tex1)
                    and not isinstance(tex.tex2, T.TextureRef)):
                return False
            parts[n] = (tex.amount.name, tex.tex2, key)
        grids = {g for g, _, _ in parts.values() if g is not None}
        if not grids:
            return False
        grid = parts["sigma_s"][0] or parts["sigma_a"][0]
        if len(grids) > 1:
            self.warn("approximated", f"volume \"{name}\": sigma_a and sigma_s use different grids; the sigma_s grid "
                      "is read for both", d.loc)
        for n, (g, value, _) in parts.items():
            if g is None and value != 0.0 and value != RGB(0, 0, 0):
                self.warn("approximated", f"volume \"{name}\": the constant {n} is read as scaled by the density grid",
                          d.loc)
        gp = ps.find("g", ("color", "float"))
        g = 0.0 if gp is None else self.colour(gp)
        if isinstance(g, RGB):
            if not (g.r == g.g == g.b):
                self.warn("approximated", "volume \"g\" per channel: the mean is used", d.loc)
            g = (g.r + g.g + g.b) / 3
        ps.float("stepsize", 1.0)  # ray-marching step: the medium is the same
        density, p0, p1, w2t = self.density_grids[grid]
        common = dict(common, transform=np.linalg.inv(w2t))
        self.scene.media[name] = MD.GridMedium(**common, sigma_a=parts["sigma_a"][1], sigma_s=parts["sigma_s"][1],
                                               g=float(g), density=density, p0=p0, p1=p1)
        for _, _, key in parts.values():  # the mix and grid textures now live in the medium
            self.scene.textures.pop(key, None)
        self.scene.textures.pop(grid, None)
        return True

    # ------------------------------------------------------------- the driver

    def _check_closed(self):
        if self.motion is not None:
            raise SceneError("MotionBegin without MotionEnd", self.motion[2].loc)
        super()._check_closed()

    def _finish(self):
        self._glass2()
        self._default_window()

    def _default_window(self):
        """A screen window equal to LuxRender's default for the film's aspect
        ratio (cameras/perspective.cpp) is no window."""
        c, f = self.scene.options.camera, self.scene.options.film
        if c.screen_window is None:
            return
        frame = c.frame_aspect_ratio or f.width / f.height
        default = (-frame, frame, -1.0, 1.0) if frame > 1 else (-1.0, 1.0, -1 / frame, 1 / frame)
        if np.allclose(c.screen_window, default, rtol=1e-6, atol=1e-7):
            c.screen_window = None

    def _glass2(self):
        """glass2 takes its index from the volumes on both sides (glass2.cpp)."""
        done: dict[str, float] = {}
        for s in self.glass2_shapes:
            inside = self.volume_ior.get(s.media.inside or "", 1.0)
            outside = self.volume_ior.get(s.media.outside or "", 1.0)
            eta = inside / outside
            mat = self.scene.materials[s.material]
            if s.material in done and abs(done[s.material] - eta) > 1e-6:
                self.diags.add("approximated", f"glass2 material \"{s.material}\" sits between volumes of different "
                               f"indices; {done[s.material]:g} is used everywhere", None, "warning", (FORMAT,))
                continue
            done[s.material] = eta
            mat.eta = eta

    def _d_SearchPath(self, d):
        self.warn("unsupported", "SearchPath is not followed; files are looked up next to the scene", d.loc)

    def _d_WorldEnd(self, d):
        # core/context.cpp ParseEnd: the camera's volume is the exterior of
        # the graphics state at the end of the world block
        if self.gs.exterior is not None:
            self.scene.options.camera.medium = self.gs.exterior

    def _d_Identity(self, d):
        self.gs.ctm = [np.eye(4), np.eye(4)]

    def _d_Transform(self, d):
        m = X.from_pbrt_matrix(d.args[0])
        if self.motion is not None:
            self.motion[1].append(m)
        else:
            self.gs.ctm = [m.copy(), m.copy()]

    def _d_CoordSysTransform(self, d):
        cs = self.named_cs.get(d.args[0])
        if cs is None:
            self.warn("undefined-reference", f"coordinate system \"{d.args[0]}\" is not defined; ignored", d.loc)
            return
        self.gs.ctm = [m.copy() for m in cs]

    def _d_MotionBegin(self, d):
        # core/context.cpp: the transforms of the block are keyframes at the
        # given times, combined with the CTM at MotionEnd.
        if self.motion is not None:
            raise SceneError("MotionBegin inside a motion block", d.loc)
        self.motion = (d.args[0], [], d)

    def _d_MotionEnd(self, d):
        if self.motion is None:
            raise SceneError("MotionEnd without MotionBegin", d.loc)
        times, mats, begin = self.motion
        self.motion = None
        if len(mats) != len(times) or len(times) < 1:
            raise SceneError(f"motion block: {len(times)} times but {len(mats)} transforms", begin.loc)
        if len(times) > 2:
            self.warn("approximated", f"motion block with {len(times)} keyframes: first and last kept", begin.loc)
        self.gs.ctm = [self.gs.ctm[0] @ mats[0], self.gs.ctm[1] @ mats[-1]]
        self.scene.options.transform_times = (float(times[0]), float(times[-1]))

    def _d_SurfaceIntegrator(self, d):
        self._render_option(d)
        self.integrator(d)

    def _d_VolumeIntegrator(self, d):
        self._render_option(d)
        self.volume_integrator(d)

    def _d_Accelerator(self, d):
        self._render_option(d)
        self.warn("dropped", f"Accelerator \"{d.args[0]}\" and its settings are not kept (a speed setting)", d.loc, "note")
        for p in d.params:
            p.looked_up = True

    def _d_Renderer(self, d):
        self._render_option(d)
        self.scene.options.params["luxrender:renderer"] = d.args[0]
        for p in d.params:
            p.looked_up = True
            self.scene.options.params[f"luxrender:renderer:{p.type} {p.name}"] = plain(p.values)

    def _d_MakeNamedVolume(self, d):
        self._world_only(d)
        self.volume(d)

    def _d_Volume(self, d):
        self.warn("unsupported", f"Volume \"{d.args[0]}\" (a region volume) is not read", d.loc)
        for p in d.params:
            p.looked_up = True

    def _d_Interior(self, d):
        self._check_volume(d)
        self._world_only(d)
        self.gs.interior = d.args[0] or None

    def _d_Exterior(self, d):
        self._check_volume(d)
        self._world_only(d)
        self.gs.exterior = d.args[0] or None

    def _world_only(self, d):
        if not self.in_world:
            # core/context.cpp VERIFY_WORLD: LuxRender v1 ignores these before
            # WorldBegin (pyluxcore's ParseLXS does not); read as written
            self.warn("approximated", f"{d.name} before WorldBegin is ignored by LuxRender v1; read as if in the "
                      "world block", d.loc)

    def _check_volume(self, d):
        if d.args[0] and d.args[0] not in self.scene.media:
            raise SceneError(f"{d.name}: volume \"{d.args[0]}\" is not defined", d.loc)

    def _d_LightGroup(self, d):
        self.gs.light_group = d.args[0]
        if d.args[0] != "default" and not self.scene.options.params.get("luxrender:lightgroups"):
            self.scene.options.params["luxrender:lightgroups"] = True
            self.warn("dropped", "light groups are not kept; every light renders in one image", d.loc, "note")

    def _d_AreaLightSource(self, d):
        self.gs.area_light = (d.params, d)

    def _d_PortalShape(self, d):
        self.shape(d, portal=True)

    def _d_PortalInstance(self, d):
        self.warn("dropped", "PortalInstance is not kept", d.loc, "note")

    def _d_MotionInstance(self, d):
        self.warn("unsupported", "MotionInstance is not read", d.loc)


def _frame_from(frm, to, d) -> np.ndarray:
    """Light-to-light transform putting the origin at `frm` and +z toward `to`."""
    frm, to = np.asarray(frm, dtype=float), np.asarray(to, dtype=float)
    if np.linalg.norm(to - frm) == 0:
        raise SceneError(f"{d.args[0]} light: \"from\" and \"to\" coincide", d.loc)
    # pbrt's LookAt from->to gives world-to-light with +z along the direction.
    up = np.array([0.0, 0.0, 1.0]) if abs((to - frm)[2]) < 0.999 * np.linalg.norm(to - frm) else np.array([0.0, 1.0, 0.0])
    return np.linalg.inv(X.look_at(frm, to, up))


def read(path: str, diagnostics: Diagnostics | None = None) -> Scene:
    """Read a LuxRender v1 `.lxs` file and the files it includes."""
    diags = diagnostics if diagnostics is not None else Diagnostics()
    parser = LxsParser(path)
    with paused_gc():  # many small objects, none garbage yet (scene_api.paused_gc)
        directives = list(parser.directives())
        scene = _Reader(path, diags).run(directives)
    scene.source_files[:0] = parser.files
    report_unused(parser, diags, FORMAT, "LuxRender v1")
    scene.diagnostics = diags
    return scene


def constant_zero(v) -> bool:
    return (isinstance(v, (int, float)) and v == 0) or (isinstance(v, RGB) and v == RGB(0, 0, 0))
